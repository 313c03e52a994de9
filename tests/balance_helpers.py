"""Simulated balancing logs: a rotor with known heavy spots through the simulated plant into MCAP."""

from __future__ import annotations

import copy

import numpy as np

from model.response import compute_response_map
from replay.mcap_out import mcap_output
from replay.simulate import NoiseModel, Scenario, simulate
from tests.rotor_helpers import build, rotor_dict

START_NS = 1_760_000_000_000_000_000
#: The issue's noise: 2 % amplitude, 2 deg phase (1-sigma), 0.5 rpm tachometer.
ISSUE_NOISE = NoiseModel(speed_sigma_rpm=0.5, amplitude_sigma_rel=0.02, phase_sigma_deg=2.0)
#: The map grid the plant interpolates on [rpm]: 2 rpm, so that interpolation error (<1e-4 away
#: from the resonances) is far below the noise.
MAP_GRID_RPM = np.arange(0.0, 8000.0 + 1.0, 2.0)


def blower_with(heavy_spots, sensors=None, extra=None) -> dict:
    """The reference blower's rotor dict with ``heavy_spots`` [(disk, kg m, deg)] as its [[unbalance]]
    and, if given, ``sensors`` [(name, position, quantity, angle_deg)]."""
    data = rotor_dict("air_blower")
    data["unbalance"] = [{"disk": d, "magnitude": u, "phase_deg": a} for d, u, a in heavy_spots]
    if sensors is not None:
        data["sensor"] = [{"name": n, "position": x, "quantity": q, "angle_deg": a} for n, x, q, a in sensors]
    data.update(copy.deepcopy(extra or {}))
    return data


def steady_scenario(speeds_rpm, hold_s: float = 8.0, ramp_s: float = 2.0, noise: NoiseModel = ISSUE_NOISE) -> Scenario:
    """Ramps of ``ramp_s`` between holds of ``hold_s`` at each speed."""
    knots, t = [(0.0, float(speeds_rpm[0]))], 0.0
    for i, v in enumerate(speeds_rpm):
        if i:
            t += ramp_s
            knots.append((t, float(v)))
        t += hold_s
        knots.append((t, float(v)))
    return Scenario(name="steady", description="", duration_s=t, speed_knots=tuple(knots),
                    unbalance_knots=((0.0, 1.0),), noise=noise)


def write_plant_log(path, data: dict, scenario: Scenario, seed: int = 1, drop_phase: bool = False):
    """Simulate ``scenario`` on the rotor ``data`` (its [[unbalance]] is the truth) into ``path``."""
    rmap = compute_response_map(build(data), MAP_GRID_RPM)
    samples = simulate(scenario, rmap, unbalance_scale=1.0, start_ns=START_NS, seed=seed)
    with mcap_output(path) as log:
        for s in samples:
            if drop_phase and hasattr(s, "phase_deg"):
                s.phase_deg = None
            log.write_sample(s)
    return path
