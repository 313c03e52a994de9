"""A log's 1X phasors as columns (monitor/log_phasors.py): real MCAP files written and read back."""

from __future__ import annotations

import numpy as np
import pytest

from model.phase import phase_lag_deg
from monitor.events import AccelSample
from monitor.log_phasors import LogPhasorError, phasor_columns, read_log_phasors
from replay.mcap_out import mcap_output
from replay.simulate import NoiseModel, Scenario, simulate
from replay_helpers import synthetic_map

START_NS = 1_700_000_000_000_000_000
QUIET = NoiseModel(speed_sigma_rpm=0.0, amplitude_sigma_rel=0.0, phase_sigma_deg=0.0)


def _write(path, samples):
    with mcap_output(path) as log:
        for s in samples:
            log.write_sample(s)
    return path


def _run_up():
    return Scenario(name="ramp", description="", duration_s=10.0, speed_knots=((0.0, 1000.0), (10.0, 6000.0)),
                    unbalance_knots=((0.0, 1.0),), noise=QUIET)


def test_log_phasors_are_the_map_readings_at_the_logged_speeds(tmp_path):
    rmap = synthetic_map()
    samples = simulate(_run_up(), rmap, unbalance_scale=1.0, start_ns=START_NS)
    got = read_log_phasors(_write(tmp_path / "run.mcap", samples))
    assert got.asset == rmap.asset and set(got.sensor_names) == set(rmap.sensor_names)
    n_ticks = 101
    assert len(got) == 2 * n_ticks and got.dropped_no_phase == 0 and got.dropped_no_speed == 0
    # speed: the same tick's speed sample (timestamps equal, as-of join at or before)
    expected_speed = 1000.0 + 500.0 * (got.timestamp_ns - START_NS) / 1e9
    np.testing.assert_allclose(got.speed_rpm, expected_speed, rtol=1e-12)
    for name in rmap.sensor_names:
        rows = got.for_sensor(name)
        model = np.interp(got.speed_rpm[rows], rmap.speed_rpm, np.abs(rmap.sensor_phasor(name)))
        np.testing.assert_allclose(np.abs(got.phasor[rows]), model, rtol=1e-9)
        lag = np.interp(got.speed_rpm[rows], rmap.speed_rpm, np.unwrap(-np.angle(rmap.sensor_phasor(name))))
        diff = (phase_lag_deg(got.phasor[rows]) - np.degrees(lag) + 180.0) % 360.0 - 180.0
        assert np.max(np.abs(diff)) < 1e-6


def test_as_of_join_takes_the_latest_speed_at_or_before_and_drops_stale():
    got = phasor_columns("x.mcap", "a", [0, 10, 20], [100.0, 200.0, 300.0], ["s", "s", "s", "s"],
                         [5, 10, 25, 20 + 3 * 10**9], [1.0, 2.0, 3.0, 4.0], [0.0, 90.0, 180.0, 0.0])
    np.testing.assert_array_equal(got.speed_rpm, [100.0, 200.0, 300.0])
    np.testing.assert_allclose(got.phasor, [1.0, -2.0j, -3.0], atol=1e-12)
    assert got.dropped_no_speed == 1


def test_a_log_without_phase_is_one_clear_error(tmp_path):
    samples = simulate(_run_up(), synthetic_map(), unbalance_scale=1.0, start_ns=START_NS)
    for s in samples:
        if isinstance(s, AccelSample):
            s.phase_deg = None
    path = _write(tmp_path / "nophase.mcap", samples)
    with pytest.raises(LogPhasorError, match=r"nophase\.mcap: the 1X samples of asset 'air-blower' carry no phase_deg"):
        read_log_phasors(path)
    with pytest.raises(LogPhasorError, match="no samples of asset 'fan'"):
        read_log_phasors(path, asset="fan")
