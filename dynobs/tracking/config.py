"""``tracking.*``: what every run leaves behind (recording, figures, results table)."""

from __future__ import annotations

from dataclasses import dataclass, field

from dynobs.checks import require_finite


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
