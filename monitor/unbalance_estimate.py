"""Live unbalance estimate: the plane unbalances of an asset from its recent 1X phasors at a steady speed.

The monitor's counterpart of ``blower-model balance`` (``model.balance``, README "Balancing"): the
same weighted least squares on the map's influence coefficients (``ResponseMap.influence``, each
accelerometer's 1X reading [m/s^2] per 1 kg m at 0 deg on each plane), over the 1X samples with a
phase of the last ``window_s`` of measurement time, once the speed has stayed steady over that
window. Conventions of ``interfaces.md`` "Phase": ``phase_deg`` is the lag of the sensor's own
signal behind the keyphasor, the measured phasor is ``A exp(-i lag)`` (``model.phase``); heavy-spot
and correction angles are from the keyphasor notch in the direction of rotation.

Steady: every row's as-of speed in the window is within ``max(STEADY_TOLERANCE_RPM,
STEADY_TOLERANCE_FRACTION x speed)`` of the window's mean (the tolerances of ``model.balance``, so
the live estimate and the offline command agree on what is steady), the window spans at least
``window_s``, and the speed is at least ``MIN_BALANCING_SPEED_FRACTION`` of the working speed.
An estimate is made at most every ``interval_s`` (measurement time), so the cost is one small
least squares (rows x planes, a few hundred x 2) per interval, not per sample.

Everything here runs on the asset's timeline times the comparator gives (``monitor.comparator``):
the same samples give the same estimates live, in a burst, and offline.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from model.balance import (MIN_BALANCING_SPEED_FRACTION, STEADY_TOLERANCE_FRACTION, STEADY_TOLERANCE_RPM, BalanceInputError,
                           least_squares_unbalance, plane_results, row_weights)
from model.phase import phasor_from_lag

from .rules.base import s_to_ns

#: Most 1X rows kept per asset: 2 sensors x 100 Hz x 10 s with room; bounds memory whatever the rate.
MAX_ROWS = 4096


@dataclass(frozen=True)
class UnbalanceEstimate:
    """One live estimate (``PREFIX/ASSET/unbalance``, README "Extensions of interfaces.md").

    timestamp_ns : timeline time of the last row used [ns]; speed_rpm : mean steady speed [rpm];
    planes : per plane the fields of ``blower-model balance`` (``model.balance.plane_results``);
    residual_rms_m_s2 : r.m.s. of the unweighted residual [m/s^2]; readings_used : rows;
    max_grade_mm_s : the largest equivalent ISO 21940-11 grade of the planes [mm/s]."""

    asset: str
    timestamp_ns: int
    speed_rpm: float
    planes: list
    residual_rms_m_s2: float
    readings_used: int
    condition_number: float
    map_hash: str

    @property
    def max_grade_mm_s(self) -> float:
        return max(p["equivalent_grade_mm_s"] for p in self.planes)

    def to_dict(self) -> dict:
        return {"timestamp_ns": self.timestamp_ns, "asset": self.asset, "speed_rpm": self.speed_rpm,
                "planes": self.planes, "max_grade_mm_s": self.max_grade_mm_s,
                "residual_rms_m_s2": self.residual_rms_m_s2, "readings_used": self.readings_used,
                "condition_number": self.condition_number, "map_hash": self.map_hash}


class UnbalanceEstimator:
    """Per-asset rows of recent 1X phasors and the rate-limited estimate (module docstring).

    ``observe(...)`` takes one 1X accelerometer sample with a phase and returns an
    :class:`UnbalanceEstimate` when one is due, else None."""

    def __init__(self, asset: str, response_map, config, balance_grade_mm_s: float):
        self.asset = asset
        self.map = response_map
        self.grade_mm_s = balance_grade_mm_s
        self.window_ns = s_to_ns(config.window_s)
        self.interval_ns = s_to_ns(config.interval_s)
        self.min_speed_rpm = MIN_BALANCING_SPEED_FRACTION * response_map.working_speed_rpm
        self.enabled = bool(response_map.plane_names) and config.enabled
        # the accelerometers of the map, their rows of the influence coefficients
        self.sensor_rows = {s: response_map.sensor_index(s)
                            for s, q in zip(response_map.sensor_names, response_map.sensor_quantities)
                            if q == "acceleration"}
        self.rows: deque = deque(maxlen=MAX_ROWS)   # (t_ns, speed_rpm, map sensor row, phasor)
        self.next_ns: int | None = None

    def observe(self, sensor: str, t_ns: int, speed_rpm: float, amplitude_m_s2: float,
                phase_deg: float | None) -> UnbalanceEstimate | None:
        row = self.sensor_rows.get(sensor)
        if not self.enabled or row is None or phase_deg is None:
            return None
        if speed_rpm < self.min_speed_rpm:
            self.rows.clear()
            return None
        self.rows.append((t_ns, speed_rpm, row, complex(phasor_from_lag(amplitude_m_s2, phase_deg))))
        while self.rows and self.rows[0][0] < t_ns - self.window_ns:
            self.rows.popleft()
        if self.next_ns is not None and t_ns < self.next_ns:
            return None
        return self._estimate(t_ns)

    def _estimate(self, t_ns: int) -> UnbalanceEstimate | None:
        t, speed, sensor, measured = (np.array(c) for c in zip(*self.rows))
        if t[-1] - t[0] < self.window_ns * 0.95:   # the window is not yet full (sample spacing)
            return None
        mean_rpm = float(speed.mean())
        if np.max(np.abs(speed - mean_rpm)) > max(STEADY_TOLERANCE_RPM, STEADY_TOLERANCE_FRACTION * mean_rpm):
            return None
        n_planes = len(self.map.plane_names)
        if np.unique(sensor).size < n_planes:   # one steady speed: one independent reading per sensor
            return None
        grid = self.map.speed_rpm
        h = self.map.influence[sensor]                        # (n, planes, speeds)
        i = np.clip(np.searchsorted(grid, speed) - 1, 0, grid.size - 2)
        f = ((speed - grid[i]) / (grid[i + 1] - grid[i]))[:, None]
        rows_idx = np.arange(sensor.size)
        coefficients = h[rows_idx, :, i] * (1.0 - f) + h[rows_idx, :, i + 1] * f   # linear in speed
        try:
            fit = least_squares_unbalance(coefficients, measured, row_weights(measured, sensor), self.map.plane_names)
        except BalanceInputError:
            return None
        self.next_ns = t_ns + self.interval_ns
        planes = plane_results(fit.unbalance_kg_m, fit.uncertainty_kg_m, self.map.plane_names,
                               self.map.plane_positions_m, self.map.plane_radii_m, self.map.plane_masses_kg,
                               self.grade_mm_s, self.map.working_speed_rpm)
        return UnbalanceEstimate(self.asset, int(t[-1]), mean_rpm, planes,
                                 float(np.sqrt(np.mean(np.abs(fit.residual) ** 2))), int(sensor.size),
                                 float(fit.condition_number), self.map.content_hash)
