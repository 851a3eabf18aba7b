# Written by `python -m teleop_analysis.study.documents tuning` (docs/studies/tuning.md):
# per controller the --set items of the gains the fair tuning chose (studies/tuning_*.yaml).
impedance:
- slave.impedance.k_bar=40.0
- slave.impedance.c_bar=1.4
smc:
- slave.sliding.k_g=1.0
- slave.sliding.phi=0.25
pd:
- pd.k_m=80.0
- pd.k_s=80.0
- pd.b_m=0.5
- pd.b_s=0.25
wave:
- wave.b=5.0
- wave.filter_hz=5.0
tdpa:
- tdpa.k_s=10.0
- tdpa.b_s=4.0
