# @package _global_
# Verification of the Blasius solver (§2): harmonic forcing at ω = 0.05, 0.04, 0.065 vs
# parallel Orr–Sommerfeld theory (N-factor x = 300→800, wavenumber), impulse wave packet group
# velocity (paper 0.375), fringe reflection, grid convergence against the next finer preset, and a
# shift-invert eigenvalue scan near the imaginary axis. quick grid: ~10 min on one core; paper: ~30 min.
#   python -m dynobs.run experiment=verify_solver verify.grid=quick
experiment: verify_solver
task: verify_solver
