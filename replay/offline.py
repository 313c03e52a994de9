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

What the comparator runs with comes from the log itself (:func:`settings_for_log`): the
configuration of its ``config`` metadata, and the response maps of its ``PREFIX/ASSET/map``
records, whose ``.npz`` bytes are attachments, applied at the record's place in the message order
as the live monitor applied them (a replacement included: the ``cleared`` transitions it caused
follow its record, ``clears_alerts`` of them, and are not mistaken for timer ticks).
``--config``/``--set`` and ``--rotor``/``--map`` override them; a log written before issue 9
(no attachments) needs ``--rotor`` or ``--map``.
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
from monitor.fleet import ALERT_FLEET_FIELDS
from monitor.mcap_log import (MAP_ATTACHMENT_PREFIX, METADATA_CONFIG, TOPIC_ACCEL, TOPIC_ALERT, TOPIC_MAP,
                              TOPIC_REJECTED, TOPIC_SPEED, LogMessage, McapLog, json_safe, message_to_event)
from monitor.mcap_read import LogMessages

log = logging.getLogger(__name__)

_SAMPLE_TOPICS = (TOPIC_SPEED, TOPIC_ACCEL, TOPIC_REJECTED)


class OfflineError(ValueError):
    """Offline replay cannot start: no map for the log's assets, or nothing readable."""


@dataclass(frozen=True, slots=True)
class Tick:
    """A point in (log) time at which the live monitor ran ``Comparator.tick``."""

    now_ns: int


@dataclass(frozen=True, slots=True)
class MapChange:
    """A point in the log where the live monitor started using another response map for ``asset``;
    the next ``clears_alerts`` alert records are the ``cleared`` transitions that change caused."""

    asset: str
    response_map: object
    source: str
    log_ns: int
    clears_alerts: int = 0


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


def items_from_log(messages, decode_errors: list | None = None,
                   maps_by_hash: dict | None = None) -> Iterator[SpeedSample | AccelSample | Rejected | Tick | MapChange]:
    """The comparator inputs of a log in file order: events, and ticks where the live monitor's
    timer fired alerts (alert records whose log time is not the receive time of the next event);
    with ``maps_by_hash`` (``{content_hash: ResponseMap}``) also a MapChange at each map record.

    ``messages``: a ``monitor.mcap_read.LogMessages``, an iterable of them (chunks of one log in
    file order) or of :class:`LogMessage` objects."""
    return _items_from_rows(_rows(messages), decode_errors, maps_by_hash)


def _rows(messages) -> Iterator[tuple]:
    """``(topic, log_time_ns, publish_time_ns, data)`` of every message, chunk after chunk."""
    if isinstance(messages, LogMessages):
        yield from messages.rows()
        return
    for m in messages:
        if isinstance(m, LogMessages):
            yield from m.rows()
        else:
            yield m.topic, m.log_time_ns, m.publish_time_ns, m.data


def _items_from_rows(rows: Iterable[tuple], decode_errors: list | None = None,
                     maps_by_hash: dict | None = None) -> Iterator:
    pending: list[int] = []     # log times of alerts that may be the live monitor's timer ticks
    skip_alerts = 0             # alert records that a map change caused (see MapChange)
    for topic, log_ns, publish_ns, d in rows:
        if topic == TOPIC_MAP:
            change = _map_change(d, log_ns, maps_by_hash)
            if change is not None:
                for t in pending:
                    yield Tick(t)
                pending = []
                skip_alerts = change.clears_alerts
                yield change
            continue
        if topic in _SAMPLE_TOPICS:
            try:
                # the two hot cases built positionally (as monitor.mcap_log.message_to_event does by name)
                if topic == TOPIC_ACCEL:
                    event = AccelSample(d["asset"], d["sensor"], d["timestamp_ns"], d["amplitude_m_s2"], d["kind"],
                                        d["receive_ns"], d.get("phase_deg"))
                elif topic == TOPIC_SPEED:
                    event = SpeedSample(d["asset"], d["timestamp_ns"], d["speed_rpm"], d["receive_ns"])
                else:
                    event = message_to_event(LogMessage(topic, log_ns, publish_ns, d))
            except (KeyError, TypeError, ValueError) as exc:
                if decode_errors is not None:
                    decode_errors.append(f"{topic} @ {log_ns}: {exc!r}")
                continue
            if pending:
                for t in pending:
                    if t != event.receive_ns:
                        yield Tick(t)
                pending = []
            yield event
        elif topic == TOPIC_ALERT:
            if skip_alerts:
                skip_alerts -= 1
            elif not pending or pending[-1] != log_ns:
                pending.append(log_ns)
    for t in pending:
        yield Tick(t)


def _map_change(d, log_ns: int, maps_by_hash: dict | None) -> MapChange | None:
    """The MapChange of a map record, or None when maps are not taken from the log."""
    if maps_by_hash is None:
        return None
    try:
        return MapChange(d["asset"], maps_by_hash[d["content_hash"]], str(d.get("source", "")), log_ns,
                         int(d.get("clears_alerts") or 0))
    except (KeyError, TypeError, ValueError) as exc:
        # settings_for_log checked every map record against the attachments before the replay began
        raise OfflineError(f"map record at log time {log_ns}: {exc!r}") from None


def _apply_map_change(change: MapChange, comparator, out: McapLog | None) -> list[Alert]:
    cleared = comparator.set_map(change.asset, change.response_map)
    if out is not None:
        out.write_map(change.asset, change.response_map, change.source, change.log_ns, len(cleared))
        for a in cleared:
            out.write_alert(a, change.log_ns)
    return cleared


#: Most events offline replay hands the comparator in one batch (``Comparator.evaluate_batch``);
#: a tick or a map record ends a batch too. Any size gives the same result; this one keeps the
#: batch's columns small (a few MB) and amortises the per-batch numpy calls.
BATCH_EVENTS = 4096


def replay_items(items: Iterable, comparator, out: McapLog | None = None,
                 batch_events: int = BATCH_EVENTS) -> OfflineResult:
    """Run ``comparator`` over events, ticks and map changes: the events between two ticks or map
    changes in batches of at most ``batch_events`` (``Comparator.evaluate_batch``, as the live
    worker evaluates what its queue holds). Write samples, predictions and alerts to ``out`` in
    the live service's order (alerts first, then the sample, then its prediction)."""
    result = OfflineResult()
    batch: list = []
    started = time.perf_counter()
    for item in items:
        cls = type(item)
        if cls is SpeedSample or cls is AccelSample or cls is Rejected:
            batch.append(item)
            if len(batch) >= batch_events:
                _replay_batch(batch, comparator, out, result)
                batch = []
            continue
        if batch:
            _replay_batch(batch, comparator, out, result)
            batch = []
        if cls is MapChange:
            result.alerts += _apply_map_change(item, comparator, out)
        elif cls is Tick:
            fired = comparator.tick(item.now_ns)
            result.ticks += 1
            result.alerts += fired
            if out is not None:
                for a in fired:
                    out.write_alert(a, item.now_ns)
        else:
            raise TypeError(f"offline replay: cannot replay a {cls.__name__}")
    if batch:
        _replay_batch(batch, comparator, out, result)
    result.elapsed_s = time.perf_counter() - started
    return result


def _replay_batch(batch: list, comparator, out: McapLog | None, result: OfflineResult) -> None:
    """One batch through the comparator; its outputs written to ``out`` event by event."""
    res = comparator.evaluate_batch(batch)
    result.alerts += [a for _i, a in res.alerts]
    records = sum(1 for e in batch if type(e) is Rejected)
    result.rejected += records + len(res.rejections)
    result.samples += len(batch) - records - len(res.rejections)
    result.predictions += res.n_predictions
    if out is None:
        return
    for i, alerts, estimate, rejection, prediction in res.by_event(len(batch)):
        event = batch[i]
        now = event.receive_ns
        if type(event) is Rejected:     # a record of the log: recorded before its alerts, as live
            out.write_rejected(event)
        for alert in alerts:
            out.write_alert(alert, now)
        if estimate is not None:
            out.write_unbalance(estimate.to_dict(), now)
        if type(event) is Rejected:
            continue
        if rejection is not None:       # a timestamp its stream's clock rejected: recorded as live
            out.write_rejected(rejection)
            continue
        out.write_sample(event)
        if prediction is not None:
            out.write_prediction(prediction, now)


def replay_log(messages, comparator, out: McapLog | None = None,
               progress=None, maps_by_hash: dict | None = None) -> OfflineResult:
    """Offline replay of the messages of one log (see the module docstring):
    ``replay_items(items_from_log(messages))``.

    ``messages``: as ``monitor.mcap_read.recover_log`` reads them (a ``LogMessages``), an iterable
    of such chunks in file order, or of LogMessage objects. ``progress``: an object with
    ``update(messages_done)`` and ``close()`` (``model.clikit.progress_bar``), or None.
    ``maps_by_hash``: switch maps at the log's map records (:func:`settings_for_log`); None: the
    comparator keeps the maps it was made with."""
    try:
        rows = _rows(messages)
        return replay_items(_items_from_rows(rows if progress is None else _counted(rows, progress),
                                             maps_by_hash=maps_by_hash), comparator, out)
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


# -- comparing alert streams -------------------------------------------------------------------
def alert_record(alert: Alert | dict) -> dict:
    """An alert as it is logged and published (strict-JSON dict), for comparisons."""
    d = alert.to_dict() if isinstance(alert, Alert) else dict(alert)
    for name in ALERT_FLEET_FIELDS:    # who computed it and whether it was published: not the transition
        d.pop(name, None)
    return json.loads(json.dumps(json_safe(d)))


def canonical_alerts(alerts: Iterable[Alert | dict]) -> list[str]:
    """Alerts as canonical JSON strings, sorted by time then content: two runs that raised the same
    transitions compare equal even if alerts of different streams were emitted in another order."""
    recs = [alert_record(a) for a in alerts]
    return [json.dumps(r, sort_keys=True) for r in sorted(recs, key=lambda r: (r["timestamp_ns"], json.dumps(r, sort_keys=True)))]


def logged_alerts(messages: Iterable[LogMessage]) -> list[dict]:
    """The alert records of a log."""
    return [m.data for m in messages if m.topic == TOPIC_ALERT]


# -- maps and configuration ------------------------------------------------------------------------
@dataclass
class ReplaySettings:
    """What an offline replay of one log runs with, and where each part came from."""

    config: object               # MonitorConfig
    maps: dict                   # {asset: ResponseMap} the comparator starts with
    maps_by_hash: dict | None    # {content_hash: ResponseMap} applied at the log's map records; None: fixed maps
    config_source: str
    maps_source: str


def attached_maps(recovered) -> dict:
    """``{content_hash: ResponseMap}`` of the map attachments of a recovered log."""
    from model.errors import ResponseMapError
    from model.response_map import ResponseMap

    out = {}
    for name, data in recovered.attachments.items():
        if name.startswith(MAP_ATTACHMENT_PREFIX) and name.endswith(".npz"):
            try:
                rmap = ResponseMap.from_bytes(data, source=f"{recovered.path}: attachment {name}")
            except ResponseMapError as exc:
                raise OfflineError(str(exc)) from None
            out[rmap.content_hash] = rmap
    return out


def config_from_log(recovered):
    """The MonitorConfig the log's ``config`` metadata records, or None if it has none."""
    from pydantic import ValidationError

    from monitor.config import MonitorConfig

    md = recovered.metadata.get(METADATA_CONFIG)
    if md is None:
        return None
    try:
        return MonitorConfig.model_validate_json(md.get("data", ""))
    except ValidationError as exc:
        first = exc.errors(include_url=False)[0]
        where = ".".join(str(p) for p in first["loc"]) or "(top level)"
        raise OfflineError(f"{recovered.path}: metadata {METADATA_CONFIG!r}: key {where!r}: {first['msg']}; "
                           "pass --config FILE") from None


def settings_for_log(recovered, *, config_path=None, sets=(), rotor_paths=(), map_paths=()) -> ReplaySettings:
    """The configuration and maps to replay ``recovered`` (a ``monitor.mcap_read.RecoveredLog``, or the
    ``StreamedLog`` of a log of any length: only its metadata, attachments and map records are read) with:
    the log's own unless ``config_path``/``rotor_paths``/``map_paths`` are given; ``sets``
    (``--set KEY=VALUE``) apply on top of the configuration either way."""
    from monitor.cli import apply_sets
    from monitor.config import default_config_path, load_config

    if config_path:
        config, config_source = load_config(config_path), f"--config {config_path}"
    else:
        config, config_source = config_from_log(recovered), "the log"
        if config is None:
            config, config_source = load_config(default_config_path()), "the shipped monitor.toml (none in the log)"
    if sets:
        config = apply_sets(config, sets)
        config_source += " with --set " + " ".join(sets)
    if rotor_paths or map_paths:
        return ReplaySettings(config, maps_for_log(rotor_paths, map_paths, recovered.metadata), None, config_source,
                              "--rotor/--map")
    by_hash = attached_maps(recovered)
    # the scan found them before any other message was decoded (monitor.mcap_read.stream_log)
    records = [m.data for m in recovered.map_records]
    if records:
        for d in records:
            if not isinstance(d, dict) or d.get("content_hash") not in by_hash:
                what = f"asset {d.get('asset')!r} uses map {d.get('content_hash')!r}" if isinstance(d, dict) else "a map record"
                raise OfflineError(f"{recovered.path}: {what}, which the log holds no attachment of; "
                                   "pass --rotor ROTOR or --map MAP")
        return ReplaySettings(config, {}, by_hash, config_source, "the log's map records and attachments")
    if by_hash:
        return ReplaySettings(config, {m.asset: m for m in by_hash.values()}, None, config_source,
                              "the log's map attachments")
    return ReplaySettings(config, maps_for_log((), (), recovered.metadata, log_name=str(recovered.path)), None,
                          config_source, "the rotor file the log's metadata names")


def maps_for_log(rotor_paths=(), map_paths=(), metadata: dict | None = None, log_name: str = "the log") -> dict:
    """``{asset: ResponseMap}`` for an offline replay: from ``--rotor``/``--map``, else from the rotor
    file that the log's ``map/ASSET`` metadata names (when that file exists here; logs before
    issue 9 had no attachments)."""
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
        raise OfflineError(f"{log_name}: no response map: the log holds no map attachment (written before issue 9?) "
                           "and names no rotor file that exists here; pass --rotor ROTOR or --map MAP")
    for asset, rmap in maps.items():
        md = metadata.get(f"map/{asset}")
        if md and md.get("content_hash") not in (None, rmap.content_hash):
            log.warning("asset %s: the log was monitored with map %s, replaying with map %s: alerts may differ",
                        asset, md.get("content_hash"), rmap.content_hash)
    return maps
