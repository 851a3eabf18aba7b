# Stiffness discrimination (docs/studies/stiffness_discrimination.md; `make studies`): does
# the operator feel a change of wall stiffness? Per scheme, the impedance Z_t = F_h/V_m felt
# in held contact, measured by the transparency Bode (teleop_analysis.compare.bode: H1 over
# 8 periods of a 4 s force multisine at the hand, γ² per tone) over a sweep of the wall's
# k_w, at the file's own round trip (T1 = T2 = 50 ms). The 12 s compressed path of the
# stability maps (the Bode holds the slave on the wall throughout).
#   teleop-study studies/stiffness_discrimination.yaml
scenario: ../config/paper.yaml
set: [duration=12, path.t_rise=1, path.rise_time=3, path.t_fall=8, path.fall_time=2]
axes:
  controller: [impedance, smc, pd, wave, tdpa]
  wall.k_w: [300.0, 1000.0, 3000.0, 10000.0]    # N·m/rad
metrics: []
search:
  wall_impedance:
