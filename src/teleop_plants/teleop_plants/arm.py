"""The n-link planar arm: parameters, kinematics, the analytic model, its MuJoCo description.

The arm moves in a vertical plane with coordinates (x, y): y up, gravity g along -y (g = 0
makes it a horizontal arm). Link i (i = 0 .. n-1) has length l_i, mass m_i, its centre of
mass at c_i along the link and the inertia I_i about its centre of mass (axis normal to the
plane); joint i has viscous damping d_i. Joint angles are relative (q_i is link i's angle to
link i-1, q_0 to the x axis), positive counter-clockwise. Units: m, kg, kg·m², N·m·s/rad,
rad, m/s².

Dynamics (the robots of eqs. 1-2 made n-joint, nonlinear):

    M(q) q'' + C(q, q') q' + g(q) + D q' = tau + tau_ext,

M the joint-space inertia, C q' the Coriolis and centrifugal torques, g(q) the gravity
torques, D = diag(d). :func:`inertia_matrix` and :func:`gravity_torque` give M and g in
closed form (the reference the MuJoCo model is tested against); :func:`mjcf` writes the
MuJoCo model of the same arm (teleop_plants.mujoco_arm steps it).

In MuJoCo the plane (x, y) is the world's (x, z): every hinge turns about -y, so that a
positive angle lifts the arm.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ArmParams:
    """One arm: per link (tuples of length n) length, mass, centre of mass, inertia, damping."""

    length: tuple[float, ...]     # m
    mass: tuple[float, ...]       # kg
    com: tuple[float, ...]        # m, from the joint along the link
    inertia: tuple[float, ...]    # kg·m², about the centre of mass
    damping: tuple[float, ...]    # N·m·s/rad, of the joint

    @property
    def n(self) -> int:
        return len(self.length)


@dataclass(frozen=True)
class WallSpec:
    """A flat wall x = x_w (m) facing the arm (normal -x), met by the tip's sphere of
    radius ``radius`` (m); MuJoCo's contact softness ``solref`` (time constant s, damping
    ratio) and ``solimp`` (impedance d0, d_width, width m, midpoint, power)."""

    x_w: float
    radius: float
    solref: tuple[float, float]
    solimp: tuple[float, float, float, float, float]


# ---- kinematics ------------------------------------------------------------------------------
def link_angles(q: np.ndarray) -> np.ndarray:
    """Absolute angle of each link, θ_i = q_0 + ... + q_i (rad)."""
    return np.cumsum(q)


def tip_position(arm: ArmParams, q: np.ndarray) -> np.ndarray:
    """The end effector (tip of the last link) in the plane, (x, y) m."""
    th = link_angles(np.asarray(q, dtype=float))
    lengths = np.asarray(arm.length)
    return np.array([np.sum(lengths * np.cos(th)), np.sum(lengths * np.sin(th))])


def tip_jacobian(arm: ArmParams, q: np.ndarray) -> np.ndarray:
    """J(q) (2 × n): the tip's velocity (x', y') = J q'."""
    th = link_angles(np.asarray(q, dtype=float))
    lengths = np.asarray(arm.length)
    # column j: sum over links i >= j of l_i (-sin θ_i, cos θ_i)
    jx = np.cumsum((-lengths * np.sin(th))[::-1])[::-1]
    jy = np.cumsum((lengths * np.cos(th))[::-1])[::-1]
    return np.vstack([jx, jy])


def tip_jacobians(arm: ArmParams, q: np.ndarray) -> np.ndarray:
    """J(q) of joint trajectories q (steps × n): steps × 2 × n."""
    th = np.cumsum(np.atleast_2d(np.asarray(q, dtype=float)), axis=1)
    lengths = np.asarray(arm.length)
    jx = np.cumsum((-lengths * np.sin(th))[:, ::-1], axis=1)[:, ::-1]
    jy = np.cumsum((lengths * np.cos(th))[:, ::-1], axis=1)[:, ::-1]
    return np.stack([jx, jy], axis=1)


def task_forces(arm: ArmParams, q: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """The tip force f (steps × 2, N) whose joint torques are tau = J(q)^T f (least squares,
    the pseudo-inverse, where J is not square): the task-space view of joint torques
    (q, tau: steps × n)."""
    JT = np.swapaxes(tip_jacobians(arm, q), 1, 2)             # steps × n × 2
    tau = np.atleast_2d(np.asarray(tau, dtype=float))
    return np.einsum("kij,kj->ki", np.linalg.pinv(JT), tau)


def inverse_kinematics_2(arm: ArmParams, p: np.ndarray, elbow_up: bool = True) -> np.ndarray:
    """Joint angles (rad) of a two-link arm whose tip is at p = (x, y); ValueError if out of
    reach. ``elbow_up``: the elbow angle q_1 > 0."""
    if arm.n != 2:
        raise ValueError("closed-form inverse kinematics is for two links")
    l1, l2 = arm.length
    x, y = float(p[0]), float(p[1])
    c2 = (x * x + y * y - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    if not -1.0 <= c2 <= 1.0:
        raise ValueError(f"point ({x:g}, {y:g}) m is out of the arm's reach")
    q1 = np.arccos(c2) * (1.0 if elbow_up else -1.0)
    q0 = np.arctan2(y, x) - np.arctan2(l2 * np.sin(q1), l1 + l2 * np.cos(q1))
    return np.array([q0, q1])


# ---- the analytic model (reference for the MuJoCo model) ------------------------------------
def _com_jacobians(arm: ArmParams, q: np.ndarray) -> list[np.ndarray]:
    """Per link, the 2 × n Jacobian of its centre of mass."""
    th = link_angles(np.asarray(q, dtype=float))
    n = arm.n
    # joint positions and centres of mass
    joints = np.zeros((n + 1, 2))
    for i in range(n):
        joints[i + 1] = joints[i] + arm.length[i] * np.array([np.cos(th[i]), np.sin(th[i])])
    out = []
    for i in range(n):
        c = joints[i] + arm.com[i] * np.array([np.cos(th[i]), np.sin(th[i])])
        J = np.zeros((2, n))
        for j in range(i + 1):
            r = c - joints[j]
            J[:, j] = (-r[1], r[0])
        out.append(J)
    return out


def inertia_matrix(arm: ArmParams, q: np.ndarray) -> np.ndarray:
    """M(q) (n × n, kg·m²): sum over links of m_i J_ci^T J_ci + I_i J_wi^T J_wi."""
    n = arm.n
    M = np.zeros((n, n))
    for i, Jc in enumerate(_com_jacobians(arm, q)):
        Jw = np.zeros(n)
        Jw[:i + 1] = 1.0
        M += arm.mass[i] * Jc.T @ Jc + arm.inertia[i] * np.outer(Jw, Jw)
    return M


def gravity_torque(arm: ArmParams, q: np.ndarray, gravity: float) -> np.ndarray:
    """g(q) (n, N·m): the joint torques gravity (g m/s² along -y) takes to hold the arm."""
    g = np.zeros(arm.n)
    for i, Jc in enumerate(_com_jacobians(arm, q)):
        g += arm.mass[i] * gravity * Jc[1]
    return g


def _inertia_gradient(arm: ArmParams, q: np.ndarray, h: float) -> np.ndarray:
    """∂M/∂q_k (n × n × n) by central differences of M (h rad)."""
    n = arm.n
    dM = np.empty((n, n, n))
    for k in range(n):
        e = np.zeros(n)
        e[k] = h
        dM[k] = (inertia_matrix(arm, q + e) - inertia_matrix(arm, q - e)) / (2.0 * h)
    return dM


def mdot_times_v(arm: ArmParams, q: np.ndarray, v: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """M'(q, q') q' (n, N·m): the term of the momentum observer (teleop_plants.momentum), by
    central differences of M (a reference for tests, not for stepping)."""
    q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
    return np.einsum("kij,k->ij", _inertia_gradient(arm, q, h), v) @ v


def coriolis_torque(arm: ArmParams, q: np.ndarray, v: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """C(q, q') q' (n, N·m) from the Christoffel symbols of M, by central differences of M
    (h rad): M' q' - ∂(½ q'ᵀ M q')/∂q (a reference for tests, not for stepping)."""
    q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
    dM = _inertia_gradient(arm, q, h)
    grad_T = 0.5 * np.einsum("kij,i,j->k", dM, v, v)   # ∂(½ q'ᵀ M q')/∂q = Cᵀ q'
    return np.einsum("kij,k->ij", dM, v) @ v - grad_T


# ---- the MuJoCo model ------------------------------------------------------------------------
def _f(x: float) -> str:
    return repr(float(x))


def mjcf(arm: ArmParams, gravity: float, dt: float, wall: WallSpec | None = None,
         tip_radius: float = 0.01, name: str = "arm") -> str:
    """The MuJoCo XML of the arm (and its wall): semi-implicit Euler at dt with the joint
    damping explicit (eulerdamp off), so that MuJoCo steps the model above; no joint limits,
    no friction: the only constraint forces are the wall's contact (frictionless, condim 1,
    so its force passes through the tip sphere's centre: tau_e = J^T f exactly)."""
    n = arm.n
    radius = wall.radius if wall is not None else tip_radius
    lines = [f'<mujoco model="{name}">',
             '  <compiler angle="radian" inertiafromgeom="false"/>',
             f'  <option timestep="{_f(dt)}" integrator="Euler" gravity="0 0 {_f(-gravity)}">',
             '    <flag eulerdamp="disable"/>',
             "  </option>",
             "  <worldbody>"]
    indent = "    "
    for i in range(n):
        pos = "0 0 0" if i == 0 else f"{_f(arm.length[i - 1])} 0 0"
        inertia = _f(arm.inertia[i])
        lines += [
            f'{indent}<body name="link{i}" pos="{pos}">',
            f'{indent}  <joint name="j{i}" type="hinge" axis="0 -1 0" '
            f'damping="{_f(arm.damping[i])}"/>',
            f'{indent}  <inertial pos="{_f(arm.com[i])} 0 0" mass="{_f(arm.mass[i])}" '
            f'diaginertia="{inertia} {inertia} {inertia}"/>',
            f'{indent}  <geom type="capsule" fromto="0 0 0 {_f(arm.length[i])} 0 0" size="0.01" '
            'contype="0" conaffinity="0"/>']
        indent += "  "
    tip = _f(arm.length[-1])
    lines += [f'{indent}<site name="tip" pos="{tip} 0 0"/>',
              f'{indent}<geom name="tip" type="sphere" pos="{tip} 0 0" size="{_f(radius)}" '
              'contype="1" conaffinity="0" condim="1"/>']
    for i in range(n):
        indent = indent[:-2]
        lines.append(f"{indent}</body>")
    if wall is not None:
        solref = " ".join(_f(x) for x in wall.solref)
        solimp = " ".join(_f(x) for x in wall.solimp)
        lines.append(f'    <geom name="wall" type="box" pos="{_f(wall.x_w + 0.05)} 0 0" '
                     f'size="0.05 1 5" contype="0" conaffinity="1" condim="1" '
                     f'solref="{solref}" solimp="{solimp}"/>')
    lines += ["  </worldbody>", "</mujoco>"]
    return "\n".join(lines)
