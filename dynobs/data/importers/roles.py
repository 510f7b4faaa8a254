"""Which names of a file play which role: components, time, grid, weights, sensors.

A mapping is given on the command line or in a small YAML file (command-line options win)::

    time: t                  # the time variable (or leave it out and give dt)
    dt: 0.5
    components: [u, v]       # one variable per velocity component, (time, *grid) in any axis order
    grid: [y, x]             # the coordinate variables of the grid axes, in the snapshots' axis order
    weights: w               # optional: quadrature weights (*grid) or (component, *grid)
    sensors:                 # optional: name -> variable (a signal in time) or a probe of the fields
      s: {var: tau_200, x: 200.0, kind: wall_shear}
      cp: {probe: {component: u, at: {x: 600.0, y: 0.3}}}        # the nearest grid point
      cl: {probe: {component: u, x: 600.0, y: [0.0, 1.0]}}       # a line average at x = 600
    input_sensor: s
    downstream_sensor: cp    # optional
    actuator: u_act          # optional
    units: {time: s, length: m, velocity: m/s}

Command line: ``--time t --components u,v --grid y,x --weights w --sensor s=tau_200@200
--probe cp=u@x=600,y=0.3 --input-sensor s --downstream-sensor cp --dt 0.5``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml


@dataclass
class Sensor:
    """One sensor: a variable of the file (``var``) or a probe of the fields (``probe``).

    ``probe`` is ``{"component": NAME, "at": {axis: value, ...}}`` (the nearest grid point) or
    ``{"component": NAME, axis: value, other_axis: [lo, hi]}`` (the average over the grid
    points of a line with ``lo <= other_axis <= hi``, trapezoid-weighted).
    """

    var: str | None = None
    probe: dict | None = None
    x: float | None = None
    y: float | None = None
    kind: str = ""


@dataclass
class Roles:
    """The roles of a file's names (see the module docstring)."""

    components: list[str] = field(default_factory=list)
    time: str | None = None
    dt: float | None = None
    grid: list[str] = field(default_factory=list)
    weights: str | None = None
    sensors: dict[str, Sensor] = field(default_factory=dict)
    input_sensor: str | None = None
    downstream_sensor: str | None = None
    actuator: str | None = None
    units: dict[str, str] = field(default_factory=dict)
    time_axis: int | None = None  #: axis of time in the component arrays, if it cannot be found by name or size

    @classmethod
    def from_dict(cls, d: dict[str, Any], *, source: str = "mapping") -> Roles:
        known = {f.name for f in dataclasses.fields(cls)}
        bad = sorted(set(d) - known)
        if bad:
            raise ValueError(f"{source}: unknown role(s) {bad}; the roles are {sorted(known)}")
        d = dict(d)
        sensors = {}
        for name, spec in (d.pop("sensors", None) or {}).items():
            if isinstance(spec, str):
                spec = {"var": spec}
            if not isinstance(spec, dict) or set(spec) - {"var", "probe", "x", "y", "kind"}:
                raise ValueError(f"{source}: sensors.{name} must be a variable name or "
                                 "{var|probe, x, y, kind}, got " + repr(spec))
            if (spec.get("var") is None) == (spec.get("probe") is None):
                raise ValueError(f"{source}: sensors.{name} needs exactly one of var or probe")
            sensors[str(name)] = Sensor(**spec)
        for key in ("components", "grid"):
            if isinstance(d.get(key), str):
                d[key] = [v.strip() for v in d[key].split(",") if v.strip()]
        return cls(**d, sensors=sensors)

    @classmethod
    def from_yaml(cls, path: Path | str) -> Roles:
        try:
            d = yaml.safe_load(Path(path).read_text()) or {}
        except (OSError, yaml.YAMLError) as exc:
            raise ValueError(f"{path}: the mapping cannot be read ({exc})") from None
        if not isinstance(d, dict):
            raise ValueError(f"{path}: the mapping must be a YAML dictionary of roles")
        return cls.from_dict(d, source=str(path))

    def merge(self, other: dict[str, Any]) -> Roles:
        """This mapping with the entries of ``other`` (command-line options) taking precedence."""
        d = {k: v for k, v in other.items() if v not in (None, [], {})}
        sensors = {**self.sensors, **d.pop("sensors", {})}
        return dataclasses.replace(self, **d, sensors=sensors)

    def check(self, file: str) -> None:
        if not self.components:
            raise ValueError(f"{file}: no velocity components given: --components u,v (or components: in --map)")
        if self.time is None and self.dt is None:
            raise ValueError(f"{file}: neither a time variable (--time) nor a sampling interval (--dt) given")
        if self.input_sensor is None and len(self.sensors) == 1:
            self.input_sensor = next(iter(self.sensors))
        if self.input_sensor is not None and self.input_sensor not in self.sensors:
            raise ValueError(f"{file}: input_sensor={self.input_sensor!r} is not one of the sensors "
                             f"{sorted(self.sensors)}")


def parse_sensor_arg(text: str) -> tuple[str, Sensor]:
    """``NAME=VAR`` or ``NAME=VAR@X`` (a signal of the file at streamwise position X)."""
    name, _, rest = text.partition("=")
    if not name or not rest:
        raise ValueError(f"--sensor {text!r}: expected NAME=VARIABLE or NAME=VARIABLE@X")
    var, _, x = rest.partition("@")
    return name, Sensor(var=var, x=float(x) if x else None)


def parse_probe_arg(text: str) -> tuple[str, Sensor]:
    """``NAME=COMP@x=600,y=0.3`` (nearest point) or ``NAME=COMP@x=600,y=0:1`` (line average over y)."""
    name, _, rest = text.partition("=")
    comp, _, where = rest.partition("@")
    if not name or not comp or not where:
        raise ValueError(f"--probe {text!r}: expected NAME=COMPONENT@x=X,y=Y (or y=LO:HI for a line average)")
    at: dict[str, Any] = {}
    for item in where.split(","):
        axis, _, val = item.partition("=")
        lo, colon, hi = val.partition(":")
        at[axis.strip()] = [float(lo), float(hi)] if colon else float(val)
    line = any(isinstance(v, list) for v in at.values())
    probe = {"component": comp, **at} if line else {"component": comp, "at": at}
    x = at.get("x") if isinstance(at.get("x"), float) else None
    return name, Sensor(probe=probe, x=x, kind="probe")
