"""dynobs: dynamic observers of noise amplifiers (Guzmán Iñigo, Sipp & Schmid, JFM 2014).

``dynobs.load_observer(path)`` and ``dynobs.load_controller(path)`` read the ``observer.nc`` /
``controller.nc`` of a run (:mod:`dynobs.export`); they are imported on first use, so
``import dynobs`` loads nothing else.
"""

from __future__ import annotations

from typing import Any

from .version import __version__

_LAZY = {"load_observer": "dynobs.export", "load_controller": "dynobs.export"}

__all__ = ["__version__", *sorted(_LAZY)]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'dynobs' has no attribute {name!r}")
