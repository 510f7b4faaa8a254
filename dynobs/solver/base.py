"""The solver interface and registry: what a noise-amplifier simulation provides to the pipeline.

A solver is a module registered by name in :data:`REGISTRY` (the ``solver.name``
config key; loaded on first use by :func:`get_solver`) that satisfies
:class:`Solver`:

``Config``
    a dataclass (the Hydra structured-config schema of ``conf/solver/<name>.yaml``);
    it has at least ``name: str`` and ``dt: float`` (the sampling interval of
    sensors and snapshots, independent of the internal time step).
``simulate(cfg, *, n_time, rng, path, progress=True) -> None``
    runs the forced simulation from rest at t = 0 for ``n_time`` samples
    (t = 0, dt, ..., (n_time-1) dt), drawing every random number from the
    ``numpy.random.Generator`` ``rng``, and writes the dataset at ``path``
    with a :class:`dynobs.data.DatasetWriter` (atomic; streamed in chunks).
    The dataset has the input sensor ``s``, at least the downstream sensor
    ``cp``, snapshots with quadrature weights, and ``sensor_ops["s"]`` /
    ``sensor_ops["cp"]`` (the sensors as functionals on the snapshot vector)
    where their support lies inside the snapshot window.
``validate(cfg) -> None``
    raises ``ValueError`` naming the ``solver.*`` key for a bad config, cheaply,
    before any long work.
``input_sensor_x(cfg) -> float``
    streamwise position of the input sensor s (for the diagnostics of §4.6).

Optional: ``true_system(cfg)`` -> :class:`TrueSystem`, the discrete-time
state-space model of the sampled system (used by oracle tests and by the
Galerkin comparison of §5.1 of [1]); ``noise_response(cfg, *, data_dir, progress)``
-> :class:`dynobs.oracle.NoiseResponse`, the responses of s and of the snapshots to
a unit pulse of each noise input (the Wiener oracle and the sensor-noise level
``solver.sensor_noise`` = G / var(s) need it). Both solvers have ``sensor_noise``
and ``sensor_noise_seed`` in their config; open-loop datasets are simulated without
sensor noise (the pipeline adds it).

For §6 (control), a solver with an actuator also provides
``simulate(..., u=array)`` (the actuator signal u(n), held over each interval,
added to the forcing), ``actuator_response(cfg, *, cache_dir, progress)`` ->
:class:`InputResponse` (the sampled response to one held unit pulse of u) and
``simulate_closed_loop(cfg, controller, *, n_time, rng, ...)`` (direct time
stepping with u(n) = controller(n, history)); ``true_system`` also serves the LQG
reference of §6.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any, Protocol, runtime_checkable

import numpy as np

#: solver name -> module implementing :class:`Solver`
REGISTRY: dict[str, str] = {
    "blasius": "dynobs.solver.blasius",
    "ginzburg_landau": "dynobs.solver.ginzburg_landau",
    "file": "dynobs.solver.file",  # a dataset from a file: no simulate (capabilities = frozenset())
}


@runtime_checkable
class Solver(Protocol):
    """What the pipeline needs of a solver module (see the module docstring)."""

    Config: type

    def validate(self, cfg: Any) -> None: ...

    def simulate(self, cfg: Any, *, n_time: int, rng: np.random.Generator, path: Path,
                 progress: bool = True) -> None: ...

    def input_sensor_x(self, cfg: Any) -> float: ...


def get_solver(name: str) -> ModuleType:
    """The solver module registered as ``name``; raises ``ValueError`` listing the valid names."""
    try:
        module = REGISTRY[name]
    except KeyError:
        raise ValueError(f"solver.name={name!r} is not one of {sorted(REGISTRY)}") from None
    return importlib.import_module(module)


@dataclass(frozen=True)
class TrueSystem:
    """The exact sampled system x(n+1) = A x(n) + B_w w(n), s(n) = C_s x(n) + g(n).

    Attributes
    ----------
    A : (n, n) real
    B_w : (n, n_w) real
        Input matrix of the unknown forcing, w(n) of variance ``W``.
    C_s : (1, n)
        The input sensor.
    C_sensors : dict name -> (1, n)
        Other sensors (``cp``).
    M_snap : (n_space, n)
        Map from state to snapshot vector.
    W : float
        Variance of w(n).
    G : float
        Variance of the sensor noise g(n).
    B_u : (n, 1) real or None
        Input matrix of the actuator u(n) (§6 of [1]), held over each interval.
    snap_weights : (n_space,) or None
        Quadrature weights of the snapshot vector: E = V^T diag(snap_weights) V.
    """

    A: np.ndarray
    B_w: np.ndarray
    C_s: np.ndarray
    C_sensors: dict
    M_snap: np.ndarray
    W: float
    G: float
    B_u: np.ndarray | None = None
    snap_weights: np.ndarray | None = None


@dataclass(frozen=True)
class InputResponse:
    """Sampled response to a unit input held on [0, dt): h(k), k = 0..K (h(0) = 0).

    Attributes
    ----------
    snapshots : (K+1, n_space) ndarray
        Snapshot vector at the lags (may be a read-only memmap).
    signals : dict name -> (K+1,) ndarray
        At least ``s`` and ``cp``.
    dt : float
        Sampling interval.
    """

    snapshots: np.ndarray
    signals: dict
    dt: float

    @property
    def n_lags(self) -> int:
        """K: the number of lags after 0."""
        return self.snapshots.shape[0] - 1
