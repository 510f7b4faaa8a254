"""Identified observers and controllers out of dynobs: files, python-control, MATLAB, streaming.

``format``  the netCDF-4 layout of ``observer.nc`` and ``controller.nc`` (xarray), writer and checked reader
``model``   :func:`load_observer` / :func:`load_controller`: the saved model, ready to run
            (``estimate``, ``step``, ``to_control``, ``to_mat``)
``signals`` a sensor record from a CSV, netCDF or HDF5 file, checked

The files are written after every observer and control run by :mod:`dynobs.tracking.exports`.

``python -m dynobs.estimate observer.nc SIGNALS --out ESTIMATE.nc`` applies a saved observer to a
new sensor record (:mod:`dynobs.estimate`).
"""

from .format import CONTROLLER_FILE, OBSERVER_FILE
from .model import Estimate, ExportedController, ExportedObserver, load_controller, load_observer

__all__ = ["CONTROLLER_FILE", "OBSERVER_FILE", "Estimate", "ExportedController", "ExportedObserver",
           "load_controller", "load_observer"]
