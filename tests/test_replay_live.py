"""Live replay: a log re-published on real Zenoh (loopback, scouting off, free ports) into the real
monitor service raises the same alerts as the original run, and an offline replay of each live log
reproduces its alerts exactly.

Topology: the replay CLI (its own process) listens on a free port and waits for subscribers; the
monitor connects to it. So the monitor's first sample arrives within milliseconds of its start and
no ``stale-data ... since monitor start`` depends on process start-up times.
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import threading
import time
from collections import Counter
from dataclasses import replace
from pathlib import Path

import pytest
from mcap.reader import make_reader

import model
from monitor.comparator import Comparator
from monitor.config import default_config_path, load_config
from monitor.mcap_log import TOPIC_ACCEL, TOPIC_ALERT, TOPIC_REJECTED, TOPIC_SPEED
from monitor.rules.excess_response import balance_grade_scale
from monitor.service import MonitorService
from monitor.zenoh_session import SessionSettings
from monitor.mcap_read import recover_log
from replay.mcap_out import mcap_output
from replay.offline import canonical_alerts, replay_log
from replay.simulate import Dropout, ExpectedAlert, build_scenario, simulate
from replay_helpers import free_port

REPO = Path(__file__).resolve().parents[1]
ROTOR = REPO / "model" / "rotors" / "air_blower.toml"
#: Wait after the replay ended, longer than the stale timeout so the monitor's timer fires
TAIL_S = 1.2


def _env():
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    return env


@pytest.fixture(scope="module")
def rmap():
    return model.compute_response_map(model.load_rotor(ROTOR))


@pytest.fixture(scope="module")
def config():
    # delays and timeouts shortened so that one run takes seconds; chosen off the 0.1 s sample grid
    # so that a few ms of delivery jitter cannot move a deadline across a sample
    base = load_config(default_config_path())
    return base.with_overrides(
        status_period_s=0.5,
        rerun={"enabled": False},
        mcap={"flush_interval_s": 0.2},
        rules={"excess_response": {"delay_s": 0.55}, "stale_data": {"speed_timeout_s": 0.65, "vibration_timeout_s": 0.65}},
    )


@pytest.fixture(scope="module")
def scenario(rmap):
    demo = build_scenario("demo", rmap, duration_s=4.0)
    return replace(demo, dropouts=(Dropout("NDE-accel", 3.0, 3.9),),
                   expected_alerts=demo.expected_alerts + (ExpectedAlert("stale-data", "raised", "NDE-accel"),
                                                           ExpectedAlert("stale-data", "cleared", "NDE-accel")))


def _wait_listening(port: int, proc: subprocess.Popen, timeout_s: float = 20.0) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise AssertionError(f"replay exited early: {proc.communicate()}")
        with socket.socket() as s:
            s.settimeout(0.2)
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.05)
    raise AssertionError(f"replay did not listen on {port} within {timeout_s} s")


def _live_run(log_path: Path, config, rmap, log_dir: Path, *extra_args: str):
    """Replay ``log_path`` with the CLI into a fresh monitor; returns (stats, monitor log, CLI stderr)."""
    port = free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    proc = subprocess.Popen([sys.executable, "-m", "replay.cli", str(log_path), "--listen", endpoint, "--wait", "20",
                             "--no-progress", *extra_args], cwd=log_dir, env=_env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    stop = threading.Event()
    try:
        _wait_listening(port, proc)
        service = MonitorService(config.with_overrides(log_dir=str(log_dir)), maps={rmap.asset: (rmap, "test")},
                                 session_settings=SessionSettings(connect=(endpoint,), role="listen"))
        result = {}
        thread = threading.Thread(target=lambda: result.setdefault("stats", service.run(stop)))
        thread.start()
        _out, err = proc.communicate(timeout=60)
        assert proc.returncode == 0, err
        time.sleep(TAIL_S)
    finally:
        stop.set()
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    thread.join(timeout=30)
    assert not thread.is_alive()
    (path,) = result["stats"].mcap_paths
    return result["stats"], Path(path), err


def _rules(alerts):
    return Counter((a["rule"], a["state"], a["sensor"], a["severity"]) for a in alerts)


@pytest.fixture(scope="module")
def original_run(tmp_path_factory, rmap, config, scenario):
    """The 'plant' recording (simulated samples written to MCAP) replayed live into monitor A."""
    tmp = tmp_path_factory.mktemp("live-a")
    scale = balance_grade_scale(config.rules.excess_response.balance_grade_mm_s, rmap)
    samples = simulate(scenario, rmap, unbalance_scale=scale, start_ns=time.time_ns(), seed=11)
    plant = tmp / "plant.mcap"
    with mcap_output(plant) as out:
        for s in samples:
            out.write_sample(s)
    stats, log_a, err = _live_run(plant, config, rmap, tmp)
    return samples, stats, log_a, err


def test_live_monitor_receives_every_sample_and_raises_the_designed_alerts(original_run, scenario):
    samples, stats, log_a, err = original_run
    assert f"published {len(samples)} samples" in err
    rec = recover_log(log_a)
    assert rec.complete
    counts = Counter(m.topic for m in rec.messages)
    assert counts[TOPIC_SPEED] + counts[TOPIC_ACCEL] == len(samples) and counts[TOPIC_REJECTED] == 0
    assert stats.queue_overflow == 0
    alerts = [m.data for m in rec.messages if m.topic == TOPIC_ALERT]
    got = Counter((a["rule"], a["state"], a["sensor"]) for a in alerts)
    # designed alerts, plus every stream going stale once the replay has ended (timer-fired ticks)
    expected = Counter(a.key() for a in scenario.expected_alerts)
    expected.update([("stale-data", "raised", None), ("stale-data", "raised", "NDE-accel"),
                     ("stale-data", "raised", "DE-accel")])
    assert got == expected


def test_offline_replay_of_a_live_log_equals_its_live_alerts(original_run, rmap, config):
    _samples, _stats, log_a, _err = original_run
    rec = recover_log(log_a)
    live = [m.data for m in rec.messages if m.topic == TOPIC_ALERT]
    offline = replay_log(rec.messages, Comparator(config, {rmap.asset: rmap}))
    assert len(live) >= 10
    assert canonical_alerts(offline.alerts) == canonical_alerts(live)   # timestamps and values included


def test_replay_of_a_monitor_log_into_a_live_monitor_raises_the_same_alerts(original_run, rmap, config, tmp_path):
    samples, _stats, log_a, _err = original_run
    rec_a = recover_log(log_a)
    stats_b, log_b, err = _live_run(log_a, config, rmap, tmp_path)
    rec_b = recover_log(log_b)
    counts = Counter(m.topic for m in rec_b.messages)
    assert counts[TOPIC_SPEED] + counts[TOPIC_ACCEL] == len(samples)
    alerts_a = [m.data for m in rec_a.messages if m.topic == TOPIC_ALERT]
    alerts_b = [m.data for m in rec_b.messages if m.topic == TOPIC_ALERT]
    assert _rules(alerts_b) == _rules(alerts_a)
    # and the second live run is reproduced exactly offline too
    offline_b = replay_log(rec_b.messages, Comparator(config, {rmap.asset: rmap}))
    assert canonical_alerts(offline_b.alerts) == canonical_alerts(alerts_b)


def test_replay_of_a_truncated_monitor_log_publishes_the_intact_part(original_run, rmap, config, tmp_path):
    _samples, _stats, log_a, _err = original_run
    data = log_a.read_bytes()
    cut = tmp_path / "cut.mcap"
    # half of the data section: the map attachment (~250 kB) sits before the first chunk
    with open(log_a, "rb") as f:
        first_chunk = min(c.chunk_start_offset for c in make_reader(f).get_summary().chunk_indexes)
    cut.write_bytes(data[: (first_chunk + len(data)) // 2])
    intact = recover_log(cut)
    n_intact = sum(1 for m in intact.messages if m.topic in (TOPIC_SPEED, TOPIC_ACCEL))
    assert 0 < n_intact
    _stats_c, log_c, err = _live_run(cut, config, rmap, tmp_path, "--max")
    assert "no footer" in err and f"published {n_intact} samples" in err
    counts = Counter(m.topic for m in recover_log(log_c).messages)
    assert counts[TOPIC_SPEED] + counts[TOPIC_ACCEL] == n_intact


def test_replay_without_subscriber_fails_clearly(original_run, tmp_path):
    _samples, _stats, log_a, _err = original_run
    r = subprocess.run([sys.executable, "-m", "replay.cli", str(log_a), "--listen", f"tcp/127.0.0.1:{free_port()}",
                        "--wait", "0.5", "--no-progress"], cwd=tmp_path, env=_env(), capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 1 and "no subscriber matched within 0.5 s" in r.stderr


def test_published_payloads_are_valid_wire_samples_for_the_monitor(rmap):
    """What replay puts on the wire parses, under the monitor's own validator, back to the sample."""
    from monitor.events import AccelSample, SpeedSample
    from monitor.payloads import asset_infos, parse_sample
    from replay.live import sample_key, sample_payload

    infos = asset_infos({rmap.asset: rmap})
    samples = [SpeedSample(rmap.asset, 1_000, 6000.5, 2_000),
               AccelSample(rmap.asset, "DE-accel", 1_000, 0.75, "1x-peak", 2_000, -12.5),
               AccelSample(rmap.asset, "NDE-accel", 1_000, 0.5, "overall-rms", 2_000, None)]
    for s in samples:
        back = parse_sample(sample_key("blower", s), sample_payload(s, s.timestamp_ns), s.receive_ns, infos)
        assert back == s
