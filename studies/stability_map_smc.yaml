# A stability map (docs/studies/stability_maps.md; `make studies`): the largest round trip
# that passes the comparison's criterion (teleop_runs.criteria through
# teleop_analysis.compare.measures.failure_mode: bounded, contact sustained in the held window
# and not oscillating), by bisection on T1 = T2 up to 1 s (20 ms resolution), over a 4 x 4
# grid of the scheme's two main gains, beside what the analysis certifies at the same gains.
# A 12 s scenario: the paper's path compressed (rise at 1 s over 3 s, hold to 8 s, fall
# over 2 s), so that a point costs a few short runs.
# The observers at L = 2 /s, as for the impedance law's map.
#   teleop-study studies/stability_map_smc.yaml
scenario: ../config/paper.yaml
set: [controller=smc, duration=12, path.t_rise=1, path.rise_time=3, path.t_fall=8,
      path.fall_time=2, master.observer.gain=2, slave.observer.gain=2]
axes:
  slave.sliding.k_g: [0.5, 2.0, 8.0, 32.0]    # N·m, the slave's switching gain K_g
  slave.sliding.phi: [0.05, 0.2, 0.5, 2.0]    # rad/s, its boundary layer φ
metrics: [tracking_rms, hold_force_mean, hold_force_std]
search:
  max_round_trip: {max: 1.0, resolution: 0.02}
  theory_round_trip:
