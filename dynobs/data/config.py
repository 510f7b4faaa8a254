"""``data.*``: the learning and testing runs of a task (two noise seeds)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..checks import require_finite

#: which sensors carry the sensor noise (``data.sensor_noise_on``)
SENSOR_NOISE_ON = ("s", "all")


@dataclass
class DataConfig:
    """``data.*``: the learning and testing runs (two noise seeds).

    Attributes
    ----------
    learn_duration : float
        Time units of the learning run; Fig. 10 needs t0 + 9 dt_section + 6000 dt = 37000.
    test_duration : float
        Time units of the testing run.
    seed_learn, seed_test : int
        Seeds of the generators that draw the noise of each run.
    sensor_noise_on : str
        Which sensors carry the white noise of ``solver.sensor_noise``: ``s`` (Eq. 3.4a of [1]: the
        input sensor only) or ``all`` (every sensor signal of the datasets but the actuator's u, each
        with its own G_i = ``solver.sensor_noise`` var(sensor_i), independent of the others).
    cache_dir : str
        Where simulated datasets, POD bases and impulse responses are cached;
        relative paths are taken from the directory dynobs was started in. The
        environment variable ``DYNOBS_CACHE_DIR`` sets it for every run (one cache
        whatever the working directory); a run that is about to fill a new, empty
        cache says so first, with its absolute path.
    """

    learn_duration: float = 45000.0
    test_duration: float = 12000.0
    seed_learn: int = 1
    seed_test: int = 2
    sensor_noise_on: str = "s"
    cache_dir: str = "${oc.env:DYNOBS_CACHE_DIR,outputs/cache}"

    def validate(self) -> None:
        """Raise ``ValueError`` naming the ``data.*`` key of an invalid value."""
        require_finite(self, "data")
        for key in ("learn_duration", "test_duration"):
            v = getattr(self, key)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"data.{key}={v} must be a positive finite duration")
        for key in ("seed_learn", "seed_test"):
            v = getattr(self, key)
            if not 0 <= v < 2**63:
                raise ValueError(f"data.{key}={v} must be an integer in [0, 2**63)")
        if self.sensor_noise_on not in SENSOR_NOISE_ON:
            raise ValueError(f"data.sensor_noise_on={self.sensor_noise_on!r} is not one of {list(SENSOR_NOISE_ON)}")
        if not str(self.cache_dir).strip():
            raise ValueError("data.cache_dir must be a directory path, got an empty string")
