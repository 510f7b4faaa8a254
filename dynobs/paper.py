"""The numbers [1] publishes, each with where it is stated: the one copy.

The report, the figures and the tests read them from here.

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014), "A dynamic observer to
    capture and control perturbation energy in noise amplifiers".
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Published:
    """A value stated in [1].

    Attributes
    ----------
    value : float
    where : str
        Section, equation or figure of [1].
    what : str
        What the number is, in the report's words.
    """

    value: float
    where: str
    what: str


PAPER: dict[str, Published] = {
    # §2.2 local stability (Figures 2, 3)
    "re_crit": Published(520.0, "§2.1-2.2", "critical Re_δ* (local)"),
    "omega_lo_inlet": Published(0.055, "§2.2, Fig. 2", "unstable band at the inlet, lower ω"),
    "omega_hi_inlet": Published(0.13, "§2.2, Fig. 2", "unstable band at the inlet, upper ω"),
    "omega_lo_outlet": Published(0.015, "§2.2, Fig. 2", "unstable band at the outlet, lower ω"),
    "omega_hi_outlet": Published(0.052, "§2.2, Fig. 2", "unstable band at the outlet, upper ω"),
    "group_velocity": Published(0.375, "§2.2, Fig. 3", "group velocity v_g (real-axis)"),
    # §4 the observer
    "pod_energy_10_percent": Published(95.0, "§4.2, Fig. 5", "energy in the first 10 POD modes (%)"),
    "fit_energy": Published(93.72, "§4.5, Eq. (4.9), Fig. 8", "FIT of the energy over the validation window (%)"),
    "t_trans": Published(2000.0, "§4.5", "transient length T_trans"),
    "t_conv": Published(2000.0, "§4.5", "convective time T_conv = (x_end - x_s)/v_g"),
    "first_mode_at_sensor": Published(22.0, "§4.6, Fig. 12", "first POD mode with energy at the sensor"),
    "nsnap_saturation": Published(1500.0, "§4.6, Fig. 10(a)", "N_snap where FIT saturates"),
    "k_plateau": Published(45.0, "§4.6, Fig. 10(b)", "k where FIT plateaus (40-50)"),
    # §6 control
    "energy_reduction": Published(96.81, "§6, Fig. 16(a)", "mean window energy reduction, Q = I (%)"),
    "cp_rms_reduction": Published(88.01, "§6, Fig. 16(b)", "r.m.s. reduction of c_p, Q = C_p*C_p (%)"),
}

#: the unstable bands of §2.2 (inlet units), for figures: (lower, upper) at inlet and outlet
PAPER_BANDS = {
    "inlet": (PAPER["omega_lo_inlet"].value, PAPER["omega_hi_inlet"].value),
    "outlet": (PAPER["omega_lo_outlet"].value, PAPER["omega_hi_outlet"].value),
}

#: the stability numbers compared by the stability task
STABILITY_KEYS = ("re_crit", "omega_lo_inlet", "omega_hi_inlet", "omega_lo_outlet", "omega_hi_outlet",
                  "group_velocity")


def value(key: str) -> float:
    """The published value of ``key``; raises ``KeyError`` listing the known keys."""
    try:
        return PAPER[key].value
    except KeyError:
        raise KeyError(f"{key!r} is not a number of the paper; known: {sorted(PAPER)}") from None
