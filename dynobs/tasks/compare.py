"""The comparison task (§5 of [1]): every estimator on the same data and POD basis, one table.

data (cached) -> POD (§4.2, cached) -> each estimator of ``compare.estimators`` fitted on
the learning run and run on the testing run (:mod:`dynobs.compare.estimators`) ->
validation (FIT (4.9) of E, y_1, y_10, y_20, c_p, the mean-square FIT of Y; field error at
``compare.field_at``; transient; parameters; seconds; for each observer the Wiener oracle from
exactly its sensors) -> the studies (Galerkin model against k and the
impulse-response sampling, §3.3; time-delay LSE against q) -> the claims of §5 checked
against the numbers (:mod:`dynobs.compare.claims`).

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import galerkin as gal
from .. import pod as pod_mod
from .. import stages as S
from .. import validation as val
from ..compare.claims import check_claims
from ..compare.config import EstimatorConfig
from .estimators import (RUNNERS, CompareData, Estimate, fit_layout, galerkin_estimate, galerkin_inputs,
                                  galerkin_modes)
from ..config import Plan, RunConfig
from ..lse import layout_signals
from ..observer import c_least_squares
from ..sources import get_source, require
from . import metrics

log = logging.getLogger(__name__)

PLANNED = True
METRICS = metrics.COMPARE
#: estimator kind -> the source capability it needs
NEEDS = {"galerkin_kalman": "full_state", "true_kalman": "true_system"}

#: the columns of the comparison table that are FITs (Eq. 4.9)
FIT_KEYS = ("fit_energy", "fit_y1", "fit_y10", "fit_y20", "fit_cp")


@dataclass(frozen=True)
class CompareResult:
    """Everything the comparison computed, for the table, the figures and the recording.

    Attributes
    ----------
    plan : Plan
    learn, test : Dataset
    pod : PODResult
    configs : dict name -> EstimatorConfig
    estimates : dict name -> Estimate
    validations : dict name -> dynobs.validation.Validation
    table : list of dict
        One row per estimator (the comparison table).
    fields : list of (t, dict name -> snapshot vector)
        The true field (``"simulation"``) and each estimator's reconstruction (4.2b).
    galerkin_study, q_study : list of dict
        One row per point of each study (empty if switched off).
    claims : list of dict
        The statements of §5 of [1] with our numbers and a verdict.
    metrics : dict
    """

    plan: Plan
    learn: Any
    test: Any
    pod: Any
    configs: dict[str, EstimatorConfig]
    estimates: dict[str, Estimate]
    validations: dict[str, val.Validation]
    table: list[dict]
    fields: list[tuple[float, dict]]
    galerkin_study: list[dict] = field(default_factory=list)
    q_study: list[dict] = field(default_factory=list)
    claims: list[dict] = field(default_factory=list)
    metrics: dict[str, Any] = field(default_factory=dict)

    def pick(self, kind: str, layout: str | None = None, q: int = 1) -> str | None:
        """The first estimator of ``kind`` (with ``layout``; static if LSE), or None."""
        for name, e in self.configs.items():
            if e.kind == kind and (layout is None or e.layout == layout) and (kind != "lse" or e.q == q):
                return name
        return None

    def figure_estimators(self, figure: int) -> list[str]:
        """The estimators of Figure 13 (observer, Galerkin), 14 (observer, LSE d) or 15 (observer, LSE c-f)."""
        layouts = {13: [], 14: ["d"], 15: ["c", "d", "e", "f_caption", "f_text"]}[figure]
        names = [self.pick("observer", "s")] + ([self.pick("galerkin_kalman")] if figure == 13 else [])
        names += [self.pick("lse", lay) for lay in layouts]
        return [n for n in names if n is not None]


def _check_layout(layout: str, sensors: list[str], available: list[str] | None, key: str, solver: str) -> None:
    names = layout_signals(layout, sensors, key=key)
    missing = [nm for nm in names if available is not None and nm not in available]
    if missing:
        raise ValueError(f"{key}={layout!r} needs the signals {missing}, which solver={solver} does not write "
                         f"(it writes {available}); choose another layout or add solver.sensor_arrays")


def check(cfg: RunConfig, plan: Plan) -> None:
    """Validate ``compare.*`` and ``galerkin.*`` against each other, the solver and the plan.

    Raises ``ValueError`` naming the key to change, before any work.
    """
    c = cfg.compare
    cfg.galerkin.validate()
    if not c.estimators:
        raise ValueError("compare.estimators is empty; choose estimators, e.g. experiment=compare_estimators "
                         "or estimator=[observer,lse_d]")
    if c.primary is not None and c.primary not in c.estimators:
        raise ValueError(f"compare.primary={c.primary!r} is not one of the estimators {list(c.estimators)}")
    available = get_source(cfg.solver.name).signal_names(cfg.solver)
    k = cfg.pod.k
    for name, e in c.estimators.items():
        key = f"compare.estimators.{name}"
        e.validate(key, k)
        _check_layout(e.layout, e.sensors, available, f"{key}.layout", cfg.solver.name)
        if e.kind in NEEDS:
            require(cfg.solver.name, NEEDS[e.kind], f"{key}.kind={e.kind}", cfg.solver)
    t_end = (plan.n_test - 1) * plan.dt
    for t in c.field_at:
        if not (math.isfinite(t) and plan.val_i0 * plan.dt <= t <= t_end):
            raise ValueError(f"compare.field_at contains {t:g}, outside [validation.t_start, end of the testing run] = "
                             f"[{plan.val_i0 * plan.dt:g}, {t_end:g}]; change compare.field_at")
    qs = c.q_study
    if bool(qs.layouts) != bool(qs.q):
        raise ValueError("compare.q_study needs both layouts and q (or neither); "
                         f"received layouts={list(qs.layouts)}, q={list(qs.q)}")
    for layout in qs.layouts:
        _check_layout(layout, [], available, "compare.q_study.layouts", cfg.solver.name)
        for q in qs.q:
            qs.estimator(layout, q).validate("compare.q_study", k)


def validate_estimate(d: CompareData, Y_est: np.ndarray, C_p: np.ndarray) -> val.Validation:
    """FITs (4.9) of E, y_1, y_10, c_p and the transient (§4.5), plus y_20, on the common basis."""
    p = d.plan
    v = val.validate_estimate(d.test.t, d.pr.Y_test, Y_est, d.test.sensors["cp"], C_p, p.val_i0, p.window,
                              d.cfg.validation.transient_window)
    a, b = p.window
    k = d.pr.Y_test.shape[0]
    v.metrics["fit_y20"] = val.fit_percent(d.pr.Y_test[19, a:b], Y_est[19, a:b]) if k >= 20 else float("nan")
    v.metrics["fit_mse"] = val.fit_mse(d.pr.Y_test[:, a:b], Y_est[:, a:b])
    return v


#: what the oracle of an observer adds to its row of the table
ORACLE_KEYS = ("fit_energy_oracle", "fit_mse_oracle")


def observer_oracle(d: CompareData, sensors: tuple[str, ...]) -> dict[str, Any]:
    """The Wiener oracle from exactly the sensors of an observer, on its testing run, window and start.

    :func:`dynobs.stages.sensors_oracle_metrics`, one sensor or several, each with the noise it
    carries in the run: ``fit_mse_oracle``, a bound on the observer's FIT_mse (the least mean-square
    error of Y from the same samples of the same sensors), and ``fit_energy_oracle``, a reference
    for its FIT_E (the FIT of the energy, which the oracle does not minimise). An oracle that
    cannot be formed (the memory limit, a Gram that is not positive definite, no noise responses)
    is reported in ``oracle_error``, never fatal.
    """
    try:
        m = S.sensors_oracle_metrics(d.cfg, d.plan, d.test, d.pr, d.cache_root, tuple(sensors))
    except ValueError as exc:  # numpy's LinAlgError is a ValueError
        log.warning("the Wiener oracle from %s could not be computed: %s", " ".join(sensors), exc)
        return {"oracle_error": str(exc).splitlines()[0]}
    if "oracle" in m:
        return {"oracle_error": m["oracle"]}
    return {k: m[k] for k in ORACLE_KEYS if k in m}


def field_errors(d: CompareData, Y_est: np.ndarray) -> dict[str, float]:
    """||V - V_e|| / ||V|| (energy norm on the window) at each ``compare.field_at``, V_e = U Y_e (4.2b)."""
    out = {}
    w = d.pr.pod.weights
    for t in d.cfg.compare.field_at:
        n = d.test.index_of(t, key="compare.field_at")
        V = np.asarray(d.test.snapshot_data[n], dtype=float)
        Ve = pod_mod.reconstruct(d.pr.pod, Y_est[:, n])
        out[f"field_error_{t:g}"] = float(np.sqrt(w @ (V - Ve) ** 2 / (w @ V**2)))
    return out


def table_row(name: str, e: EstimatorConfig, est: Estimate, v: val.Validation, errors: dict,
              oracle: dict | None = None) -> dict:
    """The comparison table's row of one estimator (``oracle``: :func:`observer_oracle`, for an observer)."""
    row = {"estimator": name, "kind": e.kind, "layout": e.layout, "n_sensors": len(est.sensors),
           "sensors": " ".join(est.sensors), "q": e.q if e.kind == "lse" else None}
    row.update({k: v.metrics[k] for k in FIT_KEYS})
    row["fit_mse"] = v.metrics["fit_mse"]
    row.update(oracle or {})
    row.update(errors)
    row.update({"t_trans": v.metrics["t_trans"], "n_parameters": est.n_parameters, "seconds_fit": est.seconds_fit,
                "seconds_run": est.seconds_run, "requires": est.requires})
    row.update(est.extra)
    return row


def galerkin_study(d: CompareData, C_p: np.ndarray) -> list[dict]:
    """§3.3: stability and FIT of the Galerkin-Kalman observer against k and the impulse-response sampling.

    ``galerkin.k_study``: nested models on the modes of the configured sampling;
    ``galerkin.stride_study`` / ``length_study``: the POD redone from every ``stride``-th
    snapshot or from the first ``length`` time units, at ``galerkin.k``.
    """
    g = d.cfg.galerkin
    k0 = d.cfg.pod.k if g.k is None else g.k
    full, X, _ = galerkin_inputs(d)
    points = []
    if g.k_study:
        rank = galerkin_modes(d, 1, g.impulse_stride, g.impulse_length).rank
        ip = galerkin_modes(d, min(max(g.k_study), rank), g.impulse_stride, g.impulse_length)
        cont = gal.project(full, ip.modes)
        # k beyond the rank is left to galerkin_modes, which reports it
        points += [("k", k, g.impulse_stride, g.impulse_length, *((ip, cont.truncate(k)) if k <= rank else (None, None)))
                   for k in sorted(set(g.k_study))]
    for stride in g.stride_study:
        points.append(("stride", k0, stride, g.impulse_length, None, None))
    for length in g.length_study:
        points.append(("length", k0, g.impulse_stride, length, None, None))
    rows = []
    for study, k, stride, length, ip, cont in points:
        row = {"study": study, "k": k, "impulse_dt": stride * full.dt,
               "impulse_length": (X.shape[1] * full.dt if length is None else min(length, X.shape[1] * full.dt))}
        t0 = time.perf_counter()
        try:  # the model (3.1)-(3.2) first, then its Kalman filter: either may fail, and is reported
            ip = ip if ip is not None else galerkin_modes(d, k, stride, length)
            Phi = ip.modes[:, :k]
            cont = gal.project(full, Phi) if cont is None else cont
            row.update(n_snapshots=ip.n_snap, growth_rate=cont.max_real_eigenvalue, stability=cont.stability,
                       rho_A_w=gal.discretise(cont, full.dt, full.n_sub).rho)
            go = gal.galerkin_observer(full, Phi, G=g.G, method=g.riccati, projected=cont)
            v = validate_estimate(d, galerkin_estimate(d, go, full), C_p)
            row.update(rho_A_s=go.rho_A_s, **{m: v.metrics[m] for m in ("fit_energy", "fit_y1", "fit_y10")}, error="")
        except (ValueError, np.linalg.LinAlgError) as exc:  # a point that cannot be built is reported, not fatal
            row["error"] = str(exc).splitlines()[0]
        row["seconds"] = time.perf_counter() - t0
        log.info("galerkin %s: %s", study, {key: row[key] for key in ("k", "impulse_dt", "impulse_length", "stability",
                                                                        "fit_energy", "error") if key in row})
        rows.append(row)
    return rows


def q_study(d: CompareData, C_p: np.ndarray) -> list[dict]:
    """FIT of the time-delay LSE against the number of delays q, per layout (``compare.q_study``)."""
    qs = d.cfg.compare.q_study
    rows = []
    for layout in qs.layouts:
        for q in qs.q:
            e = qs.estimator(layout, q)
            row = {"layout": layout, "q": int(q), "first_lag": e.first_lag}
            t0 = time.perf_counter()
            try:
                est, names = fit_layout(d, e)
                Y = d.start_nan(est.estimate(d.sensors(names)[:, d.n0 :]))
                v = validate_estimate(d, Y, C_p)
                row.update(n_sensors=len(names), n_parameters=est.n_parameters,
                           **{m: v.metrics[m] for m in FIT_KEYS}, t_trans=v.metrics["t_trans"], error="")
            except ValueError as exc:  # too many regressors for the record: reported, not fatal
                row["error"] = str(exc).splitlines()[0]
            row["seconds"] = time.perf_counter() - t0
            rows.append(row)
    return rows


def _flat_metrics(table: list[dict], primary: str, extra: dict) -> dict:
    """The run's metrics: every column of every estimator as ``<column>_<estimator>``, the primary's bare."""
    m: dict[str, Any] = {}
    for row in table:
        for key, value in row.items():
            if key in ("estimator", "kind", "layout", "sensors", "requires"):
                continue
            if isinstance(value, (bool, np.bool_)):
                value = bool(value)
            m[f"{key}_{row['estimator']}"] = value
            if row["estimator"] == primary and key not in ("seconds_fit", "seconds_run"):
                m[key] = value
    m.update(extra)
    return m


def run(cfg: RunConfig, plan: Plan) -> CompareResult:
    """§5 of [1]: the estimators of ``compare.estimators`` on one testing run and one POD basis."""
    timer = S.StageTimer()
    cache_root = Path(cfg.data.cache_dir)
    with timer("data"):
        learn, test = S.get_datasets(cfg, plan, cache_root)
    with timer("pod"):
        pr = S.get_pod(cfg, plan, learn, test, cache_root)
    d = CompareData(cfg, plan, learn, test, pr, cache_root)
    sec = plan.section
    C_p = c_least_squares(learn.sensors["cp"][sec], pr.Y_learn[:, sec])  # C~_p by (4.6), shared by all
    configs, estimates, validations, table = {}, {}, {}, []
    for name, e in cfg.compare.estimators.items():
        log.info("estimator %s (%s, layout %s)", name, e.kind, e.layout)
        with timer(f"estimator_{name}"):
            est = RUNNERS[e.kind](d, e)
            v = validate_estimate(d, est.Y_est, C_p)
        configs[name], estimates[name], validations[name] = e, est, v
        oracle = None
        if e.kind == "observer":
            with timer(f"oracle_{name}"):
                oracle = observer_oracle(d, est.sensors)
        table.append(table_row(name, e, est, v, field_errors(d, est.Y_est), oracle))
        log.info("  FIT_E %.2f, y1 %.2f, y10 %.2f", v.metrics["fit_energy"], v.metrics["fit_y1"], v.metrics["fit_y10"])
        if oracle and "oracle_error" not in oracle:
            log.info("  its oracle: FIT_E %.2f (a reference), FIT_mse %.3f against %.3f (a bound)",
                     oracle["fit_energy_oracle"], v.metrics["fit_mse"], oracle["fit_mse_oracle"])
    fields = []
    for t in cfg.compare.field_at:
        n = test.index_of(t, key="compare.field_at")
        f = {"simulation": np.asarray(test.snapshot_data[n], dtype=float)}
        f.update({name: pod_mod.reconstruct(pr.pod, est.Y_est[:, n]) for name, est in estimates.items()})
        fields.append((float(test.t[n]), f))
    gstudy, qstudy = [], []
    if any(e.kind == "galerkin_kalman" for e in configs.values()) or cfg.galerkin.k_study:
        with timer("galerkin_study"):
            gstudy = galerkin_study(d, C_p)
    with timer("q_study"):
        qstudy = q_study(d, C_p)
    claims = check_claims(table, gstudy, cfg.compare.field_at, qstudy)
    primary = cfg.compare.primary or next(iter(configs))
    extra = {"pod_energy_10": pr.pod.energy_fraction(10), "primary": primary}
    extra.update({f"field_error_projection_{t:g}": float(_projection_error(test, pr, t)) for t in cfg.compare.field_at})
    extra.update({f"seconds_{k}": s for k, s in timer.seconds.items()})
    m = _flat_metrics(table, primary, extra)
    return CompareResult(plan, learn, test, pr, configs, estimates, validations, table, fields, gstudy, qstudy,
                         claims, m)


def _projection_error(test, pr, t: float) -> float:
    """||V - U U^T W V|| / ||V|| at t: the best field error any estimator on this basis can reach."""
    n = test.index_of(t, key="compare.field_at")
    V = np.asarray(test.snapshot_data[n], dtype=float)
    Vp = pod_mod.reconstruct(pr.pod, pr.Y_test[:, n])
    w = pr.pod.weights
    return np.sqrt(w @ (V - Vp) ** 2 / (w @ V**2))
