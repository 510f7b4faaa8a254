"""The one range check every stage's ``validate()`` starts with: no NaN or Inf in any number.

Comparisons with NaN are all false, so a check written ``if x <= 0: raise`` lets
``x = nan`` through; :func:`require_finite` rejects NaN and Inf in every numeric field of
a config (nested dataclasses, lists and dicts included) before the stage's own range
checks run, naming the key and the value.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator, Mapping
from typing import Any


def _leaves(obj: Any, prefix: str) -> Iterator[tuple[str, Any]]:
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        for f in dataclasses.fields(obj):
            yield from _leaves(getattr(obj, f.name), f"{prefix}.{f.name}" if prefix else f.name)
    elif isinstance(obj, Mapping):
        for k, v in obj.items():
            yield from _leaves(v, f"{prefix}.{k}" if prefix else str(k))
    elif isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            yield from _leaves(v, f"{prefix}[{i}]")
    else:
        yield prefix, obj


def first_nonfinite(obj: Any, prefix: str = "") -> tuple[str, float] | None:
    """(key, value) of the first NaN/Inf number in ``obj`` (a config dataclass or a plain tree), or None."""
    for key, v in _leaves(obj, prefix):
        if isinstance(v, float) and not math.isfinite(v):
            return key, v
    return None


def require_finite(obj: Any, prefix: str) -> None:
    """Raise ``ValueError`` naming the key if any number in ``obj`` is NaN or infinite.

    Parameters
    ----------
    obj : dataclass instance or mapping
        A stage config.
    prefix : str
        Its config group (``"pod"``, ``"solver"``), for the message.
    """
    bad = first_nonfinite(obj, prefix)
    if bad is not None:
        raise ValueError(f"{bad[0]}={bad[1]} must be a finite number (NaN and Inf are accepted by no key)")
