"""Blasius boundary-layer solver (``solver=blasius``): section 2 of [1], in Python.

Linearised Navier--Stokes equations (2.2) about the Blasius similarity solution at
Re_{delta_0*} = 1000 on (0, 1000) x (0, 40) plus a 100-unit fringe, streamfunction--
vorticity form, sixth-order central differences in x and mapped Chebyshev
collocation in y, Crank--Nicolson in time.

Layout
------
``config``     :class:`Config` (Hydra schema), grid presets, :func:`validate`
``operators``  what to solve: M, L, F_w, B_u, sensor rows C, snapshot map
               (:func:`build_system` -> :class:`BlasiusSystem`)
``stepper``    how to step: Crank--Nicolson with one block-tridiagonal factorisation
``responses``  the impulse responses, all in one stepping: :func:`impulse_response` (w, u:
               window and sensors) and :func:`impulse_response_state` (w's full state, for
               the Galerkin model of §3.1); cached, resumable
``run``        :func:`simulate` (solver interface, with an optional actuator signal),
               :func:`noise_response`
``loops``      :func:`simulate_closed_loop` and :func:`actuator_response` (§6)

Grid presets (measured on a 2-core AMD EPYC VM; see benchmarks/bench_solver.py)
-------------------------------------------------------------------------------
``quick``  dx = 2, ny = 60, dt = 1 (31,842 unknowns): learning + testing data ~1.1 min
``paper``  dx = 1, ny = 60, dt = 0.5 (63,742 unknowns): learning + testing data ~3.3 min
``fine``   dx = 0.5, ny = 80, dt = 0.25 (verification only)
``tiny``   dx = 10, ny = 16 (tests only; not resolved)

Half of the Chebyshev points lie below ``y_half`` = 8 (with 4, the TS growth at
omega = 0.04 changed by 3.4 % between ny = 60 and 100; with 8 by 0.03 %).

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014), "A dynamic observer to
    capture and control perturbation energy in noise amplifiers".
"""

from .config import (GRID_PRESETS, Config, input_sensor_x, resolve_grid, sensor_words, signal_names,
                     snapshot_x_range, validate)
from .operators import BlasiusSystem, build_system
from .loops import actuator_response, simulate_closed_loop
from .full import full_system
from .responses import ImpulseResponse, impulse_response, impulse_response_state
from .run import draw_noise, noise_response, simulate
from .stepper import BlockTridiagLU, CrankNicolson

#: what the boundary layer provides (:mod:`dynobs.sources.base`); its exact sampled system is too large to form
capabilities = frozenset({"simulate", "noise_response", "actuator", "closed_loop", "full_state"})
#: the flow of [1]: its runs are compared with the published numbers
paper_flow = True
#: the arithmetic of its data (in every dataset's cache key): 2 since the two-sided factorisation of
#: the stepper, whose data differ from the one-sided one's by round-off
data_version = 2
#: config keys that change how fast, not what, it simulates (left out of the cache keys)
runtime_keys = ("threads", "checkpoint_seconds")

__all__ = [
    "GRID_PRESETS", "Config", "input_sensor_x", "resolve_grid", "validate", "signal_names", "snapshot_x_range", "sensor_words",
    "capabilities", "paper_flow", "data_version", "runtime_keys", "full_system", "BlasiusSystem", "build_system",
    "ImpulseResponse", "actuator_response", "draw_noise", "impulse_response", "noise_response", "simulate",
    "simulate_closed_loop", "impulse_response_state",
    "BlockTridiagLU", "CrankNicolson",
]
