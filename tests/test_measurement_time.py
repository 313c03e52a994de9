"""Rules run on measurement time (interfaces.md, "Time: rules run on measurement time"; monitor.clock).

The comparator is fed samples with receive times chosen here (no sleeping): the same samples must
give the same alerts whether they arrive in real time, 5x faster or in one buffered burst; a wild
timestamp is rejected without locking out its stream; a gateway clock 1 h behind is still monitored
and meets the right speed; a lasting clock step is taken after ``clock.STEP_SAMPLES`` samples and
reported. The last test does it over real Zenoh: ``blower-replay LOG --max --keep-timestamps`` into
a live monitor gives the alerts of the original run.
"""

from __future__ import annotations

import json
import logging
from dataclasses import replace

import pytest

from monitor.clock import (OUTLIER_REASON, REORDER_WINDOW_NS, SHIFT_EVIDENCE_NS, STEP_SAMPLES, StreamClock,
                           ACCEPTED, OUTLIER, STEPPED)
from monitor.comparator import Comparator
from monitor.events import AccelSample, SpeedSample
from monitor.payloads import SampleValidator, asset_infos, sample_payload
from monitor.rules.excess_response import balance_grade_scale
from replay.offline import canonical_alerts
from tests.comparator_helpers import ASSET, SENSORS, T0, config, ns, two_peak_map

MS = 1_000_000
LATENCY_NS = 2 * MS        # transport delay of a sample sent in real time


def plant(segments, rmap, cfg, period_s=0.1, accel_lag_ns=MS):
    """Samples ``[speed, NDE, DE]`` every period for ``segments`` [(t_from, t_to, speed_rpm or f(t), ratio)]:
    1X amplitudes at ``ratio`` x the comparator's own prediction (balance-grade scale).
    ``receive_ns`` is left 0: the tests choose it."""
    scale = balance_grade_scale(cfg.rules.excess_response.balance_grade_mm_s, rmap)
    out = []
    for t_from, t_to, speed, ratio in segments:
        for i in range(round((t_to - t_from) / period_s)):
            t = t_from + i * period_s
            rpm = speed(t) if callable(speed) else speed
            out.append(SpeedSample(ASSET, ns(t), rpm, 0))
            for sensor in SENSORS:
                amp = ratio * rmap.predict_acceleration_m_s2(sensor, rpm, scale)
                out.append(AccelSample(ASSET, sensor, ns(t) + accel_lag_ns, amp, "1x-peak", 0))
    return out


def received(samples, receive_of):
    """The samples with ``receive_ns = receive_of(k, sample)``, in receive order (stable)."""
    out = [replace(s, receive_ns=receive_of(k, s)) for k, s in enumerate(samples)]
    return sorted(out, key=lambda s: s.receive_ns)


def run(samples, cfg, rmap, tick_period_s=0.2, ticks_from_ns=None):
    """Feed the comparator in receive order, ticking every ``tick_period_s`` of the monitor's clock
    as the live worker does; returns (alerts, predictions, rejections, comparator)."""
    comparator = Comparator(cfg, {ASSET: rmap})
    alerts, predictions, rejections = [], [], []
    next_tick = samples[0].receive_ns if ticks_from_ns is None else ticks_from_ns
    for s in samples:
        while next_tick <= s.receive_ns:
            alerts += comparator.tick(next_tick)
            next_tick += round(tick_period_s * 1e9)
        ev = comparator.evaluate(s, s.receive_ns)
        alerts += ev.alerts
        if ev.prediction is not None:
            predictions.append(ev.prediction)
        if ev.rejection is not None:
            rejections.append(ev.rejection)
    return alerts, predictions, rejections, comparator


def without(alerts, rule):
    return [a for a in alerts if a.rule != rule]


def real_time(k, s):
    return s.timestamp_ns + LATENCY_NS


# -- a buffered burst --------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def rmap():
    return two_peak_map()


DWELL_CFG = config(critical_speed_proximity={"dwell_s": 10.0})


def test_a_buffered_burst_that_arrives_first_gives_exactly_the_alerts_of_real_time(rmap):
    """14 s at 2165 rpm (inside Nc1 = 2167 rpm's band, dwell 10 s) buffered by the gateway and sent
    in one go when the monitor starts, then real time: the alerts of the same samples in real time,
    timestamps and values included (before: no proximity alert, the 14 s had one receive time)."""
    samples = plant([(0.0, 14.0, 2165.0, 1.0), (14.0, 20.0, 6000.0, 1.0)], rmap, DWELL_CFG)
    live, *_ = run(received(samples, real_time), DWELL_CFG, rmap)
    burst_rx = ns(14.0)

    def buffered(k, s):   # one burst, in order, a microsecond apart; then real time
        return burst_rx + k * 1000 if s.timestamp_ns < ns(14.0) else s.timestamp_ns + LATENCY_NS

    burst, *_ = run(received(samples, buffered), DWELL_CFG, rmap)
    assert canonical_alerts(burst) == canonical_alerts(live)
    raised = [a for a in live if a.rule == "critical-speed-proximity" and a.state == "raised"]
    assert [a.timestamp_ns for a in raised] == [ns(10.0)]          # on measurement time: 10 s after entry
    assert not [a for a in live if a.rule == "stale-data"]


def test_a_burst_after_a_silence_differs_from_real_time_only_in_stale_data(rmap):
    """Real time, then 14 s buffered and sent at once, then real time: every rule but stale-data
    gives the real-time alerts; stale-data (the monitor's clock) reports the silence of each stream,
    raised 5 s after its last sample and cleared when the burst arrives, stamped on the timeline."""
    samples = plant([(-6.0, 0.0, 6000.0, 1.0), (0.0, 14.0, 2165.0, 1.0), (14.0, 20.0, 6000.0, 1.0)], rmap, DWELL_CFG)
    live, *_ = run(received(samples, real_time), DWELL_CFG, rmap)

    def buffered(k, s):
        if 0 <= s.timestamp_ns - ns(0.0) < ns(14.0) - ns(0.0):
            return ns(14.0) + k
        return s.timestamp_ns + LATENCY_NS

    burst, *_ = run(received(samples, buffered), DWELL_CFG, rmap)
    assert canonical_alerts(without(burst, "stale-data")) == canonical_alerts(live)
    stale = [a for a in burst if a.rule == "stale-data"]
    timeout_s = DWELL_CFG.rules.stale_data.speed_timeout_s
    assert sorted((a.sensor or "speed", a.state) for a in stale) == sorted(
        (s, state) for s in ("speed", *SENSORS) for state in ("raised", "cleared"))
    # the speed's offset is the real-time latency: timeline = receive time - 2 ms
    speed_raised = next(a for a in stale if a.sensor is None and a.state == "raised")
    assert speed_raised.timestamp_ns == ns(-0.1) + round(timeout_s * 1e9)
    speed_cleared = next(a for a in stale if a.sensor is None and a.state == "cleared")
    assert ns(14.0) - LATENCY_NS <= speed_cleared.timestamp_ns < ns(14.0)


def test_samples_sent_five_times_faster_with_true_timestamps_raise_what_real_time_raises(rmap):
    """60 s at 5x the predicted 1X, then a 120 s dwell at 0.985 x Nc2, sent at 5x real time after
    the fact (before: no excess-response and no proximity alert, durations were compressed)."""
    cfg = config()
    nc2 = float(rmap.critical_speeds_rpm[1])
    samples = plant([(0.0, 60.0, 6000.0, 5.0), (60.0, 70.0, 6000.0, 1.0), (70.0, 190.0, 0.985 * nc2, 1.0),
                     (190.0, 195.0, 6000.0, 1.0)], rmap, cfg)
    live, *_ = run(received(samples, real_time), cfg, rmap)
    sent_at = ns(200.0)      # after the whole record: the timestamps are in the past, as for a backfill

    def fast(k, s):
        return sent_at + (s.timestamp_ns - T0) // 5

    fast_alerts, _, rejections, comparator = run(received(samples, fast), cfg, rmap)
    assert rejections == []
    assert canonical_alerts(fast_alerts) == canonical_alerts(live)
    rules = {(a.rule, a.state) for a in live}
    assert {("excess-response", "raised"), ("excess-response", "cleared"),
            ("critical-speed-proximity", "raised"), ("critical-speed-proximity", "cleared")} <= rules
    excess = next(a for a in live if a.rule == "excess-response" and a.state == "raised")
    assert excess.timestamp_ns <= ns(cfg.rules.excess_response.delay_s + 0.2)
    dwell = next(a for a in live if a.rule == "critical-speed-proximity" and a.state == "raised")
    assert ns(70.0 + cfg.rules.critical_speed_proximity.dwell_s) <= dwell.timestamp_ns <= ns(100.2)
    clocks = comparator.status(ASSET, fast_alerts[-1].timestamp_ns)["clocks"]
    assert all(c["shift_s"] == 0.0 and c["outliers"] == 0 and c["steps"] == 0 for c in clocks.values())


# -- wild timestamps, clocks behind, clock steps ------------------------------------------------------------
def test_one_timestamp_9_5_s_ahead_is_an_outlier_and_does_not_lock_out_its_stream(rmap):
    """100 Hz 1X stream, speed at 10 Hz, through the validator and the comparator as in the live worker:
    the sample 9.5 s ahead passes the validator (10 s future limit) and is rejected by its stream's
    clock; every later sample is compared (before: the next 917 were rejected as timestamp-backwards)."""
    cfg = config()
    infos = asset_infos({ASSET: rmap})
    validator = SampleValidator(infos)
    comparator = Comparator(cfg, {ASSET: rmap})
    scale = balance_grade_scale(cfg.rules.excess_response.balance_grade_mm_s, rmap)
    amp = rmap.predict_acceleration_m_s2("DE-accel", 6000.0, scale)
    wild_at = ns(5.0)
    predicted_after, n_after, rejections, alerts = 0, 0, [], []
    for i in range(2000):                          # 20 s
        t = ns(0.0) + i * 10 * MS
        msgs = []
        if i % 10 == 0:
            msgs.append((f"blower/{ASSET}/speed", {"timestamp_ns": t, "speed_rpm": 6000.0}))
        ts = t + 9_500 * MS if t == wild_at else t
        msgs.append((f"blower/{ASSET}/accel/DE-accel", {"timestamp_ns": ts, "amplitude_m_s2": amp}))
        for key, payload in msgs:
            rx = t + LATENCY_NS
            ev = comparator.evaluate(validator.parse(key, json.dumps(payload).encode(), rx), rx)
            alerts += ev.alerts
            if ev.rejection is not None:
                rejections.append(ev.rejection)
            elif "accel" in key and t > wild_at:
                n_after += 1
                predicted_after += ev.prediction is not None
    (rej,) = rejections
    assert rej.reason == OUTLIER_REASON and "9.5 s later than the DE-accel stream's clock allows" in rej.detail
    assert n_after == 1499 and predicted_after == n_after
    status = comparator.status(ASSET, ns(20.0))
    assert status["rejected"] == {OUTLIER_REASON: 1}
    assert status["clocks"]["DE-accel"]["outliers"] == 1 and status["clocks"]["DE-accel"]["steps"] == 0
    assert status["clocks"]["DE-accel"]["offset_s"] == pytest.approx(LATENCY_NS / 1e9)
    faults = [(a.state, a.sensor) for a in alerts if a.rule == "sensor-fault"]
    assert faults == [("raised", "DE-accel"), ("cleared", "DE-accel")]   # a clock fault, then good samples


def run_up(t_s):
    return min(6000.0, 1000.0 + 100.0 * t_s)


def test_a_gateway_one_hour_behind_is_monitored_and_meets_the_right_speed(rmap, caplog):
    """Speed from a synchronised control system; both accelerometers from a gateway whose clock runs
    1 h behind; a run-up, so a 1X sample that met a speed of another moment would be mispredicted.
    After SHIFT_EVIDENCE_NS of receive time and STEP_SAMPLES samples the stream is shifted by +3600 s
    and every 1X sample meets the speed measured with it (ratio 1); status shows the shift (before:
    5 983 of 6 223 samples lost)."""
    cfg = config()
    behind_ns = 3600 * 10**9
    samples = plant([(0.0, 60.0, run_up, 1.0)], rmap, cfg)
    gateway = [s if type(s) is SpeedSample else replace(s, timestamp_ns=s.timestamp_ns - behind_ns) for s in samples]

    def rx(k, s):     # sent in real time: the true measurement time + latency
        return (s.timestamp_ns + (0 if type(s) is SpeedSample else behind_ns)) + LATENCY_NS

    with caplog.at_level(logging.WARNING, logger="monitor.comparator"):
        alerts, predictions, rejections, comparator = run(received(gateway, rx), cfg, rmap)
    n_1x = sum(1 for s in gateway if type(s) is AccelSample)
    assert rejections == []
    # the samples before the shift was established meet no speed; bounded by the evidence needed
    per_sensor = 10 * SHIFT_EVIDENCE_NS / 1e9 + STEP_SAMPLES
    assert n_1x - 2 * (per_sensor + 1) <= len(predictions) < n_1x
    assert all(p.ratio == pytest.approx(1.0, rel=1e-9) for p in predictions)
    assert not [a for a in alerts if a.rule in ("excess-response", "stale-data", "sensor-fault")]
    clocks = comparator.status(ASSET, ns(60.0))["clocks"]
    for sensor in SENSORS:
        assert clocks[sensor]["shift_s"] == pytest.approx(3600.0, abs=0.01)
        assert clocks[sensor]["shift_changes"] == 1
        assert clocks[sensor]["offset_s"] == pytest.approx(3600.0 + LATENCY_NS / 1e9, abs=1e-6)
    assert clocks["speed"]["shift_s"] == 0.0
    assert sum("shifted by +3600" in r.getMessage() for r in caplog.records) == 2


@pytest.mark.parametrize("step_s", [-30.0, 5.0])
def test_a_lasting_clock_step_is_taken_after_step_samples_and_reported(rmap, caplog, step_s):
    """The DE gateway's clock is corrected by ``step_s`` at 20 s (back 30 s; forward 5 s, within the
    validator's future limit): STEP_SAMPLES - 1 samples are outliers, the next one completes the step,
    and the stream stays continuous on the timeline (its 1X samples meet the right speed again)."""
    cfg = config()
    samples = plant([(0.0, 40.0, run_up, 1.0)], rmap, cfg)
    step_ns = round(step_s * 1e9)
    moved = [replace(s, timestamp_ns=s.timestamp_ns + step_ns)
             if type(s) is AccelSample and s.sensor == "DE-accel" and s.timestamp_ns >= ns(20.0) else s for s in samples]

    def rx(k, s):
        true_ns = s.timestamp_ns - (step_ns if s is not samples[k] else 0)
        return true_ns + LATENCY_NS

    with caplog.at_level(logging.WARNING, logger="monitor.comparator"):
        alerts, predictions, rejections, comparator = run(received(moved, rx), cfg, rmap)
    assert len(rejections) == STEP_SAMPLES - 1 and {r.reason for r in rejections} == {OUTLIER_REASON}
    de = [p for p in predictions if p.sensor == "DE-accel"]
    assert len(de) == 400 - (STEP_SAMPLES - 1)
    assert all(p.ratio == pytest.approx(1.0, rel=1e-9) for p in predictions)
    clock = comparator.status(ASSET, ns(40.0))["clocks"]["DE-accel"]
    assert clock["steps"] == 1 and clock["outliers"] == STEP_SAMPLES - 1
    assert clock["shift_s"] == pytest.approx(-step_s, abs=1e-6)
    assert sum(f"clock step of {step_s:+.3f} s" in r.getMessage() for r in caplog.records) == 1
    assert [(a.state, a.sensor) for a in alerts if a.rule == "sensor-fault"][:1] == [("raised", "DE-accel")]


def test_a_1x_stream_arriving_late_meets_the_speed_as_of_its_own_time(rmap):
    """Across streams of one asset: the accelerometers' gateway delivers 0.5 s later than the speed's
    (within the 2 s reorder allowance, one clock). In a run-up at 100 rpm/s each 1X sample arrives
    after speeds 0.5 s newer than it; it must meet the speed measured with it (as-of join: ratio 1
    exactly), not the latest one received (50 rpm off). The rule clock does not go back for it."""
    cfg = config()
    samples = plant([(0.0, 30.0, run_up, 1.0)], rmap, cfg)

    def rx(k, s):
        return s.timestamp_ns + (500 * MS if type(s) is AccelSample else LATENCY_NS)

    alerts, predictions, rejections, comparator = run(received(samples, rx), cfg, rmap)
    n_1x = sum(1 for s in samples if type(s) is AccelSample)
    assert rejections == [] and len(predictions) == n_1x
    assert all(p.ratio == pytest.approx(1.0, rel=1e-9) for p in predictions)
    assert not [a for a in alerts if a.rule == "excess-response"]
    status = comparator.status(ASSET, ns(31.0))
    assert status["timeline_ns"] == ns(29.9) + MS   # the last 1X sample (29.901 s), whatever arrived after
    assert all(c["shift_s"] == 0.0 and c["late"] == 0 for c in status["clocks"].values())


def test_stream_clock_rules_in_isolation():
    """monitor.clock alone: a burst never lowers the minimum; outliers move nothing; the reorder window."""
    c = StreamClock()
    assert c.observe(ns(0.0), ns(0.0) + LATENCY_NS) == ACCEPTED
    for k in range(100):                                   # a 10 s burst received at once, 10 s later
        assert c.observe(ns(0.1 * k), ns(20.0)) == ACCEPTED
    assert c.offset_ns == LATENCY_NS
    assert c.observe(ns(30.0), ns(20.0)) == OUTLIER        # 10 s ahead of what the clock allows
    assert (c.offset_ns, c.last_ts_ns) == (LATENCY_NS, ns(9.9))
    assert c.observe(ns(9.9) - REORDER_WINDOW_NS, ns(20.0)) == ACCEPTED    # within the reorder window
    assert c.observe(ns(9.9) - REORDER_WINDOW_NS - 1, ns(20.0)) == OUTLIER
    results = [c.observe(ns(100.0 + 0.1 * k), ns(100.0 + 0.1 * k) - 5 * 10**9) for k in range(STEP_SAMPLES)]
    assert results == [OUTLIER] * (STEP_SAMPLES - 1) + [STEPPED]
    assert c.offset_ns == -5 * 10**9 and c.shift_ns == -5 * 10**9 - LATENCY_NS and c.steps == 1   # continuity


def test_an_hour_buffered_after_an_hour_of_silence_keeps_the_offset():
    """Live for 2 min, then the gateway is silent for 2 h and sends those 2 h in one second: neither the
    silence nor the burst's advancing timestamps close the window, so the offset stays the live
    latency, nothing is an outlier, and live samples after it are accepted."""
    c = StreamClock()
    results = [c.observe(ns(t), ns(t) + LATENCY_NS) for t in range(120)]
    results += [c.observe(ns(120 + k), ns(7320.0) + k * 100_000) for k in range(7200)]
    results += [c.observe(ns(t), ns(t) + LATENCY_NS) for t in range(7320, 7500)]
    assert set(results) == {ACCEPTED} and c.offset_ns == LATENCY_NS and c.outliers == 0


def test_a_logged_outlier_is_judged_again_offline(rmap, tmp_path):
    """The live worker records a clock rejection as a rejected sample (MCAP); offline replay feeds it
    back and the comparator re-judges its payload with the stream clock: same counts, same alerts."""
    from monitor.mcap_log import McapLog
    from monitor.mcap_read import recover_log
    from replay.offline import items_from_log, replay_items, replay_log

    cfg = config()
    samples = received(plant([(0.0, 3.0, 6000.0, 1.0)], rmap, cfg), real_time)
    k = next(i for i, s in enumerate(samples) if type(s) is AccelSample and s.timestamp_ns > ns(1.0))
    samples[k] = replace(samples[k], timestamp_ns=samples[k].timestamp_ns + 9_500 * MS)
    live = Comparator(cfg, {ASSET: rmap})
    live_alerts = []
    log = McapLog(tmp_path, flush_interval_s=1e9)
    with log:                                   # what monitor.service writes, in its order
        for s in samples:
            ev = live.evaluate(s, s.receive_ns)
            live_alerts += ev.alerts
            for a in ev.alerts:
                log.write_alert(a, s.receive_ns)
            if ev.rejection is not None:
                assert ev.rejection.payload == sample_payload(s)
                log.write_rejected(ev.rejection)
            else:
                log.write_sample(s)
                if ev.prediction is not None:
                    log.write_prediction(ev.prediction, s.receive_ns)
    assert [a.values["reason"] for a in live_alerts if a.rule == "sensor-fault"] == [OUTLIER_REASON]
    messages = recover_log(log.path).messages
    now = samples[-1].receive_ns
    for replay in (lambda c: replay_log(messages, c), lambda c: replay_items(items_from_log(list(messages)), c)):
        offline = Comparator(cfg, {ASSET: rmap})
        result = replay(offline)
        assert result.rejected == 1 and result.samples == len(samples) - 1
        assert canonical_alerts(result.alerts) == canonical_alerts(live_alerts)
        assert offline.status(ASSET, now) == live.status(ASSET, now)


# -- over real Zenoh: a burst published with --max --keep-timestamps -----------------------------------------
def test_replay_max_keep_timestamps_into_a_live_monitor_gives_the_original_alerts(tmp_path):
    """The original run: a scenario replayed in real time into monitor A (re-based timestamps, as a
    plant would send them). Then A's log is published with ``--max --keep-timestamps`` (a burst) into
    monitor B: every alert of A but stale-data, timestamps and values included; stale-data is about
    arrival, and B saw no gap (only the streams going silent after the end)."""
    import time

    import model
    from monitor.config import default_config_path, load_config
    from monitor.mcap_log import TOPIC_ALERT, TOPIC_STATUS
    from monitor.mcap_read import recover_log
    from replay.mcap_out import mcap_output
    from replay.simulate import build_scenario, simulate
    from test_replay_live import ROTOR, _live_run   # the live-replay harness: CLI replay -> MonitorService

    rotor_map = model.compute_response_map(model.load_rotor(ROTOR))
    # delays and timeouts shortened as in test_replay_live, so that one run takes seconds
    cfg = load_config(default_config_path()).with_overrides(
        status_period_s=0.5, rerun={"enabled": False}, mcap={"flush_interval_s": 0.2},
        rules={"excess_response": {"delay_s": 0.55}, "stale_data": {"speed_timeout_s": 0.65,
                                                                   "vibration_timeout_s": 0.65}})
    scenario = build_scenario("demo", rotor_map, duration_s=4.0)
    scale = balance_grade_scale(cfg.rules.excess_response.balance_grade_mm_s, rotor_map)
    samples = simulate(scenario, rotor_map, unbalance_scale=scale, start_ns=time.time_ns(), seed=3)
    plant_log = tmp_path / "plant.mcap"
    with mcap_output(plant_log) as out:
        for s in samples:
            out.write_sample(s)
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    _stats_a, log_a, _ = _live_run(plant_log, cfg, rotor_map, tmp_path / "a")
    stats_b, log_b, err = _live_run(log_a, cfg, rotor_map, tmp_path / "b", "--max", "--keep-timestamps")
    assert f"published {len(samples)} samples" in err and stats_b.queue_overflow == 0
    alerts_a = [m.data for m in recover_log(log_a).messages if m.topic == TOPIC_ALERT]
    messages_b = recover_log(log_b).messages
    alerts_b = [m.data for m in messages_b if m.topic == TOPIC_ALERT]
    # B's status: each stream's learned offset is the age of the recording (seconds), one clock, no outliers
    clocks = [m.data for m in messages_b if m.topic == TOPIC_STATUS and m.data.get("asset") == rotor_map.asset][-1]["clocks"]
    assert set(clocks) == {"speed", "NDE-accel", "DE-accel"}
    assert all(c["offset_s"] > 1.0 and c["shift_s"] == 0.0 and c["outliers"] == c["steps"] == 0
               for c in clocks.values()), clocks
    kept_a = [a for a in alerts_a if a["rule"] != "stale-data"]
    assert len(kept_a) >= 6 and {a["rule"] for a in kept_a} >= {"excess-response", "critical-speed-passage"}
    assert canonical_alerts([a for a in alerts_b if a["rule"] != "stale-data"]) == canonical_alerts(kept_a)
    # B's stale-data: every stream goes silent after the burst (the harness waits longer than the timeout)
    assert {(a["sensor"], a["state"]) for a in alerts_b if a["rule"] == "stale-data"} >= {
        (None, "raised"), ("NDE-accel", "raised"), ("DE-accel", "raised")}


def test_the_readme_quotes_the_clock_constants():
    """README "Measurement time and gateway clocks" states the tolerances of monitor.clock: they must be its."""
    from pathlib import Path

    from monitor import clock
    from monitor.payloads import DEFAULT_MAX_FUTURE_NS

    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    section = readme[readme.index("### Measurement time and gateway clocks"):]
    text = " ".join(section[:section.index("\n## ")].split())
    s = lambda ns_: f"{ns_ / 1e9:g}"   # noqa: E731
    for quoted in (f"more than {s(clock.OUTLIER_TOLERANCE_NS)} s later", f"more than {s(clock.REORDER_WINDOW_NS)} s before",
                   f"after {clock.STEP_SAMPLES} consistent outliers", f"{s(clock.WINDOW_NS)}-{s(2 * clock.WINDOW_NS)} s window",
                   f"by more than {s(clock.CLOCK_AGREEMENT_NS)} s", f"once {clock.STEP_SAMPLES} samples over at least "
                   f"{s(clock.SHIFT_EVIDENCE_NS)} s of arrivals", f"a {s(clock.REORDER_WINDOW_NS)} s reorder allowance",
                   f"more than {s(DEFAULT_MAX_FUTURE_NS)} s *ahead*"):
        assert quoted in text, quoted
