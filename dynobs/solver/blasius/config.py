"""Configuration of the Blasius boundary-layer solver (``solver=blasius``).

Every field is a primitive, a list or a nested dataclass, so that :class:`Config`
serves as the Hydra structured-config schema of ``conf/solver/blasius.yaml``.
Grid-dependent numbers left at ``None`` are taken from the preset named by
``grid`` (:data:`GRID_PRESETS`); :func:`resolve_grid` returns the effective values.

Forcing and actuator
--------------------
[1] gives the noise source only as "a two-dimensional Gaussian centred at
(x_w, y_w) = (50, 0.95) of spread (sigma_x, sigma_y) and amplitude A". We take the
spreads sigma_x = 4, sigma_y = 0.25 of the Blasius input-output and control studies
of Bagheri, Brandt & Henningson (J. Fluid Mech. 620, 2009) and Semeraro, Bagheri,
Brandt & Henningson (J. Fluid Mech. 677, 2011), and their divergence-free
("solenoidal") shape, the curl of a Gaussian (see
:func:`dynobs.solver.blasius.operators.gaussian_force`). A = 1 and W = 1: the
equations are linear, so A and W only scale the data. The actuator of section 6
of [1] at (x_u, y_u) = (250, 1) has the same shape.

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014), "A dynamic observer to
    capture and control perturbation energy in noise amplifiers".
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Optional

from dynobs.checks import require_finite
from dynobs.sources.base import array_signal_names

#: Grid presets. ``dx``: streamwise step (6th-order central differences);
#: ``ny``: Chebyshev--Gauss--Lobatto points in y (mapped, half below y_half);
#: ``dt_internal``: Crank--Nicolson step; ``hyperviscosity``: coefficient eps of the
#: x-hyperviscosity eps*dx^3 (see operators); ``impulse_time``: length of the
#: stored impulse response of the fast path.
GRID_PRESETS: dict[str, dict[str, float]] = {
    "tiny": dict(dx=10.0, ny=16, dt_internal=1.0, hyperviscosity=0.05, impulse_time=1500.0),
    "quick": dict(dx=2.0, ny=60, dt_internal=1.0, hyperviscosity=0.0, impulse_time=3500.0),
    "paper": dict(dx=1.0, ny=60, dt_internal=0.5, hyperviscosity=0.0, impulse_time=3500.0),
    "fine": dict(dx=0.5, ny=80, dt_internal=0.25, hyperviscosity=0.0, impulse_time=3500.0),
}

METHODS = ("impulse", "direct")
FORCE_KINDS = ("solenoidal", "normal", "streamwise")


@dataclass
class GaussianForceConfig:
    """A Gaussian volume force F(x, y) (noise source F_w or actuator B_u).

    ``kind``: ``"solenoidal"`` (curl of a Gaussian streamfunction, Bagheri et al.
    2009), ``"normal"`` (F = (0, g)) or ``"streamwise"`` (F = (g, 0)), with
    g = amplitude * exp(-((x-x)/sigma_x)^2 - ((y-y)/sigma_y)^2).
    """

    x: float = 50.0  #: centre, streamwise
    y: float = 0.95  #: centre, wall-normal
    sigma_x: float = 4.0  #: streamwise width
    sigma_y: float = 0.25  #: wall-normal width
    amplitude: float = 1.0  #: amplitude of g
    kind: str = "solenoidal"  #: solenoidal | normal | streamwise


@dataclass
class WallSensorConfig:
    """Wall-shear sensor of Eq. (2.3) of [1]: int_x^{x+width} du/dy|_{y=0} dx."""

    x: float = 200.0  #: upstream end of the sensor
    width: float = 0.5  #: streamwise length integrated over


@dataclass
class SensorArrayConfig:
    """``n`` equispaced wall-shear sensors from ``x_start`` to ``x_end`` (LSE, section 5.2).

    Signals are named ``lse{n}_{x_start}_{x_end}_{k:02d}``, k = 0..n-1.
    """

    n: int = 10  #: sensors in the array
    x_start: float = 500.0  #: first sensor
    x_end: float = 950.0  #: last sensor


def _default_arrays() -> list[SensorArrayConfig]:
    return [
        SensorArrayConfig(10, 500.0, 950.0),
        SensorArrayConfig(17, 150.0, 950.0),
        SensorArrayConfig(10, 150.0, 600.0),
        SensorArrayConfig(2, 150.0, 950.0),
    ]


@dataclass
class SnapshotConfig:
    """Snapshot window Omega_snap = (x_min, x_max) x (y_min, y_max) and subsampling."""

    x_min: float = 150.0  #: window, streamwise start
    x_max: float = 950.0  #: window, streamwise end
    y_min: float = 0.0  #: window, wall-normal start
    y_max: float = 40.0  #: window, wall-normal end
    stride_x: int = 1  #: keep every stride_x-th grid point in x


@dataclass
class FringeConfig:
    """Sponge after the physical domain: -lambda(x) * vorticity, lambda rising smoothly
    (Nordström step) from 0 at ``start`` to ``strength`` at ``start + rise``, held to
    ``start + length`` (the end of the computational domain)."""

    start: float = 1000.0  #: where the fringe starts
    length: float = 100.0  #: its length (to the end of the computational domain)
    rise: float = 60.0  #: length over which lambda rises from 0 to strength
    strength: float = 0.2  #: the largest lambda


@dataclass
class Config:
    """Linearised Navier--Stokes of the Blasius boundary layer, section 2 of [1].

    Attributes
    ----------
    name : str
        Solver name, ``"blasius"``.
    dt : float
        Sampling interval of sensors and snapshots (Delta t = 5 in [1]); the noise w
        is held constant over each sampling interval (zero-order hold), so the data
        do not depend on ``dt_internal`` and the sampled system is exactly Eq. (3.2a).
    grid : str
        Preset (``tiny``, ``quick``, ``paper``, ``fine``) for the ``None`` fields below.
    re : float
        Re_{delta_0*} at the inlet (1000).
    x_length, y_max : float
        Physical domain (0, x_length) x (0, y_max).
    y_half : float
        Half of the Chebyshev points lie below y_half.
    dx, ny, dt_internal, hyperviscosity, impulse_time : float or None
        Grid step, Chebyshev points, time step, x-hyperviscosity coefficient and
        impulse-response length; ``None`` takes the preset value.
    fringe : FringeConfig
    forcing : GaussianForceConfig
        Noise source F_w (centre (50, 0.95) of [1]).
    W : float
        Variance of w(n).
    sensor_noise : float
        G / var(s): the variance of the white sensor noise g(n) of Eq. (3.4a) of [1] relative
        to the stationary variance of the noise-free s. Open-loop datasets are simulated
        noise-free and g is added afterwards by the pipeline (so the cached dataset does not
        depend on it); a closed loop adds it inside the loop.
    sensor_noise_seed : int
        Seed of the sensor-noise generator (combined with the run's data seed).
    sensor_s, sensor_cp : WallSensorConfig
        Input sensor s (x = 200) and downstream sensor c_p (x = 600), width 0.5.
    sensor_arrays : list of SensorArrayConfig
        LSE arrays of section 5.2.
    array_width : float
        Width of each array sensor.
    snapshot : SnapshotConfig
    actuator : GaussianForceConfig
        B_u of section 6 (centre (250, 1)).
    method : str
        ``"impulse"`` (one impulse response + FFT convolution; exact for this LTI
        system up to the truncation ``impulse_time``) or ``"direct"`` (time stepping).
    t_spinup : float
        Simulate from rest at t = -t_spinup instead of t = 0 (0: from rest at t = 0).
    checkpoint_seconds : float
        Wall-clock interval between checkpoints of a long run.
    threads : int
        Threads of each Crank--Nicolson solve: 1, 2 or 0 (two where the process may use two
        cores, unless ``DYNOBS_THREADS`` says otherwise; a sweep's jobs use one). The results
        are bitwise the same.
    impulse_cache : str
        ``"auto"``: cache the impulse response next to the dataset (reused by later
        runs with the same grid); ``""``: no cache; otherwise a directory.
    """

    name: str = "blasius"
    dt: float = 5.0
    grid: str = "quick"
    re: float = 1000.0
    x_length: float = 1000.0
    y_max: float = 40.0
    y_half: float = 8.0
    dx: Optional[float] = None
    ny: Optional[int] = None
    dt_internal: Optional[float] = None
    hyperviscosity: Optional[float] = None
    impulse_time: Optional[float] = None
    fringe: FringeConfig = field(default_factory=FringeConfig)
    forcing: GaussianForceConfig = field(default_factory=GaussianForceConfig)
    W: float = 1.0
    sensor_noise: float = 0.0
    sensor_noise_seed: int = 0
    sensor_s: WallSensorConfig = field(default_factory=WallSensorConfig)
    sensor_cp: WallSensorConfig = field(default_factory=lambda: WallSensorConfig(x=600.0))
    sensor_arrays: list[SensorArrayConfig] = field(default_factory=_default_arrays)
    array_width: float = 0.5
    snapshot: SnapshotConfig = field(default_factory=SnapshotConfig)
    actuator: GaussianForceConfig = field(
        default_factory=lambda: GaussianForceConfig(x=250.0, y=1.0))
    method: str = "impulse"
    t_spinup: float = 0.0
    checkpoint_seconds: float = 60.0
    threads: int = 0
    impulse_cache: str = "auto"


@dataclass(frozen=True)
class GridParams:
    """Effective grid numbers after applying the preset (see :func:`resolve_grid`)."""

    dx: float
    ny: int
    dt_internal: float
    hyperviscosity: float
    impulse_time: float
    nx: int  # number of dx intervals of [0, x_length + fringe.length]
    substeps: int  # dt / dt_internal


def resolve_grid(cfg: Config) -> GridParams:
    """Apply the preset ``cfg.grid`` to the ``None`` fields; raises like :func:`validate`."""
    if cfg.grid not in GRID_PRESETS:
        raise ValueError(f"solver.grid={cfg.grid!r} is not a preset; choose one of "
                         f"{sorted(GRID_PRESETS)}")
    p = dict(GRID_PRESETS[cfg.grid])
    for k in p:
        v = getattr(cfg, k)
        if v is not None:
            p[k] = v
    dx, dti = float(p["dx"]), float(p["dt_internal"])
    total = cfg.x_length + cfg.fringe.length
    nx = round(total / dx)
    if nx < 8 or not math.isclose(nx * dx, total, rel_tol=0, abs_tol=1e-9 * total):
        raise ValueError(f"solver.dx={dx} must divide x_length + fringe.length = {total} "
                         f"into at least 8 intervals; change solver.dx")
    sub = round(cfg.dt / dti)
    if sub < 1 or not math.isclose(sub * dti, cfg.dt, rel_tol=1e-12):
        raise ValueError(f"solver.dt_internal={dti} must divide the sampling interval "
                         f"solver.dt={cfg.dt}; change solver.dt_internal")
    return GridParams(dx=dx, ny=int(p["ny"]), dt_internal=dti,
                      hyperviscosity=float(p["hyperviscosity"]),
                      impulse_time=float(p["impulse_time"]), nx=int(nx), substeps=int(sub))


def input_sensor_x(cfg: Config) -> float:
    """Position of the input sensor s (upstream edge of its wall strip)."""
    return float(cfg.sensor_s.x)


def signal_names(cfg: Config) -> list[str]:
    """The sensor signals of a dataset: s, cp and the LSE arrays of ``solver.sensor_arrays``."""
    names = ["s", "cp"]
    for a in cfg.sensor_arrays:
        names += array_signal_names(a.n, a.x_start, a.x_end)
    return names


def sensor_words(cfg: Config) -> tuple[str, str]:
    """What the sensors s and cp are, in words: wall shear (2.3) over their strips."""
    return f"wall shear at x = {cfg.sensor_s.x:g}", f"wall shear at x = {cfg.sensor_cp.x:g}"


def snapshot_x_range(cfg: Config) -> tuple[float, float]:
    """Streamwise extent of the snapshot window (``solver.snapshot``)."""
    return float(cfg.snapshot.x_min), float(cfg.snapshot.x_max)


def validate(cfg: Config) -> None:
    """Check ``cfg`` cheaply; raise ``ValueError`` naming the ``solver.*`` key at fault."""
    if cfg.name != "blasius":
        raise ValueError(f"solver.name={cfg.name!r}, expected 'blasius'")
    require_finite(cfg, "solver")
    for key in ("dx", "dt_internal"):
        if getattr(cfg, key) is not None and getattr(cfg, key) <= 0:
            raise ValueError(f"solver.{key}={getattr(cfg, key)} must be > 0 (or null for the preset)")
    if cfg.forcing.amplitude == 0:
        raise ValueError("solver.forcing.amplitude=0 would make every datum zero; it must be non-zero")
    for key in ("dt", "re", "x_length", "y_max", "y_half", "W", "checkpoint_seconds"):
        v = getattr(cfg, key)
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ValueError(f"solver.{key}={v!r} must be a positive finite number")
    if not 0 < cfg.y_half < cfg.y_max / 2:
        raise ValueError(f"solver.y_half={cfg.y_half} must lie in (0, y_max/2={cfg.y_max / 2})")
    if not (math.isfinite(cfg.sensor_noise) and 0 <= cfg.sensor_noise <= 10):
        raise ValueError(f"solver.sensor_noise={cfg.sensor_noise} (G / var(s)) must lie in [0, 10]")
    if not 0 <= cfg.sensor_noise_seed < 2**63:
        raise ValueError(f"solver.sensor_noise_seed={cfg.sensor_noise_seed} must be an integer in [0, 2**63)")
    if cfg.t_spinup < 0:
        raise ValueError(f"solver.t_spinup={cfg.t_spinup} must be >= 0")
    if cfg.threads not in (0, 1, 2):
        raise ValueError(f"solver.threads={cfg.threads!r} must be 0 (as the cores allow), 1 or 2")
    if cfg.method not in METHODS:
        raise ValueError(f"solver.method={cfg.method!r} is unknown; choose one of {list(METHODS)}")
    g = resolve_grid(cfg)
    if g.ny < 8:
        raise ValueError(f"solver.ny={g.ny} must be >= 8")
    if g.hyperviscosity < 0:
        raise ValueError(f"solver.hyperviscosity={g.hyperviscosity} must be >= 0")
    if g.impulse_time < 10 * cfg.dt:
        raise ValueError(f"solver.impulse_time={g.impulse_time} must be >= 10*dt")
    f = cfg.fringe
    if not 0 <= f.start <= cfg.x_length + 1e-12 or f.length <= 0 or not 0 < f.rise <= f.length \
            or f.strength < 0:
        raise ValueError(f"solver.fringe={f} needs 0 <= start <= x_length, 0 < rise <= length, "
                         f"strength >= 0")
    for key in ("forcing", "actuator"):
        fc: GaussianForceConfig = getattr(cfg, key)
        if fc.kind not in FORCE_KINDS:
            raise ValueError(f"solver.{key}.kind={fc.kind!r} is unknown; choose one of "
                             f"{list(FORCE_KINDS)}")
        if fc.sigma_x <= 0 or fc.sigma_y <= 0:
            raise ValueError(f"solver.{key}.sigma_x/sigma_y must be > 0; received "
                             f"{fc.sigma_x}, {fc.sigma_y}")
        if not (0 < fc.x < cfg.x_length and 0 < fc.y < cfg.y_max):
            raise ValueError(f"solver.{key} centre ({fc.x}, {fc.y}) lies outside the domain")
    sensors = [("sensor_s", cfg.sensor_s), ("sensor_cp", cfg.sensor_cp)]
    for key, s in sensors:
        if not (s.width > 0 and 0 < s.x and s.x + s.width <= cfg.x_length):
            raise ValueError(f"solver.{key}=(x={s.x}, width={s.width}) must lie in "
                             f"(0, x_length={cfg.x_length})")
    if cfg.array_width <= 0:
        raise ValueError(f"solver.array_width={cfg.array_width} must be > 0")
    for k, a in enumerate(cfg.sensor_arrays):
        if a.n < 1 or (a.n > 1 and a.x_end <= a.x_start) or a.x_start <= 0 \
                or a.x_end + cfg.array_width > cfg.x_length:
            raise ValueError(f"solver.sensor_arrays[{k}]={a} needs n >= 1 and "
                             f"0 < x_start < x_end <= x_length - array_width")
    sn = cfg.snapshot
    if not (0 <= sn.x_min < sn.x_max <= cfg.x_length and 0 <= sn.y_min < sn.y_max <= cfg.y_max):
        raise ValueError(f"solver.snapshot.x_min/x_max/y_min/y_max=({sn.x_min}, {sn.x_max}, {sn.y_min}, "
                         f"{sn.y_max}) must satisfy 0 <= x_min < x_max <= x_length={cfg.x_length} and "
                         f"0 <= y_min < y_max <= y_max={cfg.y_max}")
    if sn.stride_x < 1:
        raise ValueError(f"solver.snapshot.stride_x={sn.stride_x} must be >= 1")


def config_dict(cfg: Config) -> dict:
    """Plain-dict form of ``cfg`` (for dataset metadata and cache keys)."""
    return dataclasses.asdict(cfg)
