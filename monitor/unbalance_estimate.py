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
Goodness of fit (``model.balance.least_squares_unbalance``): the lack of fit between the sensors'
mean readings against the stated 1X noise (2 %, 2 deg), published in ``fit``; with as many
accelerometers as planes at one speed any model fits and ``fit.explained`` is None (untested),
which ``unbalance-grade`` says in its alert. An estimate is made at most every ``interval_s`` (measurement time), so the cost is one small
least squares (rows x planes, a few hundred x 2) per interval, not per sample.

Everything here runs on the asset's timeline times the comparator gives (``monitor.comparator``):
the same samples give the same estimates live, in a burst, and offline.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from model.balance import (MIN_BALANCING_SPEED_FRACTION, STEADY_TOLERANCE_FRACTION, STEADY_TOLERANCE_RPM, BalanceInputError,
                           fit_summary, least_squares_unbalance_stack, plane_results, row_weights)
from model.phase import phasor_from_lag
from model.reading_noise import preload

from .rules.base import s_to_ns

#: Most 1X rows kept per asset: 2 sensors x 100 Hz x 10 s with room; bounds memory whatever the rate.
MAX_ROWS = 4096
#: After a failed attempt (not steady), the next one is this much later in measurement time [s].
RETRY_S = 1.0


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
    #: goodness of fit (``model.balance.fit_summary``): lack-of-fit chi-square against the stated
    #: noise between the sensors' readings, its p-value, ``explained`` (None: untested, as at one
    #: speed with as many accelerometers as planes)
    fit: dict | None = None

    @property
    def max_grade_mm_s(self) -> float:
        return max(p["equivalent_grade_mm_s"] for p in self.planes)

    def to_dict(self) -> dict:
        return {"timestamp_ns": self.timestamp_ns, "asset": self.asset, "speed_rpm": self.speed_rpm,
                "planes": self.planes, "max_grade_mm_s": self.max_grade_mm_s,
                "residual_rms_m_s2": self.residual_rms_m_s2, "readings_used": self.readings_used,
                "condition_number": self.condition_number, "map_hash": self.map_hash, "fit": self.fit}


class UnbalanceEstimator:
    """Per-asset rows of recent 1X phasors and the rate-limited estimate (module docstring).

    :meth:`observe` takes columns of 1X accelerometer samples (a batch, in arrival order) and
    returns the estimates that fell due in it. An attempt is made at the first row at or past
    ``next_ns``; a made estimate moves ``next_ns`` by ``interval_s``, a failed one (not steady, too
    few sensors) by ``RETRY_S``: the attempts are bounded by measurement time, not by the sample
    rate, and depend only on the rows, so any batching gives the same estimates."""

    def __init__(self, asset: str, response_map, config, balance_grade_mm_s: float):
        self.asset = asset
        self.map = response_map
        self.grade_mm_s = balance_grade_mm_s
        self.window_ns = s_to_ns(config.window_s)
        self.interval_ns = s_to_ns(config.interval_s)
        self.retry_ns = min(s_to_ns(RETRY_S), self.interval_ns)
        self.min_speed_rpm = MIN_BALANCING_SPEED_FRACTION * response_map.working_speed_rpm
        self.enabled = bool(response_map.plane_names) and config.enabled
        if self.enabled:
            preload()    # scipy.special at start-up, not inside the first estimate's batch
        #: map sensor row of each sensor name (accelerometers: the monitor's samples are m/s^2)
        self.sensor_rows = {s: response_map.sensor_index(s)
                            for s, q in zip(response_map.sensor_names, response_map.sensor_quantities)
                            if q == "acceleration"}
        # the rows of the last window: timeline time [ns], speed [rpm], map sensor row, phasor [m/s^2]
        self.t_ns = np.zeros(0, dtype=np.int64)
        self.speed_rpm = np.zeros(0)
        self.sensor = np.zeros(0, dtype=np.int64)
        self.phasor = np.zeros(0, dtype=complex)
        self.next_ns: int | None = None

    def observe(self, sensors, t_ns, speed_rpm, amplitude_m_s2, phase_deg) -> list[tuple[int, UnbalanceEstimate]]:
        """Columns of 1X samples: sensor names, timeline times [ns], as-of speeds [rpm], 0-peak
        amplitudes [m/s^2], phase lags [deg] (NaN: none sent). Rows without a phase, of another
        sensor, or below the balancing speed are left out. Returns ``(row, estimate)`` per estimate,
        ``row`` the position in the columns of the sample that completed it."""
        if not self.enabled:
            return []
        rows = np.array([self.sensor_rows.get(s, -1) for s in sensors], dtype=np.int64)
        phase = np.asarray(phase_deg, dtype=float)
        speed = np.asarray(speed_rpm, dtype=float)
        keep = (rows >= 0) & np.isfinite(phase) & (speed >= self.min_speed_rpm)
        if not keep.any():
            return []
        kept = np.flatnonzero(keep)
        t_new = np.asarray(t_ns, dtype=np.int64)[keep]
        self.t_ns = np.concatenate([self.t_ns, t_new])
        self.speed_rpm = np.concatenate([self.speed_rpm, speed[keep]])
        self.sensor = np.concatenate([self.sensor, rows[keep]])
        self.phasor = np.concatenate([self.phasor, phasor_from_lag(np.asarray(amplitude_m_s2, dtype=float)[keep], phase[keep])])
        out = []
        first = k = self.t_ns.size - t_new.size
        more = True
        while more:
            # the attempts in order (at most one per RETRY_S of measurement time), each judged on the
            # cheap conditions of its window; the fits of those that pass are solved together
            # (_fits), each assumed made: one the least squares refuses (too sparse, rank-deficient)
            # was an attempt that failed, so the attempts after it are found again from there
            attempts, more = [], False
            while k < self.t_ns.size:
                if self.next_ns is not None:
                    later = np.flatnonzero(self.t_ns[k:] >= self.next_ns)
                    if later.size == 0:
                        break
                    k += int(later[0])
                window = self._window(k)
                if window is not None:
                    attempts.append((k, *window))
                self.next_ns = int(self.t_ns[k]) + (self.interval_ns if window is not None else self.retry_ns)
                k += 1
            for (row, *_), estimate in zip(attempts, self._fits(attempts)):
                if estimate is None:
                    self.next_ns = int(self.t_ns[row]) + self.retry_ns
                    k, more = row + 1, True
                    break
                out.append((int(kept[row - first]), estimate))
        self._trim()
        return out

    def _trim(self) -> None:
        """Keep the rows that a later window can still use (and at most ``MAX_ROWS``)."""
        if not self.t_ns.size:
            return
        keep = self.t_ns >= self.t_ns.max() - self.window_ns
        keep[: max(0, keep.size - MAX_ROWS)] = False
        if not keep.all():
            self.t_ns, self.speed_rpm = self.t_ns[keep], self.speed_rpm[keep]
            self.sensor, self.phasor = self.sensor[keep], self.phasor[keep]

    def _window(self, k: int) -> tuple[np.ndarray, float] | None:
        """The rows within ``window_s`` up to row ``k`` and their mean speed [rpm], or None when
        they cannot give an estimate (module docstring: window not full, speed not steady, fewer
        sensors than planes)."""
        t_k = self.t_ns[k]
        sel = np.flatnonzero((self.t_ns[: k + 1] >= t_k - self.window_ns))
        speed = self.speed_rpm[sel]
        if t_k - self.t_ns[sel].min() < 0.95 * self.window_ns:   # the window is not yet full (sample spacing)
            return None
        mean_rpm = float(speed.mean())
        if np.max(np.abs(speed - mean_rpm)) > max(STEADY_TOLERANCE_RPM, STEADY_TOLERANCE_FRACTION * mean_rpm):
            return None
        if np.count_nonzero(np.bincount(self.sensor[sel])) < len(self.map.plane_names):   # one speed: one independent reading per sensor
            return None
        return sel, mean_rpm

    def _fits(self, attempts: list) -> list[UnbalanceEstimate | None]:
        """The estimate of each attempt ``(row k, window rows, mean speed)``, or None where the least
        squares refuses it; the attempts of one window size solved as one stack
        (``model.balance.least_squares_unbalance_stack``). Each row's influence coefficients
        [m/s^2 per kg m at 0 deg] are ``ResponseMap.influence`` (sensor, plane, speed) interpolated
        linearly in speed between its grid points; phasor convention as the module docstring."""
        by_size: dict[int, list[int]] = {}
        for j, (_k, sel, _mean) in enumerate(attempts):
            by_size.setdefault(sel.size, []).append(j)
        out: list = [None] * len(attempts)
        grid, h = self.map.speed_rpm, self.map.influence
        n_sensors = h.shape[0]
        for n, js in by_size.items():
            sel = np.stack([attempts[j][1] for j in js])                   # (K, n)
            speed, sensor, measured = self.speed_rpm[sel], self.sensor[sel], self.phasor[sel]
            i = np.clip(np.searchsorted(grid, speed) - 1, 0, grid.size - 2)
            f = ((speed - grid[i]) / (grid[i + 1] - grid[i]))[..., None]
            coefficients = h[sensor, :, i] * (1.0 - f) + h[sensor, :, i + 1] * f   # linear in speed, as the map
            # each window's own sensors' largest reading (row_weights over the stack, one sensor id per window)
            windows = np.arange(len(js))[:, None] * n_sensors
            weights = row_weights(measured.reshape(-1), (sensor + windows).reshape(-1)).reshape(sensor.shape)
            # one steady speed: a sensor's rows are repeated readings of one thing (the lack-of-fit groups)
            fits = least_squares_unbalance_stack(coefficients, measured, weights, self.map.plane_names, groups=sensor)
            for j, fit in zip(js, fits):
                if isinstance(fit, BalanceInputError):
                    continue
                k, _, mean_rpm = attempts[j]
                planes = plane_results(fit.unbalance_kg_m, fit.uncertainty_kg_m, self.map.plane_names,
                                       self.map.plane_positions_m, self.map.plane_radii_m, self.map.plane_masses_kg,
                                       self.grade_mm_s, self.map.working_speed_rpm)
                out[j] = UnbalanceEstimate(self.asset, int(self.t_ns[k]), mean_rpm, planes,
                                           float(np.sqrt(np.mean(np.abs(fit.residual) ** 2))), n,
                                           float(fit.condition_number), self.map.content_hash, fit_summary(fit))
        return out
