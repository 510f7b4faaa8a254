"""What each task leaves in its run directory: figures, the Rerun recording, the report.

Called by :mod:`dynobs.run` with a task's result; the numerics never call it.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import TYPE_CHECKING

from dynobs.data.cache import write_json_atomic
from dynobs.sources import get_source

from . import figures as F
from . import recordings
from .describe import fixed_parameters, flow_words
from .design_only import write_control_design_artefacts
from .exports import write_controller_file, write_observer_file
from .report import observer_numbers, stability_numbers, sweep_numbers, write_report

if TYPE_CHECKING:
    import pandas as pd

    from dynobs.config import RunConfig
    from dynobs.tasks.observer import ObserverResult
    from dynobs.tasks.stability import StabilityResult
    from dynobs.tasks.verify import VerifyResult

log = logging.getLogger(__name__)


def write_observer_artefacts(cfg: RunConfig, res: ObserverResult, run_dir: Path) -> None:
    """Figures 5-9, 11, 12, ``run.rrd`` and ``report.md`` of an observer run; ``observer.nc``."""
    from .figures import observer as fo

    write_observer_file(cfg, res, run_dir)  # observer.nc (dynobs.tracking.exports)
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
        x_s = get_source(cfg.solver.name).input_sensor_x(cfg.solver)
        F.save(fo.fig12_mode_energy(learn.grid, pr.pod.weights, pr.pod.modes, [1, 10, 22, 24], x_s,
                                    "sensor s: " + flow_words(cfg.solver, cfg.solver.name).sensor_s),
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
        F.save(plot_fig10(summary, keys[0], fixed=fixed_parameters(df, keys)), sweep_dir / f"fig10_{name}.png")
    ident = recordings.Identity(recordings.sweep_application_id(sweep_dir, summary=True), f"sweep-{sweep_dir.name}",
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
    """Figure 16, the fields open vs closed loop, ``run.rrd`` and ``report.md`` of a control run; ``controller.nc``."""
    from .figures import control as fc
    from .report import control_numbers

    if not res.loop_evaluated:  # a recorded flow: the design only (dynobs.tasks.control_record)
        return write_control_design_artefacts(cfg, res, run_dir)
    write_controller_file(cfg, res, run_dir)  # controller.nc (dynobs.tracking.exports)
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


# ---- the comparison of §5 (Figures 13-15) -------------------------------------------------------------

#: columns of the comparison table shown in report.md
COMPARE_REPORT_COLUMNS = ("estimator", "kind", "layout", "n_sensors", "q", "fit_energy", "fit_y1", "fit_y10", "fit_y20", "fit_cp",
                          "fit_mse", "fit_energy_oracle", "fit_mse_oracle", "t_trans", "n_parameters", "seconds_fit")


def _compare_figures(cfg, res, run_dir: Path) -> None:
    from dynobs.validation import energy

    from .figures import compare as fc

    v0 = next(iter(res.validations.values()))
    n0 = v0.n0
    t = v0.t[n0:]
    Y = res.pod.Y_test
    k = Y.shape[0]
    truth = {"E": energy(Y)[n0:], "y1": Y[0, n0:], "y10": Y[9, n0:] if k >= 10 else None,
             "y20": Y[19, n0:] if k >= 20 else None}

    def series(names):
        out = {}
        for n in names:
            v = res.validations[n]
            out[n] = (res.configs[n].kind, {"E": v.E_est[n0:], "y1": v.Y_est[0, n0:],
                                            "y10": v.Y_est[9, n0:] if k >= 10 else None,
                                            "y20": v.Y_est[19, n0:] if k >= 20 else None})
        return out

    window = cfg.validation.window
    words = {n: fc.estimator_label(n, c.kind, c.layout, c.q) for n, c in res.configs.items()}
    f13 = res.figure_estimators(13)
    if len(f13) > 1:
        F.save(fc.fig13_galerkin(t, truth, series(f13), window, words), run_dir / "fig13_galerkin.png")
        resp = {n: (res.configs[n].kind, res.estimates[n].impulse) for n in f13 if res.estimates[n].impulse is not None}
        F.save(fc.fig13_impulse(res.plan.dt, resp, words), run_dir / "fig13_impulse_responses.png")
    f14 = res.figure_estimators(14)
    if len(f14) > 1:
        F.save(fc.fig14_lse(t, truth, series(f14), window, words), run_dir / "fig14_lse.png")
    titles = {n: fc.estimator_title(n, res.configs[n].kind, _layout_words(cfg, res.configs[n].layout, res.estimates[n]),
                                    res.configs[n].q) for n in res.estimates}
    titles["simulation"] = "simulation"
    f15 = ["simulation"] + res.figure_estimators(15)
    letters = {"simulation": "a", res.pick("observer", "s"): "b", **{res.pick("lse", lay): let for lay, let in
               (("c", "c"), ("d", "d"), ("e", "e"), ("f_caption", "f"), ("f_text", "f'"))}}
    panel = {n: f"({letters[n]}) {titles[n]}" if n in letters else titles[n] for n in titles}
    for tt, fields in res.fields:
        F.save(fc.fig15_fields(res.learn.grid, tt, {n: fields[n] for n in f15}, panel),
               run_dir / f"fig15_fields_t{tt:g}.png")
        rest = ["simulation"] + [n for n in fields if n not in f15]
        if len(rest) > 1:
            F.save(fc.fig15_fields(res.learn.grid, tt, {n: fields[n] for n in rest}, titles),
                   run_dir / f"fig15_fields_other_t{tt:g}.png")
    if res.galerkin_study:
        F.save(fc.fig_galerkin_study(res.galerkin_study), run_dir / "fig_galerkin_study.png")
    if res.q_study:
        lines = {words[n]: res.metrics.get(f"fit_energy_{n}", float("nan"))
                 for n in (res.pick("observer", "s"), res.pick("galerkin_kalman"), res.pick("true_kalman"))
                 if n is not None}
        F.save(fc.fig_q_study(res.q_study, lines), run_dir / "fig_q_study.png")


def _layout_words(cfg, layout: str, estimate=None) -> str:
    """A sensor layout in words: :data:`dynobs.lse.LAYOUTS`'s description, the sensor s with what and where it is."""
    from dynobs.lse import LAYOUTS

    if layout == "s":
        return f"s ({flow_words(cfg.solver, cfg.solver.name).sensor_s})"
    if layout in LAYOUTS:
        return LAYOUTS[layout][0]
    return " ".join(getattr(estimate, "sensors", ()) or (layout,))


def _markdown(rows: list, columns) -> list[str]:
    return recordings.records_markdown(rows, columns).splitlines()


def write_compare_artefacts(cfg: RunConfig, res, run_dir: Path) -> None:
    """§5: ``comparison.csv``/``.parquet`` (one row per estimator), the studies and the claims as tables,
    Figures 13-15 and the studies' figures, ``run.rrd`` and ``report.md`` with the §5 rows."""
    import pandas as pd

    from dynobs.lse import LAYOUTS

    from .tables import write_table

    for name, rows in (("comparison", res.table), ("galerkin_study", res.galerkin_study), ("q_study", res.q_study),
                       ("claims", res.claims)):
        if rows:
            write_table(pd.DataFrame(rows), run_dir / name)
    if cfg.tracking.figures:
        _compare_figures(cfg, res, run_dir)
    if cfg.tracking.rerun:
        recordings.compare_recording(cfg, res, run_dir / "run.rrd", recordings.run_identity(run_dir, "compare"))
    m = res.metrics
    obs_name = res.pick("observer", "s")
    numbers = {}
    if obs_name is not None:
        numbers = observer_numbers({"pod_energy_10": m.get("pod_energy_10"), "fit_energy": m[f"fit_energy_{obs_name}"],
                                    "t_trans": m[f"t_trans_{obs_name}"]}, f"estimator {obs_name} of this run")
    err = [c for c in res.table[0] if c.startswith("field_error_")] if res.table else []
    notes = ["## §5: the identified observer against its rivals (this run)", "",
             "Every estimator on the same testing run and the same POD basis (the observer's, k = "
             f"{res.pod.Y_test.shape[0]}); FITs by Eq. (4.9) over the validation window; field error = "
             "||V - V_e|| / ||V|| on the snapshot window (projection floor "
             + ", ".join(f"{m.get('field_error_projection_' + c[12:], float('nan')):.3g} at t = {c[12:]}" for c in err)
             + ").", ""]
    notes += _markdown(res.table, COMPARE_REPORT_COLUMNS + tuple(err) + ("rho_A_s", "rho_A_w", "oracle_error"))
    if any("fit_mse_oracle" in r for r in res.table):
        notes += ["", "fit_mse: the mean-square FIT of Y over the window. Each observer's oracle is the "
                  "least-mean-square estimate of Y from every sample of its own sensors since validation.t_start (dynobs.oracle): "
                  "fit_mse_oracle bounds its fit_mse (in expectation over the testing run's noise); fit_energy_oracle "
                  "is a reference for its FIT_E, which the oracle does not minimise."]
    needs: dict[str, list[str]] = {}
    for r in res.table:
        needs.setdefault(r["requires"], []).append(r["estimator"])
    notes += ["", "What building each needs: " + "; ".join(f"{', '.join(v)}: {k}" for k, v in needs.items()) + ".",
              "Sensors of each layout: " + "; ".join(f"{lay}: {_layout_words(cfg, lay)}" for lay in LAYOUTS
                                                      if any(r["layout"] == lay for r in res.table)) + ".", ""]
    if res.claims:
        notes += ["### The statements of §5, checked (criteria in dynobs.compare.claims)", ""]
        notes += _markdown(res.claims, ("claim", "where", "criterion", "ours", "verdict"))
    if res.galerkin_study:
        notes += ["", "### Galerkin model against k and the impulse-response sampling (§3.3)", ""]
        notes += _markdown(res.galerkin_study, ("study", "k", "impulse_dt", "impulse_length", "n_snapshots",
                                                "growth_rate", "stability", "rho_A_w", "fit_energy", "fit_y1", "fit_y10",
                                                "error"))
    if res.q_study:
        notes += ["", "### Time-delay LSE against q", ""]
        notes += _markdown(res.q_study, ("layout", "q", "first_lag", "n_parameters", "fit_energy", "fit_y1",
                                         "fit_y10", "t_trans", "seconds", "error"))
    write_report(run_dir / "report.md", numbers, title=run_dir.name, solver_name=cfg.solver.name,
                 figures=sorted(run_dir.glob("fig*.png")), notes=notes)


def write_lse_sweep_artefacts(sweep_dir: Path, summary: pd.DataFrame) -> None:
    """The LSE sweep's figure: mean FIT_E against q, one line per layout (``fig_lse_sweep.png``)."""
    from .figures.compare import fig_lse_sweep

    lay = next((c for c in summary.columns if c.endswith(".layout")), None)
    q = next((c for c in summary.columns if c.endswith(".q")), None)
    if lay is not None and q is not None and "fit_energy_mean" in summary:
        F.save(fig_lse_sweep(summary, lay, q), sweep_dir / "fig_lse_sweep.png")


__all__ += ["write_compare_artefacts", "write_lse_sweep_artefacts"]


#: task name -> the writer of its artefacts
WRITERS = {"observer": write_observer_artefacts, "stability": write_stability_artefacts,
           "verify_solver": write_verify_artefacts, "control": write_control_artefacts,
           "compare": write_compare_artefacts}


def write_artefacts(cfg: RunConfig, result, run_dir: Path) -> None:
    """The artefacts of ``result``, a result of the task ``cfg.task``, into ``run_dir``."""
    WRITERS[cfg.task](cfg, result, run_dir)


__all__ += ["WRITERS", "write_artefacts"]
