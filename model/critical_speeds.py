"""Undamped lateral critical speeds: roots of the frequency determinant (paper Eq. 16).

A vectorized scan of the (sign-preserving, normalized) determinant over a fine speed grid brackets
every sign change; each bracket is polished with Brent's method (``scipy.optimize.brentq``). Only
lateral (bending) critical speeds are found: torsional and axial modes are not in this model.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq

from .rotor import Rotor
from .tmm import frequency_determinant, mode_shape
from .units import rad_s_to_rpm, rpm_to_rad_s

#: Scan resolution [rpm]: two roots closer than this could hide from the scan. Lateral criticals of a
#: lumped rotor are separated by far more; the FE cross-check test guards the claim.
SCAN_STEP_RPM = 2.0
ROOT_RTOL = 1e-13


def critical_speeds_rad_s(rotor: Rotor, speed_range_rpm=None, scan_step_rpm: float = SCAN_STEP_RPM) -> np.ndarray:
    """Ascending undamped critical speeds [rad/s] inside ``speed_range_rpm`` (default: the rotor's)."""
    lo_rpm, hi_rpm = speed_range_rpm if speed_range_rpm is not None else rotor.speed_range_rpm
    n = max(16, int(np.ceil((hi_rpm - lo_rpm) / scan_step_rpm)) + 1)
    w = np.linspace(rpm_to_rad_s(lo_rpm), rpm_to_rad_s(hi_rpm), n)
    det = frequency_determinant(rotor.stations, w)
    sign = np.sign(det)
    roots = [float(w[i]) for i in np.nonzero(sign == 0)[0]]
    brackets = np.nonzero(sign[:-1] * sign[1:] < 0)[0]

    def f(x):
        return float(frequency_determinant(rotor.stations, x))

    for i in brackets:
        roots.append(brentq(f, w[i], w[i + 1], xtol=1e-12, rtol=ROOT_RTOL))
    return np.array(sorted(roots))


def critical_speeds_rpm(rotor: Rotor, speed_range_rpm=None, n: int | None = None) -> np.ndarray:
    """Ascending undamped lateral critical speeds [rpm] in the speed range; the first ``n`` if given."""
    rpm = rad_s_to_rpm(critical_speeds_rad_s(rotor, speed_range_rpm))
    rpm = np.atleast_1d(rpm)
    return rpm[:n] if n is not None else rpm


def mode_shapes(rotor: Rotor, speed_range_rpm=None) -> list[dict]:
    """Mode shape at each critical speed: ``speed_rpm``, station ``position_m``, ``y`` and ``theta``
    (normalized, largest |Y| = 1)."""
    out = []
    for w in critical_speeds_rad_s(rotor, speed_range_rpm):
        y, th = mode_shape(rotor.stations, w)
        out.append({"speed_rpm": float(rad_s_to_rpm(w)), "position_m": rotor.stations.position_m, "y": y.real, "theta": th.real})
    return out
