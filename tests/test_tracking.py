"""Tests of dynobs.tracking: write a headless .rrd, read it back with Rerun's own reader."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest
import rerun.blueprint as rrb
from rerun.chunk import RrdReader

from dynobs.tracking.rerun import TIMELINE, RunRecording, default_blueprint, read_recording

# Any warning (ours, Rerun's "RerunWarning" for a malformed batch, numpy's) fails these tests.
pytestmark = pytest.mark.filterwarnings("error")


def _temporal_chunks(path: Path, entity: str) -> list[pa.RecordBatch]:
    reader = RrdReader(path)
    return [
        c.to_record_batch() for c in reader.stream() if c.entity_path == "/" + entity and not c.is_static
    ]


def _image_rows(path: Path, entity: str) -> list[np.ndarray]:
    """Decoded uint8 RGB images logged on ``entity``, as (height, width, 3) arrays."""
    out = []
    for c in RrdReader(path).stream():
        if c.entity_path != "/" + entity:
            continue
        rb = c.to_record_batch()
        buffers = rb.column("Image:buffer").to_pylist()
        formats = rb.column("Image:format").to_pylist()
        for buf, fmt in zip(buffers, formats):
            fmt = fmt[0]
            out.append(np.asarray(buf[0], dtype=np.uint8).reshape(fmt["height"], fmt["width"], 3))
    return out


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(1234)


def test_roundtrip_entities_and_row_counts(tmp_path: Path, rng: np.random.Generator) -> None:
    path = tmp_path / "run.rrd"
    rec = RunRecording(path, recording_id="test-run")
    assert rec.partial_path == tmp_path / "run.rrd.partial"
    assert rec.partial_path.exists() and not path.exists()

    t = 0.1 * np.arange(500)
    energy_est = rng.standard_normal(500)
    energy_est[[0, 10, 499]] = np.nan  # skipped: 497 rows
    energy_est[20] = np.inf  # skipped too: 496 rows
    rec.log_series("signals/s", t, np.sin(t))
    rec.log_series("observer/energy/true", t, np.cos(t))
    rec.log_series("observer/energy/estimated", t, energy_est)
    rec.log_series("signals/y1", t[:320], rng.standard_normal(320))
    rec.log_series("signals/y1", t[320:], rng.standard_normal(180))  # appended: 500 rows
    rec.log_series("signals/all_nan", t, np.full(500, np.nan))  # nothing logged
    rec.log_series_style("observer/energy/true", name="true", color=(0, 0, 0))
    rec.log_series_style("observer/energy/estimated", color=(220, 40, 40))
    rec.log_bar_chart("pod/eigenvalues", np.array([5.0, 2.0, 1.0, 0.5]))
    rec.log_image("pod/modes/0", rng.standard_normal((6, 40)))
    for k, tk in enumerate([0.0, 2.5, 5.0]):
        rec.log_image("observer/field/true", rng.standard_normal((6, 40)), t=tk)
        rec.log_image("gl/field", rng.standard_normal(64), t=tk + 0.1 * k)
    rec.log_text("metrics", "| metric | value |\n|---|---|\n| FIT | 0.97 |")
    bp = default_blueprint(
        {"signals": ["signals/s", "signals/y1"], "energy": ["observer/energy/true", "observer/energy/estimated"]},
        ["pod/modes/0", "observer/field/true", "gl/field"],
        ["pod/eigenvalues"],
    )
    rec.send_blueprint(bp)
    assert not path.exists()

    assert rec.close() == path
    assert path.exists() and not rec.partial_path.exists()
    assert rec.close() == path  # idempotent

    assert read_recording(path) == {
        "gl/field": 3,
        "metrics": 1,
        "observer/energy/estimated": 496,
        "observer/energy/true": 500,
        "observer/field/true": 3,
        "pod/eigenvalues": 1,
        "pod/modes/0": 1,
        "signals/s": 500,
        "signals/y1": 500,
    }
    reader = RrdReader(path)
    assert [r.recording_id for r in reader.recordings()] == ["test-run"]
    assert len(reader.blueprints()) == 1


def test_times_are_rounded_to_the_nanosecond(tmp_path: Path) -> None:
    # Rerun's own float->duration conversion truncates (0.3 s -> 299_999_999 ns); ours rounds.
    t = 0.1 * np.arange(1000)
    with RunRecording(tmp_path / "run.rrd") as rec:
        rec.log_series("signals/s", t, np.sin(t))
        rec.log_image("pod/field", np.ones((2, 3)), t=0.3)
    (batch,) = _temporal_chunks(tmp_path / "run.rrd", "signals/s")
    ns = np.asarray(batch.column(TIMELINE).cast(pa.int64()))
    np.testing.assert_array_equal(np.sort(ns), np.rint(t * 1e9).astype(np.int64))
    (img,) = _temporal_chunks(tmp_path / "run.rrd", "pod/field")
    assert img.column(TIMELINE).cast(pa.int64()).to_pylist() == [300_000_000]
    assert set(img.schema.names) >= {TIMELINE} and "log_time" not in img.schema.names


def test_image_orientation_colormap_and_1d_band(tmp_path: Path) -> None:
    y = np.linspace(-1.0, 1.0, 5)
    field = np.repeat(y[:, None], 7, axis=1)  # field[j, i] = y_j: positive at the top
    field[2, 3] = np.nan
    with RunRecording(tmp_path / "run.rrd") as rec:
        rec.log_image("f2d", field)
        rec.log_image("f1d", np.linspace(-1.0, 1.0, 40))
        rec.log_image("short", np.array([1.0, -1.0]))
    (img,) = _image_rows(tmp_path / "run.rrd", "f2d")
    assert img.shape == (5, 7, 3)
    red, blue = img[..., 0].astype(int), img[..., 2].astype(int)
    assert np.all(red[0] > blue[0] + 50)  # top row: y = +1, dark-red end of RdBu_r
    assert np.all(blue[-1] > red[-1] + 50)  # bottom row: y = -1, dark-blue end
    np.testing.assert_array_equal(img[2, 3], [128, 128, 128])  # NaN pixel is grey
    (band,) = _image_rows(tmp_path / "run.rrd", "f1d")
    assert band.shape == (5, 40, 3)  # 40 // 8 identical rows
    assert np.all(band == band[:1])
    assert band[0, 0, 2] > band[0, 0, 0] and band[0, -1, 0] > band[0, -1, 2]  # x increases to the right
    (short,) = _image_rows(tmp_path / "run.rrd", "short")
    assert short.shape == (1, 2, 3)


def test_image_color_limits_degenerate_fields(tmp_path: Path) -> None:
    with RunRecording(tmp_path / "run.rrd") as rec:
        rec.log_image("zeros", np.zeros((3, 4)))
        rec.log_image("const", np.full((3, 4), 2.0), symmetric=False, cmap="viridis")
        rec.log_image("nans", np.full((3, 4), np.nan))
    assert read_recording(tmp_path / "run.rrd") == {"const": 1, "nans": 1, "zeros": 1}
    (nans,) = _image_rows(tmp_path / "run.rrd", "nans")
    assert np.all(nans == 128)


def test_exception_keeps_partial_file_only(tmp_path: Path) -> None:
    path = tmp_path / "run.rrd"
    t = np.arange(50.0)
    with pytest.raises(ZeroDivisionError), RunRecording(path) as rec:
        rec.log_series("signals/s", t, t)
        1 / 0  # noqa: B018
    assert not path.exists()
    assert rec.partial_path.exists()
    assert read_recording(rec.partial_path) == {"signals/s": 50}
    with pytest.raises(RuntimeError, match="aborted"):
        rec.close()


def test_closed_recording_refuses_logging(tmp_path: Path) -> None:
    rec = RunRecording(tmp_path / "run.rrd")
    rec.close()
    with pytest.raises(RuntimeError, match="closed"):
        rec.log_text("metrics", "late")


@pytest.mark.parametrize("payload", [b"", b"RRF2", bytes(range(256)) * 4, "random"])
def test_read_recording_rejects_non_recordings(tmp_path: Path, payload: bytes | str, rng: np.random.Generator) -> None:
    path = tmp_path / "garbage.rrd"
    path.write_bytes(rng.bytes(4096) if payload == "random" else payload)
    with pytest.raises(ValueError, match="not a valid Rerun recording"):
        read_recording(path)


def test_read_recording_rejects_truncated_file(tmp_path: Path) -> None:
    path = tmp_path / "run.rrd"
    with RunRecording(path) as rec:
        rec.log_series("signals/s", np.arange(3000.0), np.ones(3000))
    data = path.read_bytes()
    cut = tmp_path / "cut.rrd"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match="not a valid Rerun recording"):
        read_recording(cut)


def test_read_recording_missing_file(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="no Rerun recording"):
        read_recording(tmp_path / "nope.rrd")


def test_empty_recording_reads_as_empty(tmp_path: Path) -> None:
    assert read_recording(RunRecording(tmp_path / "run.rrd").close()) == {}


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda r: r.log_series("s", np.arange(3.0), np.arange(4.0)), "equal length"),
        (lambda r: r.log_series("s", np.arange(3.0), np.ones((2, 3))), "1-D"),
        (lambda r: r.log_series("s", np.array([0.0, np.nan]), np.ones(2)), "finite"),
        (lambda r: r.log_series("s", np.array([0.0, 1e10]), np.ones(2)), r"\|t\|"),
        (lambda r: r.log_series("s", np.arange(2.0), np.ones(2) * 1j), "real"),
        (lambda r: r.log_series("", np.arange(2.0), np.ones(2)), "non-empty path"),
        (lambda r: r.log_series("__x", np.arange(2.0), np.ones(2)), "reserved"),
        (lambda r: r.log_series_style("s"), "name, a color"),
        (lambda r: r.log_series_style("s", color=(0, 0, 300)), "0..255"),
        (lambda r: r.log_series_style("s", color=(0.5, 0.5, 0.5)), "0..255"),
        (lambda r: r.log_bar_chart("b", np.array([1.0, np.nan])), "finite"),
        (lambda r: r.log_bar_chart("b", np.ones((2, 2))), "1-D"),
        (lambda r: r.log_image("i", np.ones((2, 3, 3))), r"\(ny, nx\)"),
        (lambda r: r.log_image("i", np.ones((0, 3))), r"\(ny, nx\)"),
        (lambda r: r.log_image("i", np.ones((2, 3)), cmap="nope"), "colormap"),
        (lambda r: r.log_image("i", np.ones((2, 3)), t=float("nan")), "finite"),
        (lambda r: r.log_image("i", np.ones((2, 3)) * 1j), "real"),
    ],
)
def test_invalid_inputs_raise(tmp_path: Path, call, match: str) -> None:
    with RunRecording(tmp_path / "run.rrd") as rec:
        with pytest.raises(ValueError, match=match):
            call(rec)
    assert read_recording(tmp_path / "run.rrd") == {}


def test_invalid_paths(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="'.rrd'"):
        RunRecording(tmp_path / "run.txt")
    with pytest.raises(FileNotFoundError, match="does not exist"):
        RunRecording(tmp_path / "missing_dir" / "run.rrd")


def test_default_blueprint_variants(tmp_path: Path) -> None:
    full = default_blueprint(
        {"signals": ["signals/s"], "y1": ["observer/y1/true", "observer/y1/estimated"]},
        [f"pod/modes/{i}" for i in range(5)],
        ["pod/eigenvalues"],
        text_entities=["metrics"],
        image_columns=3,
    )
    only_series = default_blueprint({"signals": ["signals/s"]}, [], [], text_entities=[])
    only_images = default_blueprint({}, ["pod/modes/0"], [])
    for bp in (full, only_series, only_images):
        assert isinstance(bp, rrb.Blueprint)
    with RunRecording(tmp_path / "run.rrd") as rec:
        for bp in (full, only_series, only_images):
            rec.send_blueprint(bp)
    assert len(RrdReader(tmp_path / "run.rrd").blueprints()) == 3  # one blueprint store per send; the last is active


@pytest.mark.parametrize(
    ("args", "kwargs", "match"),
    [
        (({}, [], []), {"text_entities": []}, "nothing to show"),
        (({"signals": []}, [], []), {}, "non-empty list"),
        (({"signals": "signals/s"}, [], []), {}, "non-empty list"),
        (({"": ["signals/s"]}, [], []), {}, "non-empty view names"),
        (({}, ["a"], []), {"image_columns": 0}, "image_columns"),
    ],
)
def test_default_blueprint_rejects_bad_layouts(args: tuple, kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        default_blueprint(*args, **kwargs)
