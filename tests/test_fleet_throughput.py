"""Issue 12, aggregate throughput: what ``bench/bench_fleet.py`` measures, checked at a small rate.

Two ``blower-monitor run`` processes, each ``--assets`` half of 4 assets, fed by the bench's load
generator (a peer linked to both, real Zenoh on loopback): between them they take every sample
once (each subscribes only its half's keys: it receives and processes exactly its half), drop none,
and each publishes the excess-response alerts of the trigger asset in its half, so the bench's
counts and latencies mean what its README lines say. The speed itself is the bench's job (timed
tests are not); this is the same code path at 300 samples/s.
"""

from __future__ import annotations

import sys

from conftest import REPO

sys.path.insert(0, str(REPO / "bench"))

import bench_fleet  # noqa: E402

RATE = 300          # samples/s: far below any limit, so every sample must be taken in time


def test_two_monitors_each_with_half_the_assets_take_every_sample_once(tmp_path):
    plant = bench_fleet.make_plant(4, tmp_path)
    shards = bench_fleet.halves(plant.assets)
    assert shards == [["b000", "b001"], ["b002", "b003"]] and plant.triggers == ["b000", "b002"]
    steps, finals = bench_fleet.measure(plant, shards, [RATE], 1.0, tmp_path / "run")
    step, = steps
    sent = step["sent"]
    # 1 s of 4 assets x 3 streams at 300/s (less the two trigger streams' regular samples), plus
    # the triggers: a count the generator reports, checked against the monitors' own counters
    assert 250 <= sent <= 320, sent
    first, second = step["monitors"]
    assert first["overflow"] == second["overflow"] == 0
    assert first["taken"] == first["processed"] and second["taken"] == second["processed"]   # its half only
    assert first["processed"] + second["processed"] == sent         # between them every sample, once
    assert step["sustained"], step["monitors"]
    for final in finals:
        assert final["queue_overflow"] == 0 and final["log_overflow"] == 0
        assert final["other_shard"] == 0          # the other half's samples are not sent to it
        assert final["received"] == final["accepted"] and not final["rejected"]
    assert finals[0]["received"] == first["processed"] and finals[1]["received"] == second["processed"]
    # the trigger asset in each half toggled (at most every 10 ms, at least once per cycle of the
    # generator's puts: 25 cycles/s here): every trigger raised or cleared exactly one alert (one
    # monitor, not both, evaluated the asset)
    assert step["alerts"] == step["triggers"] and min(step["triggers"].values()) >= 15
    assert all(final["alerts_published"] >= step["triggers"][t] for final, t in zip(finals, plant.triggers))
    assert len(step["latency_ms"]) == sum(step["triggers"].values())
