"""Tests of dynobs.tracking's recordings: written headless, read back with Rerun's own reader."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pytest
import rerun.blueprint as rrb
from rerun.chunk import RrdReader

from dynobs.tracking import plot2d as P
from dynobs.tracking.recordings import (Identity, observer_recording, run_identity, stability_recording,
                                        sweep_application_id, sweep_recording)
from dynobs.tracking.readback import markdown_rows, read_texts
from dynobs.tracking.rerun import RunRecording, read_recording, read_recording_info, time_quantum, timeline_name

# Any warning (ours, Rerun's "RerunWarning" for a malformed batch, numpy's) fails these tests.
pytestmark = pytest.mark.filterwarnings("error")


def _image_rows(path: Path, entity: str) -> list[np.ndarray]:
    """Decoded uint8 RGB images logged on ``entity``, as (height, width, 3) arrays."""
    out = []
    for c in RrdReader(path).stream():
        if c.entity_path != "/" + entity or "Image:buffer" not in c.to_record_batch().schema.names:
            continue
        rb = c.to_record_batch()
        for buf, fmt in zip(rb.column("Image:buffer").to_pylist(), rb.column("Image:format").to_pylist()):
            out.append(np.asarray(buf[0], dtype=np.uint8).reshape(fmt[0]["height"], fmt[0]["width"], 3))
    return out


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(1234)


# ---- the time axis ---------------------------------------------------------------------------------------


@pytest.mark.parametrize(("times", "q", "name"), [
    ((np.arange(0, 12000, 5.0),), 1.0, "t"),
    ((0.5 * np.arange(2201), 100.0), 0.1, "t×10"),
    ((0.25 * np.arange(9),), 0.01, "t×100"),
    ((np.array([3.0]), np.array([0.001])), 0.001, "t×1000"),
])
def test_time_quantum_is_the_coarsest_exact_power_of_ten(times, q, name) -> None:
    assert time_quantum(*times) == pytest.approx(q)
    assert timeline_name(time_quantum(*times)) == name


def test_time_quantum_rejects_what_a_sequence_cannot_hold() -> None:
    with pytest.raises(ValueError, match="multiples of 1e-6"):
        time_quantum(np.array([1.0 / 3.0]))
    with pytest.raises(ValueError, match="finite"):
        time_quantum(np.array([0.0, np.nan]))


def test_times_are_a_sequence_timeline_in_flow_units(tmp_path: Path) -> None:
    t = 0.5 * np.arange(1000)  # the Ginzburg–Landau sampling
    with RunRecording(tmp_path / "run.rrd", time_quantum=time_quantum(t)) as rec:
        assert rec.timeline == "t×10"
        rec.log_series("signals/s", t, np.sin(t))
        rec.log_image("pod/field", np.ones((2, 3)), t=0.5)
    info = read_recording_info(tmp_path / "run.rrd")
    assert info.timelines == {"t×10": "sequence"}  # no clock: no duration, no log_time
    assert info.time_range["t×10"] == (0, 4995)
    (batch,) = [c.to_record_batch() for c in RrdReader(tmp_path / "run.rrd").stream()
                if c.entity_path == "/signals/s" and not c.is_static]
    np.testing.assert_array_equal(np.sort(np.asarray(batch.column("t×10"))), 5 * np.arange(1000))
    assert batch.schema.field("t×10").type == pa.int64()


def test_a_time_off_the_quantum_raises(tmp_path: Path) -> None:
    with RunRecording(tmp_path / "run.rrd") as rec:  # quantum 1
        with pytest.raises(ValueError, match="not a multiple of the recording's time quantum"):
            rec.log_series("s", np.array([0.0, 0.5]), np.ones(2))
    with pytest.raises(ValueError, match="power of ten"):
        RunRecording(tmp_path / "bad.rrd", time_quantum=0.5)


# ---- RunRecording ------------------------------------------------------------------------------------------


def test_roundtrip_entities_rows_identity_and_layout(tmp_path: Path, rng: np.random.Generator) -> None:
    path = tmp_path / "run.rrd"
    rec = RunRecording(path, application_id="dynobs test", recording_id="test-run", name="pod.k=20",
                       time_quantum=0.1, properties={"overrides": "pod.k=20", "missing": None})
    assert rec.partial_path.exists() and not path.exists()
    t = 0.1 * np.arange(500)
    est = rng.standard_normal(500)
    est[[0, 10, 499]] = np.nan  # skipped: 497 rows
    est[20] = np.inf  # skipped too: 496
    rec.log_series("signals/s", t, np.sin(t))
    rec.log_series("observer/energy/estimated", t, est)
    rec.log_series("signals/y1", t[:320], rng.standard_normal(320))
    rec.log_series("signals/y1", t[320:], rng.standard_normal(180))  # appended: 500 rows
    rec.log_series("signals/all_nan", t, np.full(500, np.nan))  # nothing logged
    rec.log_series_style("observer/energy/estimated", name="observer", color=(220, 40, 40), width=1.0)
    rec.log_states("observer/phase", [0.0, 10.0, 30.0], ["a", "b", None], {"a": ("A", (1, 2, 3)), "b": ("B", (4, 5, 6))})
    for tk in (0.0, 2.5, 5.0):
        rec.log_image("fields/true", rng.standard_normal((6, 40)), t=tk, limits=(-3.0, 3.0))
    rec.log_text("metrics", "| metric | value |\n|---|---|\n| FIT | 0.97 |")
    rec.send_blueprint(rrb.Blueprint(rrb.Horizontal(
        rrb.TimeSeriesView(origin="/signals", name="signals"), rrb.TextDocumentView(origin="/metrics", name="numbers"),
        name="everything")))
    assert rec.close() == path and rec.close() == path  # idempotent
    assert path.exists() and not rec.partial_path.exists()
    info = read_recording_info(path)
    assert info.rows == {"fields/true": 3, "metrics": 1, "observer/energy/estimated": 496, "observer/phase": 3,
                         "signals/s": 500, "signals/y1": 500}
    assert (info.application_id, info.recording_id, info.name) == ("dynobs test", "test-run", "pod.k=20")
    assert info.properties == {"overrides": "pod.k=20"}
    assert info.ranges == {"fields/true": [(-3.0, 3.0, "RdBu_r")]}
    assert sorted(info.view_names) == ["everything", "numbers", "signals"]
    assert read_recording(path) == info.rows


def test_image_orientation_colours_and_explicit_range(tmp_path: Path) -> None:
    y = np.linspace(-1.0, 1.0, 5)
    field = np.repeat(y[:, None], 7, axis=1)  # field[j, i] = y_j: positive at the top
    field[2, 3] = np.nan
    with RunRecording(tmp_path / "run.rrd") as rec:
        assert rec.log_image("f2d", field) == (-1.0, 1.0)
        assert rec.log_image("weak", 0.25 * field, limits=(-1.0, 1.0)) == (-1.0, 1.0)
        rec.log_image("zeros", np.zeros((3, 4)))
        rec.log_image("const", np.full((3, 4), 2.0), symmetric=False, cmap="viridis")
    img, = _image_rows(tmp_path / "run.rrd", "f2d")
    assert img.shape == (5, 7, 3)
    red, blue = img[..., 0].astype(int), img[..., 2].astype(int)
    assert np.all(red[0] > blue[0] + 50)  # top row: y = +1, dark-red end of RdBu_r
    assert np.all(blue[-1] > red[-1] + 50)  # bottom row: y = -1, dark-blue end
    np.testing.assert_array_equal(img[2, 3], [128, 128, 128])  # NaN pixel is grey
    weak, = _image_rows(tmp_path / "run.rrd", "weak")  # on the strong field's scale: paler
    assert np.all(np.abs(weak[0].astype(int) - 247).mean() < np.abs(img[0].astype(int) - 247).mean())
    ranges = read_recording_info(tmp_path / "run.rrd").ranges
    assert ranges["weak"] == ranges["f2d"] == [(-1.0, 1.0, "RdBu_r")]
    assert ranges["zeros"] == [(-1.0, 1.0, "RdBu_r")] and ranges["const"] == [(1.5, 2.5, "viridis")]


def test_exception_keeps_partial_file_only(tmp_path: Path) -> None:
    path = tmp_path / "run.rrd"
    with pytest.raises(ZeroDivisionError), RunRecording(path) as rec:
        rec.log_series("signals/s", np.arange(50.0), np.arange(50.0))
        1 / 0  # noqa: B018
    assert not path.exists() and rec.partial_path.exists()
    assert read_recording(rec.partial_path) == {"signals/s": 50}
    with pytest.raises(RuntimeError, match="aborted"):
        rec.close()
    closed = RunRecording(tmp_path / "other.rrd")
    closed.close()
    with pytest.raises(RuntimeError, match="closed"):
        closed.log_text("metrics", "late")


@pytest.mark.parametrize("payload", [b"", b"RRF2", bytes(range(256)) * 4, "random"])
def test_read_recording_rejects_non_recordings(tmp_path: Path, payload: bytes | str, rng: np.random.Generator) -> None:
    path = tmp_path / "garbage.rrd"
    path.write_bytes(rng.bytes(4096) if payload == "random" else payload)
    with pytest.raises(ValueError, match="not a valid Rerun recording"):
        read_recording(path)


def test_read_recording_rejects_truncated_and_missing_files(tmp_path: Path) -> None:
    path = tmp_path / "run.rrd"
    with RunRecording(path) as rec:
        rec.log_series("signals/s", np.arange(3000.0), np.ones(3000))
    cut = tmp_path / "cut.rrd"
    cut.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    with pytest.raises(ValueError, match="not a valid Rerun recording"):
        read_recording(cut)
    with pytest.raises(FileNotFoundError, match="no Rerun recording"):
        read_recording(tmp_path / "nope.rrd")
    assert read_recording(RunRecording(tmp_path / "empty.rrd").close()) == {}


@pytest.mark.parametrize(("call", "match"), [
    (lambda r: r.log_series("s", np.arange(3.0), np.arange(4.0)), "equal length"),
    (lambda r: r.log_series("s", np.arange(3.0), np.ones((2, 3))), "1-D"),
    (lambda r: r.log_series("s", np.array([0.0, np.nan]), np.ones(2)), "finite"),
    (lambda r: r.log_series("s", np.array([0.0, 1e19]), np.ones(2)), r"\|t\|"),
    (lambda r: r.log_series("s", np.arange(2.0), np.ones(2) * 1j), "real"),
    (lambda r: r.log_series("", np.arange(2.0), np.ones(2)), "non-empty path"),
    (lambda r: r.log_series("__x", np.arange(2.0), np.ones(2)), "reserved"),
    (lambda r: r.log_series_style("s"), "name, a color"),
    (lambda r: r.log_series_style("s", color=(0, 0, 300)), "0..255"),
    (lambda r: r.log_states("p", [0.0], ["a"], {}), "no style"),
    (lambda r: r.log_image("i", np.ones((2, 3, 3))), r"\(ny, nx\)"),
    (lambda r: r.log_image("i", np.ones(4)), r"\(ny, nx\)"),
    (lambda r: r.log_image("i", np.ones((2, 3)), cmap="nope"), "colormap"),
    (lambda r: r.log_image("i", np.ones((2, 3)), limits=(1.0, 1.0)), "increasing"),
    (lambda r: r.log_image("i", np.ones((2, 3)), t=float("nan")), "finite"),
])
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


# ---- plots in a 2-D view ------------------------------------------------------------------------------------


def test_frame_maps_data_onto_its_rectangle_and_log_axes_by_decade() -> None:
    f = P.Frame((0.0, 10.0), (-1.0, 1.0), left=5.0, top=2.0, width=100.0, height=40.0)
    np.testing.assert_allclose(f.scene([0.0, 10.0, 5.0], [-1.0, 1.0, 0.0]), [[5, 42], [105, 2], [55, 22]])
    g = P.Frame((0.0, 1.0), (1e-6, 1.0), height=60.0, log_y=True)
    np.testing.assert_allclose(g.scene([0.0, 0.0], [1e-6, 1e-3])[:, 1], [60.0, 30.0], rtol=1e-6)
    assert np.isnan(g.scene([0.0], [0.0])[0, 1])  # no place for 0 on a log axis
    with pytest.raises(ValueError, match="log axis"):
        P.Frame((0.0, 1.0), (0.0, 1.0), log_y=True)
    with pytest.raises(ValueError, match="increasing"):
        P.Frame((1.0, 1.0), (0.0, 1.0))


@pytest.mark.parametrize(("lo", "hi"), [(0.0, 1100.0), (-11.7, 11.7), (150.0, 950.0), (0.003, 0.0071)])
def test_nice_ticks_are_round_inside_and_few(lo: float, hi: float) -> None:
    ticks = P.nice_ticks(lo, hi)
    assert 2 <= ticks.size <= 7 and ticks.min() >= lo and ticks.max() <= hi
    steps = np.diff(ticks)
    np.testing.assert_allclose(steps, steps[0])
    mantissa = steps[0] / 10 ** np.floor(np.log10(steps[0]))
    assert min(abs(mantissa - m) for m in (1, 2, 2.5, 5)) < 1e-9
    np.testing.assert_array_equal(P.decade_ticks(1e-15, 2.0), 10.0 ** np.arange(-15, 1, 3))
    assert P.tick_label(1e-12, log=True) == "10⁻¹²" and P.tick_label(0.25) == "0.25"


def test_resample_rows_is_exact_on_linear_profiles() -> None:
    y = np.array([0.0, 0.1, 0.5, 2.0, 10.0, 40.0])  # clustered at the wall, like the solver's grid
    field = 3.0 * y[:, None] + np.arange(4.0)[None, :]
    y_new = np.linspace(0.0, 10.0, 48)
    np.testing.assert_allclose(P.resample_rows(field, y, y_new), 3.0 * y_new[:, None] + np.arange(4.0))


def test_curves_keep_their_data_and_leave_the_frame_out(tmp_path: Path) -> None:
    f = P.Frame((0.0, 1.0), (0.0, 1.0))
    x = np.linspace(0.0, 1.0, 11)
    y = np.where(x > 0.5, 2.0, x)  # the right half is above the frame: not drawn
    with RunRecording(tmp_path / "run.rrd") as rec:
        P.draw_axes(rec, "plot/axes", f, x_label="x", y_label="y")
        P.draw_curve(rec, "plot/curve", f, x, y)
    (batch,) = [c.to_record_batch() for c in RrdReader(tmp_path / "run.rrd").stream() if c.entity_path == "/plot/curve"]
    (strips,) = batch.column("LineStrips2D:strips").to_pylist()
    assert len(strips) == 1 and len(strips[0]) == 6  # x = 0 ... 0.5
    np.testing.assert_allclose(batch.column("y").to_pylist()[0], y)  # the data, not scene coordinates
    info = read_recording_info(tmp_path / "run.rrd")
    assert info.ranges["plot/curve"] == [(0.0, 1.0, "y axis")]
    assert {"plot/axes/frame", "plot/axes/x_ticks", "plot/axes/y_ticks", "plot/axes/names"} <= set(info.rows)


# ---- the recordings of the tasks ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def gl_cache(tmp_path_factory) -> Path:
    """One data cache for the Ginzburg–Landau tasks of this module."""
    return tmp_path_factory.mktemp("cache")


@pytest.fixture(scope="module")
def gl_result(gl_cache):
    """One Ginzburg–Landau observer task (seconds), with fields at three instants."""
    from dynobs.tasks.observer import run as run_observer_task
    from dynobs.run import prepare
    from tests.conftest import compose

    cache = gl_cache
    cfg, _, plan = prepare(compose(["solver=ginzburg_landau", f"data.cache_dir={cache}",
                                    "validation.fields_at=[110,200,300]"]))
    return cfg, run_observer_task(cfg, plan)


def test_observer_recording_on_ginzburg_landau(gl_result, tmp_path: Path) -> None:
    cfg, res = gl_result
    path = observer_recording(cfg, res, tmp_path / "run.rrd", run_identity(tmp_path, "observer", "ginzburg_landau"))
    info = read_recording_info(path)
    assert info.application_id == "dynobs observer ginzburg_landau"
    assert info.timelines == {"t×10": "sequence"}  # t = 0, 0.5, ..., 1100 read as 10 t
    assert info.time_range["t×10"] == (0, 11000)
    n_val = int(round((1100 - 100) / 0.5)) + 1  # samples from validation.t_start to the end
    for e in ("energy", "y1", "y10", "cp"):
        assert info.rows[f"observer/{e}/true"] == info.rows[f"observer/{e}/estimated"] == n_val
    assert info.rows["signals/s"] == 2201
    assert info.rows["observer/phase"] == 4  # no estimate, transient, FIT window, after it
    assert info.rows["fields/true"] == info.rows["fields/estimated"] == 3  # one curve per instant
    # one scale for truth and estimate: the y axis of the 1-D fields, ±1.15 max|true|
    (lo, hi, kind), = info.ranges["fields/true"]
    assert info.ranges["fields/estimated"] == [(lo, hi, kind)] and kind == "y axis" and lo == -hi
    vmax = max(np.abs(res.learn.grid.to_fields(f[1])[0]).max() for f in res.fields)
    assert hi == pytest.approx(1.15 * vmax)
    assert {f"pod/modes/{j}" for j in range(1, 5)} <= set(info.rows) and "pod/eigenvalues" in info.rows
    names = info.view_names
    assert None not in names and not any("container" in n.lower() for n in names)
    assert {"Re q(x) at t = 110: simulation, observer", "Re q(x) at t = 300: simulation, observer"} <= set(names)
    assert any(n.startswith("observer from t = 100; FIT window [200, 1000]") for n in names)


def test_a_sweep_job_writes_signals_only_under_the_sweeps_id(gl_result, tmp_path: Path) -> None:
    import dataclasses

    cfg, res = gl_result
    sweep_dir = tmp_path / "12-00-00_fig10_k_abc123"
    job = sweep_dir / "3"
    job.mkdir(parents=True)
    (sweep_dir / "multirun.yaml").write_text(
        "hydra:\n  overrides:\n    task: ['+sweep=fig10_k', 'solver=ginzburg_landau', 'pod.k=6,12']\n")
    (job / "row.json").write_text(json.dumps({"run_id": "3-a1b2c3", "overrides":
                                              "pod.k=12 ident.section=3 +sweep=fig10_k solver=ginzburg_landau"}))
    ident = run_identity(job, "observer", "ginzburg_landau")
    assert ident == Identity(sweep_application_id(sweep_dir), "3-a1b2c3", "pod.k=12 ident.section=3",
                             ident.properties, sweep=True)
    sweep_cfg = dataclasses.replace(cfg, tracking=dataclasses.replace(cfg.tracking, fields=False))
    info = read_recording_info(observer_recording(sweep_cfg, res, job / "run.rrd", ident))
    assert (info.application_id, info.name) == ("dynobs sweep 12-00-00_fig10_k_abc123", "pod.k=12 ident.section=3")
    assert set(info.rows) == {"signals/s", "observer/energy/true", "observer/energy/estimated", "observer/cp/true",
                              "observer/cp/estimated", "observer/phase", "metrics/observer", "metrics/all"}
    # the jobs' layout holds only what a job logs (no view waits for sweep.rrd's entities), and sweep.rrd
    # has a layout of its own under an application id of its own
    assert not any(n and n.startswith("sweep.rrd") for n in info.view_names)
    assert sweep_application_id(sweep_dir, summary=True) not in (info.application_id, "")
    full = observer_recording(cfg, res, tmp_path / "full.rrd", run_identity(tmp_path, "observer"))
    assert (job / "run.rrd").stat().st_size < 0.7 * full.stat().st_size


def test_sweep_recording_draws_figure_10(tmp_path: Path) -> None:
    k = np.repeat([10, 20, 40], 3)
    fit = np.array([60.0, 62.0, 64.0, 90.0, 91.0, 92.0, 93.0, 93.5, 94.0])
    df = pd.DataFrame({"pod.k": k, "fit_energy": fit, "status": "ok", "run_dir": [f"/s/{i}" for i in range(9)],
                       "overrides": [f"pod.k={a} ident.section={i % 3}" for i, a in enumerate(k)]})
    summary = df.groupby("pod.k").agg(fit_energy_mean=("fit_energy", "mean"), fit_energy_std=("fit_energy", "std"),
                                      n_jobs=("fit_energy", "size")).reset_index()
    summary["n_failed"] = summary["n_diverged"] = 0
    ident = Identity(sweep_application_id(tmp_path), "sweep-x", "sweep x")
    info = read_recording_info(sweep_recording(tmp_path / "sweep.rrd", df, summary, ["pod.k"], ident))
    assert info.application_id == f"dynobs sweep {tmp_path.name}"
    assert info.rows["sweep/fig10/mean"] == info.rows["sweep/fig10/std"] == info.rows["sweep/fig10/jobs"] == 1
    reader = RrdReader(tmp_path / "sweep.rrd")
    (mean,) = [c.to_record_batch() for c in reader.stream() if c.entity_path == "/sweep/fig10/mean"]
    np.testing.assert_allclose(mean.column("x").to_pylist()[0], [10, 20, 40])
    np.testing.assert_allclose(mean.column("y").to_pylist()[0], [62.0, 91.0, 93.5])
    (std,) = [c.to_record_batch() for c in reader.stream() if c.entity_path == "/sweep/fig10/std"]
    np.testing.assert_allclose(np.array(std.column("hi").to_pylist()[0]) - std.column("lo").to_pylist()[0],
                               2 * summary["fit_energy_std"].to_numpy())
    assert "Fig. 10: FIT of E against k (POD modes), mean ± std" in info.view_names


def test_stability_recording_draws_figures_2_and_3(tmp_path: Path) -> None:
    from dynobs.tasks.stability import StabilityResult
    from dynobs.stability.blasius import run_stability_analysis
    from dynobs.stability.config import StabilityConfig

    cfg = StabilityConfig(n_stations=3, n_dispersion=15, n_cheb=50)  # ~2 s; Re_c still 519.06
    a = run_stability_analysis(cfg)
    res = StabilityResult(a, {"re_crit": a.re_crit, "group_velocity": a.group_velocity})
    info = read_recording_info(stability_recording(res, tmp_path / "run.rrd",
                                                   run_identity(tmp_path, "stability")))
    assert info.application_id == "dynobs stability" and info.timelines == {}
    n_disp = len(a.dispersion)
    assert {"stability/neutral_curve/branch_I", "stability/neutral_curve/branch_II"} <= set(info.rows)
    assert {f"stability/growth/{i}" for i in range(n_disp)} <= set(info.rows)
    assert {f"stability/dispersion/{i}" for i in range(n_disp)} <= set(info.rows)
    reader = RrdReader(tmp_path / "run.rrd")
    (lo,) = [c.to_record_batch() for c in reader.stream() if c.entity_path == "/stability/neutral_curve/branch_I"]
    np.testing.assert_allclose(lo.column("y").to_pylist()[0], a.omega_lo_curve)
    assert any(n.startswith("Fig. 2: neutral curve") for n in info.view_names)


# ---- every row of every table a recording builds has a value -------------------------------------------------


def _empty_cells(path: Path) -> dict[str, list[list[str]]]:
    """Per text document of the recording, its table rows with a cell that is empty or says nothing."""
    nothing = {"", "—", "–", "None", "nan", "NaN"}
    out = {}
    for entity, text in read_texts(path).items():
        bad = [row for row in markdown_rows(text) if any(c in nothing for c in row)]
        if bad:
            out[entity] = bad
    return out


def test_observer_recording_tables_have_every_value(gl_result, tmp_path: Path) -> None:
    cfg, res = gl_result
    path = observer_recording(cfg, res, tmp_path / "run.rrd", run_identity(tmp_path, "observer", "ginzburg_landau"))
    texts = read_texts(path)
    assert {"metrics/observer", "metrics/all"} <= set(texts)
    rows = markdown_rows(texts["metrics/observer"])
    assert [r[0] for r in rows][:2] == ["FIT E, %", "FIT y₁, %"] and all(len(r) == 2 for r in rows)
    assert _empty_cells(path) == {}
    # the sensor is named as this flow's, not the boundary layer's wall shear
    assert any("input sensor s (Re q over a Gaussian (σ = 1) at x = -7)" in (n or "") for n in read_recording_info(path).view_names)
    assert not any("wall shear" in (n or "") for n in read_recording_info(path).view_names)


@pytest.fixture(scope="module")
def gl_control(gl_cache):  # ~20 s: its own learning data and the true system's LQG
    """The control task on the Ginzburg–Landau flow, with the true system's LQG as reference (seconds)."""
    from dynobs.tasks.control import run as run_control_task
    from dynobs.run import prepare
    from tests.conftest import compose

    cfg, _, plan = prepare(compose(["experiment=control", "solver=ginzburg_landau", f"data.cache_dir={gl_cache}"]))
    return cfg, run_control_task(cfg, plan)


@pytest.mark.slow
def test_control_recording_closed_loop_table_reads_the_metrics_the_task_writes(gl_control, tmp_path: Path) -> None:
    from dynobs.tracking.recordings.control import control_recording, numbers_rows

    cfg, res = gl_control
    assert res.reference is not None  # the Ginzburg–Landau flow knows its true system
    path = control_recording(cfg, res, tmp_path / "run.rrd", run_identity(tmp_path, "control"))
    rows = markdown_rows(read_texts(path)["metrics/control"])
    assert [r[0] for r in rows] == [label for label, _ in numbers_rows(res)]
    assert len(rows) == 8  # the loop's four, the identification's FIT, the true-system LQG's three
    assert _empty_cells(path) == {}
    shown = {r[0]: float(r[1]) for r in rows}
    assert shown["FIT E of the model (s and u), %"] == pytest.approx(res.metrics["fit_energy_both"], rel=1e-3)
    assert shown["true LQG: E reduction, %"] == pytest.approx(res.metrics["ref_energy_reduction"], rel=1e-3)


@pytest.mark.slow
def test_compare_recording_tables_have_every_value_and_keep_their_columns(gl_cache, tmp_path: Path) -> None:
    from dynobs.tasks.compare import run as run_compare_task
    from dynobs.run import prepare
    from dynobs.tracking.recordings.compare import compare_recording
    from tests.conftest import compose

    cfg, _, plan = prepare(compose(["experiment=compare_gl", f"data.cache_dir={gl_cache}", "galerkin.k_study=[4]",
                                    "galerkin.stride_study=[2]", "galerkin.length_study=[]", "compare.q_study.q=[1,10]",
                                    "compare.estimators.lse_delay_s.q=20"]))
    res = run_compare_task(cfg, plan)
    path = compare_recording(cfg, res, tmp_path / "run.rrd", run_identity(tmp_path, "compare"))
    texts = read_texts(path)
    assert _empty_cells(path).keys() <= {"compare/table", "compare/galerkin_study", "compare/q_study_table"}
    fits = markdown_rows(texts["compare/summary"])
    assert [r[0] for r in fits] == [r["estimator"] for r in res.table] and _empty_cells(path).get("compare/summary") is None
    # a criterion that holds "|" keeps its words: the claims are a list, each criterion whole
    piped = [c for c in res.claims if "|" in c["criterion"]]
    assert piped and all(c["criterion"] in texts["compare/claims"] for c in piped)
    assert texts["compare/claims"].count("- **") == len(res.claims)


def test_markdown_tables_escape_a_pipe_inside_a_cell() -> None:
    from dynobs.tracking.recordings.compare import records_markdown

    rows = [{"claim": "comparable", "criterion": "|FIT difference| <= 10", "verdict": True}]
    (cells,) = markdown_rows(records_markdown(rows))
    assert cells == ["comparable", "|FIT difference| <= 10", "True"]


# ---- report.md ---------------------------------------------------------------------------------------------


def test_report_differences_are_points_for_percentages_and_ranges_score_within(tmp_path: Path) -> None:
    from dynobs.paper import PAPER
    from dynobs.tracking.report import write_report

    a, b = tmp_path / "control_energy", tmp_path / "control_cp"
    for d in (a, b):
        d.mkdir()
        (d / "fig16_control.png").write_bytes(b"")
    (tmp_path / "observer").mkdir()
    (tmp_path / "observer" / "fig08_validation.png").write_bytes(b"")
    fit = PAPER["fit_energy"].value + 4.67
    text = write_report(tmp_path / "report.md", {"fit_energy": (fit, "obs"), "k_plateau": (40, "sweep"),
                                                 "t_trans": (2200.0, "obs")}, title="x",
                        figures=[a / "fig16_control.png", tmp_path / "observer" / "fig08_validation.png",
                                 b / "fig16_control.png"]).read_text()
    rows = {r[0]: r for r in markdown_rows(text)}
    assert rows[PAPER["fit_energy"].what][4] == "+4.67 points"  # not +5.0 %, a relative change of a percentage
    assert rows[PAPER["k_plateau"].what][4] == "within the paper's range 40–50"
    assert rows[PAPER["t_trans"].what][4] == "+10.0%"  # not a percentage: relative
    figures = [line for line in text.splitlines() if line.startswith("![")]
    # paper order (Fig. 8 before Fig. 16), and the two Figure 16s told apart by their run directory
    assert figures == ["![observer/fig08_validation.png](observer/fig08_validation.png)",
                       "![control_energy/fig16_control.png](control_energy/fig16_control.png)",
                       "![control_cp/fig16_control.png](control_cp/fig16_control.png)"]
    assert "*Fig. 16:" in text and "*Fig. 8:" in text


# ---- the screenshot tool: a recording is selected by serving it alone ---------------------------------------


def _screenshot_tool():
    import importlib.util

    path = Path(__file__).resolve().parent.parent / "tools" / "rrd_screenshots.py"
    spec = importlib.util.spec_from_file_location("rrd_screenshots", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_screenshot_tool_serves_each_selected_recording_alone_and_prints_each_png(tmp_path: Path, monkeypatch) -> None:
    tool = _screenshot_tool()
    files = []
    for rid in ("sweep-x", "0-abc", "1-def"):
        with RunRecording(tmp_path / f"{rid}.rrd", recording_id=rid, name=rid) as rec:
            rec.log_text("metrics", "| a | b |\n|:--|--:|\n| x | 1 |")
        files.append(tmp_path / f"{rid}.rrd")
    assert tool.pick(files, ["0-abc", str(files[2])]) == [("0-abc", files[1]), ("1-def", files[2])]
    with pytest.raises(SystemExit, match="recording ids: 0-abc, 1-def, sweep-x"):
        tool.pick(files, ["no-such-id"])
    served, printed = [], []

    def fake_shoot(fs, png, **kw):  # what a viewer instance would hold, and the PNG it writes
        served.append(list(fs))
        png.write_bytes(b"png")
        return png

    monkeypatch.setattr(tool, "shoot_served", fake_shoot)
    monkeypatch.setattr(tool.shutil, "which", lambda name: "/usr/bin/" + name)

    def on_saved(p: Path) -> None:
        assert p.is_file()  # printed once written, before the next viewer starts
        printed.append(p.name)

    tool.screenshots(files, tmp_path, "sweep", wait=0, timeout=0, width=10, height=10, select=["sweep-x", "1-def"],
                     on_saved=on_saved)
    assert served == [files, [files[0]], [files[2]]]  # all together, then each selected one alone
    assert printed == ["sweep.png", "sweep_sweep-x.png", "sweep_1-def.png"]


class _Comparison:
    """What the compare recording's tabs read of a comparison: estimators, their kinds and figures."""

    FIGURES = {13: ["observer", "galerkin"], 14: ["observer", "lse_d"],
               15: ["observer", "lse_c", "lse_d", "lse_e", "lse_f_caption", "lse_f_text"]}

    def __init__(self, kinds: dict[str, str]) -> None:
        from types import SimpleNamespace

        self.validations = dict.fromkeys(kinds)
        self.configs = {n: SimpleNamespace(kind=k) for n, k in kinds.items()}

    def pick(self, kind, layout=None):
        return "observer" if "observer" in self.validations else None

    def figure_estimators(self, fig):
        return self.FIGURES[fig]


@pytest.mark.parametrize("names", [
    # the paper grid's comparison: 15 estimators
    ["observer", "galerkin", "lse_c", "lse_d", "lse_e", "lse_f_caption", "lse_f_text", "lse_d_all_modes", "lse_s",
     "lse_delay_s", "observer_two", "observer_two_near", "lse_three", "observer_three", "true_kalman"],
    # Ginzburg–Landau's: 5
    ["observer", "galerkin", "lse_s", "lse_delay_s", "true_kalman"]])
def test_the_comparison_tabs_show_every_estimator_with_the_observer_and_a_legend_that_fits(names) -> None:
    from dynobs.tracking.recordings.compare import TAB_ESTIMATORS, _groups

    kind = {"galerkin": "galerkin_kalman", "true_kalman": "true_kalman"}
    res = _Comparison({n: kind.get(n, "observer" if n.startswith("observer") else "lse") for n in names})
    tabs = _groups(res)
    assert {n for members in tabs.values() for n in members} == set(names)
    for tab, members in tabs.items():
        assert members[0] == "observer" and len(members) - 1 <= TAB_ESTIMATORS, tab
    if len(names) == 5:
        assert list(tabs) == ["Fig. 13", "other estimators"]
    else:
        assert list(tabs) == ["Fig. 13", "Fig. 14", "Fig. 15", "LSE", "observers", "Kalman"]


def test_figure_10_saturation_and_a_sweep_whose_jobs_all_failed():
    """The saturation point is the smallest N_snap within one point of the best mean FIT; a sweep
    with no job that finished (its summary holds counts only) gives no number, not an error."""
    from dynobs.tracking.report import sweep_numbers
    from dynobs.tracking.tables import saturation

    ok = pd.DataFrame({"ident.n_snap": [750, 1000, 2000, 4000], "n_ok": [2, 2, 2, 2],
                       "fit_energy_mean": [-100.0, 96.9, 98.0, 98.4]})
    assert saturation(ok, "ident.n_snap") == 2000
    assert sweep_numbers(ok, "ident.n_snap", "here") == {"nsnap_saturation": (2000.0, "here")}
    failed = pd.DataFrame({"ident.n_snap": [750, 1000], "n_jobs": [10, 10], "n_ok": [0, 0], "n_failed": [10, 10]})
    assert saturation(failed, "ident.n_snap") is None
    assert sweep_numbers(failed, "ident.n_snap", "here") == {}
