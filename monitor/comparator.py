"""The comparator: validated samples in, predictions and alert transitions out.

``Comparator.evaluate_batch(events, now_ns)`` is the one entry point that the live monitor, offline
replay, backtests and ``monitor.testing`` share (style.md: "one consumer loop calls a pure
evaluate(...) that replay can reuse"); ``evaluate(event, now_ns)`` is a batch of one. ``now_ns``
is the monitor's clock (receive time live, MCAP log time offline); nothing reads the wall clock.
Any cut of a sequence of events into batches gives the same result (``tests/test_batch_boundaries.py``).

Measurement time (``interfaces.md``, "Time: rules run on measurement time"):

- Every stream (an asset's speed; each sensor's ``1x-peak`` and ``overall-rms``) has a
  :class:`monitor.clock.StreamClock`: its offset ``receive - timestamp`` learned as a windowed
  minimum, wild timestamps rejected as ``timestamp-outlier`` without moving it, lasting clock
  steps taken after ``clock.STEP_SAMPLES`` consistent samples (logged as a WARNING, counted in
  ``status``). See ``monitor.clock`` for why each tolerance is what it is.
- A sample's time on the asset's timeline is ``timestamp_ns + shift`` (``shift`` is 0 unless the
  stream's clock disagrees with the asset's speed stream, its reference; ``monitor.clock``).
- Every rule except ``stale-data`` runs on the timeline: delays, dwell, hysteresis, passage timing,
  sensor-fault clearing, the speed-freshness hold. The asset's rule clock is the latest timeline
  time of its samples and never goes backwards: a sample earlier than it (out of order across the
  asset's streams, or within one stream's ``clock.REORDER_WINDOW_NS``) is applied at the rule
  clock, and its 1X prediction still uses the speed *as of its own time*: the latest speed sample
  whose time is <= the sample's, from a speed history that reaches ``REORDER_WINDOW_NS`` plus the
  freshness hold back (an as-of join, as ``merge_asof`` does). A sample more than the reorder
  window behind the rule clock is counted ``late`` in the stream's status; it meets a speed only
  if the history still holds one. Only the speed stream moves the rule clock freely: another
  stream moves it at most to the speed's latest time plus the freshness hold, so a stream whose
  clock is not yet aligned (a gateway 1 h ahead of the speed's, during its first second) cannot
  push the timeline into a future that the speed then never reaches. Before the first valid speed
  sample the timeline has not started (no rule has anything to time without a speed).
- Timers (a delay, a dwell) fire when the rule clock passes their deadline, i.e. when a sample
  later than the deadline arrives; the alert carries the deadline. ``tick(now_ns)`` advances only
  ``stale-data``, on the monitor's clock: a tick cannot know whether samples measured before a
  deadline are still on their way (a gateway buffering them), and nothing arriving at all is
  what stale-data reports. So the same samples give the same alerts whether they arrive in real
  time, 5x faster, or in one burst, and whatever the tick cadence.
- ``stale-data`` alone is judged on the monitor's clock (its timeouts count receive time); its
  transitions are stamped on the timeline, ``receive time - (speed offset - speed shift)``.
- Rejected samples (no trustworthy timestamp) are applied at the asset's rule clock.

Per asset it holds the map's 1X acceleration amplitude per sensor, precomputed at the balance-grade
unbalance (``rules.excess_response.balance_grade_scale``), and the state of every rule in
``monitor.rules``.

Speed: a batch is evaluated per asset in three steps (:class:`_AssetBatch`): one pass in order
for what is sequential by nature and needs no rule (stream clocks, rule clock, speed history and
the as-of join); numpy columns for the predictions, ratios and velocities; then the rules visit
only the entries that can change their state (a threshold crossed, a deadline due, a stale or
faulty stream, a condition timing or active, a critical-speed band entered or crossed, a
rejected or absurd sample); a run of entries between two visits only stores each stream's last
value. On a healthy machine that is a few per cent of the samples (``bench/bench_replay.py``).
"""

from __future__ import annotations

import logging
import math
from bisect import bisect_left, bisect_right
from collections import Counter
from collections.abc import Mapping, Sequence
from itertools import accumulate, repeat
from dataclasses import dataclass, field, replace

import numpy as np

from model.units import RAD_S_PER_RPM

from .clock import OUTLIER, OUTLIER_REASON, OUTLIER_TOLERANCE_NS, REORDER_WINDOW_NS, STEP_SAMPLES, STEPPED, StreamClock
from .events import AccelSample, Alert, Prediction, Rejected, SpeedSample
from .payloads import parse_key, parse_sample, sample_payload
from .rules import CriticalSpeedProximity, ExcessResponse, SensorFault, SeverityZone, StaleData
from .rules.unbalance_grade import UnbalanceGrade
from .unbalance_estimate import UnbalanceEstimator
from .rules.base import s_to_ns, transition
from .rules.excess_response import balance_grade_scale
from .rules.sensor_fault import FAULT_REASONS
from .rules.severity_zone import _INV_SQRT2

log = logging.getLogger(__name__)

#: Bound on the distinct reason counters kept for samples that name no monitored asset.
_MAX_UNATTRIBUTED_KEYS = 64
#: "Not yet" for the rule clock and the speed's time [ns]: an int below any time, so that the
#: per-sample comparisons stay int-int (as ``rules.base.NEVER_NS`` above any).
_BEFORE_NS = -(2**63)
#: Speed-history entries kept before the history is trimmed to its time span again (amortises the trim).
_HISTORY_SLACK = 256


@dataclass(slots=True)
class Evaluation:
    """What one event produced: the prediction it was compared with (1X samples with a fresh speed
    inside the map's grid), the alert transitions, in time order, and, for a sample whose
    timestamp its stream's clock rejected (``timestamp-outlier``), that rejection, to be
    recorded like any rejected sample."""

    prediction: Prediction | None
    alerts: list[Alert] = field(default_factory=list)
    rejection: Rejected | None = None


def interpolate_rows(speed_grid_rpm: np.ndarray, amplitudes: np.ndarray, rows: np.ndarray,
                     speed_rpm: np.ndarray) -> np.ndarray:
    """``amplitudes[rows[k]]`` at ``speed_rpm[k]``, linear between the grid speeds (one grid, a
    row of amplitudes per sensor of any asset that has that grid): the segment is the largest
    i <= n - 2 with ``grid[i] <= speed`` (``searchsorted``), the value ``a[i] + (a[i+1] - a[i])
    (speed - grid[i]) / (grid[i+1] - grid[i])``. Outside the grid, and for a NaN speed: NaN (the
    map does not extrapolate)."""
    s, x = speed_grid_rpm, speed_rpm
    i = s.searchsorted(x, side="right") - 1
    np.maximum(i, 0, out=i)
    np.minimum(i, len(s) - 2, out=i)
    s0, a0 = s[i], amplitudes[rows, i]
    out = a0 + (amplitudes[rows, i + 1] - a0) * (x - s0) / (s[i + 1] - s0)    # grid strictly increasing
    out[(x < s[0]) | (x > s[-1])] = np.nan
    return out


class AmplitudeTable:
    """Predicted 0-peak 1X acceleration [m/s^2] of one sensor, linear between the map's grid speeds
    (:func:`interpolate_rows`, which the comparator runs on the columns of a batch)."""

    __slots__ = ("speed_rpm", "amplitude_m_s2")

    def __init__(self, speed_rpm: np.ndarray, amplitude_m_s2: np.ndarray):
        self.speed_rpm = np.asarray(speed_rpm, dtype=float)
        self.amplitude_m_s2 = np.asarray(amplitude_m_s2, dtype=float)[None, :]

    def many(self, speed_rpm) -> np.ndarray:
        x = np.atleast_1d(np.asarray(speed_rpm, dtype=float))
        return interpolate_rows(self.speed_rpm, self.amplitude_m_s2, np.zeros(len(x), dtype=int), x)

    def __call__(self, speed_rpm: float) -> float | None:
        """One speed: the value, or None outside the grid."""
        value = float(self.many(speed_rpm)[0])
        return None if value != value else value


class _Asset:
    """Everything the comparator keeps for one asset."""

    def __init__(self, asset: str, response_map, config, counters: dict | None = None):
        rules = config.rules
        self.asset = asset
        self.map = response_map
        self.map_hash = response_map.content_hash
        self.scale = balance_grade_scale(rules.excess_response.balance_grade_mm_s, response_map)
        acc = response_map.acceleration_amplitude_m_s2 * self.scale
        self.sensors = tuple(
            s for s, q in zip(response_map.sensor_names, response_map.sensor_quantities) if q == "acceleration"
        )
        #: the map's speed grid and the predicted 1X amplitude of each sensor on it (a row each)
        self.grid_rpm = np.asarray(response_map.speed_rpm, dtype=float)
        self.amplitudes = np.array([acc[response_map.sensor_index(s)] for s in self.sensors], dtype=float)
        self.sensor_row = {s: j for j, s in enumerate(self.sensors)}
        #: where the comparator's stack of the amplitudes on this grid holds them (Comparator._stack)
        self.grid_key: bytes = self.grid_rpm.tobytes()
        self.stack_id = 0         # which stack (a small int: comparing grids' bytes per batch cost ~1 ms per 100 assets)
        self.stack_row0 = 0
        speed_hold_ns = s_to_ns(rules.stale_data.speed_timeout_s)
        vib_hold_ns = s_to_ns(rules.stale_data.vibration_timeout_s)
        self.speed_timeout_ns = speed_hold_ns
        self.stale = StaleData(asset, self.sensors, rules.stale_data)
        self.fault = SensorFault(asset, self.sensors, rules.sensor_fault)
        self.proximity = CriticalSpeedProximity(
            asset, response_map.critical_speeds_rpm, response_map.amplification_factors,
            rules.critical_speed_proximity, speed_hold_ns,
        )
        self.multiplier = rules.critical_speed_proximity.passage_setpoint_multiplier
        #: per critical speed (nc, band low, band high, required margin below nc, above nc), for the
        #: comparator's search of the speeds that enter or cross a band
        self.critical_rows = [[c.nc, c.low, c.high, c.sm_above, c.sm] for c in self.proximity.criticals]
        self.excess = ExcessResponse(asset, self.sensors, rules.excess_response, vib_hold_ns)
        self.severity = SeverityZone(asset, self.sensors, rules.severity_zone, vib_hold_ns)
        #: the live unbalance estimate and its rule (monitor.unbalance_estimate; maps with planes)
        self.unbalance = UnbalanceEstimator(asset, response_map, rules.unbalance_grade,
                                            rules.excess_response.balance_grade_mm_s)
        self.unbalance_grade = UnbalanceGrade(asset, rules.unbalance_grade)
        #: 1X rows not yet given to the estimator: (sensors, times, speeds, amplitudes, phases) columns
        #: of samples earlier than its next attempt (:meth:`_AssetBatch.unbalance`)
        self.unbalance_rows: tuple[list, list, list, list, list] = ([], [], [], [], [])
        self.max_speed_rpm = self.fault.max_speed_rpm
        self.max_acceleration_m_s2 = self.fault.max_acceleration_m_s2
        #: each accelerometer's stream clocks
        self.paths = {s: _SensorPath(s) for s in self.sensors}
        self.speed_clock = StreamClock()      # the asset's reference clock
        #: the rule clock: latest timeline time [ns]; _BEFORE_NS until the first speed sample
        self.clock_ns = _BEFORE_NS
        #: the speed history for as-of joins (timeline times, ascending) and its latest entry
        self.speed_t: list[int] = []
        self.speed_v: list[float] = []
        self.speed_rpm: float | None = None
        self.speed_ns = _BEFORE_NS            # timeline time of speed_rpm
        #: how far another stream may move the rule clock: the latest speed's time + the hold
        self.limit_ns = _BEFORE_NS
        self.history_ns = REORDER_WINDOW_NS + speed_hold_ns
        self.trim_at = _HISTORY_SLACK
        self.held: dict[tuple, Alert] = {}
        self.counters = counters if counters is not None else {
            "samples_received": 0, "samples_valid": 0, "samples_absurd": 0, "predictions": 0,
            "rejected": Counter(),
        }

    def keep_clocks(self, old: "_Asset") -> None:
        """Take over the stream clocks of the asset's previous state (a map replacement)."""
        self.speed_clock = old.speed_clock
        for sensor, path in self.paths.items():
            before = old.paths.get(sensor)
            if before is not None:
                path.clock_1x, path.clock_rms = before.clock_1x, before.clock_rms

    def clocks(self):
        """``(stream name, StreamClock)`` of every stream, for status."""
        yield "speed", self.speed_clock
        for sensor, path in self.paths.items():
            yield sensor, path.clock_1x
            yield f"{sensor}/overall-rms", path.clock_rms

    def due(self, at_ns: int, now_ns: int) -> bool:
        """Has some rule's deadline (a lower bound, ``rules.base.earliest``) been reached?
        ``at_ns`` on the timeline, ``now_ns`` (stale data) on the monitor's clock."""
        return (now_ns >= self.stale.next_due_ns or at_ns >= self.proximity.next_due_ns
                or at_ns >= self.excess.next_due_ns or at_ns >= self.severity.next_due_ns)

    def advance(self, at_ns: int | None, now_ns: int, line_ns: int | None) -> list[Alert]:
        """Fire the timeline timers due by ``at_ns`` (None: the timeline has not started) and the
        stale-data timers due by ``now_ns``; ``line_ns``: the speed clock's ``line_ns`` then."""
        alerts = self.on_timeline(self.stale.advance(now_ns), line_ns) if now_ns >= self.stale.next_due_ns else []
        if at_ns is not None:
            alerts += self.proximity.advance(at_ns)
            alerts += self.excess.advance(at_ns)
            alerts += self.severity.advance(at_ns)
        if len(alerts) > 1:
            alerts.sort(key=lambda a: a.timestamp_ns)
        return alerts

    @staticmethod
    def on_timeline(alerts: list[Alert], line_ns: int | None) -> list[Alert]:
        """Stale-data transitions (stamped on the monitor's clock) restamped on the timeline by the
        speed clock's ``line_ns`` (receive minus timeline time) of their moment."""
        if not alerts or not line_ns:
            return alerts
        return [replace(a, timestamp_ns=a.timestamp_ns - line_ns) for a in alerts]

    def rule_time(self, now_ns: int) -> int:
        """Timeline time of an event without a trustworthy timestamp (a rejected sample)."""
        if self.clock_ns != _BEFORE_NS:
            return self.clock_ns
        line = self.speed_clock.line_ns
        return now_ns - (line or 0)

    def speed_as_of(self, t_ns: int) -> tuple[float | None, int]:
        """The latest speed sample whose timeline time is <= t_ns: ``(speed_rpm, time)``, or
        ``(None, 0)`` when the history holds none (before the first, or too late)."""
        i = bisect_right(self.speed_t, t_ns)
        if i == 0:
            return None, 0
        return self.speed_v[i - 1], self.speed_t[i - 1]

    def remember_speed(self, t_ns: int, speed_rpm: float) -> None:
        """Add a valid speed sample to the history, sorted by time (one out of order within the
        speed stream's reorder window is inserted; it is not the latest speed)."""
        times = self.speed_t
        if not times or t_ns >= times[-1]:
            times.append(t_ns)
            self.speed_v.append(speed_rpm)
            self.speed_rpm, self.speed_ns = speed_rpm, t_ns
            self.limit_ns = t_ns + self.speed_timeout_ns
        else:
            i = bisect_right(times, t_ns)
            times.insert(i, t_ns)
            self.speed_v.insert(i, speed_rpm)
        if len(times) >= self.trim_at:
            self.trim_speed_history()

    def trim_speed_history(self) -> None:
        """Keep the history's time span (``history_ns``): an older entry can serve no as-of join
        within the reorder window that is still fresh (``speed_timeout_ns``)."""
        times = self.speed_t
        cut = bisect_left(times, times[-1] - self.history_ns)
        if cut:
            del times[:cut]
            del self.speed_v[:cut]
        self.trim_at = len(times) + _HISTORY_SLACK

    def interrupt(self, sensor) -> None:
        """A faulty sample of a stream ends the hold of its last good value (``rules.base``)."""
        if sensor is None:
            for c in self.proximity.criticals:
                if not c.dwell.active:
                    c.dwell.since_ns = None
        else:
            self.excess.not_applicable(sensor)
            self.severity.interrupt(sensor)

    def track(self, alerts: list[Alert]) -> None:
        """Keep the alerts that are raised and not yet cleared (status, map replacement)."""
        for a in alerts:
            key = (a.rule, a.sensor, a.values.get("critical_speed_rpm"), a.values.get("kind"),
                   a.values.get("stream"))
            if a.state == "raised":
                self.held[key] = a
            else:
                self.held.pop(key, None)


class _SensorPath:
    """One accelerometer's two stream clocks (1X and overall values may come from different
    processing chains)."""

    __slots__ = ("sensor", "clock_1x", "clock_rms")

    def __init__(self, sensor: str):
        self.sensor = sensor
        self.clock_1x = StreamClock()
        self.clock_rms = StreamClock()


class Comparator:
    """Stateful rule engine over any number of assets (one :class:`ResponseMap` each)."""

    def __init__(self, config, maps: Mapping):
        self.config = config
        self._prefix = config.prefix
        self._max_future_ns = round(config.ingest.max_future_s * 1e9)
        self._assets: dict[str, _Asset] = {}
        self._unattributed: Counter = Counter()
        #: per speed grid, the amplitude rows of every asset's sensors on it: one look-up per grid
        #: and batch for all assets that share it (a fleet of one blower type)
        self._stacks: list[tuple[np.ndarray, np.ndarray]] = []
        for asset, response_map in maps.items():
            self._assets[asset] = _Asset(asset, response_map, config)
            log.info("comparator: asset %s uses map %s", asset, response_map.content_hash)
        self._stack()

    def _stack(self) -> None:
        """(Re)build the amplitude stacks after the maps changed."""
        rows: dict[bytes, list] = {}
        grids: dict[bytes, np.ndarray] = {}
        for st in self._assets.values():
            have = rows.setdefault(st.grid_key, [])
            grids[st.grid_key] = st.grid_rpm
            st.stack_id = list(rows).index(st.grid_key)
            st.stack_row0 = sum(len(a) for a in have)
            have.append(st.amplitudes)
        self._stacks = [(grids[key], np.concatenate(parts)) for key, parts in rows.items()]

    @property
    def assets(self) -> tuple[str, ...]:
        return tuple(self._assets)

    def map_hash(self, asset: str) -> str | None:
        st = self._assets.get(asset)
        return None if st is None else st.map_hash

    def set_map(self, asset: str, response_map) -> list[Alert]:
        """Use ``response_map`` for ``asset`` from now on (a map that arrived from the model process).

        The same map (content hash) again changes nothing. A different map restarts every rule of
        the asset (its critical speeds and predictions changed) and returns the ``cleared``
        transitions of the alerts that were held, timestamped at the asset's rule clock (the
        latest held alert's time if the timeline has not started); counters and the streams'
        clocks carry over (they describe the gateways, not the map)."""
        old = self._assets.get(asset)
        if old is not None and old.map_hash == response_map.content_hash:
            return []
        new = _Asset(asset, response_map, self.config, counters=None if old is None else old.counters)
        if old is not None:
            new.keep_clocks(old)
        self._assets[asset] = new
        self._stack()
        log.info("comparator: asset %s uses map %s%s", asset, response_map.content_hash,
                 "" if old is None else f" (was {old.map_hash})")
        if old is None or not old.held:
            return []
        at_ns = old.clock_ns if old.clock_ns != _BEFORE_NS else max(a.timestamp_ns for a in old.held.values())
        return [
            transition(at_ns, asset, a.rule, "cleared", a.severity,
                       f"map replaced ({old.map_hash} -> {new.map_hash}); rule restarted",
                       sensor=a.sensor, values=a.values)
            for a in old.held.values()
        ]

    # -- the one evaluation path --------------------------------------------------------------
    def evaluate(self, event, now_ns: int) -> Evaluation:
        """Apply one validated sample or rejection received at ``now_ns`` [ns, the monitor's clock]:
        :meth:`evaluate_batch` of a batch of one."""
        result = self.evaluate_batch((event,), (now_ns,))
        predictions = result.predictions()
        return Evaluation(predictions[0][1] if predictions else None, [a for _i, a in result.alerts],
                          result.rejections[0][1] if result.rejections else None)

    def evaluate_batch(self, events: Sequence, now_ns: Sequence[int] | None = None) -> BatchResult:
        """Apply a batch of validated samples and rejections in their order; ``now_ns[i]`` is when
        ``events[i]`` was received [ns, the monitor's clock] (default: each event's ``receive_ns``).

        The live worker evaluates whatever its queue holds, offline replay and backtests the
        samples between two ticks or map records, ``monitor.testing`` the samples between two of the
        live timer's ticks. The result is the same for any cut of a sequence into batches: the
        state carried between batches is exactly what the per-sample rules carry.

        Per asset (module docstring, "Speed"): a pass over the batch in order for what is
        sequential by nature (stream clocks, the rule clock, the speed history), numpy columns
        for the predictions, ratios and velocities, then the rules."""
        result = BatchResult()
        groups: dict[str, list[int]] = {}
        assets, prefix = self._assets, self._prefix
        for i, event in enumerate(events):
            cls = type(event)
            if cls is SpeedSample or cls is AccelSample:
                asset = event.asset
                if asset not in assets:
                    self._unknown("no-map")
                    continue
            elif cls is Rejected:
                where = parse_key(event.key, prefix) if isinstance(event.key, str) else None
                if where is None or where[0] not in assets:
                    self._unknown(event.reason)
                    continue
                asset = where[0]
            else:
                raise TypeError(f"comparator: cannot evaluate a {cls.__name__}")
            group = groups.get(asset)
            if group is None:
                groups[asset] = [i]
            else:
                group.append(i)
        batches = [_AssetBatch(self, assets[asset], events, idx, now_ns, result) for asset, idx in groups.items()]
        for batch in batches:
            batch._timeline()
        with np.errstate(divide="ignore", invalid="ignore"):     # NaN marks "none" in the columns
            _columns(batches)
            for batch in batches:
                batch.rules()
                batch.unbalance()
        if len(groups) > 1 or result.estimates:    # each event's own outputs stay in their order (a stable sort)
            result.alerts.sort(key=_first)
            result.rejections.sort(key=_first)
            result.estimates.sort(key=_first)
        if result.alerts:
            result.alerts = [(i, _triggered(alert, events[i])) for i, alert in result.alerts]
        return result

    def _unknown(self, reason: str) -> None:
        if reason in self._unattributed or len(self._unattributed) < _MAX_UNATTRIBUTED_KEYS:
            self._unattributed[reason] += 1

    def _rejudged(self, event: Rejected):
        """A sample this comparator's stream clock rejected (read back from a log), parsed again so
        that the clock sees the same samples as live (a run of outliers can be a clock step); None
        for any other rejection."""
        if event.reason != OUTLIER_REASON:
            return None
        sample = parse_sample(event.key, event.payload, event.receive_ns, None, self._prefix,
                              max_future_ns=self._max_future_ns)
        return None if type(sample) is Rejected else sample

    def _clock_changed(self, st: _Asset, stream: str, clock: StreamClock, result: int) -> None:
        """A stream's clock stepped or its shift onto the timeline changed: log it (status counts it)."""
        if result == STEPPED:
            log.warning("asset %s, stream %s: clock step of %+.3f s accepted after %d consistent samples "
                        "(offset now %.3f s, shift onto the timeline %+.3f s)", st.asset, stream,
                        -clock.last_step_ns / 1e9, STEP_SAMPLES, clock.offset_ns / 1e9, clock.shift_ns / 1e9)
        else:
            log.warning("asset %s, stream %s: its clock is %+.3f s from the speed's; its samples are shifted by "
                        "%+.3f s onto the asset's timeline (a change of %+.3f s)", st.asset, stream,
                        -clock.shift_ns / 1e9, clock.shift_ns / 1e9, clock.last_step_ns / 1e9)

    def _outlier_detail(self, stream: str, clock: StreamClock, timestamp_ns: int, now_ns: int) -> str:
        """Why the stream's clock rejected ``timestamp_ns`` (its state at that sample)."""
        if now_ns - timestamp_ns < clock.offset_ns - OUTLIER_TOLERANCE_NS:
            return (f"timestamp_ns = {timestamp_ns} is {(clock.offset_ns - (now_ns - timestamp_ns)) / 1e9:.3g} s "
                    f"later than the {stream} stream's clock allows (learned offset {clock.offset_ns / 1e9:.3f} s, "
                    f"tolerance {OUTLIER_TOLERANCE_NS / 1e9:g} s)")
        return (f"timestamp_ns = {timestamp_ns} is {(clock.last_ts_ns - timestamp_ns) / 1e9:.3g} s before the "
                f"{stream} stream's last accepted sample ({clock.last_ts_ns}; reorder window "
                f"{REORDER_WINDOW_NS / 1e9:g} s)")

    # -- time-based rules and health --------------------------------------------------------------
    def tick(self, now_ns: int) -> list[Alert]:
        """Fire every stale-data timer whose deadline is <= now_ns [ns, the monitor's clock].

        The timeline's timers (delays, dwell) fire on samples only (module docstring)."""
        alerts = []
        for st in self._assets.values():
            fired = st.advance(None, now_ns, st.speed_clock.line_ns)
            if fired:
                st.track(fired)
                alerts += fired
        return alerts

    def active_alerts(self, asset: str) -> list[Alert]:
        """The ``raised`` transitions of the alerts of ``asset`` that hold now."""
        st = self._assets.get(asset)
        return [] if st is None else list(st.held.values())

    def unattributed(self) -> dict[str, int]:
        """Counts of samples that named no asset with a map, by reason (``no-map`` for valid ones)."""
        return dict(self._unattributed)

    def status(self, asset: str, now_ns: int) -> dict:
        """Health of one asset for ``PREFIX/ASSET/status`` (JSON-serialisable; ages in s, None = never).

        ``clocks``: per stream that delivered a sample, its learned offset ``receive - timestamp``
        [s], its shift onto the asset's timeline [s], and its outlier, step, shift-change and late
        counts (``monitor.clock``); ``timeline_ns``: the asset's rule clock."""
        st = self._assets.get(asset)
        if st is None:
            return {"timestamp_ns": now_ns, "asset": asset, "map_hash": None, "samples_received": 0,
                    "samples_valid": 0, "samples_rejected": 0, "samples_absurd": 0, "predictions": 0,
                    "rejected": {}, "speed_rpm": None, "last_sample_age_s": {}, "active_alerts": [],
                    "critical_speeds": [], "clocks": {}, "timeline_ns": None}
        c = st.counters

        def age(sensor):
            last = st.stale.last_ns(sensor)
            return None if last is None else (now_ns - last) / 1e9

        return {
            "timestamp_ns": now_ns,
            "asset": asset,
            "map_hash": st.map_hash,
            "samples_received": c["samples_received"],
            "samples_valid": c["samples_valid"],
            "samples_rejected": sum(c["rejected"].values()),
            "samples_absurd": c["samples_absurd"],
            "predictions": c["predictions"],
            "rejected": dict(c["rejected"]),
            "speed_rpm": st.speed_rpm,
            "last_sample_age_s": {"speed": age(None), **{s: age(s) for s in st.sensors}},
            "active_alerts": [a.to_dict() for a in st.held.values()],
            "critical_speeds": st.proximity.describe(),
            "balance_grade_scale": st.scale,
            "clocks": {name: clock.describe() for name, clock in st.clocks() if clock.offset_ns is not None},
            "timeline_ns": None if st.clock_ns == _BEFORE_NS else st.clock_ns,
        }


#: Below this many entries in a batch the rules visit every entry: finding the hot ones costs
#: some 60 numpy calls, more than visiting a few (the live worker at a low rate, a test's events).
_SKIP_MIN_ENTRIES = 64
#: Nor does an asset with fewer entries than this in a batch (a live batch of many assets).
_SKIP_MIN_ASSET_ENTRIES = 16
#: Most 1X rows an asset keeps for its unbalance estimator between two calls (bounds the memory
#: of a stream far faster than the estimate interval needs; any cut gives the same estimates).
_UNBALANCE_ROWS_MAX = 2048
#: What an entry of an asset's batch is (:class:`_AssetBatch`).
_SPEED, _ACCEL, _REJECTED, _OUTLIER, _UNKNOWN_SENSOR = range(5)


def _first(pair: tuple) -> int:
    return pair[0]


def _triggered(alert: Alert, event) -> Alert:
    """``alert`` with the stream and raw timestamp of the sample that computed it
    (:attr:`Alert.trigger_timestamp_ns`); a rejection (no trusted timestamp) has none."""
    cls = type(event)
    if cls is SpeedSample:
        stream = "speed"
    elif cls is AccelSample:
        stream = f"accel/{event.sensor}/{event.kind}"
    else:
        return alert
    return replace(alert, trigger_stream=stream, trigger_timestamp_ns=event.timestamp_ns)


@dataclass(slots=True)
class BatchResult:
    """What a batch of events produced (:meth:`Comparator.evaluate_batch`), each output tagged with
    the index of the event that produced it, in event order: ``alerts`` (an event's alerts in the
    order the rules emitted them), ``rejections`` (samples whose timestamp their stream's clock
    rejected, ``timestamp-outlier``, to be recorded like any rejected sample) and the predictions
    (1X samples with a fresh speed inside the map's grid): ``n_predictions`` of them, built as
    :class:`Prediction` objects only by :meth:`predictions` (offline replay without ``-o`` only
    counts them)."""

    alerts: list[tuple[int, Alert]] = field(default_factory=list)
    rejections: list[tuple[int, Rejected]] = field(default_factory=list)
    #: ``(event index, UnbalanceEstimate)`` of the live unbalance estimates the batch completed
    estimates: list[tuple[int, object]] = field(default_factory=list)
    n_predictions: int = 0
    #: per batch of assets: (the assets' _AssetBatch objects, of each prediction the one it is of
    #: and its entry there, its speed, predicted and measured amplitude, ratio)
    _prediction_columns: list[tuple] = field(default_factory=list)

    def by_event(self, n_events: int):
        """``(i, alerts, estimate, rejection, prediction)`` of each event ``i < n_events`` in order:
        its alert transitions (a list; an empty tuple when none), the unbalance estimate it
        completed, the rejection of its timestamp and its prediction (None where there is none). The live service publishes and records, and
        offline ``-o`` writes, a batch's outputs in this order."""
        alerts: dict[int, list[Alert]] = {}
        for i, a in self.alerts:
            mine = alerts.get(i)
            if mine is None:
                alerts[i] = [a]
            else:
                mine.append(a)
        # one look-up per event and output, iterated by zip and map: most events have a prediction at most
        events = range(n_events)
        return zip(events, map(alerts.get, events, repeat(())), map(dict(self.estimates).get, events),
                   map(dict(self.rejections).get, events), map(dict(self.predictions()).get, events))

    def predictions(self) -> list[tuple[int, Prediction]]:
        """``(event index, Prediction)`` of every prediction, in event order."""
        out = []
        for batches, which, local, speeds, predicted, measured, ratios in self._prediction_columns:
            for j, k, speed, p, m, r in zip(which, local, speeds, predicted, measured, ratios):
                b = batches[j]
                event = b.extra[k][0]
                out.append((b.idx[k], Prediction(b.st.asset, event.sensor, event.timestamp_ns, speed, p, m, r,
                                                 b.st.map_hash)))
        if len(self._prediction_columns) > 1 or len(out) > 1 and len(self._prediction_columns[0][0]) > 1:
            out.sort(key=_first)      # grouped by asset: back to event order
        return out


class _AssetBatch:
    """One asset's events of one batch, evaluated in three steps.

    1. :meth:`_timeline`: in order, what is sequential by nature and depends on no rule: the stream
       clocks (outliers, steps, shifts), each sample's timeline time and the rule clock, the
       speed history, the as-of join of each accelerometer sample to its speed (and whether that
       speed is fresh), the counters. Each entry keeps the reference clock's ``line_ns`` of its
       own moment (stale-data transitions are restamped with it).
    2. :func:`_columns`, for all assets of the batch at once: numpy columns of the predictions
       (:func:`interpolate_rows`), ratios and velocities; and (:func:`_hot_entries`, batches of
       64 entries or more) the sorted positions of each kind of entry that can change a rule:
       a speed inside or across a critical-speed band, a ratio above the excess threshold or
       below its clear level, a velocity outside the band of a severity level, an absurd value,
       a rejected sample, each stream's samples.
    3. :meth:`_rules`: the rules visit, in order, only the entries that can change something given
       the rules' state now (:meth:`_next`: those of step 2, a due deadline, a stale or faulty
       stream, a pending or active condition, a critical-speed visit); every other entry would
       only store its time or value, which :meth:`_skip` does for the run of them before the next
       visit (its last value per stream). The state that decides which entries are hot changes
       only at a visit, so the next one is looked up after each visit, by bisection in the sorted
       positions of each kind of hot entry.
    """

    __slots__ = ("cmp", "st", "events", "idx", "now_ns", "result", "code", "now", "at", "line", "value",
                 "speed", "sensor", "kind", "extra", "quiet", "predicted", "ratio", "velocity", "a_at", "a_now",
                 "static", "streams", "channels", "excess_rows")

    def __init__(self, comparator: Comparator, st: _Asset, events: Sequence, idx: list[int],
                 now_ns: Sequence[int] | None, result: BatchResult):
        self.cmp, self.st, self.events, self.idx, self.now_ns, self.result = comparator, st, events, idx, now_ns, result
        self.code: list[int] = []
        self.now: list[int] = []
        self.at: list[int] = []           # the rule clock at the entry (the timeline time its rules run at)
        self.line: list = []              # the speed clock's line_ns at the entry
        self.value: list[float] = []      # speed [rpm] or amplitude [m/s^2]
        self.speed: list[float] = []      # accelerometer: the fresh speed as of the sample's time, else NaN
        self.sensor: list = []            # accelerometer: its sensor; else None
        self.kind: list = []              # accelerometer: its kind; else None
        self.extra: dict[int, tuple] = {}  # per rejected / outlier / accelerometer entry: what its rules need
        self.quiet: set[int] = set()      # outliers re-judged from a log's rejected record: no outputs of their own
        self.static = None                # the sorted positions of the hot entries of _hot_entries (None: visit all)

    def rules(self) -> None:
        """Step 3, after steps 1 and 2 (a small batch: every entry visited)."""
        if not self.code:
            return
        if self.static is None:
            for k in range(len(self.code)):
                self._visit(k)
        else:
            self._rules()

    def unbalance(self) -> None:
        """The live unbalance estimate over the batch's 1X samples with a phase and a fresh speed
        (``monitor.unbalance_estimate``), and ``unbalance-grade`` on each estimate it completes.
        Independent of the other rules' state, so it runs after them; its alerts follow the
        other alerts of the sample that completed the estimate.

        The estimator attempts an estimate only at a row at or past its ``next_ns`` (timeline
        time) and gives the same estimates for any cut of its rows into calls, so rows earlier
        than that are only kept here (list appends) and handed over with the batch that holds a
        due row (or once ``_UNBALANCE_ROWS_MAX`` are kept): one estimator call per estimate
        interval instead of one per asset and batch, whose numpy set-up dominated a live batch
        of a few samples per asset. The rule clock never goes backwards, so a kept row is never
        the one that completes an estimate."""
        st = self.st
        if not st.unbalance.enabled:
            return
        limit, slow = st.max_acceleration_m_s2, st.unbalance.min_speed_rpm    # (the estimator leaves out slower rows)
        rows = [k for k, (code, kind, speed, value) in enumerate(zip(self.code, self.kind, self.speed, self.value))
                if code == _ACCEL and kind == "1x-peak" and speed >= slow and value <= limit
                and k not in self.quiet and self.extra[k][0].phase_deg is not None]
        if not rows:
            return
        kept = st.unbalance_rows
        n_kept = len(kept[0])
        for column, new in zip(kept, ([self.sensor[k] for k in rows], [self.at[k] for k in rows],
                                      [self.speed[k] for k in rows], [self.value[k] for k in rows],
                                      [self.extra[k][0].phase_deg for k in rows])):
            column.extend(new)
        due = st.unbalance.next_ns
        if due is not None and max(kept[1][n_kept:]) < due and n_kept + len(rows) < _UNBALANCE_ROWS_MAX:
            return
        estimates = st.unbalance.observe(*kept)
        st.unbalance_rows = ([], [], [], [], [])
        for row, estimate in estimates:
            i = self.idx[rows[max(row - n_kept, 0)]]     # row >= n_kept: the kept rows were all before next_ns
            self.result.estimates.append((i, estimate))
            alerts = st.unbalance_grade.on_estimate(estimate)
            if alerts:
                st.track(alerts)
                self.result.alerts.extend([(i, a) for a in alerts])

    # 1. -----------------------------------------------------------------------------------------
    def _timeline(self) -> None:
        cmp, st, events = self.cmp, self.st, self.events
        nows = [events[i].receive_ns for i in self.idx] if self.now_ns is None else [self.now_ns[i] for i in self.idx]
        entries = []
        add = entries.append
        extra = self.extra
        speed_clock = st.speed_clock
        paths = st.paths
        max_speed, max_accel = st.max_speed_rpm, st.max_acceleration_m_s2
        counters = st.counters
        rejected = counters["rejected"]
        valid = absurd = 0
        nan = math.nan
        for k, i in enumerate(self.idx):
            event, now = events[i], nows[k]
            cls = type(event)
            if cls is Rejected:
                sample = cmp._rejudged(event)
                if sample is None:
                    rejected[event.reason] += 1
                    extra[k] = (event.reason, event.detail, parse_key(event.key, cmp._prefix)[1])
                    add((_REJECTED, now, st.rule_time(now), speed_clock.line_ns, nan, nan, None, None))
                    continue
                event, cls = sample, type(sample)
                self.quiet.add(k)
            if cls is SpeedSample:
                clock, sensor, kind = speed_clock, None, None
                result = clock.observe(event.timestamp_ns, now)
            else:
                sensor, kind = event.sensor, event.kind
                path = paths.get(sensor)
                if path is None:
                    rejected["unknown-sensor"] += 1
                    add((_UNKNOWN_SENSOR, now, 0, speed_clock.line_ns, nan, nan, None, None))
                    continue
                clock = path.clock_1x if kind == "1x-peak" else path.clock_rms
                result = clock.observe(event.timestamp_ns, now, speed_clock.line_ns)
            if result:
                stream = "speed" if sensor is None else sensor if kind == "1x-peak" else f"{sensor}/{kind}"
                if result == OUTLIER:
                    extra[k] = self._outlier_of(event, sensor, stream, clock, now)
                    add((_OUTLIER, now, st.rule_time(now), speed_clock.line_ns, nan, nan, None, None))
                    continue
                cmp._clock_changed(st, stream, clock, result)
            t = event.timestamp_ns + clock.shift_ns
            at = st.clock_ns
            if sensor is None:
                if t > at:
                    st.clock_ns = at = t
                elif t < at - REORDER_WINDOW_NS:
                    clock.late += 1
                value = event.speed_rpm
                if value > max_speed:
                    absurd += 1
                else:
                    valid += 1
                    st.remember_speed(t, value)
                add((_SPEED, now, at, speed_clock.line_ns, value, nan, None, None))
                continue
            # another stream than the speed moves the rule clock at most to the speed's time + hold
            if t > at:
                limit = st.limit_ns
                if t <= limit:
                    st.clock_ns = at = t
                elif limit > at:
                    st.clock_ns = at = limit
                elif st.speed_rpm is None:
                    at = t      # no valid speed yet: the timeline has not started
            elif t < at - REORDER_WINDOW_NS:
                clock.late += 1
            value = event.amplitude_m_s2
            extra[k] = (event,)
            speed = nan
            if value > max_accel:
                absurd += 1
            else:
                valid += 1
                # the speed as of the sample's own time (as-of join); fresh if within the hold
                speed_ns = st.speed_ns
                if t >= speed_ns:
                    speed = st.speed_rpm        # None before the first valid speed
                else:
                    speed, speed_ns = st.speed_as_of(t)
                if speed is None or t - speed_ns > st.speed_timeout_ns:
                    speed = nan
            add((_ACCEL, now, at, speed_clock.line_ns, value, speed, sensor, kind))
        counters["samples_received"] += len(entries)
        counters["samples_valid"] += valid
        counters["samples_absurd"] += absurd
        if entries:
            (self.code, self.now, self.at, self.line, self.value, self.speed, self.sensor,
             self.kind) = map(list, zip(*entries))

    def _outlier_of(self, event, sensor, stream: str, clock: StreamClock, now: int) -> tuple:
        """``(sensor, detail, Rejected)`` of a sample whose timestamp its stream's clock rejected."""
        cmp, st = self.cmp, self.st
        detail = cmp._outlier_detail(stream, clock, event.timestamp_ns, now)
        st.counters["rejected"][OUTLIER_REASON] += 1
        key = f"{cmp._prefix}/{st.asset}/speed" if sensor is None else f"{cmp._prefix}/{st.asset}/accel/{sensor}"
        return sensor, detail, Rejected(key=key, payload=sample_payload(event), reason=OUTLIER_REASON, detail=detail,
                                        receive_ns=now)

    # 3. -----------------------------------------------------------------------------------------
    def _rules(self) -> None:
        n = len(self.code)
        k = 0
        while True:
            j = self._next(k, n)
            if j >= n:
                if k < n:
                    self._skip(k, n)
                return
            if j > k:
                self._skip(k, j)
            self._visit(j)
            k = j + 1

    def _next(self, k: int, n: int) -> int:
        """The first entry from ``k`` on that the rules must visit given their state now (``n``:
        none): a static one (rejected, absurd, near a critical-speed band); the first whose rule clock or receive time reaches
        a deadline (running maxima, so the search finds it or an entry before it: visiting one
        more is harmless); a sample of a stream that is stale, faulty or not seen yet; a ratio
        that can start an excess-response delay or clear its alert (any, during a delay); a
        velocity that can start a severity delay, clear the level or start the next one's delay
        (any, during a delay); any during a critical-speed visit."""
        st = self.st
        proximity, excess, severity, stale = st.proximity, st.excess, st.severity, st.stale
        if proximity.visiting or any(c.dwell.active for c in proximity.criticals):
            return k
        j = min(_next_of(self.static, k, n),
                bisect_left(self.a_at, min(proximity.next_due_ns, excess.next_due_ns, severity.next_due_ns), k),
                bisect_left(self.a_now, stale.next_due_ns, k))
        for stream, rows in self.streams.items():
            if _stream_state(st, stream) != _QUIET_STREAM:
                j = min(j, _next_of(rows, k, n))
        for sensor, (rows, clearing, above) in self.excess_rows.items():
            cond = excess.condition(sensor)
            j = min(j, _next_of(clearing if cond.active else above if cond.since_ns is None else rows, k, n))
        for key, (rows, by_level) in self.channels.items():
            ch = severity.channel(*key)
            if ch is None or (ch.armed and not ch.level) or _pending(ch):
                j = min(j, _next_of(rows, k, n))
            else:
                j = min(j, _next_of(by_level[ch.level], k, n))
        return j

    def _skip(self, k: int, j: int) -> None:
        """Entries ``k .. j - 1``, none of them hot: what their rules would do is store the last
        value of each stream (stale-data's receive time, the previous speed of critical-speed
        passages, the severity channel's velocity and speed)."""
        st = self.st
        for stream, rows in self.streams.items():
            q = _last_of(rows, k, j)
            if q >= 0:
                st.stale.stream(stream).last_ns = self.now[q]
                if stream is None:
                    st.proximity._last_speed, st.proximity._last_ns = self.value[q], self.at[q]
        for key, (rows, _by_level) in self.channels.items():
            q = _last_of(rows, k, j)
            if q >= 0:
                ch = st.severity.channel(*key)
                ch.velocity, ch.speed_rpm = self.velocity[q], self.speed[q]

    def _visit(self, k: int) -> None:
        code = self.code[k]
        if code == _SPEED:
            alerts = self._speed(k)
        elif code == _ACCEL:
            alerts = self._accel(k)
        elif code == _REJECTED:
            alerts = self._rejected(k)
        elif code == _OUTLIER:
            alerts = self._outlier(k)
        else:
            alerts = self._unknown_sensor(k)
        if alerts:
            self.st.track(alerts)
            i = self.idx[k]
            self.result.alerts.extend([(i, a) for a in alerts])

    def _speed(self, k: int) -> list[Alert]:
        st, at, now, line = self.st, self.at[k], self.now[k], self.line[k]
        speed = self.value[k]
        alerts = st.advance(at, now, line) if st.due(at, now) else []
        if speed > st.max_speed_rpm:
            alerts += st.fault.fault(None, "absurd-value", st.fault.absurd_speed(speed), at)
            return alerts
        alerts += st.on_timeline(st.stale.seen(None, now), line)
        alerts += st.fault.good(None, at)
        alerts += st.proximity.on_speed(speed, at)
        return alerts

    def _accel(self, k: int) -> list[Alert]:
        st, at, now, line = self.st, self.at[k], self.now[k], self.line[k]
        sensor, kind, amplitude = self.sensor[k], self.kind[k], self.value[k]
        alerts = st.advance(at, now, line) if st.due(at, now) else []
        if amplitude > st.max_acceleration_m_s2:
            alerts += st.fault.fault(sensor, "absurd-value", st.fault.absurd_acceleration(amplitude), at)
            st.interrupt(sensor)
            return alerts
        alerts += st.on_timeline(st.stale.seen(sensor, now), line)
        alerts += st.fault.good(sensor, at)
        speed = self.speed[k]
        if speed != speed:      # NaN: no fresh speed, nothing to compare with
            return alerts
        proximity = st.proximity
        multiplier = st.multiplier if proximity.in_passage else 1.0
        if kind == "1x-peak":
            predicted = self.predicted[k]
            if predicted == predicted:
                excess = st.excess
                if excess.applies(speed, predicted):
                    alerts += excess.on_ratio(sensor, self.ratio[k], speed, predicted, amplitude, at, multiplier)
                else:
                    excess.not_applicable(sensor)
            if proximity.visiting:
                proximity.on_amplitude(sensor, amplitude, speed)
        velocity = self.velocity[k]
        if velocity == velocity:
            alerts += st.severity.on_velocity(sensor, kind, velocity, speed, at, multiplier)
        return alerts

    def _rejected(self, k: int) -> list[Alert]:
        st, now = self.st, self.now[k]
        reason, detail, sensor = self.extra[k]
        alerts = st.advance(None, now, self.line[k]) if now >= st.stale.next_due_ns else []
        if reason in FAULT_REASONS:
            alerts += st.fault.fault(sensor, reason, detail, self.at[k])
            st.interrupt(sensor)
        return alerts

    def _outlier(self, k: int) -> list[Alert]:
        st, now = self.st, self.now[k]
        sensor, detail, rejection = self.extra[k]
        alerts = st.advance(None, now, self.line[k]) if now >= st.stale.next_due_ns else []
        alerts += st.fault.fault(sensor, OUTLIER_REASON, detail, self.at[k])
        st.interrupt(sensor)
        if k not in self.quiet:
            self.result.rejections.append((self.idx[k], rejection))
        return alerts

    def _unknown_sensor(self, k: int) -> list[Alert]:
        st, now = self.st, self.now[k]
        return st.advance(None, now, self.line[k]) if now >= st.stale.next_due_ns else []


#: A stream whose samples only store their receive time: not stale, seen before, not faulty.
_QUIET_STREAM = (False, False, False)


def _columns(batches: list[_AssetBatch]) -> None:
    """Step 2 of every asset's batch at once: predictions, ratios [-] and velocities [mm/s r.m.s.]
    of the accelerometer entries with a fresh speed (NaN elsewhere) as numpy columns over all
    entries of all assets (a batch of the live worker holds a few samples each of many assets),
    one table look-up per (asset, sensor)."""
    batches = [b for b in batches if b.code]
    if not batches:
        return
    stacks = batches[0].cmp._stacks
    speed = np.array([x for b in batches for x in b.speed])
    value = np.array([x for b in batches for x in b.value])
    is_1x = np.array([k == "1x-peak" for b in batches for k in b.kind])
    # each entry's row in its grid's stack (-1: not an accelerometer of the map)
    row = np.array([b.st.stack_row0 + b.st.sensor_row.get(name, -1 - b.st.stack_row0)
                    for b in batches for name in b.sensor])
    predicted = np.full(len(speed), np.nan)
    wanted = ~np.isnan(speed) & is_1x & (row >= 0)
    keys = {b.st.stack_id for b in batches}
    for key in keys:
        grid, amplitudes = stacks[key]
        mine = wanted
        if len(keys) > 1:
            mine = wanted & np.array([b.st.stack_id == key for b in batches for _k in b.code])
        at = np.flatnonzero(mine)
        if at.size:
            predicted[at] = interpolate_rows(grid, amplitudes, row[at], speed[at])
    predicted[~(predicted > 0.0)] = np.nan
    ratio = value / predicted
    # velocity_mm_s_rms(amplitude, kind, speed * RAD_S_PER_RPM), the same operations on columns
    velocity = 1e3 * value / (speed * RAD_S_PER_RPM)
    velocity = np.where(is_1x, velocity * _INV_SQRT2, velocity)
    min_speed = np.array([b.st.severity.min_speed_rpm for b in batches for _k in b.code])
    velocity[~((speed >= min_speed) & (speed > 0.0))] = np.nan
    predicted_l, ratio_l, velocity_l = predicted.tolist(), ratio.tolist(), velocity.tolist()
    lengths = [len(b.code) for b in batches]
    starts = [0, *accumulate(lengths)]
    for b, start, end in zip(batches, starts, starts[1:]):
        b.predicted, b.ratio, b.velocity = predicted_l[start:end], ratio_l[start:end], velocity_l[start:end]
    _predictions(batches, starts, ~np.isnan(predicted), speed, predicted, value, ratio)
    if len(speed) >= _SKIP_MIN_ENTRIES and any(len(b.code) >= _SKIP_MIN_ASSET_ENTRIES for b in batches):
        _hot_entries(batches, lengths, starts, is_1x, speed, value, predicted, ratio, velocity)


def _predictions(batches: list[_AssetBatch], starts: list[int], made, speed, predicted, value, ratio) -> None:
    """The entries with a prediction (``made``, a mask over all assets' entries): counted per asset
    and kept as columns over the whole batch for :meth:`BatchResult.predictions` (without those
    re-judged from a log's record). One set of columns per batch, not per asset: a live batch
    holds a few samples of each of many assets."""
    pos = np.flatnonzero(made)
    if not pos.size:
        return
    which = np.searchsorted(starts, pos, side="right") - 1
    for j, n in enumerate(np.bincount(which, minlength=len(batches)).tolist()):
        if n:
            batches[j].st.counters["predictions"] += n
    quiet = [starts[j] + k for j, b in enumerate(batches) if b.quiet for k in b.quiet]
    if quiet:
        keep = ~np.isin(pos, quiet)
        pos, which = pos[keep], which[keep]
        if not pos.size:
            return
    result = batches[0].result
    result.n_predictions += int(pos.size)
    result._prediction_columns.append((batches, which.tolist(), (pos - np.asarray(starts)[which]).tolist(),
                                       speed[pos].tolist(), predicted[pos].tolist(), value[pos].tolist(),
                                       ratio[pos].tolist()))


def _hot_entries(batches: list[_AssetBatch], lengths: list[int], starts: list[int], is_1x, speed, value, predicted,
                 ratio, velocity) -> None:
    """Step 2, for the rules: the sorted positions of each kind of entry that can change a rule's
    state (``_AssetBatch._next``), per asset, computed over all assets' entries at once (the
    configuration's thresholds are the same for every asset; each asset's critical speeds and
    previous speed are gathered per entry)."""
    code = np.array([c for b in batches for c in b.code])
    which = np.repeat(np.arange(len(batches)), lengths)
    is_speed, is_accel = code == _SPEED, code == _ACCEL
    valid_speed = is_speed & (value <= np.array([b.st.max_speed_rpm for b in batches])[which])
    valid_accel = is_accel & (value <= np.array([b.st.max_acceleration_m_s2 for b in batches])[which])
    static = ~(is_speed | is_accel) | (is_speed & ~valid_speed) | (is_accel & ~valid_accel)
    static[_near_bands(batches, which, valid_speed, value)] = True
    # a stream id per valid sample: each asset's speed, then its sensors
    bases = [0, *accumulate(1 + len(b.st.sensors) for b in batches)]
    stream = np.array([bases[j] + (0 if name is None else 1 + b.st.sensor_row.get(name, -1))
                       for j, b in enumerate(batches) for name in b.sensor])
    valid = valid_speed | valid_accel
    st0 = batches[0].st
    excess, severity = st0.excess, st0.severity
    has_prediction = valid_accel & ~np.isnan(predicted)
    applies = has_prediction & (speed >= excess.min_speed_rpm) & (predicted >= excess.min_predicted_m_s2)
    channel = stream * 2 + ~is_1x
    has_velocity = valid_accel & ~np.isnan(velocity)
    by_level = [has_velocity & (velocity > severity.lowest_limit_mm_s)]
    for level in range(1, len(severity.limits) + 1):
        moves = velocity < severity.clear_levels[level - 1]
        if level < len(severity.limits):
            moves |= velocity > min(severity.limits[level:])
        by_level.append(has_velocity & moves)
    streams = _grouped(stream, valid)
    ratios = [_grouped(stream, m) for m in (has_prediction, applies & (ratio < excess.clear_below),
                                             applies & (ratio > excess.threshold))]
    channels = _grouped(channel, has_velocity)
    levels = [_grouped(channel, m) for m in by_level]
    static_l = np.flatnonzero(static).tolist()
    for j, b in enumerate(batches):
        if len(b.code) < _SKIP_MIN_ASSET_ENTRIES:
            continue        # its few entries are visited (cheaper than its look-up structures)
        start, end, base = starts[j], starts[j + 1], bases[j]
        local = _localizer(start)
        b.static = local(static_l[bisect_left(static_l, start):bisect_left(static_l, end)])
        b.a_at = list(accumulate(b.at, max))       # running maxima, for the deadline searches of _next
        b.a_now = list(accumulate(b.now, max))
        names = (None, *b.st.sensors)
        b.streams = {names[i]: local(streams.get(base + i, ())) for i in range(len(names))}
        b.excess_rows = {name: tuple(local(r.get(base + 1 + i, ())) for r in ratios)
                         for i, name in enumerate(b.st.sensors) if base + 1 + i in streams}
        b.channels = {}
        for i, name in enumerate(b.st.sensors):
            for kind, odd in (("1x-peak", 0), ("overall-rms", 1)):
                key = (base + 1 + i) * 2 + odd
                if key in channels:
                    b.channels[(name, kind)] = (local(channels[key]), [local(lv.get(key, ())) for lv in levels])


def _near_bands(batches: list[_AssetBatch], which, valid_speed, value) -> np.ndarray:
    """Positions of the valid speed samples inside a critical-speed band of their asset or whose
    step from the asset's previous speed straddles one (margin_pct and the side's required margin,
    as ``CriticalSpeedProximity.on_speed`` computes them)."""
    rows = np.flatnonzero(valid_speed)
    n_crit = max(len(b.st.proximity.criticals) for b in batches)
    if not rows.size or not n_crit:
        return rows[:0]
    s, of = value[rows], which[rows]
    previous = np.array([np.nan if b.st.proximity._last_speed is None else b.st.proximity._last_speed
                         for b in batches])
    prev = np.concatenate(([np.nan], s[:-1]))
    first = np.concatenate(([True], of[1:] != of[:-1]))
    prev[first] = previous[of[first]]

    pad = [[np.nan] * 5]
    crit = np.array([b.st.critical_rows + pad * (n_crit - len(b.st.critical_rows)) for b in batches])[of]
    nc, low, high, sm_above, sm = (crit[:, :, q] for q in range(5))
    s2, p2 = s[:, None], prev[:, None]
    m = np.where(s2 <= 0.0, np.inf, 100.0 * np.abs(s2 - nc) / s2)
    near = m < np.where(s2 < nc, sm_above, sm)
    near |= ((p2 <= low) & (s2 >= high)) | ((p2 >= high) & (s2 <= low))
    return rows[near.any(axis=1)]


def _grouped(ids: np.ndarray, mask: np.ndarray) -> dict[int, list[int]]:
    """``{id: sorted positions}`` of the entries in ``mask``, by their ``ids``."""
    pos = np.flatnonzero(mask)
    if not pos.size:
        return {}
    keys = ids[pos]
    order = np.argsort(keys, kind="stable")
    pos, keys = pos[order], keys[order]
    cuts = (np.flatnonzero(np.diff(keys)) + 1).tolist()
    pos_l = pos.tolist()
    bounds = [0, *cuts, len(pos_l)]
    return dict(zip(keys[bounds[:-1]].tolist(), (pos_l[a:b] for a, b in zip(bounds, bounds[1:]))))


def _localizer(start: int):
    return (lambda positions: list(positions)) if start == 0 else (lambda positions: [p - start for p in positions])


def _next_of(positions: list[int], k: int, n: int) -> int:
    """The first of the sorted ``positions`` >= k, else n."""
    i = bisect_left(positions, k)
    return positions[i] if i < len(positions) else n


def _last_of(positions: list[int], k: int, j: int) -> int:
    """The last of the sorted ``positions`` in ``k .. j - 1``, else -1."""
    i = bisect_left(positions, j) - 1
    return positions[i] if i >= 0 and positions[i] >= k else -1


def _stream_state(st: _Asset, stream) -> tuple:
    stale = st.stale.stream(stream)
    return stale.active, stale.last_ns is None, st.fault.stream(stream).active


def _pending(ch) -> bool:
    """Has some level's delay of a severity channel started (a condition not active, timing)?"""
    return any(not c.active and c.since_ns is not None for c in ch.conds)
