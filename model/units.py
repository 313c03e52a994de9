"""Unit conversions used at every interface.

Speeds cross interfaces (files, wire, command line) in rpm and are rad/s inside the numerics;
this module is the one place where they are converted.
"""

from __future__ import annotations

import numpy as np

RAD_S_PER_RPM = 2.0 * np.pi / 60.0


def rpm_to_rad_s(speed_rpm):
    """Shaft speed [rpm] -> angular speed [rad/s]. Works on scalars and arrays."""
    return np.asarray(speed_rpm, dtype=float) * RAD_S_PER_RPM if np.ndim(speed_rpm) else float(speed_rpm) * RAD_S_PER_RPM


def rad_s_to_rpm(speed_rad_s):
    """Angular speed [rad/s] -> shaft speed [rpm]. Works on scalars and arrays."""
    return np.asarray(speed_rad_s, dtype=float) / RAD_S_PER_RPM if np.ndim(speed_rad_s) else float(speed_rad_s) / RAD_S_PER_RPM
