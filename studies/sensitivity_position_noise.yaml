# A sensitivity study (docs/studies/sensitivity.md; `make studies`): every scheme with one
# parameter varied about the paper's value, the rest as in config/paper.yaml; per point the
# metrics and the verdict at the file's own delays (T1 = T2 = 50 ms) and the largest round
# trip that passes the comparison's criterion (teleop_runs.criteria), by bisection up to 1 s
# (50 ms resolution). The 12 s compressed path of the stability maps.
# Position measurement noise: white Gaussian, std σ_x (rad), the same on both sides, each
# side its own stream; the velocity measured without noise.
# Five realisations of the noise per point: the axis group master.sensing.seed =
# slave.sensing.seed (0..4). The two sides may share the integer: a side's stream is
# seeded from SHA-256 of teleop-sensing:<seed>:<side> (teleop_plants.sensing.stream_seed),
# so the side's name makes the master's and the slave's streams independent, and each
# seed a stream of its own. The document's verdict holds over all five.
#   teleop-study studies/sensitivity_position_noise.yaml
scenario: ../config/paper.yaml
set: [duration=12, path.t_rise=1, path.rise_time=3, path.t_fall=8, path.fall_time=2]
axes:
  controller: [impedance, smc, pd, wave, tdpa]
  master.sensing.x_std: [0.0, 1.0e-5, 1.0e-4, 1.0e-3, 1.0e-2]
  slave.sensing.x_std: [0.0, 1.0e-5, 1.0e-4, 1.0e-3, 1.0e-2]
  master.sensing.seed: [0, 1, 2, 3, 4]
  slave.sensing.seed: [0, 1, 2, 3, 4]
zip: [[master.sensing.x_std, slave.sensing.x_std],
      [master.sensing.seed, slave.sensing.seed]]
metrics: [tracking_rms, peak_penetration, hold_force_mean, hold_force_std]
search:
  max_round_trip: {max: 1.0, resolution: 0.05}
