# Z-width (docs/studies/z_width.md; `make studies`): per scheme and round trip, the range of
# impedances the operator can be given. Its lower end: the smallest |Z_t| felt moving the
# master in free space, measured by the transparency Bode (teleop_analysis.compare.bode:
# H1 over 8 periods of a 4 s force multisine at the hand, γ² per tone) with the wall moved
# out of reach; its upper end: the stiffest wall k_w whose run passes the comparison's
# criterion (teleop_runs.criteria through teleop_analysis.compare.measures.failure_mode:
# bounded, contact sustained in the held window and not oscillating), by bisection on
# log10 k_w over [100, 1e6] N·m/rad to 0.1 decade. The 12 s compressed path of the
# stability maps (the Bode holds the slave on its level throughout).
#   teleop-study studies/z_width.yaml
scenario: ../config/paper.yaml
set: [duration=12, path.t_rise=1, path.rise_time=3, path.t_fall=8, path.fall_time=2]
axes:
  controller: [impedance, smc, pd, wave, tdpa]
  round_trip: [0.02, 0.1, 0.2]          # s: T1 = T2 = half
metrics: []
search:
  max_wall_stiffness: {min: 100, max: 1.0e6, resolution: 0.1}
  free_space_impedance:
