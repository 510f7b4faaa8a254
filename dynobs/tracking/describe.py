"""What a run's flow is, in words, for titles, captions and reports: read from its solver config.

Figures, recordings and reports name the sensors and the flow of the run they show,
never those of the boundary layer by default: each source says what its sensors are
(``sensor_words``: a wall-shear sensor of Eq. (2.3) of [1] reads "wall shear at x = 200",
the Ginzburg–Landau sensor "Re q over a Gaussian (σ = 1) at x = -7"); the flow itself is
the first line of its source's module docstring.

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import pandas as pd

from dynobs.sources import REGISTRY, get_source


@dataclass(frozen=True)
class FlowWords:
    """The words of one run's flow.

    Attributes
    ----------
    flow : str
        What is solved, e.g. "Blasius boundary-layer solver (...)".
    sensor_s, sensor_cp : str
        The input sensor s and the downstream sensor c_p, each with its position.
    x_s : float or None
        The position of s (for marks on figures).
    field : str
        The name of the first field component as the figures call it ("u", "Re q").
    """

    flow: str
    sensor_s: str
    sensor_cp: str
    x_s: float | None
    field: str


def flow_words(solver_cfg: Any, solver_name: str | None = None, field: str | None = None) -> FlowWords:
    """The words of the flow of ``solver_cfg`` (a ``solver.*`` config; ``solver_name`` for its docstring).

    Parameters
    ----------
    solver_cfg : dataclass or DictConfig
        The run's ``solver`` config.
    solver_name : str, optional
        ``solver.name``; default ``solver_cfg.name``.
    field : str, optional
        The first field component ("u", "re"); "re" reads "Re q".
    """
    name = solver_name or getattr(solver_cfg, "name", None) or "?"
    if solver_cfg is None or name not in REGISTRY:
        s, cp, x_s = "the input sensor s", "the downstream sensor c_p", None
    else:  # each source says what its sensors are (dynobs.sources.base.Source.sensor_words)
        source = get_source(name)
        s, cp = source.sensor_words(solver_cfg)
        x_s = float(source.input_sensor_x(solver_cfg))
    return FlowWords(flow=_flow_line(name), sensor_s=s, sensor_cp=cp, x_s=x_s, field=field_label(field or "u"))


def field_label(component: str) -> str:
    """The name of a field component in a title: ``"re"``, ``"im"`` (of a complex q) read ``"Re q"``, ``"Im q"``."""
    return {"re": "Re q", "im": "Im q"}.get(component, component)


#: the parameters of Figure 10 held fixed while the other is swept
FIG10_KEYS = ("ident.n_snap", "pod.k")


def fixed_parameters(jobs, keys: list[str]) -> dict:
    """Figure 10's parameters not swept and held at one value by every job (``{"pod.k": 90}``),
    and the sensor noise G / var(s) where it is not zero."""
    out = {}
    for k in (*FIG10_KEYS, "solver.sensor_noise"):
        if k not in keys and k in jobs:
            vals = pd.to_numeric(jobs[k], errors="coerce").dropna().unique()
            if vals.size == 1 and (k in FIG10_KEYS or vals[0] != 0):
                out[k] = float(vals[0])
    return out


def _flow_line(solver_name: str) -> str:
    """The first line of the solver module's docstring (``solver=<name>``), without its final full stop."""
    try:
        doc = (get_source(solver_name).__doc__ or "").strip().splitlines()
    except (KeyError, ValueError, ImportError):
        doc = []
    return doc[0].rstrip(".") if doc else f"solver={solver_name}"


__all__ = ["FlowWords", "flow_words", "field_label", "fixed_parameters", "FIG10_KEYS"]
