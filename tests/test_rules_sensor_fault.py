"""sensor-fault: absurd values (config limits), non-finite / negative / clock-fault rejections."""

from __future__ import annotations

import json

import pytest

from monitor.comparator import Comparator
from monitor.config import MonitorConfig
from monitor.payloads import SampleValidator, asset_infos
from tests.comparator_helpers import Feed, ns, two_peak_map

RULE = "sensor-fault"
ACCEL_KEY = "blower/air-blower/accel/DE-accel"


def test_speed_just_below_and_above_the_absurd_limit():
    feed = Feed()
    feed.speed(0.0, 20000.0)
    assert feed.of(RULE) == []
    feed.speed(0.1, 20000.5)
    (raised,) = feed.of(RULE)
    assert raised.sensor is None and raised.severity == "warning" and raised.values["reason"] == "absurd-value"
    assert "20000.5" in raised.message


def test_acceleration_just_below_and_above_the_absurd_limit():
    feed = Feed()
    feed.accel(0.0, "DE-accel", 1000.0)
    assert feed.of(RULE) == []
    feed.accel(0.1, "DE-accel", 1000.5)
    (raised,) = feed.of(RULE)
    assert raised.sensor == "DE-accel"
    assert feed.comparator.status("air-blower", ns(0.2))["samples_absurd"] == 1


def test_an_absurd_sample_feeds_no_other_rule():
    feed = Feed()
    for i in range(200):
        feed.speed(i * 0.1, 6000.0)
        feed.accel(i * 0.1 + 0.001, "DE-accel", 999.0 if i == 0 else 5000.0)
    rules = {a.rule for a in feed.alerts}
    assert RULE in rules and "severity-zone" not in rules and "excess-response" not in rules
    assert len(feed.predictions) == 1


def test_a_fault_ends_the_hold_of_the_last_good_value():
    """A good sample at danger level followed by absurd ones does not hold the danger condition."""
    feed = Feed()
    feed.speed(0.0, 6000.0)
    feed.accel(0.001, "DE-accel", 50.0)            # ~56 mm/s r.m.s. at 6000 rpm
    for i in range(1, 60):
        feed.speed(i * 0.1, 6000.0)
        feed.accel(i * 0.1 + 0.001, "DE-accel", 5000.0)
    assert feed.of("severity-zone") == []


def test_not_repeated_and_cleared_after_clear_after_s_of_good_samples():
    feed = Feed()
    feed.speed(0.0, 30000.0)
    feed.speed(1.0, 30000.0)               # repeated fault: no repeated alert, clock restarts
    for i in range(1, 100):
        feed.speed(1.0 + i * 0.1, 6000.0)  # good from 1.1 s; 10.9 s is 9.9 s after the last fault
    assert len(feed.of(RULE)) == 1
    feed.speed(11.0, 6000.0)
    cleared = feed.of(RULE, "cleared")
    assert len(cleared) == 1 and cleared[0].timestamp_ns == ns(11.0) and cleared[0].values["faults"] == 2


@pytest.mark.parametrize("reason", ["non-finite", "negative", "future-timestamp", "timestamp-outlier",
                                    "timestamp-backwards"])
def test_stream_fault_rejections_raise_for_the_sensor(reason):
    feed = Feed()
    feed.rejected(0.0, ACCEL_KEY, reason, detail="amplitude_m_s2 = nan")
    (raised,) = feed.of(RULE)
    assert raised.sensor == "DE-accel" and raised.values["reason"] == reason
    assert "amplitude_m_s2 = nan" in raised.message


@pytest.mark.parametrize("reason", ["invalid-json", "wrong-type", "missing-field", "unknown-field", "oversized"])
def test_malformed_payloads_are_counted_not_alerted(reason):
    feed = Feed()
    feed.rejected(0.0, ACCEL_KEY, reason)
    assert feed.of(RULE) == []
    status = feed.comparator.status("air-blower", ns(0.1))
    assert status["rejected"] == {reason: 1} and status["samples_rejected"] == 1


def test_backwards_timestamps_are_stream_clock_outliers_and_raise_a_fault():
    """The validator passes them; the comparator's stream clock rejects a timestamp more than the
    reorder window (2 s) before the stream's last one (monitor.clock) and says so in the evaluation."""
    rmap = two_peak_map()
    validator = SampleValidator(asset_infos({rmap.asset: rmap}))
    comparator = Comparator(MonitorConfig(), {rmap.asset: rmap})
    alerts, rejections = [], []
    for i, ts_s in enumerate([0.0, 0.1, 0.2 - 5.0, 0.3]):
        now = ns(i * 0.1)
        payload = json.dumps({"timestamp_ns": ns(ts_s), "amplitude_m_s2": 0.1}).encode()
        ev = comparator.evaluate(validator.parse(ACCEL_KEY, payload, now), now)
        alerts += ev.alerts
        rejections += [ev.rejection] if ev.rejection is not None else []
    faults = [a for a in alerts if a.rule == RULE]
    assert len(faults) == 1 and faults[0].values["reason"] == "timestamp-outlier"
    (rej,) = rejections
    assert rej.reason == "timestamp-outlier" and rej.key == ACCEL_KEY and "4.9 s before" in rej.detail
    assert comparator.status(rmap.asset, ns(1))["rejected"] == {"timestamp-outlier": 1}
