"""Shared helpers of the replay tests: a synthetic response map, free ports, small process tools.

The synthetic map is two SDOF modes superposed (closed form, independent of our solver):
``X_s(W) = sum_k phi_ks (U / m_k) W^2 / (W_k^2 - W^2 + 2 i zeta_k W_k W)``, near the paper's TMM
critical speeds 2167 and 4819 rpm, for code that only consumes a map.
"""

from __future__ import annotations

import socket

import numpy as np

from model.api684 import amplification_factor
from model.response_map import ResponseMap
from model.units import rpm_to_rad_s

SYNTHETIC_CRITICALS_RPM = (2167.0, 4819.0)
SENSORS = ("NDE-accel", "DE-accel")


def synthetic_map(zeta: float = 0.05, step_rpm: float = 10.0) -> ResponseMap:
    speed_rpm = np.arange(0.0, 8000.0 + step_rpm, step_rpm)
    w = rpm_to_rad_s(speed_rpm)
    unbalance_kg_m = 2.6e-3
    modal_mass_kg = (300.0, 250.0)
    # per mode: NDE, DE participation; the bearings (and sensors) sit near the nodes of both modes
    shapes = ((0.10, 0.06), (0.05, -0.09))
    disp = np.zeros((2, speed_rpm.size), dtype=complex)
    for (nc, m, phi) in zip(SYNTHETIC_CRITICALS_RPM, modal_mass_kg, shapes):
        wk = rpm_to_rad_s(nc)
        h = (unbalance_kg_m / m) * w**2 / (wk**2 - w**2 + 2j * zeta * wk * w)
        for s in range(2):
            disp[s] += phi[s] * h
    amp = np.abs(disp[0])
    afs, halves = [], []
    for nc in SYNTHETIC_CRITICALS_RPM:
        af, n1, n2, _ = amplification_factor(speed_rpm, amp, nc)
        afs.append(af)
        halves.append((n1, n2))
    return ResponseMap(
        asset="air-blower",
        speed_rpm=speed_rpm,
        sensor_names=SENSORS,
        sensor_quantities=("acceleration", "acceleration"),
        sensor_positions_m=np.array([0.18, 0.98]),
        displacement_m=disp,
        reference_unbalance_kg_m=unbalance_kg_m,
        rotor_mass_kg=523.0,
        working_speed_rpm=6000.0,
        critical_speeds_rpm=np.array(SYNTHETIC_CRITICALS_RPM),
        amplification_factors=np.array(afs),
        half_power_speeds_rpm=np.array(halves),
    )


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]
