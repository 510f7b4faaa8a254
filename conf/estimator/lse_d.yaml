# @package compare.estimators.lse_d
# §5.2, Eq. (5.1): static LSE of 20 POD modes from the sensor layout (d) of Figure 15 (dynobs.lse.LAYOUTS).
kind: lse
layout: d
n_modes: 20
