# §6 of the paper, objective (ii): LQR with Q = C~_p^T C~_p, the variance of the downstream sensor
# c_p (C~_p by least squares, Eq. 4.6); otherwise as control=lqr_energy.
method: lqr
objective: cp
weight: 1.0
excitation:
  kind: white
  amplitude: 1.0
  hold: 1
  seed: 11
  seed_test: 12
