"""An example recorded flow: the Ginzburg–Landau amplifier written in the open dataset format.

``python -m dynobs.solver.example --to DIR`` writes ``DIR/learn.zarr`` and ``DIR/test.zarr``
(two runs of the built-in amplifier, noise seeds 1 and 2, sampled every 0.5, the time
scales of ``conf/solver/file.yaml``), so that the two commands of the README (import, run)
can be tried on a file without a file of one's own::

    python -m dynobs.run solver=file solver.path=DIR/learn.zarr solver.path_test=DIR/test.zarr \\
        solver.sensor=s solver.cp=cp

The snapshots, weights and sensors are those of ``solver=ginzburg_landau``, so the run
identifies the same observer as the built-in flow.
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
from pathlib import Path

import numpy as np

from ..data import load_dataset
from ..data.open_format import export_zarr
from . import ginzburg_landau as gl

#: (file name, seed, duration) of the example runs: the ``data.*`` defaults of conf/solver/file.yaml
RUNS = (("learn.zarr", 1, 3600.0), ("test.zarr", 2, 1100.0))


def write_example(directory: Path | str, *, runs=RUNS, cfg: gl.Config | None = None,
                  progress: bool = False) -> list[Path]:
    """Simulate the example runs and write them in the open format under ``directory``.

    Parameters
    ----------
    directory : path
        Created if absent; existing datasets in it are replaced.
    runs : sequence of (name, seed, duration)
    cfg : ginzburg_landau.Config, optional
        The amplifier (default: the built-in one).

    Returns
    -------
    list of Path
        The datasets written.
    """
    cfg = cfg or gl.Config()
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    out = []
    for name, seed, duration in runs:
        n_time = int(round(duration / cfg.dt)) + 1
        with tempfile.TemporaryDirectory(dir=directory) as tmp:
            store = Path(tmp) / "run"
            gl.simulate(cfg, n_time=n_time, rng=np.random.default_rng(seed), path=store, progress=progress)
            ds = load_dataset(store)
            meta = {**ds.meta, "sensor_x": {"s": cfg.x_s, "cp": cfg.x_cp},
                    "sensor_kind": {"s": "gaussian_probe", "cp": "gaussian_probe"}}
            ds = dataclasses.replace(ds, meta=meta)
            prov = {"example": "Ginzburg–Landau amplifier", "seed": seed, "config": dataclasses.asdict(cfg)}
            export_zarr(ds, directory / name, provenance=prov, overwrite=True)
        out.append(directory / name)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m dynobs.solver.example", description=__doc__.split("\n\n")[0])
    ap.add_argument("--to", type=Path, required=True, help="directory of the example datasets")
    args = ap.parse_args(argv)
    for p in write_example(args.to):
        print(p)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
