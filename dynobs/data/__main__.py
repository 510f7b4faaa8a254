"""``python -m dynobs.data verify <path> [--remove]``: check cache entries in full.

Also ``import FILE --to DATASET.zarr`` and ``check DATASET`` (:mod:`dynobs.data.cli`: the
open dataset format).

``<path>`` is one entry (a dataset, POD or impulse-response directory) or any directory
above entries (``outputs/cache``). Every file of every entry is hashed again and its
arrays checked finite against the entry's content id (``content.json``); one line per
entry says ``ok``, or what is wrong with which file. ``--remove`` deletes the entries that
fail, so that the next run rebuilds them. Exit status: 0 if every entry is sound, 1 if
some are not, 2 if ``<path>`` holds no entry.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .cache import discard
from .cli import add_commands, run_command
from .integrity import CONTENT_FILE, DamagedEntry, check_entry, find_entries, guess_kind


def verify(root: Path, *, remove: bool = False, out=sys.stdout) -> tuple[int, int]:
    """Check every entry below ``root`` in full; returns (sound, not sound)."""
    good = bad = 0
    for entry in find_entries(root):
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
        print(f"error: {args.path} holds no cache entry (dataset, POD basis, impulse response or sealed arrays)", file=sys.stderr)
        return 2
    print(f"{good + bad} entries: {good} sound, {bad} damaged")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
