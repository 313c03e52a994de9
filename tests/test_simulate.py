"""The simulated plant: physically consistent with the map, reproducible, scenarios as specified."""

from __future__ import annotations

import numpy as np
import pytest

from model.units import rpm_to_rad_s
from monitor.events import AccelSample, SpeedSample
from replay.simulate import (
    SCENARIOS,
    NoiseModel,
    Scenario,
    build_scenario,
    grade_unbalance_scale,
    simulate,
    with_noise,
)
from replay_helpers import SYNTHETIC_CRITICALS_RPM, synthetic_map

START_NS = 1_700_000_000_000_000_000
QUIET = NoiseModel(speed_sigma_rpm=0.0, amplitude_sigma_rel=0.0, phase_sigma_deg=0.0)


@pytest.fixture(scope="module")
def rmap():
    return synthetic_map()


def _accel(events, sensor):
    return [e for e in events if isinstance(e, AccelSample) and e.sensor == sensor]


def _speeds(events):
    return [e for e in events if isinstance(e, SpeedSample)]


def test_same_seed_same_samples_other_seed_other_noise(rmap):
    sc = build_scenario("run-up", rmap, run_up_s=5.0, steady_s=1.0)
    a = simulate(sc, rmap, unbalance_scale=1.0, start_ns=START_NS, seed=7)
    b = simulate(sc, rmap, unbalance_scale=1.0, start_ns=START_NS, seed=7)
    c = simulate(sc, rmap, unbalance_scale=1.0, start_ns=START_NS, seed=8)
    assert a == b
    assert [e.timestamp_ns for e in a] == [e.timestamp_ns for e in c]
    assert a != c


def test_noise_free_amplitude_is_the_closed_form_response_times_the_unbalance(rmap):
    """Closed form of the two SDOF modes, evaluated at the sample's own speed (independent of the
    map's grid): 1X acceleration = W^2 |X(W)| x unbalance multiple, within the grid's interpolation."""
    sc = with_noise(build_scenario("run-up", rmap, run_up_s=20.0, steady_s=2.0), QUIET)
    scale = 1.7
    events = simulate(sc, rmap, unbalance_scale=scale, start_ns=START_NS)
    speeds = {e.timestamp_ns: e.speed_rpm for e in _speeds(events)}
    nde = _accel(events, "NDE-accel")
    w = rpm_to_rad_s(np.array([speeds[e.timestamp_ns] for e in nde]))
    x = np.zeros_like(w, dtype=complex)
    for nc, m, phi in zip(SYNTHETIC_CRITICALS_RPM, (300.0, 250.0), (0.10, 0.05)):
        wk = rpm_to_rad_s(nc)
        x += phi * (2.6e-3 / m) * w**2 / (wk**2 - w**2 + 2j * 0.05 * wk * w)
    closed = w**2 * np.abs(x) * scale * float(sc.unbalance_ratio_at(0.0))
    measured = np.array([e.amplitude_m_s2 for e in nde])
    # away from the sharp peaks linear interpolation on a 10 rpm grid is within 1 %
    away = np.all(np.abs(np.array([speeds[e.timestamp_ns] for e in nde])[:, None]
                         - np.array(SYNTHETIC_CRITICALS_RPM)) > 100.0, axis=1)
    assert away.sum() > 100
    np.testing.assert_allclose(measured[away], closed[away], rtol=0.01)
    # and the phase is the lag of the acceleration -W^2 X behind the keyphasor (interfaces.md "Phase")
    phase = np.array([e.phase_deg for e in nde])
    assert np.all((phase >= 0.0) & (phase < 360.0))
    expected_phase = -np.degrees(np.angle(-(w**2) * x))
    diff = (phase - expected_phase + 180.0) % 360.0 - 180.0
    assert np.max(np.abs(diff[away])) < 1.0


def test_measured_over_predicted_is_the_scenario_unbalance_ratio(rmap):
    sc = with_noise(build_scenario("unbalance-growth", rmap, growth_s=10.0, hold_s=2.0), QUIET)
    scale = grade_unbalance_scale(rmap)
    events = simulate(sc, rmap, unbalance_scale=scale, start_ns=START_NS)
    for e in _accel(events, "DE-accel")[::10]:
        predicted = rmap.predict_acceleration_m_s2("DE-accel", rmap.working_speed_rpm, scale)
        t_s = (e.timestamp_ns - START_NS) / 1e9
        assert e.amplitude_m_s2 / predicted == pytest.approx(float(sc.unbalance_ratio_at(t_s)), rel=1e-9)


def test_grade_scale_follows_iso_21940(rmap):
    # U_per [g mm] = 9549 G m / n (standards.md "Balance quality")
    u_g_mm = 9549.0 * 6.3 * rmap.rotor_mass_kg / rmap.working_speed_rpm
    assert grade_unbalance_scale(rmap) * rmap.reference_unbalance_kg_m == pytest.approx(u_g_mm * 1e-6, rel=1e-3)


def test_noise_has_the_stated_spread(rmap):
    sc = build_scenario("sensor-dropout", rmap, silent_s=0.0, before_s=200.0, after_s=0.0)
    events = simulate(sc, rmap, unbalance_scale=1.0, start_ns=START_NS, seed=3)
    amp = np.array([e.amplitude_m_s2 for e in _accel(events, "NDE-accel")])
    rel = amp / rmap.predict_acceleration_m_s2("NDE-accel", 6000.0, 0.8) - 1.0
    assert abs(np.std(rel) - sc.noise.amplitude_sigma_rel) < 0.2 * sc.noise.amplitude_sigma_rel
    assert abs(np.mean(rel)) < 0.005


def test_samples_are_in_time_order_at_the_sample_rate(rmap):
    sc = build_scenario("coast-down", rmap, steady_s=2.0, coast_s=5.0)
    events = simulate(sc, rmap, unbalance_scale=1.0, start_ns=START_NS)
    ts = [e.timestamp_ns for e in events]
    assert ts == sorted(ts)
    speed_ts = np.array([e.timestamp_ns for e in _speeds(events)])
    assert set(np.diff(speed_ts)) == {int(1e9 / sc.sample_rate_hz)}
    assert all(e.receive_ns > e.timestamp_ns for e in events)
    assert {e.asset for e in events} == {"air-blower"}


def test_run_up_and_coast_down_cross_both_criticals(rmap):
    up = with_noise(build_scenario("run-up", rmap), QUIET)
    down = with_noise(build_scenario("coast-down", rmap), QUIET)
    for sc, first_below in ((up, True), (down, False)):
        speeds = np.array([e.speed_rpm for e in _speeds(simulate(sc, rmap, unbalance_scale=1.0, start_ns=START_NS))])
        for nc in SYNTHETIC_CRITICALS_RPM:
            assert (speeds[0] < nc) == first_below and (speeds[-1] > nc) == first_below
        assert np.all(np.diff(speeds) >= 0) if first_below else np.all(np.diff(speeds) <= 0)
        assert [a.rule for a in sc.expected_alerts] == ["critical-speed-passage"] * 4
    assert speeds[0] == pytest.approx(rmap.working_speed_rpm)


def test_dwell_holds_near_the_first_critical(rmap):
    sc = with_noise(build_scenario("dwell", rmap, dwell_s=20.0, offset_pct=-3.0), QUIET)
    speeds = np.array([e.speed_rpm for e in _speeds(simulate(sc, rmap, unbalance_scale=1.0, start_ns=START_NS))])
    near = np.abs(speeds - 2167.0 * 0.97) < 1.0
    assert near.sum() / sc.sample_rate_hz == pytest.approx(20.0, abs=0.3)


def test_dropout_silences_only_its_sensor_in_its_window(rmap):
    sc = build_scenario("sensor-dropout", rmap, sensor="DE-accel", silent_s=3.0, before_s=2.0, after_s=2.0)
    events = simulate(sc, rmap, unbalance_scale=1.0, start_ns=START_NS)
    de_t = np.array([(e.timestamp_ns - START_NS) / 1e9 for e in _accel(events, "DE-accel")])
    nde_t = np.array([(e.timestamp_ns - START_NS) / 1e9 for e in _accel(events, "NDE-accel")])
    assert not np.any((de_t >= 2.0) & (de_t < 5.0))
    assert len(nde_t) == len(_speeds(events)) == 71
    assert len(de_t) == 71 - 30
    assert [(a.rule, a.state, a.sensor) for a in sc.expected_alerts] == [
        ("stale-data", "raised", "DE-accel"), ("stale-data", "cleared", "DE-accel")]


def test_every_named_scenario_builds_and_declares_its_alerts(rmap):
    assert {"run-up", "dwell", "unbalance-growth", "sensor-dropout", "coast-down"} <= set(SCENARIOS)
    for name in SCENARIOS:
        sc = build_scenario(name, rmap)
        assert sc.name == name and sc.expected_alerts, name


def test_unknown_scenario_is_refused_with_the_valid_names(rmap):
    with pytest.raises(ValueError, match=r"unknown scenario 'spin'.*run-up"):
        build_scenario("spin", rmap)


def test_scenario_rejects_unordered_knots():
    with pytest.raises(ValueError, match="speed_knots must be non-empty and ordered"):
        Scenario(name="x", description="", duration_s=1.0, speed_knots=((1.0, 10.0), (0.0, 5.0)),
                 unbalance_knots=((0.0, 1.0),))


def test_one_permissible_the_plant_the_excess_response_prediction_and_balance_read_alike(tmp_path):
    """The reference blower: its [[unbalance]] 2.652e-3 kg m sits on the impeller, whose mass share
    (380.8 kg, lever rule) permits 9549 x 6.3 x 380.8 / 6000 = 3818 g mm at G6.3. The scale that
    the monitor's excess-response prediction and the default plant both use is that over the
    reference (not the whole rotor's 573.8 kg: 5753 g mm); the prediction at ratio 1 is the
    influence coefficients times the impeller's permissible (a second path); and `balance` on the
    default plant (no --truth, HEALTHY 0.8 x) reads 0.8 x permissible on the impeller."""
    import json
    import os
    import subprocess
    import sys
    from pathlib import Path

    import model
    from model.balance import permissible_unbalance_kg_m
    from monitor.rules.excess_response import balance_grade_scale

    rotor_file = Path(__file__).resolve().parents[1] / "model" / "rotors" / "air_blower.toml"
    rotor = model.load_rotor(rotor_file)
    rmap = model.compute_response_map(rotor)
    u_per = float(permissible_unbalance_kg_m(6.3, rmap.plane_masses_kg[rmap.plane_index("impeller")], 6000.0))
    assert u_per * 1e6 == pytest.approx(9549 * 6.3 * 380.8 / 6000.0, rel=1e-3)
    scale = balance_grade_scale(6.3, rmap)
    assert scale == pytest.approx(u_per / 2.652e-3, rel=1e-9) and grade_unbalance_scale(rmap) == scale
    k = int(np.argmin(np.abs(rmap.speed_rpm - 6000.0)))
    for s in rmap.sensor_names:
        i = rmap.sensor_index(s)
        at_permissible = abs(rmap.influence[i, rmap.plane_index("impeller"), k] * u_per)
        assert rmap.predict_acceleration_m_s2(s, rmap.speed_rpm[k], scale) == pytest.approx(at_permissible, rel=1e-6)
    bindir = Path(sys.executable).parent
    env = dict(os.environ, PATH=str(bindir) + os.pathsep + os.environ.get("PATH", ""))
    log = tmp_path / "plant.mcap"
    subprocess.run([str(bindir / "blower-replay"), "simulate", str(rotor_file), "--scenario", "run-up",
                    "--set", "run_up_s=10", "--set", "steady_s=20", "-o", str(log), "--no-progress"],
                   check=True, capture_output=True, timeout=120, env=env, stdin=subprocess.DEVNULL)
    out = subprocess.run([str(bindir / "blower-model"), "balance", str(rotor_file), str(log), "--json"],
                         check=True, capture_output=True, text=True, timeout=120, env=env, stdin=subprocess.DEVNULL)
    impeller = json.loads(out.stdout)["planes"][0]
    assert impeller["name"] == "impeller"
    # 2 % / 1 deg noise over 200 readings per sensor at one speed: the impeller to well under 2 %
    assert impeller["ratio_to_permissible"] == pytest.approx(0.8, rel=0.02)
