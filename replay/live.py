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

Publishers use the shared sample options (congestion control BLOCK: nothing is dropped) and are not
used before every one of them has a matching subscriber (``ecosystem-notes.md``: a put right after
the subscriber is declared in another process can be lost).
"""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass

import zenoh

from monitor.events import AccelSample, SpeedSample
from monitor.payloads import sample_payload
from monitor.zenoh_session import sample_publisher_options, wait_for_matching

log = logging.getLogger(__name__)

#: How long the session stays open after the last put so batched samples leave the process [s].
LINGER_S = 0.3


class NoSubscriberError(RuntimeError):
    """Nobody subscribes to the keys to replay (no monitor running, or another prefix)."""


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




def wait_for_monitor(session: zenoh.Session, prefix: str, assets, timeout_s: float) -> bool:
    """Wait (bounded) until a monitor publishes ``PREFIX/ASSET/status`` for every asset: it then holds
    their maps and accepts their samples (a monitor without the map rejects them as unknown-asset)."""
    wanted = set(assets)
    seen: set[str] = set()
    done = threading.Event()
    head = f"{prefix}/"

    def on_status(sample):      # zenoh thread: bookkeeping only
        key = str(sample.key_expr)
        if key.startswith(head):
            seen.add(key[len(head):].split("/", 1)[0])
            if wanted <= seen:
                done.set()

    sub = session.declare_subscriber(f"{prefix}/*/status", on_status)
    try:
        return done.wait(timeout_s)
    finally:
        sub.undeclare()


def publish_samples(session: zenoh.Session, samples: list[SpeedSample | AccelSample], *, prefix: str,
                    rate: float | None = 1.0, wait_s: float = 10.0, progress=None,
                    keep_timestamps: bool = False) -> PublishStats:
    """Publish ``samples`` (in order) with their recorded timing.

    Parameters
    ----------
    rate : replay speed factor (2.0: twice as fast); None: as fast as possible.
    wait_s : how long to wait for matching subscribers before giving up [s].
    keep_timestamps : send the recorded ``timestamp_ns`` unchanged instead of re-basing them on now.
    progress : an object with ``update(samples_sent)`` and ``close()`` (``model.clikit.progress_bar``), or None.

    Raises NoSubscriberError when no subscriber matched within ``wait_s``; nothing is sent then.
    """
    if rate is not None and not rate > 0:
        raise ValueError(f"rate must be positive, got {rate!r}")
    if not samples:
        return PublishStats(0, 0.0, None, None)
    keys = sorted({sample_key(prefix, s) for s in samples})
    options = sample_publisher_options()
    publishers = {k: session.declare_publisher(k, **options) for k in keys}
    try:
        if not wait_for_matching(list(publishers.values()), wait_s):
            missing = [k for k, p in publishers.items() if not p.matching_status.matching]
            raise NoSubscriberError(f"no subscriber matched within {wait_s:g} s for {', '.join(missing)}")
        scale = 1.0 / rate if rate is not None else None
        rx0 = samples[0].receive_ns
        wall0 = time.monotonic()
        now0_ns = time.time_ns()
        first_ts = last_ts = None
        for k, s in enumerate(samples):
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
            publishers[sample_key(prefix, s)].put(sample_payload(s, ts))
            first_ts = ts if first_ts is None else first_ts
            last_ts = ts
            if progress is not None:
                progress.update(k + 1)
        time.sleep(LINGER_S)
        elapsed = time.monotonic() - wall0
    finally:
        for p in publishers.values():
            p.undeclare()
        if progress is not None:
            progress.close()
    log.info("published %d samples in %.2f s", len(samples), elapsed)
    return PublishStats(len(samples), elapsed, first_ts, last_ts)
