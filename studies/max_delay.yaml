# The largest stable round trip of each controller in each Table 2 case, on the paper's
# scenario (50 s), by the comparison's bisection (teleop_analysis.compare.maxdelay: a run
# fails on divergence, or on a late-hold contact that is not kept or oscillates), to 10 ms
# up to 2 s, the limit of teleop-compare; beside it the metrics of the run at the file's own
# delays (T1 = T2 = 50 ms). The bisection tries the limit first and assumes the passing
# delays form one interval from one sample up; for smc they do not: with a 1 s limit smc
# passes at the limit in the nominal and over cases, while COMPARISON.md (2 s) finds the
# nominal case failing already at one sample. Read smc's rows beside the delay matrix.
#   teleop-study studies/max_delay.yaml            # 15 points on a local cluster
#   teleop-study studies/max_delay.yaml --cluster slurm --jobs 15
scenario: ../config/paper.yaml
axes:
  controller: [impedance, smc, pd, wave, tdpa]
  case: [nominal, over, under]
metrics: [tracking_rms, peak_penetration, hold_force_mean, hold_force_std]
search:
  max_round_trip: {max: 2.0, resolution: 0.01}
slurm: {cores: 1, memory: 2GB, walltime: "02:00:00", jobs: 15}
