"""The design half of the control task (§6 of [1]), shared by its two modes.

From a learning run driven by the noise w and an actuator signal u, on the POD
coefficients of the control window:

1. identify the observer (6.1) from the inputs (s, u) to Y on the learning section
   (:func:`identify_control_model`), written as B~_u, A~_w (:mod:`dynobs.control.model`);
2. design the LQR on (A~_w, B~_u) for the run's objective (:func:`design_lqr`).

The closed loop (:mod:`dynobs.tasks.control`, a source with the flow's response to the
actuator) and the design-only mode (:mod:`dynobs.tasks.control_record`, a recorded flow
with an actuator signal) both take what these return.

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

import numpy as np

from .. import ident as ident_mod
from .. import observer as obs
from .. import stages as S
from ..config import Plan, RunConfig
from ..control import closed_loop as cl
from ..control.config import ControlConfig
from ..control.lqr import LQR, dare_residual, lqr_gain, weight_matrix
from ..control.model import ControlModel, control_model
from ..data import Dataset
from ..validation import energy, fit_percent


def identify_control_model(cfg: RunConfig, plan: Plan, learn: Dataset,
                           Y_learn: np.ndarray) -> tuple[ident_mod.StateSpace, ControlModel]:
    """§6: the observer (6.1) identified from the inputs (s, u) to Y on the learning section.

    ``learn.sensors["u"]`` is the actuator signal that drove the learning run (the
    excitation of a simulation, or the signal recorded in a file).
    """
    sec = plan.section
    inputs = np.vstack([learn.s[sec], learn.sensors["u"][sec]])
    y = Y_learn[:, sec]
    # s reconstructed by (4.6) for the sensor noise model; u is known exactly (NaN: no reconstruction)
    C_rec = np.vstack([obs.c_least_squares(learn.s[sec], y), np.full((1, y.shape[0]), np.nan)])
    model = ident_mod.identify(inputs, y, plan.order, cfg.ident, None, C_rec)  # two inputs, any ident.method
    return model, control_model(model, learn.s[sec], learn.sensors["cp"][sec], y)


def model_metrics(model: ident_mod.StateSpace, cm: ControlModel, pr: S.PODResult) -> dict:
    """The identified model's numbers: spectral radii of A~_s, A~_w and the raw model, the poles
    stabilised, the past horizon and the energy fraction of the first 10 POD modes."""
    return {"rho_A_s": cm.rho_A_s, "rho_A_w": cm.rho_A_w, "rho_A_identified": model.rho_raw,
            "n_poles_stabilized": model.n_stabilized, "past_horizon": int(model.past_horizon),
            "pod_energy_10": pr.pod.energy_fraction(10)}


def design_lqr(c: ControlConfig, cm: ControlModel) -> tuple[LQR, float]:
    """The LQR on (A~_w, B~_u) for ``control.objective`` and ``control.weight``, and the relative
    residual of its Riccati equation (:func:`dynobs.control.lqr.dare_residual`)."""
    Q = weight_matrix(c.objective, cm.k, cm.C_p)
    lq = lqr_gain(cm.A_w, cm.B_u, Q, c.weight)
    return lq, dare_residual(cm.A_w, cm.B_u, Q, c.weight, lq.P)


def controller_of(cm: ControlModel, lq: LQR) -> cl.Controller:
    """The identified controller: the observer (6.1) and u(n) = K Y_e(n)."""
    return cl.Controller(cm.A_s, cm.L, cm.B_u, lq.K)


def rho_feedforward(ctrl: cl.Controller) -> float:
    """Spectral radius of A~_s + B~_u K: the controller fed by s alone."""
    return float(np.abs(np.linalg.eigvals(ctrl.A_s + ctrl.B_u @ ctrl.K)).max())


def fit_energy_of(cm: ControlModel, plan: Plan, Y: np.ndarray, s: np.ndarray, u: np.ndarray) -> float:
    """FIT (4.9) of the energy of (6.1) driven by s and u against that of Y, over ``validation.window``.

    Parameters
    ----------
    cm : ControlModel
    plan : Plan
        The observer starts from Y_e = 0 at ``plan.val_i0``; the FIT is over ``plan.window``.
    Y : (k, n_time) ndarray
        POD coefficients of the testing run.
    s, u : (n_time,) ndarray
        Its input sensor and actuator signal (zeros for an unforced run).
    """
    n0, (a, b) = plan.val_i0, plan.window
    Y_e = cm.estimate(s[n0:], u[n0:])  # Eq. (6.1) from Y_e = 0
    return fit_percent(energy(Y)[a:b], energy(Y_e)[a - n0 : b - n0])  # Eq. (4.9)
