"""Which code ran: the package version and, from a git checkout only, the commit."""

import os
import shutil
import subprocess
from importlib.metadata import version
from pathlib import Path

import pytest

import dynobs
from dynobs.version import code_version, git_checkout

needs_git = pytest.mark.skipif(shutil.which("git") is None, reason="git is not installed")


def _repo(root: Path) -> Path:
    """A git working tree with a committed dynobs/ package and an ignored .venv/."""
    (root / "dynobs").mkdir(parents=True)
    (root / "dynobs" / "__init__.py").write_text("")
    (root / ".gitignore").write_text(".venv/\n")
    env = {"GIT_AUTHOR_NAME": "t", "GIT_AUTHOR_EMAIL": "t@t", "GIT_COMMITTER_NAME": "t", "GIT_COMMITTER_EMAIL": "t@t"}
    for cmd in (["init", "-q"], ["add", "."], ["commit", "-q", "-m", "one"]):
        subprocess.run(["git", *cmd], cwd=root, check=True, capture_output=True, env={**os.environ, **env})
    return root


def test_the_version_is_the_package_metadata_s():
    assert dynobs.__version__ == version("dynobs") == code_version()["dynobs_version"]


@needs_git
def test_a_package_in_a_checkout_is_found_and_a_wheel_inside_one_is_not(tmp_path):
    root = _repo(tmp_path / "src")
    assert git_checkout(root / "dynobs") == root.resolve()
    # a wheel installed into a virtual environment that sits inside the checkout
    installed = root / ".venv" / "lib" / "python3" / "site-packages" / "dynobs"
    installed.mkdir(parents=True)
    assert git_checkout(installed) is None
    # a package outside any checkout
    (tmp_path / "site" / "dynobs").mkdir(parents=True)
    assert git_checkout(tmp_path / "site" / "dynobs") is None


def test_the_commit_is_recorded_exactly_when_the_package_is_a_checkout_s():
    keys = code_version.__wrapped__()  # not the process's cached answer: HEAD may have moved since
    top = git_checkout(Path(dynobs.__file__).parent)
    assert ("git_commit" in keys) == (top is not None)
    if top is not None:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=top, capture_output=True, text=True).stdout.strip()
        assert keys["git_commit"] == head and isinstance(keys["git_dirty"], bool)
