# @package compare.estimators.lse_delay_s
# Past the paper: LSE with time delays from the single sensor s, the last q samples up to n-1 (strictly causal,
# like the observer): a finite-impulse-response estimator that tends to the Kalman predictor as q grows.
# q = 500 samples = 2500 time units on the boundary layer (a little more than T_conv of §4.5); ridge 1e-6:
# s is narrow-band, so its lagged samples are nearly collinear and plain least squares overfits.
kind: lse
layout: s
q: 500
first_lag: 1
n_modes: null
learn: run
ridge: 1.0e-6
