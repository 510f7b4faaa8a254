"""The control task (§6 of [1]): identify the observer with the actuator, design the LQR,
close the loop on the testing run's noise.

control (§6):  actuator response (cached) -> learning run driven by w and a frequency-rich
               u (cached) -> POD on the control window (cached) -> identification from
               (s, u) to Y (6.1) -> LQR on (A~_w, B~_u) -> closed loop on impulse-response
               convolutions (:mod:`dynobs.control.closed_loop`) -> open vs closed loop on
               the same noise; the LQG of the true system as a reference where it is known.

It needs a source with an actuator (capability ``actuator``); the LQG of the true system
is its reference where the source has ``true_system``. A source with a recorded actuator
signal but not the flow's response to it (capability ``actuator_signal``: a file) gets the
design only (:mod:`dynobs.tasks.control_record`): (6.1), the LQR and the controller, and
the model validated on the testing record; the loop is not closed. The design both modes
share is :mod:`dynobs.tasks.control_design`.

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar

import numpy as np

from .. import ident as ident_mod
from .. import pod as pod_mod
from .. import stages as S
from ..config import Plan, RunConfig
from ..control import closed_loop as cl
from ..control.excitation import excitation_signal
from ..control.lqr import LQR
from ..control.model import ControlModel
from ..control.reference import exact_loop_spectral_radius, lqg_reference, reference_weight
from ..control.window import Window, restrict_window
from ..data import Dataset, cached_arrays, config_hash
from ..paper import PAPER
from ..sources import InputResponse, get_source, provides, require
from ..validation import energy
from . import control_record, metrics
from .control_design import (controller_of, design_lqr, fit_energy_of, identify_control_model, model_metrics,
                             rho_feedforward)

log = logging.getLogger(__name__)

PLANNED = True
METRICS = metrics.CONTROL


def closes_loop(cfg: RunConfig) -> bool:
    """Whether the run closes the loop (capability ``actuator``) or designs only (``actuator_signal``);
    raises ``ValueError`` in one line naming what the source lacks if it has neither."""
    name = cfg.solver.name
    if provides(name, "actuator", cfg.solver):
        return True
    require(name, "actuator_signal", "task=control (the design of the controller, at least)", cfg.solver)
    return False


def check(cfg: RunConfig, plan: Plan) -> int:
    """Cross-checks of ``control.*`` against the run and the source; returns the controller's first sample."""
    c = cfg.control  # in range: checked with the plan (make_plan)
    if c.method != "lqr":
        raise ValueError(f"task=control needs control.method=lqr (got {c.method!r}); choose control=lqr_energy "
                         "or control=lqr_cp")
    ident_mod.plan_horizons(plan.n_snap, plan.order, 2, cfg.ident)  # (6.1) from two inputs (s, u): the horizon rules
    loop = closes_loop(cfg)
    if not loop:
        control_record.check(cfg)
    source = get_source(cfg.solver.name)
    if c.window is not None:
        lo, hi = source.snapshot_x_range(cfg.solver)
        if not lo <= c.window[0] < c.window[1] <= hi:
            raise ValueError(f"control.window={list(c.window)} must lie inside the snapshot window x in "
                             f"[{lo:g}, {hi:g}] of the data")
    n0 = int(round(c.t_start / plan.dt))
    if not n0 < plan.window[0]:
        raise ValueError(f"control.t_start={c.t_start:g} must precede the evaluation window validation.window "
                         f"starting at {plan.window[0] * plan.dt:g}")
    t_end = (plan.n_test - 1) * plan.dt
    for tf in c.fields_at if loop else ():  # the design only draws no fields open vs closed loop
        if tf > t_end:
            raise ValueError(f"control.fields_at contains {tf:g}, after the end of the testing run ({t_end:g})")
    return n0


# ---- data: the actuator's response and the learning run with excitation -------------------------------


def get_actuator_response(cfg: RunConfig, cache_root: Path) -> InputResponse:
    """The sampled response to one held unit pulse of u (capability ``actuator``; cached by the source)."""
    return require(cfg.solver.name, "actuator", "task=control").actuator_response(cfg.solver, cache_dir=cache_root / "datasets", progress=cfg.progress)


def get_control_datasets(cfg: RunConfig, plan: Plan, cache_root: Path) -> tuple[Dataset, Dataset]:
    """The learning run driven by w and the excitation u (§6), and the open-loop testing run."""
    ex = cfg.control.excitation
    u = excitation_signal(ex, plan.n_learn, np.random.default_rng(ex.seed))
    G = S.sensor_noise_variance(cfg, cache_root) if cfg.solver.sensor_noise > 0 else 0.0
    learn = S.get_run(cfg, "learn-u", cfg.data.seed_learn, plan.n_learn, cache_root, G=G, u=u,
                    extra_key={"excitation": dataclasses.asdict(ex)})
    return learn, S.get_run(cfg, "test", cfg.data.seed_test, plan.n_test, cache_root, G=G)


# ---- the task ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class LoopResult:
    """One closed loop on the testing run, with the open loop it is compared to.

    Attributes
    ----------
    u, s, cp : (n_time,) ndarray
        Actuator, input sensor and downstream sensor of the controlled flow.
    E : (n_time,) ndarray
        Energy in the control window, from the full fields.
    Y : (k, n_time) ndarray or None
        POD coefficients of the controlled flow (identified controller only).
    metrics : dict
    """

    u: np.ndarray
    s: np.ndarray
    cp: np.ndarray
    E: np.ndarray
    Y: np.ndarray | None
    metrics: dict


@dataclass(frozen=True)
class ControlResult:
    """Everything the control task computed, for metrics, figures and the recording.

    Attributes
    ----------
    plan : Plan
    test : Dataset
        The open-loop testing run.
    window : Window
    pod : S.PODResult
    model : ident_mod.StateSpace
    cmodel : ControlModel
    lqr : LQR
    t : (n_time,) ndarray
    E_open, cp_open : (n_time,) ndarray
        Energy in the control window and c_p of the uncontrolled flow.
    closed : LoopResult
        The identified controller.
    reference : LoopResult or None
        The LQG of the true system.
    fields : list of (t, open, closed)
        Snapshots (restricted to the window) at ``control.fields_at``.
    n0 : int
    metrics : dict
    loop_evaluated : bool
        True: the loop was closed (the design-only result of
        :mod:`dynobs.tasks.control_record` says False).
    """

    loop_evaluated: ClassVar[bool] = True

    plan: Plan
    test: Dataset
    window: Window
    pod: S.PODResult
    model: ident_mod.StateSpace
    cmodel: ControlModel
    lqr: LQR
    t: np.ndarray
    E_open: np.ndarray
    cp_open: np.ndarray
    closed: LoopResult
    reference: LoopResult | None
    fields: list = field(default_factory=list)
    n0: int = 0
    metrics: dict = field(default_factory=dict)


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


def reductions(E_open: np.ndarray, E: np.ndarray, cp_open: np.ndarray, cp: np.ndarray, u: np.ndarray,
               window: tuple[int, int]) -> dict:
    """§6 of [1]: % reduction of the mean energy and of the r.m.s. of c_p over ``window``, and u_rms."""
    a, b = window
    return {
        "energy_reduction": 100.0 * (1.0 - E[a:b].mean() / E_open[a:b].mean()),
        "cp_rms_reduction": 100.0 * (1.0 - _rms(cp[a:b]) / _rms(cp_open[a:b])),
        "u_rms": _rms(u[a:b]),
    }


def _run_loop(ctrl: cl.Controller, test: Dataset, ir: InputResponse, win: Window,
              n0: int) -> tuple[cl.LoopSignals, np.ndarray, np.ndarray, np.ndarray]:
    """The closed loop of ``ctrl`` on the testing run: signals, c_p, and E open and closed."""
    loop = cl.close_loop(ctrl, test.s, ir.signals["s"], n0)
    cp = cl.add_response(test.sensors["cp"], ir.signals["cp"], loop.u)
    E_open, E = cl.window_energy(test.snapshot_data, ir.snapshots, loop.u, win.weights, win.mask)
    return loop, cp, E_open, E


def run(cfg: RunConfig, plan: Plan) -> ControlResult | control_record.ControlDesignResult:
    """§6 of [1]: the controlled observer, its LQR and the closed loop on the testing run (the design
    only, validated on the testing record, on a source without the flow's response to the actuator)."""
    if not closes_loop(cfg):
        return control_record.run(cfg, plan)
    c = cfg.control
    n0 = int(round(c.t_start / plan.dt))
    timer = S.StageTimer()
    cache_root = Path(cfg.data.cache_dir)
    with timer("data"):
        log.info("actuator response and the learning run with excitation (cached under %s)", cache_root)
        ir = get_actuator_response(cfg, cache_root)
        learn, test = get_control_datasets(cfg, plan, cache_root)
    win = restrict_window(test.grid, test.weights, c.window)
    with timer("pod"):
        log.info("POD of %d snapshots on the control window, k = %d", cfg.pod.n_snap_pod, cfg.pod.k)
        pr = S.get_pod(cfg, plan, learn, test, cache_root, window=win, window_range=c.window)
    with timer("ident"):
        log.info("identification from (s, u), order %d", plan.order)
        model, cm = identify_control_model(cfg, plan, learn, pr.Y_learn)
    m: dict = model_metrics(model, cm, pr)
    H_Y = pod_mod.project(pr.pod, np.asarray(win.restrict(ir.snapshots), dtype=float).T)  # (k, K+1)
    with timer("validation"):
        m.update(validate_control_model(cfg, plan, cm, test, pr.Y_test, ir, H_Y))
    with timer("lqr"):
        lq, m["dare_residual"] = design_lqr(c, cm)
    ctrl = controller_of(cm, lq)
    with timer("closed_loop"):
        log.info("closed loop on the testing run (impulse-response convolutions) from t = %g", c.t_start)
        loop, cp, E_open, E = _run_loop(ctrl, test, ir, win, n0)
        cp_open = np.asarray(test.sensors["cp"], dtype=float)
        Y_cl = cl.add_response(pr.Y_test, H_Y, loop.u)
        closed = LoopResult(loop.u, loop.s, cp, E, Y_cl, reductions(E_open, E, cp_open, cp, loop.u, plan.window))
        m.update(closed.metrics)
        a, b = plan.window
        m["energy_reduction_pod"] = 100.0 * (1.0 - energy(Y_cl)[a:b].mean() / energy(pr.Y_test)[a:b].mean())
        m["rho_design"] = lq.rho  # the design model's loop: A~_w + B~_u K (paper) or A~_s + B~_u K (feedforward)
        m["rho_feedforward"] = rho_feedforward(ctrl)
    reference = None
    source = get_source(cfg.solver.name)
    exact = provides(cfg.solver.name, "true_system")
    if not exact:  # the loop closed through the measured response u -> s
        m["rho_closed_loop"] = cl.loop_spectral_radius(ctrl, ir.signals["s"])
    else:  # the identified controller on the true sampled plant, exact
        m["rho_closed_loop"] = exact_loop_spectral_radius(source.true_system(cfg.solver), ctrl)
    if c.reference and exact:
        with timer("reference"):
            log.info("LQG of the true system (reference)")
            sysd = source.true_system(cfg.solver)
            reference = reference_loop(cfg, sysd, test, ir, win, n0, plan.window, cache_root)
        m.update({f"ref_{k}": v for k, v in reference.metrics.items()})
        for k in ("energy_reduction", "cp_rms_reduction"):
            m[f"gap_{k}"] = m[f"ref_{k}"] - m[k]
    m["objective"], m["weight"], m["design"] = c.objective, float(c.weight), c.design
    objective_key = "energy_reduction" if c.objective == "energy" else "cp_rms_reduction"
    m["reduction"] = m[objective_key]  # the reduction of the run's own objective
    if reference is not None:
        m["ref_reduction"] = m[f"ref_{objective_key}"]
    if source.paper_flow:
        for k in ("energy_reduction", "cp_rms_reduction"):
            m[f"paper_{k}"] = PAPER[k].value
    finite = all(np.all(np.isfinite(x)) for x in (closed.u, closed.E, closed.cp))
    if not finite or m["rho_closed_loop"] >= 1.0:
        m["status"] = "diverged"
        m["error"] = f"closed loop unstable: spectral radius {m['rho_closed_loop']:.6f}"
    fields = []
    for tf in c.fields_at:
        n = test.index_of(tf, key="control.fields_at")
        V_ol = win.restrict(np.asarray(test.snapshot_data[n], dtype=float))
        V_cl = cl.field_at(V_ol, win.restrict(ir.snapshots), closed.u, n)
        fields.append((float(test.t[n]), V_ol, V_cl))
    m.update({f"seconds_{k}": s for k, s in timer.seconds.items()})
    log.info("energy reduction %.2f%%, c_p r.m.s. reduction %.2f%%, u_rms %.4g, closed-loop spectral radius %.6f",
             m["energy_reduction"], m["cp_rms_reduction"], m["u_rms"], m["rho_closed_loop"])
    return ControlResult(plan, test, win, pr, model, cm, lq, np.asarray(test.t), E_open, cp_open, closed,
                         reference, fields, n0, m)


def validate_control_model(cfg: RunConfig, plan: Plan, cm: ControlModel, test: Dataset, Y_test: np.ndarray,
                           ir: InputResponse, H_Y: np.ndarray) -> dict:
    """FIT (4.9) of the energy of (6.1) on the testing run, without u and with a second excitation.

    The validation run with both inputs is the testing run plus the response to an
    independent excitation (``control.excitation.seed_test``), by the convolution (*) of
    :mod:`dynobs.control.closed_loop`.
    """
    ex = cfg.control.excitation
    u_val = excitation_signal(ex, plan.n_test, np.random.default_rng(ex.seed_test))
    Y_val = cl.add_response(Y_test, H_Y, u_val)
    s_val = cl.add_response(test.s, ir.signals["s"], u_val)
    a, b = plan.window
    out = {"fit_energy": fit_energy_of(cm, plan, Y_test, test.s, np.zeros(plan.n_test)),
           "fit_energy_both": fit_energy_of(cm, plan, Y_val, s_val, u_val)}
    E_u = energy(Y_val - Y_test)[a:b].mean()
    out["excitation_energy_ratio"] = float(E_u / energy(Y_test)[a:b].mean())
    return out


def reference_controller(cfg: RunConfig, sysd, win: Window, cache_root: Path) -> cl.Controller:
    """The true system's LQG (:mod:`dynobs.control.reference`), cached by (flow, objective, l, window):
    its Riccati equations are the costly part and do not depend on the learning section."""
    c = cfg.control
    key = {"solver": dataclasses.asdict(cfg.solver), "objective": c.objective, "weight": float(c.weight),
           "window": None if c.window is None else list(c.window)}
    n = sysd.A.shape[0]

    def gains() -> dict[str, np.ndarray]:
        rc, _ = lqg_reference(sysd, reference_weight(sysd, c.objective, win.mask, win.weights), c.weight)
        return {"L": rc.L, "K": rc.K}

    z = cached_arrays(cache_root / "control" / f"lqg-{config_hash(key)}", gains, what="true-system LQG gains",
                      accept=lambda z: None if z["L"].shape == (n, 1) else f"L has shape {z['L'].shape}")
    return cl.Controller(sysd.A - z["L"] @ sysd.C_s, z["L"], sysd.B_u, z["K"])


def reference_loop(cfg: RunConfig, sysd, test: Dataset, ir: InputResponse, win: Window, n0: int,
                   window: tuple[int, int], cache_root: Path) -> LoopResult:
    """The closed loop of the true system's LQG on the testing run."""
    rc = reference_controller(cfg, sysd, win, cache_root)
    loop, cp, E_open, E = _run_loop(rc, test, ir, win, n0)
    met = reductions(E_open, E, np.asarray(test.sensors["cp"], dtype=float), cp, loop.u, window)
    met["rho_closed_loop"] = exact_loop_spectral_radius(sysd, rc)
    return LoopResult(loop.u, loop.s, cp, E, None, met)
