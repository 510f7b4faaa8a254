"""The Hydra entry point: ``dynobs [overrides]`` (or ``python -m dynobs.run``, ``python -m dynobs``).

The only code that sees a DictConfig. It checks the composed config against the
schema (unknown keys fail, whatever their prefix), turns it into the typed
:class:`~dynobs.config.RunConfig`, plans the run (every config error surfaces here,
as one line naming the key, before any work), runs the task of
:data:`dynobs.tasks.TASKS` and
leaves in the run directory ``metrics.json`` (flat, with ``status``), ``row.json``
(the keys that identify the run), the task's artefacts and ``.hydra/config.yaml``;
the run's row is appended to the results table (``tracking.results_table``).

Statuses: ``running`` while it runs, then ``ok``, ``diverged`` (an unstable or
non-finite observer), ``failed`` (an error at run time; the traceback goes to the
run's log file, one line to the console) or ``killed`` (SIGTERM or SIGINT). A run
killed by SIGKILL keeps ``running`` and reads as ``incomplete`` in the tables.
"""

from __future__ import annotations

import signal
import sys


def _interrupted_at_start(signum, frame) -> None:  # noqa: ARG001
    print("interrupted (Ctrl-C) before the run started; nothing was computed", file=sys.stderr)
    raise SystemExit(130)


if __name__ == "__main__":  # Ctrl-C while the modules below load: one line (main() restores Python's handler)
    signal.signal(signal.SIGINT, _interrupted_at_start)

import functools  # noqa: E402
import json
import logging
import os
import secrets
import shutil
import socket
import threading
import time
import traceback
from pathlib import Path
from typing import Any

from . import cli_help
from .version import code_version

log = logging.getLogger("dynobs.run")

#: where Hydra finds the app's configs: the package ``dynobs.conf`` (``conf/`` and ``sweeps/`` of
#: the source tree, installed with the package), in a wheel and in an editable install alike
CONFIG_PATH = "pkg://dynobs.conf"


class ConfigError(ValueError):
    """A config that cannot run; raised before any work."""


class Killed(BaseException):
    """SIGTERM received: the run ends with ``status: killed``."""


def prepare(dcfg: Any) -> tuple[Any, dict[str, Any], Any]:
    """Check and type the composed config: (RunConfig, plain dict, Plan or None).

    The one place where a run's configs are checked: the schema, NaN/Inf, the task's name,
    then the plan of the stages (tasks on the observer's data) and the task's own
    cross-checks (:data:`dynobs.tasks.TASKS`), each once. Raises :class:`ConfigError`
    naming the key for anything that cannot run.
    """
    from omegaconf import OmegaConf

    from .checks import require_finite
    from .config import check_known_keys, make_plan
    from .cost import check_cost
    from .sources import get_source
    from .tasks import get_task

    try:
        tree = OmegaConf.to_container(dcfg, resolve=True)
        check_known_keys(tree)
        require_finite(tree, "")  # before anything computes with a NaN
        cfg = OmegaConf.to_object(dcfg)
        task = get_task(cfg.task)
        cfg.tracking.validate()
        if task.PLANNED:  # the source fills what it reads from its data (a file's dt) before the sizes are costed
            get_source(cfg.solver.name).validate(cfg.solver)
        check_cost(cfg)  # sizes and lengths against limits.*, before any plan or work
        plan = make_plan(cfg) if task.PLANNED else None
        task.check(cfg, plan)
    except ConfigError:
        raise
    except (ValueError, TypeError, KeyError) as exc:
        raise ConfigError(str(exc).splitlines()[0] if str(exc) else type(exc).__name__) from exc
    except Exception as exc:  # OmegaConf's validation errors name the key
        raise ConfigError(str(exc).splitlines()[0]) from exc
    return cfg, tree, plan


def _traceback_to_log_file(exc: BaseException) -> None:
    """Write the traceback into the run's log file(s) only (not to the console)."""
    text = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
    for h in logging.getLogger().handlers:
        if isinstance(h, logging.FileHandler):
            h.emit(logging.LogRecord("dynobs.run", logging.ERROR, __file__, 0, "traceback:\n%s", (text,), None))


def _one_line(exc: BaseException) -> str:
    msg = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {msg[0] if msg else ''}"


def execute(dcfg: Any, run_dir: Path, overrides: list[str], *, table: bool = True) -> dict[str, Any]:
    """Run one job in ``run_dir``; returns its metrics (with ``status``).

    A config error raises :class:`ConfigError` before anything is written. An error at
    run time is recorded (``status: failed``, the traceback in ``error.txt`` and the
    log file) and re-raised; SIGTERM/SIGINT are recorded as ``status: killed``.
    """
    from .data.atomic import write_json_atomic
    from .sweep_jobs import child_job
    from .tasks import get_task
    from .tracking.artefacts import write_artefacts
    from .tracking.tables import json_value, process_start, run_row

    cfg, tree, plan = prepare(dcfg)
    task = get_task(cfg.task)
    if task.PLANNED:
        _announce_new_cache(Path(cfg.data.cache_dir))
    run_dir = Path(run_dir)
    previous = signal.getsignal(signal.SIGTERM)

    def on_term(signum, frame):  # noqa: ARG001
        raise Killed("SIGTERM")

    try:  # before the first record, so that a kill at start-up is recorded too
        signal.signal(signal.SIGTERM, on_term)
    except ValueError:  # not the main thread
        previous = None
    row = run_row(tree, overrides, cfg.task)
    row.update(code_version())  # which code ran: dynobs_version, git_commit (dynobs.version)
    ident = {"run_id": run_dir.name + "-" + secrets.token_hex(3), "run_dir": str(run_dir),
             "host": socket.gethostname(), "pid": os.getpid(), "pid_start": process_start(os.getpid()),
             "started": time.strftime("%Y-%m-%dT%H:%M:%S")}
    stem = Path(cfg.tracking.results_table)
    t0 = time.perf_counter()
    metrics: dict[str, Any] = {}
    started = False
    stop = threading.Event()
    try:
        run_dir.mkdir(parents=True, exist_ok=True)
        write_json_atomic(run_dir / "row.json", {**row, **ident})
        write_json_atomic(run_dir / "metrics.json", {"status": "running", "host": ident["host"], "pid": ident["pid"],
                                                     "pid_start": ident["pid_start"]})
        started = True
        _heartbeat(run_dir, stop)
        if table:
            _append(stem, {**row, **ident, "status": "running"}, refresh=False)
        result = task.run(cfg, plan)
        metrics = dict(result.metrics)
        metrics["status"] = metrics.get("status", "ok")
        metrics["error"] = metrics.get("error", "")
        log.info("writing the artefacts into %s", run_dir)
        write_artefacts(cfg, result, run_dir)
    except (Killed, KeyboardInterrupt) as exc:
        metrics = {**metrics, "status": "killed", "error": f"{type(exc).__name__} ({exc})" if str(exc) else type(exc).__name__}
        raise
    except BaseException as exc:
        metrics = {**metrics, "status": "failed", "error": _one_line(exc)}
        if started:
            (run_dir / "error.txt").write_text(traceback.format_exc(), encoding="utf-8")
        _traceback_to_log_file(exc)
        raise
    finally:
        stop.set()
        if previous is not None:  # a second SIGTERM must not cut the final record short
            signal.signal(signal.SIGTERM, signal.SIG_IGN)
        try:
            if started:  # (killed before the run's first record: nothing to finish)
                metrics["seconds_total"] = time.perf_counter() - t0
                metrics.update(code_version())  # which code ran, also in metrics.json (dynobs.version)
                clean = {k: json_value(v) for k, v in metrics.items()}
                write_json_atomic(run_dir / "metrics.json", clean)
                if table:
                    _append(stem, {**row, **ident, **clean, "ended": time.strftime("%Y-%m-%dT%H:%M:%S")},
                            refresh=child_job() is None)  # a sweep refreshes the views at its end
        finally:
            if previous is not None:
                signal.signal(signal.SIGTERM, previous)
    return metrics


def _announce_new_cache(cache: Path) -> None:
    """One line when the run is about to fill a cache that is empty (a run started from another directory)."""
    try:
        empty = not cache.is_dir() or not any(cache.iterdir())
    except OSError:
        return  # an unreadable cache is reported by the stage that opens it
    if empty:
        log.info("data cache %s is empty: every dataset and POD basis this run needs is computed into it "
                 "(to reuse an existing cache: data.cache_dir=PATH, or DYNOBS_CACHE_DIR for every run)",
                 cache.resolve())


def _heartbeat(run_dir: Path, stop: threading.Event) -> None:
    """Touch ``run_dir/heartbeat`` every minute until ``stop`` (how another host tells a crashed node's run)."""
    from .tracking.tables import HEARTBEAT_SECONDS

    beat = run_dir / "heartbeat"

    def loop() -> None:
        while True:
            try:
                beat.touch()
            except OSError:
                pass
            if stop.wait(HEARTBEAT_SECONDS):
                return

    threading.Thread(target=loop, name="dynobs-heartbeat", daemon=True).start()


def _append(stem: Path, row: dict[str, Any], *, refresh: bool) -> None:
    from .tracking.tables import append_row

    try:
        append_row(stem, row, refresh=refresh)
    except Exception as exc:  # the table is a convenience; never lose the run for it
        log.warning("could not update the results table %s: %s", stem, exc)


def _register() -> None:
    from omegaconf import OmegaConf

    from .config import register_configs

    register_configs()
    # a short random suffix keeps run directories of runs started in the same second apart
    OmegaConf.register_new_resolver("run_uid", lambda: secrets.token_hex(3), use_cache=True, replace=True)


def _job(dcfg) -> float | None:
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    hc = HydraConfig.get()
    run_dir = Path(hc.runtime.output_dir)
    if hc.mode == RunMode.MULTIRUN:  # each job of a sweep runs in a process of its own
        from .sweep_jobs import run_sweep_job

        return run_sweep_job(hc, run_dir, Path(str(dcfg.tracking.results_table)),
                             run_composed=functools.partial(run_composed, dcfg))
    return run_composed(dcfg, run_dir, list(hc.overrides.task))


def run_composed(dcfg, run_dir: Path, overrides: list[str]) -> float | None:
    """Run the composed config ``dcfg`` into ``run_dir`` with the console and exit codes of a run.

    A lone run calls it in Hydra's job; a sweep's job calls it in its own process, forked
    from the launcher's worker with the job's config the worker composed.
    """
    from .sweep_jobs import child_job, record_config_error
    from .tracking.tables import json_value

    in_sweep = child_job() is not None
    try:
        metrics = execute(dcfg, run_dir, overrides)
    except ConfigError as exc:
        print(f"config error: {exc}", file=sys.stderr)
        if in_sweep:  # the sweep lists the job with its error
            record_config_error(run_dir, overrides, f"config error: {exc}")
        else:
            shutil.rmtree(run_dir, ignore_errors=True)
        raise SystemExit(2) from None
    except (Killed, KeyboardInterrupt):
        print(f"killed; partial results in {run_dir}", file=sys.stderr)
        raise SystemExit(143) from None
    except BaseException as exc:
        print(f"run failed: {_one_line(exc)} (traceback in {run_dir / 'error.txt'})", file=sys.stderr)
        raise SystemExit(1) from None
    summary = {k: v for k, v in metrics.items() if k.startswith(("fit_", "rho_", "re_crit", "status"))}
    log.info("metrics: %s", json.dumps({k: json_value(v) for k, v in summary.items()}))
    log.info("run directory: %s", run_dir)
    return metrics.get("fit_energy")


def _unknown_key_hint(key: str) -> str | None:
    """The project's message for an unknown override key (the valid keys near it), or None."""
    from .config import check_known_keys

    node: dict[str, Any] = {}
    tree = node
    *parents, leaf = key.lstrip("+~").split(".")
    for p in parents:
        node[p] = {}
        node = node[p]
    node[leaf] = None
    try:
        check_known_keys(tree)
    except ValueError as hint:
        return str(hint)
    return None


def main() -> None:
    """Register the schemas and resolvers, then hand over to Hydra; any error ends in one line.

    Hydra re-raises its errors (``HYDRA_FULL_ERROR=1``, set here unless the user set it)
    and :func:`dynobs.cli_errors.describe_error` names them: ``config error`` (exit 2) only
    for the config, ``error`` (exit 1) for the rest. Ctrl-C before the run starts is one line.
    """
    try:
        signal.signal(signal.SIGINT, _interrupted_at_start)  # while the modules load: one line
    except ValueError:  # not the main thread
        pass
    try:
        _main()
    except KeyboardInterrupt:
        print("interrupted (Ctrl-C) before the run started; nothing was computed", file=sys.stderr)
        raise SystemExit(130) from None


def _main() -> None:
    from .cli_errors import describe_error, refuse_argv, take_over_hydra_errors
    from .sweep_jobs import child_job

    for stream in (sys.stdout, sys.stderr):  # a non-UTF-8 locale must not end a run in UnicodeEncodeError
        if hasattr(stream, "reconfigure") and (stream.encoding or "").lower().replace("-", "") != "utf8":
            stream.reconfigure(errors="replace")
    refused = refuse_argv(sys.argv[1:]) if child_job() is None else None  # a sweep's job runs without -m
    if refused:
        print(f"config error: {refused}", file=sys.stderr)
        raise SystemExit(2)
    user_full = take_over_hydra_errors()
    try:
        import hydra

        _register()
        cli_help.install()
        if signal.getsignal(signal.SIGINT) is _interrupted_at_start:  # the job records a Ctrl-C as killed
            signal.signal(signal.SIGINT, signal.default_int_handler)
        hydra.main(version_base="1.3", config_path=CONFIG_PATH, config_name="config")(_job)()
    except (Exception, KeyboardInterrupt) as exc:
        if user_full:
            raise
        line, rc = describe_error(exc, _unknown_key_hint)
        print(line, file=sys.stderr)
        from .callbacks import aggregate_unfinished

        hint = aggregate_unfinished()  # a multirun cut short: what ended is aggregated, the rest can resume
        if hint:
            print(hint, file=sys.stderr)
        raise SystemExit(rc) from None


if __name__ == "__main__":
    main()
