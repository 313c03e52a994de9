"""The fast paths of offline replay give exactly what the plain paths give.

- ``monitor.mcap_read``: a chunk decoded through its MessageIndex (one orjson call, no loop per
  message) equals the per-message walk and equals ``mcap``'s own reader with ``json.loads``; the
  batch decode falls back to the stdlib decoder wherever orjson would differ (NaN, a lone
  surrogate, leading whitespace, two values in one message).
- ``monitor.comparator``: ``AmplitudeTable`` (a column look-up) finds the segment bisection finds.
  (Offline replay and the comparator have one path each now; ``test_batch_boundaries.py`` checks
  that its batches can be cut anywhere.)
"""

from __future__ import annotations

import bisect
import json
import math

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

import monitor.mcap_read as mcap_read
from monitor.comparator import AmplitudeTable, Comparator
from monitor.config import MonitorConfig
from monitor.events import Rejected
from monitor.mcap_log import TOPIC_STATUS, LogMessage, McapLog
from monitor.mcap_read import LogMessages, recover_log
from replay.simulate import build_scenario, simulate
from monitor.rules.excess_response import balance_grade_scale
from replay_helpers import synthetic_map

START_NS = 1_700_000_000_000_000_000


def _events(scenario="sensor-dropout", seed=5):
    rmap = synthetic_map()
    config = MonitorConfig()
    scale = balance_grade_scale(config.rules.excess_response.balance_grade_mm_s, rmap)
    sc = build_scenario(scenario, rmap)
    return rmap, config, simulate(sc, rmap, unbalance_scale=scale, start_ns=START_NS, seed=seed)


def _live_like_log(tmp_path, chunk_samples):
    """A log as the live monitor writes it: samples, predictions, alerts (some from ticks), rejected
    samples; flushed (a chunk closed) every ``chunk_samples`` samples."""
    rmap, config, events = _events()
    comparator = Comparator(config, {rmap.asset: rmap})
    log = McapLog(tmp_path / f"live{chunk_samples}", flush_interval_s=1e9)
    with log:
        for i, e in enumerate(events):
            for a in comparator.tick(e.receive_ns - 1):   # the service's timer ticks between samples
                log.write_alert(a, e.receive_ns - 1)
            if i % 251 == 0:
                r = Rejected(f"blower/{rmap.asset}/speed", b'{"speed_rpm": -1}', "negative", "speed_rpm = -1",
                             e.receive_ns)
                log.write_rejected(r)
                for a in comparator.evaluate(r, e.receive_ns).alerts:
                    log.write_alert(a, e.receive_ns)
            ev = comparator.evaluate(e, e.receive_ns)
            for a in ev.alerts:
                log.write_alert(a, e.receive_ns)
            log.write_sample(e)
            if ev.prediction is not None:
                log.write_prediction(ev.prediction, e.receive_ns)
            if i % chunk_samples == chunk_samples - 1:
                log.flush()
    return log.path, rmap, config


def _mcap_reference(path):
    with open(path, "rb") as f:
        # the reader names each message by its channel's record kind (channels are named after Zenoh keys)
        return [(ch.metadata.get("record", ch.topic), m.log_time, m.publish_time, json.loads(m.data))
                for _s, ch, m in make_reader(f).iter_messages(log_time_order=False)]


@pytest.mark.parametrize("chunk_samples", [10, 400])
def test_reader_equals_the_per_message_walk_and_the_mcap_reader(tmp_path, monkeypatch, chunk_samples):
    path, _rmap, _config = _live_like_log(tmp_path, chunk_samples)
    fast = recover_log(path)
    monkeypatch.setattr(mcap_read, "MIN_INDEXED_MESSAGES", 10**9)   # every chunk through _chunk_messages
    walked = recover_log(path)
    assert fast.complete and walked.complete and not fast.skipped
    assert fast.messages == walked.messages
    assert list(fast.messages.rows()) == _mcap_reference(path)
    assert [type(t) for t in fast.messages.log_times_ns[:50]] == [int] * 50


def test_the_index_path_is_taken_for_large_chunks(tmp_path, monkeypatch):
    path, _rmap, _config = _live_like_log(tmp_path, 400)
    walked_chunks = []
    real = mcap_read._chunk_messages
    monkeypatch.setattr(mcap_read, "_chunk_messages", lambda data, *a: (walked_chunks.append(len(data)), real(data, *a)))
    recover_log(path)
    large_walked = [n for n in walked_chunks if n >= mcap_read.MIN_INDEXED_MESSAGES * 31]
    assert len(large_walked) <= 1     # at most the last, partly filled chunk is walked message by message
    assert len(walked_chunks) < 4


def _raw_log(path, payloads, chunk_size=1 << 20):
    with open(path, "wb") as f:
        w = Writer(f, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        w.start()
        schema = w.register_schema("s", "jsonschema", b"{}")
        # a kind replay does not read: the payloads are not samples (record_problem would reject them)
        channel = w.register_channel(TOPIC_STATUS, "json", schema)
        for i, p in enumerate(payloads):
            w.add_message(channel, 1000 + i, p, 2000 + i)
        w.finish()


def _stdlib(payload: bytes):
    return mcap_read._decode_json(payload, 0, len(payload))


@pytest.mark.parametrize("odd", [b'{"a": NaN}', b'{"a": "\\ud800"}', b' {"a": 1}', b'{"a": 1} {"b": 2}',
                                 b'{"a": 1}, {"b": 2}', b'{"a": 1}\x0c', b'', b'[1, 2]', b'{"a": 1e400}'])
def test_batch_decode_falls_back_where_orjson_differs(tmp_path, odd):
    good = [json.dumps({"i": i, "x": i / 7.0, "s": "é"}).encode() for i in range(200)]
    payloads = good[:100] + [odd] + good[100:]
    path = tmp_path / "raw.mcap"
    _raw_log(path, payloads)
    r = recover_log(path)
    expected = [_stdlib(p) for p in payloads]
    got = list(r.messages.data)
    kept = [e for e in expected if e is not None]
    assert r.undecodable_messages == len(expected) - len(kept)
    assert len(got) == len(kept)
    for g, e in zip(got, kept):
        assert type(g) is type(e)
        if isinstance(e, dict) and any(isinstance(v, float) and math.isnan(v) for v in e.values()):
            assert math.isnan(g["a"])
        else:
            assert g == e


def test_log_messages_is_a_sequence_of_log_messages():
    ms = LogMessages([LogMessage("/t", 1, 2, {"a": 1}), LogMessage("/u", 3, 4, {"b": 2})])
    ms.add("/v", 5, 6, {"c": 3})
    assert len(ms) == 3 and bool(ms) and not LogMessages()
    assert ms[0] == LogMessage("/t", 1, 2, {"a": 1}) and ms[-1] == LogMessage("/v", 5, 6, {"c": 3})
    assert ms[1:] == [LogMessage("/u", 3, 4, {"b": 2}), LogMessage("/v", 5, 6, {"c": 3})]
    assert list(ms) == [ms[0], ms[1], ms[2]] and ms == list(ms)
    assert list(ms.rows())[1] == ("/u", 3, 4, {"b": 2})
    with pytest.raises(IndexError):
        ms[3]


@pytest.mark.parametrize("seed", range(6))
def test_amplitude_table_finds_the_segment_bisection_finds(seed):
    rng = np.random.default_rng(seed)
    if seed % 2:
        speed = np.unique(rng.uniform(0.0, 8000.0, rng.integers(2, 400)))
    else:   # a uniform grid refined near two speeds, as the model's maps are
        speed = np.unique(np.concatenate([np.arange(0.0, 8001.0, 1.0), rng.uniform(2100, 2200, 50),
                                          rng.uniform(4800, 4850, 50)]))
    if len(speed) < 2:
        speed = np.array([0.0, 1.0])
    amp = rng.uniform(0.0, 2.0, len(speed))
    table = AmplitudeTable(speed, amp)
    s, a = speed.tolist(), amp.tolist()
    probes = rng.uniform(speed[0] - 5, speed[-1] + 5, 3000).tolist() + s
    probes += [float(np.nextafter(x, math.inf)) for x in s] + [float(np.nextafter(x, -math.inf)) for x in s]
    for x in probes:
        if not s[0] <= x <= s[-1]:
            assert table(x) is None
            continue
        i = min(max(bisect.bisect_right(s, x) - 1, 0), len(s) - 2)
        assert table(x) == a[i] + (a[i + 1] - a[i]) * (x - s[i]) / (s[i + 1] - s[i])


def _accel(i: int, **change) -> bytes:
    d = {"key": None, "asset": "air-blower", "sensor": "DE-accel", "timestamp_ns": START_NS + i,
         "receive_ns": START_NS + i + 7, "amplitude_m_s2": 0.25 + i / 7.0, "kind": "1x-peak", "phase_deg": i / 3.0}
    d.update(change)
    return json.dumps({k: v for k, v in d.items() if v != "absent"}).encode()


_ODD_ACCEL = [dict(amplitude_m_s2=None), dict(amplitude_m_s2=-1.0), dict(amplitude_m_s2="1"), dict(amplitude_m_s2=2),
              dict(amplitude_m_s2=-0.0), dict(amplitude_m_s2=True), dict(timestamp_ns=1.0), dict(timestamp_ns=-5),
              dict(receive_ns=None), dict(kind="2x-peak"), dict(kind=None), dict(sensor=3), dict(asset="absent"),
              dict(phase_deg=None), dict(phase_deg="absent"), dict(phase_deg=3), dict(key=5), dict(key="k/a"),
              dict(phase_deg=float("nan")), dict(amplitude_m_s2=1e400)]


@pytest.mark.parametrize("change", _ODD_ACCEL, ids=[repr(c) for c in _ODD_ACCEL])
def test_the_typed_decode_of_sample_records_equals_the_checked_walk(tmp_path, monkeypatch, change):
    """An indexed chunk's speed and accelerometer records decoded by msgspec with their field checks
    (``_typed_objects``) give what orjson and the field checks of every record give, for every way a
    record can be odd: accepted as it is, or a rejected record naming the field (the chunk falls back)."""
    from monitor.mcap_log import TOPIC_ACCEL

    payloads = [_accel(i) for i in range(150)] + [_accel(150, **change)] + [_accel(i) for i in range(151, 300)]
    path = tmp_path / "accel.mcap"
    with open(path, "wb") as f:
        w = Writer(f, chunk_size=1 << 16, compression=CompressionType.ZSTD)
        w.start()
        schema = w.register_schema("s", "jsonschema", b"{}")
        channel = w.register_channel(TOPIC_ACCEL, "json", schema)
        # a first chunk of its own for the schema and channel records (an indexed chunk holds only messages)
        w.add_message(w.register_channel(TOPIC_STATUS, "json", schema), START_NS, b'{"pad": "%s"}' % (b"x" * 70000),
                      START_NS)
        for i, p in enumerate(payloads):
            w.add_message(channel, START_NS + i, p, START_NS + i)
        w.finish()
    calls = []
    real = mcap_read._typed_objects
    monkeypatch.setattr(mcap_read, "_typed_objects", lambda *a: calls.append(real(*a) is not None) or real(*a))
    typed = recover_log(path)
    # the one indexed chunk went through the typed decode, which took it whole exactly when every record holds
    holds = change in (dict(amplitude_m_s2=2), dict(amplitude_m_s2=-0.0), dict(phase_deg=None), dict(phase_deg="absent"),
                       dict(phase_deg=3), dict(key="k/a"))
    assert calls == [holds]
    monkeypatch.setattr(mcap_read, "MIN_INDEXED_MESSAGES", 10**9)   # orjson and the field checks of every record
    walked = recover_log(path)
    assert typed.messages == walked.messages
    assert [list(d) for d in typed.messages.data] == [list(d) for d in walked.messages.data]     # key order too
    assert (typed.bad_records, typed.bad_record_examples) == (walked.bad_records, walked.bad_record_examples)
    assert typed.undecodable_messages == walked.undecodable_messages
