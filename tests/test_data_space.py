"""A dataset's disk space is reserved before it is filled: a full disk is one line, and leaves nothing."""

import errno
import os

import numpy as np
import pytest

from dynobs.data import CacheUnusable, DatasetWriter, SnapshotGrid, cached_dataset


def _grid(n=50):
    return SnapshotGrid(("u",), (n,), {"x": np.linspace(0, 1, n)})


def test_the_writer_reserves_the_blocks_of_its_arrays(tmp_path):
    w = DatasetWriter(tmp_path / "d", n_time=4000, grid=_grid(), weights=np.ones(50), meta={"dt": 1.0})
    f = w.partial / "snapshots.npy"
    assert os.stat(f).st_blocks * 512 >= 4000 * 50 * 4  # allocated, not sparse
    w.__exit__(RuntimeError, RuntimeError("x"), None)


def test_a_full_disk_is_one_line_and_leaves_no_partial(tmp_path, monkeypatch):
    def full(fd, offset, length):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "posix_fallocate", full)
    written = []

    def make(p):
        with DatasetWriter(p, n_time=100, grid=_grid(), weights=np.ones(50), meta={"dt": 1.0}) as w:
            written.append(w)  # never reached: the space is refused before the simulation

    with pytest.raises(CacheUnusable) as exc:
        cached_dataset(tmp_path / "cache", {"seed": 1}, make, label="gl-learn", what="learning dataset")
    assert "No space left" in str(exc.value) and "data.cache_dir" in str(exc.value)
    assert len(str(exc.value).splitlines()) == 1 and not written
    assert not list((tmp_path / "cache").glob("*.partial")) and not list((tmp_path / "cache").glob("gl-learn-*[!k]"))
