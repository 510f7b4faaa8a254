# @package compare.estimators.lse_e
# §5.2, Eq. (5.1): static LSE of 20 POD modes from the sensor layout (e) of Figure 15 (dynobs.lse.LAYOUTS).
kind: lse
layout: e
n_modes: 20
