"""``sensor-fault``: a stream that delivers impossible data.

Raised (severity ``warning``, standards.md "Alarm practice": channel not-OK) by
- a physically absurd but well-formed value (speed above ``max_speed_rpm``, acceleration above
  ``max_acceleration_m_s2``); such a sample feeds no other rule;
- a rejected sample whose reason is a fault of the stream rather than of the integration:
  non-finite, negative, future-timestamp (``monitor.payloads``), timestamp-outlier (``monitor.clock``),
  and timestamp-backwards (what older monitors wrote for a timestamp that ran backwards).
Cleared at the first good sample at least ``clear_after_s`` after the stream's last fault.
Malformed payloads (invalid JSON, wrong types, unknown fields) are counted, not alerted here:
they are a gateway bug, not a sensor fault.
"""

from __future__ import annotations

from .base import s_to_ns, transition

RULE = "sensor-fault"
SEVERITY = "warning"
#: Rejection reasons that mean the sensor (or its clock) is faulty.
FAULT_REASONS = frozenset({"non-finite", "negative", "future-timestamp", "timestamp-outlier", "timestamp-backwards"})


class _Stream:
    __slots__ = ("active", "last_fault_ns", "faults")

    def __init__(self):
        self.active = False
        self.last_fault_ns = 0
        self.faults = 0


class SensorFault:
    """Per-asset sensor-fault state. ``sensor`` None is the speed stream."""

    def __init__(self, asset: str, sensors, config):
        self.asset = asset
        self.max_speed_rpm = config.max_speed_rpm
        self.max_acceleration_m_s2 = config.max_acceleration_m_s2
        self.clear_after_ns = s_to_ns(config.clear_after_s)
        self._streams = {s: _Stream() for s in (None, *sensors)}

    def stream(self, sensor) -> _Stream | None:
        """The stream's state; while ``active`` is False, :meth:`good` does nothing (the comparator
        visits a stream's samples only while it is active, ``monitor.comparator._AssetBatch``)."""
        return self._streams.get(sensor)

    def absurd_speed(self, speed_rpm: float) -> str | None:
        if speed_rpm > self.max_speed_rpm:
            return f"speed_rpm = {speed_rpm:g} is above the plausible {self.max_speed_rpm:g} rpm"
        return None

    def absurd_acceleration(self, amplitude_m_s2: float) -> str | None:
        if amplitude_m_s2 > self.max_acceleration_m_s2:
            return f"amplitude_m_s2 = {amplitude_m_s2:g} is above the plausible {self.max_acceleration_m_s2:g} m/s^2"
        return None

    def active(self) -> list[str | None]:
        return [s for s, st in self._streams.items() if st.active]

    def fault(self, sensor, reason: str, detail: str, now_ns: int) -> list:
        stream = self._streams.get(sensor)
        if stream is None:
            return []
        stream.last_fault_ns = now_ns
        stream.faults += 1
        if stream.active:
            return []
        stream.active = True
        what = "speed" if sensor is None else sensor
        return [transition(
            now_ns, self.asset, RULE, "raised", SEVERITY, f"{what}: {reason}: {detail}",
            sensor=sensor, values={"reason": reason, "detail": detail},
        )]

    def good(self, sensor, now_ns: int) -> list:
        stream = self._streams.get(sensor)
        if stream is None or not stream.active or now_ns - stream.last_fault_ns < self.clear_after_ns:
            return []
        stream.active = False
        faults, stream.faults = stream.faults, 0
        what = "speed" if sensor is None else sensor
        return [transition(
            now_ns, self.asset, RULE, "cleared", SEVERITY,
            f"{what}: good samples for {self.clear_after_ns / 1e9:g} s after {faults} fault(s)",
            sensor=sensor, values={"faults": faults},
        )]
