"""The linearized complex Ginzburg–Landau equation: a built-in noise amplifier.

    q_t = -nu q_x + gamma q_xx + mu(x) q + F_w(x) w(t),
    nu = U + 2 i c_u,  gamma = 1 + i c_d,  mu(x) = mu0 - c_u**2 + mu2 x**2 / 2,

in the setting of Bagheri, Henningson, Hoepffner & Schmid (Appl. Mech. Rev.
2009): U = 2, c_u = 0.2, c_d = -1, mu2 = -0.01; mu0 = 0.38 is globally stable
and convectively unstable between the branches x = -/+ sqrt(-2 (mu0 - c_u**2) / mu2);
the global-instability threshold is mu0 = 0.3977. It plays the boundary layer
of [1] in small: white noise w(t) enters through an upstream Gaussian F_w
unknown to the observer, a sensor s upstream and a sensor ``cp`` downstream
measure Re(q) averaged with Gaussian kernels, and the "snapshots" are
(Re q, Im q) on a window with trapezoidal quadrature weights.

Discretisation: Chebyshev collocation on [-L, L] with homogeneous Dirichlet
conditions (the solution is exponentially small at both ends), giving the
complex operator ``A`` on the interior points; it is written as a real system
on (Re q, Im q). Time stepping is exact for piecewise-constant forcing: the
noise is drawn on ``n_sub`` sub-intervals of each sampling interval ``dt``,
w_k ~ N(0, W/h) with h = dt/n_sub (white noise of intensity W, so the data
do not depend on n_sub beyond the quadrature of the forcing), and the sampled
state obeys x(n+1) = A_d x(n) + B_d w(n) with A_d = exp(A dt) exactly.

The global eigenvalues are known in closed form (Hermite functions):
lambda_n = mu0 - c_u**2 - nu**2/(4 gamma) - (n + 1/2) h_,  h_ = sqrt(-2 mu2 gamma),
lambda_0 = -0.017689 - 0.647820 i at mu0 = 0.38.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from ..checks import require_finite
from ..data import DatasetWriter, SnapshotGrid
from ..sources.base import FullSystem, InputResponse, NoiseResponse, TrueSystem
from .spectral import chebyshev, trapezoid_weights


#: what the Ginzburg–Landau amplifier provides (:mod:`dynobs.sources.base`): everything, its exact system included
capabilities = frozenset({"simulate", "noise_response", "actuator", "closed_loop", "true_system", "full_state"})
#: not the flow of [1]: no published numbers to compare with
paper_flow = False


@dataclass
class Config:
    """Parameters of the Ginzburg–Landau noise amplifier (``solver=ginzburg_landau``)."""

    name: str = "ginzburg_landau"  #: solver name
    dt: float = 0.5  #: sampling interval of sensors and snapshots
    n_sub: int = 4  #: noise sub-steps per sampling interval
    U: float = 2.0  #: advection speed U (nu = U + 2 i c_u)
    c_u: float = 0.2  #: c_u of nu = U + 2 i c_u
    c_d: float = -1.0  #: dispersion c_d of gamma = 1 + i c_d
    mu0: float = 0.38  #: amplification mu0 (globally unstable above 0.3977)
    mu2: float = -0.01  #: curvature of mu(x) = mu0 - c_u^2 + mu2 x^2 / 2
    n_points: int = 160  #: Chebyshev collocation points (interior + 2 boundary)
    half_length: float = 60.0  #: domain [-L, L]
    x_w: float = -11.0  #: centre of the unknown noise source
    sigma_w: float = 1.0  #: width of the noise source F_w
    W: float = 1.0  #: intensity of the white noise w(t)
    sensor_noise: float = 0.0  #: G / var(s): white noise g(n) added to s after simulation (Eq. 3.4a)
    sensor_noise_seed: int = 0  #: seed of the sensor-noise generator (with the run's data seed)
    x_s: float = -7.0  #: input sensor s
    x_cp: float = 12.0  #: downstream sensor cp
    sigma_sensor: float = 1.0  #: width of the sensors' Gaussian kernels
    window: list[float] = field(default_factory=lambda: [-8.0, 20.0])  #: snapshot window
    x_u: float = -3.0  #: centre of the actuator B_u (§6 of [1]: downstream of the sensor s)
    sigma_u: float = 1.0  #: width of the actuator B_u
    impulse_time: float = 1000.0  #: length of the stored actuator impulse response (fast closed loop)


def input_sensor_x(cfg: Config) -> float:
    """Position of the input sensor s."""
    return float(cfg.x_s)


def signal_names(cfg: Config) -> list[str]:
    """The sensor signals of a dataset: s and cp."""
    return ["s", "cp"]


def sensor_words(cfg: Config) -> tuple[str, str]:
    """What the sensors s and cp are, in words: Re q averaged over Gaussian kernels."""
    return tuple(f"Re q over a Gaussian (σ = {cfg.sigma_sensor:g}) at x = {x:g}" for x in (cfg.x_s, cfg.x_cp))


def snapshot_x_range(cfg: Config) -> tuple[float, float]:
    """Streamwise extent of the snapshot window (``solver.window``)."""
    return float(cfg.window[0]), float(cfg.window[1])


def validate(cfg: Config) -> None:
    """Raise ``ValueError`` naming the ``solver.*`` key of a bad parameter."""
    require_finite(cfg, "solver")
    if cfg.dt <= 0:
        raise ValueError(f"solver.dt must be > 0, got {cfg.dt}")
    if not 1 <= cfg.n_sub <= 1000:
        raise ValueError(f"solver.n_sub must lie in [1, 1000], got {cfg.n_sub}")
    if not 16 <= cfg.n_points <= 1000:
        raise ValueError(f"solver.n_points must lie in [16, 1000], got {cfg.n_points}")
    if cfg.half_length <= 0:
        raise ValueError(f"solver.half_length must be > 0, got {cfg.half_length}")
    for key in ("sigma_w", "sigma_sensor"):
        if getattr(cfg, key) <= 0:
            raise ValueError(f"solver.{key} must be > 0 (a Gaussian width), got {getattr(cfg, key)}")
    if cfg.mu2 >= 0:
        raise ValueError(f"solver.mu2 must be < 0 (amplification decaying away from x = 0), got {cfg.mu2}")
    if cfg.mu0 >= critical_mu0(cfg):
        raise ValueError(f"solver.mu0={cfg.mu0} makes the flow globally unstable (a noise amplifier needs "
                         f"mu0 < {critical_mu0(cfg):.4f} for these U, c_u, c_d, mu2); lower solver.mu0")
    lo, hi = (list(cfg.window) + [None, None])[:2]
    if lo is None or hi is None or not (-cfg.half_length < lo < hi < cfg.half_length):
        raise ValueError(
            f"solver.window must be [lo, hi] inside (-{cfg.half_length}, {cfg.half_length}), "
            f"got {list(cfg.window)}"
        )
    for key in ("x_w", "x_s", "x_cp", "x_u"):
        if not abs(getattr(cfg, key)) < cfg.half_length:
            raise ValueError(f"solver.{key}={getattr(cfg, key)} lies outside the domain")
    if not cfg.W >= 0:
        raise ValueError(f"solver.W={cfg.W} is a variance and must be >= 0 (0: actuator only)")
    if not (np.isfinite(cfg.sensor_noise) and 0 <= cfg.sensor_noise <= 10):
        raise ValueError(f"solver.sensor_noise={cfg.sensor_noise} (G / var(s)) must lie in [0, 10]")
    if not 0 <= cfg.sensor_noise_seed < 2**63:
        raise ValueError(f"solver.sensor_noise_seed={cfg.sensor_noise_seed} must be an integer in [0, 2**63)")
    if not cfg.sigma_u > 0:
        raise ValueError(f"solver.sigma_u={cfg.sigma_u} must be > 0")
    if not cfg.impulse_time >= 10 * cfg.dt:
        raise ValueError(f"solver.impulse_time={cfg.impulse_time} must be >= 10 * solver.dt = {10 * cfg.dt:g}")


@dataclass(frozen=True)
class GLOperator:
    """Discrete Ginzburg–Landau operator on the interior collocation points.

    Attributes
    ----------
    x : (n,) interior points, ascending
    A : (n, n) complex, dq/dt = A q
    weights : (n,) trapezoidal quadrature weights
    """

    x: np.ndarray
    A: np.ndarray
    weights: np.ndarray


def build_operator(cfg: Config) -> GLOperator:
    """Chebyshev discretisation of the Ginzburg–Landau operator."""
    xi, D = chebyshev(cfg.n_points - 1)
    L = cfg.half_length
    x = L * xi[::-1]  # ascending
    D1 = (D[::-1, ::-1]) / L
    D2 = D1 @ D1
    nu = cfg.U + 2j * cfg.c_u
    gamma = 1.0 + 1j * cfg.c_d
    mu = cfg.mu0 - cfg.c_u**2 + cfg.mu2 * x**2 / 2.0
    A_full = -nu * D1 + gamma * D2 + np.diag(mu)
    A = A_full[1:-1, 1:-1]  # homogeneous Dirichlet: drop boundary rows and columns
    xin = x[1:-1]
    # trapezoidal weights of the interior points; the end cells reach the (zero) boundary values
    edges = np.concatenate([[x[0]], 0.5 * (xin[1:] + xin[:-1]), [x[-1]]])
    return GLOperator(xin, A, np.diff(edges))


def analytic_eigenvalues(cfg: Config, n: int = 5) -> np.ndarray:
    """lambda_m = mu0 - c_u^2 - nu^2/(4 gamma) - (m + 1/2) sqrt(-2 mu2 gamma), m = 0..n-1."""
    nu = cfg.U + 2j * cfg.c_u
    gamma = 1.0 + 1j * cfg.c_d
    h = np.sqrt(-2.0 * cfg.mu2 * gamma)
    m = np.arange(n)
    return cfg.mu0 - cfg.c_u**2 - nu**2 / (4 * gamma) - (m + 0.5) * h


def critical_mu0(cfg: Config) -> float:
    """mu0 at which Re(lambda_0) = 0 (global instability threshold), analytic."""
    nu = cfg.U + 2j * cfg.c_u
    gamma = 1.0 + 1j * cfg.c_d
    h = np.sqrt(-2.0 * cfg.mu2 * gamma)
    return float(cfg.c_u**2 + (nu**2 / (4 * gamma)).real + (h / 2).real)


def _gauss(x: np.ndarray, x0: float, sigma: float) -> np.ndarray:
    return np.exp(-(((x - x0) / sigma) ** 2))


def _real(Ac: np.ndarray) -> np.ndarray:
    """Real form of a complex matrix acting on (Re q, Im q)."""
    return np.block([[Ac.real, -Ac.imag], [Ac.imag, Ac.real]])


@lru_cache(maxsize=8)
def _discrete(cfg_items: tuple) -> dict:
    cfg = Config(**{k: (list(v) if isinstance(v, tuple) else v) for k, v in cfg_items})
    op = build_operator(cfg)
    n = op.x.size
    Ar = _real(op.A)
    h = cfg.dt / cfg.n_sub
    # exp([[A, B],[0, 0]] h) gives exp(A h) and int_0^h exp(A tau) d tau B exactly
    fw = np.concatenate([_gauss(op.x, cfg.x_w, cfg.sigma_w), np.zeros(n)])
    M = np.zeros((2 * n + 1, 2 * n + 1))
    M[: 2 * n, : 2 * n] = Ar * h
    M[: 2 * n, -1] = fw * h
    E = sla.expm(M)
    Ah, gam = E[: 2 * n, : 2 * n], E[: 2 * n, -1]
    M[: 2 * n, -1] = np.concatenate([_gauss(op.x, cfg.x_u, cfg.sigma_u), np.zeros(n)]) * h
    gam_u = sla.expm(M)[: 2 * n, -1]  # the actuator's Gaussian, same quadrature
    # forcing of the sub-steps k = 0..n_sub-1 seen at the end of the interval
    cols = []
    v = gam.copy()
    for _ in range(cfg.n_sub):
        cols.append(v)
        v = Ah @ v
    B_d = np.stack(cols[::-1], axis=1)  # column k multiplies w_k, k = 0 first
    # the actuator signal is held over the whole interval (zero-order hold): the sum of its sub-steps
    B_u = np.zeros(2 * n)
    for _ in range(cfg.n_sub):
        B_u = Ah @ B_u + gam_u
    A_d = np.linalg.matrix_power(Ah, cfg.n_sub)
    w = op.weights
    C_s = np.concatenate([_gauss(op.x, cfg.x_s, cfg.sigma_sensor) * w, np.zeros(n)])
    C_cp = np.concatenate([_gauss(op.x, cfg.x_cp, cfg.sigma_sensor) * w, np.zeros(n)])
    lo, hi = cfg.window
    win = np.flatnonzero((op.x >= lo) & (op.x <= hi))
    return dict(op=op, A_d=A_d, B_d=B_d, B_u=B_u, C_s=C_s, C_cp=C_cp, win=win)


def _key(cfg: Config) -> tuple:
    return tuple(
        (k, tuple(v) if isinstance(v, list) else v) for k, v in sorted(vars(cfg).items())
    )


def snapshot_layout(cfg: Config) -> tuple[SnapshotGrid, np.ndarray, np.ndarray]:
    """Grid, quadrature weights and the state→snapshot map for the window.

    Returns
    -------
    grid : SnapshotGrid with components ("re", "im") and coords {"x": ...}
    weights : (n_space,) trapezoidal weights on the window points, both components
    M_snap : (n_space, 2 n) selection matrix, V = M_snap @ x
    """
    d = _discrete(_key(cfg))
    op, win = d["op"], d["win"]
    xw = op.x[win]
    ww = trapezoid_weights(xw)
    n = op.x.size
    M = np.zeros((2 * win.size, 2 * n))
    M[np.arange(win.size), win] = 1.0
    M[win.size + np.arange(win.size), n + win] = 1.0
    grid = SnapshotGrid(("re", "im"), (win.size,), {"x": xw})
    return grid, np.concatenate([ww, ww]), M


def true_system(cfg: Config) -> TrueSystem:
    """The exact sampled system (for oracle Kalman filters, the LQG reference of §6, tests).

    The forcing matrix has one column per noise sub-step, scaled so that
    the driving noise has unit variance: B_w = B_d * sqrt(W / h). ``G`` is the
    absolute sensor-noise variance, ``solver.sensor_noise`` times the stationary
    variance of the noise-free s (:func:`noise_response`). The actuator
    column B_u = int_0^dt exp(A tau) b_u dtau is that of a signal u(n) held over
    each sampling interval (zero-order hold), b_u the Gaussian at ``x_u``.
    """
    validate(cfg)
    d = _discrete(_key(cfg))
    h = cfg.dt / cfg.n_sub
    _, weights, M = snapshot_layout(cfg)
    G = cfg.sensor_noise * noise_response(cfg).sensor_variance if cfg.sensor_noise > 0 else 0.0
    return TrueSystem(
        A=d["A_d"],
        B_w=d["B_d"] * np.sqrt(cfg.W / h),
        C_s=d["C_s"][None, :],
        C_sensors={"cp": d["C_cp"][None, :]},
        M_snap=M,
        W=1.0,
        G=float(G),
        B_u=d["B_u"][:, None],
        snap_weights=weights,
    )


def noise_response(cfg: Config, *, data_dir: Path | None = None, progress: bool = False,
                   tol: float = 1e-12) -> NoiseResponse:
    """Responses of s, cp and the snapshots to a unit pulse of each noise sub-step (for the oracles).

    Lags 0..K with K the first lag where the state response has fallen below ``tol`` of its
    peak (the system is globally stable); lag 0 is zero. ``data_dir`` and ``progress`` are
    accepted for the solver interface (nothing is cached: this takes a fraction of a second).
    """
    validate(cfg)
    d = _discrete(_key(cfg))
    h = cfg.dt / cfg.n_sub
    A, X = d["A_d"], d["B_d"] * np.sqrt(cfg.W / h)
    _, _, M = snapshot_layout(cfg)
    C_s, C_cp = d["C_s"], d["C_cp"]
    hs, hcp, snaps = [np.zeros(X.shape[1])], [np.zeros(X.shape[1])], [np.zeros((X.shape[1], M.shape[0]))]
    peak = 0.0
    for _ in range(200000):
        hs.append(C_s @ X)
        hcp.append(C_cp @ X)
        snaps.append((M @ X).T)
        size = float(np.abs(X).max())
        peak = max(peak, size)
        if size <= tol * peak:  # also ends a W = 0 system at once
            break
        X = A @ X
    snap = np.stack(snaps, axis=1)  # (n_w, K+1, n_space)
    h_s = np.stack(hs, axis=1)
    return NoiseResponse(h_s, tuple(snap), 1.0, {"s": h_s, "cp": np.stack(hcp, axis=1)}, spinup=0)  # from rest


def _actuator_signal(u: np.ndarray | None, n_time: int) -> np.ndarray | None:
    if u is None:
        return None
    u = np.asarray(u, dtype=float)
    if u.shape != (n_time,):
        raise ValueError(f"the actuator signal u has shape {u.shape}, expected ({n_time},) (one value per sample)")
    return u


def simulate(
    cfg: Config,
    *,
    n_time: int,
    rng: np.random.Generator,
    path: Path,
    progress: bool = True,
    u: np.ndarray | None = None,
) -> None:
    """Simulate from rest for ``n_time`` samples and write the dataset at ``path``.

    ``u`` (n_time,), optional: the actuator signal u(n), held over [n dt, (n+1) dt)
    (§6 of [1]); it is stored as the signal ``u``. The generator is consumed
    the same way with or without it.
    """
    validate(cfg)
    u = _actuator_signal(u, n_time)
    sys = true_system(dataclasses.replace(cfg, sensor_noise=0.0))
    grid, weights, M = snapshot_layout(cfg)
    n_state = sys.A.shape[0]
    # the process noise; the sensor noise (solver.sensor_noise) is added after simulation, by the pipeline
    w = rng.standard_normal((cfg.n_sub, n_time))
    forcing = sys.B_w @ w  # (n_state, n_time): x(n+1) = A x(n) + forcing[:, n]
    if u is not None:
        forcing += sys.B_u @ u[None, :]
    X = np.empty((n_state, n_time))
    x = np.zeros(n_state)
    A = sys.A
    for k in range(n_time):
        X[:, k] = x
        x = A @ x + forcing[:, k]
    s = sys.C_s @ X
    cp = sys.C_sensors["cp"] @ X
    win = _discrete(_key(cfg))["win"]
    n = n_state // 2
    sel = np.concatenate([win, n + win])
    ops = {
        "s": sys.C_s[0, sel],
        "cp": sys.C_sensors["cp"][0, sel],
    }
    # the sensors are functionals of the snapshot vector only if their kernels
    # are negligible outside the window
    for name, C in (("s", sys.C_s[0]), ("cp", sys.C_sensors["cp"][0])):
        outside = np.abs(np.delete(C, sel)).sum()
        if outside > 1e-8 * np.abs(C).sum():
            ops.pop(name)
    meta = dict(
        solver="ginzburg_landau",
        dt=cfg.dt,
        units="nondimensional (Ginzburg–Landau time and length)",
        n_state=n_state,
    )
    signals = {"t": cfg.dt * np.arange(n_time), "s": s[0], "cp": cp[0]}
    if u is not None:
        signals["u"] = u
    with DatasetWriter(
        path,
        n_time=n_time,
        grid=grid,
        weights=weights,
        signal_names=tuple(k for k in signals if k not in ("t", "s")),
        sensor_ops=ops,
        meta=meta,
    ) as out:
        out.write(
            0,
            (M @ X).T.astype(np.float32),
            signals,
        )


def actuator_response(cfg: Config, *, cache_dir: Path | None = None, progress: bool = True) -> InputResponse:
    """Response of the snapshots, ``s`` and ``cp`` to a unit actuator pulse held on [0, dt).

    h(0) = 0 and h(k) = M A^(k-1) B_u for k = 1..K, K = ``impulse_time / dt`` (exact;
    ``cache_dir`` and ``progress`` are accepted for the solver interface and unused).
    """
    validate(cfg)
    sys = true_system(cfg)
    K = int(round(cfg.impulse_time / cfg.dt))
    X = np.zeros((sys.A.shape[0], K + 1))
    x = sys.B_u[:, 0].copy()
    for k in range(1, K + 1):
        X[:, k] = x
        x = sys.A @ x
    return InputResponse(snapshots=(sys.M_snap @ X).T, dt=cfg.dt,
                         signals={"s": (sys.C_s @ X)[0], "cp": (sys.C_sensors["cp"] @ X)[0]})


def simulate_closed_loop(cfg: Config, controller, *, n_time: int, rng: np.random.Generator,
                         progress: bool = True) -> dict[str, np.ndarray]:
    """Direct stepping of the sampled system with the actuator driven by ``controller`` (§6 of [1]).

    At each sample n the sensors are measured (``s`` with its noise g), then
    u(n) = ``controller(n, history)`` is held over [n dt, (n+1) dt) together with the noise;
    ``history`` maps ``t``, ``s``, ``cp`` (samples 0..n) and ``u`` (0..n-1) to read-only arrays.
    The generator is consumed as by :func:`simulate` (the same w and g for the same seed).

    Returns
    -------
    dict name -> ndarray
        ``t``, ``s``, ``cp``, ``u``, ``energy`` (n_time,) and ``snapshots`` (n_time, n_space).
    """
    validate(cfg)
    sys = true_system(cfg)
    _, weights, M = snapshot_layout(cfg)
    w = rng.standard_normal((cfg.n_sub, n_time))
    g = rng.standard_normal(n_time) * np.sqrt(sys.G)  # G = solver.sensor_noise * var(s)
    forcing = sys.B_w @ w
    b_u = sys.B_u[:, 0]
    t = cfg.dt * np.arange(n_time)
    s, cp, u = np.zeros(n_time), np.zeros(n_time), np.zeros(n_time)
    snaps = np.zeros((n_time, M.shape[0]))
    x = np.zeros(sys.A.shape[0])
    for n in range(n_time):
        s[n] = sys.C_s[0] @ x + g[n]
        cp[n] = sys.C_sensors["cp"][0] @ x
        snaps[n] = M @ x
        hist = {"t": t[: n + 1], "s": s[: n + 1], "cp": cp[: n + 1], "u": u[:n]}
        for a in hist.values():
            a.flags.writeable = False
        u[n] = float(controller(n, hist))
        x = sys.A @ x + forcing[:, n] + b_u * u[n]
    return {"t": t, "s": s, "cp": cp, "u": u, "energy": snaps**2 @ weights, "snapshots": snaps}


# ---- the full state (capability ``full_state``: the Galerkin model of §3 of [1]) ----------------------------


def full_operator(cfg: Config) -> tuple[FullSystem, dict]:
    """The Ginzburg–Landau operator as a :class:`~dynobs.sources.base.FullSystem` (the Galerkin model of §3).

    Returns the system and ``{"A": real operator (n, n), "true": TrueSystem}``.
    """
    op = build_operator(cfg)
    ts = true_system(cfg)
    n = op.x.size
    A = np.block([[op.A.real, -op.A.imag], [op.A.imag, op.A.real]])  # acting on (Re q, Im q)
    f = np.concatenate([np.exp(-(((op.x - cfg.x_w) / cfg.sigma_w) ** 2)), np.zeros(n)])
    h = cfg.dt / cfg.n_sub
    full = FullSystem(
        n=2 * n, apply_A=lambda X: A @ X, f=f, Q=sp.identity(2 * n, format="csr"),
        weights=np.concatenate([op.weights, op.weights]), C_s=ts.C_s, M_snap=ts.M_snap,
        dt=float(cfg.dt), n_sub=int(cfg.n_sub), noise_var=float(cfg.W) / h, G=float(ts.G),
    )
    return full, {"A": A, "true": ts}


def full_impulse(cfg: Config, full: FullSystem, A: np.ndarray, length: float) -> np.ndarray:
    """Exact sampled response to a unit w held on [0, dt): h(0) = 0,
    h(1) = int_0^dt exp(A tau) dtau f, h(k+1) = exp(A dt) h(k); returns (n, K+1)."""
    K = int(round(length / cfg.dt))
    n = full.n
    aug = np.zeros((n + 1, n + 1))
    aug[:n, :n], aug[:n, n] = A * cfg.dt, full.f * cfg.dt
    E = sla.expm(aug)
    X = np.zeros((n, K + 1))
    X[:, 1] = E[:n, n]
    for k in range(2, K + 1):
        X[:, k] = E[:n, :n] @ X[:, k - 1]
    return X


def full_system(cfg: Config, *, cache_dir: Path | None = None, progress: bool = False,
                length: float | None = None) -> tuple[FullSystem, np.ndarray, dict]:
    """The full system and its impulse response of w over the whole domain, (n, K+1), ``length``
    time units long (default 200 dt); the extras hold ``"A"`` and the ``"true"`` system.
    ``cache_dir`` and ``progress`` are accepted for the source interface (nothing is cached)."""
    full, extra = full_operator(cfg)
    return full, full_impulse(cfg, full, extra["A"], 200 * cfg.dt if length is None else length), extra
