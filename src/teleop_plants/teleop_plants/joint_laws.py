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
