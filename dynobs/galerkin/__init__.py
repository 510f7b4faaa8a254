"""§3 and §5.1 of [1]: the Galerkin reduced-order model and its Kalman filter.

``config``   :class:`GalerkinConfig` (``galerkin.*``), a light module
``rom``      POD of the impulse response in the energy inner product, projection (3.1),
             exact zero-order-hold discretisation (3.2), Kalman predictor (3.3)-(3.4)

The full system it is projected from (operator, noise input, energy inner product over
the whole domain, impulse response) is what a source with the capability ``full_state``
provides (:class:`dynobs.sources.base.FullSystem`).

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from ..sources.base import FullSystem
from .config import RICCATI, GalerkinConfig
from .rom import (ContinuousROM, DiscreteROM, GalerkinObserver, ImpulsePOD, discretise, galerkin_observer,
                  impulse_pod, kalman_gain, project)

__all__ = [
    "RICCATI", "ContinuousROM", "DiscreteROM", "FullSystem", "GalerkinConfig", "GalerkinObserver", "ImpulsePOD",
    "discretise", "galerkin_observer", "impulse_pod", "kalman_gain", "project",
]
