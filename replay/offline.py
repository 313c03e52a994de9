"""Offline replay: the live monitor's comparator over a log, without Zenoh.

The same :class:`monitor.comparator.Comparator` the live service runs is fed the same events in the
same order with the same ``now_ns``: each logged sample (and rejected sample) at its log time, which
is the receive time the live monitor used (``monitor.mcap_log``). The rules run on the samples'
measurement time and the stream clocks learn from receive times (``monitor.comparator``), so the
alerts are identical to the live ones. Live, ``tick`` also runs on a timer; a tick that fired alerts left them
in the log at the tick's time, so the replay ticks at the log time of every logged alert that no
sample explains (an alert caused by a sample is logged at that sample's receive time, just before
it). Known difference: a live monitor that waited more than the stale timeout for its first sample
raised ``stale-data ... since monitor start`` from a start time the log does not record.
"""

from __future__ import annotations

import json
import logging
import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from itertools import islice
from pathlib import Path

from monitor.events import AccelSample, Alert, Rejected, SpeedSample
from monitor.mcap_log import (TOPIC_ACCEL, TOPIC_ALERT, TOPIC_REJECTED, TOPIC_SPEED, LogMessage, McapLog,
                              json_safe, message_to_event)
from monitor.mcap_read import LogMessages

log = logging.getLogger(__name__)

_SAMPLE_TOPICS = (TOPIC_SPEED, TOPIC_ACCEL, TOPIC_REJECTED)


class OfflineError(ValueError):
    """Offline replay cannot start: no map for the log's assets, or nothing readable."""


@dataclass(frozen=True, slots=True)
class Tick:
    """A point in (log) time at which the live monitor ran ``Comparator.tick``."""

    now_ns: int


@dataclass
class OfflineResult:
    alerts: list[Alert] = field(default_factory=list)
    samples: int = 0
    rejected: int = 0
    predictions: int = 0
    ticks: int = 0
    elapsed_s: float = 0.0

    @property
    def events_per_s(self) -> float:
        n = self.samples + self.rejected
        return n / self.elapsed_s if self.elapsed_s > 0 else float("inf")


def items_from_log(messages: Iterable[LogMessage], decode_errors: list | None = None
                   ) -> Iterator[SpeedSample | AccelSample | Rejected | Tick]:
    """The comparator inputs of a log in file order: events, and ticks where the live monitor's
    timer fired alerts (alert records whose log time is not the receive time of the next event)."""
    pending: list[int] = []
    for m in messages:
        topic = m.topic
        if topic in _SAMPLE_TOPICS:
            try:
                d = m.data
                # the two hot cases built positionally (as monitor.mcap_log.message_to_event does by name)
                if topic == TOPIC_ACCEL:
                    event = AccelSample(d["asset"], d["sensor"], d["timestamp_ns"], d["amplitude_m_s2"], d["kind"],
                                        d["receive_ns"], d.get("phase_deg"))
                elif topic == TOPIC_SPEED:
                    event = SpeedSample(d["asset"], d["timestamp_ns"], d["speed_rpm"], d["receive_ns"])
                else:
                    event = message_to_event(m)
            except (KeyError, TypeError, ValueError) as exc:
                if decode_errors is not None:
                    decode_errors.append(f"{topic} @ {m.log_time_ns}: {exc!r}")
                continue
            if pending:
                for t in pending:
                    if t != event.receive_ns:
                        yield Tick(t)
                pending = []
            yield event
        elif topic == TOPIC_ALERT:
            if not pending or pending[-1] != m.log_time_ns:
                pending.append(m.log_time_ns)
    for t in pending:
        yield Tick(t)


def replay_items(items: Iterable, comparator, out: McapLog | None = None) -> OfflineResult:
    """Run ``comparator`` over events and ticks; write samples, predictions and alerts to ``out``
    in the live service's order (alerts first, then the sample, then its prediction)."""
    result = OfflineResult()
    alerts = result.alerts
    evaluate = comparator.evaluate
    started = time.perf_counter()
    for item in items:
        cls = type(item)
        if cls is SpeedSample or cls is AccelSample:
            now = item.receive_ns
            ev = evaluate(item, now)
            if ev.alerts:
                alerts += ev.alerts
            if ev.rejection is not None:    # a timestamp its stream's clock rejected: recorded as live
                result.rejected += 1
                if out is not None:
                    for a in ev.alerts:
                        out.write_alert(a, now)
                    out.write_rejected(ev.rejection)
                continue
            result.samples += 1
            if ev.prediction is not None:
                result.predictions += 1
            if out is not None:
                for a in ev.alerts:
                    out.write_alert(a, now)
                out.write_sample(item)
                if ev.prediction is not None:
                    out.write_prediction(ev.prediction, now)
        elif cls is Rejected:
            now = item.receive_ns
            if out is not None:
                out.write_rejected(item)
            ev = evaluate(item, now)
            result.rejected += 1
            alerts += ev.alerts
            if out is not None:
                for a in ev.alerts:
                    out.write_alert(a, now)
        elif cls is Tick:
            fired = comparator.tick(item.now_ns)
            result.ticks += 1
            alerts += fired
            if out is not None:
                for a in fired:
                    out.write_alert(a, item.now_ns)
        else:
            raise TypeError(f"offline replay: cannot replay a {cls.__name__}")
    result.elapsed_s = time.perf_counter() - started
    return result


def replay_log(messages: Iterable[LogMessage], comparator, out: McapLog | None = None,
               progress=None) -> OfflineResult:
    """Offline replay of the messages of one log (see the module docstring).

    ``messages`` as read by ``monitor.mcap_read.recover_log`` (a ``LogMessages``) are replayed from
    their columns by :func:`_replay_rows`; any other iterable of LogMessage goes through
    :func:`items_from_log` and :func:`replay_items`. Both give the same result. ``progress``: an
    object with ``update(messages_done)`` and ``close()`` (``model.clikit.progress_bar``), or None."""
    try:
        if isinstance(messages, LogMessages):
            rows = messages.rows()
            return _replay_rows(rows if progress is None else _counted(rows, progress), comparator, out)
        return replay_items(items_from_log(messages if progress is None else _counted(messages, progress)),
                            comparator, out)
    finally:
        if progress is not None:
            progress.close()


#: Messages between two progress updates: the count costs a generator step per message only when a
#: bar is shown, and the bar itself is told once per chunk.
PROGRESS_CHUNK = 4096


def _counted(items: Iterable, progress) -> Iterator:
    it = iter(items)
    done = 0
    while True:
        n = 0
        for n, item in enumerate(islice(it, PROGRESS_CHUNK), 1):
            yield item
        done += n
        progress.update(done)
        if n < PROGRESS_CHUNK:
            return


def _replay_rows(rows: Iterable[tuple], comparator, out: McapLog | None) -> OfflineResult:
    """``replay_items(items_from_log(messages), comparator, out)`` in one loop over
    ``(topic, log_ns, publish_ns, data)`` rows, building each event straight from its decoded
    record: the generator, the LogMessage objects and the per-item type dispatch cost about as
    much as the comparator itself (bench/bench_replay.py)."""
    result = OfflineResult()
    alerts = result.alerts
    evaluate = comparator.evaluate
    apply = comparator.apply    # evaluate() without building its Evaluation
    new = object.__new__
    n_samples = n_predictions = 0
    pending: list[int] = []     # log times of alerts that may be the live monitor's timer ticks

    def tick(now_ns: int) -> None:
        fired = comparator.tick(now_ns)
        result.ticks += 1
        alerts.extend(fired)
        if out is not None:
            for a in fired:
                out.write_alert(a, now_ns)

    started = time.perf_counter()
    for topic, log_ns, publish_ns, d in rows:
        # the fields items_from_log passes to the constructors, stored on a bare instance:
        # type.__call__ + __init__ cost 0.45 us against 0.34 us here (AccelSample)
        if topic == TOPIC_ACCEL:
            try:
                event = new(AccelSample)
                event.asset, event.sensor, event.timestamp_ns = d["asset"], d["sensor"], d["timestamp_ns"]
                event.amplitude_m_s2, event.kind = d["amplitude_m_s2"], d["kind"]
                event.receive_ns = now = d["receive_ns"]
                event.phase_deg = d.get("phase_deg")
            except (KeyError, TypeError, ValueError):
                continue
        elif topic == TOPIC_SPEED:
            try:
                event = new(SpeedSample)
                event.asset, event.timestamp_ns = d["asset"], d["timestamp_ns"]
                event.speed_rpm = d["speed_rpm"]
                event.receive_ns = now = d["receive_ns"]
            except (KeyError, TypeError, ValueError):
                continue
        elif topic == TOPIC_ALERT:
            if not pending or pending[-1] != log_ns:
                pending.append(log_ns)
            continue
        elif topic == TOPIC_REJECTED:
            try:
                event = message_to_event(LogMessage(topic, log_ns, publish_ns, d))
            except (KeyError, TypeError, ValueError):
                continue
            now = event.receive_ns
            if pending:
                for t in pending:
                    if t != now:
                        tick(t)
                pending = []
            if out is not None:
                out.write_rejected(event)
            ev = evaluate(event, now)
            result.rejected += 1
            alerts += ev.alerts
            if out is not None:
                for a in ev.alerts:
                    out.write_alert(a, now)
            continue
        else:
            continue
        # a speed or accelerometer sample
        if pending:
            for t in pending:
                if t != now:
                    tick(t)
            pending = []
        prediction, fired, rejection = apply(event, now)
        if fired:
            alerts += fired
        if rejection is not None:   # a timestamp its stream's clock rejected: recorded as live
            result.rejected += 1
            if out is not None:
                for a in fired:
                    out.write_alert(a, now)
                out.write_rejected(rejection)
            continue
        n_samples += 1
        if prediction is not None:
            n_predictions += 1
        if out is not None:
            for a in fired:
                out.write_alert(a, now)
            out.write_sample(event)
            if prediction is not None:
                out.write_prediction(prediction, now)
    for t in pending:
        tick(t)
    result.samples, result.predictions = n_samples, n_predictions
    result.elapsed_s = time.perf_counter() - started
    return result


# -- comparing alert streams -------------------------------------------------------------------
def alert_record(alert: Alert | dict) -> dict:
    """An alert as it is logged and published (strict-JSON dict), for comparisons."""
    d = alert.to_dict() if isinstance(alert, Alert) else dict(alert)
    return json.loads(json.dumps(json_safe(d)))


def canonical_alerts(alerts: Iterable[Alert | dict]) -> list[str]:
    """Alerts as canonical JSON strings, sorted by time then content: two runs that raised the same
    transitions compare equal even if alerts of different streams were emitted in another order."""
    recs = [alert_record(a) for a in alerts]
    return [json.dumps(r, sort_keys=True) for r in sorted(recs, key=lambda r: (r["timestamp_ns"], json.dumps(r, sort_keys=True)))]


def logged_alerts(messages: Iterable[LogMessage]) -> list[dict]:
    """The alert records of a log."""
    return [m.data for m in messages if m.topic == TOPIC_ALERT]


# -- maps -----------------------------------------------------------------------------------------
def maps_for_log(rotor_paths=(), map_paths=(), metadata: dict | None = None) -> dict:
    """``{asset: ResponseMap}`` for an offline replay: from ``--rotor``/``--map``, else from the rotor
    file that the log's ``map/ASSET`` metadata names (when that file exists here)."""
    from monitor.service import load_maps

    maps = {asset: rmap for asset, (rmap, _src) in load_maps(rotor_paths, map_paths).items()}
    metadata = metadata or {}
    if not maps:
        prefix = "computed from rotor file "
        for name, md in metadata.items():
            source = md.get("source", "")
            if name.startswith("map/") and source.startswith(prefix) and Path(source[len(prefix):]).is_file():
                path = source[len(prefix):]
                log.info("using rotor file %s named by the log's metadata", path)
                maps.update({a: m for a, (m, _s) in load_maps([path], []).items()})
    if not maps:
        raise OfflineError("no response map: give --rotor ROTOR or --map MAP (the log does not name a rotor "
                           "file that exists here)")
    for asset, rmap in maps.items():
        md = metadata.get(f"map/{asset}")
        if md and md.get("content_hash") not in (None, rmap.content_hash):
            log.warning("asset %s: the log was monitored with map %s, replaying with map %s: alerts may differ",
                        asset, md.get("content_hash"), rmap.content_hash)
    return maps
