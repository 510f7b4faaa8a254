"""POD over chunked stores (dask, zarr, memmaps) and the randomised POD (§4.2)."""

import subprocess
import sys

import numpy as np
import pytest

from dynobs.pod import PRECISIONS, PODConfig, compute_pod, project
from dynobs.pod_chunked import compare_pod, compute_pod_chunked, project_chunked, randomized_pod
from dynobs.pod_run import run_pod

dask = pytest.importorskip("dask")
from dynobs.pod_dask import DaskRunner, open_runner, slurm_cluster  # noqa: E402

NX, NY, R = 47, 5, 6  # R wavenumbers: 2R modes of distinct energy; NX prime: no tie in |mode|


def wave_field(m=40, noise=0.0, seed=0):
    """Time-major (m, 2 NY NX) snapshots of R waves a cos(kx) cos(kt) + b sin(kx) sin(kt), two components.

    x periodic (uniform weights 2 pi / NX), y with non-uniform weights; t one period. The modes
    are the k-th Fourier functions (phase-shifted, so that no two entries tie for the largest
    magnitude, which fixes the signs) times the y profile and the spectrum is known:
    lambda = amp^2 pi S / 2 with S the weighted sum of the squared profile (both components).
    """
    x = 2 * np.pi * np.arange(NX) / NX
    y = np.linspace(0.0, 1.0, NY)
    wy = np.array([0.3, 1.1, 0.7, 2.0, 0.45])
    g = np.stack([1 + y, 0.5 - y**2])  # (component, y) profile
    t = 2 * np.pi * np.arange(m) / m
    amp_c = 0.8 ** np.arange(R)
    amp_s = 0.9 * amp_c
    ks = np.arange(1, R + 1)
    phase = 0.3 * ks[:, None] + 0.1
    space_c = np.cos(ks[:, None] * x + phase)  # (R, NX)
    space_s = np.sin(ks[:, None] * x + phase)
    f = (np.einsum("kt,kx->tx", amp_c[:, None] * np.cos(ks[:, None] * t), space_c)
         + np.einsum("kt,kx->tx", amp_s[:, None] * np.sin(ks[:, None] * t), space_s))  # (m, NX)
    X = np.einsum("cy,tx->tcyx", g, f).reshape(m, -1)
    if noise:
        X = X + noise * np.random.default_rng(seed).standard_normal(X.shape)
    w = np.broadcast_to(wy[None, :, None] * (2 * np.pi / NX), (2, NY, NX)).reshape(-1).copy()
    S = float(np.sum(wy * g**2))
    lam = np.sort(np.concatenate([amp_c, amp_s]) ** 2 * np.pi * S / 2)[::-1]
    return X, w, lam


@pytest.fixture
def memmap_field(tmp_path):
    X, w, lam = wave_field()
    np.save(tmp_path / "snapshots.npy", X.astype(np.float32))
    return np.load(tmp_path / "snapshots.npy", mmap_mode="r"), w, lam


def assert_same_pod(a, b, k, rtol=1e-10):
    np.testing.assert_allclose(a.eigenvalues[:k], b.eigenvalues[:k], rtol=rtol)
    np.testing.assert_allclose(a.modes[:, :k], b.modes[:, :k], atol=rtol * np.abs(b.modes).max())


def assert_identical_pod(a, b):
    np.testing.assert_array_equal(a.eigenvalues, b.eigenvalues)
    np.testing.assert_array_equal(a.modes, b.modes)


def test_analytic_spectrum_and_in_memory_agreement(memmap_field):
    mm, w, lam = memmap_field
    k = 2 * R
    ref = compute_pod(np.asarray(mm).T, w, k, block=37, chunk=11)  # the in-memory path, float64
    np.testing.assert_allclose(ref.eigenvalues[:k], lam, rtol=1e-6)  # float32 storage
    chunked = compute_pod_chunked(mm, w, k, block=37, chunk=11)  # blocks that do not divide n_space
    assert_identical_pod(chunked, ref)  # the same operations in the same order: the same bits
    Y = project_chunked(chunked, mm, block=7)  # Eq. (4.2a), by blocks of time
    np.testing.assert_array_equal(Y, project(ref, np.asarray(mm).T))
    other = compute_pod(np.asarray(mm).T, w, k)  # another blocking: the same to rounding
    assert_same_pod(other, ref, k)


def test_space_major_layout_rows_and_n_keep(memmap_field):
    mm, w, _ = memmap_field
    rows = slice(3, 40, 2)  # every other snapshot from the 4th (as pipeline.get_pod selects them)
    ref = compute_pod(np.asarray(mm[rows]).T, w, 4, n_keep=30, block=100)
    got = compute_pod_chunked(mm.T, w, 4, layout="space", rows=rows, block=100, n_keep=30)
    assert got.k == ref.k == 2 * R  # n_keep capped at the numerical rank
    assert_identical_pod(got, ref)


def test_dask_threads_zarr_and_dask_array_sources(tmp_path, memmap_field):
    zarr = pytest.importorskip("zarr")
    da = pytest.importorskip("dask.array")
    mm, w, _ = memmap_field
    ref = compute_pod(np.asarray(mm).T, w, 2 * R, block=96)
    z = zarr.create_array(str(tmp_path / "x.zarr"), shape=mm.shape, chunks=(16, 96), dtype="float32")
    z[:] = mm
    runner = DaskRunner("threads", 2)
    for src in (z, da.from_array(np.asarray(mm), chunks=(13, 100)), mm):
        got = compute_pod_chunked(src, w, 2 * R, block=96, runner=runner)
        assert_identical_pod(got, ref)
    np.testing.assert_array_equal(project_chunked(got, z, block=9, runner=runner), project(ref, np.asarray(mm).T))


def test_distributed_local_cluster_matches(memmap_field):
    pytest.importorskip("distributed")
    mm, w, _ = memmap_field
    p = PODConfig(n_snap_pod=40, k=2 * R, backend="dask", scheduler="distributed", block=200)
    p.validate()
    ref = compute_pod(np.asarray(mm).T, w, 2 * R, block=200)
    with open_runner(p) as runner:
        got = compute_pod_chunked(mm, w, 2 * R, block=200, runner=runner)
        Y = project_chunked(got, mm, block=11, runner=runner)
    assert_identical_pod(got, ref)
    np.testing.assert_array_equal(Y, project(ref, np.asarray(mm).T))


def test_randomized_exact_on_low_rank_and_power_iterations_help():
    X, w, lam = wave_field(m=60)
    k = 2 * R
    rng = np.random.default_rng
    exact = compute_pod_chunked(X, w, k)
    rnd = randomized_pod(X, w, k, rng=rng(1), oversampling=4, power_iterations=0, block=50)
    err = compare_pod(rnd, exact, k)  # rank 2R <= l: the range finder is exact
    assert err["eig_rel_err_max"] < 1e-10 and err["subspace_sin"] < 1e-7
    np.testing.assert_allclose(rnd.modes, exact.modes, atol=1e-8)  # same signs
    assert rnd.energy_fraction(k) == pytest.approx(1.0, abs=1e-10)
    # a white-noise tail: power iterations shrink the error of the leading modes
    Xn, _, _ = wave_field(m=60, noise=0.05)
    exact = compute_pod_chunked(Xn, w, 4)
    e = [compare_pod(randomized_pod(Xn, w, 4, rng=rng(2), oversampling=4, power_iterations=q), exact, 4)
         for q in (0, 2)]
    assert e[1]["eig_rel_err_max"] < 0.1 * e[0]["eig_rel_err_max"]
    assert e[1]["subspace_sin"] < e[0]["subspace_sin"]


def test_randomized_single_precision_range_finder_errs_only_to_second_order():
    X, w, _ = wave_field(m=60)  # rank 2R <= l: the range finder is exact but for rounding
    exact = compute_pod_chunked(X, w, 2 * R)
    err = {prec: compare_pod(randomized_pod(X, w, 2 * R, rng=np.random.default_rng(1), oversampling=4,
                                            power_iterations=0, precision=prec, block=50), exact, 2 * R)
           for prec in PRECISIONS}
    u = float(np.finfo(np.float32).eps)
    assert err["float64"]["eig_rel_err_max"] < 1e-13
    # a subspace found in single precision, its Ritz values in double: the error is of order u^2
    assert err["mixed"]["eig_rel_err_max"] < 1e-3 * u
    assert err["mixed"]["mode_err_max"] < 10 * u and err["float32"]["mode_err_max"] < 10 * u  # kept in float32
    assert err["float32"]["eig_rel_err_max"] < 10 * u  # all in single precision: of order u
    assert err["mixed"]["eig_rel_err_max"] < 1e-2 * err["float32"]["eig_rel_err_max"]


def test_randomized_is_seeded_and_runner_independent():
    X, w, _ = wave_field(m=50, noise=0.05)
    a = randomized_pod(X, w, 5, rng=np.random.default_rng(7), block=64)
    b = randomized_pod(X, w, 5, rng=np.random.default_rng(7), block=64, runner=DaskRunner("threads", 2))
    np.testing.assert_array_equal(a.eigenvalues, b.eigenvalues)
    c = randomized_pod(X, w, 5, rng=np.random.default_rng(8), block=64)
    assert not np.array_equal(a.eigenvalues, c.eigenvalues)


def test_run_pod_reports_memory_and_randomized_error(memmap_field):
    mm, w, _ = memmap_field
    p = PODConfig(n_snap_pod=20, k=4, backend="dask", method="randomized", block=128, power_iterations=1)
    p.validate()
    basis, (Y_learn, Y_test), m = run_pod(p, mm, slice(0, 40, 2), [mm[:10]], w, show_progress=False)
    assert basis.k == 4 and Y_learn.shape == (4, 40) and Y_test.shape == (4, 10)
    assert m["pod_peak_rss_mb"] >= m["pod_start_rss_mb"] > 0
    assert m["pod_rand_eig_rel_err_max"] < 1e-8  # rank 12 <= k + oversampling
    assert m["pod_rand_ritz_gap"] < 1e-8  # the Ritz values see the rank: past it, rounding


@pytest.mark.parametrize("change, key", [
    ({"backend": "gpu"}, "pod.backend"), ({"method": "svd"}, "pod.method"),
    ({"scheduler": "distributed"}, "pod.backend=dask"), ({"backend": "dask", "cluster": "tcp://h:8786"}, "pod.cluster"),
    ({"block": 0}, "pod.block"), ({"power_iterations": -1}, "pod.power_iterations"),
    ({"precision": "half"}, "pod.precision")])
def test_config_errors_name_the_key(change, key):
    with pytest.raises(ValueError, match=key.replace(".", r"\.")):
        PODConfig(**change).validate()


def test_slurm_cluster_is_composed_without_submitting():
    pytest.importorskip("dask_jobqueue")
    cluster = slurm_cluster(cores=8, memory="32GB", walltime="02:00:00", account="flowlab", queue="compute")
    try:
        script = cluster.job_script()
        assert "#SBATCH -A flowlab" in script and "#SBATCH -p compute" in script
        assert "#SBATCH -t 02:00:00" in script and "--nthreads 8" in script
        assert len(cluster.workers) == 0  # nothing submitted
    finally:
        cluster.close()


def test_importing_pod_loads_no_dask():
    code = "import sys, dynobs.pod, dynobs.pod_chunked, dynobs.pod_run; print(any(m.startswith('dask') for m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"


@pytest.mark.slow
def test_ginzburg_landau_run_is_the_same_through_the_dask_path(compose_cfg, tmp_path):
    from dynobs.run import execute

    fit = {}
    for backend, extra in (("memory", []), ("dask", []), ("rand", ["pod.method=randomized"])):
        overrides = ["solver=ginzburg_landau", f"pod.backend={'memory' if backend == 'memory' else 'dask'}",
                     *extra, f"data.cache_dir={tmp_path / backend / 'cache'}",  # each computes its own POD
                     f"tracking.results_table={tmp_path / backend / 'results'}", "progress=false"]
        m = execute(compose_cfg(overrides), tmp_path / backend / "run", overrides)
        fit[backend] = m["fit_energy"]
        assert m["pod_peak_rss_mb"] > 0
    assert fit["dask"] == fit["memory"]  # the same POD to the last bit, so the same run
    assert m["pod_rand_eig_rel_err_max"] < 1e-6 and m["pod_method"] == "randomized"


def test_zero_weights_leave_points_out_of_every_method():
    """Masked points (0 in every snapshot, weight 0): chunked and randomised POD give the exact modes, 0 there."""
    X, w, _ = wave_field(m=60)
    k = 2 * R
    X, w = X.copy(), w.copy()
    masked = np.zeros(w.size, dtype=bool)
    masked[5:17] = True
    w[masked] = 0.0
    if X.shape[1] == w.size:  # (n_time, n_space)
        X[:, masked] = 0.0
    else:
        X[masked] = 0.0
    exact = compute_pod_chunked(X, w, k)
    rnd = randomized_pod(X, w, k, rng=np.random.default_rng(1), oversampling=4, power_iterations=0, block=50)
    for pod in (exact, rnd):
        assert np.all(np.isfinite(pod.modes)) and np.all(pod.modes[masked] == 0)
    np.testing.assert_allclose(rnd.modes, exact.modes, atol=1e-8)
