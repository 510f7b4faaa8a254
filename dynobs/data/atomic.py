"""Atomic writes and content hashes: the bottom of :mod:`dynobs.data` (imports nothing of it).

* :func:`atomic_path` — write to a temporary name next to the target, rename when
  complete (:func:`os.replace`), so a reader never sees a half-written file; with
  :func:`write_json_atomic`, :func:`save_npz_atomic`, :func:`write_text_atomic`
  (text always UTF-8, whatever the locale);
* :func:`config_hash` — a stable short hash of a JSON-serialisable mapping (keys sorted).
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np


def _json_default(o: Any) -> Any:
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.bool_):
        return bool(o)
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"cannot serialise {type(o).__name__} as JSON")


def config_hash(payload: Mapping[str, Any]) -> str:
    """Stable short hash (16 hex digits of SHA-256) of a JSON-serialisable mapping, keys sorted."""
    text = json.dumps(payload, sort_keys=True, default=_json_default)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


@contextmanager
def atomic_path(path: Path | str, suffix: str = "") -> Iterator[Path]:
    """Yield a temporary path next to ``path``; rename it to ``path`` if the block succeeds.

    ``suffix`` is appended to the temporary name (e.g. ``".npz"`` for writers that
    add an extension when it is missing). On an exception the temporary file is
    removed and ``path`` is left as it was.
    """
    path = Path(path)
    tmp = path.with_name(f"{path.name}.tmp{os.getpid()}{suffix}")
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_json_atomic(path: Path | str, obj: Any) -> None:
    """Write ``obj`` as indented JSON (keys sorted) to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(obj, indent=2, sort_keys=True, default=_json_default), encoding="utf-8")


def write_text_atomic(path: Path | str, text: str) -> None:
    """Write ``text`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def save_npz_atomic(path: Path | str, **arrays: np.ndarray) -> None:
    """``np.savez(path, **arrays)`` atomically (``path`` should end in ``.npz``)."""
    with atomic_path(path, ".npz") as tmp:
        np.savez(tmp, **arrays)
