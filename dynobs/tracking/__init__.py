"""What a run leaves for people: Rerun recordings, results tables, figures and the report.

Modules
-------
``rerun``      :class:`RunRecording` (one .rrd per run), blueprints, :func:`read_recording`
``tables``     run rows, the project-wide results table, sweep aggregation
``figures``    every matplotlib figure (object API, no backend switch)
``report``     ``report.md``: the paper's numbers beside ours, from explicit inputs
``artefacts``  what each task writes: figures, recording, report

Nothing here is imported by the numerics; importing :mod:`dynobs.tracking` itself loads
neither matplotlib nor rerun.
"""
