"""Which code ran: the installed version of dynobs and, from a git checkout, its commit.

:func:`code_version` gives the keys every run records in ``metrics.json`` and ``row.json``:
``dynobs_version`` (the package metadata's version, so a wheel and an editable install of
the same commit agree) and, only when the imported package is the working tree of a git
checkout, ``git_commit`` and ``git_dirty`` (uncommitted changes to tracked files). An
installed wheel records no commit, even when its environment happens to sit inside a
checkout (a ``.venv`` in the source tree).
"""

from __future__ import annotations

import functools
import subprocess
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

#: the package this module belongs to, as its metadata names it
DISTRIBUTION = "dynobs"
#: the version of a dynobs imported without being installed (no metadata)
UNKNOWN_VERSION = "0+unknown"


def package_version() -> str:
    """The installed distribution's version, or :data:`UNKNOWN_VERSION` if dynobs is imported uninstalled."""
    try:
        return version(DISTRIBUTION)
    except PackageNotFoundError:
        return UNKNOWN_VERSION


__version__ = package_version()


def _git(args: list[str], cwd: Path) -> str | None:
    """Output of ``git <args>`` in ``cwd`` (stripped), or None if git is absent or fails."""
    try:
        p = subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return p.stdout.strip() if p.returncode == 0 else None


def git_checkout(package_dir: Path) -> Path | None:
    """The top of the git working tree whose ``dynobs/`` is ``package_dir``, or None.

    None for a package installed from a wheel (its directory is not ``<top>/dynobs`` of
    the working tree git reports, or is ignored by git), or when git is not available.
    """
    package_dir = package_dir.resolve()
    top = _git(["rev-parse", "--show-toplevel"], package_dir)
    if top is None or (Path(top) / "dynobs").resolve() != package_dir:
        return None
    return Path(top)


@functools.lru_cache(maxsize=1)
def code_version() -> dict[str, str | bool]:
    """The keys a run records about the code that ran it.

    Returns
    -------
    dict
        ``dynobs_version`` always; ``git_commit`` (40 hex digits) and ``git_dirty`` (bool)
        only when the package is imported from a git checkout. Computed once per process.
    """
    out: dict[str, str | bool] = {"dynobs_version": __version__}
    top = git_checkout(Path(__file__).parent)
    if top is None:
        return out
    commit = _git(["rev-parse", "HEAD"], top)
    if commit is None:  # a checkout without a commit yet
        return out
    status = _git(["status", "--porcelain", "--untracked-files=no"], top)
    out["git_commit"] = commit
    if status is not None:
        out["git_dirty"] = bool(status)
    return out
