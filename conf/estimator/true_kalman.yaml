# @package compare.estimators.true_kalman
# The Kalman predictor (3.3)-(3.4) of the true sampled system driven by s: the best linear estimator from the
# past of s, where the solver knows its true system (Ginzburg–Landau). An oracle, not an estimator one can build.
kind: true_kalman
layout: s
