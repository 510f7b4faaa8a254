"""dynobs: dynamic observers of noise amplifiers (Guzmán Iñigo, Sipp & Schmid, JFM 2014).

``dynobs.load_observer(path)`` and ``dynobs.load_controller(path)`` read the ``observer.nc`` /
``controller.nc`` of a run (:mod:`dynobs.export`); they and ``__version__`` are imported on
first use, so ``import dynobs`` loads nothing else (the command line starts without delay,
and a Ctrl-C at its start meets dynobs's own handler, not an import in progress).
"""

from __future__ import annotations

import os as _os

# One BLAS thread per process unless the environment says otherwise: the problems here are many
# small products and factorisations, which a second BLAS thread slows down (10-40x for small
# eigenproblems on 2 cores), and the cores are used by the solver's own halves, the FFT workers
# and a sweep's parallel jobs instead. Read by OpenBLAS/MKL when numpy is first imported.
for _key in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    _os.environ.setdefault(_key, "1")

_LAZY = {"load_observer": "dynobs.export", "load_controller": "dynobs.export", "__version__": "dynobs.version"}

__all__ = sorted(_LAZY)


def __getattr__(name: str) -> object:
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'dynobs' has no attribute {name!r}")
