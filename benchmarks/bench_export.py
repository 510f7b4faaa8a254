"""Speed of a saved observer (4.3) run sample by sample (``step``) and over a record (``estimate``).

A python loop calls ``ExportedObserver.step(s_n)`` once per sample, as a lab's acquisition loop
would, for an observer of the paper's size k = 90 (a random stable A~_s; the speed does not
depend on the values). Beside it, the other ways to write the update, measured the same way:

* ``step`` (dynobs): z = [Y_e(n); s(n)] in a preallocated buffer, ``np.dot([A_s L], z, out=)``
  into a second one (the two swapped each sample), a copy of Y_e(n) handed out;
* ``step, no copy``: the same loop inline, handing out a view (overwritten two samples later);
* ``fresh arrays``: ``nxt = A_s @ y; nxt += L * s_n`` (a new array each sample);
* ``out buffers``: ``np.dot(A_s, y, out=)``, ``np.multiply(L, s_n, out=)``, ``np.add(.., out=)``;
* ``naive``: ``y = A_s @ y + L * s_n``;
* ``pure python``: lists and a double loop (no numpy).

and ``estimate`` (:func:`dynobs.observer.run_observer`) and ``control.forced_response`` of
``to_control()`` over a whole record, and ``step(field=True)`` on the paper's snapshot grid
(96,120 values per snapshot). Single-threaded (BLAS threads = 1); best of ``--repeat``, in CPU
time of this process (``time.process_time``: on a shared machine the wall time also counts the
other processes' turns; it is printed beside). Last, the time to write and to read an
``observer.nc`` of the paper's size (k = 90 modes of 96,120 values).

    python benchmarks/bench_export.py [--samples 200000] [--repeat 3]
"""

from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine_lines, table  # noqa: E402

from dynobs.export import format as fmt  # noqa: E402
from dynobs.export.model import ExportedObserver  # noqa: E402


def make_observer(k: int, n_space: int, rng: np.random.Generator) -> ExportedObserver:
    """A stable random observer of order k with an orthonormal basis of n_space points."""
    A = rng.standard_normal((k, k))
    A *= 0.95 / np.abs(np.linalg.eigvals(A)).max()
    L = rng.standard_normal((k, 1))
    C = rng.standard_normal((1, k))
    Phi = np.linalg.qr(rng.standard_normal((n_space, k)))[0]
    basis = fmt.Basis(Phi, np.ones(n_space), ("u",), (n_space,), {"x": np.arange(n_space, dtype=float)})
    c = fmt.Contents(fmt.OBSERVER_FORMAT, {"A_s": np.asfortranarray(A), "L": L, "C": C, "A_w": A + L @ C},
                     basis, 1.0, {"sensor": ["s"]}, np.zeros(1))
    return ExportedObserver(c)


def loop_step(obs: ExportedObserver, s: np.ndarray) -> None:
    step = obs.step
    for x in s:
        step(x)


def loop_inline_no_copy(obs: ExportedObserver, s: np.ndarray) -> None:
    M, k = obs._M, obs.k  # the same buffers as ExportedObserver.step
    z, nz = np.zeros(k + 1), np.zeros(k + 1)
    zh, nzh = z[:k], nz[:k]
    dot = np.dot
    for x in s:
        z[k] = x
        dot(M, z, out=nzh)
        float(dot(zh, zh))
        z, nz, zh, nzh = nz, z, nzh, zh


def loop_fresh(obs: ExportedObserver, s: np.ndarray) -> None:
    A, L = obs.A_s, obs.L[:, 0].copy()
    y = np.zeros(obs.k)
    for x in s:
        nxt = A @ y
        nxt += L * x
        float(y @ y)
        y = nxt


def loop_out_buffers(obs: ExportedObserver, s: np.ndarray) -> None:
    A, L = obs.A_s, obs.L[:, 0].copy()
    y, nxt, tmp = np.zeros(obs.k), np.empty(obs.k), np.empty(obs.k)
    dot, mul, add = np.dot, np.multiply, np.add
    for x in s:
        dot(A, y, out=nxt)
        mul(L, x, out=tmp)
        add(nxt, tmp, out=nxt)
        float(y @ y)
        y, nxt = nxt, y


def loop_naive(obs: ExportedObserver, s: np.ndarray) -> None:
    A, L = obs.A_s, obs.L[:, 0].copy()
    y = np.zeros(obs.k)
    for x in s:
        float(y @ y)
        y = A @ y + L * x


def loop_pure_python(obs: ExportedObserver, s: np.ndarray) -> None:
    A = obs.A_s.tolist()
    L = obs.L[:, 0].tolist()
    k = obs.k
    y = [0.0] * k
    for x in s.tolist():
        sum(v * v for v in y)
        y = [sum(a * b for a, b in zip(A[i], y)) + L[i] * x for i in range(k)]


def best(fn, repeat: int) -> tuple[float, float]:
    """(CPU seconds, wall seconds) of the fastest of ``repeat`` calls (by CPU time)."""
    out = []
    for _ in range(repeat):
        c, w = time.process_time(), time.perf_counter()
        fn()
        out.append((time.process_time() - c, time.perf_counter() - w))
    return min(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=200_000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--k", type=int, default=90)
    a = ap.parse_args()
    rng = np.random.default_rng(0)
    obs = make_observer(a.k, 48, rng)
    s = rng.standard_normal(a.samples)
    rows = []

    def row(name: str, fn, n: int, note: str = "") -> None:
        cpu, wall = best(fn, a.repeat)
        rows.append({"method": name, "samples": n, "seconds": cpu, "rate": n / cpu, "us": 1e6 * cpu / n,
                     "wall": wall, "wall_rate": n / wall, "note": note})

    row("step (dynobs)", lambda: (obs.reset(), loop_step(obs, s)), s.size, "ExportedObserver.step")
    row("step, no copy", lambda: loop_inline_no_copy(obs, s), s.size, "inline, handed-out array reused")
    row("fresh arrays", lambda: loop_fresh(obs, s), s.size)
    row("out buffers", lambda: loop_out_buffers(obs, s), s.size)
    row("naive A@y + L*s", lambda: loop_naive(obs, s), s.size)
    short = s[: max(200, a.samples // 200)]
    row("pure python", lambda: loop_pure_python(obs, short), short.size, "lists, no numpy")
    row("estimate (record)", lambda: obs.estimate(s), s.size, "dynobs.observer.run_observer")
    import control

    sysd = obs.to_control()
    T = np.arange(s.size) * sysd.dt
    row("control.forced_response", lambda: control.forced_response(sysd, T, s), s.size, "to_control()")
    big = make_observer(a.k, 96_120, rng)
    few = s[:200]
    row("step(field=True), 96120 pts", lambda: (big.reset(), [big.step(x, field=True) for x in few]), few.size,
        "paper grid snapshot per sample")
    import tempfile

    from dynobs.export import load_observer

    with tempfile.TemporaryDirectory() as d:
        f = Path(d) / "observer.nc"
        cpu, wall = best(lambda: fmt.write(big.contents, f), 1)
        size = f.stat().st_size / 1e6
        rows.append({"method": f"write observer.nc, 96120 pts ({size:.1f} MB)", "samples": 1, "seconds": cpu,
                     "wall": wall, "note": "fmt.write (atomic)"})
        cpu, wall = best(lambda: load_observer(f), 1)
        rows.append({"method": "load_observer, 96120 pts", "samples": 1, "seconds": cpu, "wall": wall,
                     "note": "read and check"})
    print("\n".join(machine_lines()))
    print(f"observer order k = {a.k}; best of {a.repeat}\n")
    print(table(rows, [("method", "method", ""), ("samples", "samples", "d"), ("seconds", "CPU s", ".3f"),
                       ("wall", "wall s", ".3f"),
                       ("rate", "samples/s (CPU)", ",.0f"), ("us", "us/sample", ".2f"),
                       ("wall_rate", "samples/s (wall)", ",.0f"), ("note", "note", "")]))


if __name__ == "__main__":
    main()
