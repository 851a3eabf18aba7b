"""Synthetic arm runs for the tests: columns with a prescribed normal tip force, whose
metrics have analytic answers (``from arm_traces import ...``; conftest.py puts this
directory on sys.path)."""
from __future__ import annotations

import numpy as np


def synthetic_arm_run(sc, f_n, p_err=None, f_hat=None):
    """Columns of a run whose slave sits at the start angles with a normal tip force f_n(t)
    (N, a joint torque J_s^T (f_n, 0)), the master at the same angles (zero tracking error)
    plus ``p_err(t)`` (m, added to the slave's tip x), the hand pushing exactly the wall's
    force T2 later, and the observer exact (or estimating the normal force ``f_hat(t)``)."""
    from teleop_plants.arm import tip_jacobians
    from teleop_scenario import arm as arm_scenario
    joints = arm_scenario.joints(sc)
    n = sc.steps
    t = np.arange(n) * sc.dt
    q = np.tile(arm_scenario.initial_angles(sc, "slave"), (n, 1))
    J = tip_jacobians(arm_scenario.arm_params(sc, "slave"), q)          # n × 2 × joints
    f = np.stack([f_n(t), np.zeros(n)], axis=1)
    tau_e = np.einsum("kij,ki->kj", J, f)
    est = tau_e if f_hat is None else np.einsum(
        "kij,ki->kj", J, np.stack([f_hat(t), np.zeros(n)], axis=1))
    f_late = np.stack([np.concatenate([np.zeros(sc.d2), f[:n - sc.d2, 0]]), np.zeros(n)], 1)
    tau_h = np.einsum("kij,ki->kj", J, f_late)
    err = np.zeros(n) if p_err is None else p_err(t)
    cols = {"t": t, "p_s_x": 0.3 + err, "p_s_y": np.full(n, 0.2), "p_m_x": np.full(n, 0.3),
            "p_m_y": np.full(n, 0.2)}
    cols.update({f"{v}__{j}": np.zeros(n) for v in ("v_m", "v_s") for j in joints})
    for i, j in enumerate(joints):
        for name, v in (("x_s", q[:, i]), ("x_m", q[:, i]), ("f_e", tau_e[:, i]),
                        ("f_e_hat", est[:, i]), ("f_h", tau_h[:, i]),
                        ("f_h_hat", tau_h[:, i])):
            cols[f"{name}__{j}"] = v
    return cols


# the path of the synthetic runs: first move 2 s, hold [13, 30) s (planar2.yaml's)
SYN = ["duration=40.0"]


def follows_path(t):
    """A force that merely follows the path: ramps up with the push (9-13 s), holds 5 N,
    ramps down on the release (30-34 s)."""
    return 5.0 * np.clip((t - 10.0) / 3.0, 0.0, 1.0) * np.clip((34.0 - t) / 4.0, 0.0, 1.0)
