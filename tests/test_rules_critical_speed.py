"""critical-speed-proximity and critical-speed-passage.

Band of each critical Nc (monitor.rules.critical_speed_proximity): margin 100 |N - Nc| / N below the
API 684 required margin of the side N is on (standards.md): above Nc the critical is below the
operating speed, SM = min(16, 17 (1 - 1/(AF - 1.5))) %; below Nc it is above the operating speed,
SM_above = min(26, 10 + 17 (1 - 1/(AF - 1.5))) %; i.e. Nc / (1 + SM_above) < N < Nc / (1 - SM).
Computed here from the map's AF with the formulas, not with the rule's own helpers.
"""

from __future__ import annotations

import pytest

from tests.comparator_helpers import Feed, ns, two_peak_map

RULE = "critical-speed-proximity"
PASSAGE = "critical-speed-passage"


def required_sm_pct(af):
    return 0.0 if af < 2.5 else min(16.0, 17.0 * (1.0 - 1.0 / (af - 1.5)))


def required_sm_above_pct(af):
    return 0.0 if af < 2.5 else min(26.0, 10.0 + 17.0 * (1.0 - 1.0 / (af - 1.5)))


def band(rmap, k):
    """(Nc, SM of the upper side as a fraction, low edge, high edge)."""
    nc = float(rmap.critical_speeds_rpm[k])
    af = float(rmap.amplification_factors[k])
    sm, sm_above = required_sm_pct(af) / 100.0, required_sm_above_pct(af) / 100.0
    return nc, sm, nc / (1 + sm_above), nc / (1 - sm)


def speed_at_margin(nc, margin_pct, above=True):
    """The speed whose margin from nc (referred to the speed) is margin_pct."""
    m = margin_pct / 100.0
    return nc / (1 - m) if above else nc / (1 + m)


def hold(feed, t_from, t_to, speed_rpm, period_s=0.1):
    for i in range(int(round((t_to - t_from) / period_s))):
        feed.speed(t_from + i * period_s, speed_rpm)


def ramp(feed, t0, speed_from, speed_to, rate_rpm_s, period_s=0.1, amplitudes=True):
    """Speed samples at 10 Hz along a linear ramp; 1X samples equal to the prediction when asked."""
    n = int(abs(speed_to - speed_from) / rate_rpm_s / period_s) + 1
    sign = 1 if speed_to > speed_from else -1
    fed = []
    for i in range(n):
        t = t0 + i * period_s
        speed = speed_from + sign * rate_rpm_s * i * period_s
        feed.speed(t, speed)
        if amplitudes:
            for sensor in feed.map.sensor_names:
                amp = feed.map.predict_acceleration_m_s2(sensor, speed, 2.0)
                feed.accel(t + 0.001, sensor, amp)
                fed.append((speed, sensor, amp))
    return t0 + n * period_s, fed


def test_bands_are_the_api_684_margins():
    feed = Feed()
    (info1, info2) = feed.comparator.status(feed.map.asset, ns(0))["critical_speeds"]
    for k, info in enumerate((info1, info2)):
        nc, sm, low, high = band(feed.map, k)
        assert info["required_margin_pct"] == pytest.approx(sm * 100)
        assert info["band_rpm"] == pytest.approx([low, high])


@pytest.mark.parametrize("k", [0, 1])
@pytest.mark.parametrize("edge", ["low", "high"])
def test_just_inside_the_band_raises_after_the_dwell_just_outside_never(k, edge):
    rmap = two_peak_map()
    nc, sm, low, high = band(rmap, k)
    inside, outside = (low + 2.0, low - 2.0) if edge == "low" else (high - 2.0, high + 2.0)
    feed = Feed(response_map=rmap)
    hold(feed, 0, 60, outside)
    assert feed.of(RULE) == [] and feed.of(PASSAGE) == []
    feed = Feed(response_map=rmap)
    hold(feed, 0, 29.95, inside)
    assert feed.of(RULE) == []
    hold(feed, 29.95, 31, inside)
    (raised,) = feed.of(RULE)
    assert raised.state == "raised" and raised.severity == "warning" and raised.timestamp_ns == ns(30.0)
    assert raised.values["critical_speed_rpm"] == pytest.approx(nc)
    assert raised.values["margin_pct"] == pytest.approx(100 * abs(inside - nc) / inside)
    # the side's own API 684 formula: below Nc the critical is above the operating speed
    af = float(rmap.amplification_factors[k])
    assert raised.values["required_margin_pct"] == pytest.approx(required_sm_above_pct(af) if edge == "low" else 100 * sm)
    assert f"{nc:.0f} rpm" in raised.message


def test_dwell_clears_only_outside_the_hysteresis_band():
    feed = Feed()
    nc, sm, low, high = band(feed.map, 0)
    hold(feed, 0, 31, nc * 1.02)
    assert len(feed.of(RULE, "raised")) == 1
    hold(feed, 31, 60, speed_at_margin(nc, 100 * sm + 1.0))      # outside the band, inside SM + 2 %
    assert feed.of(RULE, "cleared") == []
    hold(feed, 60, 61, speed_at_margin(nc, 100 * sm + 2.5))
    (cleared,) = feed.of(RULE, "cleared")
    assert cleared.timestamp_ns == ns(60.0)
    assert feed.of(PASSAGE) == []        # a dwell is not a passage
    hold(feed, 61, 120, speed_at_margin(nc, 100 * sm + 2.5))
    assert len(feed.of(RULE)) == 2       # raised once, cleared once


def test_run_up_at_realistic_rate_is_two_passages_and_no_alarm():
    """100 rpm/s: the widest band (about 1580 rpm around 4819) takes 16 s, less than the 30 s dwell."""
    feed = Feed()
    end, fed = ramp(feed, 0.0, 500.0, 6500.0, 100.0)
    hold(feed, end, end + 60, 6500.0)
    assert feed.of(RULE) == []
    passages = feed.of(PASSAGE)
    assert [(a.state, a.severity) for a in passages] == [("raised", "info"), ("cleared", "info")] * 2
    for k, raised in enumerate(passages[::2]):
        nc, sm, low, high = band(feed.map, k)
        v = raised.values
        assert v["critical_speed_rpm"] == pytest.approx(nc) and v["direction"] == "run-up"
        inside = [(amp, sensor, s) for s, sensor, amp in fed if low < s < high]
        peak_amp, peak_sensor, peak_speed = max(inside)
        assert v["peak_amplitude_m_s2"] == pytest.approx(peak_amp)
        assert v["peak_sensor"] == peak_sensor and v["peak_speed_rpm"] == pytest.approx(peak_speed)
        assert (high - low) / 100.0 - 0.2 <= v["duration_s"] <= (high - low) / 100.0 + 0.2
        assert v["entry_speed_rpm"] < low and v["exit_speed_rpm"] > high


def test_coast_down_passage():
    feed = Feed()
    hold(feed, 0, 5, 6000.0)
    ramp(feed, 5.0, 6000.0, 1000.0, 100.0)
    assert feed.of(RULE) == []
    raised = feed.of(PASSAGE, "raised")
    assert [a.values["direction"] for a in raised] == ["coast-down", "coast-down"]
    assert [round(a.values["critical_speed_rpm"]) for a in raised] == [4819, 2167]


def test_slow_run_up_dwells_and_alarms():
    """At 10 rpm/s the second critical's band takes 158 s: a dwell, not a passage."""
    feed = Feed()
    ramp(feed, 0.0, 3500.0, 6500.0, 10.0, amplitudes=False)
    raised = feed.of(RULE, "raised")
    assert len(raised) == 1 and raised[0].values["critical_speed_rpm"] == pytest.approx(4819.0)
    assert len(feed.of(RULE, "cleared")) == 1
    assert feed.of(PASSAGE) == []


def test_two_samples_straddling_the_band_are_a_passage_without_peak():
    feed = Feed()
    feed.speed(0.0, 1000.0)
    feed.speed(0.1, 6500.0)
    raised = feed.of(PASSAGE, "raised")
    assert len(raised) == 2 and all(a.values["peak_amplitude_m_s2"] is None for a in raised)


def test_a_visit_that_turns_back_is_not_a_passage():
    feed = Feed()
    nc, sm, low, high = band(feed.map, 0)
    hold(feed, 0, 1, low - 50)
    hold(feed, 1, 5, (low + nc) / 2)
    hold(feed, 5, 6, low - 50)
    assert feed.of(PASSAGE) == [] and feed.of(RULE) == []


def test_critically_damped_mode_has_no_band():
    """standards.md: AF < 2.5 needs no separation margin."""
    rmap = two_peak_map(zeta=(0.25, 0.03))
    assert rmap.amplification_factors[0] < 2.5
    feed = Feed(response_map=rmap)
    statuses = feed.comparator.status(rmap.asset, ns(0))["critical_speeds"]
    assert [round(s["critical_speed_rpm"]) for s in statuses] == [4819]
    hold(feed, 0, 60, 2167.0)
    assert feed.of(RULE) == []


def test_dwell_interrupted_by_a_speed_gap_restarts():
    """A speed stream silent longer than its stale timeout breaks the continuity of the dwell."""
    feed = Feed()
    nc = band(feed.map, 0)[0]
    hold(feed, 0, 20, nc)
    hold(feed, 26, 50, nc)               # 6 s gap > 5 s speed timeout: dwell counts from 26 s
    assert feed.of(RULE) == []
    hold(feed, 50, 57, nc)
    (raised,) = feed.of(RULE, "raised")
    assert raised.timestamp_ns == ns(56.0)


def test_dwell_raised_at_its_deadline_by_the_next_sample_not_by_a_tick():
    """Measurement time: a tick (the monitor's clock) cannot know whether samples measured before the
    deadline are still on their way, so the next sample past the deadline fires it, at the deadline."""
    feed = Feed()
    nc = band(feed.map, 1)[0]
    hold(feed, 0, 28, nc)                # last sample 27.9 s; held for up to 5 s
    assert feed.tick(29.99) == [] and feed.tick(31.0) == []
    feed.speed(31.0, 6000.0)             # far outside the band, after the deadline
    raised, cleared = feed.of(RULE)
    assert raised.state == "raised" and raised.timestamp_ns == ns(30.0)
    assert cleared.state == "cleared" and cleared.timestamp_ns == ns(31.0)
