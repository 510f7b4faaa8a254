# §6 of the paper, objective (i): LQR on the identified (A~_w, B~_u) with Q = I, the energy in the
# control window; u(n) = K Y_e(n) from the observer (6.1). weight is l of sum Y^T Q Y + l^2 u^2.
# The learning run is driven by the noise w and a white actuator signal of standard deviation
# excitation.amplitude (seed excitation.seed; the validation run with both inputs uses seed_test).
method: lqr
objective: energy
weight: 1.0
excitation:
  kind: white
  amplitude: 1.0
  hold: 1
  seed: 11
  seed_test: 12
