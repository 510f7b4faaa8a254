"""dynobs: dynamic observers of noise amplifiers (Guzmán Iñigo, Sipp & Schmid, JFM 2014).

``dynobs.load_observer(path)`` and ``dynobs.load_controller(path)`` read the ``observer.nc`` /
``controller.nc`` of a run (:mod:`dynobs.export`); they and ``__version__`` are imported on
first use, so ``import dynobs`` loads nothing else (the command line starts without delay,
and a Ctrl-C at its start meets dynobs's own handler, not an import in progress).
"""

from __future__ import annotations

_LAZY = {"load_observer": "dynobs.export", "load_controller": "dynobs.export", "__version__": "dynobs.version"}

__all__ = sorted(_LAZY)


def __getattr__(name: str) -> object:
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'dynobs' has no attribute {name!r}")
