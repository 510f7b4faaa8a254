"""Identification benchmark at the paper's size: dynobs against SIPPY and nfoursid.

1 input (the sensor s), 90 POD outputs, model order 90, N_snap = 2000 learning
samples; validation on a separate testing record with the observer (4.3) started
from Y_e = 0, FIT of the energy E = sum_i y_i^2 (Eq. 4.9 of [1]) after the
transient. Every method runs in its own single-threaded subprocess; its wall time
is that of the identification call(s) and of the conversion to the observer form
A_s = C A C^-1, L = C B (data loading and validation excluded).

The data: a convective noise amplifier with 90 meaningful POD modes
--------------------------------------------------------------------
dynobs' Ginzburg–Landau solver cannot provide it: its diffusion (Re gamma = 1 is
fixed) filters the field so strongly that the POD spectrum falls by ~10^3 every
6 modes whatever the domain and window (measured with mu2 = -0.002, mu0 = 0.34,
half_length = 100, x_s = -15, x_w = -19; n_points = 300 with window [-17, 35] and
500 with [-17, 60]: lambda_31/lambda_1 ~ 1e-12 in both, the round-off floor ~1e-16
reached by mode ~43), so only ~40 modes exist, whatever the window. This
benchmark therefore uses a discrete-time convective amplifier with a known
state-space form, x(n+1) = A x(n) + B_w w(n), s(n) = C_s x(n) + g(n):

* a line of ``n_cells`` cells (unit spacing, unit weights), advected one cell per
  sample with a weak symmetric smoothing ``eps`` (diffusion), so that the
  transport is exactly convective: A is lower triangular (all its eigenvalues are
  ~eps/2, the flow is globally very stable), and an impulse at the sensor reaches
  cell j after j - x_s samples;
* local growth exp(sigma(x)) per sample, sigma = sigma_max (1 - ((x - x_c)/h)^2)
  between "branch I" ``x_I`` and "branch II" ``x_II``, clipped at -2 sigma_max
  downstream: perturbations grow by ~e^4 in amplitude, then decay, like a
  Tollmien–Schlichting wave packet;
* white noise w_1 through a Gaussian upstream of the sensor (the free-stream
  disturbances, unknown to the observer) and a weaker source w_2 inside the
  window that the sensor never sees, plus white sensor noise g: they make the
  best possible estimate imperfect (Kalman FIT_E ~ 91%, as in the issue);
* the sensor s is a Gaussian average at branch I; the snapshots are the cells of
  the window [30, 430], so the sensor-to-downstream delay is 405 samples (the
  paper: ~400 samples from x = 200 to 950). The sensor lies outside that window,
  so the sensor noise model (:mod:`dynobs.ident.noise`) does not apply and the
  default fits s as measured; ``--sensor-in-window G`` starts the window at
  x = 20, where the snapshots resolve the sensor, with G / var(s) = G.

Its POD spectrum behaves like the paper's Fig. 5(a): three decades in the first 30
modes, lambda_90/lambda_1 ~ 2e-6, still 10^7 above round-off; the first 10 modes
carry ~84% of the energy (the paper: 95%).

The reference is the steady-state Kalman predictor of the true system driven by
the same noisy s from x_e = 0 (Eq. 3.3), projected on the POD modes: the best
FIT_E any causal observer can reach.

Methods: dynobs' default (``ident.method=markov``: Markov parameters of the causal
Wiener filter with the past horizon by Hannan-Quinn, stable realization, A~_w kept stable; its
time includes the horizon selection, C~ of Eq. (4.6) and the correction of A~_w),
the same with the horizon by FPE (the former default) and by BIC, with the priors of
``ident.regularization`` (ridge and horizon by marginal likelihood; TC kernel), and
without the A~_w correction, dynobs' subspace method (PI-MOESP with the
delay-based horizon and pole reflection: dynobs' default before; and without
reflection), nfoursid and SIPPY.

Run: ``python benchmarks/bench_ident.py`` (about 2 minutes, 3 seeds, SIPPY ~30 s
per seed; ``--seeds 1`` for one realisation; ``--quick`` for a small smoke-test
case, order 30, in ~15 s; ``--profile`` adds a step-by-step profile of
``dynobs.ident.identify_markov``).

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

for _k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_k, "1")  # before numpy is imported

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _common as cm  # noqa: E402

SCRIPT = Path(__file__).resolve()


@dataclass(frozen=True)
class Amplifier:
    """The discrete-time convective amplifier (see the module docstring); lengths in cells."""

    n_cells: int = 440
    eps: float = 0.1  #: smoothing (diffusion) per sample
    x_I: float = 25.0  #: branch I: growth starts
    x_II: float = 325.0  #: branch II: growth ends
    sigma_max: float = 0.02  #: peak growth rate per sample
    x_w: float = 10.0  #: upstream noise source w_1
    sigma_w: float = 2.0
    x_w2: float = 150.0  #: source w_2 inside the window, unseen by the sensor
    sigma_w2: float = 3.0
    var_w2: float = 0.02  #: its variance (w_1 has variance 1)
    x_s: float = 25.0  #: sensor s, at branch I
    sigma_s: float = 1.5
    g_rel: float = 1e-3  #: sensor-noise variance relative to var(s)
    window: tuple[float, float] = (30.0, 430.0)  #: snapshot window


@dataclass(frozen=True)
class Case:
    amp: Amplifier = Amplifier()
    order: int = 90  #: model order = number of POD modes
    n_snap: int = 2000  #: learning samples
    n_pod: int = 1500  #: snapshots of the POD basis (the first of the learning section)
    n_test: int = 3000  #: testing record
    n_skip: int = 600  #: samples skipped before the FIT window (transient, ~1.5 x delay)
    n_spin: int = 1000  #: spin-up before both records (statistically steady)
    seed: int = 0
    sippy_f: int = 90  #: SIPPY's single horizon SS_f; it caps the order at f
    nfoursid_rows: int = 10  #: nfoursid's num_block_rows, as in its end-to-end test


FULL = Case()
QUICK = Case(
    amp=Amplifier(n_cells=170, x_II=125.0, sigma_max=0.04, x_w2=70.0, window=(30.0, 160.0)),
    order=30,
    n_snap=1000,
    n_pod=800,
    n_test=1200,
    n_skip=250,
    sippy_f=30,
)


# --------------------------------------------------------------------------- data
def build_system(amp: Amplifier):
    """A (n, n), B_w (n, 2), C_s (1, n), window indices, quadrature weights."""
    n = amp.n_cells
    x = np.arange(n, dtype=float)
    xc, h = 0.5 * (amp.x_I + amp.x_II), 0.5 * (amp.x_II - amp.x_I)
    sigma = np.maximum(amp.sigma_max * (1.0 - ((x - xc) / h) ** 2), -2.0 * amp.sigma_max)
    e = amp.eps
    shift = (1 - e) * np.eye(n, k=-1) + 0.5 * e * (np.eye(n, k=-2) + np.eye(n))  # one cell per sample
    A = np.exp(sigma)[:, None] * shift

    def gauss(x0: float, s: float) -> np.ndarray:
        return np.exp(-(((x - x0) / s) ** 2))

    B_w = np.stack([gauss(amp.x_w, amp.sigma_w), np.sqrt(amp.var_w2) * gauss(amp.x_w2, amp.sigma_w2)], axis=1)
    C_s = gauss(amp.x_s, amp.sigma_s)[None, :]
    win = np.flatnonzero((x >= amp.window[0]) & (x <= amp.window[1]))
    return A, B_w, C_s, win, np.ones(win.size)


def make_data(case: Case, path: Path) -> dict:
    """Simulate learning and testing records, POD, the Kalman reference; save to ``path``."""
    from dynobs import kalman
    from dynobs.pod import compute_pod, project

    A, B_w, C_s, win, weights = build_system(case.amp)
    n = A.shape[0]
    rng = np.random.default_rng(case.seed)

    def simulate(n_time: int) -> tuple[np.ndarray, np.ndarray]:
        w = rng.standard_normal((B_w.shape[1], case.n_spin + n_time))
        forcing = B_w @ w
        X = np.empty((n, n_time))
        x = np.zeros(n)
        for k in range(case.n_spin + n_time):
            if k >= case.n_spin:
                X[:, k - case.n_spin] = x
            x = A @ x + forcing[:, k]
        return X, C_s @ X

    X_learn, s_learn = simulate(case.n_snap)
    X_test, s_test = simulate(case.n_test)
    G = case.amp.g_rel * float(s_learn.var())
    s_learn = s_learn + np.sqrt(G) * rng.standard_normal(s_learn.shape)
    s_test = s_test + np.sqrt(G) * rng.standard_normal(s_test.shape)
    pod = compute_pod(X_learn[win, : case.n_pod], weights, case.order)
    Y_learn, Y_test = project(pod, X_learn[win]), project(pod, X_test[win])
    t = time.perf_counter()
    L_k = kalman.kalman_predictor(A, B_w, C_s, 1.0, G)
    X_k = kalman.run_kalman_predictor(A, C_s, L_k, s_test)
    t_kalman = time.perf_counter() - t
    Y_kalman = project(pod, X_k[win])
    d = dict(
        u=s_learn,
        y=Y_learn,
        s_test=s_test,
        Y_test=Y_test,
        Y_kalman=Y_kalman,
        eigenvalues=pod.eigenvalues,
        t_kalman=t_kalman,
        rho_kalman=float(np.max(np.abs(np.linalg.eigvals(A - L_k @ C_s)))),
        delay_true=float(case.amp.window[1] - case.amp.x_s),
        n_skip=case.n_skip,
    )
    np.savez(path, **d)
    return d


def fit_energy(Y_true: np.ndarray, Y_est: np.ndarray, n_skip: int) -> float:
    from dynobs.validation import fit_percent

    E, E_est = (Y_true**2).sum(axis=0), (Y_est**2).sum(axis=0)
    with np.errstate(all="ignore"):
        return fit_percent(E[n_skip:], E_est[n_skip:])  # Eq. (4.9)


# --------------------------------------------------------------------------- methods
def observer_form(A: np.ndarray, B: np.ndarray, C: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A_s = C A C^-1, L = C B (§4.3 of [1]), the same conversion for every method."""
    A_s = np.linalg.solve(C.T, (C @ A).T).T
    return A_s, C @ B


def run_dynobs(u, y, order, opts):
    """dynobs.ident.identify with ``IdentConfig(**opts)``; C~ (4.6) is part of the call (the
    default method uses it to keep A~_w stable); ``"flow": False`` leaves A~_w alone."""
    from dynobs import ident
    from dynobs.observer import c_least_squares, observer_from_model

    opts = dict(opts)
    flow = opts.pop("flow", True)
    cfg = ident.IdentConfig(**opts)
    C_w = c_least_squares(u[0], y) if flow else None  # Eq. (4.6)
    # the sensor's reconstruction by (4.6), as the pipeline hands it over for the sensor noise model
    model = ident.identify(u, y, order, cfg, C_w, c_least_squares(u[0], y))
    A_s, L = observer_from_model(model)
    return A_s, L, {"p": int(model.past_horizon), "f": int(model.future_horizon), "criterion": model.horizon_criterion}


def run_sippy(u, y, order, opts):
    try:
        from sippy_unipi import system_identification
    except ImportError:  # older releases
        from sippy import system_identification
    sys_id = system_identification(
        y, u, "N4SID", SS_fixed_order=order, SS_f=int(opts["f"]), SS_D_required=False, SS_A_stability=False
    )
    A_s, L = observer_form(np.asarray(sys_id.A), np.asarray(sys_id.B), np.asarray(sys_id.C))
    return A_s, L, {"f=p": int(opts["f"]), "order_returned": int(sys_id.A.shape[0])}


def run_nfoursid(u, y, order, opts):
    import pandas as pd
    from nfoursid.nfoursid import NFourSID

    cols_y = [f"y{i}" for i in range(y.shape[0])]
    df = pd.DataFrame(np.vstack([u, y]).T, columns=["s", *cols_y])
    nf = NFourSID(df, output_columns=cols_y, input_columns=["s"], num_block_rows=int(opts["rows"]))
    nf.subspace_identification()
    ss, _ = nf.system_identification(rank=order)
    # y = C x + D u: D (estimated, cannot be switched off) is dropped, as the observer (4.3) has none
    A_s, L = observer_form(ss.a, ss.b, ss.c)
    return A_s, L, {"rows": int(opts["rows"]), "|D|/|CB|": float(np.linalg.norm(ss.d) / np.linalg.norm(ss.c @ ss.b))}


METHODS = {"dynobs": run_dynobs, "sippy": run_sippy, "nfoursid": run_nfoursid}
REPEAT = {"dynobs": 5, "nfoursid": 3, "sippy": 1}  #: timed runs on seed 0 (best is reported)


def worker(name: str, data: list[str], opts: dict, result: str) -> None:
    """One method, in its own process, on every dataset (seeds) in ``data``.

    On the first dataset: best wall and CPU time of ``REPEAT[name]`` runs and the peak
    memory of the first run; on every dataset: validation FIT_E, rho(A_s) and rho(A~_w) with
    C~ by Eq. (4.6).
    """
    import scipy.linalg  # noqa: F401  (imports outside the timed region)

    from dynobs.observer import run_observer

    if name == "nfoursid":
        import nfoursid.nfoursid  # noqa: F401
        import pandas  # noqa: F401
    if name == "sippy":
        import sippy_unipi  # noqa: F401
    from dynobs.observer import c_least_squares

    out: dict = {"method": name, "opts": opts, "fits": [], "rhos": [], "rhos_w": [], "errors": []}
    for i, path in enumerate(data):
        z = np.load(path)
        u, y = np.array(z["u"]), np.array(z["y"])
        order = y.shape[0]
        times, cpu = [], []
        try:
            for rep in range(REPEAT[name] if i == 0 else 1):
                if i == 0 and rep == 0:
                    base = cm.reset_peak()
                t, c = time.perf_counter(), time.process_time()
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    A_s, L, info = METHODS[name](u, y, order, opts)
                times.append(time.perf_counter() - t)
                cpu.append(time.process_time() - c)
                if i == 0 and rep == 0:
                    out["delta_peak_mb"] = cm.peak_mb() - base
            if i == 0:
                out.update(time_s=min(times), cpu_s=min(cpu), time_median_s=float(np.median(times)), info=info)
            with np.errstate(all="ignore"):
                Ye = run_observer(A_s, L, z["s_test"])
            out["fits"].append(fit_energy(z["Y_test"], Ye, int(z["n_skip"])))
            out["rhos"].append(float(np.max(np.abs(np.linalg.eigvals(A_s)))))
            out["rhos_w"].append(float(np.max(np.abs(np.linalg.eigvals(A_s + L @ c_least_squares(u[0], y))))))
            out["errors"].append(None)
        except Exception as exc:  # a failing method gets its error in the table
            out["fits"].append(None)
            out["rhos"].append(None)
            out["rhos_w"].append(None)
            out["errors"].append(f"{type(exc).__name__}: {exc}"[:160])
            if i == 0:
                out.setdefault("time_s", time.perf_counter() - t)
                out.setdefault("delta_peak_mb", cm.peak_mb() - base)
        cm.write_result(result, out)  # partial results survive a later crash or timeout


# --------------------------------------------------------------------------- profile
def profile(data: str, result: str) -> None:
    """Time the steps of dynobs.ident.identify_markov (the same calls, in order), best of 5."""
    import math

    from dynobs import ident
    from dynobs.ident import markov as mk
    from dynobs.ident import realize as rz
    from dynobs.observer import c_least_squares, observer_from_model

    z = np.load(data)
    u, y = np.array(z["u"]), np.array(z["y"])
    n, N = y.shape[0], u.shape[1]
    cfg = ident.IdentConfig()
    out: dict = {}

    def timed(key, fn, reps=5):
        best = np.inf
        for _ in range(reps):
            t = time.process_time()
            r = fn()
            best = min(best, time.process_time() - t)
        out[key] = best
        return r

    P_max = N // 3
    C_w = timed("0 C~ by least squares (4.6)", lambda: c_least_squares(u[0], y))
    P, _ = timed(f"1 {cfg.horizon_criterion.upper()} horizon over [{2 * n}, {P_max}] (nested fits)",
                 lambda: mk.fpe_horizon(u, y, min(2 * n, P_max), P_max, cfg.ridge, cfg.horizon_criterion))
    out["1 -> past horizon P"] = P
    fit = timed(f"2 Markov parameters, P = {P}", lambda: mk.markov_parameters(u, y, P, cfg.ridge))
    real = timed("3 stable realization", lambda: rz.stable_realization(fit.H, n, fit.chol))
    C, _ = timed("4 C conditioning floor", lambda: rz.condition_output(real.C, y.std(axis=1)))
    timed("5 A~_w correction", lambda: ident.stabilize_flow(real.A, real.B, C, C_w, math.exp(-1.0 / N)))
    m = timed("total identify (1-5)", lambda: ident.identify(u, y, n, cfg, C_w))
    timed("observer form C A C^-1, C B", lambda: observer_from_model(m))
    cm.write_result(result, out)


# --------------------------------------------------------------------------- driver
def fmt_fit(v) -> str:
    if v is None or not np.isfinite(v):
        return "diverged"
    return f"{v:.1f}" if abs(v) < 1e4 else f"{v:.0e}"


def summary(fits: list, rhos: list) -> dict:
    ok = [f for f, r in zip(fits, rhos) if f is not None and r is not None and np.isfinite(f)]
    n_unst = sum(1 for r in rhos if r is not None and r >= 1.0)
    n_fail = sum(1 for f in fits if f is None)
    if not ok:
        return {"fit_mean": None, "fit_range": "-", "n_unstable": n_unst, "n_failed": n_fail}
    return {
        "fit_mean": float(np.mean(ok)) if len(ok) == len(fits) else None,
        "fit_range": f"{fmt_fit(min(ok))} .. {fmt_fit(max(ok))}",
        "fit_median": float(np.median(ok)),
        "n_unstable": n_unst,
        "n_failed": n_fail,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="small case (order 30) in seconds")
    ap.add_argument("--seeds", type=int, default=3, help="independent realisations for the FIT statistics")
    ap.add_argument("--profile", action="store_true", help="also profile the steps of dynobs.ident.identify_markov")
    ap.add_argument("--skip", default="", help="comma-separated methods to skip (dynobs,sippy,nfoursid)")
    ap.add_argument("--sensor-in-window", type=float, metavar="G", default=None,
                    help="the snapshot window from x = 20, which holds the sensor (x = 25), and sensor noise "
                         "G / var(s) = G: where the default's sensor noise model applies")
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    ap.add_argument("--data", nargs="*", help=argparse.SUPPRESS)
    ap.add_argument("--opts", default="{}", help=argparse.SUPPRESS)
    ap.add_argument("--result", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.worker == "profile":
        return profile(a.data[0], a.result)
    if a.worker:
        return worker(a.worker, a.data, json.loads(a.opts), a.result)

    t_start = time.perf_counter()
    load0 = os.getloadavg()
    base = QUICK if a.quick else FULL
    tag = "quick" if a.quick else "full"
    if a.sensor_in_window is not None:
        base = dataclasses.replace(base, amp=dataclasses.replace(base.amp, window=(20.0, base.amp.window[1]),
                                                                 g_rel=a.sensor_in_window))
        tag += f"_inwindow_{a.sensor_in_window:g}"
    skip = {s for s in a.skip.split(",") if s}
    cm.OUT.mkdir(parents=True, exist_ok=True)
    paths, fits_k, rho_k, t_k = [], [], [], None
    for seed in range(a.seeds):
        case = dataclasses.replace(base, seed=seed)
        path = cm.OUT / f"ident_{tag}_seed{seed}.npz"
        t = time.perf_counter()
        d = make_data(case, path)
        paths.append(str(path))
        fits_k.append(fit_energy(d["Y_test"], d["Y_kalman"], case.n_skip))
        rho_k.append(float(d["rho_kalman"]))
        if seed == 0:
            d0, t_data, t_k = d, time.perf_counter() - t, float(d["t_kalman"])
    lam = d0["eigenvalues"] / d0["eigenvalues"][0]
    k, delay = base.order, int(d0["delay_true"])
    print(f"data: {base.amp.n_cells}-cell convective amplifier (bench_ident.py docstring), window {base.amp.window}, "
          f"sensor at x={base.amp.x_s:g}; {k} POD outputs, N_snap={base.n_snap}, testing record {base.n_test} "
          f"samples, FIT_E over [{base.n_skip}, {base.n_test}); sensor-to-window-end delay {delay} samples; "
          f"{a.seeds} seeds, {t_data:.1f} s per seed")
    ii = sorted({10, 30, k, min(k + 30, lam.size)})
    print("POD (seed 0): lambda_i/lambda_1 = " + ", ".join(f"{lam[i - 1]:.1e} (i={i})" for i in ii) + "; "
          f"energy in 10 modes {lam[:10].sum() / lam.sum():.3f}, in {k} modes {lam[:k].sum() / lam.sum():.6f}")

    runs = []
    if "dynobs" not in skip:
        runs += [
            ("dynobs", {}, "defaults: markov, P by HQ (CV if s noise is modelled), stable A, A~_w"),
            ("dynobs", {"horizon_criterion": "fpe"}, "markov, P by FPE (before)"),
            ("dynobs", {"horizon_criterion": "bic"}, "markov, P by BIC"),
            ("dynobs", {"regularization": "ml"}, "markov, P and ridge by marginal likelihood"),
            ("dynobs", {"regularization": "tc"}, "markov, TC kernel by marginal likelihood"),
            ("dynobs", {"flow": False}, "markov, A~_w left alone"),
            ("dynobs", {"noise_model": "none"}, "markov, s as measured (no sensor noise model)"),
            ("dynobs", {"method": "subspace", "stabilize": "reflect"}, "subspace PI-MOESP p=delay f=5, reflect (before)"),
            ("dynobs", {"method": "subspace"}, "subspace PI-MOESP p=delay f=5, no reflection"),
        ]
    if "nfoursid" not in skip:
        runs.append(("nfoursid", {"rows": base.nfoursid_rows}, f"PO-MOESP num_block_rows={base.nfoursid_rows}"))
    if "sippy" not in skip:
        runs.append(("sippy", {"f": base.sippy_f}, f"N4SID SS_f={base.sippy_f} SS_fixed_order={k}"))

    rows = [dict(method="Kalman (true)", settings="steady-state predictor (3.3)", time_s=t_k, fit0=fmt_fit(fits_k[0]),
                 rho=rho_k[0], **summary(fits_k, rho_k), status="reference (best possible)")]
    results = []
    for name, opts, label in runs:
        print(f"  running {name:8s} {label} on {a.seeds} seed(s) ...", flush=True)
        r = cm.run_worker(SCRIPT, [name, "--data", *paths, "--opts", json.dumps(opts)], timeout=900)
        results.append((name, opts, r))
        info = r.get("info", {})
        if name == "dynobs" and "p" in info:
            label += f" [p={info['p']}]"
        fits, rhos = r.get("fits", []), r.get("rhos", [])
        errs = [e for e in r.get("errors", []) if e]
        status = r["status"]
        if errs:
            status = f"failed on {len(errs)} seed(s): {errs[0]}"
        elif r.get("error"):
            status = f"{status}: {r['error']}"
        elif rhos and any(x is not None and x >= 1 for x in rhos):
            status = "unstable A_s"
        rhos_w = [x for x in r.get("rhos_w", []) if x is not None]
        rows.append(dict(
            method=name, settings=label, time_s=r.get("time_s"), cpu_s=r.get("cpu_s"), rss=r.get("peak_rss_mb"),
            rho_w_max=max(rhos_w) if rhos_w else None,
            dpeak=r.get("delta_peak_mb"), fit0=fmt_fit(fits[0]) if fits and fits[0] is not None else "-",
            rho=rhos[0] if rhos else None, **summary(fits, rhos) if fits else {}, status=status,
        ))
    ref = next((r for n, o, r in results if n == "dynobs" and o == {}), None)
    for row in rows:
        if ref and ref.get("time_s") and row.get("time_s") and row["method"] != "Kalman (true)":
            row["ratio"] = row["time_s"] / ref["time_s"]
    print()
    print(cm.table(rows, [
        ("method", "method", ""), ("settings", "settings", ""), ("time_s", "time[s]", ".3f"),
        ("cpu_s", "cpu[s]", ".3f"), ("ratio", "t/t_ref", ".2f"), ("rss", "RSS[MB]", ".0f"),
        ("dpeak", "+peak[MB]", ".0f"), ("rho", "rho(A_s)", ".4f"), ("rho_w_max", "max rho(A_w)", ".4f"),
        ("fit0", "FIT_E s0", ""), ("fit_mean", "FIT_E mean", ".1f"),
        ("fit_range", "FIT_E min..max", ""), ("n_unstable", "#unst", "d"), ("status", "status (seed 0)", ""),
    ]))
    print(f"""
time[s], cpu[s]: wall and CPU time, best of {REPEAT['dynobs']} (dynobs), {REPEAT['nfoursid']} (nfoursid), {REPEAT['sippy']} (SIPPY)
  single-threaded runs on seed 0 of the identification + conversion A_s = C A C^-1, L = C B (dynobs: with the
  horizon selection and C~); Kalman: DARE + filtering of the testing record (for scale). t/t_ref: against dynobs defaults.
max rho(A_w): largest over the seeds of rho(A_s + L C~), C~ by Eq. (4.6) on the learning record.
RSS[MB]: ru_maxrss of the worker process (os.wait4 on that child: interpreter + imports + data + method).
+peak[MB]: peak RSS during the first timed call (VmHWM reset via /proc/self/clear_refs) minus the RSS before it.
FIT_E s0: validation FIT of E (Eq. 4.9) on seed 0; mean and min..max over {a.seeds} seeds ("-" mean if any
  seed diverged or failed); #unst: seeds with rho(A_s) >= 1. rho(A_s): spectral radius on seed 0.""")
    for line in cm.machine_lines():
        print(line)
    print(f"load    : load average {load0[0]:.2f} at start, {os.getloadavg()[0]:.2f} at end "
          f"(the 2 cores are shared: times are upper bounds); total {time.perf_counter() - t_start:.0f} s")
    if a.profile:
        print("\nprofile of dynobs.ident.identify_markov on seed 0 (CPU time, best of 5, single-threaded worker):")
        r = cm.run_worker(SCRIPT, ["profile", "--data", paths[0]], timeout=600)
        for key, v in r.items():
            if key in ("log_tail", "status", "wall_process_s", "peak_rss_mb"):
                continue
            if isinstance(v, float):
                v = f"{v:.1e}" if "diff" in key else f"{v * 1e3:.1f} ms"
            print(f"  {key:52s} {v}")
    (cm.OUT / f"ident_{tag}.json").write_text(
        json.dumps({"case": dataclasses.asdict(base), "rows": rows, "machine": cm.machine()}, default=str, indent=1)
    )


if __name__ == "__main__":
    main()
