"""The run schema, composed from each stage's own ``*Config``, and the plan of a run.

Every YAML file of ``conf/`` starts from :class:`RunConfig` (registered in Hydra's
ConfigStore by :func:`register_configs`), so a wrong type or an unknown key fails when
the config is composed, naming the key; :func:`check_known_keys` also catches keys
added with ``+``/``++``. Each stage validates its own config; :func:`make_plan` checks
the stages against each other and returns a frozen :class:`Plan` of sample counts and
indices, before any simulation. This module imports only the stages' config modules
(and the source registry, for the solvers' schemas); nothing it imports imports it.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from dataclasses import dataclass, field
from typing import Any

from .checks import require_finite
from .compare.config import CompareConfig
from .control.config import ControlConfig
from .cost import LimitsConfig
from .data.config import DataConfig
from .galerkin.config import GalerkinConfig
from .ident.config import IdentConfig
from .ident.horizons import plan_horizons
from .pod import PODConfig
from .sources.base import REGISTRY, get_source
from .stability.config import StabilityConfig, VerifyConfig
from .validation import ValidationConfig


@dataclass
class TrackingConfig:
    """``tracking.*``: what every run leaves behind.

    Attributes
    ----------
    rerun : bool
        Write ``run.rrd``.
    fields : bool
        Log fields and modes as images in the recording (sweeps switch it off).
    field_stride : list of int
        Subsampling (y, x) of logged 2-D fields.
    n_mode_images : int
        POD modes logged.
    series_stride : int
        Subsampling of logged time series.
    results_table : str
        Stem of the project-wide results table (``<stem>.jsonl`` / ``.parquet`` / ``.csv``).
    figures : bool
        PNG figures in the run directory.
    observer_modes : bool
        Write the POD modes and weights into ``observer.nc`` / ``controller.nc`` (71 MB at k = 90
        on the paper grid; the matrices alone ~0.15 MB). Sweeps switch it off.
    """

    rerun: bool = True
    fields: bool = True
    field_stride: list[int] = field(default_factory=lambda: [1, 2])
    n_mode_images: int = 4
    series_stride: int = 1
    results_table: str = "outputs/results"
    figures: bool = True
    observer_modes: bool = True

    def validate(self) -> None:
        """Raise ``ValueError`` naming the ``tracking.*`` key of an invalid value."""
        require_finite(self, "tracking")
        if len(self.field_stride) != 2 or min(self.field_stride) < 1:
            raise ValueError(f"tracking.field_stride={list(self.field_stride)} must be two integers >= 1 (y, x)")
        if self.n_mode_images < 0:
            raise ValueError(f"tracking.n_mode_images={self.n_mode_images} must be >= 0")
        if self.series_stride < 1:
            raise ValueError(f"tracking.series_stride={self.series_stride} must be >= 1")
        if not str(self.results_table).strip():
            raise ValueError("tracking.results_table must be a path stem, got an empty string")


@dataclass
class RunConfig:
    """The whole run: one group per stage, the task and the experiment's name."""

    solver: Any = None
    source: Any = None  #: source=file: the keys of solver=file under source.* (conf/source/file.yaml)
    pod: PODConfig = field(default_factory=PODConfig)
    ident: IdentConfig = field(default_factory=IdentConfig)
    control: ControlConfig = field(default_factory=ControlConfig)
    data: DataConfig = field(default_factory=DataConfig)
    validation: ValidationConfig = field(default_factory=ValidationConfig)
    tracking: TrackingConfig = field(default_factory=TrackingConfig)
    stability: StabilityConfig = field(default_factory=StabilityConfig)
    verify: VerifyConfig = field(default_factory=VerifyConfig)
    galerkin: GalerkinConfig = field(default_factory=GalerkinConfig)
    compare: CompareConfig = field(default_factory=CompareConfig)
    limits: LimitsConfig = field(default_factory=LimitsConfig)  #: what a run may ask for (dynobs.cost)
    experiment: str = "default"  #: name of the experiment (set by conf/experiment/*.yaml)
    task: str = "observer"  #: which task runs (:data:`dynobs.tasks.TASKS`): observer | stability | verify_solver | control | compare
    progress: bool = True  #: progress bars on long work


def register_configs() -> None:
    """Register the schemas in Hydra's ConfigStore, and dynobs's sweeper (``hydra/sweeper:
    dynobs``) with Hydra's plugins (idempotent). Hydra scans the ``hydra_plugins`` package for
    plugins, but not the part of it an editable install maps from the source tree."""
    from hydra.core.config_store import ConfigStore
    from hydra.core.plugins import Plugins

    plugins = Plugins.instance()  # first: its scan re-executes the modules of Hydra's own plugins
    from hydra_plugins.dynobs_sweeper import DynobsSweeper  # stores its config in the ConfigStore

    plugins.register(DynobsSweeper)
    cs = ConfigStore.instance()
    cs.store(name="run_schema", node=RunConfig)
    for name in REGISTRY:
        cs.store(group="schema/solver", name=name, node=get_source(name).Config, package="solver")


def _schema_fields(obj: Any) -> dict[str, Any] | None:
    """Field name -> default of a dataclass instance or type, or None if not a dataclass."""
    if not dataclasses.is_dataclass(obj):
        return None
    inst = obj if not isinstance(obj, type) else obj()
    return {f.name: getattr(inst, f.name) for f in dataclasses.fields(inst)}


def check_known_keys(tree: dict[str, Any]) -> None:
    """Raise ``ValueError`` for a key the schema does not know, whatever its prefix (``+``, ``++``).

    ``tree`` is the composed config as a plain dict. The message names the key and the
    closest valid one.
    """
    solver_name = (tree.get("solver") or {}).get("name")
    root = _schema_fields(RunConfig)
    if solver_name in REGISTRY:
        root["solver"] = get_source(solver_name).Config()
    source_name = (tree.get("source") or {}).get("name")
    if source_name in REGISTRY:  # source=NAME: the keys of solver=NAME under source.*
        root["source"] = get_source(source_name).Config()

    def walk(node: dict[str, Any], schema: dict[str, Any], prefix: str) -> None:
        for key, value in node.items():
            if key not in schema:
                close = difflib.get_close_matches(key, list(schema), n=1)
                hint = f"; did you mean {prefix}{close[0]}?" if close else f"; valid keys: {sorted(schema)}"
                raise ValueError(f"{prefix}{key} is not a config key{hint}")
            sub = _schema_fields(schema[key])
            if sub is not None and isinstance(value, dict):
                walk(value, sub, f"{prefix}{key}.")

    walk(tree, root, "")


@dataclass(frozen=True)
class Plan:
    """Sample counts and indices of a run, derived and checked once (:func:`make_plan`).

    Attributes
    ----------
    dt : float
        Sampling interval of the data.
    n_learn, n_test : int
        Samples of the learning and testing runs.
    pod_i0, pod_stride : int
        First POD snapshot and the stride between snapshots, in samples.
    sec_i0 : int
        First sample of the learning section.
    n_snap : int
        Samples of the learning section.
    order : int
        Model order (= pod.k).
    val_i0 : int
        Sample at which the observer starts on the testing run.
    window : (int, int)
        FIT window [a, b) in samples of the testing run.
    """

    dt: float
    n_learn: int
    n_test: int
    pod_i0: int
    pod_stride: int
    sec_i0: int
    n_snap: int
    order: int
    val_i0: int
    window: tuple[int, int]

    @property
    def section(self) -> slice:
        """Samples of the learning section."""
        return slice(self.sec_i0, self.sec_i0 + self.n_snap)


def _n_samples(duration: float, dt: float) -> int:
    return int(round(duration / dt)) + 1


def _stride(dt_wanted: float, dt: float, key: str) -> int:
    r = dt_wanted / dt
    if not math.isfinite(r) or r < 1 - 1e-9 or abs(r - round(r)) > 1e-6:
        raise ValueError(f"{key}={dt_wanted:g} must be a positive multiple of solver.dt={dt:g}")
    return int(round(r))


def make_plan(cfg: RunConfig) -> Plan:
    """Validate the stages of the tasks on the observer's data and check them against each other.

    Raises ``ValueError`` naming the key to change, before any long work.
    """
    get_source(cfg.solver.name).validate(cfg.solver)
    for stage in (cfg.data, cfg.pod, cfg.ident, cfg.control):
        stage.validate()
    if cfg.control.method != "none" and cfg.task != "control":
        raise ValueError(f"control.method={cfg.control.method!r} needs task=control (python -m dynobs.run "
                         f"experiment=control); task={cfg.task!r} runs without control (control=none)")
    dt = float(cfg.solver.dt)
    n_learn = _n_samples(cfg.data.learn_duration, dt)
    n_test = _n_samples(cfg.data.test_duration, dt)
    t_learn_end = (n_learn - 1) * dt
    t_test_end = (n_test - 1) * dt
    p = cfg.pod
    pod_stride = _stride(p.dt, dt, "pod.dt")
    t_pod_end = p.t_start + (p.n_snap_pod - 1) * p.dt
    if t_pod_end > t_learn_end:
        raise ValueError(
            f"pod snapshots span t in [{p.t_start:g}, {t_pod_end:g}] but the learning run covers "
            f"[0, {t_learn_end:g}]; change pod.t_start / pod.n_snap_pod or data.learn_duration"
        )
    i = cfg.ident
    t_init = i.t0 + i.section * i.dt_section
    t_sec_end = t_init + (i.n_snap - 1) * dt
    if t_sec_end > t_learn_end:
        raise ValueError(
            f"learning section ident.section={i.section} spans t in [{t_init:g}, {t_sec_end:g}] "
            f"(t0 + section*dt_section, n_snap={i.n_snap} samples) but the learning run covers "
            f"[0, {t_learn_end:g}]; lower ident.section / ident.n_snap or raise data.learn_duration"
        )
    order = p.k if i.order is None else i.order
    if order != p.k:
        raise ValueError(
            f"ident.order={i.order} must equal pod.k={p.k} for the observer in POD coordinates; set ident.order=null"
        )
    plan_horizons(i.n_snap, order, 1, i)  # the horizon rules of ident.method (dynobs.ident.horizons)
    v = cfg.validation
    v.validate(t_test_end)
    lo, hi = v.window
    return Plan(
        dt=dt, n_learn=n_learn, n_test=n_test, pod_i0=int(round(p.t_start / dt)), pod_stride=pod_stride,
        sec_i0=int(round(t_init / dt)), n_snap=i.n_snap, order=order, val_i0=int(round(v.t_start / dt)),
        window=(int(round(lo / dt)), int(round(hi / dt)) + 1),
    )
