"""The multirun sweep of LSE layouts and delays (``+sweep=compare_lse``), aggregated at its end.

Each job runs one LSE (``compare.estimators.lse``) with a layout of Figure 15 of [1] and a
number of delays q; the aggregation is the project's (:func:`dynobs.sweep.aggregate`:
``results.parquet``, ``summary.csv``) plus ``fig_lse_sweep.png`` (mean FIT_E against q,
one line per layout).

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback


class AggregateLSESweep(Callback):
    """Hydra callback: aggregate the LSE sweep and draw FIT_E against q when the multirun ends."""

    def on_multirun_end(self, config: Any, **kwargs: Any) -> None:
        from ..sweep import aggregate, describe
        from ..tracking.artefacts import write_lse_sweep_artefacts

        sweep_dir = Path(config.hydra.sweep.dir)
        df, summary = aggregate(sweep_dir)
        write_lse_sweep_artefacts(sweep_dir, summary)
        print(describe(sweep_dir, df), flush=True)
