"""The 2-DOF experiment's parts (teleop_analysis.njoint_report runs it): the criterion and
its sentences (:mod:`.verdict`), the boundary-layer sweep (:mod:`.phi_sweep`), the tables
and CSVs (:mod:`.tables`) and the figures (:mod:`.figures`)."""
