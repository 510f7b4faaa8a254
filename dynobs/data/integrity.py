"""Content ids of cache entries: what makes a directory of arrays trustworthy.

A cache entry (a dataset, a POD basis with its coefficients, an impulse response) is a
directory whose files are listed in ``content.json`` with their sizes, their hashes and
whether their arrays are finite. ``content.json`` is written last (:func:`seal`), inside
the entry's ``.partial`` directory just before it is renamed into place, so an entry
without it is incomplete (an older dynobs, or a build that was interrupted) and is
never trusted.

:func:`check_entry` checks an entry each time it is opened, cheaply:

* ``content.json`` reads, is of the expected kind, and its content id matches its file list;
* every listed file is there with its recorded size;
* every small file (metadata, signals, grid, the POD arrays of a small flow) is hashed
  again, and its arrays checked finite: metadata and signals are verified on every load;
* a bulk file (``snapshots.npy``, gigabytes on the paper grid, and any file over
  :data:`BULK_BYTES`: a paper-grid POD basis, a full-state impulse response, which a sweep
  reads in every job) is hashed and checked
  finite in full when it was written (at :func:`seal`), whenever its size or
  modification/change time differ from those recorded (writing to a file updates its
  change time, which no user call can set back), and on demand (``full=True``,
  ``python -m dynobs.data verify <path>``).

A file that fails raises :class:`DamagedEntry`, naming the entry, the file and what is
wrong. Hashes are BLAKE2b (``hashlib``; the fastest strong hash of the standard library
here); an ``.npz`` is hashed member by member (the zip container stores write times, its
members do not), so identical arrays give identical content ids whenever they are written.
"""

from __future__ import annotations

import hashlib
import io
import json
import logging
import os
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .atomic import write_json_atomic

log = logging.getLogger(__name__)

CONTENT_FILE = "content.json"
CONTENT_FORMAT = 1
#: files checked by size and time stamps between full checks (everything else is hashed on every load)
BULK_FILES = ("snapshots.npy",)
#: files larger than this are bulk too: checked by size and time stamps between full checks
BULK_BYTES = 2**24
KINDS = ("dataset", "pod", "impulse", "arrays")
#: name prefixes of the state a resumable build keeps next to an entry's files (not content)
BUILD_STATE = ("checkpoint", "signals_partial")
_CHUNK = 1 << 25  # bytes read at a time when hashing a bulk file


class DamagedEntry(RuntimeError):
    """A cache entry whose content does not match its content id (or that has none).

    Attributes
    ----------
    path : Path
        The entry (directory).
    file : str
        The file at fault, relative to the entry.
    reason : str
        What is wrong with it.
    """

    def __init__(self, path: Path | str, file: str, reason: str) -> None:
        self.path, self.file, self.reason = Path(path), file, reason
        super().__init__(f"{self.path}: {file}: {reason}")


@dataclass(frozen=True)
class Record:
    """What ``content.json`` says of an entry that passed :func:`check_entry`.

    Attributes
    ----------
    path : Path
    kind : str
        ``dataset``, ``pod`` or ``impulse``.
    content_id : str
        Hash of the kind and of every file's hash.
    files : dict
        File name -> ``{"size", "hash", "finite", "mtime_ns", "ctime_ns"}``.
    info : dict
        Small facts the builder recorded (e.g. ``n_modes`` of a POD entry).
    """

    path: Path
    kind: str
    content_id: str
    files: dict = field(default_factory=dict)
    info: dict = field(default_factory=dict)

    @property
    def finite(self) -> bool:
        """True if every array of the entry was finite when it was hashed."""
        return all(f.get("finite", True) for f in self.files.values())

    def nonfinite_files(self) -> list[str]:
        return sorted(n for n, f in self.files.items() if not f.get("finite", True))


def _hasher() -> Any:
    return hashlib.blake2b(digest_size=16)


def _finite(a: np.ndarray) -> bool:
    return bool(np.isfinite(a).all()) if a.dtype.kind in "fc" else True


def _read_npy_header(f: io.BufferedReader) -> tuple[tuple[int, ...], np.dtype, int]:
    version = np.lib.format.read_magic(f)
    if version == (1, 0):
        shape, _, dtype = np.lib.format.read_array_header_1_0(f)
    else:
        shape, _, dtype = np.lib.format.read_array_header_2_0(f)
    return tuple(shape), dtype, f.tell()


def _scan_npy(path: Path) -> tuple[str, bool]:
    """Hash and finiteness of an ``.npy`` file, streamed (memory independent of its size)."""
    h = _hasher()
    with open(path, "rb") as f:
        try:
            shape, dtype, offset = _read_npy_header(f)
        except (ValueError, OSError, EOFError) as exc:
            raise ValueError(f"not a readable .npy file ({exc})") from None
        expected = offset + int(np.prod(shape, dtype=np.int64)) * dtype.itemsize
        size = os.fstat(f.fileno()).st_size
        if size != expected:
            raise ValueError(f"{size} bytes where its header announces {expected} (truncated or overwritten)")
        f.seek(0)
        h.update(f.read(offset))
        finite = True
        step = max(1, _CHUNK // dtype.itemsize) * dtype.itemsize
        while True:
            buf = f.read(step)
            if not buf:
                break
            h.update(buf)
            if finite and dtype.kind in "fc":
                finite = _finite(np.frombuffer(buf, dtype=dtype))
    return h.hexdigest(), finite


def _scan_npz(path: Path) -> tuple[str, bool]:
    """Hash of the members (name, bytes) of an ``.npz`` in name order, and their finiteness."""
    h = _hasher()
    finite = True
    try:
        with zipfile.ZipFile(path) as z:
            for name in sorted(z.namelist()):
                raw = z.read(name)  # checks the member's CRC-32
                h.update(f"{name}:{len(raw)}\n".encode())
                h.update(raw)
                finite = finite and _finite(np.lib.format.read_array(io.BytesIO(raw), allow_pickle=False))
    except (zipfile.BadZipFile, ValueError, OSError, EOFError, KeyError) as exc:
        raise ValueError(f"not a readable .npz archive ({exc})") from None
    return h.hexdigest(), finite


def _scan_small(path: Path) -> tuple[str, bool]:
    raw = path.read_bytes()
    h = _hasher()
    h.update(raw)
    finite = True
    try:
        if path.suffix == ".json":
            json.loads(raw)
        elif path.suffix == ".npy":
            finite = _finite(np.lib.format.read_array(io.BytesIO(raw), allow_pickle=False))
    except (ValueError, OSError, EOFError) as exc:
        raise ValueError(f"not readable ({exc})") from None
    return h.hexdigest(), finite


def scan_file(path: Path) -> tuple[str, bool]:
    """(hash, finite) of one file of an entry; raises ``ValueError`` if it cannot be read as its type."""
    path = Path(path)
    if path.suffix == ".npz":
        return _scan_npz(path)
    if path.suffix == ".npy" and path.name in BULK_FILES:
        return _scan_npy(path)
    return _scan_small(path)


def _stamp(path: Path) -> dict[str, int]:
    st = path.stat()
    return {"size": st.st_size, "mtime_ns": st.st_mtime_ns, "ctime_ns": st.st_ctime_ns}


def _content_id(kind: str, files: dict[str, dict]) -> str:
    h = _hasher()
    h.update(f"{kind}\n".encode())
    for name in sorted(files):
        h.update(f"{name}:{files[name]['hash']}\n".encode())
    return h.hexdigest()


def _entry_files(directory: Path) -> list[Path]:
    return sorted(p for p in directory.iterdir()
                  if p.is_file() and p.name != CONTENT_FILE and ".tmp" not in p.name
                  and not p.name.endswith(".lock") and not p.name.startswith(BUILD_STATE))


def seal(directory: Path | str, kind: str, info: dict | None = None) -> Record:
    """Hash every file of ``directory`` (in full), record it in ``content.json``, written last.

    Parameters
    ----------
    directory : path
        The entry, complete (usually its ``.partial`` directory, renamed into place after).
    kind : str
        One of :data:`KINDS`.
    info : dict, optional
        Small JSON-serialisable facts stored with the record (``Record.info``).

    Returns
    -------
    Record
    """
    if kind not in KINDS:
        raise ValueError(f"kind={kind!r} is not one of {KINDS}")
    directory = Path(directory)
    files: dict[str, dict] = {}
    for p in _entry_files(directory):
        try:
            digest, finite = scan_file(p)
        except ValueError as exc:
            raise DamagedEntry(directory, p.name, str(exc)) from None
        files[p.name] = {"hash": digest, "finite": finite, **_stamp(p)}
    cid = _content_id(kind, files)
    record = {"format": CONTENT_FORMAT, "kind": kind, "content_id": cid, "files": files, "info": dict(info or {})}
    write_json_atomic(directory / CONTENT_FILE, record)
    return Record(directory, kind, cid, files, dict(info or {}))


def _read_record(path: Path, kind: str | None) -> dict:
    cfile = path / CONTENT_FILE
    if not cfile.exists():
        raise DamagedEntry(path, CONTENT_FILE, "missing: the entry has no content id (written by an older "
                                               "dynobs, or its build was interrupted), so it is not trusted")
    try:
        rec = json.loads(cfile.read_text(encoding="utf-8"))
        files = rec["files"]
        ok = isinstance(files, dict) and rec.get("format") == CONTENT_FORMAT and \
            rec.get("content_id") == _content_id(rec["kind"], files)
    except (ValueError, KeyError, TypeError, OSError) as exc:
        raise DamagedEntry(path, CONTENT_FILE, f"unreadable ({exc})") from None
    if not ok:
        raise DamagedEntry(path, CONTENT_FILE, "does not match its own content id (edited or damaged)")
    if kind is not None and rec["kind"] != kind:
        raise DamagedEntry(path, CONTENT_FILE, f"is the record of a {rec['kind']} entry, not of a {kind}")
    return rec


def check_entry(path: Path | str, kind: str | None = None, *, full: bool = False) -> Record | None:
    """Check a cache entry against its content id; ``None`` if ``path`` does not exist.

    Parameters
    ----------
    path : path
        The entry directory.
    kind : str, optional
        Expected kind; None accepts any.
    full : bool
        Hash every file in full, bulk files included.

    Returns
    -------
    Record or None

    Raises
    ------
    DamagedEntry
        Naming the file at fault: missing, of another size, another content, unreadable,
        or non-finite where it was finite.
    """
    path = Path(path)
    if not path.exists():
        return None
    if not path.is_dir():
        raise DamagedEntry(path, ".", "is a file, not an entry directory")
    rec = _read_record(path, kind)
    files: dict[str, dict] = rec["files"]
    restamped = False
    for name, want in files.items():
        p = path / name
        try:
            stamp = _stamp(p)
        except FileNotFoundError:
            raise DamagedEntry(path, name, "missing (deleted?)") from None
        if stamp["size"] != want["size"]:
            raise DamagedEntry(path, name, f"{stamp['size']} bytes, {want['size']} when it was sealed "
                                           "(truncated or overwritten)")
        bulk = name in BULK_FILES or want["size"] > BULK_BYTES
        changed = stamp["mtime_ns"] != want.get("mtime_ns") or stamp["ctime_ns"] != want.get("ctime_ns")
        if bulk and not full and not changed:
            continue
        try:
            digest, finite = scan_file(p)
        except ValueError as exc:
            raise DamagedEntry(path, name, str(exc)) from None
        if digest != want["hash"]:
            raise DamagedEntry(path, name, "content differs from its content id (overwritten or damaged)")
        if finite != want.get("finite", True):
            raise DamagedEntry(path, name, "finiteness differs from the record")
        if changed:
            want.update(stamp)
            restamped = True
    if restamped:  # the content is unchanged: remember the new time stamps (best effort: may be read-only)
        try:
            write_json_atomic(path / CONTENT_FILE, rec)
        except OSError:
            pass
    return Record(path, rec["kind"], rec["content_id"], files, dict(rec.get("info") or {}))


def guess_kind(path: Path) -> str | None:
    """The kind of an entry directory, from its record or (if it has none) from its files."""
    try:
        return json.loads((path / CONTENT_FILE).read_text(encoding="utf-8")).get("kind")
    except (OSError, ValueError, AttributeError):
        pass
    for marker, kind in (("meta.json", "dataset"), ("pod.npz", "pod"), ("done.json", "impulse"),
                         ("arrays.npz", "arrays")):
        if (path / marker).exists():
            return kind
    return None


def find_entries(root: Path | str) -> list[Path]:
    """Entry directories at or below ``root`` (complete or not; ``.partial`` builds excluded)."""
    root = Path(root)
    if root.is_dir() and guess_kind(root) is not None:
        return [root]
    out = []
    for d in sorted(p for p in root.rglob("*") if p.is_dir()):
        if ".partial" in d.name or ".discarded" in d.name:
            continue
        if guess_kind(d) is not None:
            out.append(d)
    return out
