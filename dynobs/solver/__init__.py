"""Noise-amplifier solvers (§2 of [1]), registered by name (the ``solver.name`` config key).

``base``             the :class:`~dynobs.solver.base.Solver` interface and the registry
``spectral``         Chebyshev collocation and quadrature
``baseflow``         the Blasius similarity solution
``blasius``          linearised Navier--Stokes of the boundary layer (the paper's flow)
``ginzburg_landau``  the linearised Ginzburg--Landau amplifier (a built-in flow in small)

Solver modules are imported on first use (:func:`get_solver`).

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

from .base import REGISTRY, Solver, TrueSystem, get_solver

__all__ = ["REGISTRY", "Solver", "TrueSystem", "get_solver"]
