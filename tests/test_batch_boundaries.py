"""The one evaluation path (``Comparator.evaluate_batch``) gives the same result for any cut of a
sequence of events into batches: the live worker evaluates whatever its queue holds, offline
replay and backtests batches of ``replay.offline.BATCH_EVENTS`` between ticks and map records,
``monitor.testing`` the samples between two ticks. So the alerts, predictions, clock rejections
and status of a run must not depend on where the batches begin; here on a run with every kind of
alert, rejected records, a wild timestamp, a clock step, an absurd value, an unknown sensor and
two assets whose samples interleave."""

from __future__ import annotations

from dataclasses import replace

import pytest

from monitor.comparator import Comparator
from monitor.config import MonitorConfig
from monitor.events import AccelSample, Rejected, SpeedSample
from monitor.mcap_log import read_log
from monitor.payloads import sample_payload
from monitor.rules.excess_response import balance_grade_scale
from replay.mcap_out import mcap_output
from replay.offline import Tick, replay_items
from replay.simulate import build_scenario, simulate
from replay_helpers import synthetic_map

START_NS = 1_700_000_000_000_000_000
S = 1_000_000_000


def _run_events():
    """Events of two assets: a run-up through the critical speeds with a dwell near one (asset
    'blower'), a run-up with a large unbalance ('other'), with the oddities of a plant."""
    config = MonitorConfig().with_overrides(rules={"excess_response": {"delay_s": 2.0}})
    a, b = synthetic_map(), replace(synthetic_map(zeta=0.08), asset="other", content_hash="")
    scale = balance_grade_scale(config.rules.excess_response.balance_grade_mm_s, a)
    ev_a = simulate(build_scenario("dwell", a, dwell_s=40.0), a, unbalance_scale=scale, start_ns=START_NS, seed=3)
    ev_b = simulate(build_scenario("run-up", b), b, unbalance_scale=4 * scale, start_ns=START_NS, seed=4)
    # and one of its sensors silent for 20 s (stale-data)
    t_silent = ev_b[len(ev_b) // 2].timestamp_ns
    ev_b = [replace(e, asset="other") for e in ev_b
            if not (isinstance(e, AccelSample) and e.sensor == "DE-accel" and 0 <= e.timestamp_ns - t_silent < 20 * S)]
    events = sorted(ev_a + ev_b, key=lambda e: e.receive_ns)
    out = []
    for i, e in enumerate(events):
        out.append(e)
        if i == 300 and isinstance(e, SpeedSample):
            out.append(replace(e, timestamp_ns=e.timestamp_ns + 9 * S // 2))      # a wild timestamp
        if i % 997 == 5:
            out.append(Rejected("blower/other/speed", b'{"speed_rpm": -1}', "negative", "speed_rpm = -1",
                                e.receive_ns))
        if i == 1500 and isinstance(e, AccelSample):
            out.append(replace(e, amplitude_m_s2=1e9))                            # absurd
            out.append(replace(e, sensor="no-such-sensor"))
    # a logged clock rejection of a sample (read back from a log): judged again
    wild = replace(events[400], timestamp_ns=events[400].timestamp_ns + 20 * S)
    out.insert(420, Rejected(f"blower/{wild.asset}/speed" if isinstance(wild, SpeedSample)
                             else f"blower/{wild.asset}/accel/{wild.sensor}",
                             sample_payload(wild), "timestamp-outlier", "x", wild.receive_ns))
    return config, {a.asset: a, "other": b}, out


def _evaluate_in_batches(config, maps, events, size):
    comparator = Comparator(config, maps)
    alerts, predictions, rejections = [], [], []
    for start in range(0, len(events), size):
        result = comparator.evaluate_batch(events[start:start + size])
        alerts += [(start + i, a) for i, a in result.alerts]
        predictions += [(start + i, p) for i, p in result.predictions()]
        rejections += [(start + i, r) for i, r in result.rejections]
        assert result.n_predictions == len(result.predictions())
    last = events[-1].receive_ns
    status = {asset: comparator.status(asset, last) for asset in maps}
    return alerts, predictions, rejections, status


def test_the_same_outputs_for_any_cut_into_batches():
    config, maps, events = _run_events()
    whole = _evaluate_in_batches(config, maps, events, len(events))
    alerts, predictions, rejections, _status = whole
    rules = {a.rule for _i, a in alerts}
    # the run exercises what the batch path must carry across a cut
    assert {"critical-speed-proximity", "critical-speed-passage", "excess-response", "sensor-fault",
            "stale-data", "severity-zone"} <= rules, rules
    assert any(r.reason == "timestamp-outlier" for _i, r in rejections)
    assert len(predictions) > 1000
    for size in (1, 7, 1000):
        assert _evaluate_in_batches(config, maps, events, size) == whole, size


def test_one_event_at_a_time_is_a_batch_of_one():
    config, maps, events = _run_events()
    events = events[:2500]
    comparator = Comparator(config, maps)
    alerts, predictions = [], []
    for i, e in enumerate(events):
        ev = comparator.evaluate(e, e.receive_ns)
        alerts += [(i, a) for a in ev.alerts]
        if ev.prediction is not None:
            predictions.append((i, ev.prediction))
    batched = _evaluate_in_batches(config, maps, events, len(events))
    assert (alerts, predictions) == batched[:2]


@pytest.mark.parametrize("batch_events", [1, 7, 1000])
def test_offline_replay_writes_the_same_log_for_any_batch_size(tmp_path, batch_events):
    config, maps, events = _run_events()
    items = list(events[:3000])
    items.insert(1200, Tick(items[1199].receive_ns + 1))

    def replay(size, name):
        with mcap_output(tmp_path / name) as out:
            result = replay_items(items, Comparator(config, maps), out, batch_events=size)
        messages = read_log(tmp_path / name).messages
        return result, [(m.topic, m.log_time_ns, m.data) for m in messages]

    whole, whole_log = replay(len(items), "whole.mcap")
    part, part_log = replay(batch_events, f"b{batch_events}.mcap")
    assert whole.alerts and whole.rejected and whole.ticks == 1
    assert [a.to_dict() for a in part.alerts] == [a.to_dict() for a in whole.alerts]
    assert (part.samples, part.rejected, part.predictions) == (whole.samples, whole.rejected, whole.predictions)
    assert part_log == whole_log
