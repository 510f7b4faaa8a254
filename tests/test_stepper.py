"""The two-sided block Thomas solve of the Crank--Nicolson stepper: exact, the same bits on one
thread or two (also in a fork), and the thread count kept out of the cache keys."""

from __future__ import annotations

import dataclasses
import multiprocessing as mp
import sys

import numpy as np
import pytest

from dynobs.solver.blasius.discretisation import blocks_to_sparse
from dynobs.solver.blasius.stepper import BlockTridiagLU, resolve_threads


def _two(blocks: np.ndarray, fork: bool = True) -> BlockTridiagLU:
    """A factor solved on two cores however small (in a fork, or in a thread)."""
    lu = BlockTridiagLU(blocks, threads=2)
    lu.parallel, lu.use_process = True, fork
    return lu


def _blocks(nx: int, b: int, seed: int) -> np.ndarray:
    """Random block rows (x-offsets -4..4), diagonally dominant."""
    rng = np.random.default_rng(seed)
    blocks = rng.standard_normal((nx, 9, b, b))
    blocks[:, 4] += 9 * 4 * b * np.eye(b)
    return blocks


@pytest.mark.parametrize("nx", [1, 3, 4, 5, 8, 9, 13, 30])
def test_the_two_sided_solve_is_exact_and_the_same_on_one_thread_or_two(nx):
    b = 3
    blocks = _blocks(nx, b, nx)
    A = blocks_to_sparse(blocks)
    rhs = np.random.default_rng(1).standard_normal((nx * b, 2))
    one, two = BlockTridiagLU(blocks, threads=1), _two(blocks)
    for name in ("Lt", "Dt", "Lb", "Db", "Lm", "Um", "Dm"):  # the factorisation too
        np.testing.assert_array_equal(getattr(one, name), getattr(two, name))
    x1, x2 = one.solve(rhs), two.solve(rhs)
    np.testing.assert_array_equal(x1, x2)
    np.testing.assert_allclose(A @ x1, rhs, atol=1e-12 * np.abs(rhs).max())
    np.testing.assert_array_equal(two.solve(rhs[:, 0]), x1[:, 0])  # a column alone: the same bits


def _solve_in_child(lu, rhs, queue):  # pragma: no cover - runs in the fork
    queue.put(lu.solve(rhs))


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="fork")
def test_a_forked_process_solves_on_two_threads_of_its_own():
    blocks = _blocks(30, 3, 7)
    lu = _two(blocks)
    rhs = np.random.default_rng(2).standard_normal(90)
    here = lu.solve(rhs)  # the parent's worker thread exists now; a fork has none
    ctx = mp.get_context("fork")
    queue = ctx.Queue()
    child = ctx.Process(target=_solve_in_child, args=(lu, rhs, queue))
    child.start()
    got = queue.get(timeout=60)
    child.join(timeout=60)
    assert child.exitcode == 0
    np.testing.assert_array_equal(got, here)


def test_threads_are_resolved_from_the_config_then_the_environment(monkeypatch):
    monkeypatch.setenv("DYNOBS_THREADS", "1")
    assert resolve_threads(0) == 1
    assert resolve_threads(2) == 2  # the config wins
    monkeypatch.setenv("DYNOBS_THREADS", "many")
    with pytest.raises(ValueError, match="DYNOBS_THREADS"):
        resolve_threads(0)
    monkeypatch.delenv("DYNOBS_THREADS")
    assert resolve_threads(0) in (1, 2)
    with pytest.raises(ValueError, match="threads"):
        BlockTridiagLU(_blocks(4, 2, 0), threads=3)
    assert not BlockTridiagLU(_blocks(4, 2, 0), threads=2).parallel  # a small factor stays on one core


def test_validate_names_solver_threads():
    from dynobs.solver import blasius as bl

    with pytest.raises(ValueError, match="solver.threads"):
        bl.validate(bl.Config(threads=4))


def test_dataset_keys_hold_the_data_version_and_not_the_threads():
    from dynobs.config import RunConfig
    from dynobs.solver import blasius as bl
    from dynobs.solver import ginzburg_landau as gl
    from dynobs.stages import solver_key

    keys = [solver_key(RunConfig(solver=bl.Config(threads=t, checkpoint_seconds=c)), 1, 100)
            for t, c in ((0, 60.0), (1, 60.0), (2, 5.0))]
    assert keys[0] == keys[1] == keys[2]
    assert keys[0]["data_version"] == bl.data_version == 2
    assert "threads" not in keys[0]["solver"] and "checkpoint_seconds" not in keys[0]["solver"]
    assert bl.Config().dt == keys[0]["solver"]["dt"]
    # a source without a data version keeps the keys it had
    g = RunConfig(solver=gl.Config())
    solver = {k: v for k, v in dataclasses.asdict(g.solver).items() if k not in ("sensor_noise", "sensor_noise_seed")}
    assert solver_key(g, 1, 100) == {"solver": {**solver, "G": 0.0}, "seed": 1, "n_time": 100}


def test_a_sweep_job_solves_on_one_thread(monkeypatch, tmp_path):
    from dynobs.sweep_jobs import run_job_process

    monkeypatch.delenv("DYNOBS_THREADS", raising=False)
    check = "import os, sys; sys.exit(0 if os.environ.get('DYNOBS_THREADS') == '1' else 3)"
    assert run_job_process([sys.executable, "-c", check], cwd=tmp_path, num=0, n_planned=1) == 0  # a new interpreter
    if sys.platform.startswith("linux"):  # a fork of the launcher's worker
        def job() -> None:
            import os
            sys.exit(0 if os.environ.get("DYNOBS_THREADS") == "1" else 3)

        assert run_job_process([sys.executable, "-m", "dynobs.run"], cwd=tmp_path, num=0, n_planned=1,
                               run_composed=job) == 0
    monkeypatch.setenv("DYNOBS_THREADS", "2")  # unless told otherwise
    assert run_job_process([sys.executable, "-c", check], cwd=tmp_path, num=0, n_planned=1) == 3


@pytest.mark.parametrize("nx", [1, 5, 9, 30])
def test_the_bottom_half_in_a_thread_or_a_fork_gives_the_same_bits(nx):
    blocks = _blocks(nx, 3, 11 + nx)
    rhs = np.random.default_rng(3).standard_normal((nx * 3, 3))
    ref = BlockTridiagLU(blocks, threads=1).solve(rhs)
    thread, fork = _two(blocks, fork=False), _two(blocks)
    np.testing.assert_array_equal(thread.solve(rhs), ref)
    for _ in range(2):  # the fork is reused
        np.testing.assert_array_equal(fork.solve(rhs), ref)
    np.testing.assert_array_equal(fork.solve(np.tile(rhs, 2)), np.tile(ref, 2))  # more columns than it holds
    assert fork._partner is None or fork._partner.proc.is_alive() == sys.platform.startswith("linux")
    fork.close()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="fork")
def test_a_dead_fork_is_an_error_naming_the_way_out():
    lu = _two(_blocks(30, 3, 5))
    rhs = np.ones(90)
    lu.solve(rhs)
    lu._partner.proc.kill()
    lu._partner.proc.join()
    with pytest.raises(RuntimeError, match="solver.threads=1"):
        lu.solve(rhs)


def test_dynobs_asks_for_one_blas_thread_unless_told_otherwise():
    """Imported first (as ``python -m dynobs.run`` is), dynobs sets one BLAS thread per process as the
    default: a second BLAS thread in the matrix products of each step competes with the solve's fork."""
    import os
    import subprocess

    code = "import dynobs, os; print(os.environ['OPENBLAS_NUM_THREADS'], os.environ['OMP_NUM_THREADS'])"
    env = {k: v for k, v in os.environ.items() if k not in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS")}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["1", "1"]
    out = subprocess.run([sys.executable, "-c", code], env={**env, "OPENBLAS_NUM_THREADS": "2"},
                         capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["2", "1"]
