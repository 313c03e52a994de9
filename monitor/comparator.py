"""The comparator: validated samples in, predictions and alert transitions out.

``Comparator.evaluate(event, now_ns)`` is the one pure-logic entry point that the live monitor and
the offline replay share (style.md: "one consumer loop calls a pure evaluate(...) that replay can
reuse"). All time comes from ``now_ns`` (receive time live, MCAP log time offline), never from the
clock. Before an event is applied, every timer of its asset whose deadline has passed fires at its
deadline (``monitor.rules.base``), and ``tick(now_ns)`` does the same for every asset; so the
alerts of an asset depend only on its events, not on how often ticks happen (only the interleaving
of different assets' alerts in the output stream may differ).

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
from math import trunc as _trunc
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from model.units import RAD_S_PER_RPM

from .events import AccelSample, Alert, Prediction, Rejected, SpeedSample
from .payloads import parse_key
from .rules import CriticalSpeedProximity, ExcessResponse, SensorFault, SeverityZone, StaleData
from .rules.base import s_to_ns, transition
from .rules.excess_response import balance_grade_scale
from .rules.sensor_fault import FAULT_REASONS
from .rules.severity_zone import _INV_SQRT2

log = logging.getLogger(__name__)

_new = object.__new__

#: Bound on the distinct reason counters kept for samples that name no monitored asset.
_MAX_UNATTRIBUTED_KEYS = 64


@dataclass(slots=True)
class Evaluation:
    """What one event produced: the prediction it was compared with (1X samples with a fresh speed
    inside the map's grid) and the alert transitions, in time order."""

    prediction: Prediction | None
    alerts: list[Alert] = field(default_factory=list)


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
        self.speed_rpm: float | None = None
        self.speed_ns = 0
        self.last_now_ns: int | None = None
        self.held: dict[tuple, Alert] = {}
        self.counters = counters if counters is not None else {
            "samples_received": 0, "samples_valid": 0, "samples_absurd": 0, "predictions": 0,
            "rejected": Counter(),
        }

    def due(self, now_ns: int) -> bool:
        """Has some rule's deadline (a lower bound, ``rules.base.earliest``) been reached?"""
        return (now_ns >= self.stale.next_due_ns or now_ns >= self.proximity.next_due_ns
                or now_ns >= self.excess.next_due_ns or now_ns >= self.severity.next_due_ns)

    def advance(self, now_ns: int) -> list[Alert]:
        self.last_now_ns = now_ns
        alerts = self.stale.advance(now_ns)
        alerts += self.proximity.advance(now_ns)
        alerts += self.excess.advance(now_ns)
        alerts += self.severity.advance(now_ns)
        if len(alerts) > 1:
            alerts.sort(key=lambda a: a.timestamp_ns)
        return alerts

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
    """One accelerometer's look-ups, resolved once: its map table and its stream state in the rules."""

    __slots__ = ("sensor", "predict", "stale", "fault", "excess", "severity")

    def __init__(self, st: _Asset, sensor: str):
        self.sensor = sensor
        self.predict = st.tables[sensor].__call__   # the bound method: 0.1 us less than table(...)
        self.stale = st.stale.stream(sensor)
        self.fault = st.fault.stream(sensor)
        self.excess = st.excess.condition(sensor)
        self.severity: dict[str, object] = {}       # kind -> SeverityZone channel, once it exists


class Comparator:
    """Stateful rule engine over any number of assets (one :class:`ResponseMap` each)."""

    def __init__(self, config, maps: Mapping):
        self.config = config
        self._prefix = config.prefix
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
        transitions of the alerts that were held, timestamped at the asset's last seen time;
        counters carry over."""
        old = self._assets.get(asset)
        if old is not None and old.map_hash == response_map.content_hash:
            return []
        new = _Asset(asset, response_map, self.config, counters=None if old is None else old.counters)
        self._assets[asset] = new
        log.info("comparator: asset %s uses map %s%s", asset, response_map.content_hash,
                 "" if old is None else f" (was {old.map_hash})")
        if old is None or not old.held:
            return []
        at_ns = old.last_now_ns or 0
        return [
            transition(at_ns, asset, a.rule, "cleared", a.severity,
                       f"map replaced ({old.map_hash} -> {new.map_hash}); rule restarted",
                       sensor=a.sensor, values=a.values)
            for a in old.held.values()
        ]

    # -- the hot path ---------------------------------------------------------------------------
    def evaluate(self, event, now_ns: int) -> Evaluation:
        """Apply one validated sample or rejection received at ``now_ns`` [ns]."""
        prediction, alerts = self.apply(event, now_ns)
        return Evaluation(prediction, alerts)

    def apply(self, event, now_ns: int) -> tuple[Prediction | None, list[Alert]]:
        """:meth:`evaluate` without the :class:`Evaluation` object: ``(prediction, alerts)``.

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

    def _unknown(self, reason: str) -> tuple[None, list[Alert]]:
        if reason in self._unattributed or len(self._unattributed) < _MAX_UNATTRIBUTED_KEYS:
            self._unattributed[reason] += 1
        return None, []

    # The two sample paths below are the per-sample cost of the live monitor and of offline replay
    # (bench/bench_replay.py): the rules' timers are walked only when a deadline is due, and the
    # rules' methods are called only when they have something to do (a stale or faulty stream, a
    # visit inside a critical-speed band); each skipped call is the no-op the method would do.
    def _speed(self, event: SpeedSample, now_ns: int) -> tuple[Prediction | None, list[Alert]]:
        st = self._assets.get(event.asset)
        if st is None:
            return self._unknown("no-map")
        # st.due(now_ns), inlined
        if (now_ns >= st.stale.next_due_ns or now_ns >= st.proximity.next_due_ns
                or now_ns >= st.excess.next_due_ns or now_ns >= st.severity.next_due_ns):
            alerts = st.advance(now_ns)
        else:
            st.last_now_ns = now_ns
            alerts = []
        counters = st.counters
        counters["samples_received"] += 1
        speed = event.speed_rpm
        if speed > st.max_speed_rpm:
            counters["samples_absurd"] += 1
            alerts += st.fault.fault(None, "absurd-value", st.fault.absurd_speed(speed), now_ns)
        else:
            counters["samples_valid"] += 1
            stream = st.speed_stale
            if stream.active or stream.last_ns is None:
                alerts += st.stale.seen(None, now_ns)
            else:
                stream.last_ns = now_ns
            if st.speed_fault.active:
                alerts += st.fault.good(None, now_ns)
            alerts += st.proximity.on_speed(speed, now_ns)
            st.speed_rpm = speed
            st.speed_ns = now_ns
        if alerts:
            st.track(alerts)
        return None, alerts

    def _accel(self, event: AccelSample, now_ns: int) -> tuple[Prediction | None, list[Alert]]:
        st = self._assets.get(event.asset)
        if st is None:
            return self._unknown("no-map")
        # st.due(now_ns), inlined
        if (now_ns >= st.stale.next_due_ns or now_ns >= st.proximity.next_due_ns
                or now_ns >= st.excess.next_due_ns or now_ns >= st.severity.next_due_ns):
            alerts = st.advance(now_ns)
        else:
            st.last_now_ns = now_ns
            alerts = []
        counters = st.counters
        counters["samples_received"] += 1
        sensor = event.sensor
        path = st.paths.get(sensor)
        if path is None:
            counters["rejected"]["unknown-sensor"] += 1
            if alerts:
                st.track(alerts)
            return None, alerts
        amplitude = event.amplitude_m_s2
        if amplitude > st.max_acceleration_m_s2:
            counters["samples_absurd"] += 1
            alerts += st.fault.fault(sensor, "absurd-value", st.fault.absurd_acceleration(amplitude), now_ns)
            st.interrupt(sensor)
            st.track(alerts)
            return None, alerts
        counters["samples_valid"] += 1
        stream = path.stale
        if stream.active or stream.last_ns is None:
            alerts += st.stale.seen(sensor, now_ns)
        else:
            stream.last_ns = now_ns
        if path.fault.active:
            alerts += st.fault.good(sensor, now_ns)
        prediction = None
        speed = st.speed_rpm
        if speed is not None and now_ns - st.speed_ns <= st.speed_timeout_ns:
            proximity = st.proximity
            multiplier = st.multiplier if proximity.in_passage else 1.0
            kind = event.kind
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
                            alerts += excess.on_ratio(sensor, ratio, speed, predicted, amplitude, now_ns, multiplier)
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
                if (ch is not None and not ch.level and not ch.armed and now_ns < severity.next_due_ns
                        and velocity <= severity.lowest_limit_mm_s * multiplier):
                    ch.velocity, ch.speed_rpm = velocity, speed   # all that on_velocity does here
                else:
                    alerts += severity.on_velocity(sensor, kind, velocity, speed, now_ns, multiplier)
                    if ch is None:
                        ch = severity.channel(sensor, kind)
                        if ch is not None:
                            path.severity[kind] = ch
        if alerts:
            st.track(alerts)
        return prediction, alerts

    def _rejected(self, event: Rejected, now_ns: int) -> tuple[Prediction | None, list[Alert]]:
        where = parse_key(event.key, self._prefix) if isinstance(event.key, str) else None
        st = None if where is None else self._assets.get(where[0])
        if st is None:
            return self._unknown(event.reason)
        alerts = st.advance(now_ns)
        st.counters["samples_received"] += 1
        st.counters["rejected"][event.reason] += 1
        if event.reason in FAULT_REASONS:
            alerts += st.fault.fault(where[1], event.reason, event.detail, now_ns)
            st.interrupt(where[1])
        if alerts:
            st.track(alerts)
        return None, alerts

    # -- time-based rules and health --------------------------------------------------------------
    def tick(self, now_ns: int) -> list[Alert]:
        """Fire every timer whose deadline is <= now_ns (stale data, dwell and delay timers)."""
        alerts = []
        for st in self._assets.values():
            fired = st.advance(now_ns)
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
        """Health of one asset for ``PREFIX/ASSET/status`` (JSON-serialisable; ages in s, None = never)."""
        st = self._assets.get(asset)
        if st is None:
            return {"timestamp_ns": now_ns, "asset": asset, "map_hash": None, "samples_received": 0,
                    "samples_valid": 0, "samples_rejected": 0, "samples_absurd": 0, "predictions": 0,
                    "rejected": {}, "speed_rpm": None, "last_sample_age_s": {}, "active_alerts": [],
                    "critical_speeds": []}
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
        }
