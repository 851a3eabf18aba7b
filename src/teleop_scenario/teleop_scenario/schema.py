"""The scenario's schema: which keys a 1-DOF scenario has and what each must satisfy.

Each leaf is a checker of :mod:`teleop_plants.schema` (``positive``, ``probability``, ...)
called with the dotted key and the value; a nested mapping is a section. The controllers'
parameter sections come from their registry (:func:`scenario_schema`), so adding a
controller edits no schema. :data:`OPTIONAL_SECTIONS` are the sections a file may leave out,
with the defaults that leave every run as it was without them. Values live in the scenario
files, never here; :mod:`.config` loads and validates against this.
"""
from __future__ import annotations

from typing import Any
from collections.abc import Mapping

from teleop_plants.operator import ACTIVE_DEFAULTS, EXCITATION_QUANTITIES
from teleop_plants.schema import (boolean, finite, integer_at_least, nonnegative, one_of,
                                  optional_nonnegative, optional_positive, positive,
                                  probability)
from teleop_plants.sensing import SENSING_DEFAULTS, SENSING_SCHEMA

from teleop_control import registry


def _plant():
    return {"m": positive, "c": nonnegative}


def _side():
    return {
        "plant": _plant(),
        "nominal": {"m_hat": positive, "c_hat": nonnegative},
        "observer": {"gain": positive, "m_hat": optional_positive, "c_hat": optional_nonnegative},
        "sensing": SENSING_SCHEMA,
    }


CASE_SCHEMA = {"m_hat_scale": positive, "c_hat_scale": positive}

LOSS_MODELS = ("none", "bernoulli", "gilbert_elliott")

# channel.impairments: what the relay does to each direction (teleop_channel.impairments);
# every probability in [0, 1], counts in whole samples. All zero / none: a perfect channel.
IMPAIRMENTS_SCHEMA = {
    "seed": integer_at_least(0),            # with the direction index: the RNG streams
    "jitter_steps": integer_at_least(0),    # J: 0..J extra samples of delay, uniform
    "reorder": boolean,                     # false: deliveries kept in sample order
    "loss": {
        "model": one_of(*LOSS_MODELS),
        "p": probability,                   # bernoulli: P(loss) per sample
        "p_good_to_bad": probability,       # gilbert_elliott: state transitions per sample
        "p_bad_to_good": probability,
        "loss_good": probability,           # ... and P(loss) in each state
        "loss_bad": probability,
    },
    "duplicate_p": probability,             # P(a delivered sample is delivered twice)
    "duplicate_max_lag": integer_at_least(1),   # the copy comes 1..this many samples later
}

# excitation: the transparency experiment (teleop_plants.operator.Excitation, docs/report):
# a multisine added to the operator's hand; off in every run unless enabled.
EXCITATION_SCHEMA = {
    "enabled": boolean,
    "quantity": one_of(*EXCITATION_QUANTITIES),   # position (rad) | force (N·m)
    "rms": nonnegative,                     # steady-state RMS of e(t)
    "omega_min": positive,                  # rad/s: the base line; one period is 2π/omega_min
    "omega_max": positive,                  # rad/s: the highest line (about)
    "lines": integer_at_least(1),           # log-spaced multiples of omega_min
    "t_start": nonnegative,                 # s
    "periods": integer_at_least(2),         # the first: fade-in and settling; the rest measured
}

# operator.active: a force of the hand's own (teleop_plants.operator.ActiveForce), on top of
# its spring-damper: f_a = push + amplitude sin(2π frequency (t − t_start)) from t_start.
ACTIVE_SCHEMA = {
    "push": finite,                         # N·m: a constant voluntary force
    "amplitude": nonnegative,               # N·m: the tremor's amplitude
    "frequency": positive,                  # Hz: the tremor's frequency (below 1/(2 dt))
    "t_start": nonnegative,                 # s
}

# Optional sections of a 1-DOF scenario: a file that leaves one (or some of its keys) out
# gets these defaults (:func:`.config.with_optional_sections`), which leave every run as it was without them.
OPTIONAL_SECTIONS: dict[str, Mapping[str, Any]] = {
    "master.sensing": SENSING_DEFAULTS,
    "slave.sensing": SENSING_DEFAULTS,
    "operator.active": ACTIVE_DEFAULTS,
}

_BASE_SCHEMA: dict[str, Any] = {
    "dt": positive,
    "duration": positive,
    "controller": lambda key, value: one_of(*controller_names())(key, value),
    "case": lambda key, value: value,      # checked against `cases` once those are known
    "scale": {"kp": positive, "kf": nonnegative},
    "channel": {"T1": positive, "T2": positive, "impairments": IMPAIRMENTS_SCHEMA},
    "watchdog": {"timeout": positive, "in_lockstep": boolean},
    "master": _side(),
    "slave": _side(),
    "operator": {"k_h": nonnegative, "b_h": nonnegative, "active": ACTIVE_SCHEMA},
    "wall": {"x_w": finite, "k_w": nonnegative, "b_w": nonnegative},
    "path": {"t_rise": nonnegative, "rise_time": positive, "level": finite,
             "t_fall": nonnegative, "fall_time": positive},
    "cases": "cases",                      # a mapping name -> CASE_SCHEMA
    "excitation": EXCITATION_SCHEMA,
}


def controller_names() -> tuple[str, ...]:
    """The registered controllers (teleop_control.registry): the one list of names."""
    return registry.names()


def scenario_schema() -> dict[str, Any]:
    """The 1-DOF scenario's schema: :data:`_BASE_SCHEMA` with the parameter sections of every
    controller registered now, at their dotted paths (read on every load: a test may
    register a controller of its own)."""
    schema = dict(_BASE_SCHEMA)
    for path, section in registry.schema_sections().items():
        node = schema
        *parents, last = path.split(".")
        for part in parents:
            node[part] = node = dict(node.get(part, {}))
        node[last] = dict(section)
    return schema


SCHEMA = scenario_schema()     # with the product's controllers
