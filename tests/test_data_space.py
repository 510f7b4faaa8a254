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


def test_sealed_arrays_are_computed_once_checked_and_seen_by_verify(tmp_path, caplog):
    import io

    from dynobs.data import cached_arrays
    from dynobs.data.__main__ import verify

    calls = []

    def gains():
        calls.append(1)
        return {"L": np.arange(3.0).reshape(3, 1), "K": np.ones((1, 3))}

    entry = tmp_path / "control" / "lqg-abc"
    a = cached_arrays(entry, gains, what="gains")
    b = cached_arrays(entry, gains, what="gains")
    assert len(calls) == 1 and np.array_equal(a["L"], b["L"])
    with np.load(entry / "arrays.npz") as z:  # K scaled by 0.3, the file rewritten whole
        np.savez(entry / "arrays.npz", L=z["L"], K=0.3 * z["K"])
    out = io.StringIO()
    assert verify(tmp_path, out=out) == (0, 1) and "DAMAGED  arrays" in out.getvalue()
    c = cached_arrays(entry, gains, what="gains")
    assert len(calls) == 2 and np.array_equal(c["K"], np.ones((1, 3)))
    (entry / "arrays.npz").write_bytes((entry / "arrays.npz").read_bytes()[:100])  # truncated
    assert np.array_equal(cached_arrays(entry, gains, what="gains")["K"], np.ones((1, 3))) and len(calls) == 3
