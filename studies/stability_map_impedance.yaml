# A stability map (docs/studies/stability_maps.md; `make studies`): the largest round trip
# that passes the comparison's criterion (teleop_runs.criteria through
# teleop_analysis.compare.measures.failure_mode: bounded, contact sustained in the held window
# and not oscillating), by bisection on T1 = T2 up to 1 s (20 ms resolution), over a 4 x 4
# grid of the scheme's two main gains, beside what the analysis certifies at the same gains.
# A 12 s scenario: the paper's path compressed (rise at 1 s over 3 s, hold to 8 s, fall
# over 2 s), so that a point costs a few short runs.
# The observers at L = 2 /s (docs/stability.md's map): at Table 1's L = 10 /s the master's
# Re h11 < 0 and Llewellyn certifies no delay at any gains.
#   teleop-study studies/stability_map_impedance.yaml
scenario: ../config/paper.yaml
set: [controller=impedance, duration=12, path.t_rise=1, path.rise_time=3, path.t_fall=8,
      path.fall_time=2, master.observer.gain=2, slave.observer.gain=2]
axes:
  slave.impedance.k_bar: [2, 8, 20, 50]       # N·m/rad, the slave's target stiffness
  slave.impedance.c_bar: [0.2, 0.7, 2.0, 5.0] # N·m·s/rad, its target damping
metrics: [tracking_rms, hold_force_mean, hold_force_std]
search:
  max_round_trip: {max: 1.0, resolution: 0.02}
  theory_round_trip:
