"""Blasius base flow in the units of [1]: inlet displacement thickness and U_inf.

The base flow U_0 of [1] (section 2.1) is a zero-pressure-gradient boundary layer
on the domain (0, 1000) x (0, 40), non-dimensionalised by the displacement
thickness delta_0* at the computational inlet x = 0 and the free-stream velocity
U_inf, with Re_{delta_0*} = U_inf delta_0* / nu = 1000.

This module provides the **Blasius similarity solution**, i.e. the
boundary-layer (parabolised) approximation of the flat-plate flow, *not* the
steady Navier--Stokes solution that [1] computed with Nek5000. For a flat plate
the second-order (displacement) correction to boundary-layer theory vanishes --
the parabolic displacement body induces no pressure gradient -- so the two
solutions differ by relative terms of O(Re_x^{-1}) (up to logarithms; Van Dyke
1964), and the non-uniformity is confined near the leading edge. Here the leading
edge (the virtual origin) lies x0 = Re_{delta_0*} / beta^2 ~ 337.7 delta_0*
upstream of the inlet, where Re_x = Re_{delta_0*} x0 ~ 3.4e5, so the relative
difference is ~1e-5 or less everywhere in the domain: far below the sensitivity
of the quantities the profile is used for (local stability, the linearised
operator). The small wall-normal velocity V = O(Re_x^{-1/2}) is kept; it is
consistent with U to the order of the approximation (U_x + V_y = 0 holds
exactly). Not represented: the influence of the outflow and upper boundaries of
the Navier--Stokes domain of [1].

Scalings
--------
With beta = int_0^inf (1 - f') d eta = 1.7207876575 and X = x + x0 the
distance from the virtual origin (both in units of delta_0*), R = re_inlet:

* x0 = R / beta^2 (so that delta*(0) = 1),
* eta = y sqrt(R / X),
* delta*(x) = beta sqrt(X / R) = sqrt(1 + x / x0),
* Re_{delta*}(x) = R sqrt(1 + x / x0),
* U = f'(eta),   V = (eta f' - f) / (2 sqrt(R X)).

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014), "A dynamic observer to
    capture and control perturbation energy in noise amplifiers".
[2] Schlichting & Gersten, Boundary-Layer Theory, 8th ed., Springer (2000), §7.2.
[3] Van Dyke, Perturbation Methods in Fluid Mechanics, Academic Press (1964), ch. VII.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

log = logging.getLogger(__name__)

__all__ = [
    "BLASIUS_DISPLACEMENT",
    "BlasiusSolution",
    "BlasiusBaseFlow",
    "blasius_similarity",
    "blasius_base_flow",
    "virtual_origin",
    "displacement_thickness",
    "local_reynolds",
]

#: Published value of int_0^inf (1 - f') d eta for f''' + f f''/2 = 0.
BLASIUS_DISPLACEMENT = 1.7207876575


@dataclass(frozen=True)
class BlasiusSolution:
    """Numerical solution of f''' + f f''/2 = 0, f(0) = f'(0) = 0, f'(inf) = 1.

    Attributes
    ----------
    fpp0 : float
        Wall shear f''(0).
    displacement_constant : float
        beta = int_0^inf (1 - f') d eta = lim (eta - f).
    eta_max : float
        End of the integration interval; beyond it the asymptotic values
        f = eta - beta, f' = 1, f'' = 0 are returned (the neglected terms are
        O(exp(-eta_max^2 / 4))).
    dense : object
        The dense output (``scipy.integrate.OdeSolution``, an 8th-order
        DOP853 interpolant) of (f, f', f'') on [0, eta_max].
    """

    fpp0: float
    displacement_constant: float
    eta_max: float
    dense: Any

    def __call__(self, eta: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
        """Evaluate f, f', f'' at ``eta`` (any shape, eta >= 0).

        Parameters
        ----------
        eta : array_like
            Similarity coordinate(s), non-negative.

        Returns
        -------
        f, fp, fpp : ndarray, each of the shape of ``eta``

        Raises
        ------
        ValueError
            If any eta is negative or not finite.
        """
        eta = np.asarray(eta, dtype=float)
        if not np.all(np.isfinite(eta)) or np.any(eta < 0.0):
            raise ValueError(
                "eta must be finite and >= 0 (the wall is at eta = 0); "
                f"received min(eta) = {np.nanmin(eta) if eta.size else 'empty'}"
            )
        flat = eta.ravel()
        out = np.empty((3, flat.size))
        inside = flat <= self.eta_max
        if np.any(inside):
            out[:, inside] = self.dense(flat[inside])
        outside = ~inside
        out[0, outside] = flat[outside] - self.displacement_constant
        out[1, outside] = 1.0
        out[2, outside] = 0.0
        return (out[0].reshape(eta.shape), out[1].reshape(eta.shape),
                out[2].reshape(eta.shape))

    def fppp(self, eta: ArrayLike) -> NDArray:
        """Return f''' = -f f''/2 at ``eta`` (the Blasius equation itself)."""
        f, _, fpp = self(eta)
        return -0.5 * f * fpp


def _rhs(_eta: float, z: NDArray) -> NDArray:
    return np.array([z[1], z[2], -0.5 * z[0] * z[2]])


def blasius_similarity(eta_max: float = 20.0, rtol: float = 1e-13,
                       atol: float = 1e-15) -> BlasiusSolution:
    """Solve the Blasius equation by shooting on f''(0).

    Parameters
    ----------
    eta_max : float
        Far-field end of the shooting interval, where f'(eta_max) = 1 is imposed.
        Must lie in [8, 60]; the default 20 leaves an O(exp(-100)) truncation.
    rtol, atol : float
        Tolerances of the DOP853 integration (``scipy.integrate.solve_ivp``).

    Returns
    -------
    BlasiusSolution

    Raises
    ------
    ValueError
        If ``eta_max`` is outside [8, 60] or a tolerance is not positive.

    Notes
    -----
    1. Brent's method on s = f''(0) for g(s) = f'(eta_max; s) - 1 (xtol 1e-15), in a
       bracket of relative width 2e-6 around the estimate from the group invariance
       of the Blasius equation (or [0.2, 0.5] if that fails to bracket).
    2. One final integration with dense output at the root.
    3. beta = eta_max - f(eta_max), exact up to exponentially small terms.
    """
    if not 8.0 <= eta_max <= 60.0:
        raise ValueError(f"eta_max must lie in [8, 60]; received eta_max={eta_max}")
    if rtol <= 0.0 or atol <= 0.0:
        raise ValueError(f"rtol and atol must be > 0; received rtol={rtol}, atol={atol}")

    def integrate(s: float, dense: bool = False):
        return solve_ivp(_rhs, (0.0, eta_max), [0.0, 0.0, s], method="DOP853",
                         rtol=rtol, atol=atol, dense_output=dense)

    def residual(s: float) -> float:
        return float(integrate(s).y[1, -1] - 1.0)

    # Starting estimate from the group invariance f(eta) = l F(l eta): F''(0) = 1 gives
    # f''(0) = l^3 with l = F'(inf)^(-1/2); the bracket is then tight (few iterations).
    s0 = float(integrate(1.0).y[1, -1]) ** -1.5
    lo, hi = s0 * (1.0 - 1e-6), s0 * (1.0 + 1e-6)
    if not residual(lo) < 0.0 < residual(hi):
        lo, hi = 0.2, 0.5
    s = brentq(residual, lo, hi, xtol=1e-15, rtol=4 * np.finfo(float).eps)
    sol = integrate(s, dense=True)
    if not sol.success:  # pragma: no cover - DOP853 on a smooth ODE
        raise RuntimeError(f"Blasius integration failed: {sol.message}")
    beta = eta_max - float(sol.y[0, -1])
    log.debug("Blasius: f''(0)=%.15f, beta=%.15f", s, beta)
    return BlasiusSolution(fpp0=float(s), displacement_constant=beta,
                           eta_max=float(eta_max), dense=sol.sol)


@dataclass(frozen=True)
class BlasiusBaseFlow:
    """Blasius base flow and its derivatives on a grid (inlet units).

    All arrays have the broadcast shape of the ``x`` and ``y`` inputs.

    Attributes
    ----------
    u, v : ndarray
        Streamwise and wall-normal velocity.
    u_x, u_y, v_x, v_y : ndarray
        First derivatives.
    u_yy : ndarray
        Second wall-normal derivative of u.
    eta : ndarray
        Similarity coordinate at each point.
    """

    u: NDArray
    v: NDArray
    u_x: NDArray
    u_y: NDArray
    v_x: NDArray
    v_y: NDArray
    u_yy: NDArray
    eta: NDArray


def _check_re(re_inlet: float) -> None:
    if not (np.isfinite(re_inlet) and re_inlet > 0.0):
        raise ValueError(f"re_inlet must be a positive finite Reynolds number; received {re_inlet}")


def virtual_origin(re_inlet: float = 1000.0, beta: float = BLASIUS_DISPLACEMENT) -> float:
    """Distance x0 (in delta_0*) from the leading edge to the inlet: x0 = re_inlet / beta^2."""
    _check_re(re_inlet)
    return re_inlet / beta**2


def displacement_thickness(x: ArrayLike, re_inlet: float = 1000.0) -> NDArray:
    """Local displacement thickness delta*(x)/delta_0* = sqrt(1 + x/x0).

    Raises
    ------
    ValueError
        If x <= -x0 (upstream of the leading edge).
    """
    x0 = virtual_origin(re_inlet)
    x = np.asarray(x, dtype=float)
    if np.any(x <= -x0):
        raise ValueError(f"x must exceed -x0 = {-x0:.6g} (the virtual leading edge); "
                         f"received min(x) = {x.min()}")
    return np.sqrt(1.0 + x / x0)


def local_reynolds(x: ArrayLike, re_inlet: float = 1000.0) -> NDArray:
    """Local Reynolds number Re_{delta*}(x) = re_inlet sqrt(1 + x/x0)."""
    return re_inlet * displacement_thickness(x, re_inlet)


def blasius_base_flow(x: ArrayLike, y: ArrayLike, re_inlet: float = 1000.0,
                      solution: BlasiusSolution | None = None) -> BlasiusBaseFlow:
    """Blasius velocity field and derivatives at points (x, y), inlet units.

    Parameters
    ----------
    x, y : array_like
        Streamwise and wall-normal coordinates in units of delta_0*; they are
        broadcast against each other (e.g. ``x[None, :]``, ``y[:, None]``).
        Requires x > -x0 and y >= 0.
    re_inlet : float
        Re_{delta_0*} at x = 0 (1000 in [1]).
    solution : BlasiusSolution, optional
        A precomputed similarity solution (default: ``blasius_similarity()``).

    Returns
    -------
    BlasiusBaseFlow

    Raises
    ------
    ValueError
        If ``re_inlet`` is not positive, x <= -x0 or y < 0.

    Notes
    -----
    With X = x + x0, g = sqrt(R/X), eta = g y (R = re_inlet):

    * U = f',                         V = (eta f' - f) / (2 sqrt(R X)),
    * U_x = -eta f'' / (2X),          U_y = g f'',     U_yy = g^2 f''',
    * V_y = eta f'' / (2X) = -U_x,
    * V_x = -(eta^2 f'' + eta f' - f) / (4 X sqrt(R X)).
    """
    _check_re(re_inlet)
    sol = blasius_similarity() if solution is None else solution
    x0 = virtual_origin(re_inlet, sol.displacement_constant)
    x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
    if np.any(x <= -x0):
        raise ValueError(f"x must exceed -x0 = {-x0:.6g}; received min(x) = {x.min()}")
    if np.any(y < 0.0):
        raise ValueError(f"y must be >= 0 (wall at y = 0); received min(y) = {y.min()}")
    big_x = x + x0
    g = np.sqrt(re_inlet / big_x)
    eta = g * y
    f, fp, fpp = sol(eta)
    fppp = -0.5 * f * fpp
    sq = np.sqrt(re_inlet * big_x)
    u = fp
    v = (eta * fp - f) / (2.0 * sq)
    u_x = -eta * fpp / (2.0 * big_x)
    u_y = g * fpp
    u_yy = g**2 * fppp
    v_y = eta * fpp / (2.0 * big_x)
    v_x = -(eta**2 * fpp + eta * fp - f) / (4.0 * big_x * sq)
    return BlasiusBaseFlow(u=u, v=v, u_x=u_x, u_y=u_y, v_x=v_x, v_y=v_y,
                           u_yy=u_yy, eta=eta)
