"""End to end over real Zenoh on loopback: publisher processes -> monitor -> MCAP, Rerun, alerts.

The reference rotor (``model/rotors/air_blower.toml``) gives the map; expected predictions come
from the comparator's own interpolation of that map evaluated here, never from hard-coded numbers.
"""

from __future__ import annotations

import json
import os
import queue
import signal
import subprocess
import sys
import threading
import time
from contextlib import contextmanager

import pytest

from monitor.config import MonitorConfig
from monitor.mcap_log import (TOPIC_ACCEL, TOPIC_ALERT, TOPIC_PREDICTION, TOPIC_REJECTED, TOPIC_SPEED,
                              TOPIC_STATUS, read_log)
from monitor.service import MonitorService, load_maps

from conftest import REPO, free_port, read_rrd, run_publisher, wait_until

ROTOR = REPO / "model" / "rotors" / "air_blower.toml"
ASSET = "air-blower"
SENSORS = ("NDE-accel", "DE-accel")


@pytest.fixture(scope="module")
def reference_maps():
    return load_maps(rotor_paths=[ROTOR])


def _config(tmp_path, endpoint, **rules):
    return MonitorConfig().with_overrides(
        log_dir=str(tmp_path), status_period_s=0.3, zenoh={"listen": [endpoint]},
        # no delay: every excursion above the ratio threshold is one raised / cleared pair
        rules={"excess_response": {"delay_s": 0.0}, **rules})


@contextmanager
def running_monitor(config, maps):
    service = MonitorService(config, maps=maps)
    stop = threading.Event()
    result: dict = {}

    def target():
        try:
            result["stats"] = service.run(stop)
        except BaseException as exc:  # noqa: BLE001 - re-raised in the test thread
            result["error"] = exc

    t = threading.Thread(target=target, name="monitor-under-test")
    t.start()
    try:
        assert wait_until(lambda: service.ready.is_set() or not t.is_alive(), 30.0), "monitor did not start"
        assert t.is_alive(), f"monitor died: {result.get('error')!r}"
        yield service
    finally:
        stop.set()
        t.join(60)
        assert not t.is_alive(), "monitor did not stop"
    if "error" in result:
        raise result["error"]


def _predicted(maps, sensor, speed_rpm, config):
    """What the comparator should predict: the map's 1X amplitude at the balance-grade scale."""
    from monitor.rules.excess_response import balance_grade_scale
    rmap = maps[ASSET][0]
    return rmap.predict_acceleration_m_s2(sensor, speed_rpm, balance_grade_scale(
        config.rules.excess_response.balance_grade_mm_s, rmap))


def _sequence(t0_ns, maps, config, n_cycles=40):
    """Speed, then per cycle one 1X sample per sensor and one overall-rms; the DE sensor jumps to 2x
    the prediction in cycles 10-14 and 30-31 (two raised/cleared pairs of excess-response)."""
    speed = 6000.0
    msgs = [(f"blower/{ASSET}/speed", {"timestamp_ns": t0_ns, "speed_rpm": speed})]
    for i in range(n_cycles):
        t = t0_ns + (i + 1) * 1_000_000
        msgs.append((f"blower/{ASSET}/speed", {"timestamp_ns": t, "speed_rpm": speed}))
        for sensor in SENSORS:
            factor = 2.0 if sensor == "DE-accel" and (10 <= i < 15 or 30 <= i < 32) else 1.0
            amp = factor * _predicted(maps, sensor, speed, config)
            msgs.append((f"blower/{ASSET}/accel/{sensor}",
                         {"timestamp_ns": t, "amplitude_m_s2": amp, "kind": "1x-peak", "phase_deg": 10.0}))
        msgs.append((f"blower/{ASSET}/accel/NDE-accel",
                     {"timestamp_ns": t, "amplitude_m_s2": 0.5, "kind": "overall-rms"}))
    return msgs


def test_known_sequence_reaches_mcap_rerun_and_alert_subscribers(tmp_path, endpoint, reference_maps,
                                                                 zenoh_session_factory):
    config = _config(tmp_path, endpoint)
    msgs = _sequence(time.time_ns() - 1_000_000_000, reference_maps, config)
    with running_monitor(config, reference_maps) as service:
        listener = zenoh_session_factory(connect=[endpoint])
        alerts_seen, status_seen = queue.SimpleQueue(), queue.SimpleQueue()
        listener.declare_subscriber(f"blower/{ASSET}/alert", lambda s: alerts_seen.put(json.loads(s.payload.to_bytes())))
        listener.declare_subscriber(f"blower/{ASSET}/status", lambda s: status_seen.put(json.loads(s.payload.to_bytes())))
        time.sleep(0.3)   # the listener's subscription reaches the monitor (no matching status for subscribers)
        run_publisher(msgs, connect=[endpoint])
        assert wait_until(lambda: service.stats.received >= len(msgs), 15.0)
        assert wait_until(lambda: alerts_seen.qsize() >= 4, 5.0)
        status = status_seen.get(timeout=5.0)
    stats = service.stats
    assert stats.received == stats.accepted == len(msgs) and stats.queue_overflow == 0

    reads = [read_log(p) for p in stats.mcap_paths]
    assert all(r.complete for r in reads)
    messages = [m for r in reads for m in r.messages]
    by_topic = {t: [m for m in messages if m.topic == t] for t in (TOPIC_SPEED, TOPIC_ACCEL, TOPIC_PREDICTION,
                                                                    TOPIC_ALERT, TOPIC_STATUS, TOPIC_REJECTED)}
    sent_speed = [(p["timestamp_ns"], p["speed_rpm"]) for k, p in msgs if k.endswith("/speed")]
    assert [(m.publish_time_ns, m.data["speed_rpm"]) for m in by_topic[TOPIC_SPEED]] == sent_speed
    sent_accel = [(k.rsplit("/", 1)[1], p["timestamp_ns"], p["amplitude_m_s2"], p["kind"]) for k, p in msgs if "/accel/" in k]
    assert [(m.data["sensor"], m.publish_time_ns, m.data["amplitude_m_s2"], m.data["kind"])
            for m in by_topic[TOPIC_ACCEL]] == sent_accel
    assert all(m.log_time_ns >= m.publish_time_ns for m in by_topic[TOPIC_ACCEL])   # log = receive time
    # one prediction per 1X sample, equal to the map's interpolated prediction
    predictions = by_topic[TOPIC_PREDICTION]
    assert len(predictions) == sum(1 for a in sent_accel if a[3] == "1x-peak") == stats.predictions
    for p in predictions:
        assert p.data["predicted_amplitude_m_s2"] == pytest.approx(_predicted(reference_maps, p.data["sensor"], 6000.0, config), rel=1e-9)
        assert p.data["map_hash"] == reference_maps[ASSET][0].content_hash
    # alerts: exactly what was published, and two raised/cleared pairs of excess-response on DE
    logged_alerts = [m.data for m in by_topic[TOPIC_ALERT]]
    published = [alerts_seen.get_nowait() for _ in range(alerts_seen.qsize())]
    # the log adds whether it went on Zenoh; both carry the monitor's id (issue 12)
    assert logged_alerts == [dict(a, published=True) for a in published]
    assert {a["monitor_id"] for a in published} == {service.monitor_id}
    excess = [(a["state"], a["sensor"]) for a in logged_alerts if a["rule"] == "excess-response"]
    assert excess == [("raised", "DE-accel"), ("cleared", "DE-accel")] * 2
    assert by_topic[TOPIC_STATUS] and by_topic[TOPIC_REJECTED] == []
    assert status["asset"] == ASSET and status["map_hash"] == reference_maps[ASSET][0].content_hash
    # the wire's status (one orjson pass) is the log's record of it (json_safe), field for field
    logged_status = [m.data for m in by_topic[TOPIC_STATUS] if m.data.get("asset") == ASSET
                     and m.data["timestamp_ns"] == status["timestamp_ns"]]
    assert logged_status == [status]
    # the Rerun recording reads back with Rerun's reader and holds every sample
    rrd = read_rrd(stats.rrd_path)
    assert rrd[f"/{ASSET}/speed/measured"]["scalars"] == [s for _, s in sent_speed]
    de = rrd[f"/{ASSET}/accel/DE-accel"]["scalars"]    # rows of (measured, predicted)
    assert de[0::2] == [a[2] for a in sent_accel if a[0] == "DE-accel"]
    assert de[1::2] == pytest.approx([p.data["predicted_amplitude_m_s2"] for p in predictions if p.data["sensor"] == "DE-accel"])
    assert [t.split(":")[0] for t in rrd[f"/{ASSET}/alerts"]["text"]] == \
        [f"[{a['state']}] {a['rule']}{' ' + a['sensor'] if a['sensor'] else ''}" for a in logged_alerts]


def test_bad_input_is_rejected_counted_and_valid_samples_around_it_are_kept(tmp_path, endpoint, reference_maps,
                                                                             zenoh_session_factory):
    config = _config(tmp_path, endpoint)
    t0 = time.time_ns() - 1_000_000_000
    speed_key, de_key = f"blower/{ASSET}/speed", f"blower/{ASSET}/accel/DE-accel"
    bad = [
        (speed_key, "{not json", "invalid-json"),
        (speed_key, {"timestamp_ns": "1", "speed_rpm": 6000.0}, "wrong-type"),
        (speed_key, '{"timestamp_ns": %d, "speed_rpm": NaN}' % (t0 + 5), "non-finite"),
        (speed_key, {"timestamp_ns": t0 + 5, "speed_rpm": 6000.0, "pad": "x" * 5000}, "oversized"),
        ("blower/unknown-blower/speed", {"timestamp_ns": t0 + 5, "speed_rpm": 6000.0}, "unknown-asset"),
        (f"blower/{ASSET}/accel/XX-accel", {"timestamp_ns": t0 + 5, "amplitude_m_s2": 1.0}, "unknown-sensor"),
        (de_key, {"timestamp_ns": t0 + 5, "amplitude_m_s2": -1.0}, "negative"),
        (de_key, {"timestamp_ns": t0 + 5}, "missing-field"),
        (de_key, {"timestamp_ns": t0 + 5, "amplitude_m_s2": 1.0, "knd": "1x-peak"}, "unknown-field"),
        (speed_key, {"timestamp_ns": 0, "speed_rpm": 6000.0}, "timestamp-outlier"),   # the stream clock's
        (speed_key, {"timestamp_ns": t0 + 3_600_000_000_000, "speed_rpm": 6000.0}, "future-timestamp"),
    ]
    msgs, valid = [], []
    for i, (key, payload, _reason) in enumerate(bad):   # a valid speed and DE sample around each bad one
        t = t0 + (i + 1) * 1_000_000
        good = [(speed_key, {"timestamp_ns": t, "speed_rpm": 6000.0 + i}),
                (de_key, {"timestamp_ns": t, "amplitude_m_s2": 1.0 + i, "kind": "1x-peak"})]
        msgs += good[:1] + [(key, payload)] + good[1:]
        valid += good
    with running_monitor(config, reference_maps) as service:
        listener = zenoh_session_factory(connect=[endpoint])
        statuses = queue.SimpleQueue()
        listener.declare_subscriber(f"blower/{ASSET}/status", lambda s: statuses.put(json.loads(s.payload.to_bytes())))
        run_publisher(msgs, connect=[endpoint])
        assert wait_until(lambda: service.stats.received >= len(msgs), 15.0)
        time.sleep(0.5)   # one more status period
        last = None
        while not statuses.empty():
            last = statuses.get_nowait()
    stats = service.stats
    expected = {}
    for _, _, reason in bad:
        expected[reason] = expected.get(reason, 0) + 1
    assert dict(stats.rejected) == expected
    assert stats.accepted == len(valid)
    messages = [m for p in stats.mcap_paths for m in read_log(p).messages]
    rejected = [m.data for m in messages if m.topic == TOPIC_REJECTED]
    assert [r["reason"] for r in rejected] == [reason for _, _, reason in bad]
    assert all(r["detail"] for r in rejected)
    kept = [(m.data["asset"], m.publish_time_ns) for m in messages if m.topic in (TOPIC_SPEED, TOPIC_ACCEL)]
    assert kept == [(ASSET, p["timestamp_ns"]) for _, p in valid]
    # status: rejections of this asset's keys counted by reason; unknown-asset counted monitor-wide
    assert last is not None
    assert last["monitor"]["rejected"] == expected
    assert sum(last["rejected"].values()) == len(bad) - 1 and "unknown-asset" not in last["rejected"]


def _cli(tmp_path, endpoint, *extra):
    env = dict(os.environ)
    return subprocess.Popen([sys.executable, "-m", "monitor.cli", "run", "--rotor", str(ROTOR), "--listen", endpoint,
                             "--log-dir", str(tmp_path), "--status-period", "0.5", *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO, env=env)


def _wait_for_log_line(proc, needle, timeout_s):
    """Read stderr lines (bounded) until ``needle`` appears; returns the lines read."""
    lines = []
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        line = proc.stderr.readline()
        if not line:
            break
        lines.append(line)
        if needle in line:
            return lines
    raise AssertionError(f"{needle!r} not logged within {timeout_s} s: {''.join(lines)[-3000:]}")


def test_sigterm_closes_files_cleanly_and_exits_0(tmp_path, endpoint):
    proc = _cli(tmp_path, endpoint)
    try:
        lines = _wait_for_log_line(proc, "monitoring blower/*/speed", 60)
        assert any("using response map" in line for line in lines)   # which map (hash) it uses
        t0 = time.time_ns() - 1_000_000_000
        msgs = [(f"blower/{ASSET}/speed", {"timestamp_ns": t0 + i, "speed_rpm": 3000.0}) for i in range(200)]
        run_publisher(msgs, connect=[endpoint])
        time.sleep(0.5)
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err[-3000:]
    assert "received 200, accepted 200" in out
    mcap, = tmp_path.glob("*.mcap")
    read = read_log(mcap)
    assert read.complete and len(read.topic(TOPIC_SPEED)) == 200
    assert read.metadata[f"map/{ASSET}"]["source"].startswith("computed from rotor file")
    rrd, = tmp_path.glob("*.rrd")
    assert len(read_rrd(rrd)[f"/{ASSET}/speed/measured"]["scalars"]) == 200


def test_sigkill_leaves_a_readable_mcap_losing_about_a_second_at_most(tmp_path, endpoint):
    proc = _cli(tmp_path, endpoint, "--mcap-flush-interval", "0.5")
    publisher = None
    try:
        _wait_for_log_line(proc, "monitoring blower/*/speed", 60)
        t0 = time.time_ns() - 1_000_000_000
        n = 3000   # 3 s at 1 kHz, with the wall-clock send time as timestamp
        msgs = [(f"blower/{ASSET}/speed", {"timestamp_ns": t0 + i, "speed_rpm": float(i)}) for i in range(n)]
        publisher = run_publisher(msgs, connect=[endpoint], interval_s=0.001, wait=False)
        time.sleep(2.5)
        killed_ns = time.time_ns()
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
        if publisher is not None:
            try:
                publisher.wait(timeout=20)   # its peer is gone: BLOCK puts fail, it finishes
            except subprocess.TimeoutExpired:
                publisher.kill()
                publisher.wait()
    mcap, = tmp_path.glob("*.mcap")
    read = read_log(mcap)
    assert not read.complete
    speeds = read.topic(TOPIC_SPEED)
    assert speeds, "nothing recovered"
    assert [m.data["speed_rpm"] for m in speeds] == [float(i) for i in range(len(speeds))]   # a prefix, in order
    lost_s = (killed_ns - speeds[-1].log_time_ns) / 1e9
    print(f"\nmonitor SIGKILL: recovered {len(speeds)} samples; the last {lost_s:.3f} s before the kill were lost "
          f"(flush interval 0.5 s)")
    assert lost_s < 1.5
    rrd, = tmp_path.glob("*.rrd")   # the killed recording has no footer but reads up to its last flush
    with pytest.warns(Warning, match="no footer"):
        rows = read_rrd(rrd).get(f"/{ASSET}/speed/measured", {"scalars": []})["scalars"]
    assert len(rows) > 0
    print(f"monitor SIGKILL: the .rrd kept {len(rows)} speed samples")


def test_maps_from_the_model_process(tmp_path, endpoint, reference_maps):
    config = _config(tmp_path, endpoint)
    with running_monitor(config, maps=None) as service:
        serve = subprocess.Popen([sys.executable, "-m", "model.serve", str(ROTOR), "--connect", endpoint],
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO)
        try:
            assert wait_until(lambda: ASSET in service.stats.map_hashes, 30.0, 0.1), "no map fetched"
            assert service.stats.map_hashes[ASSET] == (reference_maps[ASSET][0].content_hash, "model process")
            msgs = _sequence(time.time_ns() - 1_000_000_000, reference_maps, config, n_cycles=5)
            run_publisher(msgs, connect=[endpoint])
            assert wait_until(lambda: service.stats.received >= len(msgs), 15.0)
        finally:
            serve.send_signal(signal.SIGTERM)
            serve.communicate(timeout=20)
    assert service.stats.accepted == len(msgs) and service.stats.predictions == 10
    read = read_log(service.stats.mcap_paths[0])
    assert read.metadata[f"map/{ASSET}"] == {"content_hash": reference_maps[ASSET][0].content_hash,
                                             "source": "model process",
                                             "critical_speeds_rpm": json.dumps(
                                                 [float(n) for n in reference_maps[ASSET][0].critical_speeds_rpm])}


def test_free_port_helper_gives_distinct_loopback_ports():
    assert len({free_port() for _ in range(5)}) >= 4


def test_live_unbalance_estimate_is_published_and_logged(tmp_path, endpoint, reference_maps, zenoh_session_factory):
    """7 s of 1X phasors at a steady 6000 rpm (sent in one burst with their true timestamps): the
    monitor publishes the plane unbalances on PREFIX/ASSET/unbalance and logs exactly what it
    published; the readings are the map's own reference response, so the estimate is the rotor
    file's [[unbalance]] (2.652e-3 kg m at 0 deg on the impeller, nothing on the pulley)."""
    from model.phase import phase_lag_deg

    config = _config(tmp_path, endpoint)
    rmap = reference_maps[ASSET][0]
    i = int(abs(rmap.speed_rpm - 6000.0).argmin())
    assert rmap.speed_rpm[i] == 6000.0
    reading = {s: rmap.sensor_phasor(s)[i] for s in SENSORS}
    t0 = time.time_ns() - 60_000_000_000
    msgs = []
    for k in range(70):   # 7 s at 10 Hz: one estimate once the 5 s window is full
        t = t0 + k * 100_000_000
        msgs.append((f"blower/{ASSET}/speed", {"timestamp_ns": t, "speed_rpm": 6000.0}))
        for s in SENSORS:
            msgs.append((f"blower/{ASSET}/accel/{s}", {"timestamp_ns": t, "amplitude_m_s2": abs(reading[s]),
                                                        "kind": "1x-peak", "phase_deg": float(phase_lag_deg(reading[s]))}))
    with running_monitor(config, reference_maps) as service:
        listener = zenoh_session_factory(connect=[endpoint])
        seen, statuses = queue.SimpleQueue(), queue.SimpleQueue()
        listener.declare_subscriber(f"blower/{ASSET}/unbalance", lambda s: seen.put(json.loads(s.payload.to_bytes())))
        # the estimate is published once: the listener's subscription must have reached the monitor
        # first. A status received on a subscriber declared after it shows that it has (declarations
        # travel in order on the link); a fixed 0.3 s sleep lost the estimate in CI (it was logged)
        listener.declare_subscriber(f"blower/{ASSET}/status", lambda s: statuses.put(1))
        assert wait_until(lambda: statuses.qsize() >= 1, 10.0)
        run_publisher(msgs, connect=[endpoint])
        assert wait_until(lambda: service.stats.received >= len(msgs), 15.0)
        assert wait_until(lambda: seen.qsize() >= 1, 5.0)
    published = [seen.get_nowait() for _ in range(seen.qsize())]
    assert len(published) == 1 and published[0]["timestamp_ns"] == t0 + 50 * 100_000_000
    planes = {p["name"]: p for p in published[0]["planes"]}
    assert planes["impeller"]["unbalance_kg_m"] == pytest.approx(2.652e-3, rel=1e-6)
    angle = planes["impeller"]["angle_deg"]
    assert min(angle, 360.0 - angle) < 1e-3        # 0 deg, reported in [0, 360)
    assert planes["pulley"]["unbalance_kg_m"] < 1e-6 * 2.652e-3
    logged = [m for p in service.stats.mcap_paths for m in read_log(p).messages if m.topic == "/monitor/unbalance"]
    assert [m.data for m in logged] == published
