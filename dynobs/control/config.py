"""``control.*``: §6 of [1], the controlled observer, its LQR and the closed loop.

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

#: ``control.method``: ``none`` skips §6 (the observer task's default); ``lqr`` is the paper's design
METHODS = ("none", "lqr")
#: ``control.objective``: energy (Q = I) or the downstream sensor (Q = C~_p^T C~_p)
OBJECTIVES = ("energy", "cp")
#: ``control.design``: the model the LQR is designed on (:func:`dynobs.tasks.control_design.design_lqr`)
DESIGNS = ("paper", "feedforward")
#: ``control.excitation.kind``
EXCITATIONS = ("white", "prbs")


@dataclass
class ExcitationConfig:
    """``control.excitation.*``: the frequency-rich actuator signal of the learning run (§6 of [1]).

    Attributes
    ----------
    kind : str
        ``white``: u(n) ~ N(0, amplitude^2), i.i.d.; ``prbs``: a random binary signal
        +-amplitude whose value is redrawn every ``hold`` samples.
    amplitude : float
        Standard deviation (white) or level (prbs) of u, in the units of the actuator's
        force amplitude (``solver.actuator.amplitude`` or the GL Gaussian).
    hold : int
        Samples each value is held (1: a new value at every sample).
    seed : int
        Generator of the learning run's u.
    seed_test : int
        Generator of the u of the validation run with both inputs.
    """

    kind: str = "white"
    amplitude: float = 1.0
    hold: int = 1
    seed: int = 11
    seed_test: int = 12

    def validate(self) -> None:
        """Raise ``ValueError`` naming the ``control.excitation.*`` key of an invalid value."""
        if self.kind not in EXCITATIONS:
            raise ValueError(f"control.excitation.kind={self.kind!r} is not one of {list(EXCITATIONS)}")
        if not (math.isfinite(self.amplitude) and self.amplitude > 0):
            raise ValueError(f"control.excitation.amplitude={self.amplitude} must be a positive finite number")
        if self.hold < 1:
            raise ValueError(f"control.excitation.hold={self.hold} must be >= 1 sample")
        for key in ("seed", "seed_test"):
            v = getattr(self, key)
            if not 0 <= v < 2**63:
                raise ValueError(f"control.excitation.{key}={v} must be an integer in [0, 2**63)")


@dataclass
class ControlConfig:
    """``control.*``: §6 of [1] (LQR on A~_w, B~_u); ``method: none`` skips it.

    Attributes
    ----------
    method : str
        ``none`` or ``lqr``.
    objective : str
        ``energy`` (Q = I: the energy in the window) or ``cp`` (Q = C~_p^T C~_p: the
        variance of the downstream sensor).
    weight : float
        l of the cost sum_n Y^T Q Y + l^2 u^2.
    design : str
        ``paper``: the LQR on (A~_w, B~_u), the flow model fed with its own estimate of s
        (§6 of [1]); ``feedforward``: on (A~_s, B~_u), the controller's own dynamics with s an
        exogenous input: for an actuator downstream of the sensor, whose action s never sees,
        A~_s + B~_u K is then the closed loop and stable by construction.
    window : list of two floats or None
        Streamwise extent (x_min, x_max) of the control model's Omega_snap, a part of the
        data's snapshot window ((200, 700) in [1]); None: the whole window.
    t_start : float
        The observer (from Y_e = 0) and the controller start at this time of the testing run.
    excitation : ExcitationConfig
    reference : bool
        Compute the LQG controller of the true system where the solver has ``true_system``.
    fields_at : list of float
        Instants of the testing run at which fields are compared open vs closed loop.
    """

    method: str = "none"
    objective: str = "energy"
    weight: float = 1.0
    design: str = "paper"
    window: list[float] | None = None
    t_start: float = 0.0
    excitation: ExcitationConfig = field(default_factory=ExcitationConfig)
    reference: bool = True
    fields_at: list[float] = field(default_factory=lambda: [5000.0, 8000.0])

    def validate(self) -> None:
        """Raise ``ValueError`` naming the ``control.*`` key of an invalid value."""
        if self.method not in METHODS:
            raise ValueError(f"control.method={self.method!r} is not one of {list(METHODS)}")
        if self.objective not in OBJECTIVES:
            raise ValueError(f"control.objective={self.objective!r} is not one of {list(OBJECTIVES)}")
        if self.design not in DESIGNS:
            raise ValueError(f"control.design={self.design!r} is not one of {list(DESIGNS)}")
        if not (math.isfinite(self.weight) and self.weight > 0):
            raise ValueError(f"control.weight={self.weight} (l) must be a positive finite number")
        if self.window is not None:
            w = list(self.window)
            if len(w) != 2 or not all(math.isfinite(v) for v in w) or not w[0] < w[1]:
                raise ValueError(f"control.window={w} must be [x_min, x_max] with x_min < x_max (or null)")
        if not (math.isfinite(self.t_start) and self.t_start >= 0):
            raise ValueError(f"control.t_start={self.t_start} must be a finite time >= 0")
        if not all(math.isfinite(t) and t >= 0 for t in self.fields_at):
            raise ValueError(f"control.fields_at={list(self.fields_at)} must hold finite times >= 0")
        self.excitation.validate()
