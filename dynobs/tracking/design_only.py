"""What a control run on a recorded flow leaves in its run directory: the design only (§6 of [1]).

``controller.nc`` as the closed-loop mode writes it (:mod:`dynobs.tracking.exports`), the
recording of the testing record against the observer (6.1)
(:mod:`dynobs.tracking.recordings.control_design`) and ``report.md``, whose note says that
the loop was not closed and what for. No Figure 16: it shows a closed loop.

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from . import recordings
from .exports import write_controller_file
from .recordings.control_design import control_design_recording
from .report import control_numbers, write_report

if TYPE_CHECKING:
    from dynobs.config import RunConfig
    from dynobs.tasks.control_record import ControlDesignResult


def write_control_design_artefacts(cfg: RunConfig, res: ControlDesignResult, run_dir: Path) -> None:
    """``controller.nc``, ``run.rrd`` and ``report.md`` of a design-only control run."""
    write_controller_file(cfg, res, run_dir)
    if cfg.tracking.rerun:
        control_design_recording(cfg, res, run_dir / "run.rrd", recordings.run_identity(run_dir, "control"))
    m = res.metrics
    fit = "fit_energy_both" if res.forced else "fit_energy"
    notes = [f"Control on a recorded flow, design only: the controller (6.1) with its LQR gain is in "
             f"controller.nc; FIT of the energy of (6.1) on the testing record ({fit}) {m.get(fit):.4f} %.",
             "", f"Not evaluated: {m.get('not_evaluated_why', '')}."]
    write_report(run_dir / "report.md", control_numbers(m, "this run"), title=run_dir.name,
                 solver_name=cfg.solver.name, figures=sorted(run_dir.glob("fig*.png")), notes=notes)
