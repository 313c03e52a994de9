"""The monitor's MCAP log: channels and schemas, times, rotation, finish, and loss after SIGKILL."""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap
import time

import jsonschema
import pytest
from mcap.reader import make_reader

from monitor.events import AccelSample, Alert, Prediction, Rejected, SpeedSample
from monitor.mcap_log import (REJECTED_PAYLOAD_KEEP_BYTES, SCHEMAS, TOPIC_ACCEL, TOPIC_ALERT, TOPIC_PREDICTION,
                              TOPIC_REJECTED, TOPIC_SPEED, TOPIC_STATUS, JsonDecoderFactory, McapLog,
                              message_to_event, read_log)

from conftest import REPO

T0 = 1_765_000_000_000_000_000


def _write_one_of_each(log: McapLog):
    log.write_speed(SpeedSample("air-blower", T0, 6000.0, T0 + 1_000), key="blower/air-blower/speed")
    log.write_accel(AccelSample("air-blower", "DE-accel", T0 + 10, 1.25, "1x-peak", T0 + 2_000, 12.5),
                    key="blower/air-blower/accel/DE-accel")
    log.write_accel(AccelSample("air-blower", "DE-accel", T0 + 20, 3.0, "overall-rms", T0 + 3_000))
    log.write_rejected(Rejected("blower/air-blower/speed", b'{"speed_rpm": NaN}', "non-finite",
                                "speed_rpm = nan: not finite", T0 + 4_000))
    log.write_prediction(Prediction("air-blower", "DE-accel", T0 + 10, 6000.0, 1.0, 1.25, 1.25, "abc"), T0 + 2_000)
    log.write_prediction(Prediction("air-blower", "DE-accel", T0 + 11, 9000.0, float("nan"), 1.25, float("nan"), "abc"),
                         T0 + 2_001)
    log.write_alert(Alert(T0 + 10, "air-blower", "excess-response", "raised", "alarm", "ratio 3.1 > 2.5",
                          "DE-accel", {"ratio": 3.1, "limit": float("inf")}), T0 + 2_500)
    log.write_status({"asset": "air-blower", "samples_received": 3, "rejected": {"non-finite": 1}}, T0 + 5_000)


def test_every_channel_round_trips_with_schema_and_times(tmp_path):
    with McapLog(tmp_path) as log:
        _write_one_of_each(log)
    read = read_log(log.path)
    assert read.complete and read.error is None
    assert read.counts() == {TOPIC_SPEED: 1, TOPIC_ACCEL: 2, TOPIC_REJECTED: 1, TOPIC_PREDICTION: 2,
                             TOPIC_ALERT: 1, TOPIC_STATUS: 1}
    for m in read.messages:   # each record is valid against its channel's own schema
        jsonschema.validate(m.data, SCHEMAS[m.topic])
    speed, = read.topic(TOPIC_SPEED)
    assert (speed.log_time_ns, speed.publish_time_ns) == (T0 + 1_000, T0)   # log = receive, publish = sample
    assert speed.data["key"] == "blower/air-blower/speed"
    accel = read.topic(TOPIC_ACCEL)[0]
    assert (accel.log_time_ns, accel.publish_time_ns) == (T0 + 2_000, T0 + 10)
    assert message_to_event(accel) == AccelSample("air-blower", "DE-accel", T0 + 10, 1.25, "1x-peak", T0 + 2_000, 12.5)
    assert message_to_event(read.topic(TOPIC_REJECTED)[0]).payload == b'{"speed_rpm": NaN}'
    p_in, p_out = read.topic(TOPIC_PREDICTION)
    assert p_in.data["ratio"] == 1.25 and p_out.data["predicted_amplitude_m_s2"] is None  # NaN -> null
    alert, = read.topic(TOPIC_ALERT)
    assert alert.data["values"] == {"ratio": 3.1, "limit": None} and alert.publish_time_ns == T0 + 10
    # the summary says jsonschema / json for every channel, as Foxglove expects
    with open(log.path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert {c.message_encoding for c in summary.channels.values()} == {"json"}
    assert {s.encoding for s in summary.schemas.values()} == {"jsonschema"}
    with open(log.path, "rb") as f:
        decoded = [d for _, _, _, d in make_reader(f, decoder_factories=[JsonDecoderFactory()]).iter_decoded_messages()]
    assert len(decoded) == 8


def test_oversized_rejected_payload_is_cut_and_sized(tmp_path):
    big = b"x" * (REJECTED_PAYLOAD_KEEP_BYTES * 3)
    with McapLog(tmp_path) as log:
        log.write_rejected(Rejected("k", big, "oversized", "too big", T0))
    rec, = read_log(log.path).topic(TOPIC_REJECTED)
    assert rec.data["payload_size"] == len(big) and rec.data["payload_truncated"] is True
    assert message_to_event(rec).payload == big[:REJECTED_PAYLOAD_KEEP_BYTES]


def test_finish_is_idempotent_and_writing_after_it_fails(tmp_path):
    log = McapLog(tmp_path)
    log.write_speed(SpeedSample("a", T0, 1.0, T0))
    log.finish()
    log.finish()
    with pytest.raises(RuntimeError, match="is finished; cannot write blower/a/speed"):
        log.write_speed(SpeedSample("a", T0, 1.0, T0))
    assert read_log(log.path).complete


def test_metadata_is_repeated_in_every_rotated_file(tmp_path):
    with McapLog(tmp_path, max_bytes=2_000, flush_interval_s=1e-6, chunk_size=4096) as log:
        log.add_metadata("monitor", {"map_hash/air-blower": "abc"})
        for i in range(2_000):
            log.write_speed(SpeedSample("a", T0 + i, float(i), T0 + i))
    assert len(log.paths) > 2
    reads = [read_log(p) for p in log.paths]
    assert all(r.complete for r in reads)
    assert all(r.metadata == {"monitor": {"map_hash/air-blower": "abc"}} for r in reads)
    speeds = [m.data["speed_rpm"] for r in reads for m in r.messages]
    assert speeds == [float(i) for i in range(2_000)]   # nothing lost or duplicated across files


def test_rotation_by_time(tmp_path):
    with McapLog(tmp_path, max_seconds=0.05, flush_interval_s=0.01) as log:
        for i in range(30):
            log.write_speed(SpeedSample("a", T0 + i, float(i), T0 + i))
            log.maybe_flush()
            time.sleep(0.01)
    assert len(log.paths) >= 2
    assert sum(len(read_log(p).messages) for p in log.paths) == 30


def test_a_truncated_file_yields_its_complete_chunks(tmp_path):
    with McapLog(tmp_path, chunk_size=2_000) as log:
        for i in range(3_000):
            log.write_speed(SpeedSample("a", T0 + i, float(i), T0 + i))
    data = log.path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    read = read_log(cut)
    assert not read.complete and read.error
    n = len(read.messages)
    assert 0 < n < 3_000
    assert [m.data["speed_rpm"] for m in read.messages] == [float(i) for i in range(n)]
    assert "truncated" in read.summary()


KILLED_WRITER = textwrap.dedent(
    """
    import sys, time
    from monitor.events import SpeedSample
    from monitor.mcap_log import McapLog
    log = McapLog(sys.argv[1], flush_interval_s=float(sys.argv[2]))
    print("READY", flush=True)
    i = 0
    while True:   # about 5 kHz of samples, stamped with the wall clock when written
        now = time.time_ns()
        log.write_speed(SpeedSample("a", now, float(i), now))
        i += 1
        if i % 50 == 0:
            log.maybe_flush()
            time.sleep(0.01)
    """
)


@pytest.mark.parametrize("flush_interval_s", [0.5])
def test_sigkill_loses_at_most_about_one_second(tmp_path, flush_interval_s):
    proc = subprocess.Popen([sys.executable, "-c", KILLED_WRITER, str(tmp_path), str(flush_interval_s)],
                            stdout=subprocess.PIPE, text=True, cwd=REPO)
    try:
        assert proc.stdout.readline().strip() == "READY"
        time.sleep(2.0)
        killed_ns = time.time_ns()
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
    path, = tmp_path.glob("*.mcap")
    read = read_log(path)
    assert not read.complete
    assert len(read.messages) > 0
    lost_s = (killed_ns - read.messages[-1].log_time_ns) / 1e9
    print(f"\nSIGKILL: recovered {len(read.messages)} messages, last {lost_s:.3f} s before the kill lost "
          f"(flush interval {flush_interval_s} s)")
    assert lost_s < 1.5   # the bound: about one second
    assert [m.data["speed_rpm"] for m in read.messages] == [float(i) for i in range(len(read.messages))]
