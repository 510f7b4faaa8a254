# @package compare.estimators.galerkin
# §3 and §5.1: Galerkin model (3.1)-(3.2) on the POD of w's impulse response over the full domain, with
# the Kalman filter (3.3)-(3.4) driven by s; settings in galerkin.* (conf/galerkin/default.yaml).
kind: galerkin_kalman
layout: s
