"""excess-response: measured 1X / predicted 1X at the balance-grade unbalance (standards.md ISO 21940-11)."""

from __future__ import annotations

import math

import pytest

from monitor.rules.excess_response import balance_grade_scale, permissible_unbalance_kg_m
from tests.comparator_helpers import Feed, config, ns, two_peak_map

RULE = "excess-response"
SENSOR = "DE-accel"


def predicted(rmap, speed_rpm, sensor=SENSOR, grade_mm_s=6.3):
    """Independent prediction: U_per = 1e-3 G m / W at the working speed, scaled from the reference."""
    w = rmap.working_speed_rpm * 2 * math.pi / 60
    scale = 1e-3 * grade_mm_s * rmap.rotor_mass_kg / w / rmap.reference_unbalance_kg_m
    return rmap.predict_acceleration_m_s2(sensor, speed_rpm, scale)


def test_permissible_unbalance_matches_standards_md_examples():
    """standards.md: at 6000 rpm and G6.3, impeller 264.45 kg -> 2652 g mm, pulley 158.97 kg -> 1594 g mm."""
    assert permissible_unbalance_kg_m(6.3, 264.45, 6000.0) * 1e6 == pytest.approx(2652, abs=1)
    assert permissible_unbalance_kg_m(6.3, 158.97, 6000.0) * 1e6 == pytest.approx(1594, abs=1)
    rmap = two_peak_map()
    assert balance_grade_scale(6.3, rmap) == pytest.approx(
        9549 * 6.3 * rmap.rotor_mass_kg / 6000.0 * 1e-6 / rmap.reference_unbalance_kg_m, rel=1e-3)


def run(feed, t_from, t_to, speed_rpm, ratio, sensor=SENSOR):
    feed.steady(t_from, t_to, speed_rpm, {sensor: ratio * predicted(feed.map, speed_rpm, sensor)})


def test_prediction_is_the_map_at_the_balance_grade():
    feed = Feed()
    run(feed, 0, 1, 6000.0, 1.0)
    p = feed.predictions[-1]
    assert p.predicted_amplitude_m_s2 == pytest.approx(predicted(feed.map, 6000.0), rel=1e-9)
    assert p.ratio == pytest.approx(1.0, rel=1e-9) and p.map_hash == feed.map.content_hash
    assert p.speed_rpm == 6000.0 and p.sensor == SENSOR


def test_just_below_threshold_never_raises():
    feed = Feed()
    run(feed, 0, 30, 6000.0, 1.24)
    assert feed.of(RULE) == []


def test_just_above_threshold_raises_after_the_delay_not_before():
    feed = Feed()
    run(feed, 0, 9.95, 6000.0, 1.26)          # last 1X sample at 9.901 s: 9.9 s above threshold
    assert feed.of(RULE) == []
    run(feed, 9.95, 10.5, 6000.0, 1.26)
    raised = feed.of(RULE, "raised")
    assert len(raised) == 1
    assert raised[0].timestamp_ns == ns(0.001) + 10 * 10**9   # first sample above + delay_s
    assert raised[0].severity == "alarm" and raised[0].sensor == SENSOR
    assert raised[0].values["ratio"] == pytest.approx(1.26)


def test_not_repeated_while_it_holds_and_hysteresis_band():
    feed = Feed()
    run(feed, 0, 12, 6000.0, 1.3)
    run(feed, 12, 30, 6000.0, 1.16)           # below threshold, inside the hysteresis band (> 1.15)
    assert len(feed.of(RULE)) == 1
    run(feed, 30, 31, 6000.0, 1.14)           # below threshold - hysteresis
    cleared = feed.of(RULE, "cleared")
    assert len(cleared) == 1 and cleared[0].timestamp_ns == ns(30.001)
    run(feed, 31, 40, 6000.0, 1.26)           # a new exceedance needs a full delay again
    assert len(feed.of(RULE, "raised")) == 1
    run(feed, 40, 42, 6000.0, 1.26)
    assert len(feed.of(RULE, "raised")) == 2


def test_a_dip_below_threshold_restarts_the_delay():
    feed = Feed()
    run(feed, 0, 6, 6000.0, 1.3)
    run(feed, 6, 6.1, 6000.0, 1.2)
    run(feed, 6.1, 16, 6000.0, 1.3)           # 9.9 s since the dip
    assert feed.of(RULE) == []
    run(feed, 16, 16.5, 6000.0, 1.3)
    assert len(feed.of(RULE, "raised")) == 1


def test_below_min_speed_no_alert_but_prediction():
    feed = Feed()
    run(feed, 0, 30, 550.0, 20.0)
    assert feed.of(RULE) == []
    assert feed.predictions and feed.predictions[-1].ratio == pytest.approx(20.0)


def test_min_predicted_amplitude_guard():
    limit = predicted(two_peak_map(), 6000.0) * 1.01
    feed = Feed(config(excess_response={"min_predicted_m_s2": limit}))
    run(feed, 0, 30, 6000.0, 3.0)
    assert feed.of(RULE) == []


def test_setpoint_multiplied_during_a_passage_but_not_once_dwelling():
    """standards.md "Alarm practice": setpoints x2 while running through a resonance."""
    rmap = two_peak_map()
    speed = 4700.0                            # inside the second critical's band, dwell 30 s
    feed = Feed()
    run(feed, 0, 25, speed, 2.4)              # below 2 x 1.25
    assert feed.of(RULE) == []
    feed2 = Feed()
    run(feed2, 0, 12, speed, 2.6)             # above 2 x 1.25: raised even during the passage
    assert len(feed2.of(RULE, "raised")) == 1
    run(feed, 25, 45, speed, 2.4)             # dwell alarm at 30 s ends the passage window
    assert len(feed.of("critical-speed-proximity", "raised")) == 1
    raised = feed.of(RULE, "raised")
    assert len(raised) == 1 and ns(40.0) <= raised[0].timestamp_ns <= ns(40.2)
    assert rmap.content_hash == feed.map.content_hash


def test_no_prediction_without_a_fresh_speed():
    feed = Feed()
    feed.speed(0.0, 6000.0)
    amp = predicted(feed.map, 6000.0)
    feed.accel(4.9, SENSOR, amp)
    assert len(feed.predictions) == 1
    feed.accel(5.1, SENSOR, amp)              # speed older than stale_data.speed_timeout_s
    assert len(feed.predictions) == 1


def test_speed_outside_the_map_grid_gives_no_prediction():
    feed = Feed()
    feed.speed(0.0, 8500.0)
    feed.accel(0.01, SENSOR, 1.0)
    assert feed.predictions == []
