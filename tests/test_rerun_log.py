"""The Rerun recording: what is written reads back with Rerun's own reader (``rerun.chunk.RrdReader``)."""

from __future__ import annotations

import math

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
