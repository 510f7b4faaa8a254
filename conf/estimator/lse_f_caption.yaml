# @package compare.estimators.lse_f_caption
# §5.2, Eq. (5.1): static LSE of 20 POD modes from the sensor layout (f_caption) of Figure 15 (dynobs.lse.LAYOUTS).
kind: lse
layout: f_caption
n_modes: 20
