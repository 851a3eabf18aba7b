# A sensitivity study (docs/studies/sensitivity.md; `make studies`): every scheme with one
# parameter varied about the paper's value, the rest as in config/paper.yaml; per point the
# metrics and the verdict at the file's own delays (T1 = T2 = 50 ms) and the largest round
# trip that passes the comparison's criterion (teleop_runs.criteria), by bisection up to 1 s
# (50 ms resolution). The 12 s compressed path of the stability maps.
# The operator model, as the scenario has it (a spring-damper hand pulling toward the path):
# soft (k_h = 10 N·m/rad, b_h = 1 N·m·s/rad), the paper's assumed (50, 5) and stiff and lightly
# damped (500, 0.5: the harsh hand of docs/stability.md's time-domain cross-check), and two
# active hands: the paper's with a force of its own (operator.active), a tremor
# A sin(2π 8 Hz t) of A = 0.5 and 2 N·m (the held contact force is about 7 N·m).
#   teleop-study studies/sensitivity_operator.yaml
scenario: ../config/paper.yaml
set: [duration=12, path.t_rise=1, path.rise_time=3, path.t_fall=8, path.fall_time=2]
axes:
  controller: [impedance, smc, pd, wave, tdpa]
  operator.k_h: [10.0, 50.0, 500.0, 50.0, 50.0]
  operator.b_h: [1.0, 5.0, 0.5, 5.0, 5.0]
  operator.active.amplitude: [0.0, 0.0, 0.0, 0.5, 2.0]
zip: [[operator.k_h, operator.b_h, operator.active.amplitude]]
metrics: [tracking_rms, peak_penetration, hold_force_mean, hold_force_std]
search:
  max_round_trip: {max: 1.0, resolution: 0.05}
