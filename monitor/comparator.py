"""The comparator: validated samples in, predictions and alert transitions out.

``Comparator.evaluate(event, now_ns)`` is the one pure-logic entry point that the live monitor and
the offline replay share (style.md: "one consumer loop calls a pure evaluate(...) that replay can
reuse"). ``now_ns`` is the monitor's clock (receive time live, MCAP log time offline); nothing
reads the wall clock.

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

Speed: offline replay runs this code for whole logs (>= 200 000 samples/s is the aim,
``bench/bench_replay.py``), so the per-sample paths walk the rules' timers only when a deadline is
due, resolve each sensor's rule state once (``_SensorPath``), and skip a rule's method where it
would do nothing but reset or store a value (each such place says which call it stands for).
``apply`` is ``evaluate`` without the :class:`Evaluation` object.
"""

from __future__ import annotations

import logging
from bisect import bisect_left, bisect_right
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from math import trunc as _trunc

import numpy as np

from model.units import RAD_S_PER_RPM

from .clock import OUTLIER, OUTLIER_REASON, OUTLIER_TOLERANCE_NS, REORDER_WINDOW_NS, STEP_SAMPLES, STEPPED, StreamClock
from .events import AccelSample, Alert, Prediction, Rejected, SpeedSample
from .payloads import parse_key, parse_sample, sample_payload
from .rules import CriticalSpeedProximity, ExcessResponse, SensorFault, SeverityZone, StaleData
from .rules.base import s_to_ns, transition
from .rules.excess_response import balance_grade_scale
from .rules.sensor_fault import FAULT_REASONS
from .rules.severity_zone import _INV_SQRT2

log = logging.getLogger(__name__)

_new = object.__new__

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


class AmplitudeTable:
    """Predicted 0-peak 1X acceleration [m/s^2] of one sensor, linear between the map's grid speeds.

    Scalar look-up without numpy calls, O(1): on a uniform grid by division; otherwise through a
    table of uniform buckets that gives the segment at each bucket's start, then a step or two to
    the segment ``bisect`` would find (the largest i <= n - 2 with speed[i] <= speed_rpm), so the
    value is the same. (Bisection itself cost 0.3 us of a 0.6 us look-up here.) Outside the grid:
    None (the map does not extrapolate)."""

    __slots__ = ("_speed", "_amp", "_lo", "_hi", "_step", "_n", "_bucket_start", "_per_bucket")

    def __init__(self, speed_rpm: np.ndarray, amplitude_m_s2: np.ndarray):
        speed = np.asarray(speed_rpm, dtype=float)
        self._speed = speed.tolist()
        self._amp = np.asarray(amplitude_m_s2, dtype=float).tolist()
        self._lo, self._hi, self._n = self._speed[0], self._speed[-1], len(self._speed)
        steps = np.diff(speed)
        uniform = np.allclose(steps, steps[0], rtol=1e-9, atol=0.0)
        self._step = float(steps[0]) if uniform else None
        n_buckets = min(4 * self._n, 1 << 20)
        edges = self._lo + (self._hi - self._lo) * np.arange(n_buckets + 1) / n_buckets
        starts = np.clip(np.searchsorted(speed, edges, side="right") - 1, 0, self._n - 2)
        # one spare entry: rounding can put speed_rpm == hi one bucket past the last edge
        self._bucket_start = starts.tolist() + [self._n - 2]
        self._per_bucket = n_buckets / (self._hi - self._lo) if self._hi > self._lo else 0.0

    def __call__(self, speed_rpm: float) -> float | None:
        if not self._lo <= speed_rpm <= self._hi:
            return None
        # math.trunc and a comparison, not int() and min(): 120 ns and 220 ns each on this CPython
        speed = self._speed
        last = self._n - 2
        if self._step is not None:
            i = _trunc((speed_rpm - self._lo) / self._step)
            if i > last:
                i = last
        else:
            i = self._bucket_start[_trunc((speed_rpm - self._lo) * self._per_bucket)]
            while i < last and speed[i + 1] <= speed_rpm:
                i += 1
            while speed[i] > speed_rpm:
                i -= 1
        s0 = speed[i]
        a0 = self._amp[i]
        return a0 + (self._amp[i + 1] - a0) * (speed_rpm - s0) / (speed[i + 1] - s0)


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
        self.tables = {s: AmplitudeTable(response_map.speed_rpm, acc[response_map.sensor_index(s)]) for s in self.sensors}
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
        self.excess = ExcessResponse(asset, self.sensors, rules.excess_response, vib_hold_ns)
        self.severity = SeverityZone(asset, self.sensors, rules.severity_zone, vib_hold_ns)
        self.max_speed_rpm = self.fault.max_speed_rpm
        self.max_acceleration_m_s2 = self.fault.max_acceleration_m_s2
        # per-stream state of the rules, looked up once per sample (``sensor`` None is speed)
        self.paths = {s: _SensorPath(self, s) for s in self.sensors}
        self.speed_stale = self.stale.stream(None)
        self.speed_fault = self.fault.stream(None)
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

    def advance(self, at_ns: int | None, now_ns: int) -> list[Alert]:
        """Fire the timeline timers due by ``at_ns`` (None: the timeline has not started) and the
        stale-data timers due by ``now_ns``."""
        alerts = self.on_timeline(self.stale.advance(now_ns)) if now_ns >= self.stale.next_due_ns else []
        if at_ns is not None:
            alerts += self.proximity.advance(at_ns)
            alerts += self.excess.advance(at_ns)
            alerts += self.severity.advance(at_ns)
        if len(alerts) > 1:
            alerts.sort(key=lambda a: a.timestamp_ns)
        return alerts

    def on_timeline(self, alerts: list[Alert]) -> list[Alert]:
        """Stale-data transitions (stamped on the monitor's clock) restamped on the timeline."""
        if not alerts:
            return alerts
        line = self.speed_clock.line_ns
        if not line:
            return alerts
        return [replace(a, timestamp_ns=a.timestamp_ns - line) for a in alerts]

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
    """One accelerometer's look-ups, resolved once: its map table, its stream state in the rules
    and its two stream clocks (1X and overall values may come from different processing chains)."""

    __slots__ = ("sensor", "predict", "stale", "fault", "excess", "severity", "clock_1x", "clock_rms")

    def __init__(self, st: _Asset, sensor: str):
        self.sensor = sensor
        self.predict = st.tables[sensor].__call__   # the bound method: 0.1 us less than table(...)
        self.stale = st.stale.stream(sensor)
        self.fault = st.fault.stream(sensor)
        self.excess = st.excess.condition(sensor)
        self.severity: dict[str, object] = {}       # kind -> SeverityZone channel, once it exists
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
        for asset, response_map in maps.items():
            self._assets[asset] = _Asset(asset, response_map, config)
            log.info("comparator: asset %s uses map %s", asset, response_map.content_hash)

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

    # -- the hot path ---------------------------------------------------------------------------
    def evaluate(self, event, now_ns: int) -> Evaluation:
        """Apply one validated sample or rejection received at ``now_ns`` [ns, the monitor's clock]."""
        prediction, alerts, rejection = self.apply(event, now_ns)
        return Evaluation(prediction, alerts, rejection)

    def apply(self, event, now_ns: int) -> tuple[Prediction | None, list[Alert], Rejected | None]:
        """:meth:`evaluate` without the :class:`Evaluation` object: ``(prediction, alerts, rejection)``.

        The same code for the same result; offline replay's loop calls it because building the
        Evaluation cost 0.3 us per sample here (bench/bench_replay.py)."""
        cls = type(event)
        if cls is AccelSample:
            return self._accel(event, now_ns)
        if cls is SpeedSample:
            return self._speed(event, now_ns)
        if cls is Rejected:
            return self._rejected(event, now_ns)
        raise TypeError(f"comparator: cannot evaluate a {cls.__name__}")

    def _unknown(self, reason: str) -> tuple[None, list[Alert], None]:
        if reason in self._unattributed or len(self._unattributed) < _MAX_UNATTRIBUTED_KEYS:
            self._unattributed[reason] += 1
        return None, [], None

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

    def _outlier(self, st: _Asset, sensor, stream: str, clock: StreamClock, event, now_ns: int):
        """A sample whose timestamp its stream's clock rejects: a sensor fault, recorded as rejected."""
        ts = event.timestamp_ns
        if now_ns - ts < clock.offset_ns - OUTLIER_TOLERANCE_NS:
            detail = (f"timestamp_ns = {ts} is {(clock.offset_ns - (now_ns - ts)) / 1e9:.3g} s later than the "
                      f"{stream} stream's clock allows (learned offset {clock.offset_ns / 1e9:.3f} s, "
                      f"tolerance {OUTLIER_TOLERANCE_NS / 1e9:g} s)")
        else:
            detail = (f"timestamp_ns = {ts} is {(clock.last_ts_ns - ts) / 1e9:.3g} s before the {stream} stream's "
                      f"last accepted sample ({clock.last_ts_ns}; reorder window {REORDER_WINDOW_NS / 1e9:g} s)")
        counters = st.counters
        counters["rejected"][OUTLIER_REASON] += 1
        alerts = st.advance(None, now_ns) if now_ns >= st.stale.next_due_ns else []
        alerts += st.fault.fault(sensor, OUTLIER_REASON, detail, st.rule_time(now_ns))
        st.interrupt(sensor)
        if alerts:
            st.track(alerts)
        key = (f"{self._prefix}/{st.asset}/speed" if sensor is None
               else f"{self._prefix}/{st.asset}/accel/{sensor}")
        return None, alerts, Rejected(key=key, payload=sample_payload(event), reason=OUTLIER_REASON,
                                      detail=detail, receive_ns=now_ns)

    # The two sample paths below are the per-sample cost of the live monitor and of offline replay
    # (bench/bench_replay.py): the rules' timers are walked only when a deadline is due, and the
    # rules' methods are called only when they have something to do (a stale or faulty stream, a
    # visit inside a critical-speed band); each skipped call is the no-op the method would do.
    def _speed(self, event: SpeedSample, now_ns: int):
        st = self._assets.get(event.asset)
        if st is None:
            return self._unknown("no-map")
        counters = st.counters
        counters["samples_received"] += 1
        clock = st.speed_clock
        result = clock.observe(event.timestamp_ns, now_ns)
        if result:
            if result == OUTLIER:
                return self._outlier(st, None, "speed", clock, event, now_ns)
            self._clock_changed(st, "speed", clock, result)
        t = event.timestamp_ns + clock.shift_ns
        at = st.clock_ns
        if t > at:
            st.clock_ns = at = t
        elif t < at - REORDER_WINDOW_NS:
            clock.late += 1
        alerts = st.advance(at, now_ns) if st.due(at, now_ns) else []
        speed = event.speed_rpm
        if speed > st.max_speed_rpm:
            counters["samples_absurd"] += 1
            alerts += st.fault.fault(None, "absurd-value", st.fault.absurd_speed(speed), at)
        else:
            counters["samples_valid"] += 1
            stream = st.speed_stale
            if stream.active or stream.last_ns is None:
                alerts += st.on_timeline(st.stale.seen(None, now_ns))
            else:
                stream.last_ns = now_ns
            if st.speed_fault.active:
                alerts += st.fault.good(None, at)
            alerts += st.proximity.on_speed(speed, at)
            times = st.speed_t
            if times and t < times[-1]:
                st.remember_speed(t, speed)
            else:   # st.remember_speed(t, speed) of a sample in order, inlined: every speed sample
                times.append(t)
                st.speed_v.append(speed)
                st.speed_rpm, st.speed_ns = speed, t
                st.limit_ns = t + st.speed_timeout_ns
                if len(times) >= st.trim_at:
                    st.trim_speed_history()
        if alerts:
            st.track(alerts)
        return None, alerts, None

    def _accel(self, event: AccelSample, now_ns: int):
        st = self._assets.get(event.asset)
        if st is None:
            return self._unknown("no-map")
        counters = st.counters
        counters["samples_received"] += 1
        sensor = event.sensor
        path = st.paths.get(sensor)
        if path is None:
            counters["rejected"]["unknown-sensor"] += 1
            alerts = st.advance(None, now_ns) if now_ns >= st.stale.next_due_ns else []
            if alerts:
                st.track(alerts)
            return None, alerts, None
        kind = event.kind
        clock = path.clock_1x if kind == "1x-peak" else path.clock_rms
        result = clock.observe(event.timestamp_ns, now_ns, st.speed_clock.line_ns)
        if result:
            if result == OUTLIER:
                return self._outlier(st, sensor, sensor if kind == "1x-peak" else f"{sensor}/{kind}", clock, event,
                                     now_ns)
            self._clock_changed(st, sensor if kind == "1x-peak" else f"{sensor}/{kind}", clock, result)
        t = event.timestamp_ns + clock.shift_ns
        # another stream than the speed moves the rule clock at most to the speed's time + hold
        at = st.clock_ns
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
        alerts = st.advance(at, now_ns) if st.due(at, now_ns) else []
        amplitude = event.amplitude_m_s2
        if amplitude > st.max_acceleration_m_s2:
            counters["samples_absurd"] += 1
            alerts += st.fault.fault(sensor, "absurd-value", st.fault.absurd_acceleration(amplitude), at)
            st.interrupt(sensor)
            st.track(alerts)
            return None, alerts, None
        counters["samples_valid"] += 1
        stream = path.stale
        if stream.active or stream.last_ns is None:
            alerts += st.on_timeline(st.stale.seen(sensor, now_ns))
        else:
            stream.last_ns = now_ns
        if path.fault.active:
            alerts += st.fault.good(sensor, at)
        prediction = None
        # the speed as of the sample's own time (as-of join); fresh if within the hold
        speed_ns = st.speed_ns
        if t >= speed_ns:
            speed = st.speed_rpm        # None before the first valid speed
        else:
            speed, speed_ns = st.speed_as_of(t)
        if speed is not None and t - speed_ns <= st.speed_timeout_ns:
            proximity = st.proximity
            multiplier = st.multiplier if proximity.in_passage else 1.0
            if kind == "1x-peak":
                predicted = path.predict(speed)
                if predicted is not None and predicted > 0.0:
                    ratio = amplitude / predicted
                    counters["predictions"] += 1
                    # Prediction(event.asset, sensor, ...) as a bare instance and its fields:
                    # 0.2 us instead of 0.32 us for type.__call__ + __init__ (bench_comparator.py)
                    prediction = _new(Prediction)
                    prediction.asset, prediction.sensor, prediction.timestamp_ns = event.asset, sensor, event.timestamp_ns
                    prediction.speed_rpm, prediction.predicted_amplitude_m_s2 = speed, predicted
                    prediction.measured_amplitude_m_s2, prediction.ratio = amplitude, ratio
                    prediction.map_hash = st.map_hash
                    excess = st.excess
                    if speed >= excess.min_speed_rpm and predicted >= excess.min_predicted_m_s2:  # excess.applies
                        cond = path.excess
                        if not cond.active and not ratio > excess.threshold * multiplier:
                            cond.since_ns = None    # all that on_ratio does for a ratio below the threshold
                        else:
                            alerts += excess.on_ratio(sensor, ratio, speed, predicted, amplitude, at, multiplier)
                    else:
                        excess.not_applicable(sensor)
                if proximity.visiting:
                    proximity.on_amplitude(sensor, amplitude, speed)
            severity = st.severity
            if speed >= severity.min_speed_rpm and speed > 0.0:
                # velocity_mm_s_rms(amplitude, kind, speed * RAD_S_PER_RPM), inlined (same operations)
                velocity = 1e3 * amplitude / (speed * RAD_S_PER_RPM)
                if kind == "1x-peak":
                    velocity = velocity * _INV_SQRT2
                ch = path.severity.get(kind)
                if (ch is not None and not ch.level and not ch.armed and at < severity.next_due_ns
                        and velocity <= severity.lowest_limit_mm_s * multiplier):
                    ch.velocity, ch.speed_rpm = velocity, speed   # all that on_velocity does here
                else:
                    alerts += severity.on_velocity(sensor, kind, velocity, speed, at, multiplier)
                    if ch is None:
                        ch = severity.channel(sensor, kind)
                        if ch is not None:
                            path.severity[kind] = ch
        if alerts:
            st.track(alerts)
        return prediction, alerts, None

    def _rejected(self, event: Rejected, now_ns: int):
        where = parse_key(event.key, self._prefix) if isinstance(event.key, str) else None
        st = None if where is None else self._assets.get(where[0])
        if st is None:
            return self._unknown(event.reason)
        if event.reason == OUTLIER_REASON:
            # a sample this comparator's stream clock rejected (read back from a log): judge it again,
            # so that the clock sees the same samples as live (a run of outliers can be a clock step)
            sample = parse_sample(event.key, event.payload, event.receive_ns, None, self._prefix,
                                  max_future_ns=self._max_future_ns)
            if type(sample) is not Rejected:
                _prediction, alerts, _rejection = self.apply(sample, now_ns)
                return None, alerts, None
        alerts = st.advance(None, now_ns) if now_ns >= st.stale.next_due_ns else []
        st.counters["samples_received"] += 1
        st.counters["rejected"][event.reason] += 1
        if event.reason in FAULT_REASONS:
            alerts += st.fault.fault(where[1], event.reason, event.detail, st.rule_time(now_ns))
            st.interrupt(where[1])
        if alerts:
            st.track(alerts)
        return None, alerts, None

    # -- time-based rules and health --------------------------------------------------------------
    def tick(self, now_ns: int) -> list[Alert]:
        """Fire every stale-data timer whose deadline is <= now_ns [ns, the monitor's clock].

        The timeline's timers (delays, dwell) fire on samples only (module docstring)."""
        alerts = []
        for st in self._assets.values():
            fired = st.advance(None, now_ns)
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
