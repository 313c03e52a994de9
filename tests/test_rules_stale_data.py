"""stale-data: no valid speed / vibration for longer than the timeouts (5 s by default)."""

from __future__ import annotations

from tests.comparator_helpers import Feed, ns

RULE = "stale-data"


def test_speed_stale_just_after_the_timeout_not_at_it():
    feed = Feed()
    feed.speed(0.0, 6000.0)
    for sensor in feed.map.sensor_names:
        feed.accel(0.0, sensor, 0.1)
    for i in range(1, 50):                     # vibration keeps coming until 4.9 s, speed stops
        for sensor in feed.map.sensor_names:
            feed.accel(i * 0.1, sensor, 0.1)
    assert feed.tick(5.0) == []
    fired = feed.tick(5.000000001)
    assert [(a.rule, a.sensor, a.timestamp_ns) for a in fired] == [(RULE, None, ns(5.0))]
    assert fired[0].values["stream"] == "speed"
    assert feed.tick(7.0) == []                # not repeated while it holds
    feed.speed(7.5, 6000.0)
    cleared = feed.of(RULE, "cleared")
    assert len(cleared) == 1 and cleared[0].timestamp_ns == ns(7.5) and cleared[0].values["gap_s"] == 7.5


def test_vibration_stale_per_sensor():
    feed = Feed(None)
    for i in range(80):
        t = i * 0.1
        feed.speed(t, 6000.0)
        feed.accel(t, "DE-accel", 0.1)
        if t < 1.0:
            feed.accel(t, "NDE-accel", 0.1)
    raised = feed.of(RULE, "raised")
    assert [(a.sensor, a.values["stream"]) for a in raised] == [("NDE-accel", "accel")]
    assert raised[0].timestamp_ns == ns(0.9) + 5 * 10**9


def test_streams_that_never_report_are_stale_after_one_timeout_from_start():
    feed = Feed()
    assert feed.tick(0.0) == []
    assert feed.tick(5.0) == []
    fired = feed.tick(5.1)
    assert sorted(str(a.sensor) for a in fired) == ["DE-accel", "NDE-accel", "None"]
    assert all(a.timestamp_ns == ns(5.0) and "of monitor start" in a.message for a in fired)


def test_a_late_sample_raises_and_clears_even_without_ticks():
    """The deadline passed before the sample arrived: raised at the deadline, cleared at the sample."""
    feed = Feed()
    feed.speed(0.0, 6000.0)
    feed.speed(8.0, 6000.0)
    speed_alerts = [a for a in feed.of(RULE) if a.sensor is None]
    assert [(a.state, a.timestamp_ns) for a in speed_alerts] == [("raised", ns(5.0)), ("cleared", ns(8.0))]


def test_configurable_timeout():
    from tests.comparator_helpers import config
    feed = Feed(config(stale_data={"speed_timeout_s": 1.0, "vibration_timeout_s": 30.0}))
    feed.speed(0.0, 6000.0)
    fired = feed.tick(1.5)
    assert [a.sensor for a in fired] == [None]
