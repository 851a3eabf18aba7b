"""What a run that diverged left in its bag: when, which side, which quantity (ROS-free).

A station stops at the first step whose state or torque is not finite or exceeds
:data:`teleop_plants.plant.DIVERGENCE_LIMIT` (its ``watched`` fields: x, v, tau of its side,
per joint for arms) and flushes its telemetry; the other side is stopped by the launcher and
may not have flushed its own yet (Table 2's over case on config/planar2.yaml diverges at
0.757 s, before the master's first telemetry batch). Then the bag has no run to read back,
and :func:`find` reads what is there instead: each telemetry topic's row count and last row
(one message at a time, bounded memory), and the first watched field of a last row that is
beyond the limit. :func:`describe` is the launcher's one line for it; the report records the
same :class:`Divergence` as the run's measured outcome.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from teleop_channel import topics
from teleop_plants.joint_layouts import split_field
from teleop_plants.plant import DIVERGENCE_LIMIT

__all__ = ["WATCHED", "Divergence", "describe", "find"]

# the quantities each station watches (teleop_master/teleop_slave: master_node, slave_node,
# arm_station), by their telemetry field names (per joint: ``<name>__<joint>``)
WATCHED = {"master": ("x_m", "v_m", "tau_m"), "slave": ("x_s", "v_s", "tau_s")}
_TOPICS = {"master": topics.MASTER_TELEMETRY, "slave": topics.SLAVE_TELEMETRY}


@dataclass
class Divergence:
    """A run's divergence as its bag shows it.

    Attributes
    ----------
    t : float
        s, the simulated time the station reported (the launcher's ``diverged_at``).
    side : str or None
        ``master`` or ``slave``: the side whose last telemetry row is beyond the limit
        (None: none is in the bag).
    quantity : str or None
        That row's first watched field beyond the limit (``tau_s__elbow``, ``x_m``).
    value : float
        Its value (rad, rad/s or N·m; NaN if none).
    rows : dict
        Telemetry rows in the bag per side.
    error : str or None
        Why the bag could not be read (a damaged bag), if so.
    """

    t: float
    side: str | None = None
    quantity: str | None = None
    value: float = math.nan
    rows: dict[str, int] = field(default_factory=dict)
    error: str | None = None

    @property
    def what(self) -> str:
        """``slave: tau_s__shoulder = -1.23e+03`` (or why it is not known)."""
        if self.quantity is None:
            return ("the diverging quantity is not in the bag" if self.error is None
                    else f"the bag is not readable: {self.error}")
        return f"{self.side}: {self.quantity} = {self.value:.4g}"


def _beyond(value: float) -> bool:
    return not math.isfinite(value) or abs(value) > DIVERGENCE_LIMIT


def find(bag: str | Path, t: float, run_id: str | None = None) -> Divergence:
    """The divergence at ``t`` (s) of the run recorded in ``bag`` (``run_id``: its messages
    only)."""
    from teleop_runs.bag.arrays import iter_arrays
    from teleop_runs.bag.files import BagError
    out = Divergence(t, rows={side: 0 for side in _TOPICS})
    last: dict[str, tuple[tuple[str, ...], list[float]]] = {}
    side_of = {topic: side for side, topic in _TOPICS.items()}
    try:
        for rows in iter_arrays(bag, list(_TOPICS.values())):
            if (run_id is not None and rows.run_id != run_id) or not len(rows.data):
                continue
            side = side_of[rows.topic]
            out.rows[side] += len(rows.data)
            last[side] = (rows.fields, rows.data[-1].tolist())
    except BagError as err:
        out.error = str(err)
    candidates = []
    for side, (fields, row) in last.items():
        bad = [(f, v) for f, v in zip(fields, row)
               if split_field(f)[0] in WATCHED[side] and _beyond(v)]
        if bad:
            candidates.append((abs(row[fields.index("t")] - t), side, *bad[0]))
    if candidates:
        _, out.side, out.quantity, out.value = min(candidates)
    return out


def describe(div: Divergence, status: int) -> str:
    """The launcher's one line: when, which quantity, what the bag holds, the exit status."""
    held = ", ".join(f"{side} {n}" for side, n in div.rows.items())
    return (f"the run diverged at t = {div.t:.3f} s ({div.what}; beyond ±{DIVERGENCE_LIMIT:g}"
            f" or not finite) before its telemetry was complete (rows in the bag: {held}): "
            f"no metrics; exit status {int(status)}")
