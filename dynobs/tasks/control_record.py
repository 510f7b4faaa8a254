"""The control task on a recorded flow (§6 of [1]): the design only, validated on the record.

A recorded flow (a file: ``solver=file``) may hold the actuator signal u(n) that drove it,
a frequency-rich excitation as in §6 (capability ``actuator_signal``), but never the
flow's response to the actuator (capability ``actuator``), which closing the loop needs.
On such a source the control task does what a record allows:

data:     the learning record (snapshots, s, u, c_p) and the testing record (a second file
          or the second part of the record, ``solver.path_test`` / ``solver.split``)
POD:      on the control window (``control.window``), as the closed-loop mode
ident:    (6.1) from (s, u) to Y on the learning section; B~_u, A~_w (4.8)
LQR:      on (A~_w, B~_u) for ``control.objective`` (:mod:`dynobs.tasks.control_design`)
validate: the FIT (4.9) of the energy of (6.1) on the testing record: ``fit_energy`` with
          u = 0 on an unforced record (no actuator signal, or one that is zero
          throughout), ``fit_energy_both`` with the record's u on a forced one

The closed-loop numbers (the reductions, u_rms, the loop's spectral radius) and the
validation the record does not allow are left out of the metrics and named under
``not_evaluated``, with the reason in one line under ``not_evaluated_why``
(:mod:`dynobs.tasks.metrics`); the run ends ``ok``. The controller is exported as the
closed-loop mode exports it (``controller.nc``, :mod:`dynobs.tracking.exports`).

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar

import numpy as np

from .. import ident as ident_mod
from .. import stages as S
from ..config import Plan, RunConfig
from ..control.lqr import LQR
from ..control.model import ControlModel
from ..control.window import Window, restrict_window
from ..data import Dataset
from ..validation import energy
from .control_design import (controller_of, design_lqr, fit_energy_of, identify_control_model, model_metrics,
                             rho_feedforward)
from .metrics import CONTROL_LOOP, NOT_EVALUATED, NOT_EVALUATED_WHY

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ControlDesignResult:
    """The controller designed on a recorded flow and its model validated on the testing record.

    Attributes
    ----------
    plan : Plan
    test : Dataset
        The testing record.
    window : Window
        The control window.
    pod : S.PODResult
    model : ident_mod.StateSpace
    cmodel : ControlModel
        (6.1) and the flow model (4.7).
    lqr : LQR
    t : (n_time,) ndarray
        Time of the testing record.
    u : (n_time,) ndarray
        The actuator signal of the testing record (zeros if it holds none).
    forced : bool
        Whether the testing record is driven by a non-zero actuator signal.
    E, E_est : (n_time,) ndarray
        Energy of the POD coefficients of the testing record and of (6.1) driven by its s
        and u from ``plan.val_i0`` (NaN before).
    n0 : int
        The controller's first sample (``control.t_start``), as in the closed-loop mode.
    metrics : dict
    loop_evaluated : bool
        False: the loop was not closed.
    """

    loop_evaluated: ClassVar[bool] = False

    plan: Plan
    test: Dataset
    window: Window
    pod: S.PODResult
    model: ident_mod.StateSpace
    cmodel: ControlModel
    lqr: LQR
    t: np.ndarray
    u: np.ndarray
    forced: bool
    E: np.ndarray
    E_est: np.ndarray
    n0: int = 0
    metrics: dict = field(default_factory=dict)


def check(cfg: RunConfig) -> None:
    """What the design only cannot do, refused before any work: the trade-off sweep over l, which
    plots the closed loop's reduction against its u_rms."""
    if cfg.experiment == "control_weight":
        raise ValueError(f"+sweep=control_weight traces the closed loop's reduction against u_rms over "
                         f"control.weight, but on solver={cfg.solver.name} the control task designs only (its records "
                         "hold the actuator signal, not the flow's response to it: capability 'actuator'); run "
                         "experiment=control with the control.weight you want instead")


def not_evaluated_why(cfg: RunConfig, forced: bool) -> str:
    """The one line of what the record does not allow: the closed loop, and one of the two FITs."""
    loop = ", ".join(k for k in CONTROL_LOOP if not k.startswith("seconds_"))
    fit = ("fit_energy (u = 0) needs an unforced testing record, and this one is driven by its actuator signal"
           if forced else "fit_energy_both needs a testing record driven by an actuator signal, and this one holds "
                          "none (or u = 0 throughout)")
    return (f"loop not closed (design only): {loop} and excitation_energy_ratio need the flow's response to the "
            f"actuator (capability 'actuator'), which solver={cfg.solver.name} does not provide (its records hold "
            f"the actuator signal u, not the response to it); {fit}")


def run(cfg: RunConfig, plan: Plan) -> ControlDesignResult:
    """§6 of [1] on a recorded flow: (6.1) from (s, u), its LQR, and the FIT of (6.1) on the testing record."""
    c = cfg.control
    n0 = int(round(c.t_start / plan.dt))
    timer = S.StageTimer()
    cache_root = Path(cfg.data.cache_dir)
    with timer("data"):
        log.info("the learning record with its actuator signal and the testing record (design only: the loop "
                 "cannot be closed from a record)")
        G = S.sensor_noise_variance(cfg, cache_root) if cfg.solver.sensor_noise > 0 else 0.0
        learn = S.get_run(cfg, "learn-u", cfg.data.seed_learn, plan.n_learn, cache_root, G=G)
        test = S.get_run(cfg, "test", cfg.data.seed_test, plan.n_test, cache_root, G=G)
    if "u" not in learn.sensors:
        raise ValueError(f"task=control: the learning record {learn.path} holds no actuator signal u (variable "
                         "'actuator'); import it with python -m dynobs.data import --actuator VAR")
    win = restrict_window(test.grid, test.weights, c.window)
    with timer("pod"):
        log.info("POD of %d snapshots on the control window, k = %d", cfg.pod.n_snap_pod, cfg.pod.k)
        pr = S.get_pod(cfg, plan, learn, test, cache_root, window=win, window_range=c.window)
    with timer("ident"):
        log.info("identification from (s, u), order %d", plan.order)
        model, cm = identify_control_model(cfg, plan, learn, pr.Y_learn)
    m: dict = model_metrics(model, cm, pr)
    u = np.asarray(test.sensors["u"], dtype=float) if "u" in test.sensors else np.zeros(plan.n_test)
    forced = bool(np.any(u != 0))
    with timer("validation"):
        m["fit_energy_both" if forced else "fit_energy"] = fit_energy_of(cm, plan, pr.Y_test, test.s, u)
        E = energy(pr.Y_test)
        E_est = np.full(plan.n_test, np.nan)
        E_est[plan.val_i0:] = energy(cm.estimate(test.s[plan.val_i0:], u[plan.val_i0:]))  # Eq. (6.1)
    with timer("lqr"):
        lq, m["dare_residual"] = design_lqr(c, cm)
    m["rho_design"] = lq.rho  # the design model's loop: A~_w + B~_u K (paper) or A~_s + B~_u K (feedforward)
    m["rho_feedforward"] = rho_feedforward(controller_of(cm, lq))
    m["objective"], m["weight"], m["design"] = c.objective, float(c.weight), c.design
    left_out = [*CONTROL_LOOP, "excitation_energy_ratio", "fit_energy" if forced else "fit_energy_both"]
    m[NOT_EVALUATED] = " ".join(left_out)
    m[NOT_EVALUATED_WHY] = not_evaluated_why(cfg, forced)
    m.update({f"seconds_{k}": s for k, s in timer.seconds.items()})
    fit_key = "fit_energy_both" if forced else "fit_energy"
    log.info("design only: FIT of the energy of (6.1) on the testing record %.4f%% (%s), LQR spectral radius "
             "%.6f; %s", m[fit_key], fit_key, m["rho_design"], m[NOT_EVALUATED_WHY])
    return ControlDesignResult(plan, test, win, pr, model, cm, lq, np.asarray(test.t), u, forced, E, E_est, n0, m)
