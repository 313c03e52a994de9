"""Offline replay: every scenario raises exactly its designed alerts, and a log replays like its events.

The comparator and its thresholds are the monitor's own (``monitor/monitor.toml`` defaults); the
maps are the reference rotor's (``model.compute_response_map``) and an independent two-SDOF map.
"""

from __future__ import annotations

import subprocess
import sys
from collections import Counter
from pathlib import Path

import pytest
from mcap.reader import make_reader

import model
from model.api684 import required_separation_margin_pct
from monitor.comparator import Comparator
from monitor.config import default_config_path, load_config
from monitor.events import SpeedSample
from monitor.mcap_log import TOPIC_ACCEL, TOPIC_ALERT, TOPIC_PREDICTION, TOPIC_SPEED, read_log
from monitor.rules.excess_response import balance_grade_scale
from monitor.mcap_read import recover_log
from replay.mcap_out import mcap_output
from replay.offline import Tick, canonical_alerts, items_from_log, replay_items, replay_log
from replay.simulate import SCENARIOS, build_scenario, simulate
from replay_helpers import synthetic_map

REPO = Path(__file__).resolve().parents[1]
ROTOR = REPO / "model" / "rotors" / "air_blower.toml"
START_NS = 1_700_000_000_000_000_000


@pytest.fixture(scope="module")
def config():
    return load_config(default_config_path())


@pytest.fixture(scope="module")
def maps():
    return {"reference": model.compute_response_map(model.load_rotor(ROTOR)), "synthetic": synthetic_map()}


def _run(scenario_name, rmap, config, seed, **knobs):
    sc = build_scenario(scenario_name, rmap, **knobs)
    scale = balance_grade_scale(config.rules.excess_response.balance_grade_mm_s, rmap)
    events = simulate(sc, rmap, unbalance_scale=scale, start_ns=START_NS, seed=seed)
    result = replay_items(events, Comparator(config, {rmap.asset: rmap}))
    return sc, events, result


@pytest.mark.parametrize("map_name", ["reference", "synthetic"])
@pytest.mark.parametrize("scenario_name", sorted(SCENARIOS))
def test_scenario_raises_exactly_its_designed_alerts(scenario_name, map_name, maps, config):
    rmap = maps[map_name]
    for seed in (1, 2):
        sc, _events, result = _run(scenario_name, rmap, config, seed)
        got = Counter((a.rule, a.state, a.sensor) for a in result.alerts)
        assert got == Counter(a.key() for a in sc.expected_alerts), (seed, [a.message for a in result.alerts])
        assert result.samples > 0 and result.predictions > 0


def test_designed_alerts_happen_when_the_scenario_says(maps, config):
    """The dwell alert comes one dwell time after entering the band; excess-response one delay after
    the unbalance ratio crossed the threshold; stale-data one timeout after the dropout starts."""
    rmap = maps["reference"]
    rules = config.rules
    sc, events, r = _run("dwell", rmap, config, 1)
    (raised,) = [a for a in r.alerts if a.rule == "critical-speed-proximity" and a.state == "raised"]
    # API 684 margin of the current speed from Nc1 (standards.md), below the required margin: inside
    nc1, af1 = rmap.critical_speeds_rpm[0], rmap.amplification_factors[0]
    # (the side's formula: below Nc the critical is above the operating speed)
    def required(speed_rpm):
        return required_separation_margin_pct(af1, critical_below_operating=speed_rpm > nc1)

    t_enter = min((e.timestamp_ns - START_NS) / 1e9 for e in events
                  if isinstance(e, SpeedSample) and 100 * abs(e.speed_rpm - nc1) / e.speed_rpm < required(e.speed_rpm))
    assert (raised.timestamp_ns - START_NS) / 1e9 - rules.critical_speed_proximity.dwell_s == pytest.approx(t_enter, abs=0.15)

    sc, _, r = _run("unbalance-growth", rmap, config, 1)
    threshold = rules.excess_response.threshold_ratio
    (t0, u0), (t1, u1) = sc.unbalance_knots
    sigma = sc.noise.amplitude_sigma_rel

    def t_at(ratio):
        return t0 + (ratio - u0) / (u1 - u0) * (t1 - t0)

    # the noisy ratio first exceeds the threshold somewhere between -3 and +4 sigma of it, and the
    # delay restarts at every dip below it
    assert len(r.alerts) == 2
    for a in r.alerts:
        t = (a.timestamp_ns - START_NS) / 1e9 - rules.excess_response.delay_s
        assert t_at(threshold * (1 - 3 * sigma)) < t < t_at(threshold * (1 + 4 * sigma))

    sc, _, r = _run("sensor-dropout", rmap, config, 1)
    raised, cleared = sorted(r.alerts, key=lambda a: a.timestamp_ns)
    d = sc.dropouts[0]
    # stale-data is judged on receive times and stamped on the asset's timeline: receive time minus
    # the speed stream's learned offset, which is the simulated latency (the same for every sample)
    period_s = 1.0 / sc.sample_rate_hz
    assert (raised.timestamp_ns - START_NS) / 1e9 == pytest.approx(
        d.start_s - period_s + rules.stale_data.vibration_timeout_s, abs=1e-6)
    assert (cleared.timestamp_ns - START_NS) / 1e9 == pytest.approx(d.end_s, abs=1e-6)


def test_a_passage_dwelt_too_long_becomes_a_proximity_alert(maps, config):
    """The same run-up slowed so much that the band of the second critical takes longer than the dwell
    time: the monitor must then raise proximity (a negative control of the run-up scenario)."""
    rmap = maps["reference"]
    sc, _, r = _run("run-up", rmap, config, 1, run_up_s=400.0, steady_s=5.0)
    rules = Counter(a.rule for a in r.alerts)
    assert rules["critical-speed-proximity"] >= 1


def test_log_file_replays_like_its_events(maps, config, tmp_path):
    rmap = maps["reference"]
    sc, events, direct = _run("sensor-dropout", rmap, config, 3)
    path = tmp_path / "sim.mcap"
    with mcap_output(path) as out:
        for e in events:
            out.write_sample(e)
    recovered = recover_log(path)
    assert recovered.complete
    from_log = replay_log(recovered.messages, Comparator(config, {rmap.asset: rmap}))
    assert from_log.samples == len(events)
    assert canonical_alerts(from_log.alerts) == canonical_alerts(direct.alerts)


def test_offline_output_holds_samples_predictions_and_alerts(maps, config, tmp_path):
    rmap = maps["reference"]
    _sc, events, _ = _run("demo", rmap, config, 4)
    src = tmp_path / "src.mcap"
    with mcap_output(src) as out:
        for e in events:
            out.write_sample(e)
    dst = tmp_path / "dst.mcap"
    with mcap_output(dst) as out:
        result = replay_log(recover_log(src).messages, Comparator(config, {rmap.asset: rmap}), out)
    back = read_log(dst)          # the monitor's own reader
    assert back.complete
    counts = back.counts()
    assert counts[TOPIC_SPEED] + counts[TOPIC_ACCEL] == len(events)
    assert counts[TOPIC_PREDICTION] == result.predictions
    assert canonical_alerts([m.data for m in back.topic(TOPIC_ALERT)]) == canonical_alerts(result.alerts)
    # and a second offline pass over the output gives the same alerts again
    again = replay_log(recover_log(dst).messages, Comparator(config, {rmap.asset: rmap}))
    assert canonical_alerts(again.alerts) == canonical_alerts(result.alerts)


def test_ticks_are_taken_from_alert_records_no_sample_explains():
    from monitor.events import SpeedSample
    from monitor.mcap_log import LogMessage

    s1 = SpeedSample("a", 1, 100.0, 10)
    s2 = SpeedSample("a", 2, 100.0, 20)
    speed = lambda s: LogMessage(TOPIC_SPEED, s.receive_ns, s.timestamp_ns,
                                 {"asset": "a", "timestamp_ns": s.timestamp_ns, "receive_ns": s.receive_ns,
                                  "speed_rpm": s.speed_rpm})
    alert = lambda t: LogMessage(TOPIC_ALERT, t, t, {})
    items = list(items_from_log([speed(s1), alert(15), alert(15), alert(20), speed(s2), alert(30)]))
    assert items == [s1, Tick(15), s2, Tick(30)]


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "replay.cli", *map(str, args)], cwd=cwd, capture_output=True,
                          text=True, timeout=120, env=_env())


def _env():
    import os

    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def test_cli_simulate_to_file_then_offline(tmp_path):
    sim = tmp_path / "sim.mcap"
    r = _cli("simulate", ROTOR, "--scenario", "sensor-dropout", "--seed", "5", "-o", sim, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "designed alerts: stale-data raised NDE-accel, stale-data cleared NDE-accel" in r.stderr
    out = tmp_path / "off.mcap"
    r = _cli(sim, "--offline", "--rotor", ROTOR, "-o", out, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stdout.count("stale-data") == 2 and "NDE-accel" in r.stdout
    alerts = [m.data for m in read_log(out).topic(TOPIC_ALERT)]
    assert [(a["rule"], a["state"], a["sensor"]) for a in alerts] == [
        ("stale-data", "raised", "NDE-accel"), ("stale-data", "cleared", "NDE-accel")]
    # without --rotor the rotor file named in the simulated log's metadata is used
    r = _cli(sim, "--offline", "-o", tmp_path / "off2.mcap", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stdout == _cli(sim, "--offline", "--rotor", ROTOR, "-o", tmp_path / "off3.mcap", cwd=tmp_path).stdout


def test_cli_offline_truncated_log_replays_the_intact_part(tmp_path):
    sim = tmp_path / "sim.mcap"
    assert _cli("simulate", ROTOR, "--scenario", "run-up", "-o", sim, cwd=tmp_path).returncode == 0
    cut = tmp_path / "cut.mcap"
    data = sim.read_bytes()
    with open(sim, "rb") as f:     # the log starts with its attachments (rotor file, map): cut among the chunks
        first_chunk = make_reader(f).get_summary().chunk_indexes[0].chunk_start_offset
    cut.write_bytes(data[: first_chunk + (len(data) - first_chunk) // 2])
    r = _cli(cut, "--offline", "--rotor", ROTOR, "-o", tmp_path / "o.mcap", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "no footer" in r.stderr and "messages recovered" in r.stderr
    full = len(recover_log(sim).messages)
    part = read_log(tmp_path / "o.mcap").counts()
    assert 0 < part[TOPIC_SPEED] + part[TOPIC_ACCEL] < full


def test_cli_exit_codes_for_unreadable_inputs(tmp_path):
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap file at all" * 10)
    r = _cli(junk, "--offline", "--rotor", ROTOR, "-o", tmp_path / "o.mcap", cwd=tmp_path)
    assert r.returncode == 2 and "not an MCAP file" in r.stderr
    r = _cli(tmp_path / "missing.mcap", "--offline", "-o", tmp_path / "o.mcap", cwd=tmp_path)
    assert r.returncode == 2 and "missing.mcap: no such file" in r.stderr
    r = _cli("simulate", ROTOR, "--scenario", "nope", cwd=tmp_path)
    assert r.returncode == 2 and "invalid choice" in r.stderr
    sim = tmp_path / "sim.mcap"
    assert _cli("simulate", ROTOR, "--scenario", "coast-down", "--set", "coast_s=5", "--set", "steady_s=1",
                "-o", sim, cwd=tmp_path).returncode == 0
    r = _cli(sim, "--offline", "--map", tmp_path / "no-such.map", "-o", tmp_path / "o.mcap", cwd=tmp_path)
    assert r.returncode == 2 and "no-such.map" in r.stderr
