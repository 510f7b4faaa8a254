"""One line for every error that ends ``python -m dynobs.run``, named for what it is.

Hydra prints its composition errors over several lines (or with a stack trace); with
``HYDRA_FULL_ERROR=1`` (Hydra's documented switch) it re-raises them instead, and
:func:`describe_error` turns them into one line and an exit code here:

* ``config error: …`` (exit 2) only for what the user can fix in the config or on the
  command line: an unknown key, a wrong type, a config group option that does not exist
  (with the choices and the closest one), an override Hydra cannot parse;
* ``error: …`` (exit 1) for everything else: a full disk or a read-only directory while
  Hydra writes ``.hydra/``, a dead worker process, a failed cluster job.

:func:`refuse_argv` refuses, before any composition, command lines that cannot do what
they look like (``+sweep=…`` without ``-m`` would silently run one default job).
A user who sets ``HYDRA_FULL_ERROR=1`` gets Hydra's stack trace unchanged.
"""

from __future__ import annotations

import difflib
import os
import re
from typing import Any

#: set when dynobs (not the user) switched on HYDRA_FULL_ERROR; inherited by the jobs' processes
OWN_FLAG = "DYNOBS_HYDRA_FULL_ERROR"

_MULTIRUN_FLAGS = ("-m", "--multirun")


def take_over_hydra_errors() -> bool:
    """Ask Hydra to re-raise its errors (``HYDRA_FULL_ERROR=1``); True if the user wants Hydra's own report."""
    user_full = os.environ.get("HYDRA_FULL_ERROR") == "1" and os.environ.get(OWN_FLAG) != "1"
    if not user_full:
        os.environ["HYDRA_FULL_ERROR"] = "1"
        os.environ[OWN_FLAG] = "1"
    return user_full


def refuse_argv(argv: list[str]) -> str | None:
    """Why this command line cannot run as it reads (one line), or None."""
    multirun = any(a in _MULTIRUN_FLAGS for a in argv)
    for a in argv:
        if a.startswith("+sweep=") and not multirun:
            return (f"{a} is a multirun sweep: add -m (python -m dynobs.run -m {a}); without -m Hydra "
                    "would run one default job")
        if a.startswith(("sweep=", "~sweep")) and not a.startswith("+"):
            name = a.split("=", 1)[-1]
            return (f"{a}: sweep is not one of the default groups, so it is added with a '+': "
                    f"python -m dynobs.run -m +sweep={name}")
    return None


def _missing_option(exc: Any) -> str | None:
    """'solver=blasus: no such option; choose one of …' for a config group option that does not exist."""
    missing = getattr(exc, "missing_cfg_file", None)
    options = list(getattr(exc, "options", None) or [])
    m = re.search(r"Could not (?:find|load) '([^']+)'", str(exc))
    name = missing or (m.group(1) if m else None)
    if not name or "/" not in name or not options:
        return None
    group, _, choice = name.rpartition("/")
    close = difflib.get_close_matches(choice, options, n=1)
    hint = f" (did you mean {close[0]}?)" if close else ""
    return f"{group}={choice}: no such option in {group}/; choose one of {', '.join(sorted(options))}{hint}"


def _first_line(exc: BaseException) -> str:
    lines = str(exc).strip().splitlines()
    line = lines[0] if lines else type(exc).__name__
    if line.endswith(":") and len(lines) > 1:  # "... raised while composing config:" then what was raised
        line = f"{line} {lines[1].strip()}"
    cause = str(exc.__cause__).strip().splitlines() if exc.__cause__ is not None else []
    if cause and cause[0] not in line:
        line = f"{line.rstrip('.')}: {cause[0]}"
    return line


def _is_config_error(exc: BaseException) -> bool:
    from hydra.errors import ConfigCompositionException, OverrideParseException
    from omegaconf.errors import OmegaConfBaseException

    return isinstance(exc, (ConfigCompositionException, OverrideParseException, OmegaConfBaseException))


def describe_error(exc: BaseException, known_keys_hint=None) -> tuple[str, int]:
    """(the one line to print, the exit code) for an error that ended the command.

    ``known_keys_hint(key) -> str | None`` turns an unknown override key into the project's
    own message (the valid keys near it).
    """
    if isinstance(exc, KeyboardInterrupt):
        return "interrupted (Ctrl-C) before the run started; nothing was computed", 130
    if _is_config_error(exc):
        line = _missing_option(exc)
        if line is None:
            line = _first_line(exc)
            if "No match in the defaults list" in line:
                m = re.search(r"override '([^']+)'", line)
                key = m.group(1) if m else "the group"
                line = f"{line} ; to add a group that is not a default, prefix it with '+' (+{key}=...)"
            m = re.search(r"override '([^']+)'", line)
            if m and "not in" in line and known_keys_hint is not None:
                line = known_keys_hint(m.group(1)) or line
        return f"config error: {line}", 2
    text = _first_line(exc)
    if isinstance(exc, OSError):
        where = f" ({exc.filename})" if getattr(exc, "filename", None) and str(exc.filename) not in text else ""
        return f"error: {type(exc).__name__}: {text}{where}", 1
    return f"error: {type(exc).__name__}: {text}", 1
