# A sensitivity study (docs/studies/sensitivity.md; `make studies`): every scheme with one
# parameter varied about the paper's value, the rest as in config/paper.yaml; per point the
# metrics and the verdict at the file's own delays (T1 = T2 = 50 ms) and the largest round
# trip that passes the comparison's criterion (teleop_runs.criteria), by bisection up to 1 s
# (50 ms resolution). The 12 s compressed path of the stability maps.
# Encoder quantisation: the position rounded to the nearest multiple of q_x (rad), the same
# on both sides, and the velocity the backward difference of the quantised position (an
# encoder alone, as on most haptic devices: a velocity resolution q_x/dt). q_x = 0: the
# exact position, differenced. A 14-bit encoder on the joint is 2π/16384 = 3.8e-4 rad.
#   teleop-study studies/sensitivity_quantisation.yaml
scenario: ../config/paper.yaml
set: [duration=12, path.t_rise=1, path.rise_time=3, path.t_fall=8, path.fall_time=2,
      master.sensing.velocity=differenced, slave.sensing.velocity=differenced]
axes:
  controller: [impedance, smc, pd, wave, tdpa]
  master.sensing.x_quantum: [0.0, 1.0e-5, 1.0e-4, 1.0e-3, 1.0e-2]
  slave.sensing.x_quantum: [0.0, 1.0e-5, 1.0e-4, 1.0e-3, 1.0e-2]
zip: [[master.sensing.x_quantum, slave.sensing.x_quantum]]
metrics: [tracking_rms, peak_penetration, hold_force_mean, hold_force_std]
search:
  max_round_trip: {max: 1.0, resolution: 0.05}
