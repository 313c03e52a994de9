"""A log's 1X phasors as numpy columns, for balancing and calibration (``blower-model balance``).

Each 1X sample (``kind = "1x-peak"``) with a ``phase_deg`` becomes one row: its sensor, its
``timestamp_ns``, the shaft speed at that moment and its complex phasor ``A exp(-i phase_lag)``
(``model.phase.phasor_from_lag``: ``phase_deg`` is the lag behind the keyphasor, interfaces.md
"Phase"; ``A`` the 0-peak ``amplitude_m_s2``, in the sensor's own quantity: m/s^2 for an
accelerometer; a velocity or displacement channel carries m/s or m in that field).

The speed of a row is an as-of join on measurement time: the latest speed sample of the asset at or
before the 1X sample (``np.searchsorted``, one call for all rows). A 1X sample with no speed sample
within ``max_speed_age_ns`` before it has no speed and is dropped (counted in ``dropped_no_speed``).

:func:`phasor_columns` is pure (arrays in, arrays out); :func:`read_log_phasors` reads the MCAP file
(``monitor.mcap_read``: every intact chunk of a damaged log) and calls it.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from model.phase import phasor_from_lag

#: Oldest speed sample a 1X sample is joined to [ns]: gateways publish at 10 Hz (interfaces.md), so
#: a speed older than 2 s means the tachometer stream stopped, not a slow tick.
DEFAULT_MAX_SPEED_AGE_NS = 2 * 10**9


class LogPhasorError(ValueError):
    """The log cannot give what balancing needs (no such asset, no 1X samples, no phase): one line."""


@dataclass(frozen=True)
class LogPhasors:
    """1X phasor rows of one asset, in measurement-time order.

    sensor_names : the sensors that have rows; sensor_index (n,) int: row -> ``sensor_names``;
    timestamp_ns (n,) int64; speed_rpm (n,) [rpm] (as-of join); phasor (n,) complex 0-peak, the
    sensor's own quantity; speed_timestamp_ns, speed_stream_rpm : the asset's speed stream itself
    (for steady-speed detection); dropped_no_speed, dropped_no_phase : 1X samples left out.
    """

    source: str
    asset: str
    sensor_names: tuple[str, ...]
    sensor_index: np.ndarray
    timestamp_ns: np.ndarray
    speed_rpm: np.ndarray
    phasor: np.ndarray
    speed_timestamp_ns: np.ndarray
    speed_stream_rpm: np.ndarray
    dropped_no_speed: int = 0
    dropped_no_phase: int = 0
    balance_grade_mm_s: float | None = None  # the logged monitor configuration's, where the log has one

    def __len__(self) -> int:
        return int(self.phasor.size)

    def for_sensor(self, name: str) -> np.ndarray:
        """Boolean row mask of sensor ``name``."""
        return self.sensor_index == self.sensor_names.index(name)


def phasor_columns(source: str, asset: str, speed_timestamp_ns, speed_rpm, sensor_of_sample, sample_timestamp_ns,
                   amplitude, phase_deg, max_speed_age_ns: int = DEFAULT_MAX_SPEED_AGE_NS) -> LogPhasors:
    """Build :class:`LogPhasors` from columns (pure).

    speed_timestamp_ns, speed_rpm : (m,) the speed stream; sensor_of_sample : (n,) sensor names;
    sample_timestamp_ns, amplitude (0-peak), phase_deg (lag [deg], NaN where absent) : (n,).
    Raises :class:`LogPhasorError` when no row is left (no 1X sample, none with a phase, no speed).
    """
    sensor_of_sample = np.asarray(sensor_of_sample, dtype=object)
    t = np.asarray(sample_timestamp_ns, dtype=np.int64)
    amp = np.asarray(amplitude, dtype=float)
    lag = np.asarray(phase_deg, dtype=float)
    ts = np.asarray(speed_timestamp_ns, dtype=np.int64)
    sp = np.asarray(speed_rpm, dtype=float)
    if t.size == 0:
        raise LogPhasorError(f"{source}: asset {asset!r} has no 1X samples (kind '1x-peak'): nothing to balance or calibrate from")
    has_phase = np.isfinite(lag)
    if not has_phase.any():
        raise LogPhasorError(f"{source}: the 1X samples of asset {asset!r} carry no phase_deg ({t.size} samples): "
                             "balancing and calibration need the phase lag behind the keyphasor (interfaces.md \"Phase\")")
    if ts.size == 0:
        raise LogPhasorError(f"{source}: asset {asset!r} has no speed samples: the 1X samples cannot be given a speed")
    order = np.argsort(ts, kind="stable")
    ts, sp = ts[order], sp[order]
    j = np.searchsorted(ts, t, side="right") - 1
    has_speed = (j >= 0) & (t - ts[np.maximum(j, 0)] <= max_speed_age_ns)
    keep = has_phase & has_speed
    if not keep.any():
        raise LogPhasorError(f"{source}: no 1X sample of asset {asset!r} with a phase has a speed sample within "
                             f"{max_speed_age_ns / 1e9:g} s before it")
    rows = np.flatnonzero(keep)
    rows = rows[np.argsort(t[rows], kind="stable")]
    names, index = np.unique(sensor_of_sample[rows].astype(str), return_inverse=True)
    return LogPhasors(
        source=source, asset=asset, sensor_names=tuple(str(n) for n in names), sensor_index=index.astype(np.int64),
        timestamp_ns=t[rows], speed_rpm=sp[j[rows]], phasor=phasor_from_lag(amp[rows], lag[rows]),
        speed_timestamp_ns=ts, speed_stream_rpm=sp,
        dropped_no_speed=int(np.count_nonzero(has_phase & ~has_speed)), dropped_no_phase=int(np.count_nonzero(~has_phase)),
    )


def read_log_phasors(path, asset: str | None = None, max_speed_age_ns: int = DEFAULT_MAX_SPEED_AGE_NS) -> LogPhasors:
    """The 1X phasor rows of ``asset`` (default: the log's only asset) in the MCAP log at ``path``.

    Raises :class:`LogPhasorError` (one line naming the file) for an unreadable log, an asset it does
    not hold, or a log without phase (:func:`phasor_columns`).
    """
    from monitor.mcap_read import log_samples, recover_log  # mcap only when a log is read

    path = Path(path)
    recovered = recover_log(path)
    if not recovered.readable:
        raise LogPhasorError(recovered.summary() if recovered.size_bytes else f"{path}: empty or unreadable log")
    speeds_t, speeds_v, sensors, t, amp, lag = {}, {}, {}, {}, {}, {}
    for e in log_samples(recovered):
        if hasattr(e, "speed_rpm"):
            speeds_t.setdefault(e.asset, []).append(e.timestamp_ns)
            speeds_v.setdefault(e.asset, []).append(e.speed_rpm)
        elif e.kind == "1x-peak":
            sensors.setdefault(e.asset, []).append(e.sensor)
            t.setdefault(e.asset, []).append(e.timestamp_ns)
            amp.setdefault(e.asset, []).append(e.amplitude_m_s2)
            lag.setdefault(e.asset, []).append(np.nan if e.phase_deg is None else e.phase_deg)
    assets = sorted(set(speeds_t) | set(sensors))
    if asset is None:
        if len(assets) != 1:
            raise LogPhasorError(f"{path}: {len(assets)} assets in the log ({', '.join(assets) or 'none'}): name one")
        asset = assets[0]
    if asset not in assets:
        raise LogPhasorError(f"{path}: no samples of asset {asset!r} (the log holds: {', '.join(assets) or 'none'})")
    out = phasor_columns(str(path), asset, speeds_t.get(asset, []), speeds_v.get(asset, []), sensors.get(asset, []),
                         t.get(asset, []), amp.get(asset, []), lag.get(asset, []), max_speed_age_ns)
    grade = _logged_balance_grade(recovered.metadata)
    return out if grade is None else replace(out, balance_grade_mm_s=grade)


def _logged_balance_grade(metadata: dict) -> float | None:
    """``rules.excess_response.balance_grade_mm_s`` of the log's ``config`` metadata (the monitor's
    validated configuration, JSON), or None."""
    from monitor.mcap_log import METADATA_CONFIG

    try:
        config = json.loads(metadata[METADATA_CONFIG]["data"])
        grade = config["rules"]["excess_response"]["balance_grade_mm_s"]
    except (KeyError, TypeError, ValueError):
        return None
    return float(grade) if isinstance(grade, (int, float)) and not isinstance(grade, bool) and grade > 0 else None
