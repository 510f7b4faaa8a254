"""``python -m dynobs.data verify <path> [--remove]``: check cache entries in full.

Also ``import FILE --to DATASET.zarr`` and ``check DATASET`` (:mod:`dynobs.data.cli`: the
open dataset format).

``<path>`` is one entry (a dataset, POD or impulse-response directory, or an open-format
dataset ``NAME.zarr``) or any directory above entries (``outputs/cache``). Every file of every
entry is hashed again and its arrays checked finite against the entry's content id
(``content.json``; a ``.zarr`` dataset's seal, :func:`dynobs.data.open_format.check_zarr`);
one line per entry says ``ok``, or what is wrong with which file. ``--remove`` deletes the
cache entries that fail, so that the next run rebuilds them; a ``.zarr`` dataset is never
removed (no run rebuilds it: the line says to import its file again). Exit status: 0 if every
entry is sound, 1 if some are not, 2 if ``<path>`` holds no entry.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .cache import discard
from .cli import add_commands, run_command
from .integrity import CONTENT_FILE, DamagedEntry, check_entry, find_entries, guess_kind
from .open_format import BULK, RECORD, check_zarr, find_datasets


def _verify_datasets(root: Path, out) -> tuple[int, int]:
    """Check every open-format dataset below ``root`` in full; returns (sound, not sound)."""
    good = bad = 0
    for path in find_datasets(root):
        try:
            rec = check_zarr(path, full=True)
            if not rec.info.get("snapshots_finite", True):
                raise DamagedEntry(path, f"{BULK}/c", "holds NaN or Inf")
        except DamagedEntry as exc:
            bad += 1
            label = "UNSEALED" if exc.file == RECORD and exc.reason.startswith("missing") else "DAMAGED"
            print(f"{label:<8} {'zarr':<8} {path}: {exc.file}: {exc.reason} -- import its file again "
                  "(python -m dynobs.data import FILE --to DATASET.zarr --overwrite)", file=out)
            continue
        good += 1
        print(f"ok       {'zarr':<8} {path}  (content id {rec.content_id}, {len(rec.files)} files)", file=out)
    return good, bad


def verify(root: Path, *, remove: bool = False, out=None) -> tuple[int, int]:
    """Check every entry below ``root`` in full (open-format datasets too); returns (sound, not sound).

    One line per entry goes to ``out`` (default: ``sys.stdout`` at the time of the call).
    """
    out = sys.stdout if out is None else out
    good, bad = _verify_datasets(root, out)
    datasets = find_datasets(root)
    for entry in find_entries(root):
        if any(entry == d or d in entry.parents for d in datasets):
            continue  # (a directory inside a .zarr dataset: checked with it)
        kind = guess_kind(entry)
        try:
            rec = check_entry(entry, kind, full=True)
            if rec is not None and not rec.finite:
                raise DamagedEntry(entry, ", ".join(rec.nonfinite_files()), "holds NaN or Inf")
        except DamagedEntry as exc:
            bad += 1
            action = "removed; the next run rebuilds it" if remove else \
                "delete it (or rerun with --remove) and the next run rebuilds it"
            label = "UNSEALED" if exc.file == CONTENT_FILE and exc.reason.startswith("missing") else "DAMAGED"
            print(f"{label:<8} {kind:<8} {entry}: {exc.file}: {exc.reason} -- {action}", file=out)
            if remove:
                discard(entry)
            continue
        good += 1
        print(f"ok       {kind:<8} {entry}  (content id {rec.content_id}, {len(rec.files)} files)", file=out)
    return good, bad


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m dynobs.data", description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="command", required=True)
    v = sub.add_parser("verify", help="check cache entries in full against their content ids")
    v.add_argument("path", type=Path)
    v.add_argument("--remove", action="store_true", help="delete the entries that fail")
    add_commands(sub)
    args = ap.parse_args(argv)
    if args.command != "verify":
        return run_command(args)
    if not args.path.exists():
        print(f"error: {args.path} does not exist", file=sys.stderr)
        return 2
    good, bad = verify(args.path, remove=args.remove)
    if good + bad == 0:
        print(f"error: {args.path} holds no cache entry (dataset, POD basis, impulse response, sealed arrays "
              "or .zarr dataset)", file=sys.stderr)
        return 2
    print(f"{good + bad} entries: {good} sound, {bad} damaged")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
