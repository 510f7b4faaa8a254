"""Rerun recordings of a run: the only module of dynobs that logs.

A run writes one headless Rerun recording (``run.rrd``, no viewer) through a
:class:`RunRecording`, which owns its own :class:`rerun.RecordingStream` (no
global recording is ever created). Open it afterwards with ``rerun run.rrd``.

Conventions
-----------
- Entity paths are ``stage/quantity`` (``signals/s``, ``observer/energy/true``,
  ``pod/eigenvalues``, ``pod/modes/0``).
- Time-dependent data lives on one timeline, ``"t"`` (:data:`TIMELINE`), the
  simulation time. It is a Rerun *duration* timeline whose unit, the second,
  stands for one unit of the flow's (non-dimensional) time: the viewer then
  shows ``t`` as a continuous axis with readable tick labels (``12.5s`` means
  t = 12.5), which a sequence timeline of step numbers would not. Times are
  stored as integer nanoseconds, rounded to nearest (``np.rint(t * 1e9)``), so
  any dt >= 1e-9 is represented exactly enough; |t| must stay below 9e9.
- Nothing is logged with the wall-clock ``log_time`` timeline: every temporal
  row is sent with :func:`rerun.RecordingStream.send_columns`, so a recording
  depends only on the data.
- Every call is made in Rerun's strict mode: a malformed batch raises instead
  of becoming a ``RerunWarning`` and silently missing data.

Reading back (Rerun 0.41): ``rr.dataframe`` is gone; the supported reader is
:class:`rerun.chunk.RrdReader`, which lists the stores of a file
(``recordings()``, ``blueprints()``) and streams their chunks
(:class:`rerun.chunk.Chunk`: ``entity_path``, ``is_static``, ``timeline_names``,
``to_record_batch()``). :func:`read_recording` builds on it.
"""

from __future__ import annotations

import logging
import os
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING

import numpy as np
import pyarrow as pa
import rerun as rr
import rerun.blueprint as rrb
from rerun.chunk import RrdReader

if TYPE_CHECKING:
    from rerun.blueprint.api import BlueprintLike

log = logging.getLogger(__name__)

TIMELINE = "t"  #: name of the simulation-time timeline (a duration timeline, 1 s = 1 time unit)
PARTIAL_SUFFIX = ".partial"  #: appended to the file name while a recording is being written
_MAX_ABS_TIME = 9.0e9  # seconds; int64 nanoseconds overflow at ~9.22e9
_BAND_ASPECT = 8  # a 1-D field of nx points becomes a band of max(1, nx // 8) rows
_NAN_RGB = (128, 128, 128)  # colour of NaN pixels


def _check_entity(entity: str) -> str:
    """Return ``entity`` if it is a usable entity path, else raise ``ValueError``."""
    if not isinstance(entity, str) or not entity.strip("/ "):
        raise ValueError(f"entity must be a non-empty path such as 'observer/energy'; got {entity!r}")
    if entity.lstrip("/").startswith("__"):
        raise ValueError(f"entity paths starting with '__' are reserved by Rerun; got {entity!r}")
    return entity


def _time_column(t: np.ndarray) -> rr.TimeColumn:
    """Simulation times (in flow time units) as a duration column on :data:`TIMELINE`.

    Rounds to the nearest nanosecond (Rerun's own float conversion truncates,
    which turns t = 0.3 into 0.299999999).
    """
    ns = np.rint(np.asarray(t, dtype=np.float64) * 1e9).astype(np.int64)
    return rr.TimeColumn(TIMELINE, duration=ns.astype("timedelta64[ns]"))


def _check_time(name: str, t: np.ndarray, entity: str) -> None:
    if not np.all(np.isfinite(t)):
        n_bad = np.count_nonzero(~np.isfinite(t))
        raise ValueError(f"{name} for entity {entity!r} must be finite; got {n_bad} non-finite value(s)")
    if t.size and np.max(np.abs(t)) >= _MAX_ABS_TIME:
        raise ValueError(
            f"{name} for entity {entity!r} must satisfy |t| < {_MAX_ABS_TIME:g} (int64 nanoseconds); "
            f"got max |t| = {np.max(np.abs(t)):g}"
        )


def _to_rgb(field: np.ndarray, cmap: str, symmetric: bool) -> np.ndarray:
    """Map a real 2-D array to uint8 RGB through a matplotlib colormap.

    Colour limits are the finite extrema, or ``±max|field|`` if ``symmetric``;
    a constant or all-NaN field gets limits that avoid a division by zero.
    NaN pixels are grey. Row 0 of the result is the *last* row of ``field``, so
    that y (the row index) increases upward in the viewer.
    """
    import matplotlib  # noqa: PLC0415  (only the colormap registry: no pyplot, no backend)

    try:
        colormap = matplotlib.colormaps[cmap]
    except KeyError:
        raise ValueError(
            f"cmap={cmap!r} is not a matplotlib colormap name; use e.g. 'RdBu_r' (signed fields) or 'viridis'"
        ) from None
    colormap = colormap.with_extremes(bad=tuple(c / 255 for c in _NAN_RGB))
    finite = field[np.isfinite(field)]
    if symmetric:
        vmax = float(np.max(np.abs(finite))) if finite.size else 0.0
        vmax = vmax if vmax > 0 else 1.0
        vmin = -vmax
    else:
        vmin, vmax = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
        if vmax <= vmin:
            vmin, vmax = vmin - 0.5, vmin + 0.5
    with np.errstate(invalid="ignore"):  # NaN stays NaN and becomes the "bad" colour
        scaled = (field - vmin) / (vmax - vmin)
    rgba = colormap(scaled, bytes=True)
    return np.ascontiguousarray(rgba[::-1, :, :3])


class RunRecording:
    """Headless Rerun recording of one run, written to an .rrd file (no viewer).

    Data is streamed to ``<path>.partial`` (e.g. ``run.rrd.partial``) while the
    run goes on; :meth:`close` flushes it, writes the file footer and renames
    it atomically (:func:`os.replace`) to ``path``. A run that is killed, or
    that leaves the ``with`` block by an exception, therefore never leaves a
    half-written ``path``: on an exception the recording is still flushed and
    closed, everything logged so far is kept in ``<path>.partial`` (readable
    with :func:`read_recording` or ``rerun run.rrd.partial``), ``path`` is not
    created and the exception propagates. An existing ``path`` is overwritten
    by a successful :meth:`close`.

    Parameters
    ----------
    path : Path or str
        Final file name; must end in ``.rrd``; its directory must exist.
    application_id : str, default "dynobs"
        Rerun application id (the viewer groups recordings and blueprints by it).
    recording_id : str or None
        Rerun recording id; a random one if None. Give the run's name to make
        recordings of the same run merge in the viewer.

    Attributes
    ----------
    path : Path
        Final file name.
    partial_path : Path
        File written until :meth:`close`.
    stream : rerun.RecordingStream
        The underlying stream, for anything the methods below do not cover.

    Raises
    ------
    ValueError
        If ``path`` does not end in ``.rrd``.
    FileNotFoundError
        If the directory of ``path`` does not exist.

    Notes
    -----
    All time-dependent data goes on the duration timeline :data:`TIMELINE`
    (1 s in the viewer = 1 unit of simulation time); see the module docstring.

    Examples
    --------
    >>> with RunRecording(run_dir / "run.rrd") as rec:          # doctest: +SKIP
    ...     rec.log_series("signals/s", t, s)
    ...     rec.log_bar_chart("pod/eigenvalues", lam)
    ...     rec.send_blueprint(default_blueprint({"signals": ["signals/s"]}, [], ["pod/eigenvalues"]))
    """

    def __init__(
        self,
        path: Path | str,
        *,
        application_id: str = "dynobs",
        recording_id: str | None = None,
    ) -> None:
        path = Path(path)
        if path.suffix != ".rrd":
            raise ValueError(f"a Rerun recording must be saved to a '.rrd' file; got path={str(path)!r}")
        if not path.parent.is_dir():
            raise FileNotFoundError(f"directory of the recording does not exist: {str(path.parent)!r}")
        self.path = path
        self.partial_path = path.with_name(path.name + PARTIAL_SUFFIX)
        self.stream = rr.RecordingStream(application_id, recording_id=recording_id)
        self.stream.save(self.partial_path)
        self._closed = False
        log.debug("recording %s started (writing %s)", path, self.partial_path)

    # -- life cycle ---------------------------------------------------------------------------------------

    def __enter__(self) -> RunRecording:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc_type is None:
            self.close()
        else:
            self._shutdown()
            log.warning(
                "run failed (%s); recording kept, incomplete, at %s and not renamed to %s",
                exc_type.__name__,
                self.partial_path,
                self.path,
            )

    def _shutdown(self) -> None:
        """Flush and close the file sink (idempotent); the file keeps its partial name."""
        if not self._closed:
            self._closed = True
            self.stream.flush()
            self.stream.disconnect()  # closes the file sink, which writes the RRD footer

    def close(self) -> Path:
        """Flush the recording, close the file and move it to its final name.

        Calling it again is a no-op that returns the same path.

        Returns
        -------
        Path
            ``self.path``, which now holds a complete recording.

        Raises
        ------
        RuntimeError
            If the recording was already shut down by a failed ``with`` block.
        """
        if self._closed:
            if self.path.exists() and not self.partial_path.exists():
                return self.path
            raise RuntimeError(f"recording {self.path} was aborted; its data is in {self.partial_path}")
        self._shutdown()
        os.replace(self.partial_path, self.path)
        log.info("recording written: %s (%.1f kB)", self.path, self.path.stat().st_size / 1e3)
        return self.path

    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError(f"recording {self.path} is closed; log before RunRecording.close()")

    # -- logging ------------------------------------------------------------------------------------------

    def log_series(self, entity: str, t: np.ndarray, values: np.ndarray) -> None:
        """Log a scalar time series in one batch (:func:`rerun.RecordingStream.send_columns`).

        Parameters
        ----------
        entity : str
            Entity path, e.g. ``"observer/energy/true"``.
        t : ndarray, shape (n_time,)
            Simulation times (finite, in flow time units); need not be sorted.
        values : ndarray, shape (n_time,)
            Real values. Non-finite samples (NaN, ±inf) are skipped, so a plot
            shows a gap rather than a spike; if none is finite nothing is logged.

        Raises
        ------
        ValueError
            If ``t`` or ``values`` is not 1-D, their lengths differ, ``values``
            is complex, or ``t`` is not finite.
        RuntimeError
            If the recording is closed.

        Notes
        -----
        One call adds one row per finite sample on :data:`TIMELINE`. Repeated
        calls on the same entity append (e.g. chunk by chunk during a run).
        """
        self._check_open()
        _check_entity(entity)
        if np.iscomplexobj(values) or np.iscomplexobj(t):
            raise ValueError(f"log_series({entity!r}): t and values must be real; log .real/.imag/abs() separately")
        t = np.asarray(t, dtype=np.float64)
        values = np.asarray(values, dtype=np.float64)
        if t.ndim != 1 or values.ndim != 1 or t.shape != values.shape:
            raise ValueError(
                f"log_series({entity!r}): t and values must be 1-D arrays of equal length (n_time,); "
                f"got t.shape={t.shape}, values.shape={values.shape}"
            )
        _check_time("t", t, entity)
        keep = np.isfinite(values)
        if not keep.any():
            log.debug("log_series(%r): no finite sample among %d; nothing logged", entity, values.size)
            return
        self.stream.send_columns(
            entity,
            indexes=[_time_column(t[keep])],
            columns=rr.Scalars.columns(scalars=values[keep]),
            strict=True,
        )

    def log_series_style(
        self,
        entity: str,
        *,
        name: str | None = None,
        color: tuple[int, int, int] | None = None,
    ) -> None:
        """Set the static line style (legend name, colour) of a time series entity.

        Parameters
        ----------
        entity : str
            Entity path of the series.
        name : str or None
            Legend label (default in the viewer: the last path component).
        color : (int, int, int) or None
            RGB colour, each channel in 0..255.

        Raises
        ------
        ValueError
            If both ``name`` and ``color`` are None, or ``color`` is not three
            integers in 0..255.
        RuntimeError
            If the recording is closed.
        """
        self._check_open()
        _check_entity(entity)
        if name is None and color is None:
            raise ValueError(f"log_series_style({entity!r}): give a name, a color, or both")
        colors = None
        if color is not None:
            rgb = np.asarray(color)
            if rgb.shape != (3,) or not np.issubdtype(rgb.dtype, np.integer) or rgb.min() < 0 or rgb.max() > 255:
                raise ValueError(
                    f"log_series_style({entity!r}): color must be three integers in 0..255 (R, G, B); got {color!r}"
                )
            colors = [[int(c) for c in rgb]]
        self.stream.log(entity, rr.SeriesLines(names=name, colors=colors), static=True, strict=True)

    def log_bar_chart(self, entity: str, values: np.ndarray) -> None:
        """Log a static bar chart, e.g. the POD eigenvalues ``"pod/eigenvalues"``.

        Parameters
        ----------
        entity : str
            Entity path.
        values : ndarray, shape (n,)
            Finite real bar heights, bar i at abscissa i.

        Raises
        ------
        ValueError
            If ``values`` is not a non-empty 1-D array of finite real numbers.
        RuntimeError
            If the recording is closed.
        """
        self._check_open()
        _check_entity(entity)
        if np.iscomplexobj(values):
            raise ValueError(f"log_bar_chart({entity!r}): values must be real")
        values = np.asarray(values, dtype=np.float64)
        if values.ndim != 1 or values.size == 0:
            raise ValueError(
                f"log_bar_chart({entity!r}): values must be a non-empty 1-D array; got shape {values.shape}"
            )
        if not np.all(np.isfinite(values)):
            n_bad = np.count_nonzero(~np.isfinite(values))
            raise ValueError(f"log_bar_chart({entity!r}): values must be finite; got {n_bad} non-finite value(s)")
        self.stream.log(entity, rr.BarChart(values), static=True, strict=True)

    def log_image(
        self,
        entity: str,
        image: np.ndarray,
        *,
        t: float | None = None,
        cmap: str = "RdBu_r",
        symmetric: bool = True,
    ) -> None:
        """Log a real field as a colour image, static or at simulation time ``t``.

        Parameters
        ----------
        entity : str
            Entity path, e.g. ``"pod/modes/0"`` or ``"observer/field/estimated"``.
        image : ndarray, shape (ny, nx) or (nx,)
            Real field; row j is at height y_j, and y increases upward in the
            viewer (the rows are flipped). A 1-D field along x (the
            Ginzburg–Landau case) is drawn as a horizontal colour band of
            ``max(1, nx // 8)`` identical rows, so it sits in the same
            Spatial2DView grid as the 2-D fields and is visible there. NaN
            pixels are grey.
        t : float or None
            Simulation time; None logs a static image (e.g. a POD mode). Images
            logged on one entity at several times form a movie on :data:`TIMELINE`.
        cmap : str, default "RdBu_r"
            Matplotlib colormap name.
        symmetric : bool, default True
            Colour limits ``±max|image|`` (zero is the colormap's centre; the
            right choice for perturbation fields and modes); else the min and max.

        Raises
        ------
        ValueError
            If ``image`` is not a real 1-D or 2-D array with at least one
            element, ``cmap`` is unknown, or ``t`` is not finite.
        RuntimeError
            If the recording is closed.

        Notes
        -----
        The colour limits are computed per image, so colours compare within one
        image, not across images or times. Images are stored as uint8 RGB
        (3 bytes per pixel before the file's LZ4 compression).
        """
        self._check_open()
        _check_entity(entity)
        if np.iscomplexobj(image):
            raise ValueError(f"log_image({entity!r}): image must be real; log .real, .imag or abs() of it")
        field = np.asarray(image, dtype=np.float64)
        if field.ndim == 1:
            field = np.broadcast_to(field, (max(1, field.size // _BAND_ASPECT), field.size))
        if field.ndim != 2 or field.size == 0:
            raise ValueError(
                f"log_image({entity!r}): image must be a non-empty real array of shape (ny, nx) or (nx,); "
                f"got shape {np.shape(image)}"
            )
        rgb = _to_rgb(field, cmap, symmetric)
        height, width = rgb.shape[:2]
        # Explicit format: rr.Image(array) squeezes unit dimensions, which misreads a (1, nx, 3) image.
        fmt = rr.components.ImageFormat(width=width, height=height, color_model="RGB", channel_datatype="U8")
        if t is None:
            self.stream.log(entity, rr.Image.from_fields(buffer=rgb.tobytes(), format=fmt), static=True, strict=True)
            return
        t_arr = np.array([t], dtype=np.float64)
        _check_time("t", t_arr, entity)
        self.stream.send_columns(
            entity,
            indexes=[_time_column(t_arr)],
            columns=rr.Image.columns(buffer=[rgb.tobytes()], format=[fmt]),
            strict=True,
        )

    def log_text(self, entity: str, text: str) -> None:
        """Log a static markdown document, e.g. the metrics table ``"metrics"``.

        Parameters
        ----------
        entity : str
            Entity path.
        text : str
            Markdown text.

        Raises
        ------
        TypeError
            If ``text`` is not a str.
        RuntimeError
            If the recording is closed.
        """
        self._check_open()
        _check_entity(entity)
        if not isinstance(text, str):
            raise TypeError(f"log_text({entity!r}): text must be a str; got {type(text).__name__}")
        self.stream.log(entity, rr.TextDocument(text, media_type=rr.MediaType.MARKDOWN), static=True, strict=True)

    def send_blueprint(self, blueprint: BlueprintLike) -> None:
        """Store a viewer layout in the file (active and default for the application id).

        Parameters
        ----------
        blueprint : rerun.blueprint.Blueprint or a view/container
            E.g. from :func:`default_blueprint`.

        Raises
        ------
        RuntimeError
            If the recording is closed.
        """
        self._check_open()
        self.stream.send_blueprint(blueprint, make_active=True, make_default=True)


def _entity_expr(entity: str) -> str:
    return "/" + _check_entity(entity).strip("/")


def default_blueprint(
    series_groups: Mapping[str, Sequence[str]],
    image_entities: Sequence[str],
    bar_entities: Sequence[str],
    *,
    text_entities: Sequence[str] | None = None,
    image_columns: int = 2,
) -> rrb.Blueprint:
    """A layout for a run: time series on the left; images, bar charts and text on the right.

    Parameters
    ----------
    series_groups : mapping of str to sequence of str
        One TimeSeriesView per item, titled by the key and showing exactly the
        listed entities, e.g. ``{"signals": ["signals/s"], "energy":
        ["observer/energy/true", "observer/energy/estimated"]}``. Stacked in a
        column, in the mapping's order.
    image_entities : sequence of str
        One Spatial2DView per image entity, in a grid of ``image_columns``.
    bar_entities : sequence of str
        One BarChartView per entity (e.g. ``["pod/eigenvalues"]``).
    text_entities : sequence of str or None
        One TextDocumentView per entity; None (default) gives one
        TextDocumentView over the whole recording; ``[]`` gives none.
    image_columns : int, default 2
        Number of columns of the image grid.

    Returns
    -------
    rerun.blueprint.Blueprint
        To be passed to :meth:`RunRecording.send_blueprint`.

    Raises
    ------
    ValueError
        If a group has an empty name or no entity, an entity path is empty,
        ``image_columns < 1``, or there is nothing to show at all.
    """
    if image_columns < 1:
        raise ValueError(f"image_columns must be >= 1; got {image_columns}")
    series_views = []
    for group, entities in series_groups.items():
        if not isinstance(group, str) or not group:
            raise ValueError(f"series_groups keys must be non-empty view names; got {group!r}")
        if isinstance(entities, str) or len(entities) == 0:
            raise ValueError(
                f"series_groups[{group!r}] must be a non-empty list of entity paths; got {entities!r}"
            )
        series_views.append(
            rrb.TimeSeriesView(origin="/", contents=[_entity_expr(e) for e in entities], name=group)
        )
    image_views = [rrb.Spatial2DView(origin=_entity_expr(e), name=e.strip("/")) for e in image_entities]
    bar_views = [rrb.BarChartView(origin=_entity_expr(e), name=e.strip("/")) for e in bar_entities]
    if text_entities is None:
        text_views = [rrb.TextDocumentView(origin="/", contents="/**", name="text")]
    else:
        text_views = [rrb.TextDocumentView(origin=_entity_expr(e), name=e.strip("/")) for e in text_entities]

    right: list[rrb.Container | rrb.View] = []
    if image_views:
        right.append(rrb.Grid(*image_views, grid_columns=min(image_columns, len(image_views)), name="fields"))
    if bar_views or text_views:
        right.append(rrb.Horizontal(*bar_views, *text_views))
    columns: list[rrb.Container | rrb.View] = []
    if series_views:
        columns.append(rrb.Vertical(*series_views, name="time series"))
    if right:
        columns.append(rrb.Vertical(*right, row_shares=[2, 1] if len(right) == 2 else None))
    if not columns:
        raise ValueError("default_blueprint: nothing to show; give series_groups, image_entities or bar_entities")
    return rrb.Blueprint(rrb.Horizontal(*columns), collapse_panels=False)


def read_recording(path: Path | str) -> dict[str, int]:
    """Count what an .rrd file holds, per entity, with Rerun's own reader.

    Parameters
    ----------
    path : Path or str
        An .rrd file: a closed one, or the ``.partial`` file left by a ``with``
        block that raised (a file cut short by a killed process raises ``ValueError``).

    Returns
    -------
    dict of str to int
        ``{entity_path: n_rows}``, sorted by path, for every entity of the
        first recording store (Rerun's reserved ``__properties`` excluded).
        Paths are as logged, without the leading ``/`` (``"signals/s"``).
        ``n_rows`` is the number of distinct times on :data:`TIMELINE` at which
        the entity was logged, or 1 for an entity that holds only static data.
        (A series with a static style counts its times; a style is not a row.)

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    ValueError
        If ``path`` is not a readable Rerun recording: not an RRD file (e.g.
        random bytes), truncated, or holding no recording store.

    Notes
    -----
    Rerun 0.41 reads files through :class:`rerun.chunk.RrdReader`
    (``rr.dataframe`` no longer exists). Chunks are streamed and only their
    time columns are inspected; an entity's rows may be spread over chunks.
    A file without a footer (the writer was killed) is still read; Rerun's
    warning about it is logged rather than raised.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no Rerun recording at {str(path)!r}")
    times: dict[str, list[np.ndarray]] = {}
    static: set[str] = set()
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            reader = RrdReader(path)
            recordings = reader.recordings()
            if not recordings:
                n_bp = len(reader.blueprints())
                raise ValueError(f"{str(path)!r} holds no Rerun recording store (only {n_bp} blueprint store(s))")
            for chunk in reader.stream(store=recordings[0]):
                entity = chunk.entity_path.lstrip("/")
                if entity.startswith("__"):
                    continue
                if chunk.is_static:
                    static.add(entity)
                    continue
                names = chunk.timeline_names
                timeline = TIMELINE if TIMELINE in names else names[0]
                column = chunk.to_record_batch().column(timeline)
                times.setdefault(entity, []).append(np.asarray(column.cast(pa.int64())))
    except RuntimeError as err:  # what rerun_bindings raises for a malformed file
        raise ValueError(f"{str(path)!r} is not a valid Rerun recording (.rrd): {err}") from err
    for w in caught:
        log.warning("reading %s: %s", path, w.message)
    counts = {entity: int(np.unique(np.concatenate(chunks)).size) for entity, chunks in times.items()}
    counts.update({entity: 1 for entity in static if entity not in counts})
    return dict(sorted(counts.items()))
