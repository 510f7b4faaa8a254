"""Identification of the dynamic observer (§4.3-4.4 and Appendix A of [1]).

The paper identifies a model (4.1)/(A 1) from the input s(n) (the wall sensor) to the
outputs Y(n) (the POD coefficients, Eq. 4.2a), of order k with D = 0, and writes it in POD
coordinates as the observer (4.3): A~_s = C A C^-1, L~ = C B.

Modules, in the order of the default method (``ident.method=markov``,
:func:`~dynobs.ident.methods.identify_markov`):

``horizons``  the one home of the horizon rules (feasibility and ranges), used by the plan and every method
``markov``    least-squares Markov parameters of the causal Wiener filter, past horizon by a criterion
``regularization``  priors on the Markov parameters with hyperparameters from the data
``noise``     white sensor noise taken out of the fit (the sensor reconstructed from Y, how coloured its residual is)
``realize``   stable realization from the input-weighted, zero-padded Hankel matrix
``flow``      the correction of C that keeps A~_w (4.8) stable
``subspace``  the paper's MOESP/N4SID (``ident.method=subspace``), with pole reflection
``refit``     output-error least squares for B, D, x0 (used by ``subspace``)
``model``     :class:`StateSpace`; ``config``: :class:`IdentConfig`; ``methods``: the registry

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from .config import IdentConfig
from .horizons import Horizons, plan_horizons, short_record_warning
from .flow import FlowCorrection, stabilize_flow
from .markov import MarkovFit, fpe_horizon, inputs_gram, lagged, lagged_gram, lagged_inputs, markov_parameters
from .methods import METHODS, identify, identify_markov
from .model import StateSpace, spectral_radius
from .noise import SensorNoise, colour, sensor_noise
from .realize import Realization, hankel_gram, stable_realization
from .regularization import Prior, choose_prior
from .refit import fit_input_matrices
from .subspace import (INSTRUMENTS, STABILIZE, block_hankel, estimate_delay, identify_subspace,
                       max_past_horizon, stabilize_poles)

__all__ = [
    "IdentConfig", "METHODS", "identify", "identify_markov", "identify_subspace", "StateSpace",
    "spectral_radius", "MarkovFit", "markov_parameters", "fpe_horizon", "lagged", "lagged_gram",
    "Realization", "stable_realization", "hankel_gram", "FlowCorrection", "stabilize_flow",
    "fit_input_matrices", "block_hankel", "estimate_delay", "max_past_horizon", "stabilize_poles",
    "INSTRUMENTS", "STABILIZE", "Horizons", "plan_horizons", "short_record_warning", "inputs_gram", "lagged_inputs",
    "Prior", "choose_prior", "SensorNoise", "sensor_noise", "colour",
]
