"""Datasets: atomic writes, content-addressed cache, concurrent requests."""

import json
import multiprocessing as mp
import os
import shutil
import signal
import time

import numpy as np
import pytest

from dynobs.data import DatasetWriter, SnapshotGrid, cached_dataset, load_dataset

GRID = SnapshotGrid(("u", "v"), (2, 3), {"y": np.arange(2.0), "x": np.arange(3.0)})


def write_small(path, value=1.0, fail_at=None):
    with DatasetWriter(path, n_time=4, grid=GRID, weights=np.ones(12), signal_names=("cp",), meta={"dt": 0.5}) as w:
        for i in range(4):
            if i == fail_at:
                raise RuntimeError("killed")
            w.write(i, np.full((1, 12), value * i, np.float32), {"t": [0.5 * i], "s": [i], "cp": [-i]})


def test_roundtrip_and_layout(tmp_path):
    write_small(tmp_path / "d")
    d = load_dataset(tmp_path / "d")
    assert d.snapshots.shape == (12, 4) and d.snapshot_data.shape == (4, 12)
    np.testing.assert_array_equal(d.s, [0, 1, 2, 3])
    np.testing.assert_array_equal(d.sensors["cp"], [0, -1, -2, -3])
    assert d.grid.to_fields(d.snapshots[:, 1]).shape == (2, 2, 3)
    assert d.index_of(1.0) == 2
    with pytest.raises(ValueError, match="validation.t_start=9"):
        d.index_of(9.0, key="validation.t_start")


def test_failed_write_leaves_no_dataset(tmp_path):
    with pytest.raises(RuntimeError):
        write_small(tmp_path / "d", fail_at=2)
    assert not (tmp_path / "d").exists()
    assert not (tmp_path / "d.partial").exists()
    with pytest.raises(FileNotFoundError):
        load_dataset(tmp_path / "d")


def _slow_make(path, counter):
    with open(counter, "a") as f:
        f.write("x")
    time.sleep(0.5)
    write_small(path)


def _request(cache, counter):
    d = cached_dataset(cache, {"a": 1}, lambda p: _slow_make(p, counter), label="t")
    return float(d.snapshot_data[3, 0])


def test_cache_is_reused_and_safe_under_concurrency(tmp_path):
    counter = tmp_path / "calls"
    ctx = mp.get_context("spawn")
    with ctx.Pool(2) as pool:
        out = pool.starmap(_request, [(tmp_path / "cache", counter)] * 2)
    assert out == [3.0, 3.0]
    assert counter.read_text() == "x"  # simulated once
    _request(tmp_path / "cache", counter)
    assert counter.read_text() == "x"  # reused later
    # another key is another dataset
    cached_dataset(tmp_path / "cache", {"a": 2}, lambda p: _slow_make(p, counter), label="t")
    assert counter.read_text() == "xx"


# ---- content ids: every damage is named, never used ----------------------------------------------

def _sealed(tmp_path, name="d", value=1.0):
    write_small(tmp_path / name, value)
    return tmp_path / name


def _garbage(path):
    with open(path, "r+b") as f:
        f.seek(path.stat().st_size - 16)
        f.write(np.frombuffer(np.float32([7, 8, 9, 10]).tobytes(), np.uint8).tobytes())


def _nan_npy(path):
    a = np.load(path, mmap_mode="r+")
    a[1, 2] = np.nan
    a.flush()


def _nan_npz(path):
    with np.load(path) as z:
        arrays = {k: z[k].copy() for k in z.files}
    arrays["s"][1] = np.nan
    np.savez(path, **arrays)


@pytest.mark.parametrize("damage, file, reason", [
    (lambda d: os.truncate(d / "snapshots.npy", 100), "snapshots.npy", "truncated"),
    (lambda d: _garbage(d / "snapshots.npy"), "snapshots.npy", "content differs"),
    (lambda d: _nan_npy(d / "snapshots.npy"), "snapshots.npy", "content differs"),
    (lambda d: _nan_npz(d / "signals.npz"), "signals.npz", "content differs"),
    (lambda d: (d / "signals.npz").write_bytes(b"garbage"), "signals.npz", "bytes"),
    (lambda d: (d / "meta.json").unlink(), "meta.json", "missing"),
    (lambda d: (d / "grid.npz").unlink(), "grid.npz", "missing"),
    (lambda d: (d / "content.json").unlink(), "content.json", "no content id"),
    (lambda d: (d / "content.json").write_text("{"), "content.json", "unreadable"),
])
def test_damage_is_detected_and_names_the_file(tmp_path, damage, file, reason):
    from dynobs.data import DamagedEntry

    d = _sealed(tmp_path)
    load_dataset(d)
    damage(d)
    with pytest.raises(DamagedEntry, match=f"{file}: .*{reason}"):
        load_dataset(d)


def test_snapshot_change_is_seen_through_a_restored_mtime_and_a_copy_is_accepted(tmp_path):
    from dynobs.data import DamagedEntry, check_entry

    d = _sealed(tmp_path)
    f = d / "snapshots.npy"
    st = f.stat()
    _nan_npy(f)
    os.utime(f, ns=(st.st_atime_ns, st.st_mtime_ns))  # the change time cannot be set back
    with pytest.raises(DamagedEntry, match="snapshots.npy"):
        load_dataset(d)
    e = _sealed(tmp_path, "e")
    shutil.copytree(e, tmp_path / "copy")  # new time stamps, same content: checked in full once, then trusted
    rec = check_entry(tmp_path / "copy", "dataset")
    assert rec.content_id == check_entry(e, "dataset").content_id
    assert json.loads((tmp_path / "copy" / "content.json").read_text())["files"]["snapshots.npy"]["mtime_ns"] == \
        (tmp_path / "copy" / "snapshots.npy").stat().st_mtime_ns


def test_content_id_is_the_content_not_the_write(tmp_path):
    from dynobs.data import check_entry

    a, b, c = _sealed(tmp_path, "a"), _sealed(tmp_path, "b"), _sealed(tmp_path, "c", value=2.0)
    assert check_entry(a).content_id == check_entry(b).content_id != check_entry(c).content_id
    assert load_dataset(a).content_id == check_entry(a).content_id


def _build_counted(path, counter, value=1.0):
    with open(counter, "a") as f:
        f.write("x")
    write_small(path, value)


def test_damaged_or_legacy_cache_entries_are_rebuilt_with_a_warning(tmp_path, caplog):
    counter = tmp_path / "calls"
    make = lambda p: _build_counted(p, counter)  # noqa: E731
    d = cached_dataset(tmp_path / "c", {"a": 1}, make, label="t").path
    _garbage(d / "snapshots.npy")
    again = cached_dataset(tmp_path / "c", {"a": 1}, make, label="t")
    assert counter.read_text() == "xx" and float(again.snapshot_data[3, 0]) == 3.0
    assert any("snapshots.npy" in r.getMessage() and r.levelname == "WARNING" for r in caplog.records)
    (d / "content.json").unlink()  # an entry from before content ids
    cached_dataset(tmp_path / "c", {"a": 1}, make, label="t")
    assert counter.read_text() == "xxx"
    cached_dataset(tmp_path / "c", {"a": 1}, make, label="t")
    assert counter.read_text() == "xxx"  # and then reused


def test_an_unwritable_cache_refuses_a_damaged_entry_in_one_line(tmp_path, monkeypatch):
    from dynobs.data import CacheUnusable
    from dynobs.data import cache as cache_mod

    d = cached_dataset(tmp_path / "c", {"a": 1}, write_small, label="t").path
    monkeypatch.setattr(cache_mod, "_writable", lambda directory: "read-only file system")
    assert cached_dataset(tmp_path / "c", {"a": 1}, write_small, label="t").path == d  # sound: read without a lock
    (d / "meta.json").unlink()
    with pytest.raises(CacheUnusable, match=r"meta.json: missing.*cannot be rebuilt.*read-only.*data.cache_dir") as e:
        cached_dataset(tmp_path / "c", {"a": 1}, write_small, label="t")
    assert "\n" not in str(e.value)


def test_non_finite_simulations_are_not_cached(tmp_path):
    with pytest.raises(ValueError, match="NaN or Inf.*snapshots.npy"):
        cached_dataset(tmp_path / "c", {"a": 1}, lambda p: write_small(p, np.inf), label="t")
    assert not [p for p in (tmp_path / "c").iterdir() if p.is_dir()]


def _hold_lock_and_die(cache, started):
    def make(path):
        started.touch()
        time.sleep(60)
    cached_dataset(cache, {"a": 1}, make, label="t")


def test_a_waiting_run_takes_over_when_the_lock_holder_is_killed(tmp_path):
    ctx = mp.get_context("spawn")
    holder = ctx.Process(target=_hold_lock_and_die, args=(tmp_path / "c", tmp_path / "started"))
    holder.start()
    for _ in range(600):
        if (tmp_path / "started").exists():
            break
        time.sleep(0.05)
    with ctx.Pool(1) as pool:
        waiter = pool.apply_async(_request, (tmp_path / "c", tmp_path / "calls"))
        time.sleep(1.0)
        assert not waiter.ready()  # it waits for the lock
        os.kill(holder.pid, signal.SIGKILL)
        assert waiter.get(timeout=60) == 3.0  # and builds the dataset itself
    holder.join()


def test_a_partial_write_that_does_not_read_back_is_started_over(tmp_path, caplog):
    path = tmp_path / "d"
    (tmp_path / "d.partial").mkdir()
    (tmp_path / "d.partial" / "snapshots.npy").write_bytes(b"\x93NUMPY garbage")
    (tmp_path / "d.partial" / "checkpoint.npz").write_bytes(b"garbage")
    with DatasetWriter(path, n_time=4, grid=GRID, weights=np.ones(12), meta={"dt": 0.5}, keep_partial=True) as w:
        w.write(0, np.ones((4, 12), np.float32), {"t": np.arange(4.0), "s": np.zeros(4)})
    assert "cannot be resumed" in caplog.text
    assert load_dataset(path).snapshot_data.sum() == 48


def test_verify_command_checks_in_full_and_removes_on_demand(tmp_path, capsys):
    from dynobs.data.__main__ import main

    a, b = _sealed(tmp_path / "c", "a"), _sealed(tmp_path / "c", "b")
    assert main(["verify", str(tmp_path / "c")]) == 0
    st = (b / "snapshots.npy").stat()
    _garbage(b / "snapshots.npy")
    os.utime(b / "snapshots.npy", ns=(st.st_atime_ns, st.st_mtime_ns))
    assert main(["verify", str(tmp_path / "c")]) == 1
    out = capsys.readouterr().out
    assert f"ok       dataset  {a}" in out and f"DAMAGED  dataset  {b}: snapshots.npy" in out
    assert main(["verify", "--remove", str(b)]) == 1 and not b.exists()
    assert main(["verify", str(tmp_path / "nothing-here")]) == 2


def test_a_large_file_is_hashed_when_its_stamps_change_not_on_every_load(tmp_path, monkeypatch):
    """Files over BULK_BYTES (a paper-grid POD basis) are checked by size and time stamps on each load, hashed
    in full only when those change: a rewrite is caught even with its modification time set back (ctime)."""
    import os

    from dynobs.data import integrity

    monkeypatch.setattr(integrity, "BULK_BYTES", 1000)
    entry = tmp_path / "pod-x"
    entry.mkdir()
    np.savez(entry / "pod.npz", modes=np.ones((50, 10)))  # 4 kB > BULK_BYTES here
    np.save(entry / "small.npy", np.ones(3))
    integrity.seal(entry, "pod")
    scanned = []
    real = integrity.scan_file
    monkeypatch.setattr(integrity, "scan_file", lambda p: scanned.append(p.name) or real(p))
    integrity.check_entry(entry, "pod")
    assert scanned == ["small.npy"]  # the large file is not read again
    st = (entry / "pod.npz").stat()
    np.savez(entry / "pod.npz", modes=np.full((50, 10), 2.0))  # same size, other content
    os.utime(entry / "pod.npz", ns=(st.st_atime_ns, st.st_mtime_ns))
    with pytest.raises(integrity.DamagedEntry, match="content differs"):
        integrity.check_entry(entry, "pod")
