"""The comparison task of §5: configs, errors before any work, the claims, and one run end to end on
the Ginzburg–Landau amplifier (table, figures, recording, results-table row)."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from dynobs.compare.claims import check_claims
from dynobs.run import ConfigError, execute, prepare
from dynobs.tracking.rerun import read_recording


def test_the_paper_grid_comparison_and_the_lse_sweep_plan_without_work(compose_cfg):
    cfg, _, plan = prepare(compose_cfg(["experiment=compare_estimators"]))
    assert cfg.task == "compare" and plan is not None
    names = list(cfg.compare.estimators)
    assert names[:7] == ["observer", "galerkin", "lse_c", "lse_d", "lse_e", "lse_f_caption", "lse_f_text"]
    assert cfg.compare.estimators["lse_d"].n_modes == 20
    assert cfg.compare.field_at == [8000.0]
    cfg, _, _ = prepare(compose_cfg(["+sweep=compare_lse"]))
    assert list(cfg.compare.estimators) == ["lse"]


@pytest.mark.parametrize("overrides, match", [
    (["+estimator=[lse_d]", "compare.estimators.lse_d.layout=zz"], "compare.estimators.lse_d.layout='zz'"),
    (["+estimator=[lse_d]", "solver=ginzburg_landau", "compare.field_at=[500]",
      "compare.estimators.lse_d.n_modes=5"], "lse10_500_950_00"),
    (["+estimator=[lse_d]"], None),
    (["+estimator=[lse_d]", "compare.field_at=[99999]"], "compare.field_at"),
    (["+estimator=[galerkin_kalman]", "compare.estimators.galerkin.layout=d"], "compare.estimators.galerkin.layout"),
    (["+estimator=[lse_d]", "compare.estimators.lse_d.q=0"], "compare.estimators.lse_d.q=0"),
    (["+estimator=[lse_d]", "compare.estimators.lse_d.n_modes=500"], "n_modes=500"),
    (["+estimator=[lse_d]", "compare.primary=nope"], "compare.primary"),
    (["+estimator=[lse_d]", "compare.q_study.q=[1,2]"], "compare.q_study"),
    (["+estimator=[lse_d]", "galerkin.riccati=bogus"], "galerkin.riccati"),
])
def test_bad_comparisons_fail_before_any_work_naming_the_key(compose_cfg, tmp_path, overrides, match):
    overrides = ["task=compare", f"data.cache_dir={tmp_path / 'cache'}"] + overrides
    if match is None:  # the control case: this one plans
        prepare(compose_cfg(overrides))
        return
    with pytest.raises(ConfigError, match=match.replace("[", r"\[").replace("(", r"\(")):
        execute(compose_cfg(overrides), tmp_path / "run", overrides, table=False)
    assert not (tmp_path / "cache").exists() and not (tmp_path / "run").exists()


def test_an_empty_comparison_is_a_config_error(compose_cfg):
    with pytest.raises(ConfigError, match="compare.estimators is empty"):
        prepare(compose_cfg(["task=compare"]))


def _row(name, kind, layout, q=1, **m):
    base = {"estimator": name, "kind": kind, "layout": layout, "q": q if kind == "lse" else None,
            "fit_energy": 90.0, "fit_y1": 90.0, "fit_y10": 80.0, "field_error_8000": 0.2, "t_trans": 1500.0}
    return {**base, **m}


def test_claims_follow_the_numbers():
    table = [_row("observer", "observer", "s", fit_energy=98.0),
             _row("galerkin", "galerkin_kalman", "s", fit_y1=85.0, fit_y10=75.0),
             _row("lse_c", "lse", "c", fit_energy=80.0, field_error_8000=0.4, t_trans=0.0),
             _row("lse_d", "lse", "d", fit_energy=60.0, field_error_8000=0.7, t_trans=0.0),
             _row("lse_e", "lse", "e", fit_energy=50.0, field_error_8000=0.8, t_trans=0.0),
             _row("lse_f_caption", "lse", "f_caption", fit_energy=5.0, field_error_8000=0.95, t_trans=0.0),
             _row("lse_f_text", "lse", "f_text", fit_energy=50.0, field_error_8000=0.5, t_trans=0.0)]
    study = [{"study": "k", "k": 10, "impulse_dt": 5.0, "impulse_length": 3500.0, "stability": "marginal"},
             {"study": "k", "k": 90, "impulse_dt": 5.0, "impulse_length": 3500.0, "stability": "stable"}]
    verdict = {c["claim"]: c["verdict"] for c in check_claims(table, study, [8000.0])}
    assert verdict["LSE from 10 sensors in [500, 950] is well below the observer in FIT_E"] == "confirmed"
    assert verdict["LSE from two sensors at x = 150 and 950 (caption) recovers almost nothing"] == "confirmed"
    assert verdict["LSE from two sensors at x = 200 and 950 (text) recovers almost nothing"] == "refuted"
    assert verdict["LSE needs sensors over the whole domain: (c) is the best layout"] == "confirmed"
    assert verdict["the Galerkin observer is comparable to the identified one in y_1 and y_10"] == "confirmed"
    assert verdict["Galerkin models from a coarsely sampled impulse response may be unstable"] == "confirmed"
    assert verdict["the LSE has no transient, the observer one of about T_conv"] == "confirmed"
    table[3]["fit_energy"] = 95.0
    verdict = {c["claim"]: c["verdict"] for c in check_claims(table, study, [8000.0])}
    assert verdict["LSE from 10 sensors in [500, 950] is well below the observer in FIT_E"] == "refuted"


def test_ginzburg_landau_comparison_end_to_end(compose_cfg, tmp_path):
    overrides = [
        "experiment=compare_gl", f"data.cache_dir={tmp_path / 'cache'}",
        f"tracking.results_table={tmp_path / 'runs' / 'results'}",
        "galerkin.k_study=[4,12]", "galerkin.stride_study=[4]", "galerkin.length_study=[25]",
        "compare.q_study.q=[1,600]", "compare.estimators.lse_delay_s.q=600",
        "~compare.estimators.true_kalman",  # a 316-state Riccati equation: tested in test_galerkin, test_oracle
    ]
    run_dir = tmp_path / "runs" / "one"
    m = execute(compose_cfg(overrides), run_dir, overrides)
    assert m["status"] == "ok"
    table = pd.read_csv(run_dir / "comparison.csv").set_index("estimator")
    assert list(table.index) == ["observer", "galerkin", "lse_s", "lse_delay_s"]
    fit = table["fit_energy"]
    # the primary (first) estimator's FITs are the run's; every estimator's are in the metrics
    assert m["fit_energy"] == pytest.approx(fit["observer"]) and m["fit_energy_galerkin"] == pytest.approx(fit["galerkin"])
    # the same numbers as the observer task on the same data: the observer is the pipeline's
    from omegaconf import OmegaConf

    from dynobs.config import make_plan
    from dynobs.tasks import observer as T_obs

    ocfg = OmegaConf.to_object(compose_cfg(["solver=ginzburg_landau", f"data.cache_dir={tmp_path / 'cache'}",
                                            "progress=false"]))
    assert fit["observer"] == pytest.approx(T_obs.run(ocfg, make_plan(ocfg)).metrics["fit_energy"], abs=1e-9)
    # where the true system is known: the Galerkin-Kalman observer and the time-delay LSE reach the Kalman
    # filter's FIT, a static LSE from one upstream sensor cannot estimate the downstream field at all
    assert fit["galerkin"] > 95 and fit["lse_delay_s"] > 98 and fit["lse_s"] < 0
    assert table.loc["lse_s", "t_trans"] == 0.0
    assert table.loc["lse_delay_s", "n_parameters"] == 12 * 600
    assert table.loc["galerkin", "rho_A_w"] < 1
    study = pd.read_csv(run_dir / "galerkin_study.csv")
    assert list(study["study"]) == ["k", "k", "stride", "length"]
    q = pd.read_csv(run_dir / "q_study.csv").set_index("q")["fit_energy"]
    assert q[1] < 0 and q[600] > 95
    for fig in ("fig13_galerkin", "fig13_impulse_responses", "fig15_fields_t500", "fig_galerkin_study", "fig_q_study"):
        assert (run_dir / f"{fig}.png").stat().st_size > 1000, fig
    rows = read_recording(run_dir / "run.rrd")
    n_val = int(round((1100 - 100) / 0.5)) + 1
    for name in ("simulation", "observer", "galerkin", "lse_s", "lse_delay_s"):
        assert rows[f"compare/energy/{name}"] == n_val
    assert rows["compare/fields/simulation"] == rows["compare/fields/observer"] == 1  # Figure 15
    assert rows["compare/fields_other/simulation"] == rows["compare/fields_other/galerkin"] == 1
    assert {"compare/table", "compare/claims", "compare/q_study/s", "compare/q_study/observer"} <= set(rows)
    report = (run_dir / "report.md").read_text()
    assert "## §5: the identified observer against its rivals" in report and "lse_delay_s" in report
    results = pd.read_parquet(tmp_path / "runs" / "results.parquet")
    assert results.loc[0, "task"] == "compare" and results.loc[0, "solver"] == "ginzburg_landau"
    assert np.isclose(results.loc[0, "fit_energy_lse_delay_s"], fit["lse_delay_s"])
    assert json.loads((run_dir / "metrics.json").read_text())["primary"] == "observer"


def test_lse_sweep_figure(tmp_path):
    from dynobs.tracking.artefacts import write_lse_sweep_artefacts

    summary = pd.DataFrame({"compare.estimators.lse.layout": ["c", "c", "d", "d"],
                            "compare.estimators.lse.q": [1, 10, 1, 10], "fit_energy_mean": [50.0, 70.0, 20.0, 40.0]})
    write_lse_sweep_artefacts(tmp_path, summary)
    assert (tmp_path / "fig_lse_sweep.png").stat().st_size > 1000


def test_multi_sensor_observer_reproduces_a_two_input_system_under_the_default_ident():
    """The observer from two sensors (identification with several inputs) under the default
    ``ident.method=markov``: on noiseless data from a known 2-input system its observer (4.3)
    reproduces the outputs."""
    from types import SimpleNamespace

    import scipy.linalg as sla

    from dynobs.tasks.estimators import identify_multi_input
    from dynobs.ident import IdentConfig

    rng = np.random.default_rng(4)
    n, N = 4, 3000
    A = sla.block_diag(0.9 * np.array([[np.cos(0.4), -np.sin(0.4)], [np.sin(0.4), np.cos(0.4)]]),
                       [[0.7]], [[-0.5]])
    B, C = rng.standard_normal((n, 2)), rng.standard_normal((n, n))
    U = rng.standard_normal((2, N))
    x, Y = np.zeros(n), np.empty((n, N))
    for t in range(N):
        Y[:, t] = C @ x
        x = A @ x + B @ U[:, t]
    cfg = SimpleNamespace(ident=IdentConfig(ridge=0.0))
    assert cfg.ident.method == "markov"
    ob = identify_multi_input(cfg, SimpleNamespace(n_snap=N, order=n), U, Y)
    Y_e = np.zeros((n, N))
    for t in range(N - 1):
        Y_e[:, t + 1] = ob.A_s @ Y_e[:, t] + ob.L @ U[:, t]
    err = np.linalg.norm(Y_e[:, 200:] - Y[:, 200:]) / np.linalg.norm(Y[:, 200:])
    assert err < 1e-6, err


def test_comparison_recording_table_shows_each_observers_oracle_beside_its_mean_square_fit():
    from dynobs.tracking.recordings.compare import tables_markdown

    rows = [{"estimator": "observer", "fit_energy": 98.4, "fit_mse": 99.92, "fit_mse_oracle": 99.98,
             "fit_energy_oracle": 99.3},
            {"estimator": "lse_s", "fit_energy": -125.1, "fit_mse": -0.26, "fit_mse_oracle": None,
             "fit_energy_oracle": None}]
    md = tables_markdown(rows)
    block = md.split("#### mean-square FIT and each observer's oracle (%)")[1].split("####")[0]
    assert "| estimator | FIT_mse | oracle FIT_mse (a bound) | oracle E (a reference) |" in block
    assert "| observer | 99.92 | 99.98 | 99.3 |" in block and "| lse_s | -0.26 |  |  |" in block
