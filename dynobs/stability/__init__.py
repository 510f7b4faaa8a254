"""Local (parallel-flow) linear stability of §2.2 of [1].

Modules
-------
``orr_sommerfeld``  collocation grids, the Orr--Sommerfeld operator, temporal and
                    spatial eigenvalue problems
``branches``        spatial modes: Newton refinement, TS selection, continuation
``blasius``         the paper's boundary layer: neutral curve (Fig. 2), critical Re,
                    dispersion relation (Fig. 3), group velocity, N-factor
``verify``          the LNS solver against this theory (numerics only)
``config``          the ``stability.*`` and ``verify.*`` schemas

Names are imported lazily, so ``dynobs.stability.config`` loads no numerics.

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

import importlib

_EXPORTS = {
    "orr_sommerfeld": ("CollocationGrid", "OrrSommerfeld", "grid_channel", "grid_boundary_layer",
                       "make_operator", "poiseuille_operator", "blasius_operator",
                       "temporal_eigenvalues", "spatial_eigenvalues"),
    "branches": ("SpatialMode", "refine_spatial_mode", "select_ts_mode", "ts_spatial_mode",
                 "continue_spatial_mode", "track_spatial_branch"),
    "blasius": ("neutral_frequencies", "CriticalPoint", "critical_reynolds", "DispersionRelation",
                "spatial_dispersion", "n_factor", "StabilityAnalysis", "run_stability_analysis"),
    "config": ("StabilityConfig", "VerifyConfig"),
}
_WHERE = {name: mod for mod, names in _EXPORTS.items() for name in names}
__all__ = sorted(_WHERE)


def __getattr__(name: str):
    if name in _WHERE:
        return getattr(importlib.import_module(f".{_WHERE[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
