"""Config composition and the errors a user meets first."""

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
