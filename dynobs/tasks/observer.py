"""The observer task (§4 of [1]): the dynamic observer from one wall sensor.

data (cached; sensor noise added) -> POD (§4.2, cached) -> identification on a learning
section (§4.4, App. A) -> observer (§4.3) -> validation on the testing run (§4.5), beside
the Wiener oracle (where the source has its noise responses) -> diagnostics (§4.6).

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import ident as ident_mod
from .. import observer as obs
from .. import pod as pod_mod
from .. import pod_run
from .. import stages as S
from .. import validation as val
from ..config import Plan, RunConfig
from ..data import Dataset
from ..sources import get_source
from . import metrics

log = logging.getLogger(__name__)

PLANNED = True
METRICS = metrics.OBSERVER


@dataclass(frozen=True)
class ObserverResult:
    """Everything the observer task computed, for metrics, figures and the recording.

    Attributes
    ----------
    plan : Plan
    learn, test : Dataset
    pod : PODResult
    model : dynobs.ident.StateSpace
        The identified model (before it is written in POD coordinates).
    observer : dynobs.observer.Observer
    validation : dynobs.validation.Validation
        The observer on the testing run.
    sensor_error : dynobs.validation.SensorError
        Fig. 11 on the learning section.
    fields : list of (t, true, estimated)
        Snapshots at ``validation.fields_at`` and their reconstruction (4.2b).
    metrics : dict
    """

    plan: Plan
    learn: Dataset
    test: Dataset
    pod: S.PODResult
    model: ident_mod.StateSpace
    observer: obs.Observer
    validation: val.Validation
    sensor_error: val.SensorError
    fields: list = field(default_factory=list)
    metrics: dict = field(default_factory=dict)


def check(cfg: RunConfig, plan: Plan) -> None:
    """Nothing beyond the plan (:func:`dynobs.config.make_plan`): the observer needs only s and snapshots."""


def run(cfg: RunConfig, plan: Plan) -> ObserverResult:
    """§4 of [1]: POD, identification, observer, validation and the §4.6 diagnostics."""
    timer = S.StageTimer()
    cache_root = Path(cfg.data.cache_dir)
    with timer("data"):
        log.info("datasets (cached under %s)", cache_root / "datasets")
        learn, test = S.get_datasets(cfg, plan, cache_root)
    with timer("pod"), pod_run.PeakMemory() as pod_memory:
        log.info("POD of %d snapshots, k = %d", cfg.pod.n_snap_pod, cfg.pod.k)
        pr = S.get_pod(cfg, plan, learn, test, cache_root)
    log.info("identification (order %d, %s) and validation", plan.order, cfg.ident.method)
    with timer("ident"):
        model, observer = S.identify_observer(cfg, plan, learn, pr)
    rho_s = obs.flag_unstable("A_s", observer.rho_A_s)
    rho_w = obs.flag_unstable("A_w", observer.rho_A_w)
    sec = plan.section
    y = pr.Y_learn[:, sec]
    with timer("validation"):
        C_p = obs.c_least_squares(learn.sensors["cp"][sec], y)  # C~_p by (4.6) on the learning section
        v = val.validate_observer(observer, test.t, test.s, pr.Y_test, test.sensors["cp"], C_p,
                                  plan.val_i0, plan.window, cfg.validation.transient_window)
        m = dict(v.metrics)
        m["fit_mse"] = val.fit_mse(pr.Y_test[:, plan.window[0]:plan.window[1]], v.Y_est[:, plan.window[0]:plan.window[1]])
        finite = bool(np.all(np.isfinite(v.Y_est[:, plan.val_i0:])))
        # a diverged observer: non-finite estimate or an unstable A~_s (it would diverge on a longer record)
        m["status"] = "ok" if finite and rho_s < 1.0 else "diverged"
        m.update({**pod_memory.metrics("pod"), **pr.pod.info})  # peak RSS; how a fresh POD was computed
        m.update({
            "pod_energy_10": pr.pod.energy_fraction(10),
            "rho_A_s": rho_s,
            "rho_A_w": rho_w,
            "rho_A_identified": model.rho_raw,
            "n_poles_stabilized": model.n_stabilized,
            "ident_method": cfg.ident.method,
            "past_horizon": int(model.past_horizon),
            "future_horizon": int(model.future_horizon),
            "horizon_criterion": model.horizon_criterion,
            **model.info,
        })
        se = val.sensor_error_curve(learn.s[sec], y, observer.C_exact)  # Fig. 11
        m["sensor_rel_err_lstsq"] = float(se.lstsq[-1])
        if se.exact is not None:
            m["sensor_rel_err_exact"] = float(se.exact[-1])
        m["sensor_err_drop_modes"] = se.drop_modes
        x_s = get_source(cfg.solver.name).input_sensor_x(cfg.solver)
        m["t_conv_distance"] = float(learn.grid.coords["x"].max() - x_s)
        m["first_mode_at_sensor"] = pod_mod.first_mode_at(learn.grid, pr.pod, x_s)  # Fig. 12
    with timer("oracle"):  # a diagnostic: its failure is reported, it does not fail the run
        try:
            m.update(S.oracle_metrics(cfg, plan, test, pr, cache_root))
        except (ValueError, np.linalg.LinAlgError) as exc:
            log.warning("the Wiener oracle could not be computed: %s", exc)
            m["oracle_error"] = str(exc)
    if m["status"] == "diverged":
        log.warning("the observer diverged (rho(A~_s) = %.6f, finite estimate: %s)", rho_s, finite)
    fields = S.reconstruct_fields(cfg.validation.fields_at, test, pr.pod, v.Y_est)
    m.update({f"seconds_{k}": s for k, s in timer.seconds.items()})
    return ObserverResult(plan, learn, test, pr, model, observer, v, se, fields, m)
