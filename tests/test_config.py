"""Config composition and the errors a user meets first."""

import re
from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf

from dynobs.config import make_plan

CONF = Path(__file__).resolve().parent.parent / "conf"
EXPERIMENTS = sorted(p.stem for p in (CONF / "experiment").glob("*.yaml"))
SOLVERS = sorted(p.stem for p in (CONF / "solver").glob("*.yaml"))


@pytest.mark.parametrize("experiment", EXPERIMENTS)
def test_every_experiment_composes(compose_cfg, experiment):
    cfg = OmegaConf.to_object(compose_cfg([f"experiment={experiment}"]))
    assert cfg.experiment
    text = (CONF / "experiment" / f"{experiment}.yaml").read_text()
    assert text.startswith("# @package _global_\n#"), "experiment files open with a comment"


@pytest.mark.parametrize("solver", SOLVERS)
def test_every_solver_composes_to_its_schema(compose_cfg, solver):
    from dynobs.solver import get_solver

    cfg = OmegaConf.to_object(compose_cfg([f"solver={solver}"]))
    assert isinstance(cfg.solver, get_solver(solver).Config)
    if solver == "file":  # a recorded flow needs its dataset: the plan fails naming the key
        with pytest.raises(ValueError, match=r"solver\.path is empty"):
            make_plan(cfg)
        return
    make_plan(cfg)


@pytest.mark.parametrize(
    "override, key",
    [("pod.bogus=1", "bogus"), ("solver.bogus=1", "bogus"), ("ident.nsnap=3", "nsnap")],
)
def test_unknown_key_fails_at_composition(compose_cfg, override, key):
    with pytest.raises(Exception, match=key):
        compose_cfg([override])


@pytest.mark.parametrize("override, key", [("pod.k=abc", "pod.k"), ("solver.mu0=high", "mu0")])
def test_wrong_type_fails_at_composition(compose_cfg, override, key):
    with pytest.raises(Exception, match=key):
        compose_cfg([override])


@pytest.mark.parametrize(
    "overrides, match",
    [
        (["ident.instruments=magic"], "ident.instruments='magic'"),
        (["ident.method=era"], "ident.method='era'"),
        (["pod.k=2000"], "pod.k=2000"),
        (["ident.section=100"], "ident.section=100"),
        (["validation.window=[200,5000]"], "validation.window"),
        (["pod.dt=0.7"], "pod.dt=0.7"),
        (["ident.order=5"], "ident.order=5"),
        (["control.method=lqr"], "control.method"),
    ],
)
def test_inconsistent_config_is_caught_before_any_work(compose_cfg, overrides, match):
    cfg = OmegaConf.to_object(compose_cfg(["solver=ginzburg_landau", *overrides]))
    with pytest.raises(ValueError, match=match):
        make_plan(cfg)


def test_nan_in_data_is_named(tmp_path):
    from dynobs.data import DatasetWriter, SnapshotGrid, load_dataset

    grid = SnapshotGrid(("u",), (4,), {"x": np.arange(4.0)})
    with DatasetWriter(tmp_path / "d", n_time=3, grid=grid, weights=np.ones(4), meta={"dt": 1.0}) as w:
        snaps = np.ones((3, 4), np.float32)
        snaps[2, 1] = np.nan
        w.write(0, snaps, {"t": np.arange(3.0), "s": np.zeros(3)})
    with pytest.raises(ValueError, match="learning run.*snapshots 0..2 contain NaN"):
        load_dataset(tmp_path / "d").check_finite(key="data (learning run)")


# ---- every numeric key: NaN/Inf and out-of-range values fail in the stage's validation ---------------

def _numeric_keys(obj, prefix):
    """Dotted keys of every float field (and of the first element of float lists / dataclass lists)."""
    import dataclasses

    for f in dataclasses.fields(obj):
        v, key = getattr(obj, f.name), f"{prefix}.{f.name}"
        if dataclasses.is_dataclass(v):
            yield from _numeric_keys(v, key)
        elif isinstance(v, (list, tuple)) and v and dataclasses.is_dataclass(v[0]):
            yield from _numeric_keys(v[0], f"{key}[0]")
        elif isinstance(v, (list, tuple)) and v and isinstance(v[0], float):
            yield f"{key}[0]"
        elif isinstance(v, float) or (v is None and "float" in str(f.type)):
            yield key


def _stage_keys():
    from dynobs.config import RunConfig
    from dynobs.solver import get_solver

    out = []
    for solver in SOLVERS:
        keys = list(_numeric_keys(get_solver(solver).Config(), "solver"))
        for group in ("pod", "ident", "data", "validation", "tracking"):
            keys += _numeric_keys(getattr(RunConfig(), group), group)
        out += [(solver, k) for k in keys]
    out += [("ginzburg_landau", k) for g in ("stability", "verify") for k in _numeric_keys(getattr(RunConfig(), g), g)]
    return out


_COMPOSED: dict = {}


def _dataset_overrides(solver):
    """solver=file reads a dataset: the example one (python -m dynobs.solver.example), written once."""
    if solver != "file":
        return []
    import atexit
    import shutil
    import tempfile

    from dynobs.solver.example import write_example

    if "file_dir" not in _COMPOSED:
        _COMPOSED["file_dir"] = tempfile.mkdtemp(prefix="dynobs-example-")
        atexit.register(shutil.rmtree, _COMPOSED["file_dir"], True)
        write_example(_COMPOSED["file_dir"])
    d = _COMPOSED["file_dir"]
    return [f"solver.path={d}/learn.zarr", f"solver.path_test={d}/test.zarr"]


def _config(compose_cfg, solver):
    import copy

    if solver not in _COMPOSED:
        _COMPOSED[solver] = OmegaConf.to_object(compose_cfg([f"solver={solver}", *_dataset_overrides(solver)]))
    return copy.deepcopy(_COMPOSED[solver])


def _set(cfg, key, value):
    import re

    *path, leaf = re.split(r"\.", key)
    obj = cfg
    for part in path:
        m = re.fullmatch(r"(\w+)\[(\d+)\]", part)
        obj = getattr(obj, m.group(1))[int(m.group(2))] if m else getattr(obj, part)
    m = re.fullmatch(r"(\w+)\[(\d+)\]", leaf)
    if m:
        getattr(obj, m.group(1))[int(m.group(2))] = value
    else:
        setattr(obj, leaf, value)


def _stage_validation(cfg, key):
    """What the app runs for ``key`` before any work (the stage's validate, or the plan that calls it)."""
    group = key.split(".")[0]
    if group in ("tracking", "stability", "verify"):
        getattr(cfg, group).validate()
    else:
        make_plan(cfg)


@pytest.mark.parametrize("value", [float("nan"), float("inf"), -float("inf")], ids=["nan", "inf", "-inf"])
@pytest.mark.parametrize("solver, key", _stage_keys())
def test_every_numeric_key_rejects_nan_and_inf_naming_it(compose_cfg, solver, key, value):
    cfg = _config(compose_cfg, solver)
    _set(cfg, key, value)
    with pytest.raises(ValueError, match=re.escape(key.split("[")[0])):
        _stage_validation(cfg, key)


@pytest.mark.parametrize("solver, key, value", [
    ("ginzburg_landau", "pod.dt", 0.0), ("ginzburg_landau", "pod.dt", -0.5), ("ginzburg_landau", "pod.t_start", -1.0),
    ("ginzburg_landau", "pod.k", 0), ("ginzburg_landau", "pod.n_snap_pod", 1), ("ginzburg_landau", "pod.chunk", 0),
    ("ginzburg_landau", "ident.n_snap", 0), ("ginzburg_landau", "ident.n_snap", -5),
    ("ginzburg_landau", "ident.n_snap", 20), ("ginzburg_landau", "ident.future_horizon", 1),
    ("ginzburg_landau", "ident.past_horizon", 0), ("ginzburg_landau", "ident.section", -1),
    ("ginzburg_landau", "ident.t0", -1.0), ("ginzburg_landau", "ident.dt_section", -1.0),
    ("ginzburg_landau", "ident.instrument_energy", 0.0), ("ginzburg_landau", "ident.instrument_energy", 1.5),
    ("ginzburg_landau", "data.learn_duration", 0.0), ("ginzburg_landau", "data.test_duration", -1.0),
    ("ginzburg_landau", "data.seed_learn", -1), ("ginzburg_landau", "data.seed_test", 2**64),
    ("ginzburg_landau", "validation.t_start", -1.0), ("ginzburg_landau", "validation.transient_window", 0.0),
    ("ginzburg_landau", "validation.window", [300.0, 200.0]), ("ginzburg_landau", "validation.fields_at", [-1.0]),
    ("ginzburg_landau", "tracking.series_stride", 0), ("ginzburg_landau", "tracking.n_mode_images", -1),
    ("ginzburg_landau", "tracking.field_stride", [0, 1]),
    ("ginzburg_landau", "solver.dt", 0.0), ("ginzburg_landau", "solver.n_sub", 0),
    ("ginzburg_landau", "solver.n_points", 8), ("ginzburg_landau", "solver.n_points", 5000),
    ("ginzburg_landau", "solver.sigma_w", 0.0), ("ginzburg_landau", "solver.sigma_sensor", -1.0),
    ("ginzburg_landau", "solver.mu2", 0.0), ("ginzburg_landau", "solver.mu0", 0.5),
    ("ginzburg_landau", "solver.W", -1.0), ("ginzburg_landau", "solver.sensor_noise", -1.0),
    ("ginzburg_landau", "solver.half_length", 0.0), ("ginzburg_landau", "solver.x_s", 100.0),
    ("ginzburg_landau", "solver.window", [5.0, -5.0]),
    ("blasius", "solver.dt", 0.0), ("blasius", "solver.re", 0.0), ("blasius", "solver.dx", 0.0),
    ("blasius", "solver.dx", -1.0), ("blasius", "solver.ny", 4), ("blasius", "solver.dt_internal", 0.0),
    ("blasius", "solver.hyperviscosity", -1.0), ("blasius", "solver.impulse_time", 1.0),
    ("blasius", "solver.t_spinup", -1.0), ("blasius", "solver.sensor_noise", -1.0), ("blasius", "solver.W", 0.0),
    ("blasius", "solver.checkpoint_seconds", 0.0), ("blasius", "solver.y_half", 0.0),
    ("blasius", "solver.fringe.start", -1.0), ("blasius", "solver.fringe.rise", 0.0),
    ("blasius", "solver.fringe.strength", -1.0), ("blasius", "solver.forcing.sigma_x", 0.0),
    ("blasius", "solver.forcing.amplitude", 0.0), ("blasius", "solver.sensor_s.width", 0.0),
    ("blasius", "solver.array_width", 0.0), ("blasius", "solver.snapshot.stride_x", 0),
    ("blasius", "solver.snapshot.x_min", -1.0),
    ("ginzburg_landau", "stability.n_cheb", 4), ("ginzburg_landau", "stability.n_stations", 1),
    ("ginzburg_landau", "stability.re_inlet", 0.0), ("ginzburg_landau", "stability.y_half", 0.0),
    ("ginzburg_landau", "verify.frequencies", [0.0]),
])
def test_out_of_range_values_fail_naming_key_and_value(compose_cfg, solver, key, value):
    cfg = _config(compose_cfg, solver)
    _set(cfg, key, value)
    with pytest.raises(ValueError, match=re.escape(key.split(".")[-1])) as err:
        _stage_validation(cfg, key)
    assert key.split(".")[0] in str(err.value)
