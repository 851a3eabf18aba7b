r"""A 1-DOF law lifted to n joints: one copy per joint plus a compensation torque.

The passive schemes (wave, tdpa) and the PD coupling act on n-joint arms joint by joint:
joint i's channel carries only joint i's quantities, and its law is the 1-DOF law with the
i-th value of every per-joint parameter (docs/derivation.md §14). What the robot behind the
port needs on top is one torque per joint, added to the 1-DOF law's:

    tau_i = tau_i^{1-DOF} + c_i(q, model),

with c = ĝ(q) (:func:`gravity`: the controller's gravity model, for wave and tdpa, whose
robots stay passive from their ports) or c = n̂(q, q') (:func:`bias`: gravity and Coriolis,
for pd). :class:`PerJoint` builds such a law from the 1-DOF law's class; its step has the
n-joint signature of teleop_control.base and returns, per output, the list over the joints
(the held master sample and every extra field too), so for n = 1, a constant mass and no
gravity it is the 1-DOF law number for number (test/test_njoint_passive.py).
"""
from __future__ import annotations

from typing import Any
from collections.abc import Callable, Mapping

from teleop_plants.joint_laws import PlanarGravity

Compensation = Callable[[Any, Any], list]     # (q, model) -> one torque per joint (N·m)


def gravity(values: Mapping[str, Any], side: str) -> Compensation:
    """ĝ(q) of ``side``'s arm with its nominal scale (the controller's model)."""
    arm = values[side]["arm"]
    model = PlanarGravity(arm["length"], arm["mass"], arm["com"],
                          float(values["robots"]["gravity"]),
                          float(values[side]["nominal"]["m_scale"]))
    return lambda q, _model: model.torque(q)


def bias(values: Mapping[str, Any], side: str) -> Compensation:
    """n̂(q, q') = Ĉ q' + ĝ: the controller's bias torques at the sample
    (teleop_plants.joint_laws.ArmModel)."""
    return lambda _q, model: model.bias


class _Joint:
    """Joint i of a :class:`~teleop_plants.joint_laws.JointView`, seen as a 1-DOF sample."""

    __slots__ = ("i", "view")

    def __init__(self, i: int):
        self.i = i
        self.view = None

    @property
    def k(self) -> float:
        return self.view.k

    def __getattr__(self, name: str):
        return getattr(self.view, name)[self.i]


def _columns(rows: list[tuple]) -> tuple[list, ...]:
    """Per-joint tuples of values -> one list over the joints per value."""
    return tuple(list(col) for col in zip(*rows))


def _joint_values(values: Mapping[str, Any], sections: tuple[str, ...],
                  i: int) -> dict[str, Any]:
    """``values`` with every list of the controller's sections replaced by its i-th value."""
    out = dict(values)
    for path in sections:
        *parents, last = path.split(".")
        node, src = out, values
        for part in parents:
            src = src[part]
            if node[part] is src:          # not yet copied (sections may share a parent)
                node[part] = dict(src)
            node = node[part]
        node[last] = {k: float(v[i]) if isinstance(v, (list, tuple)) else v
                      for k, v in src[last].items()}
    return out


def _joint_count(values: Mapping[str, Any], sections: tuple[str, ...]) -> int:
    for path in sections:
        node = values
        for part in path.split("."):
            node = node[part]
        for v in node.values():
            if isinstance(v, (list, tuple)):
                return len(v)
    raise ValueError(f"sections {', '.join(sections)}: no per-joint parameter")


class PerJoint:
    """The n-joint form of a 1-DOF law (module doc): ``PerJoint(law, ...)(values, dt)``.

    Parameters
    ----------
    law : callable
        The 1-DOF law's class, ``law(values, dt)`` (teleop_control.base).
    sections : tuple of str
        The dotted paths of the controller's parameter sections, whose lists hold one
        value per joint.
    side : str
        ``"master"`` or ``"slave"`` (the slave's law returns the held master sample).
    compensation : callable
        ``compensation(values, side)`` -> ``c(q, model)``: :func:`gravity` or :func:`bias`.
    """

    def __init__(self, law: Callable[[Mapping[str, Any], float], Any],
                 sections: tuple[str, ...], side: str,
                 compensation: Callable[[Mapping[str, Any], str], Compensation]):
        self.law, self.sections, self.side = law, tuple(sections), side
        self.compensation = compensation

    def __call__(self, values: Mapping[str, Any], dt: float) -> _Lifted:
        n = _joint_count(values, self.sections)
        laws = [self.law(_joint_values(values, self.sections, i), float(dt)) for i in range(n)]
        return _Lifted(laws, self.compensation(values, self.side), self.side == "slave")


class _Lifted:
    """The n-joint law: its joints' 1-DOF laws stepped in joint order."""

    def __init__(self, laws: list, compensation: Compensation, held: bool):
        self.laws = laws
        self.compensation = compensation
        self.held = held
        self.joints = [_Joint(i) for i in range(len(laws))]

    def step(self, k, q, v, f_hat, model, remote, safe):
        c = self.compensation(q, model)
        tau, second, samples, telemetry = [], [], [], []
        for i, (law, joint) in enumerate(zip(self.laws, self.joints)):
            joint.view = remote
            t, s, extra_s, extra_t = law.step(k, q[i], v[i], f_hat[i], joint, safe)
            tau.append(t + c[i])
            second.append(s)
            samples.append(extra_s)
            telemetry.append(extra_t)
        return (tau, _columns(second) if self.held else second, _columns(samples),
                _columns(telemetry))
