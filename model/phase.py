"""The 1X phase convention of every sensor (``shared/design/interfaces.md`` "Phase"), as pure functions.

- Phasors: a signal is ``Re(P exp(i W t))`` with ``t = 0`` at the keyphasor pulse; amplitudes 0-peak.
- The planar TMM (``model.tmm``) computes the journal's displacement ``X_x`` along x, the keyphasor
  probe's direction (0 deg). Whirl is circular and forward: ``X_y = -i X_x`` (y at 90 deg in the
  direction of rotation lags x by a quarter turn). A heavy spot of ``U`` kg m at ``theta`` (from the
  keyphasor notch, in the direction of rotation) gives ``X_x = H U exp(i theta)``.
- A sensor mounted at ``phi`` (``[[sensor]] angle_deg``, from the keyphasor probe in the direction of
  rotation) sees ``P = X_x cos(phi) + X_y sin(phi) = X_x exp(-i phi)`` (:func:`sensor_projection`).
- In its own quantity: displacement ``P`` [m], velocity ``i W P`` [m/s], acceleration ``-W^2 P``
  [m/s^2] (:func:`quantity_factor`).
- Reported phase is the lag behind the keyphasor, ``(-arg Q) mod 360`` of the sensor's own phasor
  ``Q`` (:func:`phase_lag_deg`): for displacement ``(phi - theta - arg H) mod 360``; an accelerometer
  reads the displacement lag + 180, a velocity sensor the displacement lag - 90 (mod 360).
"""

from __future__ import annotations

import numpy as np

#: Units of what each sensor quantity measures (0-peak).
QUANTITY_UNITS = {"acceleration": "m/s^2 0-peak", "velocity": "m/s 0-peak", "displacement": "m 0-peak"}


def sensor_projection(angle_deg) -> np.ndarray:
    """``exp(-i phi)``: a sensor at ``phi`` [deg] sees ``P = X_x exp(-i phi)`` under circular forward
    whirl (``X_y = -i X_x``, module docstring)."""
    return np.exp(-1j * np.deg2rad(np.asarray(angle_deg, dtype=float)))


def quantity_factor(quantity: str, omega_rad_s) -> np.ndarray:
    """Multiplier from displacement [m] to the sensor's own quantity at ``omega_rad_s`` [rad/s]:
    1 (displacement), ``i W`` (velocity, d/dt of ``exp(i W t)``), ``-W^2`` (acceleration)."""
    w = np.asarray(omega_rad_s, dtype=float)
    if quantity == "displacement":
        return np.ones_like(w, dtype=complex)
    if quantity == "velocity":
        return 1j * w
    if quantity == "acceleration":
        return -(w * w) + 0j
    raise ValueError(f"sensor quantity {quantity!r}: expected one of {', '.join(QUANTITY_UNITS)}")


def phase_lag_deg(phasor) -> np.ndarray:
    """Phase lag [deg] in [0, 360) of the 1X signal ``Re(Q exp(i W t))`` behind the keyphasor:
    ``(-arg Q) mod 360`` (the degrees of rotation from the pulse to the next positive peak)."""
    return np.mod(-np.rad2deg(np.angle(phasor)), 360.0)


def phasor_from_lag(amplitude, lag_deg) -> np.ndarray:
    """The complex phasor ``A exp(-i lag)`` of a 1X reading of 0-peak ``amplitude`` and phase lag
    ``lag_deg`` [deg]: the inverse of (``abs``, :func:`phase_lag_deg`)."""
    return np.asarray(amplitude, dtype=float) * np.exp(-1j * np.deg2rad(np.asarray(lag_deg, dtype=float)))
