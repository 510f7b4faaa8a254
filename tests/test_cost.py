"""Sizes nobody would wait for are refused before any work, in one line naming the key and the size."""

from pathlib import Path

import pytest

import dynobs
from dynobs.run import ConfigError, prepare

CONF = Path(dynobs.__file__).resolve().parent.parent / "conf"
GL = ["solver=ginzburg_landau"]


def compose(overrides):
    from hydra import compose as hcompose
    from hydra import initialize_config_dir

    from dynobs.config import register_configs

    register_configs()
    with initialize_config_dir(version_base="1.3", config_dir=str(CONF)):
        return hcompose(config_name="config", overrides=list(overrides))


@pytest.mark.parametrize("override, expect", [
    ("pod.n_snap_pod=60000", ["pod.n_snap_pod", "26.8 GiB", "limits.memory_gib"]),
    ("data.learn_duration=1e9", ["data.learn_duration", "2e+09 samples", "limits.max_samples"]),
    ("data.learn_duration=1e308", ["data.learn_duration", "inf samples"]),
    ("solver.dt=1e-9", ["solver.dt=1e-09", "limits.max_samples"]),
    ("experiment=control control.weight=1e300", ["control.weight=1e+300"]),
    ("experiment=stability stability.n_stations=1000000", ["stability.n_stations=1000000", "limits.max_stations"]),
    ("solver=blasius experiment=compare_estimators compare.estimators.lse_d.q=100000", ["compare.estimators.lse_d.q", "GiB"]),
])
def test_unaffordable_sizes_are_refused_naming_key_and_size(override, expect):
    with pytest.raises(ConfigError) as exc:
        prepare(compose([*GL, *override.split(), "limits.memory_gib=8"]))
    line = str(exc.value)
    assert len(line.splitlines()) == 1
    for text in expect:
        assert text in line


def test_the_defaults_and_the_paper_sizes_pass():
    for ov in ([*GL], [*GL, "experiment=control"], [*GL, "experiment=stability"], ["solver=blasius"],
               ["solver=blasius", "experiment=compare_estimators"], ["solver=blasius", "experiment=control"]):
        prepare(compose([*ov, "limits.memory_gib=8"]))  # the paper grid's runs on an 8 GiB machine


def test_a_higher_limit_lets_a_large_gram_matrix_through():
    prepare(compose([*GL, "pod.n_snap_pod=60000", "data.learn_duration=100000", "limits.memory_gib=64"]))
