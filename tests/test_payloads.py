"""Wire-payload validation: every rejection reason of interfaces.md "Bad input on the wire"."""

from __future__ import annotations

import json

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from monitor.events import AccelSample, Rejected, SpeedSample
from monitor.payloads import (
    REJECT_REASONS, AccelPayload, AssetInfo, SampleValidator, SpeedPayload, asset_infos, parse_key, parse_sample,
)
from tests.comparator_helpers import T0, two_peak_map

ASSETS = {"air-blower": AssetInfo(frozenset({"NDE-accel", "DE-accel"}))}
SPEED_KEY = "blower/air-blower/speed"
ACCEL_KEY = "blower/air-blower/accel/DE-accel"


def parse(key, payload, receive_ns=T0, assets=ASSETS, **kw):
    if not isinstance(payload, (bytes, bytearray)):
        payload = json.dumps(payload).encode()
    return parse_sample(key, payload, receive_ns, assets, **kw)


def test_valid_speed_and_accel_become_events():
    speed = parse(SPEED_KEY, {"timestamp_ns": T0 - 5, "speed_rpm": 6000.0}, receive_ns=T0)
    assert speed == SpeedSample("air-blower", T0 - 5, 6000.0, T0)
    accel = parse(ACCEL_KEY, {"timestamp_ns": T0, "amplitude_m_s2": 1.5, "kind": "overall-rms", "phase_deg": -20.0})
    assert accel == AccelSample("air-blower", "DE-accel", T0, 1.5, "overall-rms", T0, -20.0)


def test_kind_defaults_to_1x_and_integers_are_numbers():
    accel = parse(ACCEL_KEY, {"timestamp_ns": T0, "amplitude_m_s2": 2})
    assert accel.kind == "1x-peak" and accel.amplitude_m_s2 == 2.0 and type(accel.amplitude_m_s2) is float
    assert accel.phase_deg is None


@pytest.mark.parametrize("payload, reason, names", [
    (b"{not json", "invalid-json", "JSON"),
    (b"\xff\xfe", "invalid-json", "JSON"),
    (b"", "invalid-json", "JSON"),
    (b"[1, 2]", "wrong-type", "object"),
    (b'"6000"', "wrong-type", "object"),
    ({"timestamp_ns": T0}, "missing-field", "speed_rpm"),
    ({"speed_rpm": 1.0}, "missing-field", "timestamp_ns"),
    ({"timestamp_ns": T0, "speed_rpm": "6000"}, "wrong-type", "speed_rpm = '6000'"),
    ({"timestamp_ns": T0, "speed_rpm": True}, "wrong-type", "speed_rpm = True"),
    ({"timestamp_ns": T0, "speed_rpm": None}, "wrong-type", "speed_rpm = None"),
    ({"timestamp_ns": float(T0), "speed_rpm": 1.0}, "wrong-type", "timestamp_ns"),
    ({"timestamp_ns": str(T0), "speed_rpm": 1.0}, "wrong-type", "timestamp_ns"),
    ({"timestamp_ns": T0, "speed_rpm": 1.0, "speed_rmp": 2.0}, "unknown-field", "speed_rmp"),
    ({"timestamp_ns": T0, "speed_rpm": -1.0}, "negative", "speed_rpm = -1.0"),
    ({"timestamp_ns": -1, "speed_rpm": 1.0}, "negative", "timestamp_ns = -1"),
])
def test_bad_speed_payloads_are_rejected_with_reason_and_detail(payload, reason, names):
    event = parse(SPEED_KEY, payload)
    assert isinstance(event, Rejected)
    assert event.reason == reason
    assert names in event.detail
    assert event.key == SPEED_KEY and event.receive_ns == T0


@pytest.mark.parametrize("literal", [b"NaN", b"Infinity", b"-Infinity", b"1e999"])
def test_non_finite_numbers_are_rejected_as_non_finite(literal):
    event = parse(ACCEL_KEY, b'{"timestamp_ns": %d, "amplitude_m_s2": %s}' % (T0, literal))
    assert event.reason == "non-finite"
    assert "amplitude_m_s2" in event.detail
    phase = parse(ACCEL_KEY, b'{"timestamp_ns": %d, "amplitude_m_s2": 1.0, "phase_deg": %s}' % (T0, literal))
    assert phase.reason == "non-finite" and "phase_deg" in phase.detail


@pytest.mark.parametrize("payload, reason, names", [
    ({"timestamp_ns": T0, "amplitude_m_s2": -0.1}, "negative", "amplitude_m_s2 = -0.1"),
    ({"timestamp_ns": T0, "amplitude_m_s2": 1.0, "kind": "2x-peak"}, "wrong-type", "kind = '2x-peak'"),
    ({"timestamp_ns": T0, "amplitude_m_s2": [1.0]}, "wrong-type", "amplitude_m_s2"),
    ({"timestamp_ns": T0, "amplitude_m_s2": 1.0, "phase_deg": "12"}, "wrong-type", "phase_deg"),
    ({"timestamp_ns": T0, "amplitude": 1.0}, "missing-field", "amplitude_m_s2"),
    ({"timestamp_ns": T0, "amplitude_m_s2": 1.0, "unit": "g"}, "unknown-field", "unit"),
])
def test_bad_accel_payloads_are_rejected(payload, reason, names):
    event = parse(ACCEL_KEY, payload)
    assert event.reason == reason and names in event.detail


def test_negative_phase_is_fine():
    assert parse(ACCEL_KEY, {"timestamp_ns": T0, "amplitude_m_s2": 1.0, "phase_deg": -179.0}).phase_deg == -179.0


def test_oversized_is_rejected_before_parsing_and_stored_cut():
    payload = b'{"timestamp_ns": 1, "speed_rpm": 1.0, "pad": "' + b"x" * 5000 + b'"}'
    event = parse(SPEED_KEY, payload)
    assert event.reason == "oversized" and str(len(payload)) in event.detail and "4096" in event.detail
    assert len(event.payload) == 4096
    just_fits = b'{"timestamp_ns": 1, "speed_rpm": 1.0}'
    assert isinstance(parse(SPEED_KEY, just_fits, max_payload_bytes=len(just_fits)), SpeedSample)
    assert parse(SPEED_KEY, just_fits, max_payload_bytes=len(just_fits) - 1).reason == "oversized"


def test_future_timestamp_limit():
    limit = 10_000_000_000
    assert isinstance(parse(SPEED_KEY, {"timestamp_ns": T0 + limit, "speed_rpm": 1.0}), SpeedSample)
    event = parse(SPEED_KEY, {"timestamp_ns": T0 + limit + 1, "speed_rpm": 1.0})
    assert event.reason == "future-timestamp" and "timestamp_ns" in event.detail
    # a unit error (us instead of ns is too small; s * 1e12 is far ahead) is caught the same way
    assert parse(SPEED_KEY, {"timestamp_ns": T0 * 1000, "speed_rpm": 1.0}).reason == "future-timestamp"
    assert parse(SPEED_KEY, {"timestamp_ns": T0 + 2, "speed_rpm": 1.0}, max_future_ns=1).reason == "future-timestamp"


@pytest.mark.parametrize("key, reason, names", [
    ("blower/pump-7/speed", "unknown-asset", "pump-7"),
    ("blower/air-blower/accel/MID-accel", "unknown-sensor", "MID-accel"),
    ("plant/air-blower/speed", "bad-key", "plant/air-blower/speed"),
    ("blower/air-blower/speeds", "bad-key", "speeds"),
    ("blower/air-blower/accel", "bad-key", "accel"),
    ("blower/air-blower/accel/DE-accel/x", "bad-key", "DE-accel/x"),
    ("blower//speed", "bad-key", "blower//speed"),
])
def test_keys(key, reason, names):
    payload = {"timestamp_ns": T0, "speed_rpm": 1.0} if key.endswith("speed") else {"timestamp_ns": T0, "amplitude_m_s2": 1.0}
    event = parse(key, payload)
    assert event.reason == reason and names in event.detail


def test_assets_none_accepts_any_asset_and_prefix_is_configurable():
    event = parse("plant/a/b/pump-7/accel/X", {"timestamp_ns": T0, "amplitude_m_s2": 1.0}, assets=None, prefix="plant/a/b")
    assert isinstance(event, AccelSample) and event.asset == "pump-7" and event.sensor == "X"
    assert parse_key("blower/x/speed") == ("x", None)
    assert parse_key("blower/x/accel/s") == ("x", "s")
    assert parse_key("blowerx/speed") is None


def test_asset_info_from_map_keeps_acceleration_sensors():
    infos = asset_infos({"air-blower": two_peak_map()})
    assert infos["air-blower"].sensors == frozenset({"NDE-accel", "DE-accel"})


def test_every_reason_is_listed():
    assert {"invalid-json", "missing-field", "wrong-type", "non-finite", "negative", "oversized",
            "future-timestamp", "unknown-asset", "unknown-sensor", "bad-key", "unknown-field"} == set(REJECT_REASONS)


def test_wire_models_are_frozen_and_forbid_extras():
    p = SpeedPayload(timestamp_ns=1, speed_rpm=2.0)
    with pytest.raises(Exception):
        p.speed_rpm = 3.0
    with pytest.raises(Exception):
        AccelPayload(timestamp_ns=1, amplitude_m_s2=1.0, extra=1)


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=300), st.sampled_from([SPEED_KEY, ACCEL_KEY, "junk", ""]))
def test_never_raises_on_arbitrary_bytes(payload, key):
    event = parse_sample(key, payload, T0, ASSETS)
    assert isinstance(event, (SpeedSample, AccelSample, Rejected))
    if isinstance(event, Rejected):
        assert event.reason in REJECT_REASONS and event.detail


@settings(max_examples=300, deadline=None)
@given(st.dictionaries(st.sampled_from(["timestamp_ns", "amplitude_m_s2", "kind", "phase_deg", "x"]),
                       st.one_of(st.none(), st.booleans(), st.integers(-10, 2**70), st.floats(allow_nan=True),
                                 st.text(max_size=5), st.sampled_from(["1x-peak", "overall-rms"]))))
def test_accepts_exactly_the_contract(payload):
    """An event comes out iff the payload meets the contract (checked here independently)."""
    event = parse_sample(ACCEL_KEY, json.dumps(payload).encode(), T0, ASSETS)
    import math
    ts, amp = payload.get("timestamp_ns"), payload.get("amplitude_m_s2")
    phase = payload.get("phase_deg", 0.0)
    ok = (set(payload) <= {"timestamp_ns", "amplitude_m_s2", "kind", "phase_deg"}
          and type(ts) is int and 0 <= ts <= T0 + 10**10
          and type(amp) in (int, float) and math.isfinite(amp) and amp >= 0
          and payload.get("kind", "1x-peak") in ("1x-peak", "overall-rms")
          and (phase is None or (type(phase) in (int, float) and math.isfinite(phase))))
    assert isinstance(event, AccelSample) == ok, (payload, event)


def test_validator_leaves_timestamp_order_to_the_stream_clocks():
    """Backwards timestamps are the comparator's to judge (monitor.clock, tests/test_measurement_time.py):
    a check here against the previous sample let one sample 9.5 s ahead lock out the next 917."""
    v = SampleValidator(ASSETS)
    accel = lambda t: json.dumps({"timestamp_ns": t, "amplitude_m_s2": 1.0}).encode()
    assert isinstance(v.parse(ACCEL_KEY, accel(T0 + 9_500_000_000), T0), AccelSample)
    assert isinstance(v.parse(ACCEL_KEY, accel(T0), T0), AccelSample)


def test_validator_learns_assets_later():
    v = SampleValidator({})
    payload = json.dumps({"timestamp_ns": T0, "speed_rpm": 1.0}).encode()
    assert v.parse(SPEED_KEY, payload, T0).reason == "unknown-asset"
    v.set_asset("air-blower", ASSETS["air-blower"])
    assert isinstance(v.parse(SPEED_KEY, payload, T0), SpeedSample)


def test_validator_from_config_uses_its_limits():
    from monitor.config import MonitorConfig
    cfg = MonitorConfig().with_overrides(prefix="plant", ingest={"max_payload_bytes": 64, "max_future_s": 1.0})
    v = SampleValidator.from_config(cfg, ASSETS)
    ok = json.dumps({"timestamp_ns": T0, "speed_rpm": 1.0}).encode()
    assert isinstance(v.parse("plant/air-blower/speed", ok, T0), SpeedSample)
    assert v.parse("blower/air-blower/speed", ok, T0).reason == "bad-key"
    assert v.parse("plant/air-blower/speed", ok + b" " * 64, T0).reason == "oversized"
    ahead = json.dumps({"timestamp_ns": T0 + 1_000_000_001, "speed_rpm": 1.0}).encode()
    assert v.parse("plant/air-blower/speed", ahead, T0).reason == "future-timestamp"


def test_validator_agrees_with_parse_sample_on_repeated_keys():
    v = SampleValidator(ASSETS)
    for i, payload in enumerate([b'{"timestamp_ns": 1, "amplitude_m_s2": 1.0}', b"junk", b'{"timestamp_ns": 2}',
                                 b'{"timestamp_ns": 3, "amplitude_m_s2": -1.0}', b'{"timestamp_ns": 4, "amplitude_m_s2": 2}']):
        for key in (ACCEL_KEY, "blower/air-blower/accel/X", "blower/x/accel/DE-accel"):
            assert v.parse(key, payload, T0) == parse_sample(key, payload, T0, ASSETS), (key, payload)
