"""Observers from several wall sensors (ident.identify with several inputs), FIT_E and FIT_mse over sections.

Usage (paper grid from the shared cache):
  python benchmarks/ident_sensors.py '{"noises": [0.0], "sections": [0, 1], "layouts": ["one", "f_text", "two_near", "three"],
      "variants": {"markov": {}}}'
"noise_all": true adds independent white noise of the same relative level to every other sensor.
"""
import sys, json, copy, time
import numpy as np
sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parent.parent / "tests"))
from conftest import compose
from dynobs.run import prepare
from dynobs import stages as pl, validation as val, observer as obs, lse as lse_mod
from dynobs.tasks.estimators import identify_multi_input
from dynobs.config import make_plan
from pathlib import Path
spec = json.loads(sys.argv[1])
layouts = {"one": ("s",), "f_text": lse_mod.layout_signals("f_text"), "three": lse_mod.layout_signals("three"),
           "two_near": ("s", "lse10_150_600_02")}
for G in spec["noises"]:
    cfg, _, plan = prepare(compose(["progress=false", "data.cache_dir=/work/cache", f"solver.sensor_noise={G}"] + spec.get("base", [])))
    cache = Path(cfg.data.cache_dir)
    learn, test = pl.get_datasets(cfg, plan, cache)
    if G > 0 and spec.get("noise_all"):  # independent noise of the same relative level on every other sensor
        rng = np.random.default_rng(123)
        for nm in set(sum((list(v) for v in layouts.values()), [])) - {"s"}:
            for ds in (learn, test):
                x = ds.sensors[nm]; ds.sensors[nm] = x + np.sqrt(G * np.var(x)) * rng.standard_normal(x.size)
    pr = pl.get_pod(cfg, plan, learn, test, cache)
    for lay in spec["layouts"]:
        names = layouts[lay]
        for vname, ov in spec["variants"].items():
            fits, fm = [], []
            for sec_i in spec["sections"]:
                c = copy.deepcopy(cfg); c.ident.section = sec_i
                for k, v in ov.items(): setattr(c.ident, k, v)
                p = make_plan(c); sec = p.section
                U = lse_mod.sensor_matrix(learn.s, learn.sensors, names)[:, sec]
                t0 = time.process_time()
                ob = identify_multi_input(c, p, U, pr.Y_learn[:, sec])
                Ut = lse_mod.sensor_matrix(test.s, test.sensors, names)[:, p.val_i0:]
                Ye = np.full_like(pr.Y_test, np.nan); Ye[:, p.val_i0:] = obs.run_observer(ob.A_s, ob.L, Ut)
                a, b = p.window
                fits.append(val.fit_percent(val.energy(pr.Y_test)[a:b], val.energy(Ye)[a:b]))
                fm.append(100 * (1 - np.sum((pr.Y_test[:, a:b] - Ye[:, a:b])**2) / np.sum(pr.Y_test[:, a:b]**2)))
            print(f"G={G} {lay:9s} {vname:10s} FIT_E {np.mean(fits):7.2f} ± {np.std(fits):5.2f}  FIT_mse {np.mean(fm):7.2f}  cpu/id {time.process_time()-t0:.1f}s  {np.round(fits,2).tolist()}", flush=True)
