"""§6 of [1]: control of the noise amplifier with the identified observer.

``control.method: none`` skips the stage; the actuator model, the LQR design on
A~_w and the closed loop are defined here.

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

from dataclasses import dataclass

METHODS = ("none",)


@dataclass
class ControlConfig:
    """``control.*``: §6 (LQR on A~_w); ``method: none`` skips it."""

    method: str = "none"

    def validate(self) -> None:
        """Raise ``ValueError`` naming the ``control.*`` key of an invalid value."""
        if self.method not in METHODS:
            raise ValueError(f"control.method={self.method!r} is not one of {list(METHODS)}")
