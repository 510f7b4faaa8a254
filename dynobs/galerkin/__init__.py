"""§3 and §5.1 of [1]: the Galerkin reduced-order model and its Kalman filter.

``rom``      POD of the impulse response in the energy inner product, projection (3.1),
             exact zero-order-hold discretisation (3.2), Kalman predictor (3.3)-(3.4)
``systems``  the full systems of the solvers (operator, noise input, energy inner product
             over the whole domain) and their impulse responses

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from .rom import (RICCATI, ContinuousROM, DiscreteROM, FullSystem, GalerkinConfig, GalerkinObserver, ImpulsePOD,
                  discretise, galerkin_observer, impulse_pod, kalman_gain, project)
from .systems import blasius_system, full_system_and_impulse, ginzburg_landau_impulse, ginzburg_landau_system

__all__ = [
    "RICCATI", "ContinuousROM", "DiscreteROM", "FullSystem", "GalerkinConfig", "GalerkinObserver", "ImpulsePOD",
    "discretise", "galerkin_observer", "impulse_pod", "kalman_gain", "project", "blasius_system",
    "full_system_and_impulse", "ginzburg_landau_impulse", "ginzburg_landau_system",
]
