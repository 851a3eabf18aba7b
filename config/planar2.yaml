# The 2-DOF scenario: the paper's scheme on two 2-link planar arms in a vertical
# plane, the slave and its wall stepped by MuJoCo. Validated by teleop_scenario.arm (the
# schema of n-joint arms); run it with `teleop-sim --config config/planar2.yaml` or
# `teleop-launch --config config/planar2.yaml`. Units: m, kg, kg·m², rad, rad/s, s, N, N·m,
# N·m·s/rad, N·m/rad. Every value here is assumed (the paper has no n-DOF experiment).
dt: 0.001            # s, sample time (MuJoCo steps at dt too)
duration: 50.0       # s
controller: smc      # impedance | smc | pd | wave | tdpa (every one has an n-joint form)
case: nominal        # one of `cases` below

robots:
  model: planar_arm              # n-link planar arms (absent / mass_damper: the 1-DOF plants)
  joints: [shoulder, elbow]      # the joints, base to tip: they name the per-joint fields
  gravity: 9.81                  # m/s² along -y of the arm's plane (0: a horizontal arm)
  q0: [-0.3318, 2.0376]          # rad, the master's start (tip at (0.25, 0.15) m); slave kp q0

scale:
  kp: 1.0            # joint position scale, master to slave
  kf: 1.0            # joint torque scale, slave to master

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

master:              # a light haptic arm (MuJoCo model, no environment)
  arm:
    length: [0.3, 0.25]          # m
    mass: [0.6, 0.4]             # kg
    com: [0.15, 0.125]           # m from the joint
    inertia: [0.0045, 0.0020833] # kg·m² about the centre of mass (rods: m l²/12)
    damping: [0.2, 0.1]          # N·m·s/rad
  nominal: {m_scale: 1.0, c_scale: 1.0}     # the controller's model: scales of the true arm
  observer: {gain: [10.0, 10.0], m_scale: null, c_scale: null}   # L per joint; null = nominal
  impedance: {m_bar: [0.05, 0.01], c_bar: [0.5, 0.2], k_bar: [0.2, 0.1]}   # per joint
  sliding: {k_g: [0.5, 0.1], phi: [0.5, 0.5]}      # φ as the paper scenario's (rad/s)

slave:               # the remote arm, with its wall in MuJoCo
  arm:
    length: [0.3, 0.25]
    mass: [1.0, 0.6]
    com: [0.15, 0.125]
    inertia: [0.0075, 0.003125]
    damping: [0.1, 0.05]
  nominal: {m_scale: 1.0, c_scale: 1.0}     # Table 2's cases scale these
  observer: {gain: [10.0, 10.0], m_scale: null, c_scale: null}
  impedance: {m_bar: [0.025, 0.0125], c_bar: [1.4, 0.7], k_bar: [40.0, 20.0]}
  sliding: {k_g: [0.5, 0.1], phi: [0.5, 0.5]}      # φ as the paper scenario's (rad/s)

operator: {k_h: 200.0, b_h: 20.0}    # the hand in task space: N/m, N·s/m

wall:                # the plane x = x_w facing the arm, met by a sphere on the slave's tip
  x_w: 0.42          # m
  radius: 0.01       # m, the tip sphere
  solref: [0.004, 1.0]                   # MuJoCo contact: time constant (s), damping ratio
  solimp: [0.9, 0.95, 0.001, 0.5, 2.0]   # MuJoCo's default impedance

path:                # the operator's target: minimum-jerk moves between waypoints (m, s)
  times: [0.0, 2.0, 7.0, 9.0, 13.0, 30.0, 34.0, 38.0]
  x: [0.25, 0.25, 0.30, 0.30, 0.46, 0.46, 0.30, 0.25]
  y: [0.15, 0.15, 0.30, 0.30, 0.20, 0.20, 0.20, 0.15]
  # one name per segment: reach in free space, contact (the target goes 4 cm behind the wall),
  # a held push, the release, the return; the metrics are computed on these windows
  phases: [start, reach, pause, contact, hold, release, return]

pd: {k_m: [4.0, 2.0], b_m: [0.5, 0.2], k_s: [40.0, 20.0], b_s: [1.0, 0.5],   # per joint
     damping_check: warn}   # per joint 4 b_m b_s >= k_m k_s T², k_s = κ k_m (derivation §14.3)

# `wave` per joint (teleop_control/wave.py per joint; docs/derivation.md §14): b the wave impedance
# of each joint's channel (N·m·s/rad), k_s, b_s the slave's PD on its command q_sd (b_s := b
# when matching), filter_hz the low-pass on each received wave (Hz, 0 = off). Gravity
# compensated on both arms. Requires kp = kf = 1.
wave: {b: [2.0, 1.0], k_s: [40.0, 20.0], b_s: [1.0, 0.5], matching: true,
       filter_hz: [10.0, 10.0], integrals: true}

# `tdpa` per joint (teleop_control/tdpa_arm.py): a passivity observer and controller on each
# joint's port; k_s, b_s the slave's PD (N·m/rad, N·m·s/rad), b_m the master's damping,
# drift_gain (1/s). Gravity compensated on both arms. Requires kp = kf = 1.
tdpa: {k_s: [40.0, 20.0], b_s: [1.0, 0.5], b_m: [0.2, 0.1], pc: true, drift: true,
       drift_gain: [2.0, 2.0]}

cases:               # Table 2: scales on the slave's nominal model (m_scale, c_scale)
  nominal: {m_hat_scale: 1.0, c_hat_scale: 1.0}
  over: {m_hat_scale: 3.0, c_hat_scale: 3.0}
  under: {m_hat_scale: 0.5, c_hat_scale: 0.5}
