"""What every recording shares: who it is (application id, name), its metrics table, view helpers.

Application ids. The Rerun viewer keeps one layout (blueprint) per application id,
so the id says which layout a recording needs: ``dynobs observer <solver>``,
``dynobs stability``, ``dynobs verify_solver``; every job of a Hydra multirun shares
``dynobs sweep <sweep directory name>`` (one layout: the job's signals and numbers),
one recording per job named by the overrides that distinguish it (``pod.k=20
ident.section=3``), and the sweep's own ``sweep.rrd`` is ``dynobs sweep <sweep
directory name> summary`` (its own layout: Figure 10 and the tables). So
``rerun <sweep>/sweep.rrd <sweep>/*/run.rrd`` lists the summary and the jobs under two
neighbouring headings, and whichever is selected fills every view of its layout.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import rerun.blueprint as rrb

log = logging.getLogger(__name__)

#: overrides that say where things go, not what was computed: left out of recording names
_PLUMBING = ("hydra.", "+sweep=", "sweep=", "tracking.results_table=", "data.cache_dir=", "progress=")
TRUE_STYLE = ("simulation", (25, 25, 25))
EST_STYLE = ("observer", (215, 40, 40))


@dataclass(frozen=True)
class Identity:
    """Application id, recording id, name and properties of one recording."""

    application_id: str
    recording_id: str
    name: str
    properties: dict[str, Any] = field(default_factory=dict)
    sweep: bool = False  #: a job of a multirun (its layout has room for the sweep's curves)


def sweep_overrides(sweep_dir: Path) -> list[str]:
    """The multirun's own command-line overrides (``multirun.yaml``), or [] if unreadable.

    Read as plain YAML (libyaml's loader where installed): every job of a sweep reads it
    for its recording's name, and a DictConfig of the whole file took ~0.1 s per job."""
    try:
        import yaml

        loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
        with open(sweep_dir / "multirun.yaml", encoding="utf-8") as f:
            return [str(o) for o in yaml.load(f, Loader=loader)["hydra"]["overrides"]["task"]]
    except Exception:  # noqa: BLE001  (a name is a convenience; never fail a run for it)
        return []


def job_name(overrides: str, common: Sequence[str] = ()) -> str:
    """The overrides of a job that say what it computed: plumbing and the sweep's shared ones removed."""
    keep = [o for o in overrides.split() if not o.startswith(_PLUMBING) and o not in common]
    return " ".join(keep)


def sweep_application_id(sweep_dir: Path, *, summary: bool = False) -> str:
    """The application id shared by a sweep's jobs, or (``summary=True``) that of its ``sweep.rrd``."""
    return f"dynobs sweep {Path(sweep_dir).name}" + (" summary" if summary else "")  # ASCII: Rerun rewrites others


def run_identity(run_dir: Path, task: str, solver: str | None = None) -> Identity:
    """Identity of the recording of the run in ``run_dir`` (reads its ``row.json`` if present).

    A run whose parent directory holds Hydra's ``multirun.yaml`` is a job of a
    sweep: it takes the sweep's application id and is named by its own overrides.
    """
    run_dir = Path(run_dir)
    row: dict[str, Any] = {}
    try:
        row = json.loads((run_dir / "row.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        log.debug("no readable row.json in %s; the recording is named after the directory", run_dir)
    overrides = str(row.get("overrides") or "")
    props = {"run_dir": str(run_dir), "task": task, "overrides": overrides, "solver": solver or row.get("solver")}
    props = {k: v for k, v in props.items() if v}
    rid = str(row.get("run_id") or run_dir.name)
    if (run_dir.parent / "multirun.yaml").exists():
        name = job_name(overrides, sweep_overrides(run_dir.parent)) or run_dir.name
        return Identity(sweep_application_id(run_dir.parent), rid, name, props, sweep=True)
    app = f"dynobs {task}" + (f" {solver}" if task == "observer" and solver else "")
    return Identity(app, rid, run_dir.name, props)


def fmt(v: Any) -> str:
    """A metric value for a table: 4 significant digits, integers as they are."""
    if isinstance(v, (bool, np.bool_)):
        return str(bool(v))
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return "–" if not np.isfinite(v) else f"{v:.4g}"
    return str(v)


def escape_cell(text: str) -> str:
    """``text`` for a cell of a Markdown table: ``|`` escaped (GFM), line breaks as spaces."""
    return str(text).replace("\\|", "|").replace("|", "\\|").replace("\n", " ")


def metrics_table(rows: Sequence[tuple[str, Any]], *, header: tuple[str, str] = ("", "")) -> str:
    """A two-column markdown table from (label, value) pairs (values formatted by :func:`fmt`)."""
    lines = [f"| {header[0]} | {header[1]} |", "|:--|--:|"]
    lines += [f"| {escape_cell(label)} | {escape_cell(fmt(v))} |" for label, v in rows]
    return "\n".join(lines)


def _has_value(v: Any) -> bool:
    return v is not None and not (isinstance(v, (float, np.floating)) and not np.isfinite(v))


def all_metrics_table(metrics: Mapping[str, Any]) -> str:
    """Every metric of a run with a value, by key; those without one (None: it does not apply, e.g. FIT y₂₀ at
    k < 20; NaN or inf) named in a line below the table."""
    table = metrics_table(sorted((k, v) for k, v in metrics.items() if _has_value(v)), header=("metric", "value"))
    none = sorted(k for k, v in metrics.items() if not _has_value(v))
    return table + (f"\n\nWithout a value (not applicable, NaN or infinite): {', '.join(none)}." if none else "")


def axis_note(timeline: str) -> str:
    """What the x axis of a series view reads, in flow units: ``"x: t"`` or ``"x: 10 t"`` (timeline ``t×10``)."""
    factor = timeline.partition("×")[2]
    return f"x: {factor} t" if factor else "x: t"


def series_view(name: str, entities: Sequence[str], t_range: tuple[int, int], *, timeline: str,
                legend: bool = True, y_range: tuple[float, float] | None = None) -> rrb.TimeSeriesView:
    """A TimeSeriesView of exactly ``entities``, opening on the whole record ``t_range`` (indices).

    Its name ends with what the x axis reads (:func:`axis_note`), since the viewer labels
    a sequence timeline by its indices; ``y_range`` fixes the y axis (e.g. to the
    simulation's range when an estimator's start-up would flatten every curve).
    """
    return rrb.TimeSeriesView(
        origin="/", contents=["/" + e.strip("/") for e in entities], name=f"{name} · {axis_note(timeline)}",
        axis_x=rrb.TimeAxis(view_range=time_range(*t_range)),
        axis_y=None if y_range is None else rrb.ScalarAxis(range=tuple(float(v) for v in y_range)),
        plot_legend=rrb.PlotLegend(corner="RightTop" if legend else None, visible=legend),
    )


def time_range(lo: int, hi: int) -> rrb.TimeRange:
    """An absolute range of a sequence timeline."""
    return rrb.TimeRange(start=rrb.TimeRangeBoundary.absolute(seq=int(lo)),
                         end=rrb.TimeRangeBoundary.absolute(seq=int(hi)))


def pinned(timeline: str, n: int) -> rrb.VisibleTimeRange:
    """A visible time range holding only index ``n``: a 2-D view that always shows that instant."""
    at = rrb.TimeRangeBoundary.absolute(seq=int(n))
    return rrb.VisibleTimeRange(timeline, start=at, end=at)


def panels(*, timeline: str | None, fps: float | None = None, sources: bool = False) -> list:
    """Panel states: the views get the screen; the time panel collapsed (hidden without time).

    ``sources=True`` keeps the left panel open, for a sweep's list of recordings.
    """
    time_panel = (rrb.TimePanel(state="hidden") if timeline is None
                  else rrb.TimePanel(state="collapsed", timeline=timeline, fps=fps, play_state="paused"))
    return [time_panel, rrb.BlueprintPanel(state="expanded" if sources else "collapsed"),
            rrb.SelectionPanel(state="collapsed")]


def playback_fps(n_lo: int, n_hi: int, seconds: float = 20.0) -> float:
    """Frames per second (one index per frame) that play the record in about ``seconds``."""
    return max(1.0, (n_hi - n_lo) / seconds)
