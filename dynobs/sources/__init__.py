"""What a flow provides to the tasks (§2 of [1] and datasets from elsewhere), declared.

``base``  the :class:`~dynobs.sources.base.Source` interface, its capabilities, the
          registry (:func:`get_source`, :func:`require`, :func:`provides`) and the data
          types a source hands over (:class:`TrueSystem`, :class:`InputResponse`,
          :class:`NoiseResponse`, :class:`FullSystem`)

The built-in simulated flows live in :mod:`dynobs.solver` (the boundary layer of [1] and
the Ginzburg–Landau amplifier); source modules are imported on first use.

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

from .base import (CAPABILITIES, REGISTRY, FullSystem, InputResponse, NoiseResponse, Source, TrueSystem,
                   array_signal_names, capabilities, get_source, provides, require)

__all__ = ["CAPABILITIES", "REGISTRY", "Source", "TrueSystem", "InputResponse", "NoiseResponse", "FullSystem",
           "array_signal_names", "capabilities", "get_source", "provides", "require"]
