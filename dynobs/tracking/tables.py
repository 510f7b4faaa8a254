"""Results tables: one row per run, and the aggregation of a sweep.

The project-wide table (``tracking.results_table``, default ``outputs/results``) is an
append-only JSON-lines file ``<stem>.jsonl``: a run appends a ``running`` row when it
starts and its final row (``ok``, ``failed``, ``killed``, ``diverged``) when it ends, under
a file lock, so the cost of a run does not grow with the history and parallel jobs do
not lose each other's rows. :func:`load_results` reads it as a tidy frame, the last row
of each run; a ``running`` row whose process is gone (killed by SIGKILL, or a crashed
node) reads as ``incomplete``. ``<stem>.parquet`` and ``<stem>.csv`` are refreshed from it
(atomically, outside the lock) at the end of every lone run and once at the end of a sweep,
for people who open tables by hand; ``python -m dynobs.results rebuild`` makes the table
again from the run directories.

A sweep is aggregated from its own job directories (``metrics.json`` + ``row.json`` per
job): :func:`aggregate_sweep` writes ``results.parquet``/``.csv`` and ``summary.csv``
(mean and standard deviation of the metrics over the learning sections per point of
the swept parameter) in the sweep directory.
"""

from __future__ import annotations

import json
import logging
import os
import socket
import time
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from filelock import FileLock

from dynobs.data.atomic import atomic_path, write_text_atomic

log = logging.getLogger(__name__)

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
#: statuses of a job that left no result
NOT_RUN = ("failed", "killed", "incomplete", "never-started")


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


#: a running job touches ``<run_dir>/heartbeat`` every HEARTBEAT_SECONDS (dynobs.run.execute)
HEARTBEAT_SECONDS = 60.0
#: a running job of another host whose heartbeat is older than this reads as incomplete (its node crashed)
STALE_SECONDS = 600.0


def resolve_status(row: dict[str, Any]) -> str:
    """``row['status']``, with ``running`` read as ``incomplete`` when its process is gone.

    On this host the process is looked up; for a run of another host (a cluster node) its
    heartbeat file is read: older than :data:`STALE_SECONDS`, the node has crashed or
    the job was killed without a word.
    """
    status = row.get("status") or "incomplete"
    if status == "running" and row.get("host") != socket.gethostname() and row.get("run_dir"):
        try:
            age = time.time() - os.stat(Path(str(row["run_dir"])) / "heartbeat").st_mtime
        except OSError:
            age = None
        if age is not None and age > STALE_SECONDS:
            return "incomplete"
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


def table_file(stem: Path | str, ext: str) -> Path:
    """``<stem><ext>``: the extension appended, never replacing a dot in the name (``x.v1`` -> ``x.v1.jsonl``)."""
    stem = Path(stem)
    return stem.with_name(stem.name + ext)


def append_row(stem: Path | str, row: dict[str, Any], *, refresh: bool = True) -> None:
    """Append ``row`` to ``<stem>.jsonl`` (one locked write of one line), then refresh the views.

    The locked part does not grow with the history: one line is written (after a newline
    if the file ends in a line cut by a crash, so the row never merges into it).
    ``refresh`` rewrites ``<stem>.parquet``/``.csv`` from the whole table afterwards,
    outside the lock (sweeps pass False and refresh once at their end).
    """
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    line = json.dumps({k: json_value(v) for k, v in row.items()}, sort_keys=True, default=str)
    path = table_file(stem, ".jsonl")
    with FileLock(str(table_file(stem, ".lock"))):
        with open(path, "ab") as f:
            if f.tell() > 0:
                with open(path, "rb") as r:
                    r.seek(-1, os.SEEK_END)
                    if r.read(1) != b"\n":
                        f.write(b"\n")
            f.write((line + "\n").encode("utf-8"))
            f.flush()
            os.fsync(f.fileno())
    if refresh:
        refresh_table(stem)


def refresh_table(stem: Path | str) -> pd.DataFrame:
    """Rewrite ``<stem>.parquet`` and ``<stem>.csv`` from ``<stem>.jsonl`` (atomically); the table."""
    df = load_results(stem)
    if not df.empty:
        write_table(df, stem)
    return df


def load_results(stem: Path | str) -> pd.DataFrame:
    """The results table: the last row of every run in ``<stem>.jsonl``, statuses resolved.

    A line that is not a JSON object (cut by a full disk, overwritten, not UTF-8) is
    skipped with a warning naming the file and the line number; it never hides the others.
    """
    path = table_file(stem, ".jsonl")
    if not path.exists():
        return pd.DataFrame()
    rows: dict[str, dict[str, Any]] = {}
    with open(path, "rb") as f:
        for number, raw in enumerate(f, start=1):
            raw = raw.strip()
            if not raw:
                continue
            try:
                r = json.loads(raw.decode("utf-8"))
                if not isinstance(r, dict):
                    raise ValueError(f"a JSON {type(r).__name__}, not an object")
            except (UnicodeDecodeError, ValueError) as exc:
                why = "not UTF-8" if isinstance(exc, UnicodeDecodeError) else str(exc).split(":")[0]
                log.warning("%s line %d skipped (%s): %.60r", path, number, why, raw)
                continue
            rid = r.get("run_id") or r.get("run_dir")
            rows[str(rid)] = {**rows.get(str(rid), {}), **r}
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
        final = table_file(stem, ext)
        with atomic_path(final, ext) as tmp:
            if ext == ".parquet":
                df.to_parquet(tmp, index=False)
            else:
                df.to_csv(tmp, index=False)
        paths.append(final)
    return paths[0], paths[1]


def _read_json(path: Path) -> tuple[dict[str, Any] | None, str | None]:
    """(the JSON object in ``path``, None), or (None, why it cannot be read)."""
    try:
        obj = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        return None, f"no {path.name}"
    except (OSError, ValueError) as exc:  # unreadable, cut, not UTF-8
        return None, f"{path.name} unreadable ({type(exc).__name__})"
    if not isinstance(obj, dict):
        return None, f"{path.name} is not a JSON object"
    return obj, None


def job_row(run_dir: Path) -> dict[str, Any]:
    """One job's row from its directory (``row.json`` + ``metrics.json``), whatever state they are in.

    A job whose ``metrics.json`` is missing, unreadable, or still says ``running`` with its
    process gone is ``incomplete`` (killed by SIGKILL, or its node crashed); the row says
    which file was at fault. ``run_dir`` is where the job is now (a moved sweep reads).
    """
    row, _ = _read_json(run_dir / "row.json")
    metrics, why = _read_json(run_dir / "metrics.json")
    if metrics is None:
        metrics = {"status": "incomplete", "error": f"{why} (killed?)"}
    r = {**(row or {}), **metrics, "run_dir": str(run_dir)}
    r["status"] = resolve_status(r)
    if r["status"] == "incomplete" and not r.get("error"):
        r["error"] = "the run was killed before it finished (no final metrics)"
    return r


def collect_runs(root: Path | str) -> pd.DataFrame:
    """One row per job directory below ``root`` (``row.json`` + ``metrics.json``; :func:`job_row`).

    Directories whose name starts with a dot (earlier attempts of resumed jobs) are skipped.
    """
    root = Path(root)
    rows = [job_row(f.parent) for f in sorted(root.rglob("row.json"))
            if not any(part.startswith(".") for part in f.parent.relative_to(root).parts)]
    return tidy(pd.DataFrame(rows))


def collect_sweep(sweep_dir: Path | str, record: dict[str, Any]) -> pd.DataFrame:
    """One row per planned job of a sweep (its record, ``sweep.json``), in the planned order.

    A planned job with no directory, or one that never wrote its ``row.json``, is
    ``never-started``, with the keys of its overrides.
    """
    sweep_dir = Path(sweep_dir)
    rows = []
    for job in record["planned"]:
        run_dir = sweep_dir / str(job["subdir"])
        planned = {k.lstrip("+~"): v for k, _, v in (o.partition("=") for o in job["overrides"])
                   if not k.lstrip("+~").startswith("hydra")}
        if (run_dir / "row.json").exists() or (run_dir / "metrics.json").exists():
            r = {**planned, **job_row(run_dir)}
        else:
            r = {**planned, "status": "never-started", "error": "the job never started (the sweep was stopped "
                 "before it)", "run_dir": str(run_dir), "overrides": " ".join(job["overrides"])}
        r["job"] = int(job["num"])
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
        # n_failed: every job without a result (failed, killed, incomplete, never started)
        row["n_failed"] = int(g["status"].isin(NOT_RUN).sum())
        for st in NOT_RUN[1:]:
            row[f"n_{st.replace('-', '_')}"] = int((g["status"] == st).sum())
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
    """Smallest value of ``key`` whose mean FIT is within ``tol`` points of the best mean (None when
    no job of the sweep gave one)."""
    if "fit_energy_mean" not in summary:  # every job failed
        return None
    s = summary.dropna(subset=["fit_energy_mean"]).sort_values(key)
    if s.empty:
        return None
    best = s["fit_energy_mean"].max()
    return float(s.loc[s["fit_energy_mean"] >= best - tol, key].iloc[0])


def aggregate_sweep(sweep_dir: Path | str, record: dict[str, Any] | None = None
                    ) -> tuple[pd.DataFrame, pd.DataFrame, list[str]]:
    """Results table and ``summary.csv`` of one sweep directory; returns (results, summary, swept keys).

    With the sweep's record (``sweep.json``) every planned job has a row, and the swept
    keys are the record's; without one (a sweep of an older dynobs, which has Hydra's
    ``multirun.yaml``) the job directories found are read and the keys that vary are taken.
    A directory that is neither (a run directory, a day folder) is refused before anything
    is written into it.
    """
    sweep_dir = Path(sweep_dir)
    if record is None and not (sweep_dir / "multirun.yaml").exists():
        raise ValueError(f"{sweep_dir} is not a sweep directory (it has no sweep.json nor multirun.yaml); "
                         "give the directory of one multirun, outputs/multirun/<date>/<time>_<name>")
    df = collect_sweep(sweep_dir, record) if record is not None else collect_runs(sweep_dir)
    if df.empty:
        raise ValueError(f"{sweep_dir} holds no job directory with a row.json; is it a sweep directory?")
    write_table(df, sweep_dir / "results")
    if record is not None:
        keys = [k for k in record.get("swept", []) if k != SECTION_KEY and k in df.columns]
    else:
        keys = swept_keys(df)
    keys = keys or [next(k for k in (SECTION_KEY, "job", "run_dir") if k in df.columns)]
    summary = summarize(df, keys)
    write_text_atomic(sweep_dir / "summary.csv", summary.to_csv(index=False))
    return df, summary, keys
