"""Progress bars that stay clean in a terminal, a pipe and a log file.

:func:`progress` returns a tqdm bar when standard error is a terminal; otherwise
(output piped or redirected, batch jobs) a :class:`LogProgress` that writes one log
line per tenth of the work instead of carriage-return redraws.
"""

from __future__ import annotations

import logging
import sys
import time
from typing import Any

from tqdm import tqdm

log = logging.getLogger("dynobs.progress")


class LogProgress:
    """A tqdm-like counter that logs ``desc: 40% (280/700), 1m52s`` every tenth of ``total``."""

    def __init__(self, total: int, desc: str, unit: str, initial: int = 0, step: float = 0.1) -> None:
        self.total, self.desc, self.unit = max(int(total), 1), desc, unit
        self.n = int(initial)
        self.t0 = time.monotonic()
        self.step = step
        self.next = (int(self.n / self.total / step) + 1) * step

    def update(self, k: int = 1) -> None:
        self.n += k
        frac = self.n / self.total
        if frac + 1e-12 >= self.next:
            dt = time.monotonic() - self.t0
            log.info("%s: %3.0f%% (%d/%d %s), %dm%02ds", self.desc, 100 * frac, self.n, self.total, self.unit,
                     dt // 60, dt % 60)
            while self.next <= frac + 1e-12:
                self.next += self.step

    def close(self) -> None:
        pass

    def __enter__(self) -> LogProgress:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def progress(total: int, desc: str, *, unit: str = "it", enabled: bool = True, initial: int = 0,
             **tqdm_kwargs: Any):
    """A progress bar over ``total`` steps (tqdm on a terminal, log lines otherwise)."""
    if not enabled:
        return tqdm(total=total, disable=True)
    if sys.stderr.isatty():
        return tqdm(total=total, desc=desc, unit=unit, initial=initial, mininterval=1.0, **tqdm_kwargs)
    return LogProgress(total, desc, unit, initial)
