"""The monitor's run loop: Zenoh in, validation, comparator, MCAP + Rerun logging, alerts out.

Threads (``shared/design/ecosystem-notes.md``, "Zenoh"; ``style.md``):
- Zenoh enqueues samples into a FIFO channel of its own (Rust, no GIL); one ingest pump thread
  moves them in bursts as ``(key, payload, receive_ns)`` into one bounded queue and counts what
  overflows (:class:`Ingest`); it never blocks on the worker and makes no other Zenoh call.
- One worker thread owns the decisions: ``SampleValidator`` -> ``Comparator.evaluate_batch`` of what
  the queue holds -> ``put`` of alert transitions on ``PREFIX/ASSET/alert``; it also runs ``Comparator.tick`` (stale data)
  and publishes ``PREFIX/ASSET/status`` every ``status_period_s``.
- One recorder thread writes what the worker hands it, in order, to MCAP and Rerun
  (:class:`Recorder`), so that logging batches never delay an alert.
- Without maps given, a fetcher thread gets them from the model process's queryable
  ``PREFIX/ASSET/model/map`` and re-fetches when ``PREFIX/ASSET/model/info`` announces another hash;
  while no asset has a map it says so as a WARNING (after :data:`MAP_WAIT_WARN_S`, then every
  :data:`MAP_WAIT_REPEAT_S`).
- Every ``status_period_s`` the worker also publishes the monitor's own status on
  ``PREFIX/_monitor/status`` (:data:`MONITOR_STATUS_ASSET`): ``state`` "waiting for a map" or
  "monitoring", the assets and their map hashes, and whether the ``--connect`` endpoints are
  reached (``zenoh``); so a monitor without a map, or cut off from its router, is visible.

Files: every name carries the process's run id (pid and a random suffix, :func:`new_run_id`) and is
created exclusively, so two monitors on one ``--log-dir`` never share a file.

Stopping (SIGINT/SIGTERM in the CLI, an event in tests): subscribers are undeclared first, the queue
is drained, a last status is written, the MCAP and Rerun files are finished, the session is closed.
"""

from __future__ import annotations

import gc
import json
import logging
import os
import queue
import threading
import time
from collections import Counter, deque
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

import zenoh

from .config import MonitorConfig
from .events import Alert, Rejected, SpeedSample
from .fleet import OWNER, DuplicateMonitorId, Fleet, default_monitor_id
from .mcap_log import McapLog, json_safe, library_name, new_run_id, software_version
from .payloads import AssetInfo, SampleValidator
from .shard import AssetSelection, asset_key, asset_of_key
from .zenoh_session import (LinkWatch, SessionSettings, alert_publisher_options, configured_endpoints,
                            open_session, status_publisher_options)

log = logging.getLogger(__name__)

#: How often ``Comparator.tick`` runs (stale-data detection) [s].
TICK_PERIOD_S = 0.2
#: Worker poll period when idle [s]: bounds how late a tick, status or log flush can be.
IDLE_POLL_S = 0.05
#: Samples the zenoh channel holds before zenoh's receive waits for the ingest pump [samples].
ZENOH_CHANNEL_CAPACITY = 8192
#: Sleep of the ingest pump when the channel is empty [s]: adds at most this to the latency.
PUMP_IDLE_S = 0.0005
#: Most queued samples the worker takes in one go before it looks at the clocks again.
BATCH_MAX = 1024
#: Assets whose status the worker publishes per round of its loop (the rest in the next rounds).
STATUS_PER_ROUND = 4
#: A rejection cause is logged once, then at most once per this period with a count [s].
REJECT_LOG_PERIOD_S = 10.0
#: How often the worker applies ownership changes (claims, yields, takeovers) [s]: bounds the
#: takeover time together with ``fleet.claim_settle_s``.
FLEET_POLL_S = 0.05
#: Retry period of the map fetcher while an asset has no map [s].
MAP_RETRY_S = 1.0
MAP_GET_TIMEOUT_S = 2.0
#: Without any map this long, the fetcher warns (a model process starting with the monitor needs
#: a few seconds to compute its map, so the demo's normal start stays quiet) [s] ...
MAP_WAIT_WARN_S = 5.0
#: ... and then again at most this often [s].
MAP_WAIT_REPEAT_S = 60.0
#: The asset segment of the monitor's own status key ``PREFIX/_monitor/status`` (not an asset name:
#: rotor files name assets without a leading underscore by convention).
MONITOR_STATUS_ASSET = "_monitor"
_NAN = float("nan")


@dataclass
class MonitorStats:
    """Counters of one run; also the monitor-wide part of every status message."""

    received: int = 0                 # taken off the queue by the worker
    accepted: int = 0
    rejected: Counter = field(default_factory=Counter)          # by reason
    queue_overflow: int = 0           # dropped by the callback because the queue was full
    other_shard: int = 0              # samples of assets outside --assets, dropped by the pump
    log_overflow: int = 0             # log records dropped because the recorder fell too far behind
    alerts: int = 0                   # transitions computed (published or, as a standby, held)
    alerts_published: int = 0
    predictions: int = 0
    map_hashes: dict = field(default_factory=dict)              # asset -> (hash, source)
    mcap_paths: list = field(default_factory=list)
    rrd_path: str | None = None

    def as_dict(self) -> dict:
        return {"received": self.received, "accepted": self.accepted, "rejected": dict(self.rejected),
                "queue_overflow": self.queue_overflow, "other_shard": self.other_shard,
                "log_overflow": self.log_overflow,
                "alerts": self.alerts, "alerts_published": self.alerts_published, "predictions": self.predictions}


class Ingest:
    """The Zenoh side: samples wait in a zenoh FIFO channel, a pump thread moves them in bursts into
    a bounded queue for the worker and counts what overflows.

    Why not a Python callback: zenoh-python takes the GIL once per sample to call it, and while the
    worker or the recorder runs Python each take waits for a forced GIL switch, so the callback
    thread fell behind in bursts and samples waited *inside zenoh* before the monitor saw them
    (measured at 20 000/s: 40-80 ms from publish to callback, under 1 ms from callback to alert).
    The channel handler is Rust (no GIL: the "callback" is zenoh's own enqueue); the pump drains
    every sample that is there under one GIL hold and sleeps ``PUMP_IDLE_S`` when there is none.
    Its subscribers are the monitor's assets' key expressions (``monitor.shard``: ``PREFIX/*/**``
    without ``--assets``, else one per pattern or per asset, never overlapping), each a FIFO channel
    of its own: an asset's keys are in one channel, so its samples keep the session's order (the
    order across assets is not one the rules use). The pump keeps the sample keys (``.../speed``,
    ``.../accel/...``); the other keys (``alert``, ``status``, ``model/...``) are other parties' outputs.
    Subscribers join while it runs (:meth:`subscribe`: an asset's own key once its map arrives).
    The queue is a ``deque`` (append/popleft are atomic) bounded by a length check, with an event
    that wakes the worker only when it is idle: ``queue.Queue`` takes a lock and notifies a
    condition on every put and get, which cost ~5 us of GIL per sample on this path (measured).
    A full zenoh channel blocks zenoh's receive (back-pressure to BLOCK publishers), a full queue
    drops and counts (``overflow``).
    """

    def __init__(self, maxsize: int, channel_capacity: int = ZENOH_CHANNEL_CAPACITY, *,
                 selection: AssetSelection | None = None, prefix: str = ""):
        self.maxsize = int(maxsize)
        self.channel_capacity = int(channel_capacity)
        self.items: deque = deque()
        self.wake = threading.Event()
        self.waiting = False
        self._overflow = 0
        self.other_shard = 0     # samples of assets outside --assets (another monitor's), dropped
        self.selection = selection if selection is not None and not selection.everything else None
        self.prefix = prefix
        self.subscribers: tuple = ()     # replaced, never changed in place: the pump reads it per sweep
        self.error: BaseException | None = None

    def subscribe(self, session, key_expr: str) -> None:
        """A subscriber of ``key_expr`` into a FIFO channel of its own, pumped from now on (remote
        origin only: this monitor's own alerts and statuses are not input)."""
        sub = session.declare_subscriber(key_expr, zenoh.handlers.FifoChannel(self.channel_capacity),
                                         allowed_origin=zenoh.Locality.REMOTE)
        self.subscribers = (*self.subscribers, sub)

    def undeclare(self) -> None:
        """After the pump stopped: nothing new arrives while the queue drains."""
        subs, self.subscribers = self.subscribers, ()
        for sub in subs:
            sub.undeclare()

    def pump(self, stop: threading.Event) -> None:
        """Thread body: move the subscribers' samples into the queue until ``stop`` is set and every
        channel is empty. Polls: a ``recv()`` blocked in another thread makes ``undeclare`` fail
        ("Already borrowed"), so the pump sleeps ``PUMP_IDLE_S`` after a sweep that found nothing
        (an empty ``try_recv`` costs ~0.6 us: a sweep of 50 channels ~30 us, measured)."""
        items, maxsize = self.items, self.maxsize
        append, time_ns, sleep = items.append, time.time_ns, time.sleep
        selects = self.selection.selects if self.selection is not None else None
        prefix = self.prefix
        try:
            while True:
                got = False
                for subscriber in self.subscribers:      # re-read each sweep: subscribe() replaces it
                    try_recv = subscriber.try_recv
                    sample = try_recv()
                    while sample is not None:    # the channel's whole burst under one GIL hold
                        got = True
                        key = str(sample.key_expr)
                        if key.endswith("/speed") or "/accel/" in key:
                            asset = asset_of_key(key, prefix) if selects is not None else None
                            # (a key without an asset is no shard's: the validator says bad-key)
                            if asset is not None and not selects(asset):
                                self.other_shard += 1
                            elif len(items) >= maxsize:
                                self._overflow += 1
                            else:
                                append((key, sample.payload.to_bytes(), time_ns()))
                                if self.waiting:
                                    self.wake.set()
                        sample = try_recv()
                if not got:
                    if stop.is_set():
                        return
                    sleep(PUMP_IDLE_S)
        except BaseException as exc:     # noqa: BLE001 - reported by run()
            log.exception("monitor ingest failed")
            self.error = exc

    def wait(self, timeout_s: float) -> None:
        """Worker side: sleep until an item arrives or ``timeout_s`` passes."""
        self.waiting = True
        if not self.items:      # re-check after announcing: an append may have raced the flag
            self.wake.wait(timeout_s)
        self.waiting = False
        self.wake.clear()

    @property
    def overflow(self) -> int:
        return self._overflow

    def qsize(self) -> int:
        return len(self.items)


class Recorder:
    """The logging thread: MCAP and Rerun writes, kept off the alert path.

    The worker hands it records in processing order (``put_sample`` for accepted samples, ``put``
    for the rest); it writes them in that order.
    Its CPU is the same, but a Rerun batch (~0.14 ms per entity) or an MCAP chunk compression no
    longer stalls the worker, so alerts do not wait behind logging (GIL switches every 1 ms).
    Bounded: past ``max_items`` waiting records new ones are dropped and counted (``overflow``).
    """

    def __init__(self, mcap: McapLog | None, rerun, max_items: int = 2_000_000):
        self.mcap, self.rerun = mcap, rerun
        self.items: deque = deque()
        self.max_items = max_items
        self.overflow = 0
        self.done = threading.Event()     # set by the worker after its last put
        self.error: BaseException | None = None

    def put(self, item: tuple) -> None:
        """A tagged record ``(kind, ...)``: ``rejected``, ``alert``, ``status`` or ``map``."""
        if len(self.items) >= self.max_items:
            self.overflow += 1
        else:
            self.items.append(item)

    def put_sample(self, event, key: str, prediction) -> None:
        """An accepted sample and its prediction (or None): the hot record, an untagged 3-tuple."""
        if len(self.items) >= self.max_items:
            self.overflow += 1
        else:
            self.items.append((event, key, prediction))

    def run(self) -> None:
        try:
            items = self.items
            popleft = items.popleft
            write, write_sample = self._write, self._sample_writer()
            while True:
                for _ in range(min(len(items), 4096)):
                    item = popleft()
                    if type(item[0]) is str:
                        write(item)
                    else:
                        write_sample(*item)
                if self.mcap is not None:
                    self.mcap.maybe_flush()
                if self.rerun is not None:
                    self.rerun.maybe_flush()
                if not items:
                    if self.done.is_set():
                        break
                    time.sleep(0.005)
        except BaseException as exc:   # noqa: BLE001 - reported by run(); files still finished
            log.exception("monitor recorder failed")
            self.error = exc

    def _sample_writer(self):
        """``write(event, key, prediction)`` for the configured outputs, look-ups bound once."""
        mcap, rerun = self.mcap, self.rerun
        write_speed = mcap.write_speed if mcap is not None else None
        write_accel = mcap.write_accel if mcap is not None else None
        write_prediction = mcap.write_prediction if mcap is not None else None
        log_speed = rerun.log_speed if rerun is not None else None
        log_accel = rerun.log_accel if rerun is not None else None

        def write(event, key, prediction):
            if type(event) is SpeedSample:
                if write_speed is not None:
                    write_speed(event, key)
                if log_speed is not None:
                    log_speed(event)
                return
            if write_accel is not None:
                write_accel(event, key)
                if prediction is not None:
                    write_prediction(prediction, event.receive_ns)
            if log_accel is not None:
                log_accel(event, _NAN if prediction is None else prediction.predicted_amplitude_m_s2)

        return write

    def _write(self, item: tuple) -> None:
        kind = item[0]
        mcap, rerun = self.mcap, self.rerun
        if kind == "rejected":
            if mcap is not None:
                mcap.write_rejected(item[1])
        elif kind == "alert":
            if mcap is not None:
                mcap.write_alert(item[1], item[2], item[3])
            if rerun is not None:
                rerun.log_alert(item[1])
        elif kind == "status":
            if mcap is not None:
                mcap.write_status(item[1], item[2])
        elif kind == "unbalance":
            if mcap is not None:
                mcap.write_unbalance(item[1], item[2])
            if rerun is not None:
                rerun.log_unbalance(item[1])
        elif kind == "map":
            _, asset, rmap, source, log_ns, clears_alerts = item
            if mcap is not None:
                mcap.write_map(asset, rmap, source, log_ns, clears_alerts)
            if rerun is not None:
                rerun.set_map(asset, rmap)


class _RateLimitedLog:
    """Log each cause once, then at most once per period with the count since (issue 4, "Bad input")."""

    def __init__(self, period_s: float):
        self.period_s = period_s
        self._last: dict[str, float] = {}
        self._suppressed: Counter = Counter()

    def __call__(self, cause: str, message: str) -> None:
        now = time.monotonic()
        last = self._last.get(cause)
        if last is not None and now - last < self.period_s:
            self._suppressed[cause] += 1
            return
        extra = f" ({self._suppressed.pop(cause)} more since last report)" if self._suppressed.get(cause) else ""
        self._last[cause] = now
        log.warning("rejected sample (%s): %s%s", cause, message, extra)


def load_maps(rotor_paths=(), map_paths=()) -> dict:
    """``{asset: (ResponseMap, source)}`` from rotor files (computed) and map files (loaded)."""
    from model.response_map import ResponseMap

    out = {}
    for path in map_paths:
        rmap = ResponseMap.load(path)
        out[rmap.asset] = (rmap, f"map file {path}")
    if rotor_paths:
        import model

        for path in rotor_paths:
            rmap = model.compute_response_map(model.load_rotor(path, two_plane=True))  # anisotropic: the two-plane map
            out[rmap.asset] = (rmap, f"computed from rotor file {path}")
    return out


def fetch_maps(session, prefix: str, asset: str = "*", timeout_s: float = MAP_GET_TIMEOUT_S) -> dict:
    """``{asset: ResponseMap}`` answered by model processes on ``PREFIX/ASSET/model/map``."""
    from model.response_map import ResponseMap

    out = {}
    for reply in session.get(f"{prefix}/{asset}/model/map", timeout=timeout_s):
        if reply.ok is None:
            log.warning("model map query: error reply %s", reply.err.payload.to_bytes()[:200])
            continue
        key = str(reply.ok.key_expr)
        try:
            rmap = ResponseMap.from_bytes(reply.ok.payload.to_bytes(), source=key)
        except ValueError as exc:
            log.error("model map query: %s", exc)
            continue
        out[rmap.asset] = rmap
    return out


class MonitorService:
    """One monitor: ``run(stop)`` blocks until ``stop`` is set, then finishes its files.

    ``maps``: ``{asset: (ResponseMap, source)}``; when empty the maps come from a model process.
    ``comparator_factory(config, maps)``: the :class:`monitor.comparator.Comparator` by default.
    """

    def __init__(self, config: MonitorConfig, *, maps: dict | None = None,
                 session_settings: SessionSettings | None = None, comparator_factory=None):
        self.config = config
        self.static_maps = dict(maps or {})
        self.session_settings = session_settings or SessionSettings(
            mode=config.zenoh.mode, connect=tuple(config.zenoh.connect), listen=tuple(config.zenoh.listen),
            role="listen")
        if comparator_factory is None:
            from .comparator import Comparator as comparator_factory
        self._comparator_factory = comparator_factory
        self.stats = MonitorStats()
        self.ready = threading.Event()      # set once subscribed
        self._control: queue.SimpleQueue = queue.SimpleQueue()
        self._reject_log = _RateLimitedLog(REJECT_LOG_PERIOD_S)
        self._maps: dict = {}
        self._alert_pubs: dict = {}
        self._unbalance_pubs: dict = {}
        self._status_pubs: dict = {}
        self._links: LinkWatch | None = None
        self._link_state: dict = {}
        self.run_id = new_run_id()
        self.selection = AssetSelection(config.assets)
        self.monitor_id = config.fleet.monitor_id or default_monitor_id()
        self._fleet: Fleet | None = None
        self._ingest: Ingest | None = None        # of the running session: _use_map subscribes to it
        self._published_of: dict[str, int] = {}     # asset -> alerts this monitor published

    # -- entry point --------------------------------------------------------------------------
    def run(self, stop: threading.Event) -> MonitorStats:
        cfg = self.config
        log_dir = Path(cfg.log_dir)
        log_dir.mkdir(parents=True, exist_ok=True)
        stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%SZ")
        ingest = Ingest(cfg.ingest.queue_size, selection=self.selection, prefix=cfg.prefix)
        mcap = rerun = None
        worker_error: list[BaseException] = []
        recorder_thread = None
        # a service waits for its router as long as it runs: processes of a plant start in any order
        with open_session(self.session_settings, stop=stop, connect_wait_s=None, check_links=False) as session:
            try:
                mode, connect, _ = configured_endpoints(self.session_settings)
                self._links = LinkWatch(session, connect, mode)
                self._link_state = self._links.settle()
                if cfg.mcap.enabled:
                    mcap = self._open_mcap(log_dir)
                    self.stats.mcap_paths = mcap.paths
                if cfg.rerun.enabled:
                    from .rerun_log import RerunLog

                    rrd = log_dir / f"monitor-{stamp}-{self.run_id}.rrd"
                    rerun = RerunLog.open(rrd, connect_url=cfg.rerun.connect_url, spawn=cfg.rerun.spawn_viewer)
                    self.stats.rrd_path = str(rrd)
                self._session = session
                fleet = cfg.fleet
                self._fleet = Fleet(session, cfg.prefix, self.monitor_id, standby=fleet.standby,
                                    claim_settle_s=fleet.claim_settle_s, unowned_takeover_s=fleet.unowned_takeover_s)
                self._fleet.start()
                log.info("monitor id %s%s", self.monitor_id, " (hot standby)" if fleet.standby else "")
                self._recorder = recorder = Recorder(mcap, rerun)
                recorder_thread = threading.Thread(target=recorder.run, name="monitor-recorder")
                recorder_thread.start()
                self._validator = SampleValidator.from_config(cfg, {})
                self._comparator = self._comparator_factory(cfg, {})
                # Only this monitor's assets (monitor.shard): the other shards' samples are not sent
                # here. An asset's keys in ONE FIFO channel: zenoh-python runs each callback subscriber
                # on its own thread, so two subscribers (speed, accel) reordered samples across keys
                # (measured: an asset's accel samples overtook its speed). Declared before the maps
                # are used (their samples wait in the channel for the pump), an asset's own key in
                # _use_map before its token: an asset's liveliness token (monitor.fleet) then
                # announces a monitor that receives all its samples, so a standby's rule state is the
                # owner's from the first sample either sees.
                self._ingest = ingest
                for key_expr in self.selection.subscription_keys(cfg.prefix):
                    ingest.subscribe(session, key_expr)
                for asset, (rmap, source) in self.static_maps.items():
                    self._use_map(asset, rmap, source)
                pump_stop = threading.Event()
                pump = threading.Thread(target=ingest.pump, args=(pump_stop,), name="monitor-ingest",
                                        daemon=True)
                pump.start()
                fetcher = None
                if not self.static_maps:
                    fetcher = threading.Thread(target=self._fetch_loop, args=(session, stop), daemon=True,
                                               name="map-fetcher")
                    fetcher.start()
                worker_stop = threading.Event()
                worker = threading.Thread(target=self._worker_guard, args=(ingest, worker_stop, worker_error),
                                          name="monitor-worker")
                worker.start()
                # the modules, maps and rules loaded so far live as long as the process: out of the
                # collector's sight, a full collection scans what came later only (measured: a full
                # collection of the ~100 000 start-up objects held the GIL 30-40 ms, every thread
                # waiting, a p99 alert latency by itself)
                gc.freeze()
                self.ready.set()
                log.info("monitoring %s/*/speed and %s/*/accel/* of %s (queue %d)", cfg.prefix, cfg.prefix,
                         self.selection.describe(), cfg.ingest.queue_size)
                while not stop.wait(0.2):
                    if not worker.is_alive():
                        break
                pump_stop.set()            # the pump empties the channel, then stops
                pump.join(timeout=10.0)
                ingest.undeclare()         # nothing new arrives while the queue drains
                if ingest.error is not None:
                    worker_error.append(ingest.error)
                worker_stop.set()
                worker.join(timeout=60.0)
                if fetcher is not None:
                    fetcher.join(timeout=MAP_GET_TIMEOUT_S + 1.0)
                self._publish_status(time.time_ns(), ingest)
                self._publish_monitor_status(time.time_ns(), ingest)
            finally:
                if recorder_thread is not None:
                    recorder.done.set()        # the worker has put its last record
                    recorder_thread.join(timeout=120.0)
                    self.stats.log_overflow = recorder.overflow
                    if recorder.error is not None:
                        worker_error.append(recorder.error)
                self.stats.queue_overflow = ingest.overflow
                self.stats.other_shard = ingest.other_shard
                for pub in (*self._alert_pubs.values(), *self._status_pubs.values(), *self._unbalance_pubs.values()):
                    pub.undeclare()
                if self._fleet is not None:
                    self._fleet.close()     # tokens go last: a standby takes over after our last alert
                if rerun is not None:
                    rerun.close()
                if mcap is not None:
                    mcap.finish()
        if worker_error:
            if isinstance(worker_error[0], DuplicateMonitorId):
                raise worker_error[0]
            raise RuntimeError("monitor worker failed") from worker_error[0]
        log.info("stopped after %d samples received", self.stats.received)
        return self.stats

    def _open_mcap(self, log_dir: Path) -> McapLog:
        """The MCAP log, with what a replay needs besides the samples (``monitor.mcap_log``): the
        configuration as validated (after every ``--set``), the software, the command line, the
        rotor files; the maps follow as they are used."""
        cfg = self.config
        software = software_version()
        mcap = McapLog(log_dir, basename="monitor", run_id=self.run_id, max_bytes=cfg.mcap.rotate_bytes,
                       max_seconds=cfg.mcap.rotate_s, flush_interval_s=cfg.mcap.flush_interval_s,
                       prefix=cfg.prefix, library=library_name(software))
        mcap.add_run_metadata(cfg)
        for path in cfg.rotors:
            mcap.add_rotor_file(path)
        return mcap

    # -- maps -------------------------------------------------------------------------------------
    def _use_map(self, asset: str, rmap, source: str) -> None:
        if not self.selection.selects(asset):
            log.info("asset %r (%s): not one of this monitor's (%s); not monitored", asset, source,
                     self.selection.describe())
            return
        old = self._maps.get(asset)
        if old is not None and old.content_hash == rmap.content_hash:
            return
        if old is None and not self.selection.covers(asset):     # a glob with ? or [seq]: its own key
            self._ingest.subscribe(self._session, asset_key(self.config.prefix, asset))
        self._maps[asset] = rmap
        self._fleet.add_asset(asset)
        cleared = self._comparator.set_map(asset, rmap)   # a replaced map clears the alerts it held
        self._validator.set_asset(asset, AssetInfo.from_map(rmap))
        self.stats.map_hashes[asset] = (rmap.content_hash, source)
        log.info("asset %r: using response map %s (%s)%s", asset, rmap.content_hash, source,
                 f", replacing {old.content_hash}" if old is not None else "")
        now = time.time_ns()
        # in the log's message order: replay switches maps at this record and knows that the next
        # len(cleared) alert records are this change's, not a timer tick's
        self._recorder.put(("map", asset, rmap, source, now, len(cleared)))
        for alert in cleared:
            self._emit_alert(alert, now)

    def _fetch_loop(self, session, stop: threading.Event) -> None:
        """Get maps from the model process until stopped: all at start, then on a new info hash."""
        prefix = self.config.prefix
        wanted: queue.SimpleQueue = queue.SimpleQueue()
        known: dict[str, str] = {}

        def on_info(sample):   # enqueue only
            wanted.put(sample.payload.to_bytes())

        info_sub = session.declare_subscriber(f"{prefix}/*/model/info", on_info)
        started = time.monotonic()
        warned_at = None
        try:
            while not stop.is_set():
                if not known:
                    got = {a: m for a, m in fetch_maps(session, prefix).items() if self.selection.selects(a)}
                    for asset, rmap in got.items():
                        known[asset] = rmap.content_hash
                        self._control.put(("map", asset, rmap, "model process"))
                    if not got:
                        waited = time.monotonic() - started
                        if waited >= MAP_WAIT_WARN_S and (warned_at is None
                                                          or time.monotonic() - warned_at >= MAP_WAIT_REPEAT_S):
                            log.warning("no response map for %s after %.0f s: start `blower-model serve "
                                        "ROTOR` (prefix %r, reachable from this monitor) or pass --rotor/--map; "
                                        "samples are rejected as unknown-asset until then (state on %s/%s/status)",
                                        self.selection.describe().replace("every asset with a map", "any asset"),
                                        waited, prefix, prefix, MONITOR_STATUS_ASSET)
                            warned_at = time.monotonic()
                        else:
                            log.debug("no model process answered %s/*/model/map yet; retrying", prefix)
                        stop.wait(MAP_RETRY_S)
                    elif warned_at is not None:
                        log.info("response map(s) received for %s after %.0f s", ", ".join(sorted(got)),
                                 time.monotonic() - started)
                    continue
                try:
                    payload = wanted.get(timeout=0.2)
                except queue.Empty:
                    continue
                try:
                    info = json.loads(payload)
                    asset, digest = info["asset"], info["map_hash"]
                except (ValueError, KeyError, TypeError) as exc:
                    log.warning("unreadable model/info message (%s)", exc)
                    continue
                if self.selection.selects(asset) and known.get(asset) != digest:
                    for a, rmap in fetch_maps(session, prefix, asset).items():
                        known[a] = rmap.content_hash
                        self._control.put(("map", a, rmap, "model process"))
        finally:
            info_sub.undeclare()

    # -- the worker -------------------------------------------------------------------------------
    def _worker_guard(self, ingest: Ingest, stop: threading.Event, errors: list) -> None:
        try:
            self._worker(ingest, stop)
        except DuplicateMonitorId as exc:    # bad input (exit 2), seen late: run() stops and raises it
            errors.append(exc)
        except BaseException as exc:   # noqa: BLE001 - reported by run(), files still finished
            log.exception("monitor worker failed")
            errors.append(exc)

    def _worker(self, ingest: Ingest, stop: threading.Event) -> None:
        items = ingest.items
        status_period_ns = int(self.config.status_period_s * 1e9)
        next_tick = next_status = next_fleet = time.time_ns()
        fleet_poll_ns = int(FLEET_POLL_S * 1e9)
        status_due: list[str] = []
        while True:
            stopping = stop.is_set()
            if not items:
                if stopping:
                    # what it still holds was evaluated: logged as such (a successor holds it too)
                    self._log_evaluated(self._fleet.take_all_held(), time.time_ns())
                    break
                if not status_due:
                    ingest.wait(IDLE_POLL_S)
            self._handle_batch(items, min(len(items), BATCH_MAX))
            while not self._control.empty():
                kind, asset, rmap, source = self._control.get()
                self._use_map(asset, rmap, source)
            now = time.time_ns()
            if now >= next_fleet:
                for alert in self._fleet.poll():     # a takeover: what no owner published
                    self._publish_alert(alert, now)
                self._log_evaluated(self._fleet.take_resolved(), now)
                next_fleet = now + fleet_poll_ns
            if now >= next_tick:
                for alert in self._comparator.tick(now):
                    self._emit_alert(alert, now)
                next_tick = now + int(TICK_PERIOD_S * 1e9)
            if now >= next_status:
                status_due = list(self._maps)
                next_status = now + status_period_ns
                if self._links is not None:
                    self._link_state = self._links.check()
                self._publish_monitor_status(now, ingest)
            if status_due:
                # a few assets per round: 100 statuses at once held the worker ~10 ms (measured)
                for asset in status_due[:STATUS_PER_ROUND]:
                    self._publish_status_of(asset, now, ingest)
                del status_due[:STATUS_PER_ROUND]

    def _handle_batch(self, items: deque, n: int) -> None:
        """Parse -> evaluate -> publish alerts for ``n`` queued samples; logging goes to the recorder.

        The ``n`` samples are one ``Comparator.evaluate_batch``; then, event by event, its alerts
        are published and it is recorded (a rejected sample before its alerts, a sample after
        them, as the log's order has always been). Counters once per batch."""
        if n <= 0:
            return
        popleft = items.popleft
        parse = self._validator.parse
        keys, events, receive = [], [], []
        for _ in range(n):
            key, payload, receive_ns = popleft()
            keys.append(key)
            events.append(parse(key, payload, receive_ns))
            receive.append(receive_ns)
        result = self._comparator.evaluate_batch(events, receive)
        emit = self._emit_alert
        record = self._recorder.put_sample
        rejected = 0
        for i, alerts, estimate, rejection, prediction in result.by_event(n):
            event, receive_ns = events[i], receive[i]
            if type(event) is Rejected:
                rejected += 1
                self._record_rejected(event)
            for alert in alerts:
                emit(alert, receive_ns)   # (of a rejected sample: the comparator's sensor-fault of a clock fault)
            if estimate is not None:
                self._emit_unbalance(estimate, receive_ns)
            if type(event) is Rejected:
                continue
            if rejection is not None:     # its stream's clock rejected the timestamp
                rejected += 1
                self._record_rejected(rejection)
                continue
            record(event, keys[i], prediction)
        stats = self.stats
        stats.received += n
        stats.accepted += n - rejected
        stats.predictions += result.n_predictions

    def _record_rejected(self, event: Rejected) -> None:
        self.stats.rejected[event.reason] += 1
        self._reject_log(event.reason, f"{event.key}: {event.detail}")
        self._recorder.put(("rejected", event))

    def _emit_alert(self, alert: Alert, log_ns: int) -> None:
        """A transition the comparator computed: published if this monitor owns the asset and no
        other monitor published it already (``monitor.fleet``), else logged as evaluated only."""
        self.stats.alerts += 1
        if self._fleet.route(alert):
            self._publish_alert(alert, log_ns)

    def _log_evaluated(self, alerts, log_ns: int) -> None:
        """Transitions this monitor computed and did not publish, logged once their fate is known
        (another monitor published them, the owner passed them, or the monitor stops holding them):
        every transition is logged once, ``published`` true or false."""
        for alert in alerts:
            self._recorder.put(("alert", alert, log_ns, self._alert_extra(alert, False)))

    def _alert_extra(self, alert: Alert, published: bool) -> dict:
        """What a live monitor adds to an alert it publishes or logs (``monitor.fleet.ALERT_FLEET_FIELDS``):
        who, the sample that computed it (the transition's identity across monitors) and whether it went
        on Zenoh (log only)."""
        return {"monitor_id": self.monitor_id, "published": published, "trigger_stream": alert.trigger_stream,
                "trigger_timestamp_ns": alert.trigger_timestamp_ns}

    def _publish_alert(self, alert: Alert, log_ns: int) -> None:
        self.stats.alerts_published += 1
        self._published_of[alert.asset] = self._published_of.get(alert.asset, 0) + 1
        pub = self._alert_pubs.get(alert.asset)
        if pub is None:
            pub = self._alert_pubs[alert.asset] = self._session.declare_publisher(
                f"{self.config.prefix}/{alert.asset}/alert", **alert_publisher_options())
        extra = self._alert_extra(alert, True)
        wire = {k: v for k, v in extra.items() if k != "published"}
        pub.put(json.dumps(json_safe(dict(alert.to_dict(), **wire))).encode())
        (log.warning if alert.state == "raised" and alert.severity != "info" else log.info)(
            "alert %s %s %s [%s]%s: %s", alert.asset, alert.rule, alert.state, alert.severity,
            f" {alert.sensor}" if alert.sensor else "", alert.message)
        self._recorder.put(("alert", alert, log_ns, extra))

    def _emit_unbalance(self, estimate, log_ns: int) -> None:
        """Publish a live unbalance estimate on ``PREFIX/ASSET/unbalance`` and log it (the comparator
        rate-limits them: at most one per ``[rules.unbalance_grade] interval_s`` of measurement time)."""
        obj = json_safe(dict(estimate.to_dict(), monitor_id=self.monitor_id))
        # only the owner publishes (a standby and a claim log): two claims, one of which yields, would
        # both publish; an estimate is periodic, the next one the owner's
        if self._fleet.role(estimate.asset) in (OWNER, None):
            pub = self._unbalance_pubs.get(estimate.asset)
            if pub is None:
                pub = self._unbalance_pubs[estimate.asset] = self._session.declare_publisher(
                    f"{self.config.prefix}/{estimate.asset}/unbalance", **status_publisher_options())
            pub.put(json.dumps(obj).encode())
        self._recorder.put(("unbalance", obj, log_ns))

    def status(self, asset: str, now_ns: int, ingest: Ingest | None = None) -> dict:
        """The ``PREFIX/ASSET/status`` payload: the comparator's health of the asset (counters,
        last sample ages, active alerts, map hash) plus the monitor-wide ingest counters."""
        stats = self.stats
        out = dict(self._comparator.status(asset, now_ns))
        out["map_source"] = stats.map_hashes.get(asset, (None, None))[1]
        out["monitor_id"] = self.monitor_id
        out["role"] = self._fleet.role(asset) if self._fleet is not None else None
        out["owner"] = self._fleet.owner_of(asset) if self._fleet is not None else None
        # a standby compares it with the alerts it received (monitor.fleet: a blind standby is reported)
        out["alerts_published"] = self._published_of.get(asset, 0)
        out["monitor"] = dict(stats.as_dict(),
                              queue_overflow=ingest.overflow if ingest else stats.queue_overflow,
                              other_shard=ingest.other_shard if ingest else stats.other_shard,
                              queue_depth=ingest.qsize() if ingest else 0,
                              log_overflow=self._recorder.overflow, log_backlog=len(self._recorder.items),
                              unattributed=self._comparator.unattributed(), zenoh=self._link_state)
        return json_safe(out)

    def monitor_status(self, now_ns: int, ingest: Ingest | None = None) -> dict:
        """The ``PREFIX/_monitor/status`` payload: what the monitor as a whole is doing."""
        stats, fleet = self.stats, self._fleet
        waiting = not self._maps
        return json_safe({
            "asset": MONITOR_STATUS_ASSET, "timestamp_ns": int(now_ns),
            "state": "waiting for a map" if waiting else "monitoring",
            "message": ("no response map for any asset: start `blower-model serve ROTOR` or pass --rotor/--map"
                        if waiting else ""),
            "assets": {a: h for a, (h, _) in stats.map_hashes.items()},
            "zenoh": self._link_state, "pid": os.getpid(), "run_id": self.run_id,
            "asset_patterns": list(self.selection.patterns),
            "monitor_id": self.monitor_id,
            # who owns what: this monitor's role per asset, and the owner it sees (itself or another)
            "roles": fleet.roles() if fleet is not None else {},
            "owners": {a: fleet.owner_of(a) for a in fleet.roles()} if fleet is not None else {},
            "fleet": (dict(fleet.counters.as_dict(), pending=fleet.pending_count(), unseen=fleet.unseen_count())
                      if fleet is not None else {}),
            "monitor": dict(stats.as_dict(), queue_overflow=ingest.overflow if ingest else stats.queue_overflow,
                            other_shard=ingest.other_shard if ingest else stats.other_shard,
                            queue_depth=ingest.qsize() if ingest else 0, unattributed=self._comparator.unattributed()),
        })

    def _publish_monitor_status(self, now_ns: int, ingest: Ingest) -> None:
        status = self.monitor_status(now_ns, ingest)
        self._status_of(MONITOR_STATUS_ASSET).put(json.dumps(status).encode())
        self._recorder.put(("status", status, now_ns))

    def _status_of(self, asset: str):
        pub = self._status_pubs.get(asset)
        if pub is None:
            pub = self._status_pubs[asset] = self._session.declare_publisher(
                f"{self.config.prefix}/{asset}/status", **status_publisher_options())
        return pub

    def _publish_status(self, now_ns: int, ingest: Ingest) -> None:
        for asset in self._maps:
            self._publish_status_of(asset, now_ns, ingest)

    def _publish_status_of(self, asset: str, now_ns: int, ingest: Ingest) -> None:
        if asset not in self._maps:
            return
        status = self.status(asset, now_ns, ingest)
        if status["role"] == OWNER:     # one status per asset on Zenoh: its owner's; a standby logs its own
            self._status_of(asset).put(json.dumps(status).encode())
        self._recorder.put(("status", status, now_ns))
