# A sensitivity study (docs/studies/sensitivity.md; `make studies`): every scheme with one
# parameter varied about the paper's value, the rest as in config/paper.yaml; per point the
# metrics and the verdict at the file's own delays (T1 = T2 = 50 ms) and the largest round
# trip that passes the comparison's criterion (teleop_runs.criteria), by bisection up to 1 s
# (50 ms resolution). The 12 s compressed path of the stability maps.
# Master-side model error: the controller's (and its observer's) model of the master robot,
# m̂_m and ĉ_m, at half, once and twice the true m_m = 0.2 kg·m², c_m = 0.5 N·m·s/rad
# (Table 2 scales only the slave's model).
#   teleop-study studies/sensitivity_master_model.yaml
scenario: ../config/paper.yaml
set: [duration=12, path.t_rise=1, path.rise_time=3, path.t_fall=8, path.fall_time=2]
axes:
  controller: [impedance, smc, pd, wave, tdpa]
  master.nominal.m_hat: [0.1, 0.2, 0.4]
  master.nominal.c_hat: [0.25, 0.5, 1.0]
zip: [[master.nominal.m_hat, master.nominal.c_hat]]
metrics: [tracking_rms, peak_penetration, hold_force_mean, hold_force_std]
search:
  max_round_trip: {max: 1.0, resolution: 0.05}
