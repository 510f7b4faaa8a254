"""Apply a saved observer to a new sensor record: ``python -m dynobs.estimate``.

::

    python -m dynobs.estimate outputs/.../observer.nc probe.csv --var s --out estimate.nc
    python -m dynobs.estimate observer.nc record.nc --var wall_shear --time t --fields-at 300 400

reads the observer (:func:`dynobs.export.load_observer`) and one sensor signal from a CSV,
netCDF or HDF5 file (:mod:`dynobs.export.signals`), marches the observer (4.3) of [1] over
it from Y_e = 0 and writes ``Y_e`` (mode, time), the energy ``E_e`` (time) and, with
``--fields-at``, the fields V_e = Phi Y_e (4.2b) to a netCDF-4 file (atomically). The record
must be sampled at the observer's dt. A bad file ends with one line naming the file, the
variable and the problem (exit status 2).

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from .data.cache import atomic_path
from .export import format as fmt
from .export.model import Estimate, ExportedObserver, load_observer
from .export.signals import check_sampling, read_signal


def estimate_dataset(obs: ExportedObserver, est: Estimate, attrs: dict):
    """The estimate as an :class:`xarray.Dataset` (``Y_e``, ``E_e``, ``fields``)."""
    import xarray as xr

    b = obs.basis
    data = {"Y_e": (("mode", "time"), est.Y_e), "E_e": (("time",), est.E_e)}
    coords = {"time": est.t, "mode": np.arange(1, obs.k + 1)}
    if est.fields is not None:
        data["fields"] = (("field_time", "component", *b.dims), est.fields)
        coords.update({"field_time": est.fields_t, "component": list(b.components),
                       **{d: (d, np.asarray(v)) for d, v in b.coords.items()}})
    ds = xr.Dataset(data, coords=coords, attrs={"equation": fmt.OBSERVER_EQUATION, "convention": fmt.CONVENTION,
                                                 "dt": obs.dt, **attrs})
    ds["E_e"].attrs["long_name"] = "estimated energy Y_e^T Y_e"
    ds["Y_e"].attrs["long_name"] = "estimated POD coefficients (Eq. 4.3)"
    return ds


def run(observer: Path, signals: Path, out: Path, *, variable: str | None = None, time: str | None = None,
        t0: float | None = None, fields_at: list[float] | None = None) -> Path:
    """Estimate from ``signals`` with the observer at ``observer``; write ``out``; return it."""
    obs = load_observer(observer)
    rec = read_signal(signals, variable, time, default_names=tuple(obs.sensor_names))
    start = check_sampling(rec, obs.dt)
    est = obs.estimate(rec.s, t0=start if t0 is None else t0, fields_at=fields_at or ())
    ds = estimate_dataset(obs, est, {"observer": str(observer), "signals": str(signals), "variable": rec.variable,
                                     "observer_test_content_id": str(obs.attrs.get("test_content_id", ""))})
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(out, ".nc") as tmp:
        ds.to_netcdf(tmp, engine=fmt.ENGINE)
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m dynobs.estimate", description=__doc__.split("\n\n")[0])
    p.add_argument("observer", type=Path, help="observer.nc of a run")
    p.add_argument("signals", type=Path, help="the sensor record: .csv, .nc or .h5")
    p.add_argument("--var", dest="variable", help="column / variable / HDF5 dataset of the sensor (default: the "
                   "observer's sensor name, else the only one)")
    p.add_argument("--time", help="column / variable / dataset of the times (default: t or time if present)")
    p.add_argument("--t0", type=float, help="time of the first sample when the file has no times (default 0)")
    p.add_argument("--fields-at", type=float, nargs="*", default=[], help="times at which to write the fields")
    p.add_argument("--out", type=Path, help="the estimate (netCDF); default: <signals>.estimate.nc")
    a = p.parse_args(argv)
    out = a.out if a.out is not None else a.signals.with_name(a.signals.stem + ".estimate.nc")
    try:
        path = run(a.observer, a.signals, out, variable=a.variable, time=a.time, t0=a.t0, fields_at=a.fields_at)
    except (ValueError, FileNotFoundError) as exc:
        print(f"error: {str(exc).splitlines()[0]}", file=sys.stderr)
        return 2
    print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
