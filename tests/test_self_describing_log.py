"""Issue 9 item 2: a monitor MCAP log carries what is needed to replay it.

Real files only: one 10 s ``blower-monitor demo`` shared by the module, read back with the
official ``mcap`` reader (CRCs validated); an in-process monitor on real Zenoh with two assets,
rejected samples and a map replacement; ``blower-replay --offline`` run as a console script.
"""

from __future__ import annotations

import hashlib
import json
import struct
import subprocess
import sys
import threading
import time
import zlib
from collections import defaultdict
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from mcap.reader import NonSeekingReader, make_reader

from monitor.config import MonitorConfig
from monitor.mcap_log import (TOPIC_ACCEL, TOPIC_ALERT, TOPIC_MAP, TOPIC_SPEED, TOPIC_UNBALANCE, McapLog, read_log)
from monitor.mcap_writer import McapChunkWriter
from monitor.service import MonitorService
from replay.offline import canonical_alerts

from conftest import REPO, run_publisher, synthetic_map, wait_until

BIN = Path(sys.executable).parent
ROTOR = REPO / "model" / "rotors" / "air_blower.toml"


def _replay(*args, timeout=60):
    return subprocess.run([str(BIN / "blower-replay"), *map(str, args), "--json", "--no-progress"],
                          capture_output=True, text=True, timeout=timeout, cwd=REPO)


def _offline_alerts(log, out, *flags) -> list[str]:
    done = _replay(log, "--offline", "-o", out, *flags)
    assert done.returncode == 0, done.stderr[-2000:]
    return canonical_alerts(json.loads(done.stdout)["alerts"])


def _logged_alerts(path) -> list[str]:
    return canonical_alerts([m.data for m in read_log(path).topic(TOPIC_ALERT)])


@pytest.fixture(scope="module")
def demo_log(tmp_path_factory):
    folder = tmp_path_factory.mktemp("demo")
    done = subprocess.run([str(BIN / "blower-monitor"), "demo", "--duration", "10", "--log-dir", str(folder)],
                          capture_output=True, text=True, timeout=120, cwd=REPO)
    assert done.returncode == 0, done.stderr[-2000:]
    logs = sorted(folder.glob("monitor-*.mcap"))
    assert len(logs) == 1, logs
    return logs[0]


# -- the file, read by the official reader -------------------------------------------------------
def test_demo_log_is_valid_in_strict_crc_mode_and_self_describing(demo_log):
    data = demo_log.read_bytes()
    # the streaming reader checks every chunk CRC and the data-section CRC of DataEnd
    with open(demo_log, "rb") as f:
        records = list(NonSeekingReader(f, validate_crcs=True).iter_messages())
    with open(demo_log, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        header = reader.get_header()
        messages = list(reader.iter_messages(log_time_order=False))
        attachments = list(reader.iter_attachments())
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    assert len(records) == len(messages) == summary.statistics.message_count > 300
    # summary CRC (Footer) and each attachment's CRC, computed here from the bytes
    summary_start, = struct.unpack_from("<Q", data, len(data) - 8 - 4 - 16)
    assert zlib.crc32(data[summary_start:len(data) - 12]) == struct.unpack_from("<I", data, len(data) - 12)[0]
    for index in summary.attachment_indexes:
        body = data[index.offset + 9:index.offset + index.length]
        assert zlib.crc32(body[:-4]) == struct.unpack("<I", body[-4:])[0], index.name
    assert summary.statistics.attachment_count == len(attachments) == 1

    # channels named after the Zenoh keys, each with its record kind
    topics = {c.topic: c.metadata["record"] for c in summary.channels.values()}
    for key, kind in {"blower/air-blower/speed": TOPIC_SPEED, "blower/air-blower/accel/DE-accel": TOPIC_ACCEL,
                      "blower/air-blower/accel/NDE-accel": TOPIC_ACCEL, "blower/air-blower/alert": TOPIC_ALERT,
                      "blower/air-blower/prediction/DE-accel": "/monitor/prediction",
                      "blower/air-blower/status": "/monitor/status", "blower/air-blower/map": TOPIC_MAP,
                      "blower/air-blower/unbalance": TOPIC_UNBALANCE}.items():
        assert topics[key] == kind
    # one sensor's channel holds that sensor only: Foxglove plots it without a filter
    by_channel = defaultdict(list)
    for _schema, channel, message in messages:
        by_channel[channel.topic].append(message)
    assert {json.loads(m.data)["sensor"] for m in by_channel["blower/air-blower/accel/DE-accel"]} == {"DE-accel"}
    # sequence: 1, 2, 3 ... per channel
    for topic, ms in by_channel.items():
        assert [m.sequence for m in ms] == list(range(1, len(ms) + 1)), topic

    # the map as used (content hash in its name = the predictions' map_hash), the config, the software
    from model.response_map import ResponseMap
    att, = attachments
    rmap = ResponseMap.from_bytes(att.data)
    assert att.name == f"map/air-blower/{rmap.content_hash}.npz"
    assert {json.loads(m.data)["map_hash"] for m in by_channel["blower/air-blower/prediction/DE-accel"]} == {
        rmap.content_hash}
    config = MonitorConfig.model_validate_json(metadata["config"]["data"])
    assert config.rules.excess_response.delay_s == 3.5        # the demo's --set, not the 30 s default
    assert metadata["software"]["package"] in header.library and header.library.startswith("blower-monitor ")
    assert "--set" in json.loads(metadata["command_line"]["argv"])


# -- offline replay from what the log holds --------------------------------------------------------
def test_offline_with_no_flag_reproduces_the_demo_alerts_and_flags_override(demo_log, tmp_path):
    live = _logged_alerts(demo_log)
    assert len(live) == 6
    shipped_config = ("--config", REPO / "monitor" / "monitor.toml")
    # the replays of the demo's log are independent processes: run together (no time is measured)
    runs = {"plain": (tmp_path / "out.mcap",), "shipped": (tmp_path / "c.mcap", *shipped_config),
            "set": (tmp_path / "s.mcap", *shipped_config, "--set", "rules.excess_response.delay_s=3.5"),
            "rotor": (tmp_path / "r.mcap", "--rotor", ROTOR)}
    with ThreadPoolExecutor(max_workers=len(runs)) as pool:
        alerts = dict(zip(runs, pool.map(lambda args: _offline_alerts(demo_log, *args), runs.values())))
    assert alerts["plain"] == live
    # the output is self-describing too: it replays alone to the same alerts
    assert _offline_alerts(tmp_path / "out.mcap", tmp_path / "again.mcap") == live
    # overrides: the shipped configuration (30 s delay) has no excess-response within 10 s; --set on top
    shipped = alerts["shipped"]
    assert len(shipped) < len(live) and not any("excess-response" in a for a in shipped)
    assert alerts["set"] == live
    assert alerts["rotor"] == live   # the same rotor: same map


def test_offline_with_no_flag_equals_live_on_a_30_s_demo_and_its_first_20_s(tmp_path):
    """Issue 9, "offline with no flags equals live on demo logs of 10, 20 and 30 s" (10 s: above).
    One 30 s demo run; its log whole through the console script, and the log as the monitor had
    written it after 20 s (the messages logged by then) through the same replay in process."""
    done = subprocess.run([str(BIN / "blower-monitor"), "demo", "--duration", "30", "--log-dir", str(tmp_path)],
                          capture_output=True, text=True, timeout=150, cwd=REPO)
    assert done.returncode == 0, done.stderr[-2000:]
    log, = sorted(tmp_path.glob("monitor-*.mcap"))
    live = _logged_alerts(log)
    assert len(live) >= 6
    # the console script replays the whole log while this process replays its first 20 s
    with ThreadPoolExecutor(max_workers=1) as pool:
        whole = pool.submit(_offline_alerts, log, tmp_path / "out.mcap")
        _check_first_20_s(log, live)
        assert whole.result() == live


def _check_first_20_s(log, live):
    """The log as the monitor had written it after 20 s (``live``: the whole log's alerts) replays, in
    process, to the alerts logged by then."""
    from monitor.comparator import Comparator
    from monitor.mcap_read import LogMessages, recover_log
    from replay.offline import replay_log, settings_for_log

    recovered = recover_log(log)
    messages = recovered.messages
    cut_ns = messages.log_times_ns[0] + 20 * 10**9
    first_20_s = LogMessages(m for m in messages if m.log_time_ns <= cut_ns)
    logged = canonical_alerts([m.data for m in first_20_s if m.topic == TOPIC_ALERT])
    assert 0 < len(logged) < len(live)
    settings = settings_for_log(recovered)
    replayed = replay_log(first_20_s, Comparator(settings.config, settings.maps), maps_by_hash=settings.maps_by_hash)
    assert canonical_alerts(replayed.alerts) == logged


def _old_layout_copy(src: Path, dst: Path) -> None:
    """The log as written before issue 9: fixed topic names, no channel metadata, no attachments,
    no config (built from the new file's messages with the project's own chunk writer)."""
    with open(src, "rb") as f, open(dst, "wb") as out:
        reader = make_reader(f)
        writer = McapChunkWriter(out)
        writer.start(library="blower-monitor")
        ids = {}
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            kind = channel.metadata["record"]
            if kind in (TOPIC_MAP, TOPIC_UNBALANCE):    # records that logs before issues 9 and 11 did not have
                continue
            if kind not in ids:
                sid = writer.register_schema(schema.name, schema.encoding, schema.data)
                ids[kind] = writer.register_channel(kind, "json", sid)
            writer.add_message(ids[kind], message.log_time, message.data, message.publish_time)
        writer.finish()


def test_an_old_layout_log_replays_with_rotor_and_without_it_names_what_to_pass(demo_log, tmp_path):
    old = tmp_path / "old.mcap"
    _old_layout_copy(demo_log, old)
    recovered = read_log(old)
    assert recovered.complete and not recovered.attachments and set(recovered.channels) <= {
        "/monitor/speed", "/monitor/accel", "/monitor/prediction", "/monitor/alert", "/monitor/status"}
    done = _replay(old, "--offline", "-o", tmp_path / "out.mcap")
    assert done.returncode == 2 and "Traceback" not in done.stderr
    line, = [ln for ln in done.stderr.splitlines() if ln.strip()]
    assert str(old) in line and "no map attachment" in line and "--rotor ROTOR or --map MAP" in line
    assert _offline_alerts(old, tmp_path / "r.mcap", "--rotor", ROTOR, "--set", "rules.excess_response.delay_s=3.5"
                           ) == _logged_alerts(demo_log)


# -- a live monitor with two assets, rejects and a map replacement ------------------------------------
def _predicted(rmap, sensor, speed_rpm, config):
    from monitor.rules.excess_response import balance_grade_scale
    return rmap.predict_acceleration_m_s2(sensor, speed_rpm, balance_grade_scale(
        config.rules.excess_response.balance_grade_mm_s, rmap))


def _phase(t0_ns, n, maps, config, factor_of):
    msgs = []
    for i in range(n):
        t = t0_ns + i * 10_000_000
        for asset, rmap in maps.items():
            msgs.append((f"blower/{asset}/speed", {"timestamp_ns": t, "speed_rpm": 6000.0}))
            for sensor in rmap.sensor_names:
                amp = factor_of(asset, sensor, i) * _predicted(rmap, sensor, 6000.0, config)
                msgs.append((f"blower/{asset}/accel/{sensor}",
                             {"timestamp_ns": t, "amplitude_m_s2": amp, "kind": "1x-peak", "phase_deg": 5.0}))
    return msgs


def test_two_assets_rejects_and_a_map_replacement_replay_to_the_live_alerts(tmp_path, endpoint):
    map_a, map_b = synthetic_map(), synthetic_map(asset="blower-b", sensors=("B1", "B2"))
    map_a2 = synthetic_map(zeta=(0.03, 0.02))   # the model process's replacement: other damping, other hash
    assert map_a2.content_hash != map_a.content_hash
    config = MonitorConfig().with_overrides(log_dir=str(tmp_path), status_period_s=0.3, zenoh={"listen": [endpoint]},
                                            rules={"excess_response": {"delay_s": 0.0}})
    service = MonitorService(config, maps={"air-blower": (map_a, "test"), "blower-b": (map_b, "test")})
    stop = threading.Event()
    thread = threading.Thread(target=service.run, args=(stop,), name="monitor-under-test")
    thread.start()
    t0 = time.time_ns() - 2_000_000_000
    try:
        assert wait_until(service.ready.is_set, 30.0)
        # and owns both assets: during its claim (``[fleet] claim_settle_s``) a monitor holds the
        # transitions and logs them when it takes over, so the replacement's clear was logged then,
        # not at the map record (CI, once)
        assert wait_until(lambda: service._fleet.roles() == {"air-blower": "owner", "blower-b": "owner"}, 10.0)
        # air-blower's DE-accel at 2x its prediction from sample 5: excess-response raised
        first = _phase(t0, 20, {"air-blower": map_a, "blower-b": map_b}, config,
                       lambda a, s, i: 2.0 if a == "air-blower" and s == "DE-accel" and i >= 5 else 1.0)
        bad = [("blower/blower-b/speed", {"timestamp_ns": t0, "speed_rpm": -5.0}),
               ("blower/blower-b/accel/B1", "not json"), ("blower/nobody/speed", {"timestamp_ns": t0, "speed_rpm": 1.0})]
        run_publisher(first[:30] + bad + first[30:], connect=[endpoint])
        assert wait_until(lambda: service.stats.received >= len(first) + len(bad), 15.0)
        # a replacement map arrives (as from the model process): it clears what the old map held
        service._control.put(("map", "air-blower", map_a2, "model process"))
        assert wait_until(lambda: service.stats.map_hashes["air-blower"][0] == map_a2.content_hash, 10.0)
        second = _phase(t0 + 300_000_000, 20, {"air-blower": map_a2, "blower-b": map_b}, config,
                        lambda a, s, i: 3.0 if a == "blower-b" and s == "B2" and i >= 10 else 1.0)
        run_publisher(second, connect=[endpoint])
        assert wait_until(lambda: service.stats.received >= len(first) + len(bad) + len(second), 15.0)
    finally:
        stop.set()
        thread.join(60)
    log, = service.stats.mcap_paths
    recovered = read_log(log)
    live = [m.data for m in recovered.topic(TOPIC_ALERT)]
    assert {(a["asset"], a["rule"], a["state"]) for a in live} >= {
        ("air-blower", "excess-response", "raised"), ("air-blower", "excess-response", "cleared"),
        ("blower-b", "excess-response", "raised")}
    maps_used = [(m.data["asset"], m.data["content_hash"]) for m in recovered.topic(TOPIC_MAP)]
    assert maps_used[-1] == ("air-blower", map_a2.content_hash) and len(maps_used) == 3
    replacement_ns = recovered.topic(TOPIC_MAP)[-1].log_time_ns
    assert [(a.data["rule"], a.data["state"]) for a in recovered.topic(TOPIC_ALERT)
            if a.log_time_ns == replacement_ns] == [("excess-response", "cleared")]   # cleared by the replacement
    assert recovered.topic(TOPIC_MAP)[-1].data["clears_alerts"] == 1
    assert {"blower/blower-b/rejected", "blower/rejected"} <= set(recovered.channels)
    assert sorted(n for n in recovered.attachments if n.startswith("map/")) == sorted(
        f"map/{m.asset}/{m.content_hash}.npz" for m in (map_a, map_b, map_a2))

    replayed = _offline_alerts(log, tmp_path / "out.mcap")
    assert replayed == canonical_alerts(live)
    # without the replacement (the first maps throughout) the alerts differ: the test can fail
    map_files = []
    for m in (map_a, map_b):
        map_files += ["--map", m.save(tmp_path / f"{m.asset}.npz")]
    assert _offline_alerts(log, tmp_path / "fixed.mcap", *map_files) != replayed


def test_rotor_files_are_attached_with_their_sha256_and_sequence_continues_across_rotation(tmp_path):
    rotor_bytes = ROTOR.read_bytes()
    with McapLog(tmp_path, max_bytes=2_000, flush_interval_s=1e-6, chunk_size=4096) as log:
        name = log.add_rotor_file(ROTOR)
        from monitor.events import SpeedSample
        for i in range(500):
            log.write_speed(SpeedSample("air-blower", 1_000 + i, float(i), 2_000 + i))
    assert name == f"rotor/air-blower/{hashlib.sha256(rotor_bytes).hexdigest()}.toml"
    assert len(log.paths) > 2
    sequences = []
    for path in log.paths:
        with open(path, "rb") as f:
            reader = make_reader(f, validate_crcs=True)
            assert [(a.name, a.data) for a in reader.iter_attachments()] == [(name, rotor_bytes)]
            sequences += [m.sequence for _s, _c, m in reader.iter_messages(log_time_order=False)]
    assert sequences == list(range(1, 501))   # no gap, no restart in a rotated file


def test_the_alerts_a_map_change_cleared_are_not_taken_for_timer_ticks():
    from monitor.events import SpeedSample
    from monitor.mcap_log import LogMessage
    from replay.offline import MapChange, Tick, items_from_log

    rmap = synthetic_map()
    record = {"asset": "air-blower", "timestamp_ns": 50, "content_hash": rmap.content_hash, "attachment": "x"}
    sample = LogMessage(TOPIC_SPEED, 90, 80, {"asset": "air-blower", "timestamp_ns": 80, "speed_rpm": 1.0,
                                              "receive_ns": 90})

    def items(clears):
        messages = [LogMessage(TOPIC_MAP, 50, 50, dict(record, clears_alerts=clears)),
                    LogMessage(TOPIC_ALERT, 50, 40, {}), sample]
        return [type(i) for i in items_from_log(messages, maps_by_hash={rmap.content_hash: rmap})]

    assert items(1) == [MapChange, SpeedSample]
    assert items(0) == [MapChange, Tick, SpeedSample]


def test_a_log_whose_config_does_not_validate_is_a_one_line_error_naming_the_key(tmp_path):
    from monitor.events import SpeedSample

    rmap = synthetic_map()
    with McapLog(tmp_path) as log:
        log.add_metadata("config", {"format": "json", "data": '{"rules": {"excess_response": {"delay_s": -1}}}'})
        log.write_map(rmap.asset, rmap, "test", 1_000)
        log.write_speed(SpeedSample(rmap.asset, 1_000, 6000.0, 2_000))
    done = _replay(log.path, "--offline", "-o", tmp_path / "out.mcap")
    assert done.returncode == 2 and "Traceback" not in done.stderr
    line, = [ln for ln in done.stderr.splitlines() if ln.strip()]
    assert str(log.path) in line and "'config'" in line and "rules.excess_response.delay_s" in line
    assert "--config FILE" in line
