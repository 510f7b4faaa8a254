# @package _global_
# §6 of the paper, Figure 16: the observer identified with the actuator u at (250, 1) (Eq. 6.1),
# 50 POD modes on Omega_snap = (200, 700) x (0, 40), LQR on (A~_w, B~_u), closed loop on the
# testing run's noise; energy and c_p r.m.s. reductions over [4000, 10000].
# Paper grid: ~8 min for the actuator's impulse response and ~5 min for the learning run with
# excitation the first time (cached), then ~2 min per run on 2 cores; solver=ginzburg_landau ~30 s.
#   python -m dynobs.run experiment=control                       # control=lqr_energy (Q = I)
#   python -m dynobs.run experiment=control control=lqr_cp        # Q = C~_p^T C~_p
#   python -m dynobs.run experiment=control ident=markov control.design=feedforward   # past the paper:
#     (6.1) by the Markov method, the LQR on (A~_s, B~_u) (stable for an actuator downstream of s)
defaults:
  - override /control: lqr_energy
  - override /ident: subspace
experiment: control
task: control
pod:
  k: 50
control:
  window: [200.0, 700.0]
  t_start: 0.0
  fields_at: [5000.0, 8000.0]
