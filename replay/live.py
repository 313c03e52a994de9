"""Re-publish samples on Zenoh with their recorded timing, so a live monitor sees them as from the plant.

Timing: sample ``k`` is sent at ``t0 + (receive_k - receive_0) / rate`` of wall time (the spacing the
monitor saw when it logged them), or back to back with ``rate=None`` (``--max``). Its payload's
``timestamp_ns`` is re-based so that it keeps the same relation to arrival as in the recording,
``now0 + (timestamp_k - receive_0) / rate``; with ``--max`` it is the send time (a recorded spacing
would soon lie in the future of the monitor's clock and be rejected as ``future-timestamp``).

The monitor's rules run on measurement time (``monitor.comparator``), so ``--keep-timestamps``
(the recorded ``timestamp_ns`` sent unchanged) gives the original run's alerts at any rate,
``--max`` included; only ``stale-data``, judged on arrival, differs. Re-based timestamps keep the
recorded spacing at ``rate=1`` only (``--max`` stamps the send time: durations are compressed).
``--offline`` reproduces alerts exactly.

Samples are taken a chunk at a time: a log of any length is re-published in the memory of one chunk.
Publishers use the shared sample options (congestion control BLOCK: nothing is dropped) and are not
used before they have a matching subscriber (``ecosystem-notes.md``: a put right after
the subscriber is declared in another process can be lost).
"""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass
from typing import Iterable, Sequence

import zenoh

from monitor.events import AccelSample, SpeedSample
from monitor.payloads import sample_payload
from monitor.zenoh_session import sample_publisher_options, wait_for_matching

log = logging.getLogger(__name__)

#: How long the session stays open after the last put so batched samples leave the process [s].
LINGER_S = 0.3


class NoSubscriberError(RuntimeError):
    """Nobody subscribes to the keys to replay (no monitor running, or another prefix)."""


class MonitorNotReadyError(RuntimeError):
    """No monitor announced an asset of the replay (``--wait-for-monitor``)."""


@dataclass(frozen=True)
class PublishStats:
    samples_sent: int
    elapsed_s: float
    first_timestamp_ns: int | None
    last_timestamp_ns: int | None


def sample_key(prefix: str, sample: SpeedSample | AccelSample) -> str:
    """The wire key of a sample (``interfaces.md`` "Key expressions")."""
    if isinstance(sample, SpeedSample):
        return f"{prefix}/{sample.asset}/speed"
    return f"{prefix}/{sample.asset}/accel/{sample.sensor}"




class MonitorWatch:
    """Which assets a monitor has announced on ``PREFIX/ASSET/status`` (it then holds their maps and
    accepts their samples; a monitor without the map rejects them as unknown-asset). One subscriber
    for a whole replay, so that an asset first met late in a long log costs no new subscription."""

    def __init__(self, session: zenoh.Session, prefix: str):
        self._seen: set[str] = set()
        self._changed = threading.Condition()
        self._head = f"{prefix}/"
        self._sub = session.declare_subscriber(f"{prefix}/*/status", self._on_status)

    def _on_status(self, sample) -> None:      # zenoh thread: bookkeeping only
        key = str(sample.key_expr)
        if key.startswith(self._head):
            with self._changed:
                self._seen.add(key[len(self._head):].split("/", 1)[0])
                self._changed.notify_all()

    def wait_for(self, assets, timeout_s: float) -> bool:
        """Wait (bounded) until every one of ``assets`` has been announced."""
        wanted = set(assets)
        with self._changed:
            return self._changed.wait_for(lambda: wanted <= self._seen, timeout_s)

    def close(self) -> None:
        self._sub.undeclare()


def wait_for_monitor(session: zenoh.Session, prefix: str, assets, timeout_s: float) -> bool:
    """Wait (bounded) until a monitor publishes ``PREFIX/ASSET/status`` for every asset."""
    watch = MonitorWatch(session, prefix)
    try:
        return watch.wait_for(assets, timeout_s)
    finally:
        watch.close()


def publish_samples(session: zenoh.Session, chunks: Iterable[Sequence[SpeedSample | AccelSample]], *, prefix: str,
                    rate: float | None = 1.0, wait_s: float = 10.0, progress=None,
                    keep_timestamps: bool = False, watch: MonitorWatch | None = None) -> PublishStats:
    """Publish the samples of ``chunks`` (sequences of samples, in order) with their recorded timing.

    The samples are taken a chunk at a time (a log of any length is re-published in the memory of one
    chunk). A key's publisher is declared when its first sample comes and is not used before it has a
    matching subscriber; with ``watch``, an asset's first sample also waits until a monitor announces
    the asset. Both waits are bounded by ``wait_s``.

    Parameters
    ----------
    rate : replay speed factor (2.0: twice as fast); None: as fast as possible.
    wait_s : how long to wait for matching subscribers (and the monitor) before giving up [s].
    keep_timestamps : send the recorded ``timestamp_ns`` unchanged instead of re-basing them on now.
    progress : an object with ``update(samples_sent)`` and ``close()`` (``model.clikit.progress_bar``), or None.

    Raises NoSubscriberError when a key has no subscriber within ``wait_s`` (for the first key:
    nothing has been sent), MonitorNotReadyError when ``watch`` saw no monitor for an asset.
    """
    if rate is not None and not rate > 0:
        raise ValueError(f"rate must be positive, got {rate!r}")
    options = sample_publisher_options()
    publishers: dict[str, zenoh.Publisher] = {}
    assets: set[str] = set()
    scale = 1.0 / rate if rate is not None else None
    sent = 0
    first_ts = last_ts = rx0 = None
    wall0 = time.monotonic()
    try:
        for chunk in chunks:
            for s in chunk:
                key = sample_key(prefix, s)
                publisher = publishers.get(key)
                if publisher is None:
                    publisher = publishers[key] = _matched_publisher(session, key, options, wait_s)
                    if watch is not None and s.asset not in assets:
                        if not watch.wait_for([s.asset], wait_s):
                            raise MonitorNotReadyError(f"no monitor published the status of {s.asset} within {wait_s:g} s")
                        assets.add(s.asset)
                if rx0 is None:     # the clock starts at the first sample, after the first waits
                    rx0, wall0, now0_ns = s.receive_ns, time.monotonic(), time.time_ns()
                if scale is not None:
                    delay = wall0 + (s.receive_ns - rx0) * 1e-9 * scale - time.monotonic()
                    if delay > 0:
                        time.sleep(delay)
                if keep_timestamps:
                    ts = s.timestamp_ns
                elif scale is None:
                    ts = time.time_ns()
                else:
                    ts = now0_ns + int((s.timestamp_ns - rx0) * scale)
                publisher.put(sample_payload(s, ts))
                first_ts = ts if first_ts is None else first_ts
                last_ts = ts
                sent += 1
                if progress is not None:
                    progress.update(sent)
        if sent:
            time.sleep(LINGER_S)
        elapsed = time.monotonic() - wall0
    finally:
        for p in publishers.values():
            p.undeclare()
        if progress is not None:
            progress.close()
    log.info("published %d samples in %.2f s", sent, elapsed)
    return PublishStats(sent, elapsed if sent else 0.0, first_ts, last_ts)


def _matched_publisher(session: zenoh.Session, key: str, options: dict, wait_s: float) -> zenoh.Publisher:
    """A publisher on ``key`` that has a matching subscriber (``ecosystem-notes.md``: a put right after
    the subscriber is declared in another process can be lost)."""
    publisher = session.declare_publisher(key, **options)
    if not wait_for_matching(publisher, wait_s):
        publisher.undeclare()
        raise NoSubscriberError(f"no subscriber matched within {wait_s:g} s for {key}")
    return publisher
