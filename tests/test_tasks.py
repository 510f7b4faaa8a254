"""The task layer: one registry, one check per task, and metrics declared once.

Every artefact (recordings, figures, report) reads a task's metrics by key; here each
task runs on the Ginzburg–Landau amplifier (and the stability task on a coarse grid),
its metrics are wrapped in a dict that logs every key read, its artefacts are written,
and every key read must be one the task declares (:mod:`dynobs.tasks.metrics`); every key
written must be declared, and every key declared ``always`` written.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from dynobs.sources import CAPABILITIES, REGISTRY, get_source, require
from dynobs.tasks import TASKS, get_task
from dynobs.tasks.metrics import RUN_KEYS, SPECS


class KeyLog(dict):
    """A dict that records the keys read from it (``[]`` and ``get``)."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.read: set[str] = set()
        self.required: set[str] = set()

    def __getitem__(self, key):
        self.read.add(key)
        self.required.add(key)
        return super().__getitem__(key)

    def get(self, key, default=None):
        self.read.add(key)
        return super().get(key, default)


GL = ["solver=ginzburg_landau", "solver.n_points=100", "progress=false"]
CASES = {
    "observer": GL,
    "control": [*GL, "experiment=control"],
    "compare": [*GL, "experiment=compare_gl", "galerkin.k_study=[4,12]", "galerkin.stride_study=[2]",
                "galerkin.length_study=[50]", "compare.q_study.q=[1,50]"],
    "stability": ["experiment=stability", "stability.n_stations=6", "progress=false"],
}


@pytest.fixture(scope="module")
def task_runs(tmp_path_factory):
    """Each task of :data:`CASES`: (cfg, result) with the metrics wrapped in a :class:`KeyLog`."""
    from dynobs.run import prepare
    from tests.conftest import compose

    cache = tmp_path_factory.mktemp("cache")
    out = {}
    for name, overrides in CASES.items():
        cfg, _, plan = prepare(compose([*overrides, f"data.cache_dir={cache}"]))
        res = get_task(cfg.task).run(cfg, plan)
        out[name] = (cfg, dataclasses.replace(res, metrics=KeyLog(res.metrics)))
    return out


@pytest.mark.parametrize("name", list(CASES))
def test_artefacts_read_only_metrics_the_task_declares_and_wrote(task_runs, name, tmp_path: Path) -> None:
    from dynobs.tracking.artefacts import write_artefacts

    cfg, res = task_runs[name]
    spec = SPECS[cfg.task]
    m = res.metrics
    assert not spec.undeclared(m), f"{cfg.task} writes undeclared metrics: {spec.undeclared(m)}"
    required = spec.required(dict(m))
    assert required <= set(m), f"{cfg.task} misses declared metrics: {sorted(required - set(m))}"
    write_artefacts(cfg, res, tmp_path)
    assert m.read, "the artefacts read no metric at all"
    assert not spec.undeclared(m.read), f"artefacts of {cfg.task} read keys no task writes: {spec.undeclared(m.read)}"
    assert m.required <= set(m), f"artefacts of {cfg.task} index keys this run did not write: {m.required - set(m)}"
    missing = {k for k in m.read if k not in m and k in required}
    assert not missing, missing


def test_the_results_tables_metrics_are_declared() -> None:
    from dynobs.tracking.tables import METRICS

    assert all(any(s.declares(k) for s in SPECS.values()) for k in METRICS)
    assert not RUN_KEYS & set().union(*(s.always for s in SPECS.values()))


def test_one_registry_of_tasks_each_with_check_run_and_metrics() -> None:
    from dynobs.tracking.artefacts import WRITERS

    assert set(TASKS) == set(SPECS) == set(WRITERS)
    for name in TASKS:
        t = get_task(name)
        assert callable(t.check) and callable(t.run) and isinstance(t.PLANNED, bool) and t.METRICS is SPECS[name]
    with pytest.raises(ValueError, match=r"task='nope' is not one of \['observer'"):
        get_task("nope")


@pytest.mark.parametrize("name", sorted(REGISTRY))
def test_every_source_declares_what_it_provides(name, tmp_path_factory) -> None:
    src = get_source(name)
    cfg = src.Config()
    if "load" in src.capabilities:  # a source read from files: the example dataset
        from dynobs.solver.example import write_example

        d = tmp_path_factory.mktemp("example")
        write_example(d)
        cfg.path, cfg.path_test = str(d / "learn.zarr"), str(d / "test.zarr")
    src.validate(cfg)
    assert src.capabilities <= set(CAPABILITIES) and isinstance(src.paper_flow, bool)
    lo, hi = src.snapshot_x_range(cfg)
    assert lo < hi and len(src.signal_names(cfg)) >= 1 and all(src.sensor_words(cfg))
    for cap in src.capabilities:  # a declared capability is the function it stands for
        fn = {"simulate": "simulate", "noise_response": "noise_response", "actuator": "actuator_response",
              "closed_loop": "simulate_closed_loop", "true_system": "true_system", "full_state": "full_system",
              "load": "load"}[cap]
        assert callable(getattr(src, fn)), (name, cap)


def test_a_task_needing_a_capability_the_source_lacks_fails_in_one_line(compose_cfg) -> None:
    from dynobs.run import ConfigError, prepare

    with pytest.raises(ValueError, match=r"^task=control needs the exact sampled system .*'true_system'.*"
                                         r"solver=blasius does not provide"):
        require("blasius", "true_system", "task=control")
    with pytest.raises(ConfigError, match=r"compare.estimators.true_kalman.kind=true_kalman needs the exact sampled "
                                          r"system \(capability 'true_system'\), which solver=blasius"):
        prepare(compose_cfg(["experiment=compare_estimators", "+estimator=[true_kalman]", "solver.grid=tiny"]))


def test_the_entry_checks_each_config_once(compose_cfg, monkeypatch) -> None:
    import dynobs.config as C
    from dynobs.run import prepare
    from dynobs.tasks import compare as T

    calls = {"plan": 0, "check": 0}
    make_plan, check = C.make_plan, T.check

    def counted(name, fn):
        def wrapper(*a, **k):
            calls[name] += 1
            return fn(*a, **k)
        return wrapper

    monkeypatch.setattr(C, "make_plan", counted("plan", make_plan))
    monkeypatch.setattr(T, "check", counted("check", check))
    prepare(compose_cfg(["experiment=compare_gl"]))
    assert calls == {"plan": 1, "check": 1}
