"""§6 of [1]: control of the noise amplifier with the identified observer.

``config``        :class:`ControlConfig` (``control.*``)
``excitation``    the frequency-rich actuator signal of the learning run
``model``         the controlled observer (6.1) from a model identified with inputs (s, u)
``lqr``           the LQR gain on (A~_w, B~_u) (python-control) and the weight matrices
``closed_loop``   the closed loop on impulse-response convolutions, its spectral radius
``reference``     the LQG controller of the true system (where the solver provides it)
``window``        the control model's part of the snapshot window

Importing the package loads only the config (the run schema imports it).

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from .config import EXCITATIONS, METHODS, OBJECTIVES, ControlConfig, ExcitationConfig

__all__ = ["ControlConfig", "ExcitationConfig", "METHODS", "OBJECTIVES", "EXCITATIONS"]
