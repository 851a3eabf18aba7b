# Fair tuning (docs/studies/tuning.md; `make studies`): every scheme gets the same budget, 25
# evaluations of the same objective: its two main gains, each at 1/4, 1/2, 1, 2 and 4 times
# its default, crossed. The objective is the free-motion tracking RMS (teleop_runs metrics)
# among the runs that pass the comparison's criterion (teleop_runs.criteria: bounded, contact
# sustained and not oscillating in the held window). The tuning scenario is not the test
# scenario: a nearer, stiffer wall (x_w = 1.2 rad, k_w = 3000 N·m/rad), a lower path
# (level 1.6 rad) compressed to 12 s, a 200 ms round trip.
#   teleop-study studies/tuning_wave.yaml
scenario: ../config/paper.yaml
set: [duration=12, path.t_rise=1, path.rise_time=3, path.t_fall=8, path.fall_time=2,
      path.level=1.6, wall.x_w=1.2, wall.k_w=3000, channel.T1=0.1, channel.T2=0.1, controller=wave]
axes:
  wave.b: [1.25, 2.5, 5.0, 10.0, 20.0]
  wave.filter_hz: [2.5, 5.0, 10.0, 20.0, 40.0]
metrics: [tracking_rms, peak_penetration, hold_force_mean, hold_force_std]
