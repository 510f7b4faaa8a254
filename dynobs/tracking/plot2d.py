"""Plots drawn in a Rerun 2-D view: a frame with ticks, curves, markers and images on data axes.

Why by hand: Rerun 0.41 plots scalars only against a timeline (its TimeSeriesView;
an arbitrary abscissa is the open request rerun-io/rerun#8286) and its BarChartView
has a linear axis only. Profiles against x (Ginzburg–Landau modes and fields), the
POD spectrum on a log axis (Fig. 5 of [1]), the neutral curve and the dispersion
relation (Figs 2-3) and Figure 10 are therefore drawn as line strips, points and
images in a Spatial2DView, inside a :class:`Frame` that maps data coordinates onto a
rectangle of the scene and carries tick labels and axis names (point labels).

Scene coordinates follow Rerun's 2-D convention: x to the right, y downward. One
scene unit is about one percent of a frame's width (:attr:`Frame.unit`); text is
drawn at a fixed size in screen pixels, so the margins left for labels assume a
view some 400-600 pixels wide.

Every drawn entity also carries the data it shows (``AnyValues``: ``x``, ``y``) and
its axis range (``DisplayRange``, :func:`dynobs.tracking.rerun.display_range`), so
that hovering or reading the file back gives numbers, not scene coordinates.

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from .rerun import RunRecording, display_range

GREY = (120, 120, 120)
LIGHT = (215, 215, 215)
BLACK = (25, 25, 25)
RED = (215, 40, 40)
BLUE = (40, 90, 200)
PALETTE = (BLACK, RED, BLUE, (30, 150, 60), (200, 120, 0), (140, 60, 170))
_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


@dataclass(frozen=True)
class Frame:
    """A rectangle of the scene showing data x in ``x_range`` and y in ``y_range``.

    Attributes
    ----------
    x_range, y_range : (float, float)
        Data limits; with ``log_y`` the y limits are positive values (not decades).
    left, top, width, height : float
        Position and size in scene units.
    log_y : bool
        Logarithmic y axis.
    """

    x_range: tuple[float, float]
    y_range: tuple[float, float]
    left: float = 0.0
    top: float = 0.0
    width: float = 100.0
    height: float = 40.0
    log_y: bool = False

    def __post_init__(self) -> None:
        (x0, x1), (y0, y1) = self.x_range, self.y_range
        if not (np.isfinite([x0, x1, y0, y1]).all() and x1 > x0 and y1 > y0):
            raise ValueError(f"Frame: ranges must be finite and increasing; got x {self.x_range}, y {self.y_range}")
        if self.log_y and y0 <= 0:
            raise ValueError(f"Frame: a log axis needs y_range > 0; got {self.y_range}")

    @property
    def unit(self) -> float:
        """One percent of the width: the scale of margins and label offsets."""
        return self.width / 100.0

    def _y(self, y: np.ndarray) -> np.ndarray:
        y = np.asarray(y, dtype=np.float64)
        lo, hi = self.y_range
        if self.log_y:
            with np.errstate(divide="ignore", invalid="ignore"):
                y, lo, hi = np.log10(np.where(y > 0, y, np.nan)), math.log10(lo), math.log10(hi)
        return self.top + self.height * (1.0 - (y - lo) / (hi - lo))

    def scene(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Data (x, y) -> scene points, shape (n, 2), float32 (NaN where y <= 0 on a log axis)."""
        x = np.asarray(x, dtype=np.float64)
        sx = self.left + self.width * (x - self.x_range[0]) / (self.x_range[1] - self.x_range[0])
        return np.column_stack([np.broadcast_to(sx, np.shape(self._y(y))), self._y(y)]).astype(np.float32)

    def below(self, gap: float) -> Frame:
        """A frame of the same size ``gap`` units (of this frame) under this one, same x range."""
        return Frame(self.x_range, self.y_range, self.left, self.top + self.height + gap * self.unit,
                     self.width, self.height, self.log_y)

    def bounds(self, *, left: float = 14, right: float = 4, top: float = 6, bottom: float = 12) -> rrb.VisualBounds2D:
        """Visual bounds of the frame with margins (in units) for tick labels and axis names."""
        u = self.unit
        return rrb.VisualBounds2D(x_range=[self.left - left * u, self.left + self.width + right * u],
                                  y_range=[self.top - top * u, self.top + self.height + bottom * u])


def union_bounds(*frames: Frame, left: float = 14, right: float = 4, top: float = 6,
                 bottom: float = 12) -> rrb.VisualBounds2D:
    """Visual bounds covering several frames of one scene, with the margins of :meth:`Frame.bounds`."""
    u = frames[0].unit
    x0 = min(f.left for f in frames) - left * u
    x1 = max(f.left + f.width for f in frames) + right * u
    y0 = min(f.top for f in frames) - top * u
    y1 = max(f.top + f.height for f in frames) + bottom * u
    return rrb.VisualBounds2D(x_range=[x0, x1], y_range=[y0, y1])


def nice_ticks(lo: float, hi: float, n: int = 6) -> np.ndarray:
    """At most about ``n`` round tick values (steps 1, 2, 2.5, 5 x 10^k) inside [lo, hi]."""
    span = hi - lo
    raw = span / max(n, 1)
    mag = 10.0 ** math.floor(math.log10(raw))
    step = next(m * mag for m in (1, 2, 2.5, 5, 10) if m * mag >= raw)
    first = math.ceil(lo / step - 1e-9) * step
    ticks = first + step * np.arange(int(math.floor((hi - first) / step + 1e-9)) + 1)
    return np.where(np.abs(ticks) < 1e-12 * step, 0.0, ticks)


def decade_ticks(lo: float, hi: float, n: int = 6) -> np.ndarray:
    """Powers of ten inside [lo, hi], every k-th decade so that at most ``n`` remain."""
    d0, d1 = math.ceil(math.log10(lo) - 1e-9), math.floor(math.log10(hi) + 1e-9)
    stride = max(1, math.ceil((d1 - d0 + 1) / n))
    return 10.0 ** np.arange(d1, d0 - 1, -stride)[::-1]


def tick_label(v: float, *, log: bool = False) -> str:
    """``10⁻³`` on a log axis; a short decimal (``0.25``, ``1e+04`` for large) otherwise."""
    if log:
        return "10" + str(int(round(math.log10(v)))).translate(_SUPERSCRIPT)
    return f"{v:.4g}" if abs(v) < 1e5 else f"{v:.2g}"


def _rgb(colour: tuple[int, int, int]) -> list[list[int]]:
    return [[int(c) for c in colour]]


def draw_axes(rec: RunRecording, entity: str, frame: Frame, *, x_label: str = "", y_label: str = "",
              x_ticks: np.ndarray | None = None, y_ticks: np.ndarray | None = None,
              zero_line: bool = True, title: str = "", x_tick_labels: bool = True, grid: bool = True) -> None:
    """Static frame, tick marks and labels, axis names (and a zero line) under ``entity``.

    Parameters
    ----------
    rec : RunRecording
    entity : str
        Parent path, e.g. ``"pod/eigenvalues/axes"``.
    frame : Frame
    x_label, y_label : str
        Axis names, drawn under the x ticks at the right and above the y axis.
    x_ticks, y_ticks : ndarray or None
        Tick values; None chooses round ones (decades on a log axis).
    zero_line : bool
        A light line at y = 0 when 0 is inside a linear y range.
    title : str
        Drawn above the frame, at its left.
    x_tick_labels : bool
        Label the x ticks (off for stacked frames sharing the x axis of the lowest).
    grid : bool
        Light grid lines at the ticks (off over images).
    """
    u = frame.unit
    (x0, x1), (y0, y1) = frame.x_range, frame.y_range
    xt = nice_ticks(x0, x1) if x_ticks is None else np.asarray(x_ticks, dtype=float)
    yt = (decade_ticks(y0, y1) if frame.log_y else nice_ticks(y0, y1, 4)) if y_ticks is None else np.asarray(y_ticks)
    xt, yt = xt[(xt >= x0) & (xt <= x1)], yt[(yt >= y0) & (yt <= y1)]
    L, T, W, H = frame.left, frame.top, frame.width, frame.height
    box = np.array([[L, T], [L + W, T], [L + W, T + H], [L, T + H], [L, T]], dtype=np.float32)
    sx = frame.scene(xt, np.full(xt.size, y0))[:, 0]
    sy = frame.scene(np.full(yt.size, x0), yt)[:, 1]
    marks = [np.array([[x, T + H], [x, T + H - 1.2 * u]]) for x in sx]
    marks += [np.array([[L, y], [L + 1.2 * u, y]]) for y in sy]
    rec.log_at(f"{entity}/frame", None, rr.LineStrips2D([box, *marks], colors=_rgb(GREY), radii=[-0.75],
                                                        draw_order=5.0))
    lines = [np.array([[L, y], [L + W, y]]) for y in sy] + [np.array([[x, T], [x, T + H]]) for x in sx] if grid else []
    if zero_line and not frame.log_y and y0 < 0 < y1:
        lines.append(frame.scene([x0, x1], [0.0, 0.0]))
    if lines:
        rec.log_at(f"{entity}/grid", None, rr.LineStrips2D(lines, colors=_rgb(LIGHT), radii=[-0.5], draw_order=1.0))
    labels = [tick_label(v) for v in xt] if x_tick_labels else [""] * xt.size
    rec.log_at(f"{entity}/x_ticks", None, rr.Points2D(np.column_stack([sx, np.full(sx.size, T + H + 1.0 * u)]),
                                                      labels=labels, radii=[-0.01], colors=_rgb(GREY),
                                                      show_labels=True))
    labels = [tick_label(v, log=frame.log_y) for v in yt]
    rec.log_at(f"{entity}/y_ticks", None, rr.Points2D(np.column_stack([np.full(sy.size, L - 6.5 * u), sy - 2.2 * u]),
                                                      labels=labels, radii=[-0.01], colors=_rgb(GREY),
                                                      show_labels=True))
    names = [(x_label, (L + W / 2, T + H + 6.0 * u)), (y_label, (L + 8 * u, T - 4.0 * u)),
             (title, (L + 30 * u, T - 4.0 * u))]
    names = [(text, pos) for text, pos in names if text]
    if names:
        rec.log_at(f"{entity}/names", None, rr.Points2D([p for _, p in names], labels=[n for n, _ in names],
                                                        radii=[-0.01], colors=_rgb(BLACK), show_labels=True))


def _strips(points: np.ndarray) -> list[np.ndarray]:
    """Split a polyline at NaN points (gaps) into strips of >= 2 points."""
    ok = np.isfinite(points).all(axis=1)
    edges = np.flatnonzero(np.diff(np.r_[0, ok.astype(int), 0]))
    return [points[a:b] for a, b in zip(edges[::2], edges[1::2]) if b - a >= 2]


def draw_curve(rec: RunRecording, entity: str, frame: Frame, x: np.ndarray, y: np.ndarray, *,
               colour: tuple[int, int, int] = BLACK, width: float = 1.25, label: str | None = None,
               t: float | None = None, markers: bool = False, line: bool = True) -> None:
    """A curve y(x) in ``frame`` (split at NaN), static or at time ``t``, with its data and y range.

    Parameters
    ----------
    rec : RunRecording
    entity : str
    frame : Frame
    x, y : ndarray, shape (n,)
    colour : (int, int, int)
    width : float
        Line width in UI points.
    label : str or None
        Drawn at the curve's last point (a legend entry).
    t : float or None
        Time of the curve (e.g. the instant of a field); None: static.
    markers : bool
        Also draw a dot at every point.
    line : bool
        Join the points (off: dots only, with ``markers``).

    Notes
    -----
    Points outside the frame's ranges are left out (the line breaks there).
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if x.shape != y.shape or x.ndim != 1:
        raise ValueError(f"draw_curve({entity!r}): x and y must be 1-D of equal length; got {x.shape}, {y.shape}")
    inside = (x >= frame.x_range[0]) & (x <= frame.x_range[1]) & (y >= frame.y_range[0]) & (y <= frame.y_range[1])
    pts = frame.scene(x, y)
    pts[~inside] = np.nan  # what leaves the frame is not drawn (a gap)
    strips = _strips(pts) if line else []
    parts: list = [rr.LineStrips2D(strips, colors=_rgb(colour), radii=[-width / 2], draw_order=10.0)] if strips else []
    ok = np.isfinite(pts).all(axis=1)
    if markers or label:
        where = pts[ok] if markers else pts[ok][-1:]
        n = len(where)
        parts.append(rr.Points2D(where, radii=[-1.5 * width if markers else -0.01], colors=_rgb(colour),
                                 labels=[label] * n if label and not markers else None, draw_order=11.0,
                                 show_labels=bool(label and not markers)))
    parts += [rr.AnyValues(x=x, y=y), display_range(*frame.y_range, "y axis")]
    rec.log_at(entity, t, *parts)


def points(frame: Frame, x: np.ndarray, y: np.ndarray, *, colour: tuple[int, int, int] = BLACK,
           size: float = 2.5) -> list:
    """Dots at data (x, y) of ``frame`` with their data, for :meth:`RunRecording.log_at`."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    return [rr.Points2D(frame.scene(x, y), radii=[-size], colors=_rgb(colour), draw_order=9.0),
            rr.AnyValues(x=x, y=y)]


def draw_vline(rec: RunRecording, entity: str, frame: Frame, x: float, *, label: str = "",
               colour: tuple[int, int, int] = GREY) -> None:
    """A static vertical line at data x across ``frame``, labelled at its top."""
    u = frame.unit
    sx = float(frame.scene([x], [frame.y_range[0]])[0, 0])
    parts: list = [rr.LineStrips2D([[[sx, frame.top], [sx, frame.top + frame.height]]], colors=_rgb(colour),
                                   radii=[-0.75], draw_order=8.0)]
    if label:
        parts.append(rr.Points2D([[sx, frame.top + 1.0 * u]], labels=[label], radii=[-0.01], colors=_rgb(colour),
                                 show_labels=True))
    rec.log_at(entity, None, *parts)


def draw_errorbars(rec: RunRecording, entity: str, frame: Frame, x: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                   *, colour: tuple[int, int, int] = BLUE) -> None:
    """Static vertical bars from ``lo`` to ``hi`` at each x (with caps), e.g. mean ± std."""
    u = frame.unit
    segs = []
    for a, b in zip(frame.scene(x, lo), frame.scene(x, hi)):
        if np.isfinite(a).all() and np.isfinite(b).all():
            segs += [np.array([a, b]), np.array([[a[0] - u, a[1]], [a[0] + u, a[1]]]),
                     np.array([[b[0] - u, b[1]], [b[0] + u, b[1]]])]
    if segs:
        rec.log_at(entity, None, rr.LineStrips2D(segs, colors=_rgb(colour), radii=[-1.0], draw_order=9.0),
                   rr.AnyValues(x=np.asarray(x, float), lo=np.asarray(lo, float), hi=np.asarray(hi, float)))


def draw_image(rec: RunRecording, entity: str, frame: Frame, field: np.ndarray, *, limits: tuple[float, float],
               t: float | None = None, cmap: str = "RdBu_r") -> tuple[float, float]:
    """A field (rows along y upward, columns along x) stretched over ``frame``, with a fixed colour range.

    The image is placed by a static ``Transform3D`` on ``entity`` (pixel -> scene),
    so its own pixels keep the data's resolution.
    """
    ny, nx = np.shape(field)
    rec.log_at(entity, None, rr.Transform3D(translation=[frame.left, frame.top, 0.0],
                                            scale=[frame.width / nx, frame.height / ny, 1.0]))
    return rec.log_image(entity, field, t=t, cmap=cmap, limits=limits)


def draw_colour_bar(rec: RunRecording, entity: str, frame: Frame, limits: tuple[float, float], *,
                    cmap: str = "RdBu_r", label: str = "") -> None:
    """A static horizontal colour bar spanning ``frame`` (its x range = the colour range), with ticks."""
    lo, hi = limits
    bar = np.repeat(np.linspace(lo, hi, 256)[None, :], 2, axis=0)
    draw_image(rec, f"{entity}/bar", frame, bar, limits=limits, cmap=cmap)
    ticks = np.array([lo, 0.0, hi]) if lo < 0 < hi else np.array([lo, hi])
    u = frame.unit
    sx = frame.scene(ticks, np.full(ticks.size, frame.y_range[0]))[:, 0]
    y = frame.top + frame.height + 0.8 * u
    texts = [f"{v:+.3g}" if v else "0" for v in ticks]
    pts = [[x, y] for x in sx]
    if label:
        texts.append(label)
        pts.append([frame.left - 5 * u, frame.top - 1.5 * u])
    rec.log_at(f"{entity}/ticks", None, rr.Points2D(pts, labels=texts, radii=[-0.01], colors=_rgb(BLACK),
                                                    show_labels=True))


def draw_text(rec: RunRecording, entity: str, frame: Frame, x: float, y: float, text: str, *,
              colour: tuple[int, int, int] = BLACK) -> None:
    """A static label at data (x, y) of ``frame``."""
    rec.log_at(entity, None, rr.Points2D(frame.scene([x], [y]), labels=[text], radii=[-0.01], colors=_rgb(colour),
                                         show_labels=True))


def resample_rows(field: np.ndarray, y: np.ndarray, y_new: np.ndarray) -> np.ndarray:
    """Linear interpolation of a (ny, nx) field from rows at ``y`` (increasing) to rows at ``y_new``."""
    j = np.clip(np.searchsorted(y, y_new) - 1, 0, y.size - 2)
    w = np.clip((y_new - y[j]) / (y[j + 1] - y[j]), 0.0, 1.0)[:, None]
    return (1.0 - w) * field[j] + w * field[j + 1]
