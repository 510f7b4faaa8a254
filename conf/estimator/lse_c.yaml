# @package compare.estimators.lse_c
# §5.2, Eq. (5.1): static LSE of 20 POD modes from the sensor layout (c) of Figure 15 (dynobs.lse.LAYOUTS).
kind: lse
layout: c
n_modes: 20
