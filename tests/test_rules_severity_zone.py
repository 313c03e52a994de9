"""severity-zone: velocity against ISO 14694 BV-3 rigid limits 4.5 / 7.1 / 9.0 mm/s r.m.s.
(standards.md "Fan vibration limits"), delays 10 / 5 / 3 s, hysteresis 0.5 mm/s (monitor.toml)."""

from __future__ import annotations

import math

import pytest

from monitor.rules.severity_zone import velocity_mm_s_rms
from tests.comparator_helpers import Feed, config, ns

RULE = "severity-zone"
SENSOR = "NDE-accel"
SPEED_RPM = 6000.0
W = SPEED_RPM * 2 * math.pi / 60


def amp_1x(v_mm_s_rms):
    """0-peak 1X acceleration [m/s^2] of a velocity [mm/s r.m.s.] at 6000 rpm (standards.md: at 1X
    velocity = acceleration / W; 1 m/s^2 peak at 100 Hz is 1.59 mm/s peak)."""
    return v_mm_s_rms * math.sqrt(2) * W / 1e3


def run(feed, t_from, t_to, v, kind="1x-peak"):
    n = int(round((t_to - t_from) / 0.1))
    amp = amp_1x(v) if kind == "1x-peak" else v * W / 1e3
    for i in range(n):
        t = t_from + i * 0.1
        feed.speed(t, SPEED_RPM)
        feed.accel(t + 0.001, SENSOR, amp, kind)


def test_velocity_conversion_matches_standards_md():
    assert velocity_mm_s_rms(1.0, "overall-rms", W) == pytest.approx(1.59, abs=0.01)  # r.m.s. in, r.m.s. out
    assert velocity_mm_s_rms(1.0, "1x-peak", W) == pytest.approx(1.59 / math.sqrt(2), abs=0.01)  # peak -> r.m.s.


def test_just_below_the_start_up_limit_never_raises():
    feed = Feed()
    run(feed, 0, 30, 4.49)
    assert feed.of(RULE) == []


def test_start_up_limit_after_its_delay_not_before():
    feed = Feed()
    run(feed, 0, 9.95, 4.51)
    assert feed.of(RULE) == []
    run(feed, 9.95, 10.5, 4.51)
    (raised,) = feed.of(RULE)
    assert raised.state == "raised" and raised.severity == "warning"
    assert raised.timestamp_ns == ns(0.001) + 10 * 10**9
    assert raised.values["level"] == "start-up" and raised.values["velocity_mm_s_rms"] == pytest.approx(4.51)
    assert raised.sensor == SENSOR and raised.values["kind"] == "1x-peak"


def test_hysteresis_band_of_the_start_up_level():
    feed = Feed()
    run(feed, 0, 11, 4.8)
    run(feed, 11, 20, 4.1)        # below the limit, above limit - hysteresis = 4.0
    assert len(feed.of(RULE)) == 1
    run(feed, 20, 21, 3.9)
    cleared = feed.of(RULE, "cleared")
    assert len(cleared) == 1 and cleared[0].severity == "warning" and cleared[0].timestamp_ns == ns(20.001)


def test_escalation_and_de_escalation_are_clean_transition_pairs():
    feed = Feed()
    run(feed, 0, 11, 5.0)                       # warning at 10.001
    run(feed, 11, 15.95, 7.2)                   # alarm needs 5 s above 7.1: not yet
    assert [(a.state, a.severity) for a in feed.of(RULE)] == [("raised", "warning")]
    run(feed, 15.95, 17, 7.2)                   # alarm at 11.001 + 5
    run(feed, 17, 19.95, 9.1)                   # danger needs 3 s above 9.0: not yet
    run(feed, 19.95, 21, 9.1)
    run(feed, 21, 23, 8.6)                      # above 9.0 - 0.5: stays danger
    run(feed, 23, 24, 8.4)                      # below 8.5, above alarm's 6.6: back to alarm
    run(feed, 24, 25, 6.5)                      # below 6.6, above start-up's 4.0: back to warning
    run(feed, 25, 26, 3.0)                      # below everything
    got = [(a.state, a.severity, round((a.timestamp_ns - ns(0)) / 1e9, 3)) for a in feed.of(RULE)]
    assert got == [
        ("raised", "warning", 10.001),
        ("cleared", "warning", 16.001), ("raised", "alarm", 16.001),
        ("cleared", "alarm", 20.001), ("raised", "danger", 20.001),
        ("cleared", "danger", 23.001), ("raised", "alarm", 23.001),
        ("cleared", "alarm", 24.001), ("raised", "warning", 24.001),
        ("cleared", "warning", 25.001),
    ]


def test_a_jump_to_shutdown_level_raises_danger_once_after_its_own_delay():
    feed = Feed()
    run(feed, 0, 2.95, 10.0)
    assert feed.of(RULE) == []
    run(feed, 2.95, 20, 10.0)
    assert [(a.state, a.severity) for a in feed.of(RULE)] == [("raised", "danger")]
    assert feed.of(RULE)[0].timestamp_ns == ns(3.001)


def test_alarm_level_just_below_and_above():
    feed = Feed()
    run(feed, 0, 20, 7.09)
    assert [a.severity for a in feed.of(RULE)] == ["warning"]
    feed = Feed()
    run(feed, 0, 20, 7.11)
    assert [a.severity for a in feed.of(RULE, "raised")] == ["alarm"]    # alarm's 5 s beats warning's 10 s


def test_overall_rms_is_a_separate_channel_without_sqrt2():
    feed = Feed()
    run(feed, 0, 12, 4.6, kind="overall-rms")
    (raised,) = feed.of(RULE)
    assert raised.values["kind"] == "overall-rms" and raised.values["velocity_mm_s_rms"] == pytest.approx(4.6)


def test_below_min_speed_1x_is_not_converted():
    feed = Feed()
    for i in range(300):
        t = i * 0.1
        feed.speed(t, 500.0)
        feed.accel(t + 0.001, SENSOR, 5.0)      # would be ~135 mm/s at 500 rpm
    assert feed.of(RULE) == []


def test_delay_zero_raises_on_the_first_sample():
    level = {"limit_mm_s": 4.5, "delay_s": 0.0, "hysteresis_mm_s": 0.5}
    feed = Feed(config(severity_zone={"startup": level}))
    run(feed, 0, 0.1, 4.6)
    assert len(feed.of(RULE, "raised")) == 1 and feed.of(RULE)[0].timestamp_ns == ns(0.001)


def test_a_silent_sensor_does_not_keep_the_condition_alive():
    """A condition holds until the next sample for at most the stale timeout (5 s)."""
    feed = Feed()
    run(feed, 0, 1, 5.0)
    for i in range(200):                        # speed goes on, vibration stops
        feed.speed(1 + i * 0.1, SPEED_RPM)
    assert feed.of(RULE) == []
