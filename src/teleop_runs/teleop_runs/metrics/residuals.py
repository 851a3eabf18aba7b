"""The residuals of the paper's target impedances, per sample (pure numpy).

What the paper's controllers are designed to make zero, from the true signals:

    I_m = m̄m ẍm + c̄m ẋm + k̄m xm − (f_h − kf f_e(t − T2))          (eq. 17)
    I_s = m̄s x̃̈ + c̄s x̃̇ + k̄s x̃ + f_e,   x̃ = x_s − kp x_m(t − T1)   (eq. 22)

in N·m. Velocities are the recorded states; accelerations are their second-order central
differences (``numpy.gradient``, one-sided at the ends): exact to O(dt²) where the motion is
smooth, the mean of both sides where the zero-order-held torque makes ẍ jump at a sample.
Samples whose delayed signal precedes the run are NaN. Every document's residual (the
report's per window, the comparison's over the run) is an RMS of these.
"""
from __future__ import annotations

from collections.abc import Mapping

import numpy as np


def delayed(x: np.ndarray, d: int) -> np.ndarray:
    """x(t − d·dt): NaN for the first d samples."""
    x = np.asarray(x, float)
    out = np.full_like(x, np.nan)
    if d < len(x):
        out[d:] = x[:len(x) - d] if d else x
    return out


def impedance_residuals(cols: Mapping[str, np.ndarray],
                        scenario) -> tuple[np.ndarray, np.ndarray]:
    """(I_m, I_s) per sample, N·m (module docstring), of a 1-DOF run's columns."""
    v = scenario.values
    dt, kp, kf = float(v["dt"]), float(v["scale"]["kp"]), float(v["scale"]["kf"])
    mb, cb, kb = (float(v["master"]["impedance"][k]) for k in ("m_bar", "c_bar", "k_bar"))
    mbs, cbs, kbs = (float(v["slave"]["impedance"][k]) for k in ("m_bar", "c_bar", "k_bar"))
    x_m, v_m, f_h = (np.asarray(cols[c], float) for c in ("x_m", "v_m", "f_h"))
    x_s, v_s, f_e = (np.asarray(cols[c], float) for c in ("x_s", "v_s", "f_e"))
    i_m = mb * np.gradient(v_m, dt) + cb * v_m + kb * x_m - (f_h - kf * delayed(f_e, scenario.d2))
    x_t = x_s - kp * delayed(x_m, scenario.d1)
    v_t = v_s - kp * delayed(v_m, scenario.d1)
    i_s = mbs * np.gradient(v_t, dt) + cbs * v_t + kbs * x_t + f_e
    return i_m, i_s
