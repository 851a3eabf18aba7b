# A stability map on the 2-DOF arms (docs/studies/stability_maps.md, its arms section; `make
# studies`): the largest round trip that passes the arms' criterion
# (teleop_analysis.njoint_stability.verdict: bounded, contact sustained in the held window and
# not oscillating, both arms at rest over the last 3 s), by bisection on T1 = T2 up to 1 s (20 ms
# resolution), over a 4 x 4 grid of the scheme's two main gains, beside what the arms' analysis
# certifies (teleop_analysis.njoint_stability.theory). Each value is one gain per joint
# (shoulder, elbow): planar2.yaml's own gains scaled by the factors of the 1-DOF map's grid
# (studies/stability_map_tdpa.yaml) on paper.yaml's. A 20 s scenario: planar2's path
# compressed (reach 0.5-2.5 s, contact 3-5 s, hold to 9 s, release and return to 12.5 s), then
# 7.5 s to come to rest: the criterion looks at the last 3 s, and 0.5 s after the return the
# arms of wave and pd are still moving at round trips they hold in contact (wave at 0.3 s:
# 0.096 rad/s; pd at 0.6 s: 0.063 rad/s; both at rest after 4.5 s).
#   teleop-study studies/stability_map_arm_tdpa.yaml
scenario: ../config/planar2.yaml
set: [controller=tdpa, duration=20, "path.times=[0.0, 0.5, 2.5, 3.0, 5.0, 9.0, 11.0, 12.5]"]
axes:
  # N·m/rad, the slave's PD spring: [40, 20] x (0.25, 1, 4, 16)
  tdpa.k_s: [[10.0, 5.0], [40.0, 20.0], [160.0, 80.0], [640.0, 320.0]]
  # N·m·s/rad, its damping: [1, 0.5] x (0.25, 1, 4, 16)
  tdpa.b_s: [[0.25, 0.125], [1.0, 0.5], [4.0, 2.0], [16.0, 8.0]]
metrics: [tracking_rms, hold_force_mean, hold_force_std]
search:
  max_round_trip: {max: 1.0, resolution: 0.02}
  theory_round_trip:
