"""What a flow provides to the tasks, declared: the source interface, its capabilities, the registry.

A *source* is a module registered by name in :data:`REGISTRY` (the ``solver.name`` config
key; loaded on first use by :func:`get_source`) that satisfies :class:`Source`. Every
source provides

``Config``
    a dataclass (the Hydra structured-config schema of ``conf/solver/<name>.yaml``) with at
    least ``name: str``, ``dt: float`` (the sampling interval of sensors and snapshots),
    ``sensor_noise`` and ``sensor_noise_seed`` (G / var(s) of Eq. 3.4a, added to s when a
    dataset is loaded, and its seed);
``capabilities``
    a frozenset of the names in :data:`CAPABILITIES`: what else it can do;
``paper_flow``
    True for the flow of [1] (the boundary layer), whose published numbers the runs are
    compared with;
``validate(cfg)``
    raises ``ValueError`` naming the ``solver.*`` key of a bad config, cheaply;
``input_sensor_x(cfg)``
    streamwise position of the input sensor s (§4.6 diagnostics);
``signal_names(cfg)``
    the sensor signals its datasets hold (``s``, ``cp``, arrays), or None if known only
    when the data are read;
``snapshot_x_range(cfg)``
    streamwise extent of the snapshot window;
``sensor_words(cfg)``
    what the sensors s and cp are, in words, for titles and reports.

The optional capabilities and the functions they stand for:

==================  ====================================================================
``simulate``        ``simulate(cfg, *, n_time, rng, path, progress=True[, u])``: the forced
                    run from rest, written with :class:`dynobs.data.DatasetWriter`
``noise_response``  ``noise_response(cfg, *, data_dir, progress)`` -> :class:`NoiseResponse`
                    (the Wiener oracles and ``solver.sensor_noise`` need var(s)), with
                    the response of every sensor of its datasets by name
``actuator``        ``actuator_response(cfg, *, cache_dir, progress)`` -> :class:`InputResponse`
                    and ``simulate(..., u=array)`` (§6 of [1])
``closed_loop``     ``simulate_closed_loop(cfg, controller, *, n_time, rng, ...)``
``true_system``     ``true_system(cfg)`` -> :class:`TrueSystem`, the exact sampled system
``full_state``      ``full_system(cfg, *, cache_dir, progress, length)`` -> (:class:`FullSystem`,
                    the impulse response of w over the whole domain (n, K+1), extras): the
                    operator the Galerkin model of §3 is projected from
``load``            ``load(cfg, role)`` -> :class:`dynobs.data.Dataset` (datasets from files)
``actuator_signal`` its learning datasets hold the actuator signal u(n) (``sensors["u"]``)
                    that drove them: the controller of §6 can be designed, not its loop
                    closed (that needs ``actuator``)
==================  ====================================================================

A source may also declare ``data_version`` (an int: the arithmetic its simulated data come from,
part of every dataset's cache key, raised when a change of the solver changes their bits) and
``runtime_keys`` (config keys that change how fast, not what, it simulates: left out of the keys).

A capability may depend on the data a config points to (a file holds an actuator signal
or not): such a source defines ``capabilities_of(cfg)`` -> frozenset, the capabilities of
that config, which :func:`provides` and :func:`require` consult when given the config.

A task asks for a capability with :func:`require` (a one-line error naming the task, the
capability and the source) or :func:`provides`; it never tests a source's name or
attributes. A source may also define ``why_missing(cfg, capability)`` -> str: what, in its
data, it lacks (a file: "holds an actuator signal but not the actuator's response"), which
:func:`require` adds to its line when it is given the config.

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass, field
from types import ModuleType
from typing import Any, Protocol, runtime_checkable

import numpy as np

#: source name -> module implementing :class:`Source`
REGISTRY: dict[str, str] = {
    "blasius": "dynobs.solver.blasius",
    "ginzburg_landau": "dynobs.solver.ginzburg_landau",
    "file": "dynobs.solver.file",  # a dataset from a file (dynobs.data.open_format), read, not simulated
}

#: capability -> what it gives, in words (for error messages)
CAPABILITIES: dict[str, str] = {
    "simulate": "simulated datasets",
    "noise_response": "the responses to its noise inputs",
    "actuator": "an actuator and its impulse response",
    "closed_loop": "direct closed-loop simulation",
    "true_system": "the exact sampled system",
    "full_state": "the full state and operator",
    "load": "datasets read from files",
    "actuator_signal": "a recorded actuator signal u(n) in its learning data",
}


@runtime_checkable
class Source(Protocol):
    """What every task needs of a source module (see the module docstring)."""

    Config: type
    capabilities: frozenset
    paper_flow: bool

    def validate(self, cfg: Any) -> None: ...

    def input_sensor_x(self, cfg: Any) -> float: ...

    def signal_names(self, cfg: Any) -> list[str] | None: ...

    def snapshot_x_range(self, cfg: Any) -> tuple[float, float]: ...

    def sensor_words(self, cfg: Any) -> tuple[str, str]: ...


def get_source(name: str) -> ModuleType:
    """The source module registered as ``name``; raises ``ValueError`` listing the valid names."""
    try:
        module = REGISTRY[name]
    except KeyError:
        raise ValueError(f"solver.name={name!r} is not one of {sorted(REGISTRY)}") from None
    return importlib.import_module(module)


def capabilities(name: str, cfg: Any = None) -> frozenset:
    """The capabilities of the source ``name``; given its config ``cfg``, those of the data it points to
    (``capabilities_of(cfg)`` where the source defines it, else its declared :data:`capabilities`)."""
    source = get_source(name)
    of = getattr(source, "capabilities_of", None)  # optional in the interface (module docstring)
    return frozenset(of(cfg)) if of is not None and cfg is not None else frozenset(source.capabilities)


def provides(name: str, capability: str, cfg: Any = None) -> bool:
    """Whether the source ``name`` (with its config ``cfg``, if given) has ``capability`` (one of
    :data:`CAPABILITIES`)."""
    if capability not in CAPABILITIES:
        raise ValueError(f"unknown capability {capability!r}; one of {sorted(CAPABILITIES)}")
    return capability in capabilities(name, cfg)


def require(name: str, capability: str, needed_by: str, cfg: Any = None) -> ModuleType:
    """The source ``name`` if it has ``capability`` (given its config ``cfg``: :func:`capabilities`);
    else ``ValueError`` in one line naming what needs it (``needed_by``, e.g. ``"task=control"``),
    the capability and the source (and, given ``cfg``, what its data lack, if the source says:
    ``why_missing``)."""
    if not provides(name, capability, cfg):
        source = get_source(name)
        have = sorted(capabilities(name, cfg)) or ["none"]
        why = getattr(source, "why_missing", None)  # optional in the interface (module docstring)
        detail = f": {why(cfg, capability)}" if why is not None and cfg is not None else ""
        raise ValueError(f"{needed_by} needs {CAPABILITIES[capability]} (capability {capability!r}), which "
                         f"solver={name} does not provide (it provides: {', '.join(have)}){detail}")
    return get_source(name)


def array_signal_names(n: int, x_start: float, x_end: float) -> list[str]:
    """Signal names of the array of ``n`` equispaced sensors from x_start to x_end (Blasius solver)."""
    return [f"lse{n}_{x_start:g}_{x_end:g}_{k:02d}" for k in range(n)]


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


@dataclass(frozen=True)
class NoiseResponse:
    """Sampled responses to a unit pulse of each noise input, held over [0, dt).

    Attributes
    ----------
    s : (n_w, K+1) ndarray
        Response of the input sensor s, lag 0..K (lag 0 is zero: s(n) depends on w up to n-1).
    snapshots : sequence of n_w arrays (K+1, n_space)
        Responses of the snapshot vector (may be read-only memmaps).
    W : float
        Variance of each noise input.
    sensors : dict name -> (n_w, K+1) ndarray
        Responses of every sensor the source gives (``s`` among them), by signal name, lag
        0..K (the oracle from several sensors); may be empty for a source that gives s only.
    spinup : int or None
        Samples of forcing its datasets have had at their first sample since the flow was at rest
        (0: simulated from rest at t = 0); None: stationary from their start.
    """

    s: np.ndarray
    snapshots: tuple
    W: float
    sensors: dict = field(default_factory=dict)
    spinup: int | None = None

    @property
    def sensor_variance(self) -> float:
        """Stationary variance of the noise-free sensor, W sum_i sum_j h_s,i(j)^2."""
        return float(self.W * np.sum(np.asarray(self.s, float) ** 2))

    def sensor(self, name: str) -> np.ndarray:
        """The response (n_w, K+1) of the sensor ``name`` (``s``: :attr:`s`).

        Raises ``ValueError`` naming the sensors there are if the source gave none of that name.
        """
        if name == "s":
            return np.atleast_2d(np.asarray(self.s, float))
        if name not in self.sensors:
            have = ["s", *sorted(set(self.sensors) - {"s"})]
            raise ValueError(f"the noise response has no sensor {name!r} (it has: {have})")
        return np.atleast_2d(np.asarray(self.sensors[name], float))


@dataclass(frozen=True)
class FullSystem:
    """The full linear system dx/dt = A x + f w(t), s = C_s x + g, and its energy norm.

    What a source with ``full_state`` provides for the Galerkin model of §3 of [1].

    Attributes
    ----------
    n : int
        State dimension.
    apply_A : callable
        ``apply_A(X)`` = A X for X of shape (n, m).
    f : (n,) ndarray
        Input vector of the noise w.
    Q : (n_q, n) sparse matrix or ndarray
        State -> velocity components at the quadrature nodes of the whole domain.
    weights : (n_q,) ndarray
        Quadrature weights: <a, b> = (Q a)^T diag(weights) (Q b) = int (u_a u_b + v_a v_b).
    C_s : (1, n)
        The input sensor s.
    M_snap : (n_space, n)
        State -> snapshot vector on the window of the data.
    dt : float
        Sampling interval.
    n_sub : int
        Noise sub-intervals per sampling interval (w held on each).
    noise_var : float
        Variance of the noise value held on one sub-interval.
    G : float
        Variance of the sensor noise of the simulation.
    """

    n: int
    apply_A: Callable[[np.ndarray], np.ndarray]
    f: np.ndarray
    Q: object
    weights: np.ndarray
    C_s: object
    M_snap: object
    dt: float
    n_sub: int
    noise_var: float
    G: float

    def energy_apply(self, X: np.ndarray, chunk: int = 64) -> np.ndarray:
        """H X with H = Q^T diag(weights) Q, the Gram operator of the energy inner product."""
        X = np.asarray(X, dtype=float)
        out = np.empty_like(X)
        for j in range(0, X.shape[1], chunk):
            out[:, j : j + chunk] = self.Q.T @ (self.weights[:, None] * (self.Q @ X[:, j : j + chunk]))
        return out

    def inner(self, A: np.ndarray, B: np.ndarray) -> np.ndarray:
        """Matrix of energy inner products <A_i, B_j>, A (n, a), B (n, b) -> (a, b)."""
        return np.asarray(A, dtype=float).T @ self.energy_apply(B)
