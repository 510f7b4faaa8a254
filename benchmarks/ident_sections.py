"""Observer FIT_E over learning sections and noise levels, datasets and POD loaded once per level.

Usage (paper grid from the shared cache; one JSON argument):
  python benchmarks/ident_sections.py '{"base": ["progress=false", "data.cache_dir=/work/cache"],
      "noises": [0.0, 0.01], "sections": [0, 1, 2], "variants": {"hq": {}, "fpe": {"horizon_criterion": "fpe"}}}'
Each variant sets ident.* keys; prints mean ± std over the sections, the oracle's FIT_E, the chosen P.
"""
import sys, json, time, copy
import numpy as np
sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parent.parent / "tests"))
from conftest import compose
from dynobs.run import prepare
from dynobs import stages as pl, validation as val, observer as obs
from dynobs.config import make_plan
from pathlib import Path

def main(base, noises, sections, variants):
    out = {}
    for G in noises:
        cfg, _, plan = prepare(compose(base + [f"solver.sensor_noise={G}"]))
        cache = Path(cfg.data.cache_dir)
        learn, test = pl.get_datasets(cfg, plan, cache)
        pr = pl.get_pod(cfg, plan, learn, test, cache)
        try:
            orc = pl.oracle_metrics(cfg, plan, test, pr, cache)["fit_energy_oracle"]
        except Exception:
            orc = float("nan")
        for name, ov in variants.items():
            fits, Ps, ts = [], [], []
            for sec in sections:
                c = copy.deepcopy(cfg); c.ident.section = sec
                for k, v in ov.items(): setattr(c.ident, k, v)
                p = make_plan(c)
                t0 = time.process_time()
                model, ob = pl.identify_observer(c, p, learn, pr)
                ts.append(time.process_time() - t0)
                C_p = obs.c_least_squares(learn.sensors["cp"][p.section], pr.Y_learn[:, p.section])
                v = val.validate_observer(ob, test.t, test.s, pr.Y_test, test.sensors["cp"], C_p, p.val_i0, p.window, c.validation.transient_window)
                fits.append(v.metrics["fit_energy"]); Ps.append(model.past_horizon)
            print(f"G={G} {name:20s} FIT_E {np.mean(fits):7.2f} ± {np.std(fits):5.2f}  oracle {orc:6.2f}  P {Ps}  cpu {np.mean(ts):.2f}s  fits {np.round(fits,2).tolist()}", flush=True)
            out[(G, name)] = fits
    return out

if __name__ == "__main__":
    spec = json.loads(sys.argv[1])
    main(spec["base"], spec["noises"], spec["sections"], spec["variants"])
