"""Studies: a spec of axes over the scenario, run point by point on a Dask cluster into one
table (``teleop-study``; docs/studies.md).

One concern per module: :mod:`.spec` (the YAML spec), :mod:`.points` (the points and their
scenarios), :mod:`.evaluate` (one point on a worker), :mod:`.cache` (the hashes and the
result cache), :mod:`.cluster` (the Dask client), :mod:`.engine` (the study's run, the
Python API :func:`teleop_analysis.study.engine.run_study`), :mod:`.table` (the tidy table),
:mod:`.spotcheck` (points again through the ROS nodes) and :mod:`.cli`.
"""
