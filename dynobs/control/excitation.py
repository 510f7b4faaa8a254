"""The frequency-rich actuator signal u of the learning run (§6 of [1], after Hervé et al. 2012).

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
Hervé, Sipp, Schmid & Samuelides, J. Fluid Mech. 702 (2012).
"""

from __future__ import annotations

import numpy as np

from .config import ExcitationConfig


def excitation_signal(cfg: ExcitationConfig, n_time: int, rng: np.random.Generator) -> np.ndarray:
    """u(n), n = 0..n_time-1, each value held over one sampling interval by the solver.

    ``white``: amplitude * N(0, 1) redrawn every ``hold`` samples (flat spectrum up to
    the Nyquist frequency for hold = 1); ``prbs``: amplitude * (+-1) with equal
    probability, redrawn every ``hold`` samples. All draws come from ``rng``.

    Returns
    -------
    u : (n_time,) ndarray
    """
    cfg.validate()
    if n_time < 1:
        raise ValueError(f"n_time={n_time} must be >= 1")
    n_blocks = -(-n_time // cfg.hold)
    if cfg.kind == "white":
        v = rng.standard_normal(n_blocks)
    else:  # prbs
        v = np.where(rng.random(n_blocks) < 0.5, -1.0, 1.0)
    return cfg.amplitude * np.repeat(v, cfg.hold)[:n_time]
