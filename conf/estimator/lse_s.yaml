# @package compare.estimators.lse_s
# §5.2, Eq. (5.1) from the observer's single sensor s: the static estimator with the observer's information.
kind: lse
layout: s
n_modes: null
