"""Comparator as a whole: time only from arguments, status counters, map replacement, real rotor."""

from __future__ import annotations

import json
import math
import random

import pytest

from monitor.comparator import AmplitudeTable, Comparator, Evaluation
from monitor.config import MonitorConfig
from monitor.events import AccelSample, Rejected, SpeedSample
from tests.comparator_helpers import T0, Feed, ns, two_peak_map


def scenario(seed=1):
    """A run-up, a dwell near the second critical with a large 1X, a gap in the speed, a fault,
    a coast-down: (event, now_ns) in receive order, for two assets."""
    rng = random.Random(seed)
    events = []
    t = 0.0
    profile = ([500 + 100 * i * 0.1 for i in range(420)] + [4700.0] * 400 + [None] * 70
               + [6000.0] * 200 + [6000 - 100 * i * 0.1 for i in range(500)])
    for speed in profile:
        t += 0.1
        for asset in ("air-blower", "second"):
            if speed is not None:
                events.append((SpeedSample(asset, ns(t), speed, ns(t)), ns(t)))
                for sensor in ("NDE-accel", "DE-accel"):
                    amp = 0.25 * (1 + 0.1 * rng.random()) * (speed / 1000.0) ** 2
                    now = ns(t) + rng.randrange(1, 50_000_000)
                    events.append((AccelSample(asset, sensor, now, amp, "1x-peak", now), now))
        if rng.random() < 0.01:
            events.append((Rejected("blower/air-blower/accel/DE-accel", b"", "non-finite", "nan", ns(t)), ns(t)))
    events.sort(key=lambda e: e[1])
    return events


def run(events, tick_period_s=None):
    maps = {"air-blower": two_peak_map(), "second": two_peak_map(asset="second", criticals_rpm=(2500.0, 5000.0))}
    comparator = Comparator(MonitorConfig(), maps)
    alerts = []
    next_tick = events[0][1]
    for event, now in events:
        while tick_period_s is not None and next_tick <= now:
            alerts += comparator.tick(next_tick)
            next_tick += round(tick_period_s * 1e9)
        alerts += comparator.evaluate(event, now).alerts
    alerts += comparator.tick(events[-1][1] + 60 * 10**9)
    return alerts


def per_asset(alerts):
    return {asset: [a.to_dict() for a in alerts if a.asset == asset] for asset in ("air-blower", "second")}


TICK_PERIODS_S = (None, 0.05, 0.37, 2.0)


@pytest.fixture(scope="module")
def alerts_by_tick_period():
    """The scenario's alerts for each tick period (None: no ticks but the last): evaluated once for
    the tests below, the comparator's longest runs."""
    events = scenario()
    return {period: run(events, period) for period in TICK_PERIODS_S}


def test_alerts_do_not_depend_on_tick_cadence(alerts_by_tick_period):
    """Live ticks happen whenever; an offline replay ticks differently or not at all."""
    without = per_asset(alerts_by_tick_period[None])
    assert sum(len(v) for v in without.values()) > 10
    assert {a["rule"] for v in without.values() for a in v} >= {
        "critical-speed-passage", "critical-speed-proximity", "stale-data", "sensor-fault", "severity-zone"}
    for period in TICK_PERIODS_S[1:]:
        assert per_asset(alerts_by_tick_period[period]) == without


def test_same_events_same_alerts(alerts_by_tick_period):
    """A second comparator on the same events (another instance, fresh state) gives the same alerts."""
    assert ([a.to_dict() for a in run(scenario(), 0.37)]
            == [a.to_dict() for a in alerts_by_tick_period[0.37]])


@pytest.mark.parametrize("period", TICK_PERIODS_S)
def test_alerts_are_transitions_never_repeated(alerts_by_tick_period, period):
    """Per alert identity, states alternate raised / cleared, starting with raised."""
    state = {}
    for a in alerts_by_tick_period[period]:
        key = (a.asset, a.rule, a.sensor, a.values.get("critical_speed_rpm"), a.values.get("kind"))
        assert state.get(key, "cleared") != a.state, a
        state[key] = a.state


def test_alert_dicts_are_strict_json(alerts_by_tick_period):
    for alerts in alerts_by_tick_period.values():
        for a in alerts:
            json.dumps(a.to_dict(), allow_nan=False)


def test_status_counts_and_ages():
    feed = Feed()
    feed.speed(0.0, 6000.0)
    feed.accel(0.5, "DE-accel", 0.2)
    feed.accel(0.6, "DE-accel", 5000.0)                      # absurd
    feed.rejected(0.7, "blower/air-blower/accel/DE-accel", "invalid-json")
    feed.rejected(0.8, "blower/air-blower/speed", "invalid-json")
    feed.rejected(0.9, "blower/pump/speed", "unknown-asset")
    feed.rejected(0.9, "nonsense", "bad-key")
    status = feed.comparator.status("air-blower", ns(2.0))
    json.dumps(status, allow_nan=False)
    assert status["samples_received"] == 5 and status["samples_valid"] == 2 and status["samples_absurd"] == 1
    assert status["rejected"] == {"invalid-json": 2} and status["samples_rejected"] == 2
    assert status["last_sample_age_s"] == {"speed": 2.0, "DE-accel": 1.5, "NDE-accel": None}
    assert status["predictions"] == 1 and status["speed_rpm"] == 6000.0
    assert status["map_hash"] == feed.map.content_hash
    assert [a["rule"] for a in status["active_alerts"]] == ["sensor-fault"]
    assert feed.comparator.unattributed() == {"unknown-asset": 1, "bad-key": 1}
    assert feed.comparator.status("pump", ns(2.0))["map_hash"] is None


def test_samples_of_assets_without_map_are_counted_apart():
    feed = Feed()
    evaluation = feed.comparator.evaluate(SpeedSample("pump", ns(0), 100.0, ns(0)), ns(0))
    assert evaluation == Evaluation(None, [])
    assert feed.comparator.unattributed() == {"no-map": 1}


def test_set_map_same_hash_is_a_no_op_and_a_new_map_clears_held_alerts():
    feed = Feed()
    nc = float(feed.map.critical_speeds_rpm[1])
    for i in range(320):
        feed.speed(i * 0.1, nc)
    held = sorted((a.rule, str(a.sensor)) for a in feed.comparator.active_alerts("air-blower"))
    assert held == [("critical-speed-proximity", "None"), ("stale-data", "DE-accel"), ("stale-data", "NDE-accel")]
    assert feed.comparator.set_map("air-blower", two_peak_map()) == []
    cleared = feed.comparator.set_map("air-blower", two_peak_map(criticals_rpm=(2000.0, 4000.0)))
    assert sorted((a.rule, str(a.sensor), a.state) for a in cleared) == [
        ("critical-speed-proximity", "None", "cleared"), ("stale-data", "DE-accel", "cleared"),
        ("stale-data", "NDE-accel", "cleared")]
    assert all(a.timestamp_ns == ns(31.9) for a in cleared)
    assert feed.comparator.active_alerts("air-blower") == []
    status = feed.comparator.status("air-blower", ns(32))
    assert status["samples_received"] == 320   # counters carry over
    assert status["clocks"]["speed"]["offset_s"] == 0.0    # and the stream clocks (they describe the gateway)
    added = feed.comparator.set_map("other", two_peak_map(asset="other"))
    assert added == [] and set(feed.comparator.assets) == {"air-blower", "other"}


def test_amplitude_table_matches_numpy_interp_on_uniform_and_irregular_grids():
    import numpy as np
    rng = np.random.default_rng(0)
    for grid in (np.linspace(0, 8000, 801), np.sort(rng.uniform(0, 8000, 300))):
        amp = rng.uniform(0, 5, grid.size)
        table = AmplitudeTable(grid, amp)
        for s in np.concatenate([rng.uniform(grid[0], grid[-1], 500), grid[:3], grid[-3:]]):
            assert table(float(s)) == pytest.approx(float(np.interp(s, grid, amp)), rel=1e-12, abs=1e-15)
        assert table(float(grid[0]) - 1) is None and table(float(grid[-1]) + 1) is None


def test_evaluate_refuses_what_is_not_an_event():
    with pytest.raises(TypeError, match="dict"):
        Feed().comparator.evaluate({"speed_rpm": 1.0}, T0)


# -- the real reference rotor --------------------------------------------------------------------
@pytest.fixture(scope="module")
def reference_map():
    model = pytest.importorskip("model")
    from pathlib import Path
    rotor = model.load_rotor(Path(model.__file__).parent / "rotors" / "air_blower.toml")
    return model.compute_response_map(rotor)


def test_reference_rotor_run_up_passes_both_criticals_without_alarm(reference_map):
    """The blower runs above both criticals (about 2167 and 4819 rpm): a 100 rpm/s start with the
    1X response of a rotor at the G6.3 limit gives two passage events and no alarm at all."""
    rmap = reference_map
    w = rmap.working_speed_rpm * 2 * math.pi / 60
    # standards.md ISO 21940-11 for the mass share of the impeller plane, where the reference unbalance sits
    scale = 1e-3 * 6.3 * rmap.plane_masses_kg[rmap.plane_index("impeller")] / w / rmap.reference_unbalance_kg_m
    feed = Feed(response_map=rmap)
    t = 0.0
    speeds = [200.0 + 10.0 * i for i in range(581)] + [6000.0] * 600
    for speed in speeds:
        feed.speed(t, speed)
        for sensor in rmap.sensor_names:
            feed.accel(t + 0.001, sensor, rmap.predict_acceleration_m_s2(sensor, speed, scale))
        t += 0.1
    rules = [a.rule for a in feed.alerts]
    assert set(rules) == {"critical-speed-passage"}, feed.alerts
    passed = [a.values["critical_speed_rpm"] for a in feed.of("critical-speed-passage", "raised")]
    assert passed == pytest.approx(list(rmap.critical_speeds_rpm))
    steady = [p for p in feed.predictions if p.speed_rpm == 6000.0]
    assert steady and all(p.ratio == pytest.approx(1.0) for p in steady)
    assert all(p.map_hash == rmap.content_hash for p in feed.predictions)


def test_reference_rotor_twice_the_unbalance_at_speed_is_an_excess_response(reference_map):
    rmap = reference_map
    feed = Feed(response_map=rmap)
    w = rmap.working_speed_rpm * 2 * math.pi / 60
    scale = 1e-3 * 6.3 * rmap.plane_masses_kg[rmap.plane_index("impeller")] / w / rmap.reference_unbalance_kg_m
    for i in range(150):
        feed.speed(i * 0.1, 6000.0)
        feed.accel(i * 0.1 + 0.001, "DE-accel", 2.0 * rmap.predict_acceleration_m_s2("DE-accel", 6000.0, scale))
    raised = feed.of("excess-response", "raised")
    assert len(raised) == 1 and raised[0].values["ratio"] == pytest.approx(2.0)
