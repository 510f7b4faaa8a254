# @package _global_
# §2.2, Figures 2 and 3: neutral curve along x (inlet units), critical Re, spatial dispersion
# relation at inlet, middle and outlet, group velocity. ~10 s on one core.
#   python -m dynobs.run experiment=stability
experiment: stability
task: stability
