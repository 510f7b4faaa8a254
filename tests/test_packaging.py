"""The configs ship in the package (Hydra's ``pkg://dynobs.conf``); a lab adds its own beside them."""

import subprocess
import sys
from importlib.resources import files
from pathlib import Path

import pytest
import yaml

from dynobs.run import CONFIG_PATH

SOURCE = Path(__file__).resolve().parent.parent

LAB_SOLVER = """\
# @package _global_
# a lab's flow: the built-in Ginzburg-Landau amplifier at a lower mu0
defaults:
  - ginzburg_landau
  - _self_

solver:
  mu0: 0.3
"""
LAB_EXPERIMENT = """\
# @package _global_
experiment: short
data:
  test_duration: 900.0
"""


@pytest.fixture
def lab(tmp_path):
    """A lab's own config directory: one more solver and one more experiment."""
    root = tmp_path / "lab" / "conf"
    (root / "solver").mkdir(parents=True)
    (root / "experiment").mkdir()
    (root / "solver" / "gl_subcritical.yaml").write_text(LAB_SOLVER)
    (root / "experiment" / "short.yaml").write_text(LAB_EXPERIMENT)
    return root


def _compose(overrides, hydra_cfg=False):
    from hydra import compose, initialize_config_module

    from dynobs.config import register_configs

    register_configs()
    with initialize_config_module(version_base="1.3", config_module=CONFIG_PATH.removeprefix("pkg://")):
        return compose(config_name="config", overrides=list(overrides), return_hydra_config=hydra_cfg)


def test_the_app_reads_its_configs_from_the_package():
    assert CONFIG_PATH == "pkg://dynobs.conf"
    conf = files("dynobs.conf")
    assert conf.joinpath("config.yaml").is_file()
    assert conf.joinpath("solver", "ginzburg_landau.yaml").is_file()
    assert conf.joinpath("sweep", "fig10_k.yaml").is_file()  # sweeps/ is the group sweep


@pytest.mark.skipif(not (SOURCE / "conf" / "config.yaml").exists(), reason="not run from the source tree")
def test_every_config_of_the_source_tree_is_in_the_package_unchanged():
    conf = files("dynobs.conf")
    mine = {p.relative_to(SOURCE / "conf"): p for p in (SOURCE / "conf").rglob("*.yaml")}
    mine |= {Path("sweep") / p.name: p for p in (SOURCE / "sweeps").glob("*.yaml")}
    assert len(mine) > 30
    for rel, path in mine.items():
        assert conf.joinpath(*rel.parts).read_text() == path.read_text(), rel


def test_a_sweep_composes_from_the_package():
    cfg = _compose(["+sweep=fig10_k", "solver=ginzburg_landau"], hydra_cfg=True)
    assert cfg.experiment == "fig10_k" and cfg.solver.name == "ginzburg_landau"
    assert "pod.k" in cfg.hydra.sweeper.params


def test_a_search_path_entry_adds_a_lab_s_solver_and_experiment(lab):
    cfg = _compose([f"hydra.searchpath=[file://{lab}]", "solver=gl_subcritical", "experiment=short", "ident=subspace"])
    assert cfg.solver.name == "ginzburg_landau" and cfg.solver.mu0 == 0.3  # the lab's value over GL's
    assert cfg.pod.k == 12  # the rest of GL's settings come with it
    assert cfg.experiment == "short" and cfg.data.test_duration == 900.0
    assert cfg.ident.method == "subspace"  # the package's groups are still there


def test_a_lab_s_config_is_checked_against_the_schema(lab):
    from hydra.errors import ConfigCompositionException

    (lab / "solver" / "gl_typo.yaml").write_text(LAB_SOLVER.replace("mu0:", "mu00:"))
    with pytest.raises(ConfigCompositionException) as info:
        _compose([f"hydra.searchpath=[file://{lab}]", "solver=gl_typo"])
    assert "mu00" in str(info.value) + str(info.value.__cause__)


def test_config_dir_on_the_command_line_adds_a_lab_s_configs(lab, tmp_path):
    run_in = tmp_path / "empty"
    run_in.mkdir()
    p = subprocess.run([sys.executable, "-m", "dynobs.run", "--config-dir", str(lab), "solver=gl_subcritical",
                        "experiment=short", "--cfg", "job"], cwd=run_in, capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    cfg = yaml.safe_load(p.stdout)
    assert cfg["solver"]["name"] == "ginzburg_landau" and cfg["solver"]["mu0"] == 0.3
    assert cfg["experiment"] == "short" and cfg["data"]["test_duration"] == 900.0
    assert not list(run_in.iterdir())  # composing writes nothing
