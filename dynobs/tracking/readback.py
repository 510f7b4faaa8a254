"""Reading a Rerun recording back (Rerun 0.41), for tests and tools.

``rr.dataframe`` is gone in Rerun 0.41; the supported reader is
:class:`rerun.chunk.RrdReader`, which lists the stores of a file
(``recordings()``, ``blueprints()``) and streams their chunks
(:class:`rerun.chunk.Chunk`: ``entity_path``, ``is_static``, ``timeline_names``,
``to_record_batch()``). Written by :mod:`dynobs.tracking.rerun`.
"""

from __future__ import annotations

import logging
import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
from rerun.chunk import RrdReader

log = logging.getLogger(__name__)

RANGE_ARCHETYPE = "DisplayRange"  #: component group holding the colour / axis range of what is drawn


@dataclass(frozen=True)
class RecordingInfo:
    """What :func:`read_recording_info` found in an .rrd file.

    Attributes
    ----------
    application_id, recording_id : str
    name : str or None
        The recording name shown by the viewer.
    rows : dict of str to int
        As :func:`read_recording`.
    timelines : dict of str to str
        Timeline name -> ``"sequence"``, ``"duration"`` or ``"timestamp"``.
    time_range : dict of str to (int, int)
        Timeline name -> (first, last) index logged on it.
    ranges : dict of str to list of (float, float, str)
        Entity -> the distinct ``DisplayRange`` (vmin, vmax, colormap or axis) logged on it.
    properties : dict of str to object
        The ``run`` properties (:class:`RunRecording` ``properties``).
    view_names : list of str or None
        Names of the views and containers of the active (last stored) blueprint;
        None for one without a name.
    """

    application_id: str
    recording_id: str
    name: str | None
    rows: dict[str, int]
    timelines: dict[str, str]
    time_range: dict[str, tuple[int, int]]
    ranges: dict[str, list[tuple[float, float, str]]] = field(default_factory=dict)
    properties: dict[str, Any] = field(default_factory=dict)
    view_names: list[str | None] = field(default_factory=list)


def _kind(arrow_type: pa.DataType) -> str:
    if pa.types.is_timestamp(arrow_type):
        return "timestamp"
    if pa.types.is_duration(arrow_type):
        return "duration"
    return "sequence"


def _first(batch: pa.RecordBatch, column: str) -> list[Any]:
    """The first element of each row of a list column (None for empty rows)."""
    return [v[0] if v else None for v in batch.column(column).to_pylist()]


def read_recording_info(path: Path | str) -> RecordingInfo:
    """Read an .rrd file back with Rerun's own reader: ids, rows, timelines, ranges, layout.

    Parameters
    ----------
    path : Path or str
        An .rrd file: a closed one, or the ``.partial`` file left by a ``with``
        block that raised.

    Returns
    -------
    RecordingInfo
        Of the first recording store of the file.

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    ValueError
        If ``path`` is not a readable Rerun recording: not an RRD file (e.g.
        random bytes), truncated, or holding no recording store.

    Notes
    -----
    Chunks are streamed; an entity's rows may be spread over chunks. A file
    without a footer (the writer was killed) is still read; Rerun's warning
    about it is logged rather than raised.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no Rerun recording at {str(path)!r}")
    times: dict[str, list[np.ndarray]] = {}
    static: set[str] = set()
    kinds: dict[str, str] = {}
    bounds: dict[str, tuple[int, int]] = {}
    ranges: dict[str, set[tuple[float, float, str]]] = {}
    props: dict[str, Any] = {}
    names: list[str] = []
    name = None
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            reader = RrdReader(path)
            recordings = reader.recordings()
            if not recordings:
                n_bp = len(reader.blueprints())
                raise ValueError(f"{str(path)!r} holds no Rerun recording store (only {n_bp} blueprint store(s))")
            store = recordings[0]
            for chunk in reader.stream(store=store):
                entity = chunk.entity_path.lstrip("/")
                batch = chunk.to_record_batch()
                if entity.startswith("__properties"):
                    cols = [c for c in batch.schema.names if not c.startswith("rerun.")]
                    for c in cols:
                        value = _first(batch, c)[0]
                        if c == "RecordingInfo:name":
                            name = value
                        elif entity == "__properties/run":
                            props[c] = value
                    continue
                if entity.startswith("__"):
                    continue
                if f"{RANGE_ARCHETYPE}:vmin" in batch.schema.names:
                    ranges.setdefault(entity, set()).update(zip(
                        _first(batch, f"{RANGE_ARCHETYPE}:vmin"), _first(batch, f"{RANGE_ARCHETYPE}:vmax"),
                        _first(batch, f"{RANGE_ARCHETYPE}:colormap")))
                if chunk.is_static:
                    static.add(entity)
                    continue
                for timeline in chunk.timeline_names:
                    column = batch.column(timeline)
                    kinds[timeline] = _kind(column.type)
                    ints = np.asarray(column.cast(pa.int64()))
                    lo, hi = bounds.get(timeline, (ints.min(), ints.max()))
                    bounds[timeline] = (int(min(lo, ints.min())), int(max(hi, ints.max())))
                times.setdefault(entity, []).append(np.asarray(batch.column(chunk.timeline_names[0]).cast(pa.int64())))
            for bp in reader.blueprints()[-1:]:  # the last one sent is the active layout
                for chunk in reader.stream(store=bp):
                    batch = chunk.to_record_batch()
                    kind = next((k for k in ("ViewBlueprint", "ContainerBlueprint")
                                 if f"{k}:class_identifier" in batch.schema.names
                                 or f"{k}:container_kind" in batch.schema.names), None)
                    if kind is not None:  # an unnamed view or container reads as None
                        col = f"{kind}:display_name"
                        names += _first(batch, col) if col in batch.schema.names else [None] * batch.num_rows
    except RuntimeError as err:  # what rerun_bindings raises for a malformed file
        raise ValueError(f"{str(path)!r} is not a valid Rerun recording (.rrd): {err}") from err
    for w in caught:
        log.warning("reading %s: %s", path, w.message)
    rows = {entity: int(np.unique(np.concatenate(chunks)).size) for entity, chunks in times.items()}
    rows.update({entity: 1 for entity in static if entity not in rows})
    return RecordingInfo(
        application_id=store.application_id, recording_id=store.recording_id, name=name,
        rows=dict(sorted(rows.items())), timelines=kinds, time_range=bounds,
        ranges={e: sorted(r) for e, r in sorted(ranges.items())}, properties=props, view_names=names,
    )


def read_texts(path: Path | str) -> dict[str, str]:
    """The text documents (``TextDocument``, e.g. the metrics tables) of an .rrd file: entity -> text.

    Raises
    ------
    FileNotFoundError, ValueError
        As :func:`read_recording_info`.
    """
    read_recording_info(path)  # the same checks and errors
    out: dict[str, str] = {}
    reader = RrdReader(Path(path))
    for chunk in reader.stream(store=reader.recordings()[0]):
        batch = chunk.to_record_batch()
        if "TextDocument:text" in batch.schema.names:
            texts = [t for t in _first(batch, "TextDocument:text") if t is not None]
            if texts:
                out[chunk.entity_path.lstrip("/")] = str(texts[-1])
    return out


def markdown_rows(text: str) -> list[list[str]]:
    """The body rows of the Markdown tables in ``text``, split into cells (``\\|`` is a ``|`` inside a cell).

    The header row and the alignment row of each table are left out.
    """
    def align(line: str) -> bool:
        return line.lstrip().startswith("|") and "-" in line and set(line.replace("|", "").strip()) <= set(":- ")

    rows: list[list[str]] = []
    lines = text.splitlines()
    for i, line in enumerate(lines):
        if not line.lstrip().startswith("|") or align(line) or (i + 1 < len(lines) and align(lines[i + 1])):
            continue  # not a table, an alignment row, or the header above one
        rows.append([c.strip().replace("\\|", "|") for c in re.split(r"(?<!\\)\|", line.strip())[1:-1]])
    return rows


def read_recording(path: Path | str) -> dict[str, int]:
    """Count what an .rrd file holds, per entity, with Rerun's own reader.

    Returns
    -------
    dict of str to int
        ``{entity_path: n_rows}``, sorted by path, for every entity of the
        first recording store (Rerun's reserved ``__properties`` excluded).
        Paths are as logged, without the leading ``/`` (``"signals/s"``).
        ``n_rows`` is the number of distinct times at which the entity was
        logged, or 1 for an entity that holds only static data. (A series with
        a static style counts its times; a style is not a row.)

    Raises
    ------
    FileNotFoundError, ValueError
        As :func:`read_recording_info`.
    """
    return read_recording_info(path).rows
