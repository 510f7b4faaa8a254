# @package compare.estimators.lse_d_all_modes
# §5.2: the LSE of Figure 14 (layout d) estimating all pod.k modes instead of 20 (the paper: more than 20 do not help).
kind: lse
layout: d
n_modes: null
