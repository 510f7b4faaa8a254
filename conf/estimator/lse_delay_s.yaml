# @package compare.estimators.lse_delay_s
# Past the paper: LSE with time delays from the single sensor s, the last q samples up to n-1 (strictly causal,
# like the observer): a finite-impulse-response estimator that tends to the Kalman predictor as q grows.
# q = 400 samples = 2000 time units on the boundary layer (the convective time T_conv of §4.5).
kind: lse
layout: s
q: 400
first_lag: 1
n_modes: null
learn: run
