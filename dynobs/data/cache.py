"""The content-addressed cache: entries built once, sealed, and checked every time they are opened.

Atomic writes and :func:`config_hash` (which names cache entries) live in
:mod:`dynobs.data.atomic` and are re-exported here.

* :func:`cached_entry` — an entry (a directory named by the hash of what it was computed
  from) that is built once, under a file lock so that parallel jobs asking for it build
  it once, and checked against its content id (:mod:`dynobs.data.integrity`) every time
  it is opened. A sound entry is read without a lock (a read-only cache is usable); a
  damaged or incomplete one is rebuilt with a warning naming the file at fault, or, if
  the cache cannot be written, refused with one line saying which file and how to
  rebuild it. :func:`cached_dataset` is the entry of a simulated dataset,
  :func:`cached_arrays` the entry of a few computed arrays (e.g. controller gains).
"""

from __future__ import annotations

import json
import logging
import os
import secrets
import shutil
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
from filelock import FileLock, Timeout

from .atomic import _json_default, atomic_path, config_hash, save_npz_atomic, write_json_atomic, write_text_atomic
from .integrity import DamagedEntry, Record, check_entry, seal
from .store import load_dataset

log = logging.getLogger(__name__)

__all__ = ["CacheUnusable", "atomic_path", "cached_arrays", "cached_dataset", "cached_entry", "config_hash", "discard", "publish",
           "save_npz_atomic", "write_json_atomic", "write_text_atomic"]


class CacheUnusable(RuntimeError):
    """A cache entry that is missing or damaged and cannot be (re)built here (one line)."""


def publish(partial: Path | str, path: Path | str, kind: str, info: dict | None = None) -> Record:
    """Seal the complete build ``partial`` (content id written last) and rename it to ``path``.

    An entry already at ``path`` (one that holds too little) is swapped out only now, so
    that readers keep using it while the new one is built.
    """
    rec = seal(partial, kind, info)
    path = Path(path)
    aside = _rename_aside(path) if path.exists() else None
    os.replace(partial, path)
    if aside is not None:
        _remove(aside)
    return Record(path, rec.kind, rec.content_id, rec.files, rec.info)


def _rename_aside(path: Path) -> Path:
    aside = path.with_name(f"{path.name}.discarded-{os.getpid()}-{secrets.token_hex(3)}")
    os.replace(path, aside)
    return aside


def _remove(path: Path) -> None:
    if path.is_dir():
        shutil.rmtree(path, ignore_errors=True)
    else:
        path.unlink(missing_ok=True)


def discard(path: Path | str) -> None:
    """Remove an entry: renamed aside first (atomic; readers holding its files keep them), then deleted."""
    _remove(_rename_aside(Path(path)))


def _writable(directory: Path) -> str | None:
    """None if entries can be built in ``directory``, else why not."""
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        return exc.strerror or str(exc)
    if not os.access(directory, os.W_OK):
        return "read-only file system" if os.statvfs(directory).f_flag & os.ST_RDONLY else "permission denied"
    return None


@contextmanager
def _build_lock(path: Path, what: str) -> Iterator[None]:
    """The lock of one entry; says so when it waits for another process."""
    lock = FileLock(str(path.with_name(path.name + ".lock")))
    try:
        lock.acquire(timeout=2.0)
    except Timeout:
        log.info("waiting for another process that is building %s %s", what, path)
        lock.acquire()
    try:
        yield
    finally:
        lock.release()


def _open_sound(path: Path, kind: str, accept: Callable[[Record], str | None] | None
                ) -> tuple[Record | None, str | None, bool]:
    """(record, None, False) for a sound accepted entry, else (None, why it must be built, damaged?)."""
    try:
        rec = check_entry(path, kind)
        why = accept(rec) if rec is not None and accept is not None else None
    except DamagedEntry as exc:
        return None, f"{exc.file}: {exc.reason}", True
    if rec is None or why is not None:
        return None, why, False
    return rec, None, False


def cached_entry(
    path: Path | str,
    build: Callable[[Path], Any],
    *,
    kind: str,
    what: str,
    key: str = "data.cache_dir",
    accept: Callable[[Record], str | None] | None = None,
) -> Record:
    """The sound entry at ``path``, built by ``build(path)`` if it is absent, damaged or not accepted.

    Parameters
    ----------
    path : path
        The entry directory (its name: a label and the hash of what determines it).
    build : callable(path)
        Leaves a sealed entry at ``path`` (usually: writes ``<path>.partial`` and calls
        :func:`publish`).
    kind : str
        ``dataset``, ``pod`` or ``impulse`` (:mod:`dynobs.data.integrity`).
    what : str
        What the entry is, for messages ("learning dataset").
    key : str
        The config key that places the cache, for messages.
    accept : callable(Record) -> str or None, optional
        Why a sound entry does not serve (e.g. it holds too few POD modes), or None if it
        does; an entry that does not serve is rebuilt. It may raise ``DamagedEntry``.

    Returns
    -------
    Record
        Of the checked entry.

    Raises
    ------
    CacheUnusable
        If the entry must be built but its directory cannot be written, or writing it fails.
    """
    path = Path(path)
    return cached_entries({"entry": path}, "entry", lambda names: build(path), kind=kind, what={"entry": what},
                          key=key, lock=path, accept=accept)


def cached_entries(
    paths: Mapping[str, Path],
    want: str,
    build: Callable[[list[str]], Any],
    *,
    kind: str,
    what: Mapping[str, str],
    key: str = "data.cache_dir",
    lock: Path | str,
    accept: Callable[[Record], str | None] | None = None,
) -> Record:
    """The sound entry ``paths[want]``; entries that one computation makes together are built together.

    If ``paths[want]`` must be built, every entry of ``paths`` that is absent, damaged or not
    accepted is built with it, by one call ``build(names)`` (the names to build, in the order
    of ``paths``; it leaves each sealed at its path, usually through :func:`publish`), under
    one lock ``<lock>.lock`` that every builder of these entries takes. A single entry is
    :func:`cached_entry`, with the same checks, warnings and errors.
    """
    path = Path(paths[want])
    rec, problem, _ = _open_sound(path, kind, accept)
    if rec is not None:
        return rec  # no lock needed to read a sound entry
    why_not = _writable(path.parent)
    if why_not is not None:
        if problem is not None:
            raise CacheUnusable(
                f"{what[want]} {path} is not usable ({problem}) and cannot be rebuilt: {path.parent} is not "
                f"a writable directory ({why_not}); make it writable and rerun (it is rebuilt automatically), "
                f"or set {key} to a writable directory")
        raise CacheUnusable(f"{what[want]} {path} is not in the cache and cannot be made: {path.parent} is not "
                            f"a writable directory ({why_not}); set {key} to a writable directory")
    with _build_lock(Path(lock), what[want]):
        names = []
        for name, p in paths.items():
            p = Path(p)
            rec, problem, damaged = _open_sound(p, kind, accept)  # another process may have built it meanwhile
            if rec is not None:
                continue
            if damaged and p.exists():
                log.warning("%s %s is damaged or incomplete (%s); rebuilding it", what[name], p, problem)
                discard(p)
            elif p.exists():  # sound but short: replaced when the new one is published
                log.info("%s %s %s; rebuilding it", what[name], p, problem)
            names.append(name)
        if want in names:
            try:
                build(names)
            except OSError as exc:  # a full disk, a quota, permissions inside the cache
                for name in names:  # what was written of them is of no use
                    _remove(Path(paths[name]).with_name(Path(paths[name]).name + ".partial"))
                raise CacheUnusable(f"building {what[want]} {path} failed: {exc}; free space there or set {key} "
                                    "to another directory") from exc
        rec = check_entry(path, kind)
        if rec is None:
            raise RuntimeError(f"building {what[want]} left nothing at {path}")
    return rec


def cached_dataset(
    cache_dir: Path | str,
    key: Mapping[str, Any],
    make: Callable[[Path], Any],
    *,
    label: str = "dataset",
    what: str = "dataset",
):
    """Return the dataset addressed by ``key``, simulating it with ``make`` if absent or damaged.

    Parameters
    ----------
    cache_dir : path
        Usually ``outputs/cache/datasets``.
    key : mapping
        Everything that determines the data: solver config, seed, length.
        Its hash names the directory; it is also stored as ``key.json``.
    make : callable(path)
        Writes the dataset at ``path`` with a :class:`dynobs.data.DatasetWriter`
        (which seals it: content id written last).
    label : str
        Prefix of the directory name, for people browsing the cache.
    what : str
        What the dataset is, for messages.

    Returns
    -------
    Dataset
        With its ``content_id``.

    Raises
    ------
    ValueError
        If the simulation produced NaN or Inf (the entry is not kept).

    Notes
    -----
    A per-dataset file lock makes concurrent callers wait for the first one instead of
    simulating the same data twice; a caller waiting for a killed one takes over (the
    lock dies with its holder) and resumes from its checkpoint if the solver has one.
    """
    path = Path(cache_dir) / f"{label}-{config_hash(key)}"
    want = json.loads(json.dumps(dict(key), sort_keys=True, default=_json_default))

    def same_key(rec: Record) -> None:
        try:
            got = json.loads((rec.path / "key.json").read_text(encoding="utf-8"))
        except (OSError, ValueError):
            raise DamagedEntry(rec.path, "key.json", "missing or unreadable") from None
        if got != want:
            raise DamagedEntry(rec.path, "key.json", "is not the key this entry's name was made from")

    def build(p: Path) -> None:
        partial = p.with_name(p.name + ".partial")
        partial.mkdir(parents=True, exist_ok=True)
        write_json_atomic(partial / "key.json", dict(key))  # sealed with the data
        log.info("simulating %s into %s", what, p)
        make(p)

    rec = cached_entry(path, build, kind="dataset", what=what, accept=same_key)
    if not rec.finite:
        try:
            discard(path)
        except OSError:
            pass
        raise ValueError(f"{what}: the simulation produced NaN or Inf (in {', '.join(rec.nonfinite_files())}); "
                         "the solver config is unstable or overflows: check solver.*")
    return load_dataset(path, record=rec)


def cached_arrays(
    path: Path | str,
    compute: Callable[[], Mapping[str, np.ndarray]],
    *,
    what: str,
    accept: Callable[[Mapping[str, np.ndarray]], str | None] | None = None,
) -> dict[str, np.ndarray]:
    """A few named arrays computed once and kept as a sealed entry (``<path>/arrays.npz``).

    Checked like every entry (:func:`cached_entry`, kind ``arrays``): an entry whose file
    was altered, cut or replaced is rebuilt with a warning; ``python -m dynobs.data verify``
    sees it.

    Parameters
    ----------
    path : path
        The entry directory (a label and the hash of what determines the arrays).
    compute : callable() -> mapping name -> ndarray
    what : str
        What the arrays are, for messages.
    accept : callable(arrays) -> str or None, optional
        Why sound arrays do not serve (e.g. a shape that is not the system's), or None.
    """
    path = Path(path)

    def build(p: Path) -> None:
        partial = p.with_name(p.name + ".partial")
        partial.mkdir(parents=True, exist_ok=True)
        save_npz_atomic(partial / "arrays.npz", **{k: np.asarray(v) for k, v in compute().items()})
        publish(partial, p, "arrays")

    def read(rec: Record) -> dict[str, np.ndarray]:
        with np.load(rec.path / "arrays.npz") as z:
            return {k: z[k] for k in z.files}

    def serves(rec: Record) -> str | None:
        if not rec.finite:
            raise DamagedEntry(rec.path, "arrays.npz", "holds NaN or Inf")
        return accept(read(rec)) if accept is not None else None

    return read(cached_entry(path, build, kind="arrays", what=what, accept=serves))
