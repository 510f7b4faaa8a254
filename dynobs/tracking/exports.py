"""From a task's result to ``observer.nc`` / ``controller.nc`` (the layout of :mod:`dynobs.export.format`).

Called by :mod:`dynobs.tracking.artefacts` after every observer and control run.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from dynobs.sources import get_source

from dynobs.export import format as fmt
from dynobs.version import UNKNOWN_VERSION, __version__

if TYPE_CHECKING:
    from dynobs.config import RunConfig
    from dynobs.tasks.observer import ObserverResult
    from dynobs.tasks.control import ControlResult


def config_yaml(cfg: RunConfig) -> str:
    """The run's typed config as YAML text (that of ``OmegaConf.structured(cfg)``, without
    validating the checked config against its schema again)."""
    from omegaconf import OmegaConf

    return OmegaConf.to_yaml(dataclasses.asdict(cfg))


def _common_attrs(cfg: RunConfig, units: str) -> dict:
    v = "" if __version__ == UNKNOWN_VERSION else __version__  # "": dynobs imported uninstalled
    return {"config": config_yaml(cfg), "config_format": "yaml", "solver": cfg.solver.name, "units": units,
            "dynobs_version": v}


def observer_contents(cfg: RunConfig, res: ObserverResult) -> fmt.Contents:
    """The observer (4.3) of an observer run, its POD basis on the dataset's grid (unless
    ``tracking.observer_modes=false``) and provenance."""
    o, learn = res.observer, res.learn
    x_s = get_source(cfg.solver.name).input_sensor_x(cfg.solver)
    basis = (fmt.Basis.from_grid(res.pod.pod.modes, learn.weights, learn.grid, res.pod.pod.eigenvalues)
             if cfg.tracking.observer_modes else None)
    attrs = {**_common_attrs(cfg, str(learn.meta.get("units", ""))),
             "learn_content_id": learn.content_id, "test_content_id": res.test.content_id,
             "fit_energy": float(res.metrics.get("fit_energy", np.nan))}
    return fmt.Contents(fmt.OBSERVER_FORMAT, {"A_s": o.A_s, "L": o.L, "C": o.C, "C_exact": o.C_exact, "A_w": o.A_w},
                        basis, float(res.plan.dt), {"sensor": ["s"]}, np.array([x_s]), attrs)


def controller_contents(cfg: RunConfig, res: ControlResult) -> fmt.Contents:
    """The controller (6.1) with its LQR gain K of a control run, its POD basis on the control window
    (unless ``tracking.observer_modes=false``)."""
    cm = res.cmodel
    x_s = get_source(cfg.solver.name).input_sensor_x(cfg.solver)
    basis = (fmt.Basis.from_grid(res.pod.pod.modes, res.window.weights, res.window.grid, res.pod.pod.eigenvalues)
             if cfg.tracking.observer_modes else None)
    attrs = {**_common_attrs(cfg, str(res.test.meta.get("units", ""))),
             "test_content_id": res.test.content_id, "objective": cfg.control.objective,
             "design": cfg.control.design, "weight": float(cfg.control.weight), "n0": int(res.n0)}
    mats = {"A_s": cm.A_s, "L": cm.L, "B_u": cm.B_u, "K": res.lqr.K, "C": cm.C, "C_p": cm.C_p, "A_w": cm.A_w}
    return fmt.Contents(fmt.CONTROLLER_FORMAT, mats, basis, float(res.plan.dt),
                        {"sensor": ["s"], "actuator": ["u"], "downstream": ["cp"]}, np.array([x_s]), attrs)


def write_observer_file(cfg: RunConfig, res: ObserverResult, run_dir: Path) -> Path:
    """Write ``observer.nc`` into ``run_dir`` (atomically)."""
    return fmt.write(observer_contents(cfg, res), Path(run_dir) / fmt.OBSERVER_FILE)


def write_controller_file(cfg: RunConfig, res: ControlResult, run_dir: Path) -> Path:
    """Write ``controller.nc`` into ``run_dir`` (atomically)."""
    return fmt.write(controller_contents(cfg, res), Path(run_dir) / fmt.CONTROLLER_FILE)
