"""Plain in-process event types passed between ingest, comparator, loggers and replay.

These are the validated, internal forms of the wire payloads of ``shared/design/interfaces.md``
(the pydantic wire models live in ``monitor.payloads``). Times are integer ns since the Unix epoch.
``timestamp_ns`` is when the value was measured (publish time in MCAP); ``receive_ns`` is when the
monitor received it (log time in MCAP). The comparator takes every notion of time from these fields,
never from the clock, so that an offline replay of a log reproduces the live alerts exactly.

The per-sample types (``SpeedSample``, ``AccelSample``, ``Prediction``) are ``slots`` dataclasses but
not ``frozen``: a frozen dataclass's ``__init__`` sets each field through ``object.__setattr__``,
which cost 1.7 us per AccelSample against 0.3 us here (bench/bench_replay.py budget is 5 us per
sample). Treat them as read-only all the same; nothing in the project mutates or hashes them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

Severity = Literal["info", "warning", "alarm", "danger"]
SEVERITY_ORDER = {"info": 0, "warning": 1, "alarm": 2, "danger": 3}


@dataclass(slots=True)
class SpeedSample:
    asset: str
    timestamp_ns: int
    speed_rpm: float
    receive_ns: int


@dataclass(slots=True)
class AccelSample:
    asset: str
    sensor: str
    timestamp_ns: int
    amplitude_m_s2: float          # 0-peak for kind "1x-peak", r.m.s. for "overall-rms"
    kind: Literal["1x-peak", "overall-rms"]
    receive_ns: int
    phase_deg: float | None = None


@dataclass(frozen=True, slots=True)
class Rejected:
    """A sample that failed validation: kept with its reason, never silently dropped."""

    key: str
    payload: bytes
    reason: str                    # short cause, e.g. "invalid-json", "non-finite", "unknown-sensor"
    detail: str                    # human-readable message naming the field and value
    receive_ns: int


@dataclass(slots=True)
class Prediction:
    """What the model predicts for one 1X accelerometer sample."""

    asset: str
    sensor: str
    timestamp_ns: int
    speed_rpm: float
    predicted_amplitude_m_s2: float   # 0-peak, reference unbalance scaled to the balance grade
    measured_amplitude_m_s2: float    # 0-peak
    ratio: float                      # measured / predicted
    map_hash: str


@dataclass(frozen=True, slots=True)
class Alert:
    """One alert transition (``interfaces.md``, "Alert transitions")."""

    timestamp_ns: int
    asset: str
    rule: str
    state: Literal["raised", "cleared"]
    severity: Severity
    message: str
    sensor: str | None = None
    values: dict = field(default_factory=dict)
    #: The sample whose evaluation computed the transition, as its gateway stamped it: its stream
    #: (``speed``, ``accel/SENSOR/KIND``) and raw ``timestamp_ns``, before any shift onto the
    #: asset's timeline (None: a tick's or a map change's). Every monitor that received the sample
    #: has the same values, whatever clock shift each learned (``monitor.fleet.transition_key``).
    #: Not a field of the transition: not in :meth:`to_dict`, nor in equality; the live monitor
    #: adds them to what it publishes and logs.
    trigger_stream: str | None = field(default=None, compare=False)
    trigger_timestamp_ns: int | None = field(default=None, compare=False)

    def to_dict(self) -> dict:
        return {
            "timestamp_ns": self.timestamp_ns,
            "asset": self.asset,
            "rule": self.rule,
            "state": self.state,
            "severity": self.severity,
            "sensor": self.sensor,
            "message": self.message,
            "values": self.values,
        }
