"""``ident.*``: the learning section and the identification method."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..checks import require_finite

#: ``ident.method`` -> what it is (the functions are registered in :data:`dynobs.ident.METHODS`)
METHOD_NAMES = ("markov", "subspace")
#: ``ident.instruments`` of the subspace method (:mod:`dynobs.ident.subspace`)
INSTRUMENTS = ("past_inputs", "past_inputs_outputs")
#: ``ident.stabilize`` of the subspace method
STABILIZE = ("none", "reflect", "clip")
#: ``ident.horizon_criterion`` (:func:`dynobs.ident.markov.fpe_horizon`)
HORIZON_CRITERIA = ("fpe", "hq", "bic")
#: ``ident.regularization`` (:mod:`dynobs.ident.regularization`)
REGULARIZATIONS = ("ridge", "ml", "gcv", "tc", "dc", "delay")
#: ``ident.noise_model`` (:mod:`dynobs.ident.noise`)
NOISE_MODELS = ("auto", "white", "none")


@dataclass
class IdentConfig:
    """``ident.*``: the learning section and the identification method.

    ``method=markov`` (default, :mod:`dynobs.ident.markov`): least-squares Markov parameters
    of the causal Wiener filter (past horizon by ``horizon_criterion``, prior by
    ``regularization``), stable realization, stable flow model. ``method=subspace``
    (:mod:`dynobs.ident.subspace`): MOESP/N4SID as in the paper, with ``instruments``,
    ``future_horizon``, ``instrument_energy``, ``stabilize`` and ``estimate_x0``.
    """

    method: str = "markov"  #: markov (least-squares Markov parameters) | subspace (MOESP/N4SID)
    instruments: str = "past_inputs"  #: subspace: past_inputs (PI-MOESP) | past_inputs_outputs (PO-MOESP/N4SID)
    order: int | None = None  #: model order; None = pod.k (the paper's choice)
    past_horizon: int | None = None  #: P (markov) / p (subspace), in samples; None = chosen from the data
    max_past_horizon: int | None = None  #: markov: largest P the criterion considers; None = n_snap // (n_inputs + 2)
    future_horizon: int = 5  #: subspace: f, in samples; (f - 1) * n_outputs >= order
    ridge: float = 1e-6  #: markov: relative Tikhonov regularisation of the input Gram matrix
    horizon_criterion: str = "hq"  #: markov: how P is chosen when ident.past_horizon is null: fpe | hq | bic
    regularization: str = "ridge"  #: markov: the prior on the Markov parameters (dynobs.ident.regularization)
    noise_model: str = "auto"  #: markov: white sensor noise out of the fit: auto (if the residual of C~ Y is white) | white | none
    max_rho_w: float | None = None  #: markov: radius for the poles of A~_w (4.8); None = exp(-1/n_snap)
    instrument_energy: float | None = None  #: subspace: keep the principal components of U_p holding this energy
    stabilize: str = "none"  #: subspace: none | reflect | clip unstable poles before refitting B
    n_snap: int = 2000  #: length of the learning section, in samples
    section: int = 0  #: learning section i starts at t0 + i * dt_section
    t0: float = 2500.0  #: start of learning section 0 in the learning run
    dt_section: float = 500.0  #: shift between consecutive learning sections
    estimate_x0: bool = True  #: subspace: fit the initial state together with B

    def validate(self) -> None:
        """Raise ``ValueError`` naming the ``ident.*`` key of an invalid value."""
        require_finite(self, "ident")
        if self.method not in METHOD_NAMES:
            raise ValueError(f"ident.method={self.method!r} is not one of {list(METHOD_NAMES)}")
        if self.instruments not in INSTRUMENTS:
            raise ValueError(f"ident.instruments={self.instruments!r} is not one of {list(INSTRUMENTS)}")
        if self.horizon_criterion not in HORIZON_CRITERIA:
            raise ValueError(f"ident.horizon_criterion={self.horizon_criterion!r} is not one of {list(HORIZON_CRITERIA)}")
        if self.regularization not in REGULARIZATIONS:
            raise ValueError(f"ident.regularization={self.regularization!r} is not one of {list(REGULARIZATIONS)}")
        if self.noise_model not in NOISE_MODELS:
            raise ValueError(f"ident.noise_model={self.noise_model!r} is not one of {list(NOISE_MODELS)}")
        if self.stabilize not in STABILIZE:
            raise ValueError(f"ident.stabilize={self.stabilize!r} is not one of {list(STABILIZE)}")
        if self.order is not None and self.order < 1:
            raise ValueError(f"ident.order={self.order} must be >= 1 (or null for pod.k)")
        if self.past_horizon is not None and self.past_horizon < 1:
            raise ValueError(f"ident.past_horizon={self.past_horizon} must be >= 1 (or null: chosen from the data)")
        if self.max_past_horizon is not None and not 1 <= self.max_past_horizon < self.n_snap // 2:
            raise ValueError(f"ident.max_past_horizon={self.max_past_horizon} must lie in [1, n_snap/2="
                             f"{self.n_snap // 2}) (or null: n_snap // 3)")
        if self.future_horizon < 2:
            raise ValueError(f"ident.future_horizon={self.future_horizon} must be >= 2")
        if not (math.isfinite(self.ridge) and 0.0 <= self.ridge <= 1.0):
            raise ValueError(f"ident.ridge={self.ridge} must lie in [0, 1]")
        if self.max_rho_w is not None and not 0.0 < self.max_rho_w < 1.0:
            raise ValueError(f"ident.max_rho_w={self.max_rho_w} must lie in (0, 1) (or null: exp(-1/n_snap))")
        if self.instrument_energy is not None and not 0.0 < self.instrument_energy <= 1.0:
            raise ValueError(f"ident.instrument_energy={self.instrument_energy} must lie in (0, 1] (or null)")
        if self.n_snap < 10:
            raise ValueError(f"ident.n_snap={self.n_snap} must be >= 10 samples (the paper uses 2000)")
        if self.section < 0:
            raise ValueError(f"ident.section={self.section} must be >= 0")
        if not (math.isfinite(self.t0) and self.t0 >= 0):
            raise ValueError(f"ident.t0={self.t0} must be a finite time >= 0")
        if not (math.isfinite(self.dt_section) and self.dt_section >= 0):
            raise ValueError(f"ident.dt_section={self.dt_section} must be a finite interval >= 0")
