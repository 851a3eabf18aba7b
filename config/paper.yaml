# The paper's scenario (Tabatabaei, Zaeri, Vahedi 2020): the single source of truth for every
# parameter. Units: rad, rad/s, s, N·m, kg·m², N·m·s/rad, N·m/rad.
# Values marked "assumed" are not given by the paper (README, "Assumptions").
dt: 0.001            # s, sample time (assumed)
duration: 50.0       # s, the paper's figures span 0-50 s
controller: smc      # a registered controller (teleop-sim --help lists them); --controller overrides
case: nominal        # one of `cases` below; the selection --case overrides

scale:
  kp: 1.0            # position scale factor, master to slave (assumed)
  kf: 1.0            # force scale factor, slave to master (assumed)

channel:
  T1: 0.05           # s, master-to-slave delay (assumed)
  T2: 0.05           # s, slave-to-master delay (assumed)
  # What the relay does to each direction on top of the delay (teleop_channel.impairments;
  # docs/faults.md). Seeded: a lock-step run with impairments is reproducible bit for bit.
  # All off here: the paper's perfect channel.
  impairments:
    seed: 0                # RNG seed; each direction draws from its own streams
    jitter_steps: 0        # J: each sample 0..J extra samples late (uniform)
    reorder: false         # false: a late sample also delays the ones after it
    loss:
      model: none          # none | bernoulli | gilbert_elliott
      p: 0.0               # bernoulli: P(a sample is lost)
      p_good_to_bad: 0.0   # gilbert_elliott: P(good -> bad) per sample
      p_bad_to_good: 1.0   #                  P(bad -> good) per sample
      loss_good: 0.0       #                  P(loss) in the good state
      loss_bad: 1.0        #                  P(loss) in the bad state
    duplicate_p: 0.0       # P(a delivered sample is delivered a second time)
    duplicate_max_lag: 1   # the copy arrives 1..this many samples after the original

# Link-loss watchdog: a side that gets no new remote sample for `timeout` enters its safe
# state (master: no force feedback; slave: holds its position), and leaves it when samples
# come back (docs/faults.md). Real-time mode always; lock-step runs only if in_lockstep
# (then on simulated time k dt, so the run stays deterministic).
watchdog:
  timeout: 0.1         # s
  in_lockstep: false

master:
  plant: {m: 0.2, c: 0.5}              # true robot (assumed)
  nominal: {m_hat: 0.2, c_hat: 0.5}    # the controller's model
  observer: {gain: 10.0, m_hat: null, c_hat: null}   # L_h (Table 1); model null = nominal
  impedance: {m_bar: 0.1, c_bar: 0.5, k_bar: 0.2}    # Table 1
  sliding: {k_g: 2.0, phi: 0.5}        # K_gm, φ_m (assumed; README, "Assumptions")

slave:
  plant: {m: 0.025, c: 0.1}            # true robot (assumed)
  nominal: {m_hat: 0.025, c_hat: 0.1}  # the controller's model; Table 2 scales it
  observer: {gain: 10.0, m_hat: null, c_hat: null}   # L_e (Table 1); model null = nominal
  impedance: {m_bar: 0.0125, c_bar: 0.7, k_bar: 20.0} # Table 1
  sliding: {k_g: 2.0, phi: 0.5}        # K_gs, φ_s (assumed; README, "Assumptions")

operator: {k_h: 50.0, b_h: 5.0}        # hand spring-damper (assumed)
# Optional sections, absent here (every key at its default: the paper's scenario; a section
# may give some keys only; docs/sampled_data.md):
#   master.sensing / slave.sensing: what each station measures of its robot: white Gaussian
#     noise x_std (rad), v_std (rad/s), then quantisation x_quantum (rad), v_quantum (rad/s);
#     velocity: measured | differenced (from the measured position); seed (integer).
#     Defaults 0, 0, 0, 0, measured, 0: the true state.
#   operator.active: the hand's own force push + amplitude sin(2π frequency (t − t_start))
#     (N·m, N·m, Hz, s). Defaults 0, 0, 8, 0: a passive hand.
wall: {x_w: 1.5, k_w: 1000.0, b_w: 1.0}   # hard wall at 1.5 rad (stiffness assumed)

path:                # minimum-jerk rise and fall of x_d (assumed; meets the wall near 18 s)
  t_rise: 10.0
  rise_time: 12.0
  level: 2.0
  t_fall: 34.0
  fall_time: 12.0

# `pd` (teleop_control/pd.py): position-position PD coupling with damping injection (Nuño
# et al. 2011): master spring toward x_s^T/kp plus damping, slave spring toward kp x_m^T plus
# damping (N·m/rad, N·m·s/rad; assumed: equal springs, so the operator feels the slave's
# spring force). Damping condition 4 b_m b_s >= k_m k_s (T1 + T2 + 2 J dt)^2 (docs/
# derivation.md §12): these gains meet it up to a 141 ms round trip. damping_check: warn
# (one line on stderr, the run goes ahead) or refuse (exit 2).
pd: {k_m: 20.0, b_m: 2.0, k_s: 20.0, b_s: 1.0, damping_check: warn}

# `wave` (teleop_control/wave.py): wave variables (Niemeyer & Slotine 2004; docs/derivation.md
# §10). b: wave impedance (N·m·s/rad); k_s, b_s: the slave's PD on its command x_sd (N·m/rad,
# N·m·s/rad; b_s is replaced by b when matching); matching: impedance matching at the slave;
# filter_hz: first-order low-pass on each received wave (Hz, 0 = off); integrals: send the
# wave integral (position drift compensation). Assumed values. Requires kp = kf = 1.
wave: {b: 5.0, k_s: 20.0, b_s: 1.0, matching: true, filter_hz: 10.0, integrals: true}

# `tdpa` (teleop_control/tdpa.py): time-domain passivity approach, position-force on a
# time-delay power network (Ryu, Artigas, Preusche 2010; docs/derivation.md §11). k_s, b_s: the
# slave's PD on its command x_sd (N·m/rad, N·m·s/rad on the velocity error); b_m: the master's
# local damping (N·m·s/rad); pc: passivity controllers on; drift: position drift compensation with
# drift_gain (1/s). Assumed values. Requires kp = kf = 1.
tdpa: {k_s: 20.0, b_s: 1.0, b_m: 1.0, pc: true, drift: true, drift_gain: 2.0}

# Table 2: scale factors on the slave's nominal model (m̂s, ĉs); the observer's model follows
# it where it is null above.
cases:
  nominal: {m_hat_scale: 1.0, c_hat_scale: 1.0}
  over: {m_hat_scale: 3.0, c_hat_scale: 3.0}
  under: {m_hat_scale: 0.5, c_hat_scale: 0.5}

# The transparency experiment (teleop-report; docs/report/REPORT.md, "Transparency"): a
# multisine added to the operator's hand, in free space and against the wall. Off here: every
# other run is the paper's scenario unchanged. The report turns it on per run (enabled=true,
# and the path that holds the slave in free space or against the wall).
excitation:
  enabled: false
  quantity: position   # position: added to the hand's x_d (rad); force: added to f_h (N·m)
  rms: 0.01            # rad (or N·m), steady-state RMS of the sum (keeps |s| < φ)
  omega_min: 0.1       # rad/s: the base line; one period 2π/omega_min ≈ 62.8 s
  omega_max: 30.0      # rad/s: the highest line
  lines: 30            # log-spaced multiples of the base line (duplicates merged)
  t_start: 25.0        # s: after the slave has settled against the wall
  periods: 4           # the first (fade-in, settling) is discarded, three are averaged
