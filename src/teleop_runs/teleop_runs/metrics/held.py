"""The contact numbers every robot kind's metrics report, from the samples of its contact
segment (pure numpy).

The segment is [first contact, hold end): the held-contact window is its part from
``hold.held_start`` on, the contact-onset window the rest (:mod:`teleop_runs.phases`).
The 1-DOF metrics pass the wall torque f_e (N·m) and the squared error of its estimate;
the arms' the normal tip force (N) and the squared norm of the tip-force error vector.
"""
from __future__ import annotations

import numpy as np

from teleop_runs.phases import Hold, contact_spans
from teleop_runs.window_stream import rms

NAN = float("nan")


def held_numbers(t: np.ndarray, force: np.ndarray, err2: np.ndarray, hand: np.ndarray,
                 wall_t: np.ndarray, hold: Hold, first: float) -> dict[str, float]:
    """The onset and hold numbers of a contact segment.

    Parameters
    ----------
    t : ndarray
        Sample times of the segment, s.
    force : ndarray
        The contact force (N·m for 1-DOF, the normal tip force in N for arms).
    err2 : ndarray
        Squared error of the force estimate, per sample (its square root's RMS is the
        ``f_e_error_*`` figures).
    hand : ndarray
        The operator's force on the master, in the unit of ``force``.
    wall_t : ndarray
        kf × the contact force T2 earlier (what the master displays), same unit.
    hold : Hold
        The segment's hold (held-window start, settling, bounces).
    first : float
        Time of the first contact, s.

    Returns
    -------
    dict
        ``settling_time`` (s after ``first``), ``bounces``, ``contact_onsets``, over the
        held window ``hold_force_mean``, ``hold_force_std``, ``hold_contact_fraction``
        (share of samples with force > 0), ``force_ratio`` = mean hand / mean wall_t,
        ``force_rms`` = RMS(hand - wall_t), and ``f_e_error_onset`` / ``f_e_error_held`` =
        sqrt(mean err2) over each window; NaN for an empty window.
    """
    held = t >= hold.held_start
    onset = ~held
    any_held = bool(held.any())
    f_held, f_ht, f_et = force[held], hand[held], wall_t[held]
    return {
        "settling_time": hold.settled_at - first, "bounces": hold.bounces,
        "contact_onsets": len(contact_spans(force)),
        "hold_force_mean": float(np.mean(f_held)) if any_held else NAN,
        "hold_force_std": float(np.std(f_held)) if any_held else NAN,
        "hold_contact_fraction": float(np.mean(f_held > 0.0)) if any_held else NAN,
        "force_ratio": (float(np.mean(f_ht) / np.mean(f_et))
                        if any_held and np.mean(f_et) > 0.0 else NAN),
        "force_rms": rms(f_ht - f_et),
        "f_e_error_onset": float(np.sqrt(np.mean(err2[onset]))) if onset.any() else NAN,
        "f_e_error_held": float(np.sqrt(np.mean(err2[held]))) if any_held else NAN}
