"""Observer FIT_E over learning sections and noise levels, datasets and POD loaded once per level.

Usage (paper grid from the shared cache; one JSON argument):
  python benchmarks/ident_sections.py '{"base": ["progress=false", "data.cache_dir=/work/cache"],
      "noises": [0.0, 0.01], "sections": [0, 1, 2], "variants": {"hq": {}, "fpe": {"horizon_criterion": "fpe"}}}'
Each variant sets ident.* keys; prints mean ± std over the sections, the oracle's FIT_E, the mean-square
FIT of Y (FIT_mse, which the oracle bounds) beside the oracle's, the chosen P. Optional "n_snaps": [..]
runs every variant at each learning length (sections that do not fit in the learning run are skipped).
"""
import sys, json, time, copy
import numpy as np
sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parent.parent / "tests"))
from conftest import compose
from dynobs.run import prepare
from dynobs import stages as pl, validation as val, observer as obs
from dynobs.config import make_plan
from pathlib import Path

def main(base, noises, sections, variants, n_snaps=(None,)):
    out = {}
    for G in noises:
        cfg, _, plan = prepare(compose(base + [f"solver.sensor_noise={G}"]))
        cache = Path(cfg.data.cache_dir)
        learn, test = pl.get_datasets(cfg, plan, cache)
        pr = pl.get_pod(cfg, plan, learn, test, cache)
        try:
            om = pl.oracle_metrics(cfg, plan, test, pr, cache)
            orc, orc_mse = om["fit_energy_oracle"], om["fit_mse_oracle"]
        except Exception:
            orc = orc_mse = float("nan")
        for n_snap, (name, ov) in [(n, v) for n in n_snaps for v in variants.items()]:
            fits, mses, Ps, ts = [], [], [], []
            for sec in sections:
                c = copy.deepcopy(cfg); c.ident.section = sec
                if n_snap: c.ident.n_snap = n_snap
                for k, v in ov.items(): setattr(c.ident, k, v)
                try:
                    p = make_plan(c)
                except ValueError:
                    continue  # the section does not fit in the learning run
                t0 = time.process_time()
                model, ob = pl.identify_observer(c, p, learn, pr)
                ts.append(time.process_time() - t0)
                C_p = obs.c_least_squares(learn.sensors["cp"][p.section], pr.Y_learn[:, p.section])
                v = val.validate_observer(ob, test.t, test.s, pr.Y_test, test.sensors["cp"], C_p, p.val_i0, p.window, c.validation.transient_window)
                a, b = p.window
                fits.append(v.metrics["fit_energy"]); Ps.append(model.past_horizon)
                mses.append(val.fit_mse(pr.Y_test[:, a:b], v.Y_est[:, a:b]))
            tag = f"N={n_snap or c.ident.n_snap} " if len(n_snaps) > 1 else ""
            print(f"G={G} {tag}{name:20s} FIT_E {np.mean(fits):7.2f} ± {np.std(fits):5.2f}  oracle {orc:6.2f}  "
                  f"FIT_mse {np.mean(mses):7.3f} oracle {orc_mse:7.3f}  P {Ps}  cpu {np.mean(ts):.2f}s  "
                  f"fits {np.round(fits,2).tolist()}", flush=True)
            out[(G, name)] = fits
    return out

if __name__ == "__main__":
    spec = json.loads(sys.argv[1])
    main(spec["base"], spec["noises"], spec["sections"], spec["variants"], spec.get("n_snaps", [None]))
