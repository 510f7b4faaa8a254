"""Runs of the LNS beyond the open-loop datasets: the closed loop and the actuator's response
(§6 of [1]; the impulse responses themselves are in :mod:`.responses`).

Direct time stepping with the Crank--Nicolson stepper of :mod:`.stepper`; the noise is drawn
as by :func:`dynobs.solver.blasius.run.simulate` (same w and g for the same seed), and the
cached responses are sealed cache entries like the solver's other impulse responses.

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from dynobs.data import DatasetWriter
from dynobs.progress import progress as progress_bar
from dynobs.sources.base import InputResponse

from .config import Config, validate
from .operators import BlasiusSystem, build_system
from .responses import impulse_cache_dir as _impulse_cache_dir
from .responses import impulse_response
from .run import _dataset_meta, _sha, draw_noise
from .stepper import CrankNicolson

log = logging.getLogger(__name__)


# ---------------------------------------------------------------------------
# closed loop (section 6 of [1])
# ---------------------------------------------------------------------------

Controller = Callable[[int, Mapping[str, NDArray]], float]


def simulate_closed_loop(cfg: Config, controller: Controller, *, n_time: int,
                         rng: np.random.Generator, path: Path | str | None = None,
                         progress: bool = True, system: BlasiusSystem | None = None,
                         stepper: CrankNicolson | None = None) -> dict[str, NDArray]:
    """Direct simulation with the actuator B_u driven by ``controller`` (section 6 of [1]).

    At each sampling instant n the sensors are measured (``s`` with noise g) and
    u(n) = ``controller(n, history)`` is held over [n dt, (n+1) dt), together with
    w(n). ``history`` maps ``"t"``, every sensor name and ``"u"`` to arrays of the
    samples 0..n (for ``"u"``: 0..n-1), read-only views.

    Parameters
    ----------
    cfg : Config
    controller : callable (n, history) -> float
    n_time : int
    rng : numpy.random.Generator
        Consumed exactly as by :func:`simulate` (same w, g for the same seed).
    path : path, optional
        If given, the run is also written as a dataset (signal ``u`` added). Closed
        loops are not checkpointed: the controller owns its state.
    progress : bool
    system, stepper : optional prebuilt objects for ``cfg``.

    Returns
    -------
    dict name -> (n_time,) ndarray
        ``t``, every sensor, ``u`` and the window energy ``energy`` = <V, V>.
    """
    validate(cfg)
    system = system or build_system(cfg)
    G = 0.0
    if cfg.sensor_noise > 0:
        ir = impulse_response(system, cache_dir=None if path is None else _impulse_cache_dir(cfg, Path(path)),
                              progress=progress)
        G = cfg.sensor_noise * float(cfg.W * np.sum(ir.signals[0] ** 2))  # sensor_noise * var(s)
    w, g, n_spin = draw_noise(cfg, n_time, rng, G)
    gp = system.grid
    cn = stepper or CrankNicolson(system, gp.dt_internal)
    names = system.sensor_names
    sig = np.zeros((len(names), n_time))
    u = np.zeros(n_time)
    energy = np.zeros(n_time)
    t = cfg.dt * np.arange(n_time)
    psi = np.zeros(system.n)
    for m in range(n_spin):
        psi = cn.advance(psi, gp.substeps, system.F_w * w[m])
    writer = None
    if path is not None:
        meta = _dataset_meta(cfg, system, dict(method="direct-closed-loop", noise_sha=_sha(w, g)))
        writer = DatasetWriter(Path(path), n_time=n_time, grid=system.snap_grid,
                               weights=system.snap_weights, signal_names=names[1:] + ("u",),
                               sensor_ops=system.snap_ops, meta=meta)
    try:
        bar = progress_bar(n_time, "closed loop", unit="sample", enabled=progress)
        for n in range(n_time):
            bar.update(1)
            sig[:, n] = system.sensors(psi)
            sig[0, n] += g[n]
            snap = system.snapshot(psi)
            energy[n] = float(system.snap_weights @ snap**2)
            if writer is not None:
                writer.snapshots[n] = snap
            hist = {"t": t[: n + 1], "u": u[:n]}
            hist.update({nm: sig[j, : n + 1] for j, nm in enumerate(names)})
            for a in hist.values():
                a.flags.writeable = False
            u[n] = float(controller(n, hist))
            psi = cn.advance(psi, gp.substeps, system.F_w * w[n_spin + n] + system.B_u * u[n])
        bar.close()
        out = {"t": t, **{nm: sig[j] for j, nm in enumerate(names)}, "u": u, "energy": energy}
        if writer is not None:
            writer.write(0, writer.snapshots[:n_time], out)
            writer.commit()
    except BaseException:
        if writer is not None:
            import shutil
            shutil.rmtree(writer.partial, ignore_errors=True)
        raise
    return out


# ---------------------------------------------------------------------------
# the actuator's response (solver interface of section 6)
# ---------------------------------------------------------------------------

def actuator_response(cfg: Config, *, cache_dir: Path | str | None = None, progress: bool = True,
                      system: BlasiusSystem | None = None) -> InputResponse:
    """Response of snapshots, ``s`` and ``cp`` to a unit actuator pulse held on [0, dt) (solver interface).

    ``cache_dir`` is the datasets directory: the response is cached where
    :func:`simulate` caches the impulse responses (``solver.impulse_cache``).
    """
    validate(cfg)
    system = system or build_system(cfg)
    where = None if cache_dir is None else _impulse_cache_dir(cfg, Path(cache_dir) / "dataset")
    ir = impulse_response(system, input="u", cache_dir=where, progress=progress)
    names = system.sensor_names
    return InputResponse(ir.snapshots, {"s": ir.signals[names.index("s")], "cp": ir.signals[names.index("cp")]},
                         cfg.dt)
