"""Atomic writes, content hashes and the content-addressed cache of simulated datasets.

The one copy of three things every stage that writes to disk needs:

* :func:`atomic_path` — write to a temporary name next to the target, rename when
  complete (:func:`os.replace`), so a reader never sees a half-written file; with
  :func:`write_json_atomic`, :func:`save_npz_atomic`, :func:`write_text_atomic`;
* :func:`config_hash` — a stable short hash of a JSON-serialisable mapping
  (keys sorted), which names cache entries;
* :func:`cached_dataset` — a dataset simulated once per key, under a file lock so
  that parallel jobs asking for the same data simulate it once.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
from filelock import FileLock

log = logging.getLogger(__name__)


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
        tmp.write_text(json.dumps(obj, indent=2, sort_keys=True, default=_json_default))


def write_text_atomic(path: Path | str, text: str) -> None:
    """Write ``text`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def save_npz_atomic(path: Path | str, **arrays: np.ndarray) -> None:
    """``np.savez(path, **arrays)`` atomically (``path`` should end in ``.npz``)."""
    with atomic_path(path, ".npz") as tmp:
        np.savez(tmp, **arrays)


def cached_dataset(
    cache_dir: Path | str,
    key: Mapping[str, Any],
    make: Callable[[Path], Any],
    *,
    label: str = "dataset",
):
    """Return the dataset addressed by ``key``, simulating it with ``make`` if absent.

    Parameters
    ----------
    cache_dir : path
        Usually ``outputs/cache/datasets``.
    key : mapping
        Everything that determines the data: solver config, seed, length.
        Its hash names the directory; it is also stored as ``key.json``.
    make : callable(path)
        Writes the dataset at ``path`` (with a :class:`dynobs.data.DatasetWriter`).
    label : str
        Prefix of the directory name, for people browsing the cache.

    Notes
    -----
    A per-dataset file lock makes concurrent callers wait for the first one
    instead of simulating the same data twice.
    """
    from .store import load_dataset

    cache_dir = Path(cache_dir)
    cache_dir.mkdir(parents=True, exist_ok=True)
    name = f"{label}-{config_hash(key)}"
    path = cache_dir / name
    if (path / "meta.json").exists():
        return load_dataset(path)
    with FileLock(str(cache_dir / f"{name}.lock")):
        if not (path / "meta.json").exists():
            log.info("simulating %s into %s", label, path)
            make(path)
            write_json_atomic(path / "key.json", dict(key))
        else:
            log.info("dataset %s appeared while waiting for its lock", path)
    return load_dataset(path)
