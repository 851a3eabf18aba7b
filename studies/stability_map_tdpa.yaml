# A stability map (docs/studies/stability_maps.md; `make studies`): the largest round trip
# that passes the comparison's criterion (teleop_runs.criteria through
# teleop_analysis.compare.measures.failure_mode: bounded, contact sustained in the held window
# and not oscillating), by bisection on T1 = T2 up to 1 s (20 ms resolution), over a 4 x 4
# grid of the scheme's two main gains, beside what the analysis certifies at the same gains.
# A 12 s scenario: the paper's path compressed (rise at 1 s over 3 s, hold to 8 s, fall
# over 2 s), so that a point costs a few short runs.
#   teleop-study studies/stability_map_tdpa.yaml
scenario: ../config/paper.yaml
set: [controller=tdpa, duration=12, path.t_rise=1, path.rise_time=3, path.t_fall=8,
      path.fall_time=2]
axes:
  tdpa.k_s: [5.0, 20.0, 80.0, 320.0]          # N·m/rad, the slave's PD spring
  tdpa.b_s: [0.25, 1.0, 4.0, 16.0]            # N·m·s/rad, its damping
metrics: [tracking_rms, hold_force_mean, hold_force_std]
search:
  max_round_trip: {max: 1.0, resolution: 0.02}
  theory_round_trip:
