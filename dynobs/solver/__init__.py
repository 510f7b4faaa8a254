"""The built-in noise-amplifier solvers (§2 of [1]), sources of :mod:`dynobs.sources`.

``spectral``         Chebyshev collocation and quadrature
``baseflow``         the Blasius similarity solution
``blasius``          linearised Navier--Stokes of the boundary layer (the paper's flow)
``ginzburg_landau``  the linearised Ginzburg--Landau amplifier (a built-in flow in small)

Each is registered in :data:`dynobs.sources.REGISTRY` and declares its capabilities there;
solver modules are imported on first use (:func:`get_solver`).

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

from ..sources.base import REGISTRY, TrueSystem
from ..sources.base import get_source as get_solver

__all__ = ["REGISTRY", "TrueSystem", "get_solver"]
