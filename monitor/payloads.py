"""Wire payloads of ``shared/design/interfaces.md`` and their validation into monitor events.

The pydantic models below are the one definition of what a valid speed or acceleration payload is
(``extra="forbid"``, frozen, strict: a JSON ``true`` is not a number, ``"6000"`` is not a number, a
JSON integer is accepted where a float is expected). :func:`parse_sample` turns one Zenoh sample
(key, payload bytes, receive time) into a :class:`~monitor.events.SpeedSample`,
:class:`~monitor.events.AccelSample` or :class:`~monitor.events.Rejected`; it never raises.

Rejection reasons (``Rejected.reason``), checked in this order:

==================== =====================================================================
``oversized``        payload longer than ``max_payload_bytes`` (checked before parsing)
``bad-key``          key is not ``PREFIX/ASSET/speed`` or ``PREFIX/ASSET/accel/SENSOR``
``unknown-asset``    ASSET not in ``assets`` (when ``assets`` is given)
``unknown-sensor``   SENSOR not an acceleration sensor of ASSET (when ``assets`` is given)
``invalid-json``     not UTF-8 JSON (``NaN``/``Infinity`` literals are JSON here: see non-finite)
``wrong-type``       not an object, a field of the wrong type (bool, string number, float
                     timestamp), or ``kind`` not one of the allowed values
``missing-field``    a required field is absent
``unknown-field``    a field that the contract does not define (a typo must not pass silently)
``non-finite``       NaN or +-Infinity in a number field
``negative``         negative ``timestamp_ns``, ``speed_rpm`` or ``amplitude_m_s2``
``future-timestamp`` ``timestamp_ns`` more than ``max_future_ns`` after the receive time
==================== =====================================================================

Timestamps that run backwards, or that jump ahead of their stream's clock, are judged per stream by
the comparator (``monitor.clock``: ``timestamp-outlier``), where the stream's learned clock offset
is: a check here against the previous sample let one sample 9.5 s ahead lock out the next 917 good
ones. :func:`parse_sample` is pure. Physically absurd but well-formed values (a 10^6 rpm speed) are *not* rejected here: they are
valid payloads and raise a ``sensor-fault`` alert in the comparator, whose limits are configurable.

The pydantic models are the definition; :func:`_accept_fast` is a shortcut that *accepts* only:
a payload that ``orjson`` parses to an object of the contract's exact shape (required fields, no
others, ints where ints go, finite non-negative numbers, a known ``kind``) becomes its event at
once, and anything else, including every payload that may be rejected, goes through pydantic, so
every rejection reason and detail is pydantic's. ``tests/test_payloads_fast.py`` checks that both
paths give the same event or rejection on generated payloads. Cost: ~2.5 us per valid sample
instead of ~5.5 us (``notes/perf-live.md``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal

import orjson
from pydantic import BaseModel, ConfigDict, Field, TypeAdapter, ValidationError

from .events import AccelSample, Rejected, SpeedSample
from .keys import DEFAULT_PREFIX, parse_key

#: Payloads of the contract are ~100 B; 4 KiB leaves room for optional fields and bounds the cost
#: of a hostile payload.
DEFAULT_MAX_PAYLOAD_BYTES = 4096
#: A gateway clock may run ahead of the monitor's by NTP error and transport delay; 10 s is far
#: beyond both, so a later timestamp means a broken clock or a unit error (us or s for ns).
DEFAULT_MAX_FUTURE_NS = 10_000_000_000

#: Every reason code :func:`parse_sample` and :class:`SampleValidator` can return.
REJECT_REASONS = (
    "oversized",
    "bad-key",
    "unknown-asset",
    "unknown-sensor",
    "invalid-json",
    "wrong-type",
    "missing-field",
    "unknown-field",
    "non-finite",
    "negative",
    "future-timestamp",
)

_MAX_CACHED_KEYS = 65536

_WIRE = ConfigDict(extra="forbid", frozen=True, strict=True)


class SpeedPayload(BaseModel):
    """``PREFIX/ASSET/speed``: ``{"timestamp_ns": int, "speed_rpm": float}``."""

    model_config = _WIRE

    timestamp_ns: int = Field(ge=0, description="measurement time [ns since the Unix epoch, UTC]")
    speed_rpm: float = Field(ge=0.0, allow_inf_nan=False, description="shaft speed [rpm]")


class AccelPayload(BaseModel):
    """``PREFIX/ASSET/accel/SENSOR``: one acceleration amplitude of one sensor.

    ``kind`` ``1x-peak`` (default): 0-peak amplitude of the once-per-revolution component [m/s^2];
    ``overall-rms``: broadband r.m.s. [m/s^2]. ``phase_deg`` is the 1X phase [deg] when sent.
    """

    model_config = _WIRE

    timestamp_ns: int = Field(ge=0, description="measurement time [ns since the Unix epoch, UTC]")
    amplitude_m_s2: float = Field(ge=0.0, allow_inf_nan=False, description="amplitude [m/s^2]")
    kind: Literal["1x-peak", "overall-rms"] = "1x-peak"
    phase_deg: float | None = Field(default=None, allow_inf_nan=False, description="1X phase [deg]")


_SPEED = TypeAdapter(SpeedPayload)
_ACCEL = TypeAdapter(AccelPayload)

# pydantic error type -> our reason code; anything not listed is a type error of some kind.
_REASON_OF_ERROR = {
    "json_invalid": "invalid-json",
    "missing": "missing-field",
    "extra_forbidden": "unknown-field",
    "finite_number": "non-finite",
    "greater_than_equal": "negative",
}


@dataclass(frozen=True, slots=True)
class AssetInfo:
    """What ingest needs to know of an asset: the names of its acceleration sensors."""

    sensors: frozenset[str]

    @classmethod
    def from_map(cls, response_map) -> "AssetInfo":
        """The acceleration sensors of a :class:`model.response_map.ResponseMap`."""
        return cls(
            frozenset(
                name
                for name, quantity in zip(response_map.sensor_names, response_map.sensor_quantities)
                if quantity == "acceleration"
            )
        )


def asset_infos(maps: Mapping) -> dict[str, AssetInfo]:
    """``{asset: AssetInfo}`` for a mapping ``{asset: ResponseMap}``."""
    return {asset: AssetInfo.from_map(m) for asset, m in maps.items()}


def short_repr(value, limit: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _reject(key, payload, receive_ns, reason, detail) -> Rejected:
    return Rejected(key=key, payload=payload, reason=reason, detail=detail, receive_ns=receive_ns)


# When several checks fail, the reason is the first in this order (a misspelled field is both
# "missing" and "unknown": the missing required field is the primary cause, the detail names both).
_PRIORITY = {"invalid-json": 0, "missing-field": 1, "wrong-type": 2, "non-finite": 3, "negative": 4, "unknown-field": 5}


def _describe(err) -> str:
    etype = err["type"]
    field = ".".join(str(p) for p in err["loc"]) or "payload"
    reason = _REASON_OF_ERROR.get(etype, "wrong-type")
    if reason == "invalid-json":
        return f"payload is not valid JSON: {err['msg']}"
    if reason == "missing-field":
        return f"field {field!r} is missing"
    if reason == "unknown-field":
        return f"field {field!r} (= {short_repr(err['input'])}) is not part of the payload contract"
    if etype in ("model_type", "model_attributes_type", "dict_type"):
        return f"payload must be a JSON object, got {short_repr(err['input'])}"
    return f"{field} = {short_repr(err['input'])}: {err['msg']}"


def _rejection_of(exc: ValidationError, key, payload, receive_ns) -> Rejected:
    errors = sorted(exc.errors(include_url=False),
                    key=lambda e: _PRIORITY[_REASON_OF_ERROR.get(e["type"], "wrong-type")])
    reason = _REASON_OF_ERROR.get(errors[0]["type"], "wrong-type")
    detail = _describe(errors[0])
    if len(errors) > 1:
        detail += "; also " + "; ".join(_describe(e) for e in errors[1:3])
        if len(errors) > 3:
            detail += f" (+{len(errors) - 3} more)"
    return _reject(key, payload, receive_ns, reason, detail)


def parse_sample(
    key: str,
    payload: bytes,
    receive_ns: int,
    assets: Mapping[str, AssetInfo] | None,
    prefix: str = DEFAULT_PREFIX,
    max_payload_bytes: int = DEFAULT_MAX_PAYLOAD_BYTES,
    max_future_ns: int = DEFAULT_MAX_FUTURE_NS,
) -> SpeedSample | AccelSample | Rejected:
    """Validate one received sample. Never raises: bad input becomes a :class:`Rejected`.

    Parameters
    ----------
    key : Zenoh key expression of the sample.
    payload : the raw payload bytes (UTF-8 JSON).
    receive_ns : when the monitor received it [ns since the epoch]; also the reference of the
        future-timestamp check.
    assets : known assets and their sensors; None accepts any asset and sensor.
    prefix : key prefix (``interfaces.md``: default ``blower``).
    max_payload_bytes : longer payloads are rejected unparsed (``oversized``); the stored
        ``Rejected.payload`` is then cut to this length.
    max_future_ns : tolerance of ``timestamp_ns`` ahead of ``receive_ns`` [ns].
    """
    where = parse_key(key, prefix) if isinstance(key, str) else None
    return _parse(key, where, payload, receive_ns, assets, prefix, max_payload_bytes, max_future_ns)


def _parse(key, where, payload, receive_ns, assets, prefix, max_payload_bytes, max_future_ns, fast=True):
    """:func:`parse_sample` with the key already split (``where`` from :func:`parse_key`);
    ``fast=False`` skips :func:`_accept_fast` (pydantic alone, for the agreement test)."""
    try:
        payload = bytes(payload)
    except Exception as exc:  # noqa: BLE001 - whatever the transport handed us, never raise
        return _reject(str(key), b"", receive_ns, "invalid-json", f"payload is not bytes ({type(exc).__name__})")
    if len(payload) > max_payload_bytes:
        return _reject(
            str(key), payload[:max_payload_bytes], receive_ns, "oversized",
            f"payload is {len(payload)} bytes, limit {max_payload_bytes}",
        )
    if where is None:
        return _reject(
            str(key), payload, receive_ns, "bad-key",
            f"key {short_repr(key)} is not {prefix}/ASSET/speed or {prefix}/ASSET/accel/SENSOR",
        )
    asset, sensor = where
    if assets is not None:
        info = assets.get(asset)
        if info is None:
            return _reject(key, payload, receive_ns, "unknown-asset", f"asset {asset!r} is not monitored")
        if sensor is not None and sensor not in info.sensors:
            return _reject(
                key, payload, receive_ns, "unknown-sensor",
                f"asset {asset!r} has no acceleration sensor {sensor!r} (known: {', '.join(sorted(info.sensors))})",
            )
    if fast:
        event = _accept_fast(payload, asset, sensor, receive_ns, max_future_ns)
        if event is not None:
            return event
    try:
        wire = _SPEED.validate_json(payload) if sensor is None else _ACCEL.validate_json(payload)
    except ValidationError as exc:
        return _rejection_of(exc, key, payload, receive_ns)
    except Exception as exc:  # noqa: BLE001 - a validator bug must not crash the monitor
        return _reject(key, payload, receive_ns, "invalid-json", f"payload could not be parsed ({type(exc).__name__})")
    if wire.timestamp_ns > receive_ns + max_future_ns:
        return _reject(
            key, payload, receive_ns, "future-timestamp",
            f"timestamp_ns = {wire.timestamp_ns} is {(wire.timestamp_ns - receive_ns) / 1e9:.3g} s after "
            f"the receive time (limit {max_future_ns / 1e9:g} s)",
        )
    if sensor is None:
        return SpeedSample(asset, wire.timestamp_ns, wire.speed_rpm, receive_ns)
    return AccelSample(asset, sensor, wire.timestamp_ns, wire.amplitude_m_s2, wire.kind, receive_ns, wire.phase_deg)


def sample_payload(sample: SpeedSample | AccelSample, timestamp_ns: int | None = None) -> bytes:
    """The wire payload of a sample (``interfaces.md``), with ``timestamp_ns`` (default: the sample's)."""
    ts = sample.timestamp_ns if timestamp_ns is None else timestamp_ns
    if type(sample) is SpeedSample:
        obj = {"timestamp_ns": int(ts), "speed_rpm": sample.speed_rpm}
    else:
        obj = {"timestamp_ns": int(ts), "amplitude_m_s2": sample.amplitude_m_s2, "kind": sample.kind}
        if sample.phase_deg is not None:
            obj["phase_deg"] = sample.phase_deg
    return orjson.dumps(obj)


_ACCEL_KINDS = ("1x-peak", "overall-rms")
_loads = orjson.loads


def _accept_fast(payload: bytes, asset: str, sensor: str | None, receive_ns: int, max_future_ns: int):
    """The event of a payload that is certainly valid, else None (then pydantic decides).

    Mirrors the wire models: ``timestamp_ns`` a JSON integer (``type is int`` excludes bools),
    ``>= 0`` and not in the future; numbers JSON int or float, finite (``x - x == 0`` is False for
    inf; orjson never yields NaN), ``>= 0`` except ``phase_deg``; ints become floats as pydantic
    does; exactly the contract's fields (duplicate keys: the last wins in orjson and pydantic alike).
    """
    try:
        obj = _loads(payload)
    except orjson.JSONDecodeError:
        return None
    if type(obj) is not dict:
        return None
    ts = obj.get("timestamp_ns")
    if type(ts) is not int or ts < 0 or ts > receive_ns + max_future_ns:
        return None
    if sensor is None:
        v = obj.get("speed_rpm")
        if len(obj) == 2 and (type(v) is float or type(v) is int) and v >= 0 and v - v == 0:
            return SpeedSample(asset, ts, float(v), receive_ns)
        return None
    v = obj.get("amplitude_m_s2")
    if not ((type(v) is float or type(v) is int) and v >= 0 and v - v == 0):
        return None
    n = len(obj)
    if n == 2:
        return AccelSample(asset, sensor, ts, float(v), "1x-peak", receive_ns, None)
    kind = obj.get("kind", "1x-peak")
    phase = obj.get("phase_deg")
    if n != 2 + ("kind" in obj) + ("phase_deg" in obj) or type(kind) is not str or kind not in _ACCEL_KINDS:
        return None
    if phase is not None:
        if not ((type(phase) is float or type(phase) is int) and phase - phase == 0):
            return None
        phase = float(phase)
    return AccelSample(asset, sensor, ts, float(v), kind, receive_ns, phase)


class SampleValidator:
    """:func:`parse_sample` with the limits of one monitor and a cache of split keys.

    Per-stream timestamp checks are the comparator's (``monitor.clock``), which offline replay
    runs too."""

    def __init__(
        self,
        assets: Mapping[str, AssetInfo] | None = None,
        prefix: str = DEFAULT_PREFIX,
        max_payload_bytes: int = DEFAULT_MAX_PAYLOAD_BYTES,
        max_future_ns: int = DEFAULT_MAX_FUTURE_NS,
    ):
        self.assets = None if assets is None else dict(assets)
        self.prefix = prefix
        self.max_payload_bytes = max_payload_bytes
        self.max_future_ns = max_future_ns
        # split keys of accepted samples: a plant has a few thousand distinct keys, splitting one
        # costs more than the dictionary look-up; bounded so that junk keys cannot grow it
        self._where: dict[str, tuple[str, str | None]] = {}

    @classmethod
    def from_config(cls, config, assets: Mapping[str, AssetInfo] | None = None) -> "SampleValidator":
        """Validator with the limits of a :class:`monitor.config.MonitorConfig`."""
        return cls(
            assets,
            prefix=config.prefix,
            max_payload_bytes=config.ingest.max_payload_bytes,
            max_future_ns=round(config.ingest.max_future_s * 1e9),
        )

    def set_asset(self, asset: str, info: AssetInfo) -> None:
        """Start accepting ``asset`` (e.g. when its map arrives from the model process)."""
        if self.assets is None:
            self.assets = {}
        self.assets[asset] = info

    def parse(self, key: str, payload: bytes, receive_ns: int) -> SpeedSample | AccelSample | Rejected:
        where = self._where.get(key)
        if where is None:
            where = parse_key(key, self.prefix) if isinstance(key, str) else None
        event = _parse(key, where, payload, receive_ns, self.assets, self.prefix, self.max_payload_bytes,
                       self.max_future_ns)
        if type(event) is Rejected:
            return event
        if len(self._where) < _MAX_CACHED_KEYS:
            self._where[key] = where
        return event
