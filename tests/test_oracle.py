"""Oracle test: where the truth is known, the identified observer is as good as the
steady-state Kalman filter of the true discretised system driven by the same s."""

from omegaconf import OmegaConf

from dynobs import pipeline as P
from dynobs.config import make_plan
from dynobs.kalman import kalman_predictor, run_kalman_predictor
from dynobs.pod import project
from dynobs.solver import ginzburg_landau as gl
from dynobs.validation import energy, fit_percent


def test_identified_observer_matches_the_kalman_filter(compose_cfg, tmp_path):
    cfg = OmegaConf.to_object(compose_cfg(["solver=ginzburg_landau", f"data.cache_dir={tmp_path}"]))
    plan = make_plan(cfg)
    res = P.run_observer_task(cfg, plan)
    # the best any observer can do: Kalman predictor of the true sampled system
    sysd = gl.true_system(cfg.solver)
    Lk = kalman_predictor(sysd.A, sysd.B_w, sysd.C_s, sysd.W, sysd.G)
    n0 = plan.val_i0
    Xe = run_kalman_predictor(sysd.A, sysd.C_s, Lk, res.test.s[None, n0:])
    Yk = project(res.pod.pod, sysd.M_snap @ Xe)
    a, b = plan.window
    E = energy(res.pod.Y_test)[n0:]
    fit_kalman = fit_percent(E[a - n0 : b - n0], energy(Yk)[a - n0 : b - n0])
    fit_ident = res.metrics["fit_energy"]
    print(f"FIT_E identified {fit_ident:.2f}, Kalman {fit_kalman:.2f}")
    assert fit_kalman > 95.0
    assert fit_ident >= 90.0
    assert fit_ident >= fit_kalman - 1.5, (fit_ident, fit_kalman)
