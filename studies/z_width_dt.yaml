# Z-width's upper end against the sample time (docs/studies/z_width.md; `make studies`): the
# stiffest wall held (bisection on log10 k_w as in studies/z_width.yaml) at the file's own
# round trip (T1 = T2 = 50 ms) with dt halved and doubled, for two schemes: whether the
# wall limit is the scheme's or the sampled slave-and-wall's.
#   teleop-study studies/z_width_dt.yaml
scenario: ../config/paper.yaml
set: [duration=12, path.t_rise=1, path.rise_time=3, path.t_fall=8, path.fall_time=2]
axes:
  controller: [impedance, pd]
  dt: [0.0005, 0.001, 0.002]            # s
metrics: []
search:
  max_wall_stiffness: {min: 100, max: 1.0e6, resolution: 0.1}
