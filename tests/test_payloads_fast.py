"""The orjson shortcut of ``monitor.payloads`` accepts exactly what pydantic accepts, with the same values.

``_accept_fast`` may only accept; any payload it does not accept goes through pydantic. So the two
paths (``fast=True`` / ``fast=False``) must give identical results on every input: the same event
(same field values and types, ``-0.0`` included) or the same rejection reason and detail.
"""

from __future__ import annotations

import json

from hypothesis import given, settings
from hypothesis import strategies as st

from monitor.payloads import DEFAULT_MAX_FUTURE_NS, DEFAULT_MAX_PAYLOAD_BYTES, AssetInfo, _parse

from tests.comparator_helpers import T0

ASSETS = {"air-blower": AssetInfo(frozenset({"NDE-accel", "DE-accel"}))}
WHERE = {"blower/air-blower/speed": ("air-blower", None),
         "blower/air-blower/accel/DE-accel": ("air-blower", "DE-accel")}

_numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True), st.integers(min_value=-(2 ** 70), max_value=2 ** 70),
    st.sampled_from([0, 0.0, -0.0, 1, 6000.0, 2 ** 53 + 1, 2 ** 64, 1e308, -1e-320]),
)
_values = st.one_of(_numbers, st.booleans(), st.none(), st.text(max_size=5),
                    st.sampled_from(["1x-peak", "overall-rms", "6000"]), st.lists(st.integers(), max_size=2))
_field_names = st.sampled_from(["timestamp_ns", "speed_rpm", "amplitude_m_s2", "kind", "phase_deg", "Speed_rpm", "x"])
_objects = st.dictionaries(_field_names, _values, max_size=5)
_timestamps = st.one_of(st.integers(min_value=-5, max_value=T0 + 2 * DEFAULT_MAX_FUTURE_NS),
                        st.sampled_from([0, T0, T0 + DEFAULT_MAX_FUTURE_NS, T0 + DEFAULT_MAX_FUTURE_NS + 1]),
                        st.floats(), st.booleans())


def _encode(obj) -> bytes:
    # NaN/Infinity literals on purpose: they are JSON to some senders and must be rejected alike
    return json.dumps(obj, allow_nan=True).encode()


@st.composite
def payloads(draw):
    """Mostly near-valid objects (the contract's fields, one or two things off), some anything."""
    key = draw(st.sampled_from(sorted(WHERE)))
    if draw(st.booleans()):
        obj = draw(_objects)
    elif WHERE[key][1] is None:
        obj = {"timestamp_ns": draw(_timestamps), "speed_rpm": draw(_numbers)}
    else:
        obj = {"timestamp_ns": draw(_timestamps), "amplitude_m_s2": draw(_numbers)}
        if draw(st.booleans()):
            obj["kind"] = draw(st.one_of(st.sampled_from(["1x-peak", "overall-rms"]), _values))
        if draw(st.booleans()):
            obj["phase_deg"] = draw(st.one_of(_numbers, st.none(), _values))
    if draw(st.integers(0, 9)) == 0:
        obj[draw(_field_names)] = draw(_values)
    raw = _encode(obj)
    style = draw(st.integers(0, 9))
    if style == 0:
        raw = b" " + raw + b"\n"
    elif style == 1:
        raw = raw[: draw(st.integers(0, len(raw)))]
    elif style == 2:   # a duplicated key: the last value wins in both parsers
        raw = raw[:-1] + b',"timestamp_ns": ' + _encode(draw(_timestamps)) + b"}"
    return key, raw


def _both(key, raw):
    asset_sensor = WHERE[key]
    args = (key, asset_sensor, raw, T0, ASSETS, "blower", DEFAULT_MAX_PAYLOAD_BYTES, DEFAULT_MAX_FUTURE_NS)
    return _parse(*args, fast=True), _parse(*args, fast=False)


def _same(a, b) -> bool:
    return type(a) is type(b) and repr(a) == repr(b)   # repr: -0.0 vs 0.0 and int vs float differ


@settings(max_examples=1500, deadline=None)
@given(payloads())
def test_fast_path_agrees_with_pydantic(case):
    key, raw = case
    fast, slow = _both(key, raw)
    assert _same(fast, slow), (raw, fast, slow)


@settings(max_examples=500, deadline=None)
@given(st.floats(allow_nan=False, allow_infinity=False, min_value=0.0), st.integers(0, T0))
def test_fast_path_reads_every_float_as_pydantic_does(value, ts):
    for key, field in (("blower/air-blower/speed", "speed_rpm"), ("blower/air-blower/accel/DE-accel", "amplitude_m_s2")):
        for text in (repr(value), f"{value:.17e}", f"{value:.6g}"):
            fast, slow = _both(key, b'{"timestamp_ns": %d, "%s": %s}' % (ts, field.encode(), text.encode()))
            assert _same(fast, slow), (text, fast, slow)
