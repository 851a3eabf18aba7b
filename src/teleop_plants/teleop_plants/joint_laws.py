"""Law primitives of n-joint controllers: the nominal model at a sample, the remote sample
as per-joint vectors.

A controller's n-joint law gets, at every step, the controller's model of its own arm at
the sampled state (:class:`ArmModel`: M̂(q) as n rows of n, the bias torques
n̂(q, q') = Ĉ q' + ĝ and the damping diag D̂) and the newest remote sample as a
:class:`JointView`, whose attributes are the sample's quantities as vectors over the joints
(``remote.x_s`` is the slave's joint angles, in the order of ``robots.joints``), ``remote.k``
its step index. Vectors are sequences of floats (lists or tuples): for the few joints of an
arm, float arithmetic costs less per sample than numpy's small-array calls.
Units: rad, rad/s, N·m, kg·m², N·m·s/rad.
"""
from __future__ import annotations

import math

from .joint_layouts import block, split_field


class ArmModel:
    """The controller's model at one sample: ``M`` (n rows of n), ``bias`` (n), ``damping``
    (n)."""

    __slots__ = ("M", "bias", "damping")

    def __init__(self, M, bias, damping):
        self.M, self.bias, self.damping = M, bias, damping


class JointView:
    """A sample row seen per joint: ``view.x_m`` is the tuple of x_m__<joint>."""

    __slots__ = ("k", "row", "__dict__")


class JointReader:
    """Turns rows of one layout into :class:`JointView` (the slices found by field name)."""

    def __init__(self, fields: tuple[str, ...], joints: tuple[str, ...]):
        names = []
        for f in fields:
            name, joint = split_field(f)
            if joint is not None and name not in names:
                names.append(name)
        self._blocks = [(name, block(fields, name, joints)) for name in names]
        self._last = None
        self._view: JointView | None = None

    def view(self, row) -> JointView:
        """The row's view (the same object for the same row: cached)."""
        if row is self._last:
            return self._view
        view = JointView()
        view.k, view.row = float(row[0]), row
        d = view.__dict__
        for name, sl in self._blocks:
            d[name] = row[sl]
        self._last, self._view = row, view
        return view


def sat(y: float) -> float:
    """Saturation: y clipped to [-1, 1]."""
    return 1.0 if y > 1.0 else -1.0 if y < -1.0 else y


def mat_vec(M, x) -> list[float]:
    """M x for M as rows (sums in column order)."""
    return [sum([m * a for m, a in zip(row, x)]) for row in M]


class PlanarGravity:
    """ĝ(q) of an n-link planar arm in a vertical plane (gravity along -y), as plain floats.

    The passive schemes (wave, tdpa on arms) compensate gravity only, not the Coriolis
    torques: with u = tau - g the robot M q'' + C q' + D q' = u + sigma f stays passive
    (q'ᵀ(M' - 2C) q' = 0), which it is not with C q' cancelled too (docs/derivation.md §14).
    With θ_j = q_0 + ... + q_j the absolute link angles and
    w_j = m_j c_j + l_j Σ_{i>j} m_i (kg·m), g_k = scale · gravity · Σ_{j>=k} w_j cos θ_j (N·m),
    the sum of m_i gravity ∂y_ci/∂q_k over the links (teleop_plants.arm.gravity_torque).

    Parameters
    ----------
    length, mass, com : sequences of float
        Per link: length (m), mass (kg), centre of mass from the joint (m).
    gravity : float
        m/s² along -y.
    scale : float
        The model's scale of every inertial parameter (``nominal.m_scale``).
    """

    def __init__(self, length, mass, com, gravity: float, scale: float = 1.0):
        n = len(length)
        self.w = [scale * gravity * (float(mass[j]) * float(com[j]) + float(length[j])
                                     * sum(float(m) for m in mass[j + 1:])) for j in range(n)]

    def torque(self, q) -> list[float]:
        """ĝ(q) (n, N·m) at the joint angles q (rad)."""
        th, terms = 0.0, []
        for x, w in zip(q, self.w):
            th += x
            terms.append(w * math.cos(th))
        out, acc = [0.0] * len(terms), 0.0
        for k in range(len(terms) - 1, -1, -1):
            acc += terms[k]
            out[k] = acc
        return out
