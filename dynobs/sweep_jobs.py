"""A sweep's jobs: planned before the first starts, each run in a process of its own.

``sweep.json`` in the sweep directory (written by :class:`dynobs.callbacks.DynobsCallback`
when a multirun starts, before any job) lists every planned job: its number, its
directory (relative to the sweep directory, so a moved sweep still reads) and its
overrides, the swept keys, the Hydra overrides the jobs share and the working directory.
Aggregation counts the planned jobs that never started; ``python -m dynobs.sweep <dir>
--resume`` runs the missing ones from it.

Each job of a multirun runs in a child process (:func:`run_job_process`): on Linux a fork
of the launcher's worker, which has imported what a job needs once and runs the config its
Hydra composed for the job; elsewhere (or with ``DYNOBS_JOB_START=spawn``) a new
interpreter running ``python -m dynobs.run <its overrides> hydra.run.dir=<job dir>``, the
command ``--resume`` also runs. A job that dies (the OOM killer, a segfault) takes only
itself down, never the launcher's worker nor the other jobs; the child ends with its
parent (Linux ``PR_SET_PDEATHSIG``), so a killed sweep leaves no orphan computing. A job's
solves use one thread (``DYNOBS_THREADS=1`` unless set): the launcher already runs a job per core.
"""

from __future__ import annotations

import ctypes
import functools
import itertools
import json
import os
import runpy
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Callable

from .data.atomic import write_json_atomic

RECORD = "sweep.json"
#: ``<num>/<planned>`` in the environment of a job's process (a job of a sweep, not a lone run)
CHILD_ENV = "DYNOBS_SWEEP_JOB"
#: how a job's process starts: ``fork`` (Linux default: a fork of the worker) or ``spawn`` (a new interpreter)
START_ENV = "DYNOBS_JOB_START"
#: threads of a job's solves (``solver.threads=0``): one, since the launcher runs a job per core; kept if set
THREADS_ENV = "DYNOBS_THREADS"
#: Hydra overrides that belong to the sweep, not to one job's run
_SWEEP_ONLY = ("hydra.launcher", "hydra/launcher", "hydra.sweep", "hydra.sweeper", "hydra/sweeper", "hydra.mode",
               "hydra.run.dir", "hydra.job.num", "hydra.job.id", "hydra.output_subdir")


def _override_strings(values: dict[str, Any] | None) -> list[str]:
    return [f"{k}={v}" for k, v in (values or {}).items()]


def plan_jobs(task_overrides: list[str], sweeper_params: dict[str, Any] | None) -> tuple[list[list[str]], list[str]]:
    """The jobs of a basic-sweeper multirun, in its order, and the swept keys.

    The cartesian product of the sweeper's ``params`` followed by the command line's
    overrides, each sweep override (``a,b``, ``range(…)``) expanded by Hydra's own parser,
    as :class:`hydra._internal.core_plugins.basic_sweeper.BasicSweeper` numbers its jobs.
    """
    from hydra.core.override_parser.overrides_parser import OverridesParser

    parser = OverridesParser.create()
    parsed = parser.parse_overrides([*_override_strings(sweeper_params), *task_overrides])
    lists: dict[str, list[str]] = {}  # a later override of a key replaces it in its first place
    for o in parsed:
        key = o.get_key_element()
        if o.is_sweep_override():
            lists[key] = [f"{key}={v}" for v in o.sweep_string_iterator()]
        else:
            lists[key] = [f"{key}={o.get_value_element_as_str()}"]
    swept = [k.lstrip("+~") for k, v in lists.items() if len(v) > 1 or _is_sweep(parsed, k)]
    return [list(job) for job in itertools.product(*lists.values())], swept


def _is_sweep(parsed: list, key: str) -> bool:
    return any(o.get_key_element() == key and o.is_sweep_override() for o in parsed)


def shared_hydra_overrides(hydra_overrides: list[str]) -> list[str]:
    """The command line's Hydra overrides that a job's own run keeps (not the launcher's, the sweep's)."""
    return [o for o in hydra_overrides if not o.lstrip("+~").startswith(_SWEEP_ONLY)]


def write_record(sweep_dir: Path, jobs: list[list[str]], swept: list[str], hydra_overrides: list[str],
                 results_table: str | None = None) -> dict:
    """Write ``sweep.json`` (atomically) and return it."""
    record = {
        "results_table": results_table,
        "planned": [{"num": i, "subdir": str(i), "overrides": job} for i, job in enumerate(jobs)],
        "swept": swept,
        "hydra_overrides": shared_hydra_overrides(hydra_overrides),
        "cwd": os.getcwd(),
        "created": time.strftime("%Y-%m-%dT%H:%M:%S"),
    }
    sweep_dir.mkdir(parents=True, exist_ok=True)
    write_json_atomic(sweep_dir / RECORD, record)
    return record


def read_record(sweep_dir: Path) -> dict | None:
    """The sweep's ``sweep.json``, or None if it has none (a sweep from an older dynobs)."""
    path = Path(sweep_dir) / RECORD
    if not path.exists():
        return None
    try:
        record = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ValueError(f"{path} is unreadable ({exc}); the sweep's plan is lost, aggregate without it by "
                         "moving it aside") from None
    if not isinstance(record, dict) or not isinstance(record.get("planned"), list):
        raise ValueError(f"{path} is not a sweep record (no 'planned' list)")
    return record


def _quote(value: str) -> str:
    """A path as a Hydra override value (quoted unless it is plain)."""
    plain = all(c.isalnum() or c in "/._-" for c in value)
    return value if plain else "'" + value.replace("\\", "\\\\").replace("'", "\\'") + "'"


def job_command(overrides: list[str], hydra_overrides: list[str], job_dir: Path) -> list[str]:
    """The command line of one job's own run, into ``job_dir``."""
    return [sys.executable, "-m", "dynobs.run", *overrides, *hydra_overrides,
            f"hydra.run.dir={_quote(str(Path(job_dir).resolve()))}"]


def die_with_parent() -> None:  # pragma: no cover - runs in the child between fork and exec
    """Ask the kernel for SIGTERM when the parent ends (Linux); a no-op elsewhere."""
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass


def end_with_parent() -> None:
    """This process gets SIGTERM when its parent dies (a launcher's worker whose sweep was killed)."""
    parent = os.getppid()
    die_with_parent()
    if os.getppid() != parent:  # the parent died before the request
        os.kill(os.getpid(), signal.SIGTERM)


#: modules a job imports; imported once by the launcher's worker, a forked job starts with them
_JOB_MODULES = ("dynobs.run", "dynobs.tasks", "dynobs.stages", "dynobs.tracking.artefacts", "dynobs.solver.blasius",
                "dynobs.solver.ginzburg_landau")


def run_job_process(cmd: list[str], *, cwd: str | Path | None, num: int, n_planned: int,
                    run_composed: Callable[[], Any] | None = None) -> int:
    """Run one job's command in a child process that ends with this one; its exit code (negative: a signal).

    On Linux the child is a fork of this worker, which has imported what a job needs once
    (:data:`_JOB_MODULES`), so a job costs its own work and not an interpreter's start; with
    ``run_composed`` (the job's run of the config the worker's Hydra composed for it) the
    fork calls it instead of composing the same config again from ``cmd``. Elsewhere, or
    with ``DYNOBS_JOB_START=spawn`` in the environment, it is a new interpreter running ``cmd``.
    """
    fork = os.environ.get(START_ENV, "fork" if sys.platform.startswith("linux") else "spawn") == "fork"
    if fork and cmd[1:3] == ["-m", "dynobs.run"]:
        return _run_forked(cmd[3:], cwd=cwd, job=f"{num}/{n_planned}", run_composed=run_composed)
    env = {THREADS_ENV: "1", **os.environ, CHILD_ENV: f"{num}/{n_planned}"}
    proc = subprocess.Popen(cmd, cwd=cwd, env=env, preexec_fn=die_with_parent)  # noqa: PLW1509
    try:
        return proc.wait()
    except BaseException:
        proc.terminate()  # the job records itself as killed
        try:
            proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            proc.kill()
        raise


@functools.lru_cache(maxsize=1)
def _prepare_worker() -> None:
    """Once per worker: import what a job needs, write a first file (:func:`dynobs.export.format.warm_up`)
    and read the code's version (its git calls), so that every forked job starts with them."""
    import importlib

    for name in _JOB_MODULES:
        importlib.import_module(name)
    importlib.import_module("dynobs.export.format").warm_up()
    importlib.import_module("dynobs.version").code_version()  # the code the forks run: the worker's


def _run_forked(args: list[str], *, cwd: str | Path | None, job: str,
                run_composed: Callable[[], Any] | None = None) -> int:
    """``python -m dynobs.run <args>`` (or ``run_composed()``) in a fork of this process; its exit
    code (negative: a signal)."""
    _prepare_worker()
    sys.stdout.flush()
    sys.stderr.flush()
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the job (its coverage is that of dynobs.run)
        code = 1
        try:
            die_with_parent()
            os.environ[CHILD_ENV] = job
            os.environ.setdefault(THREADS_ENV, "1")
            if cwd is not None:
                os.chdir(cwd)
            signal.signal(signal.SIGTERM, signal.SIG_DFL)
            signal.signal(signal.SIGINT, signal.default_int_handler)
            if run_composed is not None:
                run_composed()
            else:
                from hydra.core.global_hydra import GlobalHydra

                GlobalHydra.instance().clear()  # the worker's Hydra is not the job's
                sys.argv = ["dynobs.run", *args]
                sys.modules.pop("dynobs.run", None)  # runpy runs it afresh as __main__, as -m does
                runpy.run_module("dynobs.run", run_name="__main__", alter_sys=True)
            code = 0
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
        except BaseException:
            import traceback

            traceback.print_exc()
        finally:
            try:
                sys.stdout.flush()
                sys.stderr.flush()
            finally:
                os._exit(code)
    try:
        _, status = os.waitpid(pid, 0)
    except BaseException:
        os.kill(pid, signal.SIGTERM)  # the job records itself as killed
        for _ in range(600):
            done, status = os.waitpid(pid, os.WNOHANG)
            if done:
                break
            time.sleep(0.1)
        else:
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
        raise
    return os.waitstatus_to_exitcode(status)


def child_job() -> tuple[int, int] | None:
    """(number, planned jobs) if this process is one job of a sweep, else None."""
    raw = os.environ.get(CHILD_ENV)
    if not raw:
        return None
    try:
        num, total = raw.split("/")
        return int(num), int(total)
    except ValueError:
        return None


def point_label(overrides: list[str], swept: list[str]) -> str:
    """The swept part of a job's overrides, for the console."""
    keys = set(swept)
    part = [o for o in overrides if o.split("=", 1)[0].lstrip("+~") in keys]
    return " ".join(part) if part else " ".join(overrides)


def overrides_row(overrides: list[str]) -> dict[str, str]:
    """The ``key: value`` pairs of a job's overrides (what is known of a job that never ran)."""
    out = {}
    for o in overrides:
        k, sep, v = o.partition("=")
        if sep and not k.lstrip("+~").startswith("hydra"):
            out[k.lstrip("+~")] = v
    return out


def record_config_error(run_dir: Path, overrides: list[str], error: str) -> None:
    """Leave a job refused by its config as ``failed`` with its error (the sweep lists it)."""
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    write_json_atomic(run_dir / "row.json", {**overrides_row(overrides), "overrides": " ".join(overrides),
                                             "run_dir": str(run_dir)})
    write_json_atomic(run_dir / "metrics.json", {"status": "failed", "error": error})


def _signal_name(rc: int) -> str:
    try:
        return signal.Signals(-rc).name
    except ValueError:
        return f"signal {-rc}"


def settle_job(run_dir: Path, rc: int, stem: Path | None) -> dict:
    """The job's final metrics; a job whose process died without its final record is recorded ``killed``.

    Its ``metrics.json`` is rewritten (it still says ``running``, or is missing) and, if
    the job had started its row, its final row is appended to the results table ``stem``.
    """
    from .tracking.tables import append_row  # pandas: loaded only when a job ends, not for --help

    run_dir = Path(run_dir)
    try:
        metrics = json.loads((run_dir / "metrics.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        metrics = {}
    if metrics.get("status") not in (None, "running"):
        return metrics
    if rc < 0:
        why = (f"its process was ended by {_signal_name(rc)}" +
               (" (what the out-of-memory killer sends)" if rc == -signal.SIGKILL else ""))
    else:
        why = f"its process exited with code {rc} before its final record"
    metrics = {**{k: v for k, v in metrics.items() if k not in ("pid", "pid_start", "host")},
               "status": "killed" if rc < 0 else "failed", "error": why}
    run_dir.mkdir(parents=True, exist_ok=True)
    write_json_atomic(run_dir / "metrics.json", metrics)
    try:
        row = json.loads((run_dir / "row.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        row = None
    if row is not None and stem is not None:
        try:
            append_row(stem, {**row, **metrics, "ended": time.strftime("%Y-%m-%dT%H:%M:%S")}, refresh=False)
        except Exception:  # the table is a convenience; the job's own record is written
            pass
    return metrics


def run_sweep_job(hc: Any, run_dir: Path, stem: Path | None,
                  run_composed: Callable[[Path, list[str]], Any] | None = None) -> float | None:
    """One job of a multirun (called in the launcher's worker): its own run in a child process.

    Prints a line when the job starts (its number among the planned jobs, the point it
    computes) and when it ends (its status); never raises for the job's failure, so the
    other jobs go on. ``run_composed(run_dir, overrides)`` runs the job's config as the
    worker composed it (:func:`dynobs.run.run_composed`), for a forked child.
    """
    end_with_parent()
    sweep_dir = Path(str(hc.sweep.dir))
    try:
        record = read_record(sweep_dir)
    except ValueError:
        record = None
    overrides = list(hc.overrides.task)
    num = int(hc.job.num)
    n_planned = len(record["planned"]) if record else 0
    hydra_overrides = record["hydra_overrides"] if record else shared_hydra_overrides(list(hc.overrides.hydra))
    here = None if run_composed is None else functools.partial(run_composed, run_dir, overrides)
    metrics = run_planned_job(overrides, hydra_overrides, run_dir, num=num, n_planned=n_planned,
                              swept=record["swept"] if record else [], stem=stem, cwd=None, run_composed=here)
    fit = metrics.get("fit_energy")
    return fit if isinstance(fit, (int, float)) else None


def run_planned_job(overrides: list[str], hydra_overrides: list[str], run_dir: Path, *, num: int,
                    n_planned: int, swept: list[str], stem: Path | None, cwd: str | Path | None,
                    run_composed: Callable[[], Any] | None = None) -> dict:
    """Run one planned job in its child process, with a console line at its start and end; its metrics."""
    label = point_label(overrides, swept)
    counter = f"[job {num + 1}/{n_planned or '?'}]"
    print(f"{counter} started: {label}  ({run_dir})", flush=True)
    t0 = time.perf_counter()
    rc = run_job_process(job_command(overrides, hydra_overrides, run_dir), cwd=cwd, num=num, n_planned=n_planned,
                         run_composed=run_composed)
    metrics = settle_job(run_dir, rc, stem)
    status = metrics.get("status", "?")
    tail = f": {metrics.get('error')}" if status != "ok" and metrics.get("error") else ""
    fit = metrics.get("fit_energy")
    fit_text = f", FIT_E {fit:.2f} %" if isinstance(fit, (int, float)) else ""
    print(f"{counter} {status}{fit_text} ({time.perf_counter() - t0:.0f} s): {label}{tail}", flush=True)
    return metrics
