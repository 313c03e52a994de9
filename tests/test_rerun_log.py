"""The Rerun recording: what is written reads back with Rerun's own reader (``rerun.chunk.RrdReader``)."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from model.api684 import separation_band_rpm
from monitor.events import AccelSample, Alert, SpeedSample
from monitor.rerun_log import RerunLog

from conftest import read_rrd

T0 = 1_765_000_000_000_000_000
ASSET = "air-blower"


def test_recording_reads_back_with_every_sample(tmp_path, response_map):
    path = tmp_path / "monitor.rrd"
    n = 3_000
    with RerunLog.open(path, max_buffered_rows=1_000, reference_interval_s=0.0) as rec:   # several batches
        rec.set_map(ASSET, response_map)
        for i in range(n):
            t = T0 + i * 1_000_000
            rec.log_speed(SpeedSample(ASSET, t, 1000.0 + i, t))
            predicted = np.nan if i == 7 else 0.25
            rec.log_accel(AccelSample(ASSET, "DE-accel", t, 0.5 + i * 1e-3, "1x-peak", t), predicted)
            rec.log_accel(AccelSample(ASSET, "DE-accel", t, 2.0, "overall-rms", t))
            if i in (10, 2000):
                rec.log_alert(Alert(t, ASSET, "excess-response", "raised" if i == 10 else "cleared",
                                    "alarm", f"event {i}", "DE-accel"))
    data = read_rrd(path)
    speed = data[f"/{ASSET}/speed/measured"]
    assert speed["scalars"] == [1000.0 + i for i in range(n)]
    assert speed["time"] == [T0 + i * 1_000_000 for i in range(n)]
    pairs = data[f"/{ASSET}/accel/DE-accel"]
    assert pairs["time"] == speed["time"]
    measured, predicted = pairs["scalars"][0::2], pairs["scalars"][1::2]   # two series per row
    assert measured == pytest.approx([0.5 + i * 1e-3 for i in range(n)])
    assert predicted[:7] == [0.25] * 7 and math.isnan(predicted[7]) and predicted[8:] == [0.25] * (n - 8)
    assert data[f"/{ASSET}/accel/DE-accel/overall-rms"]["scalars"] == [2.0] * n
    alerts = data[f"/{ASSET}/alerts"]
    assert alerts["text"] == ["[raised] excess-response DE-accel: event 10",
                              "[cleared] excess-response DE-accel: event 2000"]
    assert alerts["level"] == ["ERROR", "ERROR"]
    # reference lines: each critical speed and its margin band, constant over the recorded span
    for k, (nc, af) in enumerate(zip(response_map.critical_speeds_rpm, response_map.amplification_factors), 1):
        line = data[f"/{ASSET}/speed/critical-{k}"]
        assert set(line["scalars"]) == {float(nc)}
        assert min(line["time"]) == T0 and max(line["time"]) == T0 + (n - 1) * 1_000_000
        low, high = separation_band_rpm(float(nc), float(af))
        for edge, value in (("low", low), ("high", high)):
            values = data[f"/{ASSET}/speed/critical-{k}-margin-{edge}"]["scalars"]
            assert len(values) == len(line["scalars"]) and values == pytest.approx([value] * len(values))


def test_close_is_idempotent_and_open_needs_a_sink(tmp_path):
    rec = RerunLog.open(tmp_path / "a.rrd")
    rec.log_speed(SpeedSample(ASSET, T0, 1.0, T0))
    rec.close()
    rec.close()
    assert read_rrd(tmp_path / "a.rrd")[f"/{ASSET}/speed/measured"]["scalars"] == [1.0]
    with pytest.raises(ValueError, match="give a path"):
        RerunLog.open(None)


def test_maybe_flush_waits_for_the_interval(tmp_path):
    rec = RerunLog.open(tmp_path / "b.rrd", flush_interval_s=3600.0)
    rec.log_speed(SpeedSample(ASSET, T0, 1.0, T0))
    rec.maybe_flush()
    assert rec.rows_sent == 0 and math.isfinite(rec.flush_interval_s)
    rec.close()
    assert rec.rows_sent == 1


def test_a_trickle_waits_for_rows_but_not_longer_than_max_stale_and_alerts_do_not_wait(tmp_path):
    """One ``send_columns`` per entity per flush: at a trickle the next flush waits for ``min_rows``
    rows per entity (at most ``max_stale_s``), a busy stream flushes every ``flush_interval_s``, and
    an alert is sent within ``flush_interval_s`` on its own. Sleeps are lower bounds: every "not
    yet" below has 0.9 s of margin to ``max_stale_s``."""
    path = tmp_path / "c.rrd"
    rec = RerunLog.open(path, flush_interval_s=0.02, max_stale_s=1.0, min_rows=64)
    t = iter(range(T0, T0 + 10**12, 1_000_000))

    def speed(n=1):
        for _ in range(n):
            ts = next(t)
            rec.log_speed(SpeedSample(ASSET, ts, 1000.0, ts))

    def flushed_after(wait_s):
        before = rec.rows_sent
        rec.maybe_flush()          # the first call after a row starts its age
        time.sleep(wait_s)
        rec.maybe_flush()
        return rec.rows_sent - before

    speed()
    assert flushed_after(0.03) == 1            # 1 row in 0.03 s: ~33 rows/s, the next period 64/33 s -> 1 s
    speed()
    assert flushed_after(0.05) == 0            # a trickle waits
    ts = next(t)
    rec.log_alert(Alert(ts, ASSET, "excess-response", "raised", "alarm", "x", "DE-accel"))
    assert flushed_after(0.03) == 1            # ... but not the alert (alone: the speed row still waits)
    time.sleep(1.0)
    rec.maybe_flush()
    assert rec.rows_sent == 3                  # max_stale_s reached
    speed(2_000)
    rec.maybe_flush()
    time.sleep(1.0)
    rec.maybe_flush()                          # 2 000 rows/s: the period is back at flush_interval_s
    speed()
    assert flushed_after(0.05) == 1
    rec.close()
    assert len(read_rrd(path)[f"/{ASSET}/speed/measured"]["scalars"]) == rec.rows_sent - 1 == 2_003
