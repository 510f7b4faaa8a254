"""The project-wide results table, by hand: rebuild it from the run directories, or refresh its views.

    python -m dynobs.results rebuild [--root outputs] [--table outputs/results]
    python -m dynobs.results refresh [--table outputs/results]

``rebuild`` reads every run directory below ``--root`` (``row.json`` + ``metrics.json``,
as :func:`dynobs.tracking.tables.job_row`; the cache and directories starting with a dot
are skipped) and writes ``<table>.jsonl`` again, one final row per run, atomically; the
previous file is kept as ``<table>.jsonl.bak``. ``refresh`` rewrites ``<table>.parquet``
and ``<table>.csv`` from ``<table>.jsonl``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from .data.atomic import write_text_atomic
from .tracking.tables import job_row, json_value, refresh_table, table_file


def run_directories(root: Path) -> list[Path]:
    """Every directory below ``root`` that holds a ``row.json``, apart from the cache and hidden ones."""
    out = []
    for f in sorted(Path(root).rglob("row.json")):
        parts = f.parent.relative_to(root).parts
        if not any(p.startswith(".") or p == "cache" for p in parts):
            out.append(f.parent)
    return out


def rebuild(root: Path | str, table: Path | str) -> int:
    """Write ``<table>.jsonl`` from the run directories below ``root``; the number of runs."""
    root, table = Path(root), Path(table)
    lines = []
    for run_dir in run_directories(root):
        row = job_row(run_dir)
        row.setdefault("run_id", str(run_dir))
        lines.append(json.dumps({k: json_value(v) for k, v in row.items()}, sort_keys=True, default=str))
    path = table_file(table, ".jsonl")
    table.parent.mkdir(parents=True, exist_ok=True)
    if path.exists():
        os.replace(path, table_file(table, ".jsonl.bak"))
    write_text_atomic(path, "".join(line + "\n" for line in lines))
    refresh_table(table)
    return len(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m dynobs.results", description=__doc__.split("\n\n")[0])
    ap.add_argument("command", choices=("rebuild", "refresh"))
    ap.add_argument("--root", type=Path, default=Path("outputs"), help="where the run directories are (outputs)")
    ap.add_argument("--table", type=Path, default=Path("outputs/results"),
                    help="the table's stem, tracking.results_table (outputs/results)")
    args = ap.parse_args(argv)
    if args.command == "rebuild":
        if not args.root.is_dir():
            print(f"error: --root {args.root} is not a directory", file=sys.stderr)
            return 2
        n = rebuild(args.root, args.table)
        print(f"{table_file(args.table, '.jsonl')}: {n} runs from {args.root}")
    else:
        df = refresh_table(args.table)
        print(f"{table_file(args.table, '.parquet')}: {len(df)} runs")
    return 0


if __name__ == "__main__":
    sys.exit(main())
