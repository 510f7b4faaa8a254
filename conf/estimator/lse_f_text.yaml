# @package compare.estimators.lse_f_text
# §5.2, Eq. (5.1): static LSE of 20 POD modes from the sensor layout (f_text) of Figure 15 (dynobs.lse.LAYOUTS).
kind: lse
layout: f_text
n_modes: 20
