"""``monitor.testing.alerts_for``, used as a plant integrator would: thresholds pinned in a test.

Real rotor file, real comparator, no Zenoh, no sleeping. The last test checks that the function
is the monitor's path: its alerts on a simulated scenario equal ``blower-replay LOG --offline``
of the same samples written to an MCAP file.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from monitor.config import ConfigError
from monitor.testing import accel, alerts_for, predicted_1x_m_s2, speed

ROTOR = Path(__file__).resolve().parents[1] / "model" / "rotors" / "air_blower.toml"
ASSET = "air-blower"
SENSORS = ("NDE-accel", "DE-accel")
T0_NS = 1_765_000_000 * 10**9     # any epoch time: nothing here reads the clock
PERIOD_NS = 100_000_000           # a 10 Hz gateway


@pytest.fixture(scope="module")
def rmap():
    import model

    return model.compute_response_map(model.load_rotor(ROTOR))


def ts(t_s: float) -> int:
    return T0_NS + round(t_s * 1e9)


def steady(speed_rpm: float, duration_s: float, amplitude_of=None):
    """A 10 Hz gateway: speed, then each sensor's 1X (``amplitude_of(sensor)`` [m/s^2]) per tick."""
    out = []
    for k in range(round(duration_s * 1e9 / PERIOD_NS) + 1):
        t = T0_NS + k * PERIOD_NS
        out.append(speed(ASSET, t, speed_rpm))
        if amplitude_of is not None:
            out += [accel(ASSET, s, t, amplitude_of(s)) for s in SENSORS]
    return out


def of(alerts, rule):
    return [(a.state, a.sensor, a.timestamp_ns) for a in alerts if a.rule == rule]


def test_dwell_near_the_critical_raises_proximity_after_dwell_s(rmap):
    # 2165 rpm is Nc2 of the reference blower (within 0.1 %); the shipped dwell is 30 s
    alerts = alerts_for(None, ROTOR, steady(2165.0, 40.0))
    assert of(alerts, "critical-speed-proximity") == [("raised", None, ts(30.0))]
    assert 2164.0 < alerts[-1].values["critical_speed_rpm"] < 2166.0
    # shorter than the dwell: nothing
    assert of(alerts_for(None, ROTOR, steady(2165.0, 29.0)), "critical-speed-proximity") == []


def test_config_override_changes_the_outcome(rmap):
    samples = steady(2165.0, 40.0)
    # a longer dwell than the run: no alert; a shorter one: raised earlier
    assert of(alerts_for({"rules.critical_speed_proximity.dwell_s": 50}, rmap, samples),
              "critical-speed-proximity") == []
    assert of(alerts_for({"rules": {"critical_speed_proximity": {"dwell_s": 5}}}, rmap, samples),
              "critical-speed-proximity") == [("raised", None, ts(5.0))]
    with pytest.raises(ConfigError, match="dwel_s"):
        alerts_for({"rules.critical_speed_proximity.dwel_s": 5}, rmap, samples)


def test_1x_at_twice_the_prediction_longer_than_the_delay_raises_excess_response(rmap):
    speed_rpm = 3000.0       # 38 % from both criticals: no proximity, no passage
    predicted = {s: predicted_1x_m_s2(None, rmap, s, speed_rpm) for s in SENSORS}
    assert all(p > 0.005 for p in predicted.values())    # above min_predicted_m_s2: judged
    twice = steady(speed_rpm, 15.0, lambda s: 2.0 * predicted[s])
    alerts = alerts_for(None, rmap, twice)               # shipped: ratio 1.25 for 10 s
    assert sorted(of(alerts, "excess-response")) == sorted(("raised", s, ts(10.0)) for s in SENSORS)
    assert [a for a in alerts if a.rule != "excess-response"] == []
    ratio = alerts[0].values["ratio"]
    assert ratio == pytest.approx(2.0, rel=1e-6)
    # not longer than the delay: nothing; at the prediction: nothing; above a raised threshold: nothing
    assert alerts_for(None, rmap, steady(speed_rpm, 9.5, lambda s: 2.0 * predicted[s])) == []
    assert alerts_for(None, rmap, steady(speed_rpm, 15.0, lambda s: predicted[s])) == []
    assert alerts_for({"rules.excess_response.threshold_ratio": 2.5}, rmap, twice) == []


def test_a_buffered_burst_gives_the_alerts_of_real_time(rmap):
    samples = steady(2165.0, 40.0)
    live = alerts_for(None, rmap, samples)
    # the gateway held all 40 s and sent them at once, 1 s after the last measurement
    burst = alerts_for(None, rmap, samples, receive_ns=[ts(41.0)] * len(samples))
    assert of(burst, "critical-speed-proximity") == of(live, "critical-speed-proximity") == [("raised", None, ts(30.0))]
    # a gateway 200 ms late on every sample: the same
    late = alerts_for(None, rmap, samples, receive_ns=lambda t: t + 200_000_000)
    assert of(late, "critical-speed-proximity") == of(live, "critical-speed-proximity")
    with pytest.raises(ValueError, match="does not run backwards"):
        alerts_for(None, rmap, samples, receive_ns=[ts(41.0) - i for i in range(len(samples))])


def test_the_three_sample_forms_agree_and_bad_payloads_are_rejected_as_live(rmap):
    from monitor.events import AccelSample, SpeedSample

    speed_rpm = 3000.0
    amp = 2.0 * predicted_1x_m_s2(None, rmap, "DE-accel", speed_rpm)
    dicts = steady(speed_rpm, 12.0, lambda s: amp)
    pairs = [(f"blower/{d['asset']}/speed" if "sensor" not in d else f"blower/{d['asset']}/accel/{d['sensor']}",
              json.dumps({k: v for k, v in d.items() if k not in ("asset", "sensor")})) for d in dicts]
    events = [SpeedSample(ASSET, d["timestamp_ns"], d["speed_rpm"], d["timestamp_ns"]) if "sensor" not in d else
              AccelSample(ASSET, d["sensor"], d["timestamp_ns"], d["amplitude_m_s2"], "1x-peak", d["timestamp_ns"])
              for d in dicts]
    expected = alerts_for(None, rmap, dicts)
    assert {a.rule for a in expected} == {"excess-response"}
    assert alerts_for(None, rmap, pairs) == expected
    assert alerts_for(None, rmap, events) == expected
    # a negative 1X amplitude is a sensor fault, as on the wire; the unknown sensor only a rejection
    # (3 samples per 0.1 s tick: dicts[:30] end at 0.9 s, where the rejected sample is applied)
    bad = dicts[:30] + [accel(ASSET, "DE-accel", ts(0.95), -1.0), accel(ASSET, "no-such-sensor", ts(0.95), 1.0)]
    faults = of(alerts_for(None, rmap, bad), "sensor-fault")
    assert faults == [("raised", "DE-accel", ts(0.9))]


def test_alerts_for_a_simulated_scenario_equal_offline_replay_of_its_log(rmap, tmp_path):
    from monitor.config import default_config_path, load_config
    from monitor.rules.excess_response import balance_grade_scale
    from replay.mcap_out import mcap_output
    from replay.offline import alert_record
    from replay.simulate import build_scenario, simulate

    config = load_config(default_config_path())
    scenario = build_scenario("demo", rmap, duration_s=40.0,
                              excess_ratio=config.rules.excess_response.threshold_ratio)
    scale = balance_grade_scale(config.rules.excess_response.balance_grade_mm_s, rmap)
    samples = simulate(scenario, rmap, unbalance_scale=scale, start_ns=T0_NS, seed=3)
    log = tmp_path / "demo.mcap"
    with mcap_output(log) as out:
        for s in samples:
            out.write_sample(s)

    expected = [alert_record(a) for a in alerts_for(config, rmap, samples)]
    assert {r["rule"] for r in expected} >= {"critical-speed-passage", "excess-response"}
    proc = subprocess.run([sys.executable, "-m", "replay.cli", str(log), "--offline", "--rotor", str(ROTOR),
                           "-o", str(tmp_path / "out.mcap"), "--json"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout.splitlines()[-1])["alerts"] == expected


def test_the_readme_example_runs_as_written(monkeypatch):
    readme = (ROTOR.parents[2] / "README.md").read_text()
    section = readme[readme.index("### Testing alert thresholds and backtests"):]
    code = section[section.index("```python\n") + len("```python\n"):]
    code = code[:code.index("```")]
    assert "alerts_for(" in code and code.count("assert") >= 4
    monkeypatch.chdir(ROTOR.parents[2])     # the example names the rotor file relative to the repository
    exec(compile(code, "README.md example", "exec"), {})


def test_silence_is_judged_on_the_monitor_clock_between_and_after_samples(rmap):
    amps = {s: 0.5 * predicted_1x_m_s2(None, rmap, s, 3000.0) for s in SENSORS}
    before = steady(3000.0, 10.0, amps.get)
    hour_ns = 3600 * 10**9
    after = [dict(d, timestamp_ns=d["timestamp_ns"] + hour_ns + 20 * 10**9) for d in before]
    # a gateway silent for an hour: stale-data on every stream 5 s after its last sample, cleared on return
    alerts = alerts_for(None, rmap, before + after)
    stale = of(alerts, "stale-data")
    assert sorted(stale[:3], key=str) == sorted((("raised", s, ts(15.0)) for s in (None, *SENSORS)), key=str)
    assert [state for state, _s, _t in stale[3:]] == ["cleared"] * 3
    # samples that stop at the end of a test: no stale-data unless the monitor's clock runs on
    assert of(alerts_for(None, rmap, before), "stale-data") == []
    ended = of(alerts_for(None, rmap, before, until_ns=ts(20.0)), "stale-data")
    assert sorted(ended, key=str) == sorted((("raised", s, ts(15.0)) for s in (None, *SENSORS)), key=str)
