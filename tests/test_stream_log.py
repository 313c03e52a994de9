"""Logs of any length, read chunk by chunk (``monitor.mcap_read.stream_log``), and logs whose records
are malformed.

- Streaming yields exactly the messages ``mcap``'s own readers find, in file order, in batches of at
  most ``MAX_BATCH_MESSAGES``, with the damage (a cut, a corrupted chunk, a broken length, garbage
  between records), the metadata, attachments and map records known before any message is decoded.
- A log with our channel names whose records have null, missing or wrong-typed fields (written by
  ``mcap``'s writer, not ours) replays through the CLI without a crash: every good record is
  replayed (the alerts are those of the same log without the bad records), every bad sample record
  is a rejected record naming its field, and the bad ones are counted on stderr.
- ``simulate -o`` writes a log that replays with no flag (map attachment, config metadata), and it
  and the offline output pass the official reader in strict CRC mode.

Expectations come from ``mcap``'s readers and from ``record_problem`` applied record by record,
never from the streaming reader itself. Peak memory against log length is measured in
``bench/bench_memory.py``, not here.
"""

from __future__ import annotations

import base64
import json
import math
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

import model
import monitor.mcap_read as mcap_read
from monitor.config import MonitorConfig
from monitor.events import SpeedSample
from monitor.mcap_log import (CHANNEL_RECORD_KEY, TOPIC_ACCEL, TOPIC_MAP, TOPIC_REJECTED, TOPIC_SPEED, LogMessage,
                              message_to_event, read_log, record_problem)
from monitor.mcap_read import recover_log, stream_log
from monitor.rules.excess_response import balance_grade_scale
from replay.simulate import build_scenario, simulate
from replay_helpers import synthetic_map, write_run_up_log

REPO = Path(__file__).resolve().parents[1]
ROTOR = REPO / "model" / "rotors" / "air_blower.toml"
START_NS = 1_700_000_000_000_000_000
TIMEOUT_S = 120


def _cli(*args, cwd):
    env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.run([sys.executable, "-m", "replay.cli", *map(str, args)], cwd=cwd, capture_output=True,
                          text=True, timeout=TIMEOUT_S, env=env)


def _cli_together(*runs, cwd):
    """:func:`_cli` of each argument list, the processes at the same time (independent runs; no test
    here measures time): the results in order."""
    with ThreadPoolExecutor(max_workers=len(runs)) as pool:
        return list(pool.map(lambda args: _cli(*args, cwd=cwd), runs))


def _mcap_messages(path):
    """(record kind, log time, publish time, JSON) of every message, by mcap's own reader."""
    with open(path, "rb") as f:
        return [(ch.metadata.get(CHANNEL_RECORD_KEY, ch.topic), m.log_time, m.publish_time, json.loads(m.data))
                for _s, ch, m in make_reader(f).iter_messages(log_time_order=False)]


def _streamed_rows(streamed):
    rows = []
    for chunk in streamed.chunks():
        assert 0 < len(chunk) <= mcap_read.MAX_BATCH_MESSAGES
        rows += list(chunk.rows())
    return rows


# -- streaming equals the official reader, damaged or not ------------------------------------------
@pytest.fixture(scope="module")
def log_file(tmp_path_factory):
    """A monitor log with a map record, small chunks so that there are many."""
    return write_run_up_log(tmp_path_factory.mktemp("log"), START_NS, with_map=True)


def _chunk_spans(path):
    with open(path, "rb") as f:
        return [(c.chunk_start_offset, c.chunk_start_offset + c.chunk_length)
                for c in make_reader(f).get_summary().chunk_indexes]


def test_streamed_chunks_are_the_messages_of_the_official_reader(log_file):
    streamed = stream_log(log_file)
    # known from the scan alone, before any message is decoded
    assert streamed.complete and not streamed.skipped
    assert "config" in streamed.metadata and any(n.startswith("map/") for n in streamed.attachments)
    assert [m.data["content_hash"] for m in streamed.map_records] == [synthetic_map().content_hash]
    expected = _mcap_messages(log_file)
    assert len(streamed.messages) == len(expected)
    assert _streamed_rows(streamed) == expected
    assert list(streamed.messages.rows()) == expected        # a second walk gives the same
    assert list(recover_log(log_file).messages.rows()) == expected


def _damage(data: bytearray, spans, how: str) -> tuple[bytes, set[int]]:
    """The damaged bytes and the indexes of the chunks whose messages are lost."""
    if how == "cut":
        cut = (spans[4][0] + spans[4][1]) // 2
        return bytes(data[:cut]), set(range(4, len(spans)))
    if how == "corrupt-chunk":
        start, end = spans[3]
        mid = (start + end) // 2
        data[mid:mid + 64] = bytes(b ^ 0x5A for b in data[mid:mid + 64])
        return bytes(data), {3}
    if how == "broken-length":
        start, _end = spans[2]
        data[start + 1:start + 9] = (2**62).to_bytes(8, "little")
        return bytes(data), {2}
    if how == "garbage-between-records":
        start, _end = spans[3]
        return bytes(data[:start] + b"\xff" * 1000 + data[start:]), set()
    raise ValueError(how)


@pytest.mark.parametrize("how", ["cut", "corrupt-chunk", "broken-length", "garbage-between-records"])
def test_a_damaged_log_streams_what_is_intact(log_file, tmp_path, how):
    spans = _chunk_spans(log_file)
    with open(log_file, "rb") as f:     # the messages of each chunk, by mcap's stream reader
        from mcap.records import Chunk, Message
        from mcap.stream_reader import breakup_chunk

        chunks = [r for r in StreamReader(f, emit_chunks=True).records if isinstance(r, Chunk)]
    per_chunk = [[(m.log_time, json.loads(m.data)) for m in breakup_chunk(c) if isinstance(m, Message)]
                 for c in chunks]
    data, lost = _damage(bytearray(log_file.read_bytes()), spans, how)
    damaged = tmp_path / f"{how}.mcap"
    damaged.write_bytes(data)
    streamed = stream_log(damaged)
    assert streamed.skipped, "the scan reports the damage before the messages are read"
    assert streamed.complete == (how != "cut")
    # the map record and attachments sit before the damage
    assert streamed.map_records and any(n.startswith("map/") for n in streamed.attachments)
    got = [(t, d) for _k, t, _p, d in _streamed_rows(streamed)]
    expected = [m for i, msgs in enumerate(per_chunk) if i not in lost for m in msgs]
    assert got == expected
    assert streamed.summary() == recover_log(damaged).summary()


def test_loose_messages_come_in_bounded_batches(tmp_path, monkeypatch):
    """An MCAP written without chunks: its messages are batched, never held all at once."""
    path = tmp_path / "loose.mcap"
    with open(path, "wb") as f:
        w = Writer(f, use_chunking=False)
        w.start()
        schema = w.register_schema("s", "jsonschema", b"{}")
        channel = w.register_channel("/monitor/status", "json", schema)
        for i in range(250):
            w.add_message(channel, 1000 + i, json.dumps({"asset": "a", "timestamp_ns": i}).encode(), 1000 + i)
        w.finish()
    monkeypatch.setattr(mcap_read, "MAX_BATCH_MESSAGES", 100)
    streamed = stream_log(path)
    sizes = [len(c) for c in streamed.chunks()]
    assert sizes == [100, 100, 50]
    assert list(streamed.messages.rows()) == _mcap_messages(path)


# -- malformed records ----------------------------------------------------------------------------
def _good_record(e) -> dict:
    if isinstance(e, SpeedSample):
        return {"key": None, "asset": e.asset, "timestamp_ns": e.timestamp_ns, "receive_ns": e.receive_ns,
                "speed_rpm": e.speed_rpm}
    return {"key": None, "asset": e.asset, "sensor": e.sensor, "timestamp_ns": e.timestamp_ns,
            "receive_ns": e.receive_ns, "amplitude_m_s2": e.amplitude_m_s2, "kind": e.kind, "phase_deg": e.phase_deg}


_SPEED_BASE = {"key": None, "asset": "air-blower", "timestamp_ns": 1, "receive_ns": 2, "speed_rpm": 1000.0}
_ACCEL_BASE = {"key": None, "asset": "air-blower", "sensor": "DE-accel", "timestamp_ns": 1, "receive_ns": 2,
               "amplitude_m_s2": 0.5, "kind": "1x-peak", "phase_deg": 10.0}


def _with(base, **changes):
    d = dict(base)
    for k, v in changes.items():
        if v is _MISSING:
            d.pop(k)
        else:
            d[k] = v
    return d


_MISSING = object()

#: (record kind, JSON value) of the bad records, each with the reason record_problem gives
BAD_SAMPLES = [
    (TOPIC_SPEED, _with(_SPEED_BASE, speed_rpm=None), "wrong-type"),
    (TOPIC_SPEED, _with(_SPEED_BASE, timestamp_ns="1700000000000000000"), "wrong-type"),
    (TOPIC_SPEED, _with(_SPEED_BASE, asset=7), "wrong-type"),
    (TOPIC_SPEED, [1, 2], "wrong-type"),
    (TOPIC_SPEED, "a string", "wrong-type"),
    (TOPIC_SPEED, _with(_SPEED_BASE, receive_ns=_MISSING), "missing-field"),
    (TOPIC_SPEED, _with(_SPEED_BASE, speed_rpm=True), "wrong-type"),
    (TOPIC_SPEED, _with(_SPEED_BASE, speed_rpm=-5.0), "negative"),
    (TOPIC_ACCEL, _with(_ACCEL_BASE, amplitude_m_s2=None), "wrong-type"),
    (TOPIC_ACCEL, _with(_ACCEL_BASE, kind="peak"), "wrong-type"),
    (TOPIC_ACCEL, _with(_ACCEL_BASE, phase_deg="12"), "wrong-type"),
    (TOPIC_ACCEL, _with(_ACCEL_BASE, sensor=None), "wrong-type"),
    (TOPIC_ACCEL, _with(_ACCEL_BASE, timestamp_ns=1.7e18), "wrong-type"),
    (TOPIC_ACCEL, _with(_ACCEL_BASE, asset={"a": 1}), "wrong-type"),
]
#: bad records of the other replayed kinds: dropped and counted
BAD_OTHERS = [
    (TOPIC_REJECTED, {"key": "blower/air-blower/speed", "reason": "negative", "detail": "x", "receive_ns": 2,
                      "payload_base64": None, "payload_size": 0}),
    (TOPIC_REJECTED, {"key": "blower/air-blower/speed", "reason": "negative", "detail": "x", "receive_ns": "2",
                      "payload_base64": "", "payload_size": 0}),
    (TOPIC_MAP, {"asset": "air-blower", "timestamp_ns": 1, "content_hash": None, "attachment": "x"}),
]


def _write_foreign_log(path, records):
    """An MCAP written by mcap's own writer with our channel names: ``records`` are
    (kind, log_ns, JSON bytes); channels named after the Zenoh keys with their record kind."""
    with open(path, "wb") as f:
        w = Writer(f, chunk_size=4096, compression=CompressionType.ZSTD)
        w.start(profile="", library="a foreign writer")
        schema = w.register_schema("any", "jsonschema", b"{}")
        channels = {kind: w.register_channel(topic, "json", schema, metadata={CHANNEL_RECORD_KEY: kind})
                    for kind, topic in ((TOPIC_SPEED, "blower/air-blower/speed"),
                                        (TOPIC_ACCEL, "blower/air-blower/accel/DE-accel"),
                                        (TOPIC_REJECTED, "blower/air-blower/rejected"),
                                        (TOPIC_MAP, "blower/air-blower/map"))}
        for kind, log_ns, payload in records:
            w.add_message(channels[kind], log_ns, payload, log_ns)
        w.finish()


@pytest.fixture(scope="module")
def foreign_logs(tmp_path_factory):
    """The same good samples with and without bad records (and one record that is no JSON)."""
    rmap = model.compute_response_map(model.load_rotor(ROTOR))
    scale = balance_grade_scale(MonitorConfig().rules.excess_response.balance_grade_mm_s, rmap)
    events = simulate(build_scenario("run-up", rmap, run_up_s=20.0, steady_s=10.0), rmap,
                      unbalance_scale=scale, start_ns=START_NS, seed=3)
    good = [(TOPIC_SPEED if isinstance(e, SpeedSample) else TOPIC_ACCEL, e.receive_ns,
             json.dumps(_good_record(e)).encode()) for e in events]
    bad = [(kind, d) for kind, d, _reason in BAD_SAMPLES] + BAD_OTHERS
    mixed = []
    step = len(good) // (len(bad) + 2)
    for i, (kind, log_ns, payload) in enumerate(good):
        mixed.append((kind, log_ns, payload))
        if i % step == step - 1 and bad:     # at the log time of the sample before it
            bad_kind, d = bad.pop(0)
            mixed.append((bad_kind, log_ns, json.dumps(d).encode()))
            if not bad:
                mixed.append((TOPIC_SPEED, log_ns, b'{"asset": "air-blower", "speed_rpm": nul'))
    assert not bad
    folder = tmp_path_factory.mktemp("foreign")
    _write_foreign_log(folder / "good.mcap", good)
    _write_foreign_log(folder / "mixed.mcap", mixed)
    return folder, len(events)


def test_malformed_records_are_rejected_records_never_a_crash(foreign_logs):
    folder, n_good = foreign_logs
    runs = {}
    names = ("good", "mixed")
    done = _cli_together(*[(folder / f"{name}.mcap", "--offline", "--rotor", ROTOR, "-o", folder / f"{name}-out.mcap",
                            "--json") for name in names], cwd=folder)
    for name, r in zip(names, done):
        assert r.returncode == 0, r.stderr
        assert "Traceback" not in r.stderr
        runs[name] = (json.loads(r.stdout), r.stderr)
    good, _ = runs["good"]
    mixed, stderr = runs["mixed"]
    assert good["samples"] == mixed["samples"] == n_good         # no good record lost
    assert good["rejected"] == 0 and mixed["rejected"] == len(BAD_SAMPLES)
    # the good records raise what they raise alone; a negative speed is a sensor fault, as live
    faults = [a for a in mixed["alerts"] if a["rule"] == "sensor-fault"]
    assert [a for a in mixed["alerts"] if a["rule"] != "sensor-fault"] == good["alerts"]
    assert good["alert_transitions"] > 0 and not any(a["rule"] == "sensor-fault" for a in good["alerts"])
    assert faults and faults[0]["state"] == "raised" and "speed_rpm = -5.0: negative" in faults[0]["message"]
    n_bad = len(BAD_SAMPLES) + len(BAD_OTHERS)
    assert f"{n_bad} malformed record(s)" in stderr and "1 undecodable message(s)" in stderr
    assert "speed_rpm = None: wrong-type" in stderr               # the first one, by field and value
    # the bad samples are in the output as rejected records, each naming its field, in log order
    rejected = read_log(folder / "mixed-out.mcap").topic(TOPIC_REJECTED)
    assert [(m.data["reason"], m.data["key"]) for m in rejected] == [
        (reason, "blower/air-blower/speed" if kind == TOPIC_SPEED else "blower/air-blower/accel/DE-accel")
        for kind, _d, reason in BAD_SAMPLES]
    for m, (kind, d, _reason) in zip(rejected, BAD_SAMPLES):
        assert json.loads(base64.b64decode(m.data["payload_base64"])) == d
        assert record_problem(kind, d)[1] in m.data["detail"]


@pytest.mark.parametrize("kind, base", [(TOPIC_SPEED, _SPEED_BASE), (TOPIC_ACCEL, _ACCEL_BASE)])
def test_the_reader_rejects_exactly_what_record_problem_rejects(tmp_path, kind, base):
    """Every field of a good record replaced by each kind of wrong value (or removed): the reader
    turns a record into a rejected one if and only if ``record_problem`` finds fault with it."""
    values = [None, "x", True, 3, -1.0, 2.5, math.nan, math.inf, [1], {"a": 1}, _MISSING]
    records = [base] + [_with(base, **{name: v}) for name in base for v in values]
    records.append([base])
    path = tmp_path / "fields.mcap"
    # stdlib JSON writes NaN and Infinity literals, which the reader decodes through the stdlib
    _write_foreign_log(path, [(kind, 1000 + i, json.dumps(d).encode()) for i, d in enumerate(records)])
    got = [(m.topic, m.data) for m in stream_log(path).messages]
    assert len(got) == len(records)
    for d, (topic, data) in zip(records, got):
        problem = record_problem(kind, d)
        if problem is None:
            assert topic == kind and (data == d or any(isinstance(v, float) and math.isnan(v) for v in d.values()))
            assert message_to_event(LogMessage(kind, 1, 1, data)) is not None
        else:
            assert topic == TOPIC_REJECTED and data["reason"] == problem[0], d
            with pytest.raises(ValueError):
                message_to_event(LogMessage(kind, 1, 1, d))


# -- simulate -o: self-describing, valid in strict CRC mode ----------------------------------------
def _strictly_valid(path) -> int:
    from mcap.reader import NonSeekingReader

    with open(path, "rb") as f:
        streamed = sum(1 for _ in NonSeekingReader(f, validate_crcs=True).iter_messages())
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        indexed = sum(1 for _ in reader.iter_messages(log_time_order=False))
        assert all(a.data for a in reader.iter_attachments())
    assert streamed == indexed > 0
    return indexed


def test_simulated_log_replays_with_no_flag_and_is_valid_in_strict_crc_mode(tmp_path):
    sim = tmp_path / "sim.mcap"
    r = _cli("simulate", ROTOR, "--scenario", "sensor-dropout", "-o", sim, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    _strictly_valid(sim)
    streamed = stream_log(sim)
    assert "config" in streamed.metadata and "software" in streamed.metadata
    assert {n.split("/")[0] for n in streamed.attachments} == {"map", "rotor"}
    assert len(streamed.map_records) == 1
    plain, given = _cli_together((sim, "--offline", "-o", tmp_path / "plain.mcap", "--json"),
                                 (sim, "--offline", "--rotor", ROTOR, "--json"), cwd=tmp_path)   # given: alerts only, no -o
    assert plain.returncode == 0 and given.returncode == 0, plain.stderr + given.stderr
    alerts = json.loads(plain.stdout)["alerts"]
    assert [(a["rule"], a["state"]) for a in alerts] == [("stale-data", "raised"), ("stale-data", "cleared")]
    assert alerts == json.loads(given.stdout)["alerts"] and json.loads(given.stdout)["output"] is None
    assert _strictly_valid(tmp_path / "plain.mcap") > json.loads(plain.stdout)["samples"]


def test_a_frame_of_the_walk_held_after_it_returned_does_not_fail_the_read(log_file):
    """Dask's worker profiler samples ``sys._current_frames()`` every 10 ms, so a frame of the walk can
    outlive it, holding a slice of the mapped file: closing the mapping then raised BufferError and
    failed a cluster backtest (CI, once). Here a profile hook keeps every returned frame of the
    reader, the worst case of that sampling: the read must still give every message."""
    held = []

    def keep_reader_frames(frame, event, arg):
        if event == "return" and frame.f_globals.get("__name__") == "monitor.mcap_read":
            held.append(frame)

    expected = sum(len(chunk.data) for chunk in stream_log(log_file).chunks())
    sys.setprofile(keep_reader_frames)
    try:
        streamed = stream_log(log_file)
        n = sum(len(chunk.data) for chunk in streamed.chunks())
    finally:
        sys.setprofile(None)
    assert held and n == expected > 0
    held.clear()        # the last views go with the frames, and the mapping with them
