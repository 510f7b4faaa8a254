"""The sweeper of dynobs's multiruns (``hydra/sweeper: dynobs``, the default in ``conf/config.yaml``).

Hydra's basic sweeper, checking a sweep more cheaply before its first job. Hydra finds
sweepers in the ``hydra_plugins`` namespace package only; this one is installed with dynobs.

The basic sweeper composes the config of every job in the launching process before the
first job starts (``validate_batch_is_legal``), so that a bad override fails at once and
not in a job on another machine. A composition takes ~0.2 s, so a 100-job Figure 10 panel
spent 20 s on one core in this check while no job ran, and then every job composed its
config again in its worker. This sweeper composes only the jobs that bring an override
not composed before: a covering set, ``n_1 + n_2 - 1`` of the ``n_1 x n_2`` jobs of a
grid. Every value of every swept key is still composed (with the other keys at values
already composed) before any job runs; a combination of values each of which composes
alone but that does not compose together would fail when its job starts.

Hydra runs this module before it is in ``sys.modules`` when it scans for plugins: its
dataclass must not have string annotations (no ``from __future__ import annotations``).
"""

from dataclasses import dataclass
from typing import Dict, Optional, Sequence

from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
from hydra.core.config_store import ConfigStore


@dataclass
class DynobsSweeperConf:
    _target_: str = "hydra_plugins.dynobs_sweeper.DynobsSweeper"
    max_batch_size: Optional[int] = None
    params: Optional[Dict[str, str]] = None


ConfigStore.instance().store(group="hydra/sweeper", name="dynobs", node=DynobsSweeperConf, provider="dynobs")


class DynobsSweeper(BasicSweeper):
    """:class:`BasicSweeper` whose check before the jobs composes a covering set of them."""

    def __init__(self, max_batch_size: Optional[int], params: Optional[Dict[str, str]] = None) -> None:
        super().__init__(max_batch_size=max_batch_size, params=params)
        self._composed: set[str] = set()

    def validate_batch_is_legal(self, batch: Sequence[Sequence[str]]) -> None:
        cover = []
        for overrides in batch:
            new = set(overrides) - self._composed
            if new or not cover and not self._composed:
                cover.append(overrides)
                self._composed |= new
        super().validate_batch_is_legal(cover)
