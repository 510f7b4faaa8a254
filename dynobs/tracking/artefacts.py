"""What each task leaves in its run directory: figures, the Rerun recording, the report.

Called by :mod:`dynobs.run` with a task's result; the numerics never call it.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import TYPE_CHECKING

from dynobs.data.cache import write_json_atomic

from . import figures as F
from . import recordings
from .report import observer_numbers, stability_numbers, sweep_numbers, write_report

if TYPE_CHECKING:
    import pandas as pd

    from dynobs.config import RunConfig
    from dynobs.pipeline import ObserverResult, StabilityResult, VerifyResult

log = logging.getLogger(__name__)


def write_observer_artefacts(cfg: RunConfig, res: ObserverResult, run_dir: Path) -> None:
    """Figures 5-9, 11, 12, ``run.rrd`` and ``report.md`` of an observer run."""
    from .figures import observer as fo

    if cfg.tracking.figures:
        learn, test, pr, v = res.learn, res.test, res.pod, res.validation
        sec = res.plan.section
        n0 = v.n0
        F.save(fo.fig5_pod_eigenvalues(pr.pod.eigenvalues, pr.pod.energy_fraction(10)),
               run_dir / "fig05_pod_eigenvalues.png")
        F.save(fo.fig6_spectrum(learn.s[sec], learn.dt), run_dir / "fig06_spectrum_s.png")
        F.save(fo.fig7_learning(learn.t[sec], learn.s[sec], pr.Y_learn[:, sec]), run_dir / "fig07_learning_data.png")
        F.save(fo.fig8_validation(test.t[n0:], test.s[n0:], v.E[n0:], v.E_est[n0:], v.Y_true[:, n0:],
                                  v.Y_est[:, n0:], v.cp_true[n0:], v.cp_est[n0:], cfg.validation.window),
               run_dir / "fig08_validation.png")
        if res.fields:
            F.save(fo.fig9_fields(learn.grid, [f[0] for f in res.fields], [f[1] for f in res.fields],
                                  [f[2] for f in res.fields]), run_dir / "fig09_fields.png")
        se = res.sensor_error
        F.save(fo.fig11_sensor_error(se.modes, se.lstsq, se.exact), run_dir / "fig11_sensor_error.png")
        from dynobs.solver import get_solver

        x_s = get_solver(cfg.solver.name).input_sensor_x(cfg.solver)
        F.save(fo.fig12_mode_energy(learn.grid, pr.pod.weights, pr.pod.modes, [1, 10, 22, 24], x_s),
               run_dir / "fig12_mode_energy.png")
    if cfg.tracking.rerun:
        ident = recordings.run_identity(run_dir, "observer", cfg.solver.name)
        recordings.observer_recording(cfg, res, run_dir / "run.rrd", ident)
    write_report(run_dir / "report.md", observer_numbers(res.metrics, "this run"), title=run_dir.name,
                 solver_name=cfg.solver.name, figures=sorted(run_dir.glob("fig*.png")))


def write_stability_artefacts(cfg: RunConfig, res: StabilityResult, run_dir: Path) -> None:
    """Figures 2 and 3, the neutral curve as JSON, ``run.rrd`` and ``report.md``."""
    from .figures.stability import plot_dispersion, plot_neutral_curve

    a = res.analysis
    if cfg.tracking.figures:
        F.save(plot_neutral_curve(a), run_dir / "fig02_neutral_curve.png")
        F.save(plot_dispersion(a), run_dir / "fig03_dispersion.png")
    write_json_atomic(run_dir / "neutral_curve.json", {
        "x": a.x.tolist(), "re_local": a.re_local.tolist(),
        "omega_lo": a.omega_lo_curve.tolist(), "omega_hi": a.omega_hi_curve.tolist(),
    })
    if cfg.tracking.rerun:
        recordings.stability_recording(res, run_dir / "run.rrd", recordings.run_identity(run_dir, "stability"))
    write_report(run_dir / "report.md", stability_numbers(res.metrics, "this run"), title=run_dir.name,
                 figures=sorted(run_dir.glob("fig*.png")))


def write_verify_artefacts(cfg: RunConfig, res: VerifyResult, run_dir: Path) -> None:
    """The verification figures and ``run.rrd``."""
    from .figures.stability import plot_verification

    if cfg.tracking.figures:
        for name, fig in plot_verification(res.result).items():
            F.save(fig, run_dir / f"verify_{name}.png")
    if cfg.tracking.rerun:
        recordings.verify_recording(res, run_dir / "run.rrd", recordings.run_identity(run_dir, "verify_solver"))


def write_sweep_artefacts(sweep_dir: Path, df: pd.DataFrame, summary: pd.DataFrame, keys: list[str]) -> None:
    """The sweep's figure (Figure 10 for N_snap or k) and ``sweep.rrd``."""
    from .figures.sweeps import plot_fig10

    if len(keys) == 1 and "fit_energy_mean" in summary and summary["fit_energy_mean"].notna().any():
        name = keys[0].split(".")[-1]
        F.save(plot_fig10(summary, keys[0]), sweep_dir / f"fig10_{name}.png")
    ident = recordings.Identity(recordings.sweep_application_id(sweep_dir), f"sweep-{sweep_dir.name}",
                                f"sweep {sweep_dir.name}", {"sweep_dir": str(sweep_dir), "swept": " ".join(keys)})
    try:
        recordings.sweep_recording(sweep_dir / "sweep.rrd", df, summary, keys, ident)
    except Exception as exc:  # the recording is a view of the summary; never lose the summary for it
        log.warning("could not write %s: %s", sweep_dir / "sweep.rrd", exc)


def report_numbers_of_sweep(summary: pd.DataFrame, keys: list[str], source: str) -> dict:
    """Figure 10's numbers of a sweep, for the paper report."""
    out: dict = {}
    for key in keys:
        out.update(sweep_numbers(summary, key, source))
    return out


__all__ = ["write_observer_artefacts", "write_stability_artefacts", "write_verify_artefacts",
           "write_sweep_artefacts", "report_numbers_of_sweep"]


# ---- §6: the control task ------------------------------------------------------------------------------


def write_control_artefacts(cfg: RunConfig, res, run_dir: Path) -> None:
    """Figure 16, the fields open vs closed loop, ``run.rrd`` and ``report.md`` of a control run."""
    from .figures import control as fc
    from .report import control_numbers

    if cfg.tracking.figures:
        ref = res.reference
        F.save(fc.fig16_control(res.t, res.E_open, res.closed.E, res.closed.u, res.closed.s, res.cp_open,
                                res.closed.cp, cfg.validation.window, objective=cfg.control.objective,
                                E_reference=None if ref is None else ref.E,
                                cp_reference=None if ref is None else ref.cp),
               run_dir / "fig16_control.png")
        if res.fields:
            F.save(fc.control_fields(res.window.grid, [f[0] for f in res.fields], [f[1] for f in res.fields],
                                     [f[2] for f in res.fields]), run_dir / "fig16_fields.png")
    if cfg.tracking.rerun:
        recordings.control_recording(cfg, res, run_dir / "run.rrd", recordings.run_identity(run_dir, "control"))
    write_report(run_dir / "report.md", control_numbers(res.metrics, "this run"), title=run_dir.name,
                 solver_name=cfg.solver.name, figures=sorted(run_dir.glob("fig*.png")))
