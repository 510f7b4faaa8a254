"""The paper-grid observer from the native store and from the open format: the same FIT_E.

The learning and testing datasets of the paper grid (read from ``--cache``, never written:
this script links them into its own cache under ``--out``) are exported to zarr
(``export_zarr``), and the stages of the observer task (POD, identification, validation on
the testing run; the oracle is left out: it needs the flow's noise responses, which a file
does not have) run on both: natively through ``stages.get_datasets``, and through the file
source (``solver=file``). Prints both FIT_E and their difference, and the export times.

    python benchmarks/paper_roundtrip.py [--cache /work/cache] [--out outputs/bench]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import shutil
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from hydra import compose, initialize_config_dir  # noqa: E402
from omegaconf import OmegaConf  # noqa: E402

from dynobs import observer as obs  # noqa: E402
from dynobs import stages as P  # noqa: E402
from dynobs import validation as val  # noqa: E402
from dynobs.config import make_plan, register_configs  # noqa: E402
from dynobs.data.open_format import export_zarr  # noqa: E402
from dynobs.solver import file as file_source  # noqa: E402

CONF = Path(__file__).resolve().parent.parent / "conf"


def fit(cfg, cache: Path) -> float:
    plan = make_plan(cfg)
    learn, test = P.get_datasets(cfg, plan, cache)
    pr = P.get_pod(cfg, plan, learn, test, cache)
    model, observer = P.identify_observer(cfg, plan, learn, pr)
    y = pr.Y_learn[:, plan.section]
    C_p = obs.c_least_squares(learn.sensors["cp"][plan.section], y)
    v = val.validate_observer(observer, test.t, test.s, pr.Y_test, test.sensors["cp"], C_p, plan.val_i0,
                              plan.window, cfg.validation.transient_window)
    return float(v.metrics["fit_energy"]), learn, test


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cache", type=Path, default=Path("/work/cache"))
    ap.add_argument("--out", type=Path, default=Path("outputs/bench"))
    args = ap.parse_args()
    out = (args.out / "paper_roundtrip").resolve()
    shutil.rmtree(out, ignore_errors=True)
    (out / "cache" / "datasets").mkdir(parents=True)
    for d in (args.cache / "datasets").iterdir():
        if d.is_dir() and d.name.startswith(("blasius-learn-", "blasius-test-")):
            (out / "cache" / "datasets" / d.name).symlink_to(d.resolve())
    register_configs()
    with initialize_config_dir(version_base="1.3", config_dir=str(CONF)):
        dcfg = compose(config_name="config", overrides=[f"data.cache_dir={out / 'cache'}", "progress=false"])
    cfg = OmegaConf.to_object(dcfg)
    t = time.perf_counter()
    fit_native, learn, test = fit(cfg, out / "cache")
    print(f"native: FIT_E = {fit_native:.12f} ({time.perf_counter() - t:.0f} s)")
    for name, ds in (("learn", learn), ("test", test)):
        t = time.perf_counter()
        export_zarr(ds, out / f"{name}.zarr")
        print(f"export {name}: {ds.n_time} x {ds.grid.n_space} in {time.perf_counter() - t:.0f} s")
    del learn, test
    fcfg = file_source.Config(path=str(out / "learn.zarr"), path_test=str(out / "test.zarr"), sensor="s", cp="cp")
    cfg_file = dataclasses.replace(cfg, solver=fcfg)
    t = time.perf_counter()
    fit_file, _, _ = fit(cfg_file, out / "cache")
    print(f"file source: FIT_E = {fit_file:.12f} ({time.perf_counter() - t:.0f} s)")
    print(f"|difference| = {abs(fit_file - fit_native):.3e}")
    shutil.rmtree(out / "learn.zarr", ignore_errors=True)
    shutil.rmtree(out / "test.zarr", ignore_errors=True)


if __name__ == "__main__":
    np.seterr(all="warn")
    main()
