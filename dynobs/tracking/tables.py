"""Results tables: one row per run, and the aggregation of a sweep.

The project-wide table (``tracking.results_table``, default ``outputs/results``) is an
append-only JSON-lines file ``<stem>.jsonl``: a run appends a ``running`` row when it
starts and its final row (``ok``, ``failed``, ``killed``, ``diverged``) when it ends, under
a file lock, so the cost of a run does not grow with the history and parallel jobs do
not lose each other's rows. :func:`load_results` reads it as a tidy frame, the last row
of each run; a ``running`` row whose process is gone (killed by SIGKILL, or a crashed
node) reads as ``incomplete``. ``<stem>.parquet`` and ``<stem>.csv`` are refreshed from it
(atomically) after every run, for people who open tables by hand.

A sweep is aggregated from its own job directories (``metrics.json`` + ``row.json`` per
job): :func:`aggregate_sweep` writes ``results.parquet``/``.csv`` and ``summary.csv``
(mean and standard deviation of the metrics over the learning sections per point of
the swept parameter) in the sweep directory.
"""

from __future__ import annotations

import json
import os
import socket
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from filelock import FileLock

from dynobs.data.cache import atomic_path, write_text_atomic

#: config keys always present in a row of each task, besides the run's own overrides
CORE_KEYS: dict[str, tuple[str, ...]] = {
    "observer": (
        "solver.grid", "pod.k", "pod.n_snap_pod", "ident.n_snap", "ident.section", "ident.instruments",
        "ident.past_horizon", "ident.future_horizon", "ident.stabilize", "data.seed_learn", "data.seed_test",
    ),
    "stability": ("stability.n_cheb", "stability.n_stations"),
    "verify_solver": ("verify.grid",),
    "control": (
        "solver.grid", "pod.k", "ident.section", "control.objective", "control.weight", "control.window",
        "control.excitation.kind", "control.excitation.amplitude", "data.seed_learn", "data.seed_test",
    ),
    "compare": ("solver.grid", "pod.k", "ident.n_snap", "ident.section", "galerkin.k", "data.seed_learn",
                "data.seed_test"),
}
SECTION_KEY = "ident.section"
METRICS = ("fit_energy", "fit_energy_oracle", "fit_mse", "fit_mse_oracle", "fit_y1", "fit_y10", "fit_cp", "rho_A_s", "rho_A_w")
FINAL_STATUSES = ("ok", "failed", "killed", "diverged")


def flatten(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Flatten nested dicts to dotted keys; lists become JSON strings."""
    out: dict[str, Any] = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(flatten(v, key + "."))
        elif isinstance(v, (list, tuple)):
            out[key] = json.dumps(v)
        else:
            out[key] = v
    return out


def run_row(cfg_dict: dict[str, Any], overrides: Iterable[str], task: str) -> dict[str, Any]:
    """The identifying keys of a run: task, experiment, solver, the task's core keys and every override."""
    flat = flatten(cfg_dict)
    solver = flat.get("solver.name") if task in ("observer", "control", "compare") else "blasius"
    keys = [k for k in CORE_KEYS.get(task, ()) if k in flat and flat[k] is not None]
    for o in overrides:
        k = o.split("=", 1)[0].lstrip("+~")
        if not k.startswith("hydra") and k not in keys and k in flat:
            keys.append(k)
    row: dict[str, Any] = {"task": task, "experiment": flat.get("experiment"), "solver": solver}
    row.update({k: flat.get(k) for k in keys})
    row["overrides"] = " ".join(overrides)
    return row


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def process_start(pid: int) -> int | None:
    """Start time of process ``pid`` (clock ticks since boot; Linux), or None if unknown.

    Recorded with the pid of a run, so that a later process that reuses the pid (pids are
    reused quickly in containers) is not taken for the run.
    """
    try:
        return int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[19])
    except (OSError, ValueError, IndexError):
        return None


def resolve_status(row: dict[str, Any]) -> str:
    """``row['status']``, with ``running`` read as ``incomplete`` when its process is gone."""
    status = row.get("status") or "incomplete"
    if status == "running" and row.get("host") == socket.gethostname():
        pid = row.get("pid")
        if not isinstance(pid, (int, float)) or not _pid_alive(int(pid)):
            return "incomplete"
        started = row.get("pid_start")
        now = process_start(int(pid))
        if isinstance(started, (int, float)) and now is not None and int(started) != now:
            return "incomplete"  # the pid now belongs to another process
    return status


def json_value(v: Any) -> Any:
    """A metric as JSON takes it: NumPy scalars as Python numbers, NaN and Inf as None."""
    if isinstance(v, (np.floating, np.integer)):
        v = v.item()
    if isinstance(v, float) and not np.isfinite(v):
        return None
    return v


def append_row(stem: Path | str, row: dict[str, Any]) -> None:
    """Append ``row`` to ``<stem>.jsonl`` (locked) and refresh ``<stem>.parquet`` / ``.csv``."""
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    line = json.dumps({k: json_value(v) for k, v in row.items()}, sort_keys=True, default=str)
    with FileLock(str(stem) + ".lock"):
        with open(stem.with_suffix(".jsonl"), "a", encoding="utf-8") as f:
            f.write(line + "\n")
            f.flush()
            os.fsync(f.fileno())
        df = load_results(stem)
        write_table(df, stem)


def load_results(stem: Path | str) -> pd.DataFrame:
    """The results table: the last row of every run in ``<stem>.jsonl``, statuses resolved."""
    path = Path(stem).with_suffix(".jsonl")
    if not path.exists():
        return pd.DataFrame()
    rows: dict[str, dict[str, Any]] = {}
    with open(path, encoding="utf-8") as f:
        for line in f:
            line = line.strip()
            if not line:
                continue
            try:
                r = json.loads(line)
            except json.JSONDecodeError:  # a line cut by a crash mid-write
                continue
            rid = r.get("run_id") or r.get("run_dir")
            rows[rid] = {**rows.get(rid, {}), **r}
    for r in rows.values():
        r["status"] = resolve_status(r)
    return tidy(pd.DataFrame(list(rows.values())))


def tidy(df: pd.DataFrame) -> pd.DataFrame:
    """Numeric columns as numbers (object columns that parse entirely are converted)."""
    for col in df.columns:
        if df[col].dtype == object and col not in ("status", "error", "overrides", "run_dir", "run_id"):
            conv = pd.to_numeric(df[col], errors="coerce")
            if conv.notna().sum() == df[col].notna().sum() and df[col].notna().any():
                df[col] = conv
    return df


def write_table(df: pd.DataFrame, stem: Path | str) -> tuple[Path, Path]:
    """Write ``<stem>.parquet`` and ``<stem>.csv`` atomically."""
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    df = df.copy()
    for col in df.columns:  # parquet needs one type per column
        if df[col].dtype == object:
            df[col] = df[col].map(lambda v: v if v is None or isinstance(v, str) else json.dumps(v)
                                  if isinstance(v, (list, dict)) else str(v))
    paths = []
    for ext in (".parquet", ".csv"):
        final = stem.with_suffix(ext)
        with atomic_path(final, ext) as tmp:
            if ext == ".parquet":
                df.to_parquet(tmp, index=False)
            else:
                df.to_csv(tmp, index=False)
        paths.append(final)
    return paths[0], paths[1]


def collect_runs(root: Path | str) -> pd.DataFrame:
    """One row per job directory below ``root`` (``row.json`` + ``metrics.json``).

    A job that wrote ``row.json`` but whose ``metrics.json`` is missing or still says
    ``running`` with its process gone is ``incomplete`` (killed by SIGKILL).
    """
    rows = []
    for rfile in sorted(Path(root).rglob("row.json")):
        run_dir = rfile.parent
        try:
            row = json.loads(rfile.read_text())
        except json.JSONDecodeError:
            row = {}
        mfile = run_dir / "metrics.json"
        metrics: dict[str, Any] = {"status": "incomplete", "error": "no metrics.json (killed?)"}
        if mfile.exists():
            try:
                metrics = json.loads(mfile.read_text())
            except json.JSONDecodeError:
                metrics = {"status": "incomplete", "error": "metrics.json unreadable"}
        r = {"run_dir": str(run_dir), **row, **metrics}
        r["status"] = resolve_status(r)
        if r["status"] == "incomplete" and not r.get("error"):
            r["error"] = "the run was killed before it finished (no final metrics)"
        rows.append(r)
    return tidy(pd.DataFrame(rows))


def swept_keys(df: pd.DataFrame) -> list[str]:
    """Config keys that vary across the jobs, apart from the learning section."""
    keys = []
    for col in df.columns:
        if "." not in col or col == SECTION_KEY or col.startswith(("paper_", "seconds")):
            continue
        if df[col].astype(str).nunique() > 1:
            keys.append(col)
    return keys


def summarize(df: pd.DataFrame, keys: list[str]) -> pd.DataFrame:
    """Mean, std and counts of the metrics per point (over sections); failures and divergences counted."""
    ok = df[df["status"] == "ok"]
    rows = []
    for point, g in df.groupby(keys, dropna=False, sort=True):
        point = point if isinstance(point, tuple) else (point,)
        good = ok.loc[ok.index.intersection(g.index)]
        row: dict[str, Any] = dict(zip(keys, point))
        row["n_jobs"] = len(g)
        row["n_ok"] = len(good)
        row["n_failed"] = int(g["status"].isin(["failed", "killed", "incomplete"]).sum())
        # a diverged observer has a non-finite FIT: count it rather than let the mean skip it
        n_div = int((g["status"] == "diverged").sum())
        if len(good) and "fit_energy" in good:
            n_div += int(pd.to_numeric(good["fit_energy"], errors="coerce").isna().sum())
        row["n_diverged"] = n_div
        for m in METRICS:
            if m in good:
                v = pd.to_numeric(good[m], errors="coerce")
                row[f"{m}_mean"] = v.mean()
                row[f"{m}_std"] = v.std(ddof=1) if v.count() > 1 else np.nan
        rows.append(row)
    return pd.DataFrame(rows)


def saturation(summary: pd.DataFrame, key: str, tol: float = 1.0) -> float | None:
    """Smallest value of ``key`` whose mean FIT is within ``tol`` points of the best mean."""
    s = summary.dropna(subset=["fit_energy_mean"]).sort_values(key)
    if s.empty:
        return None
    best = s["fit_energy_mean"].max()
    return float(s.loc[s["fit_energy_mean"] >= best - tol, key].iloc[0])


def aggregate_sweep(sweep_dir: Path | str) -> tuple[pd.DataFrame, pd.DataFrame, list[str]]:
    """Results table and ``summary.csv`` of one sweep directory; returns (results, summary, swept keys)."""
    sweep_dir = Path(sweep_dir)
    df = collect_runs(sweep_dir)
    if df.empty:
        raise ValueError(f"{sweep_dir} holds no job directory with a row.json; is it a sweep directory?")
    write_table(df, sweep_dir / "results")
    keys = swept_keys(df) or [SECTION_KEY]
    summary = summarize(df, keys)
    write_text_atomic(sweep_dir / "summary.csv", summary.to_csv(index=False))
    return df, summary, keys
