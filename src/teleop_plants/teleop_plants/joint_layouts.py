"""The message layouts of n-joint robots, built from the joint names: still self-describing.

Every per-joint quantity of the 1-DOF layouts (teleop_plants.layouts) becomes one field per
joint named ``<field>__<joint>`` (``x_m__shoulder``, ``x_m__elbow``, ...), grouped by field
in joint order; the step index, time, counters and the real-time columns stay scalar, and
the telemetry gains the task-space columns of the arms: the operator's target ``p_d_x,
p_d_y`` and each side's tip ``p_m_x, p_m_y`` / ``p_s_x, p_s_y`` (m). A controller's extra
fields are per joint too. The layout names are those of the 1-DOF system, so the recorder,
the bag reader and every tool read them from the labels as before.

    master_sample    k, t, x_m__*, v_m__*, f_h_hat__*, f_e_hat_T__*, <extras>__*, stamp
    slave_sample     k, t, x_s__*, v_s__*, f_e_hat__*, <extras>__*, stamp
    master_telemetry k, t, p_d_x, p_d_y, p_m_x, p_m_y, x_m__*, v_m__*, f_h__*, f_h_hat__*,
                     f_e_hat_T__*, x_s_T__*, v_s_T__*, remote_k, tau_m__*, <extras>__*,
                     lateness, remote_delay, safe, rx_rejected, rx_stale
    slave_telemetry  k, t, p_s_x, p_s_y, x_s__*, v_s__*, f_e__*, f_e_hat__*, x_m_T__*,
                     v_m_T__*, f_h_hat_T__*, f_e_hat_TT__*, remote_k, tau_s__*,
                     <extras>__*, lateness, remote_delay, safe, rx_rejected, rx_stale

The rest samples (what a side holds before anything arrived) carry the other arm's initial
joint angles, not zeros: an arm does not start at q = 0.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

from .layouts import (TELEMETRY_TAIL, TELEMETRY_TAIL_DEFAULTS, ChannelTelemetry, Layout,
                      LayoutSet, _row)

SEP = "__"

MASTER_SAMPLE_JOINT = ("x_m", "v_m", "f_h_hat", "f_e_hat_T")
SLAVE_SAMPLE_JOINT = ("x_s", "v_s", "f_e_hat")
MASTER_TASK = ("p_d_x", "p_d_y", "p_m_x", "p_m_y")
SLAVE_TASK = ("p_s_x", "p_s_y")
MASTER_TELEMETRY_JOINT = ("x_m", "v_m", "f_h", "f_h_hat", "f_e_hat_T", "x_s_T", "v_s_T")
SLAVE_TELEMETRY_JOINT = ("x_s", "v_s", "f_e", "f_e_hat", "x_m_T", "v_m_T", "f_h_hat_T",
                         "f_e_hat_TT")


def joint_field(name: str, joint: str) -> str:
    """The field of quantity ``name`` at ``joint``: ``name__joint``."""
    return f"{name}{SEP}{joint}"


def per_joint(names: tuple[str, ...], joints: tuple[str, ...]) -> tuple[str, ...]:
    """Every name expanded per joint, grouped by name, in joint order."""
    return tuple(joint_field(n, j) for n in names for j in joints)


def split_field(field: str) -> tuple[str, str | None]:
    """(quantity, joint) of a field name; joint None for a scalar field."""
    name, sep, joint = field.partition(SEP)
    return (name, joint) if sep else (field, None)


def joints_of(fields: tuple[str, ...]) -> tuple[str, ...]:
    """The joints named by a layout's ``k, t, ...`` fields (in order), () if none."""
    out: list[str] = []
    for f in fields:
        name, joint = split_field(f)
        if joint is not None and joint not in out:
            out.append(joint)
    return tuple(out)


def block(fields: tuple[str, ...], name: str, joints: tuple[str, ...]) -> slice:
    """The slice of the fields holding ``name`` per joint (KeyError if it is not there as
    one contiguous run in joint order)."""
    want = per_joint((name,), joints)
    try:
        start = fields.index(want[0])
    except ValueError:
        raise KeyError(f"no field {want[0]!r}") from None
    if fields[start:start + len(want)] != want:
        raise KeyError(f"fields of {name!r} are not {', '.join(want)} in order")
    return slice(start, start + len(want))


@dataclass(frozen=True)
class ArmLayoutSet(LayoutSet):
    """A LayoutSet of n-joint robots: its joints and the rest samples (module doc)."""

    joints: tuple[str, ...] = ()
    rest_master: tuple[float, ...] = ()
    rest_slave: tuple[float, ...] = ()

    def rest_master_sample(self):
        return self.master_sample.row(*self.rest_master)

    def rest_slave_sample(self):
        return self.slave_sample.row(*self.rest_slave)


def _rest_row(fields: tuple[str, ...], position: str, joints: tuple[str, ...],
              q0: tuple[float, ...]) -> tuple[float, ...]:
    values = [0.0] * len(fields)
    values[0] = -1.0                                    # k = -1: nothing received yet
    values[block(fields, position, joints)] = [float(x) for x in q0]
    return tuple(values)


@lru_cache(maxsize=None)
def arm_layout_set(joints: tuple[str, ...], master_q0: tuple[float, ...],
                   slave_q0: tuple[float, ...], master_sample: tuple[str, ...] = (),
                   slave_sample: tuple[str, ...] = (), master_telemetry: tuple[str, ...] = (),
                   slave_telemetry: tuple[str, ...] = ()) -> ArmLayoutSet:
    """The layouts of n-joint robots with these joints and a controller's extra fields
    (each per joint); the rest samples hold the arms at ``master_q0`` / ``slave_q0``."""
    if not joints or len(set(joints)) != len(joints):
        raise ValueError(f"joints {joints}: expected distinct names")
    for j in joints:
        if not j.isidentifier() or SEP in j or j.startswith("_"):
            raise ValueError(f"joint name {j!r}: expected an identifier without '__'")
    if len(master_q0) != len(joints) or len(slave_q0) != len(joints):
        raise ValueError("one initial angle per joint expected")
    ms = ("k", "t") + per_joint(MASTER_SAMPLE_JOINT + master_sample, joints) + ("stamp",)
    ss = ("k", "t") + per_joint(SLAVE_SAMPLE_JOINT + slave_sample, joints) + ("stamp",)
    mt = (("k", "t") + MASTER_TASK + per_joint(MASTER_TELEMETRY_JOINT, joints) + ("remote_k",)
          + per_joint(("tau_m",) + master_telemetry, joints) + TELEMETRY_TAIL)
    st = (("k", "t") + SLAVE_TASK + per_joint(SLAVE_TELEMETRY_JOINT, joints) + ("remote_k",)
          + per_joint(("tau_s",) + slave_telemetry, joints) + TELEMETRY_TAIL)
    for fields in (ms, ss, mt, st):
        if len(set(fields)) != len(fields):
            raise ValueError(f"duplicate field names in {fields}")
    ms_row = _row("MasterSample", ms, (0.0,))
    ss_row = _row("SlaveSample", ss, (0.0,))
    mt_row = _row("MasterTelemetry", mt, TELEMETRY_TAIL_DEFAULTS)
    st_row = _row("SlaveTelemetry", st, TELEMETRY_TAIL_DEFAULTS)
    return ArmLayoutSet(
        Layout("master_sample", ms_row), Layout("slave_sample", ss_row),
        Layout("master_delivery", ms_row, delivered=True),
        Layout("slave_delivery", ss_row, delivered=True),
        Layout("master_telemetry", mt_row), Layout("slave_telemetry", st_row),
        Layout("channel_telemetry", ChannelTelemetry), joints=joints,
        rest_master=_rest_row(ms, "x_m", joints, master_q0),
        rest_slave=_rest_row(ss, "x_s", joints, slave_q0))


def expand_recipe(recipe: tuple[str, ...], joints: tuple[str, ...]) -> tuple[str, ...]:
    """The fields of a row recipe: a name ending in ``__`` is per joint (``x_m__`` gives
    x_m__<joint> for every joint), any other is one scalar field."""
    out: list[str] = []
    for item in recipe:
        if item.endswith(SEP):
            out += per_joint((item[:-len(SEP)],), joints)
        else:
            out.append(item)
    return tuple(out)


def check_recipe(layout: Layout, recipe: tuple[str, ...], joints: tuple[str, ...]) -> None:
    """ValueError unless filling ``recipe`` in order gives exactly the layout's fields: the
    stations build their rows in one pass and check the order by name, once, here."""
    got = expand_recipe(recipe, joints)
    if got != tuple(layout.row._fields):
        raise ValueError(f"{layout.name}: a station fills {got}, the layout is "
                         f"{layout.row._fields}")
