"""The generalised-momentum observer and the joint-space laws: their reduction to the paper's
1-DOF observer (eqs. 5-7, 15-16) and laws (eqs. 18, 26, 19-27) for n = 1 and a constant
mass; the MuJoCo arm against the analytic model; the observer on a moving arm in MuJoCo."""

from __future__ import annotations

import math

import numpy as np
import pytest

from teleop_control.paper import (master_impedance_torque, master_sliding_variable,
                                  slave_impedance_torque, slave_sliding_variable,
                                  tracking_error)
from teleop_control.paper_arm import MasterArmImpedanceLaw, SlaveArmImpedanceLaw
from teleop_plants.arm import (ArmParams, WallSpec, coriolis_torque, gravity_torque,
                               inertia_matrix, mdot_times_v, tip_jacobian, tip_position)
from teleop_plants.joint_laws import ArmModel, JointView
from teleop_plants.laws import ImpedanceParams, NominalModel, SlidingParams, sliding_term
from teleop_plants.momentum import MomentumObserver
from teleop_plants.mujoco_arm import MujocoArm
from teleop_plants.observer import (MASTER_SIGN, SLAVE_SIGN, ObserverParams,
                                    observer_estimate, observer_init, observer_update)
from teleop_plants.plant import PlantParams, PlantState, rk4_step

ARM = ArmParams(length=(0.3, 0.25), mass=(1.0, 0.6), com=(0.15, 0.125),
                inertia=(0.0075, 0.003125), damping=(0.1, 0.05))
DT = 0.001


@pytest.mark.parametrize("sign", [MASTER_SIGN, SLAVE_SIGN])
def test_momentum_observer_is_the_papers_observer_bit_for_bit_for_one_joint(sign):
    """n = 1, M = m constant, no bias, M' = 0: the same numbers as teleop_plants.observer,
    on a 1-DOF plant driven through RK4 with an external force (every estimate equal)."""
    m, c, L = 0.025, 0.1, 10.0
    params = ObserverParams(gain=L, m_hat=m, c_hat=c, sign=sign)
    plant = PlantParams(m=m, c=c)
    state = PlantState(0.0, 0.3)
    paper = observer_init(params, state.v)
    mom = MomentumObserver([L], sign, DT)
    M, zero, damping = np.array([[m]]), np.zeros(1), np.array([c])
    rng = np.random.default_rng(1)
    force = lambda t, x, v: 1.5 * math.sin(3.0 * t) - 20.0 * x   # noqa: E731
    for k in range(3000):
        t = k * DT
        expected = observer_estimate(params, paper, state.v)
        got = mom.estimate(M, np.array([state.v]))
        assert got[0] == expected          # bit for bit
        tau = float(rng.normal()) - 2.0 * state.x
        paper = observer_update(params, paper, DT, state.v, tau)
        mom.update(np.array([state.v]), np.array([tau]), zero, damping, zero)
        assert mom.z[0] == paper.z
        state = rk4_step(plant, state, t, DT, tau, force)


def _view(**arrays) -> JointView:
    v = JointView()
    v.k = 0.0
    for name, value in arrays.items():
        setattr(v, name, np.array([value]))
    return v


def _values(smc_gain: float = 2.0) -> dict:
    side = lambda m_bar, c_bar, k_bar: {   # noqa: E731
        "impedance": {"m_bar": [m_bar], "c_bar": [c_bar], "k_bar": [k_bar]},
        "sliding": {"k_g": [smc_gain], "phi": [0.05]}}
    return {"master": side(0.1, 0.5, 0.2), "slave": side(0.0125, 0.7, 20.0),
            "scale": {"kp": 1.3, "kf": 0.8}, "robots": {"q0": [0.0]}}


@pytest.mark.parametrize("smc", [False, True])
def test_joint_space_laws_reduce_to_eqs_18_and_26_for_one_joint(smc):
    """M̂ = m̂ constant, n̂ = 0, q_0 = 0: the joint-space laws give the 1-DOF torques of
    teleop_control.paper (to rounding: the terms are grouped differently)."""
    values = _values()
    master, slave = MasterArmImpedanceLaw(values, DT, smc), SlaveArmImpedanceLaw(values, DT, smc)
    mi, si = ImpedanceParams(0.1, 0.5, 0.2), ImpedanceParams(0.0125, 0.7, 20.0)
    mn, sn = NominalModel(0.2, 0.5), NominalModel(0.025, 0.1)
    sliding = SlidingParams(2.0, 0.05)
    kp, kf = 1.3, 0.8
    rng = np.random.default_rng(7)
    jm, js = 0.0, 0.0                       # the 1-DOF sliding integrals, by hand
    vm0 = vt0 = None
    for k in range(200):
        x, v, fh, fe_T = rng.normal(size=4)
        tau, fe_used, _, (s, sw) = master.step(
            k, np.array([x]), np.array([v]), np.array([fh]),
            ArmModel(np.array([[mn.m_hat]]), np.zeros(1), np.array([mn.c_hat])),
            _view(f_e_hat=fe_T), False)
        vm0 = v if vm0 is None else vm0
        s_ref = master_sliding_variable(mi, v, vm0, jm)
        tau_ref = master_impedance_torque(mn, mi, kf, x, v, fh, fe_T) - (
            sliding_term(sliding, s_ref) if smc else 0.0)
        assert fe_used[0] == fe_T
        assert tau[0] == pytest.approx(tau_ref, rel=1e-12, abs=1e-12)
        assert s[0] == pytest.approx(s_ref, rel=1e-12, abs=1e-12)
        jm += DT * (mi.c_bar * v + mi.k_bar * x - fh + kf * fe_T)

        xs, vs, fe, xm, vmT, fhT, feTT = rng.normal(size=7)
        tau, held, _, (a_m_T, x_tilde, s, sw) = slave.step(
            k, np.array([xs]), np.array([vs]), np.array([fe]),
            ArmModel(np.array([[sn.m_hat]]), np.zeros(1), np.array([sn.c_hat])),
            _view(x_m=xm, v_m=vmT, f_h_hat=fhT, f_e_hat_T=feTT), False)
        xt, vt = tracking_error(kp, xs, vs, xm, vmT)
        a_ref = (fhT - kf * feTT - mi.c_bar * vmT - mi.k_bar * xm) / mi.m_bar
        vt0 = vs if vt0 is None else vt0      # x̃'(0) = x_s'(0): the master starts at rest
        s_ref = slave_sliding_variable(si, vt, vt0, js)
        tau_ref = slave_impedance_torque(sn, si, kp, vs, xt, vt, a_ref, fe) - (
            sliding_term(sliding, s_ref) if smc else 0.0)
        assert tau[0] == pytest.approx(tau_ref, rel=1e-12, abs=1e-11)
        assert a_m_T[0] == pytest.approx(a_ref, rel=1e-12, abs=1e-12)
        assert x_tilde[0] == pytest.approx(xt, rel=1e-12, abs=1e-15)
        js += DT * (si.c_bar * vt + si.k_bar * xt + fe)


# ---- the MuJoCo arm ---------------------------------------------------------------------------
@pytest.mark.parametrize("q", [(0.0, 0.0), (-0.33, 2.04), (0.8, -0.85), (2.5, 1.0)])
def test_mujoco_inertia_and_bias_equal_the_analytic_model(q):
    arm = MujocoArm(ARM, 9.81, DT, q)
    v = np.array([0.7, -1.3])
    arm.data.qvel[:] = v
    arm.sense()
    assert np.allclose(arm.M, inertia_matrix(ARM, q), rtol=1e-12, atol=1e-14)
    expected = coriolis_torque(ARM, q, v) + gravity_torque(ARM, q, 9.81)
    assert np.allclose(arm.bias, expected, rtol=1e-7, atol=1e-9)
    assert np.allclose(arm.tip, tip_position(ARM, q), atol=1e-14)
    assert np.allclose(arm.jacobian(), tip_jacobian(ARM, q), atol=1e-14)


def test_contact_torque_is_the_jacobian_transpose_of_the_contact_force():
    """Frictionless contact: the wall's force passes through the tip sphere's centre, so
    -qfrc_constraint = J_tip^T f (f from mj_contactForce, in the world frame)."""
    import mujoco
    wall = WallSpec(x_w=0.42, radius=0.01, solref=(0.004, 1.0),
                    solimp=(0.9, 0.95, 0.001, 0.5, 2.0))
    q_touch = np.array([-0.0633, 1.1307])          # tip at (0.42, 0.2): inside by 1 cm
    arm = MujocoArm(ARM, 9.81, DT, q_touch, wall)
    arm.sense()
    assert arm.contacts == 1
    tau = arm.bias + np.array([1.0, 0.5])          # holds the arm, pushes into the wall
    J = np.array(arm.jacobian())
    arm.actuate(tau)
    d = arm.data
    local = np.zeros(6)
    mujoco.mj_contactForce(arm.model, d, 0, local)
    frame = d.contact[0].frame.reshape(3, 3)
    f_world = frame.T @ local[:3]                  # force on geom 1 (the wall)... sign below
    f_plane = np.array([f_world[0], f_world[2]])
    tau_e = np.array(arm.contact_torque())
    assert np.linalg.norm(tau_e) > 0.1
    assert np.allclose(np.abs(tau_e), np.abs(J.T @ f_plane), rtol=1e-9, atol=1e-12)
    assert tau_e @ (J.T @ np.array([1.0, 0.0])) > 0   # the arm pushes the wall along +x


def test_momentum_observer_tracks_an_external_force_on_a_moving_arm():
    """A tip force (MuJoCo xfrc_applied, unseen by the observer) on an arm swinging under
    gravity and a sinusoidal torque: the estimate is J^T f through the first-order filter
    L/(s + L) (the observer's design, exact model), to a small fraction of |J^T f| (the
    sampled model terms); without the M' q' term it is not (it matters once the arm moves)."""
    L = 30.0
    a = math.exp(-L * DT)

    def run(mdot: str) -> tuple[float, float]:
        arm = MujocoArm(ARM, 9.81, DT, (0.3, 1.2))
        obs = MomentumObserver([L, L], SLAVE_SIGN, DT)
        body = arm.model.nbody - 1
        prev, worst, lagged, peak = None, 0.0, np.zeros(2), 0.0   # lagged: L/(s + L) of truth
        for k in range(4000):
            t = k * DT
            arm.sense()
            M = arm.M.copy()
            f_hat = obs.estimate(M, arm.v)
            f_tip = np.array([2.0 * math.sin(0.5 * t), -1.0])     # N, on the tip
            J = np.array(arm.jacobian())
            tau = arm.bias + np.array([0.8 * math.sin(4 * t), 0.5 * math.cos(5 * t)])
            if mdot == "exact":
                mdot_v = mdot_times_v(ARM, arm.q.copy(), arm.v.copy())
            elif mdot == "backward" and prev is not None:
                mdot_v = (M - prev) @ arm.v / DT
            else:
                mdot_v = np.zeros(2)
            prev = M
            obs.update(arm.v, tau, arm.bias, np.array(ARM.damping), mdot_v)
            arm.data.xfrc_applied[body, :3] = [f_tip[0], 0.0, f_tip[1]]
            arm.data.xfrc_applied[body, 3:] = np.cross(
                arm.data.site_xpos[0] - arm.data.xipos[body], [f_tip[0], 0.0, f_tip[1]])
            truth = -(J.T @ f_tip)            # slave sign: the torque the arm exerts
            if t > 1.0:
                worst = max(worst, float(np.max(np.abs(f_hat - lagged))))
                peak = max(peak, float(np.max(np.abs(truth))))
            lagged = a * lagged + (1.0 - a) * truth
            arm.actuate(tau)
        return worst, peak
    (backward, peak), (exact, _), (none, _) = run("backward"), run("exact"), run("none")
    print(f"worst |f_hat - L/(s+L) J^T f| (|J^T f| <= {peak:.3f} N·m): backward M' "
          f"{backward:.4f}, exact M' {exact:.4f}, without the term {none:.4f} N·m")
    assert backward < 0.1 * peak
    assert abs(backward - exact) < 0.1 * exact    # the backward difference costs nothing
    assert none > 10 * backward
