# A sensitivity study (docs/studies/sensitivity.md; `make studies`): every scheme with one
# parameter varied about the paper's value, the rest as in config/paper.yaml; per point the
# metrics and the verdict at the file's own delays (T1 = T2 = 50 ms) and the largest round
# trip that passes the comparison's criterion (teleop_runs.criteria), by bisection up to 1 s
# (50 ms resolution). The 12 s compressed path of the stability maps.
# Position measurement noise: white Gaussian, std σ_x (rad), the same on both sides, each
# side its own stream (seed 0); the velocity measured without noise.
#   teleop-study studies/sensitivity_position_noise.yaml
scenario: ../config/paper.yaml
set: [duration=12, path.t_rise=1, path.rise_time=3, path.t_fall=8, path.fall_time=2]
axes:
  controller: [impedance, smc, pd, wave, tdpa]
  master.sensing.x_std: [0.0, 1.0e-5, 1.0e-4, 1.0e-3, 1.0e-2]
  slave.sensing.x_std: [0.0, 1.0e-5, 1.0e-4, 1.0e-3, 1.0e-2]
zip: [[master.sensing.x_std, slave.sensing.x_std]]
metrics: [tracking_rms, peak_penetration, hold_force_mean, hold_force_std]
search:
  max_round_trip: {max: 1.0, resolution: 0.05}
