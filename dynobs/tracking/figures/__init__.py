"""Every matplotlib figure of dynobs, built on the object API (no pyplot, no backend switch).

Functions take arrays or result objects and return a :class:`matplotlib.figure.Figure`
with its own Agg canvas, so figures can be made in batch jobs and threads and a
notebook's backend is left alone; :func:`save` writes one as PNG atomically.

Modules: ``stability`` (Figs 2-3, solver verification), ``observer`` (Figs 5-9, 11-12),
``sweeps`` (Fig. 10 and other sweep curves).
"""

from __future__ import annotations

from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from dynobs.data.cache import atomic_path


def new_figure(figsize: tuple[float, float], *, layout: str | None = "constrained") -> Figure:
    """A Figure on its own Agg canvas."""
    fig = Figure(figsize=figsize, layout=layout)
    FigureCanvasAgg(fig)
    return fig


def save(fig: Figure, path: Path | str, *, dpi: int = 110) -> Path:
    """Write ``fig`` as PNG to ``path`` atomically."""
    path = Path(path)
    with atomic_path(path, ".png") as tmp:
        fig.savefig(tmp, dpi=dpi, bbox_inches="tight")
    return path
