"""The project-wide results table: damaged lines, cut lines, names with a dot, rebuild from disk."""

import json
import logging

import pandas as pd

from dynobs.results import rebuild
from dynobs.tracking import tables
from dynobs.tracking.tables import append_row, load_results


def test_bad_lines_are_skipped_naming_file_and_line_and_never_freeze_the_table(tmp_path, caplog):
    stem = tmp_path / "results"
    append_row(stem, {"run_id": "a", "status": "ok", "fit_energy": 98.0})
    with open(tmp_path / "results.jsonl", "ab") as f:
        f.write(b"[1, 2, 3]\n")  # valid JSON, not an object
        f.write(b"{\"run_id\": \"\xff\xfe\"}\n")  # not UTF-8
    with caplog.at_level(logging.WARNING):
        append_row(stem, {"run_id": "b", "status": "ok", "fit_energy": 97.0})
    warned = [r.getMessage() for r in caplog.records]
    assert any("results.jsonl line 2 skipped" in w for w in warned)
    assert any("results.jsonl line 3 skipped" in w and "UTF-8" in w for w in warned)
    assert sorted(pd.read_parquet(tmp_path / "results.parquet")["run_id"]) == ["a", "b"]


def test_a_row_appended_after_a_cut_line_starts_its_own_line(tmp_path):
    stem = tmp_path / "results"
    append_row(stem, {"run_id": "a", "status": "running"})
    with open(tmp_path / "results.jsonl", "ab") as f:
        f.write(b'{"run_id": "a", "stat')  # a full disk cut the final row
    append_row(stem, {"run_id": "a", "status": "ok", "fit_energy": 98.0})
    df = load_results(stem)
    assert df.set_index("run_id").loc["a", "status"] == "ok"


def test_appending_reads_nothing_of_the_history(tmp_path, monkeypatch):
    stem = tmp_path / "results"
    (tmp_path / "results.jsonl").write_text("".join(json.dumps({"run_id": str(i), "status": "ok"}) + "\n"
                                                    for i in range(1000)))

    def no_read(*a, **k):
        raise AssertionError("the history was read")

    monkeypatch.setattr(tables, "load_results", no_read)
    append_row(stem, {"run_id": "new", "status": "running"}, refresh=False)
    assert (tmp_path / "results.jsonl").read_text().splitlines()[-1] == '{"run_id": "new", "status": "running"}'


def test_a_table_name_with_a_dot_keeps_its_files_together(tmp_path):
    stem = tmp_path / "x.v1"
    append_row(stem, {"run_id": "a", "status": "ok"})
    names = sorted(p.name for p in tmp_path.iterdir())
    assert "x.v1.jsonl" in names and "x.v1.lock" in names and "x.v1.parquet" in names and "x.jsonl" not in names


def test_rebuild_from_the_run_directories(tmp_path):
    for i, status in enumerate(["ok", "failed"]):
        d = tmp_path / "outputs" / "runs" / f"r{i}"
        d.mkdir(parents=True)
        (d / "row.json").write_text(json.dumps({"run_id": f"r{i}", "pod.k": 8 + i}))
        (d / "metrics.json").write_text(json.dumps({"status": status}))
    cached = tmp_path / "outputs" / "cache" / "x"
    cached.mkdir(parents=True)
    (cached / "row.json").write_text("{}")
    (tmp_path / "outputs" / "results.jsonl").write_bytes(b"\x00garbage")
    assert rebuild(tmp_path / "outputs", tmp_path / "outputs" / "results") == 2
    df = load_results(tmp_path / "outputs" / "results").set_index("run_id")
    assert df["status"].to_dict() == {"r0": "ok", "r1": "failed"}
    assert (tmp_path / "outputs" / "results.jsonl.bak").exists()


def test_a_running_job_of_another_host_reads_incomplete_once_its_heartbeat_is_stale(tmp_path):
    import os
    import time

    from dynobs.tracking.tables import STALE_SECONDS, resolve_status

    run_dir = tmp_path / "run"
    run_dir.mkdir()
    (run_dir / "heartbeat").touch()
    row = {"status": "running", "host": "node-that-crashed", "pid": 1, "run_dir": str(run_dir)}
    assert resolve_status(row) == "running"
    old = time.time() - STALE_SECONDS - 5
    os.utime(run_dir / "heartbeat", (old, old))
    assert resolve_status(row) == "incomplete"
