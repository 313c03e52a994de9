"""One hand-built response map for tests of code that only consumes a map.

Modal superposition of single-degree-of-freedom unbalance responses (closed form, independent of
our solver): ``X_s(W) = sum_k g_ks r_k^2 / (1 - r_k^2 + 2 i zeta_k r_k)`` with ``r_k = W / W_k``, a
0-peak displacement [m] per unit reference unbalance; amplification factors from the half-power
points of sensor 0's amplitude (``model.api684``).
"""

from __future__ import annotations

import numpy as np

from model.api684 import amplification_factor
from model.response_map import ResponseMap
from model.units import rpm_to_rad_s


def modal_map(speed_rpm, gains_m, criticals_rpm=(2167.0, 4819.0), zeta=(0.05, 0.04), *, asset="air-blower",
              sensors=("NDE-accel", "DE-accel"), sensor_positions_m=None, rotor_mass_kg=423.0,
              reference_unbalance_kg_m=2.652e-3, working_speed_rpm=6000.0) -> ResponseMap:
    """``gains_m[s][k]``: static-limit (W >> W_k) displacement [m] of mode k at sensor s."""
    speed = np.asarray(speed_rpm, dtype=float)
    w = rpm_to_rad_s(speed)
    disp = np.zeros((len(sensors), speed.size), dtype=complex)
    for k, (nc, z) in enumerate(zip(criticals_rpm, zeta)):
        r = w / rpm_to_rad_s(nc)
        h = r**2 / (1 - r**2 + 2j * z * r)
        for s in range(len(sensors)):
            disp[s] += gains_m[s][k] * h
    afs, half_power = [], []
    for nc in criticals_rpm:
        af, n1, n2, _ = amplification_factor(speed, np.abs(disp[0]), nc)
        afs.append(af)
        half_power.append((n1, n2))
    positions = np.linspace(0.1, 1.0, len(sensors)) if sensor_positions_m is None else np.asarray(sensor_positions_m)
    return ResponseMap(asset=asset, speed_rpm=speed, sensor_names=tuple(sensors),
                       sensor_quantities=("acceleration",) * len(sensors), sensor_positions_m=positions,
                       displacement_m=disp, reference_unbalance_kg_m=reference_unbalance_kg_m,
                       rotor_mass_kg=rotor_mass_kg, working_speed_rpm=working_speed_rpm,
                       critical_speeds_rpm=np.array(criticals_rpm), amplification_factors=np.array(afs),
                       half_power_speeds_rpm=np.array(half_power))


def graded_gains_m(n_sensors: int, n_modes: int = 2) -> list[list[float]]:
    """1e-5 m for mode 1 at sensor 0, x1.5 per later sensor, x0.6 for the later modes."""
    return [[1e-5 * (1 + 0.5 * s) * (0.6 if k else 1.0) for k in range(n_modes)] for s in range(n_sensors)]
