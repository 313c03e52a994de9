"""``stale-data``: no valid speed, or no valid vibration from a sensor, for longer than a timeout.

Streams: the asset's speed and each acceleration sensor of its map. A stream that never reported
counts from the first time the comparator saw time for this asset, so a dead gateway is noticed
after one timeout. Raised at the deadline ``last + timeout`` (see ``base``: independent of tick
times), cleared by the stream's next valid sample. Severity ``warning`` (standards.md "Alarm
practice": the channel OK / not-OK state).
"""

from __future__ import annotations

from .base import NEVER_NS, s_to_ns, transition

RULE = "stale-data"
SEVERITY = "warning"


class _Stream:
    __slots__ = ("sensor", "timeout_ns", "last_ns", "active")

    def __init__(self, sensor, timeout_ns):
        self.sensor = sensor
        self.timeout_ns = timeout_ns
        self.last_ns: int | None = None
        self.active = False


class StaleData:
    """Per-asset stale-data state. ``sensor`` None is the speed stream."""

    def __init__(self, asset: str, sensors, config):
        self.asset = asset
        self._streams = {None: _Stream(None, s_to_ns(config.speed_timeout_s))}
        for sensor in sensors:
            self._streams[sensor] = _Stream(sensor, s_to_ns(config.vibration_timeout_s))
        self._started_ns: int | None = None
        # lower bound of the next deadline: a later sample only moves a deadline later
        self.next_due_ns = 0

    def stream(self, sensor) -> _Stream | None:
        """The stream's state (``last_ns``, ``active``): while a stream is not stale and has been
        seen, :meth:`seen` only stores ``last_ns`` (the comparator stores the last one of a run of
        samples it need not visit, ``monitor.comparator._AssetBatch``)."""
        return self._streams.get(sensor)

    def last_ns(self, sensor) -> int | None:
        stream = self._streams.get(sensor)
        return None if stream is None else stream.last_ns

    def is_fresh(self, sensor, now_ns: int) -> bool:
        """Has the stream delivered a valid sample within its timeout?"""
        stream = self._streams[sensor]
        return stream.last_ns is not None and now_ns - stream.last_ns <= stream.timeout_ns

    def active(self) -> list[str | None]:
        return [s.sensor for s in self._streams.values() if s.active]

    def advance(self, now_ns: int) -> list:
        if now_ns < self.next_due_ns:
            return []
        if self._started_ns is None:
            self._started_ns = now_ns
        alerts = []
        next_due = NEVER_NS
        for stream in self._streams.values():
            if stream.active:
                continue
            since = stream.last_ns if stream.last_ns is not None else self._started_ns
            if now_ns - since <= stream.timeout_ns:
                next_due = min(next_due, since + stream.timeout_ns + 1)
            else:
                stream.active = True
                what = "speed" if stream.sensor is None else f"vibration from {stream.sensor}"
                when = (f"within {stream.timeout_ns / 1e9:g} s of monitor start" if stream.last_ns is None
                        else f"for more than {stream.timeout_ns / 1e9:g} s")
                alerts.append(transition(
                    since + stream.timeout_ns, self.asset, RULE, "raised", SEVERITY,
                    f"no valid {what} {when}",
                    sensor=stream.sensor,
                    values={"stream": "speed" if stream.sensor is None else "accel",
                            "timeout_s": stream.timeout_ns / 1e9,
                            "last_sample_ns": stream.last_ns},
                ))
        self.next_due_ns = next_due
        return alerts

    def seen(self, sensor, now_ns: int) -> list:
        """A valid sample of the stream arrived at ``now_ns``."""
        stream = self._streams.get(sensor)
        if stream is None:
            return []
        if self._started_ns is None:
            self._started_ns = now_ns
        gap_ns = None if stream.last_ns is None else now_ns - stream.last_ns
        stream.last_ns = now_ns
        if not stream.active:
            return []
        stream.active = False
        self.next_due_ns = min(self.next_due_ns, now_ns + stream.timeout_ns + 1)
        what = "speed" if sensor is None else f"vibration from {sensor}"
        return [transition(
            now_ns, self.asset, RULE, "cleared", SEVERITY, f"{what} is back",
            sensor=sensor,
            values={"stream": "speed" if sensor is None else "accel",
                    "gap_s": None if gap_ns is None else gap_ns / 1e9},
        )]
