"""The Rerun recording of each task, built from its result (:mod:`dynobs.tracking.rerun`).

``observer``   the observer run (§4): testing-run signals, fields, POD (and the sweep layout)
``stability``  the stability task (§2.2) and the solver verification (§2)
``control``    the control run (§6): Figure 16, fields open vs closed loop
``compare``    the comparison of estimators (§5): Figures 13-15
``sweep``      ``sweep.rrd``: Figure 10
``common``     application ids and names, tables, view helpers
"""

from .compare import compare_recording, records_markdown
from .control import control_recording
from .common import Identity, run_identity, sweep_application_id
from .observer import observer_recording
from .stability import stability_recording, verify_recording
from .sweep import sweep_recording

__all__ = ["Identity", "run_identity", "sweep_application_id", "observer_recording", "stability_recording",
           "verify_recording", "sweep_recording", "control_recording", "compare_recording", "records_markdown"]
