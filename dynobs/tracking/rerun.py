"""Rerun recordings of a run: the only module of dynobs that writes Rerun data.

A run writes one headless Rerun recording (``run.rrd``, no viewer) through a
:class:`RunRecording`, which owns its own :class:`rerun.RecordingStream` (no
global recording is ever created). Open it afterwards with ``rerun run.rrd``.

The time axis
-------------
Rerun 0.41 has three kinds of timeline: *sequence* (int64, drawn as plain
integers, ``#1 100``), *duration* and *timestamp* (int64 nanoseconds, drawn as
clock times: t = 1100 on a duration timeline reads "+18m 20s", and playing it
back takes 18 real minutes). The flow's time is non-dimensional, so a clock is
wrong twice over; dynobs uses a **sequence** timeline in flow time units. A
sequence holds integers, so a recording has a *time quantum* q, a power of ten
(:func:`time_quantum`): the timeline stores t / q and is named for it, ``"t"``
when q = 1 (the boundary layer, Δt = 5) and ``"t×10"`` when q = 0.1 (the
Ginzburg–Landau runs, Δt = 0.5), so the axis reads t or 10 t, exactly, as plain
numbers. A time that is not a multiple of q raises instead of being rounded
onto a neighbour. Playback speed is set in the blueprint (``TimePanel.fps``).

Conventions
-----------
- Entity paths are ``stage/quantity`` (``signals/s``, ``observer/energy/true``,
  ``pod/eigenvalues``, ``fields/true``).
- Nothing is logged on Rerun's wall-clock timelines (``log_time``,
  ``log_tick`` are disabled), so a recording depends only on the data.
- Every call is made in Rerun's strict mode: a malformed batch raises instead
  of becoming a ``RerunWarning`` and silently missing data.
- Images carry their colour range as a ``DisplayRange`` component group
  (``vmin``, ``vmax``, ``colormap``) on the same entity and time; curves drawn
  by :mod:`dynobs.tracking.plot2d` carry their axis range the same way, so that
  what the viewer shows can be checked when a file is read back.

Reading back: :func:`read_recording` and :func:`read_recording_info`
(:mod:`dynobs.tracking.readback`, re-exported here).
"""

from __future__ import annotations

import logging
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any

import numpy as np
import rerun as rr

from .readback import RANGE_ARCHETYPE, RecordingInfo, read_recording, read_recording_info

if TYPE_CHECKING:
    from rerun.blueprint.api import BlueprintLike

log = logging.getLogger(__name__)

PARTIAL_SUFFIX = ".partial"  #: appended to the file name while a recording is being written
_MAX_DECIMALS = 6  # finest time quantum: 1e-6 flow time units
_NAN_RGB = (128, 128, 128)  # colour of NaN pixels


def time_quantum(*times: np.ndarray | float) -> float:
    """The largest power of ten q <= 1 of which every given time is an integer multiple.

    Parameters
    ----------
    *times : ndarray or float
        Every time the recording will hold (e.g. the sampling grid ``t`` and
        ``validation.t_start``), in flow time units.

    Returns
    -------
    float
        1.0, 0.1, 0.01, ... down to 1e-6.

    Raises
    ------
    ValueError
        If a time is not finite or needs a finer quantum than 1e-6.
    """
    values = np.concatenate([np.atleast_1d(np.asarray(t, dtype=np.float64)) for t in times] or [np.zeros(0)])
    if not np.all(np.isfinite(values)):
        raise ValueError("times of a recording must be finite")
    for d in range(_MAX_DECIMALS + 1):
        scaled = values * 10.0**d
        if np.all(np.abs(scaled - np.rint(scaled)) <= 1e-7 * np.maximum(1.0, np.abs(scaled))):
            return 10.0**-d
    raise ValueError(f"times are not multiples of 1e-{_MAX_DECIMALS} (e.g. {values[0]!r}); "
                     "a Rerun sequence timeline holds integers")


def timeline_name(quantum: float) -> str:
    """Name of the sequence timeline holding t / ``quantum``: ``"t"``, ``"t×10"``, ``"t×100"``, ..."""
    factor = round(1.0 / quantum)
    return "t" if factor == 1 else f"t×{factor}"


def _check_entity(entity: str) -> str:
    """Return ``entity`` if it is a usable entity path, else raise ``ValueError``."""
    if not isinstance(entity, str) or not entity.strip("/ "):
        raise ValueError(f"entity must be a non-empty path such as 'observer/energy'; got {entity!r}")
    if entity.lstrip("/").startswith("__"):
        raise ValueError(f"entity paths starting with '__' are reserved by Rerun; got {entity!r}")
    return entity


def colour_limits(field: np.ndarray, symmetric: bool) -> tuple[float, float]:
    """Colour limits of a field: ``±max|field|`` or (min, max) of its finite values, never empty."""
    finite = np.asarray(field, dtype=np.float64)
    finite = finite[np.isfinite(finite)]
    if symmetric:
        vmax = float(np.max(np.abs(finite))) if finite.size else 0.0
        vmax = vmax if vmax > 0 else 1.0
        return -vmax, vmax
    vmin, vmax = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    return (vmin - 0.5, vmin + 0.5) if vmax <= vmin else (vmin, vmax)


def to_rgb(field: np.ndarray, cmap: str, limits: tuple[float, float]) -> np.ndarray:
    """Map a real 2-D array to uint8 RGB through a matplotlib colormap between ``limits``.

    Values beyond the limits take the end colours; NaN pixels are grey. Row 0
    of the result is the *last* row of ``field``, so that y (the row index)
    increases upward in the viewer.
    """
    import matplotlib  # noqa: PLC0415  (only the colormap registry: no pyplot, no backend)

    try:
        colormap = matplotlib.colormaps[cmap]
    except KeyError:
        raise ValueError(
            f"cmap={cmap!r} is not a matplotlib colormap name; use e.g. 'RdBu_r' (signed fields) or 'viridis'"
        ) from None
    colormap = colormap.with_extremes(bad=tuple(c / 255 for c in _NAN_RGB))
    vmin, vmax = limits
    with np.errstate(invalid="ignore"):  # NaN stays NaN and becomes the "bad" colour
        scaled = (np.asarray(field, dtype=np.float64) - vmin) / (vmax - vmin)
    return np.ascontiguousarray(colormap(scaled, bytes=True)[::-1, :, :3])


def display_range(vmin: float, vmax: float, what: str) -> rr.DynamicArchetype:
    """The ``DisplayRange`` components (see the module notes): a colormap name or ``"y axis"``."""
    return rr.DynamicArchetype(RANGE_ARCHETYPE, components={"vmin": [float(vmin)], "vmax": [float(vmax)],
                                                             "colormap": [what]})


class RunRecording:
    """Headless Rerun recording of one run, written to an .rrd file (no viewer).

    Data is streamed to ``<path>.partial`` while the run goes on; :meth:`close`
    flushes it, writes the file footer and renames it atomically
    (:func:`os.replace`) to ``path``. A run that is killed, or that leaves the
    ``with`` block by an exception, therefore never leaves a half-written
    ``path``: on an exception the recording is still flushed and closed,
    everything logged so far is kept in ``<path>.partial`` (readable with
    :func:`read_recording`), ``path`` is not created and the exception
    propagates. An existing ``path`` is overwritten by a successful :meth:`close`.

    Parameters
    ----------
    path : Path or str
        Final file name; must end in ``.rrd``; its directory must exist.
    application_id : str, default "dynobs"
        Rerun application id. The viewer keeps one layout (blueprint) per
        application id, so recordings that share a layout share an id.
    recording_id : str or None
        Rerun recording id; a random one if None.
    name : str or None
        Recording name shown in the viewer's list of recordings.
    time_quantum : float, default 1.0
        A power of ten <= 1 (:func:`time_quantum`): times are stored as t / q
        on the sequence timeline :attr:`timeline`.
    properties : mapping of str to str or float, optional
        Shown under the recording's properties in the viewer (``run`` group).

    Raises
    ------
    ValueError
        If ``path`` does not end in ``.rrd`` or ``time_quantum`` is not a power of ten in [1e-6, 1].
    FileNotFoundError
        If the directory of ``path`` does not exist.

    Examples
    --------
    >>> with RunRecording(run_dir / "run.rrd", time_quantum=0.1) as rec:   # doctest: +SKIP
    ...     rec.log_series("signals/s", t, s)
    ...     rec.send_blueprint(blueprint)
    """

    def __init__(
        self,
        path: Path | str,
        *,
        application_id: str = "dynobs",
        recording_id: str | None = None,
        name: str | None = None,
        time_quantum: float = 1.0,
        properties: Mapping[str, str | float] | None = None,
    ) -> None:
        path = Path(path)
        if path.suffix != ".rrd":
            raise ValueError(f"a Rerun recording must be saved to a '.rrd' file; got path={str(path)!r}")
        if not path.parent.is_dir():
            raise FileNotFoundError(f"directory of the recording does not exist: {str(path.parent)!r}")
        decimals = -math.log10(time_quantum) if time_quantum > 0 else -1.0
        if not (0 <= round(decimals) <= _MAX_DECIMALS and abs(decimals - round(decimals)) < 1e-9):
            raise ValueError(f"time_quantum must be a power of ten in [1e-{_MAX_DECIMALS}, 1]; got {time_quantum!r}")
        self.path = path
        self.partial_path = path.with_name(path.name + PARTIAL_SUFFIX)
        self.time_quantum = 10.0 ** -round(decimals)
        self.timeline = timeline_name(self.time_quantum)
        self.stream = rr.RecordingStream(application_id, recording_id=recording_id)
        self.stream.set_log_time_enabled(False)
        self.stream.set_log_tick_enabled(False)
        self.stream.save(self.partial_path)
        self._closed = False
        if name:
            self.stream.send_recording_name(name)
        if properties:
            self.stream.send_property("run", rr.AnyValues(**{k: v for k, v in properties.items() if v is not None}))
        log.debug("recording %s started (writing %s)", path, self.partial_path)

    # -- life cycle ---------------------------------------------------------------------------------------

    def __enter__(self) -> RunRecording:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if exc_type is None:
            self.close()
        else:
            self._shutdown()
            log.warning("run failed (%s); recording kept, incomplete, at %s and not renamed to %s",
                        exc_type.__name__, self.partial_path, self.path)

    def _shutdown(self) -> None:
        """Flush and close the file sink (idempotent); the file keeps its partial name."""
        if not self._closed:
            self._closed = True
            self.stream.flush()
            self.stream.disconnect()  # closes the file sink, which writes the RRD footer

    def close(self) -> Path:
        """Flush the recording, close the file and move it to its final name (idempotent).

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

    def _check_open(self, entity: str) -> None:
        if self._closed:
            raise RuntimeError(f"recording {self.path} is closed; log before RunRecording.close()")
        _check_entity(entity)

    # -- time ---------------------------------------------------------------------------------------------

    def index(self, t: np.ndarray | float, *, what: str = "t") -> np.ndarray:
        """Times (flow units) as int64 indices t / q of :attr:`timeline`.

        Raises
        ------
        ValueError
            If a time is not finite, not a multiple of the quantum, or beyond int64.
        """
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))
        if not np.all(np.isfinite(t)):
            raise ValueError(f"{what} must be finite; got {np.count_nonzero(~np.isfinite(t))} non-finite value(s)")
        scaled = t / self.time_quantum
        if t.size and np.max(np.abs(scaled)) >= 9.0e18:
            raise ValueError(f"{what} must satisfy |t| / {self.time_quantum:g} < 9e18; got max |t| = {np.max(np.abs(t)):g}")
        n = np.rint(scaled)
        bad = np.abs(scaled - n) > 1e-7 * np.maximum(1.0, np.abs(scaled))
        if bad.any():
            raise ValueError(f"{what} = {t[bad][0]!r} is not a multiple of the recording's time quantum "
                             f"{self.time_quantum:g}; pass time_quantum=time_quantum(t) to RunRecording")
        return n.astype(np.int64)

    # -- logging ------------------------------------------------------------------------------------------

    def log_series(self, entity: str, t: np.ndarray, values: np.ndarray) -> None:
        """Log a scalar time series in one batch (:func:`rerun.RecordingStream.send_columns`).

        Parameters
        ----------
        entity : str
            Entity path, e.g. ``"observer/energy/true"``.
        t : ndarray, shape (n_time,)
            Times in flow units, multiples of the time quantum; need not be sorted.
        values : ndarray, shape (n_time,)
            Real values. Non-finite samples (NaN, ±inf) are skipped, so a plot
            shows a gap rather than a spike; if none is finite nothing is logged.

        Raises
        ------
        ValueError
            If ``t`` or ``values`` is not 1-D, their lengths differ, ``values``
            is complex, or a time is not valid (:meth:`index`).
        RuntimeError
            If the recording is closed.

        Notes
        -----
        One call adds one row per finite sample. Repeated calls on the same
        entity append.
        """
        self._check_open(entity)
        if np.iscomplexobj(values) or np.iscomplexobj(t):
            raise ValueError(f"log_series({entity!r}): t and values must be real; log .real/.imag/abs() separately")
        t = np.asarray(t, dtype=np.float64)
        values = np.asarray(values, dtype=np.float64)
        if t.ndim != 1 or values.ndim != 1 or t.shape != values.shape:
            raise ValueError(f"log_series({entity!r}): t and values must be 1-D arrays of equal length (n_time,); "
                             f"got t.shape={t.shape}, values.shape={values.shape}")
        n = self.index(t, what=f"t of {entity!r}")
        keep = np.isfinite(values)
        if not keep.any():
            log.debug("log_series(%r): no finite sample among %d; nothing logged", entity, values.size)
            return
        self.stream.send_columns(entity, indexes=[rr.TimeColumn(self.timeline, sequence=n[keep])],
                                 columns=rr.Scalars.columns(scalars=values[keep]), strict=True)

    def log_series_style(self, entity: str, *, name: str | None = None,
                         color: tuple[int, int, int] | None = None, width: float | None = None) -> None:
        """Set the static line style (legend name, RGB colour 0..255, width in UI points) of a series.

        Raises
        ------
        ValueError
            If nothing is given, or ``color`` is not three integers in 0..255.
        """
        self._check_open(entity)
        if name is None and color is None and width is None:
            raise ValueError(f"log_series_style({entity!r}): give a name, a color or a width")
        colors = None
        if color is not None:
            rgb = np.asarray(color)
            if rgb.shape != (3,) or not np.issubdtype(rgb.dtype, np.integer) or rgb.min() < 0 or rgb.max() > 255:
                raise ValueError(
                    f"log_series_style({entity!r}): color must be three integers in 0..255 (R, G, B); got {color!r}")
            colors = [[int(c) for c in rgb]]
        widths = None if width is None else [float(width)]
        self.stream.log(entity, rr.SeriesLines(names=name, colors=colors, widths=widths), static=True, strict=True)

    def log_states(self, entity: str, t: Sequence[float], states: Sequence[str | None],
                   styles: Mapping[str, tuple[str, tuple[int, int, int]]]) -> None:
        """A lane of named states for a StateTimelineView (e.g. the observer's phases).

        Parameters
        ----------
        entity : str
        t : sequence of float
            Times at which each state begins.
        states : sequence of str or None
            State entered at each time; None ends the previous one (a gap).
        styles : mapping of str to (label, (r, g, b))
            Display label and colour of each state value.
        """
        self._check_open(entity)
        if len(t) != len(states) or not states:
            raise ValueError(f"log_states({entity!r}): t and states must be non-empty and of equal length")
        unknown = {s for s in states if s is not None} - set(styles)
        if unknown:
            raise ValueError(f"log_states({entity!r}): no style for state(s) {sorted(unknown)}")
        colors = np.array([(r << 24) | (g << 16) | (b << 8) | 0xFF for _, (r, g, b) in styles.values()], dtype=np.uint32)
        self.stream.log(entity, rr.StateConfiguration(values=list(styles), labels=[v[0] for v in styles.values()],
                                                      colors=colors), static=True, strict=True)
        for tt, s in zip(t, states):  # one row per change: a null state clears the lane
            self.log_at(entity, tt, rr.StateChange(state=s) if s is not None else rr.StateChange.cleared())

    def log_image(self, entity: str, image: np.ndarray, *, t: float | None = None, cmap: str = "RdBu_r",
                  limits: tuple[float, float] | None = None, symmetric: bool = True) -> tuple[float, float]:
        """Log a real 2-D field as a colour image, static or at time ``t``, with its colour range.

        Parameters
        ----------
        entity : str
            Entity path, e.g. ``"fields/true"``.
        image : ndarray, shape (ny, nx)
            Real field; row j is at height y_j, and y increases upward in the
            viewer (the rows are flipped). NaN pixels are grey.
        t : float or None
            Time; None logs a static image.
        cmap : str, default "RdBu_r"
            Matplotlib colormap name.
        limits : (float, float) or None
            Colour range; give the same to images that must be compared (the
            true and the estimated field). None: :func:`colour_limits`.
        symmetric : bool, default True
            With ``limits=None``: ``±max|image|`` (zero at the colormap's
            centre), else the min and max.

        Returns
        -------
        (float, float)
            The colour range used, also logged as ``DisplayRange`` on ``entity``.

        Raises
        ------
        ValueError
            If ``image`` is not a non-empty real 2-D array, ``cmap`` is unknown,
            ``limits`` is not increasing, or ``t`` is not valid.
        """
        self._check_open(entity)
        if np.iscomplexobj(image):
            raise ValueError(f"log_image({entity!r}): image must be real; log .real, .imag or abs() of it")
        field = np.asarray(image, dtype=np.float64)
        if field.ndim != 2 or field.size == 0:
            raise ValueError(f"log_image({entity!r}): image must be a non-empty real array of shape (ny, nx); "
                             f"got shape {np.shape(image)}")
        lim = colour_limits(field, symmetric) if limits is None else (float(limits[0]), float(limits[1]))
        if not (np.isfinite(lim).all() and lim[0] < lim[1]):
            raise ValueError(f"log_image({entity!r}): limits must be finite and increasing; got {limits!r}")
        rgb = to_rgb(field, cmap, lim)
        # Explicit format: rr.Image(array) squeezes unit dimensions, which misreads a (1, nx, 3) image.
        fmt = rr.components.ImageFormat(width=rgb.shape[1], height=rgb.shape[0], color_model="RGB",
                                        channel_datatype="U8")
        img = rr.Image.from_fields(buffer=rgb.tobytes(), format=fmt)
        self.log_at(entity, t, img, display_range(*lim, cmap))
        return lim

    def log_at(self, entity: str, t: float | None, *archetypes: Any) -> None:
        """Log archetypes on ``entity``: static if ``t`` is None, else at time ``t`` only."""
        self._check_open(entity)
        if t is None:
            self.stream.log(entity, *archetypes, static=True, strict=True)
            return
        self.stream.set_time(self.timeline, sequence=int(self.index(t, what=f"t of {entity!r}")[0]))
        try:
            self.stream.log(entity, *archetypes, strict=True)
        finally:
            self.stream.reset_time()

    def log_text(self, entity: str, text: str) -> None:
        """Log a static markdown document, e.g. the metrics table ``"metrics"``.

        Raises
        ------
        TypeError
            If ``text`` is not a str.
        """
        self._check_open(entity)
        if not isinstance(text, str):
            raise TypeError(f"log_text({entity!r}): text must be a str; got {type(text).__name__}")
        self.stream.log(entity, rr.TextDocument(text, media_type=rr.MediaType.MARKDOWN), static=True, strict=True)

    def send_blueprint(self, blueprint: BlueprintLike, *, active: bool = True) -> None:
        """Store a viewer layout in the file: the default for the application id, and active if ``active``.

        A layout that is only a default is used when no recording of the same
        application id brings an active one (e.g. ``sweep.rrd`` opened alone).
        """
        self._check_open("blueprint")
        self.stream.send_blueprint(blueprint, make_active=active, make_default=True)


__all__ = ["RunRecording", "time_quantum", "timeline_name", "colour_limits", "to_rgb", "display_range",
           "RANGE_ARCHETYPE", "RecordingInfo", "read_recording", "read_recording_info"]
