"""The live unbalance estimate and ``unbalance-grade`` (monitor.unbalance_estimate, rules.unbalance_grade).

The readings fed in come from the model's *reference-unbalance* response (one forcing column with
the true heavy spots as the rotor's [[unbalance]]), the estimate inverts the *influence
coefficients* (one column per plane): two code paths of the TMM, so a recovered heavy spot checks
superposition, the phase convention and the least squares together."""

from __future__ import annotations

import numpy as np
import pytest

from model.phase import phase_lag_deg
from model.response import compute_response_map
from monitor.config import UnbalanceGradeConfig
from monitor.rules.unbalance_grade import UnbalanceGrade
from monitor.unbalance_estimate import UnbalanceEstimator
from tests.rotor_helpers import build, rotor_dict

GRID_RPM = np.linspace(5000.0, 7000.0, 201)   # 10 rpm steps; 6000 rpm is a grid point
#: ISO 21940-11 at G6.3, 6000 rpm, the planes' mass shares (README "Balancing")
TRUTH = {"impeller": (3.0, 120.0), "pulley": (1.0, 250.0)}   # x permissible, heavy-spot angle [deg]


def _maps():
    """(monitor's map with its planes, the truth's sensor readings at 6000 rpm, permissible per plane)."""
    data = rotor_dict("air_blower")
    model_map = compute_response_map(build(data), GRID_RPM)
    perm = {n: 6.3e-3 * m / (6000 * np.pi / 30) for n, m in zip(model_map.plane_names, model_map.plane_masses_kg)}
    truth = dict(data)
    truth["unbalance"] = [{"disk": name, "magnitude": k * perm[name], "phase_deg": angle}
                          for name, (k, angle) in TRUTH.items()]
    truth_map = compute_response_map(build(truth), GRID_RPM)
    i = int(np.flatnonzero(GRID_RPM == 6000.0)[0])
    readings = {s: truth_map.sensor_phasor(s)[i] for s in truth_map.sensor_names}
    return model_map, readings, perm


@pytest.fixture(scope="module")
def maps():
    return _maps()


def _feed(estimator, readings, seconds, rate_hz=10.0, t0_ns=0, amp_noise=0.0, phase_noise_deg=0.0, seed=1):
    rng = np.random.default_rng(seed)
    out = []
    for k in range(int(seconds * rate_hz)):    # bounded: seconds x rate samples per sensor
        t = t0_ns + int(k * 1e9 / rate_hz)
        for sensor, q in readings.items():
            amp = abs(q) * (1 + amp_noise * rng.standard_normal())
            lag = float(phase_lag_deg(q)) + phase_noise_deg * rng.standard_normal()
            out += [e for _row, e in estimator.observe([sensor], [t], [6000.0], [amp], [lag])]
    return out


def test_noise_free_readings_give_the_true_heavy_spots(maps):
    model_map, readings, perm = maps
    est = UnbalanceEstimator("air-blower", model_map, UnbalanceGradeConfig(), 6.3)
    estimates = _feed(est, readings, seconds=12)
    assert len(estimates) == 2          # at 5 s (window full), 10 s
    planes = {p["name"]: p for p in estimates[-1].planes}
    for name, (k, angle) in TRUTH.items():
        # same grid speed, two TMM paths: agreement to solver precision
        assert planes[name]["unbalance_kg_m"] == pytest.approx(k * perm[name], rel=1e-6)
        assert planes[name]["angle_deg"] == pytest.approx(angle, abs=1e-4)
        assert planes[name]["ratio_to_permissible"] == pytest.approx(k, rel=1e-6)
        assert planes[name]["equivalent_grade_mm_s"] == pytest.approx(6.3 * k, rel=1e-6)
        assert planes[name]["correction"]["angle_deg"] == pytest.approx((angle + 180) % 360, abs=1e-4)


def test_noisy_readings_within_their_uncertainty(maps):
    model_map, readings, perm = maps
    est = UnbalanceEstimator("air-blower", model_map, UnbalanceGradeConfig(), 6.3)
    e = _feed(est, readings, seconds=6, amp_noise=0.02, phase_noise_deg=2.0)[-1]
    for p in e.planes:
        k, angle = TRUTH[p["name"]]
        # 2 % / 2 deg scatter per reading, 60 readings per sensor: the mean error is ~0.3 %; the
        # two-plane inversion amplifies it by the coefficients' condition: 4 sigma of the stated uncertainty
        true_u = k * perm[p["name"]] * np.exp(1j * np.deg2rad(angle))
        got = p["unbalance_kg_m"] * np.exp(1j * np.deg2rad(p["angle_deg"]))
        assert abs(got - true_u) < 4 * p["uncertainty_kg_m"] + 1e-12
        assert p["uncertainty_kg_m"] > 0


def test_no_estimate_off_a_steady_speed_or_without_phase(maps):
    model_map, readings, _perm = maps
    est = UnbalanceEstimator("air-blower", model_map, UnbalanceGradeConfig(), 6.3)
    sensor, q = next(iter(readings.items()))
    for k in range(200):    # a 50 rpm/s ramp: never steady within 12 rpm over 5 s
        assert est.observe([sensor], [k * 100_000_000], [5500.0 + 5.0 * k], [abs(q)], [float(phase_lag_deg(q))]) == []
    est2 = UnbalanceEstimator("air-blower", model_map, UnbalanceGradeConfig(), 6.3)
    assert all(est2.observe([sensor], [k * 100_000_000], [6000.0], [abs(q)], [np.nan]) == [] for k in range(200))


def test_any_batching_gives_the_same_estimates(maps):
    model_map, readings, _perm = maps
    rng = np.random.default_rng(3)
    n = 300   # 30 s at 10 Hz, two sensors, a speed step at 15 s
    t = np.repeat(np.arange(n) * 100_000_000, 2)
    speed = np.where(t < 15 * 10**9, 6000.0, 6000.5)
    sensors = [s for _ in range(n) for s in readings]
    amp = np.array([abs(readings[s]) for s in sensors]) * (1 + 0.02 * rng.standard_normal(2 * n))
    lag = np.array([float(phase_lag_deg(readings[s])) for s in sensors]) + 2 * rng.standard_normal(2 * n)

    def run(size):
        est = UnbalanceEstimator("air-blower", model_map, UnbalanceGradeConfig(), 6.3)
        out = []
        for a in range(0, 2 * n, size):   # bounded: 2 n / size batches
            out += [(a + row, e.to_dict()) for row, e in
                    est.observe(sensors[a:a + size], t[a:a + size], speed[a:a + size], amp[a:a + size], lag[a:a + size])]
        return out

    whole = run(2 * n)
    assert len(whole) == 5     # attempts every 1 s until the window is full (5 s), then every 5 s: 5, 10 .. 25 s
    assert run(1) == whole and run(7) == whole


def test_rule_raises_after_its_delay_and_clears_below_the_hysteresis(maps):
    model_map, readings, _perm = maps
    cfg = UnbalanceGradeConfig(limit_mm_s=16.0, delay_s=30.0)
    est = UnbalanceEstimator("air-blower", model_map, cfg, 6.3)
    rule = UnbalanceGrade("air-blower", cfg)
    worst = 6.3 * 3.0          # G18.9 on the impeller > G16
    alerts = [a for e in _feed(est, readings, seconds=60) for a in rule.on_estimate(e)]
    assert [a.state for a in alerts] == ["raised"]
    first = _feed(UnbalanceEstimator("air-blower", model_map, cfg, 6.3), readings, seconds=6)[0]
    assert alerts[0].timestamp_ns == first.timestamp_ns + 30 * 10**9   # the estimate at the deadline (every 5 s)
    assert alerts[0].values["max_grade_mm_s"] == pytest.approx(worst, rel=1e-6)
    # the same machine balanced to half: estimates at G9.45 < 14.4 clear it
    half = {s: 0.5 * q for s, q in readings.items()}
    later = _feed(est, half, seconds=12, t0_ns=61 * 10**9)
    cleared = [a for e in later for a in rule.on_estimate(e)]
    assert [a.state for a in cleared] == ["cleared"]


def test_the_monitor_raises_unbalance_grade_from_phased_samples(maps):
    """Through the integrator's API (monitor.testing.alerts_for): 60 s at 6000 rpm with the truth's
    1X phasors (G18.9 on the impeller) gives exactly one unbalance-grade raised, and the same
    samples without a phase give none (the estimate needs the phase)."""
    from monitor import testing

    model_map, readings, _perm = maps
    samples, no_phase = [], []
    for k in range(600):    # 60 s at 10 Hz
        t = 1_000_000_000_000 + k * 100_000_000
        samples.append(testing.speed("air-blower", t, 6000.0))
        no_phase.append(samples[-1])
        for sensor, q in readings.items():
            samples.append(testing.accel("air-blower", sensor, t, abs(q), phase_deg=float(phase_lag_deg(q))))
            no_phase.append(testing.accel("air-blower", sensor, t, abs(q)))
    raised = [a for a in testing.alerts_for(None, model_map, samples) if a.rule == "unbalance-grade"]
    assert [a.state for a in raised] == ["raised"]
    assert raised[0].values["max_grade_mm_s"] == pytest.approx(18.9, rel=1e-3)
    assert not [a for a in testing.alerts_for(None, model_map, no_phase) if a.rule == "unbalance-grade"]


def test_the_estimate_carries_its_fit_and_unbalance_grade_says_when_the_model_cannot_explain_it():
    """Two accelerometers and two planes at one speed: any model fits, the fit is untested and the
    alert says so. A third accelerometer on a plant whose bearings are 0.7 x the model's: the lack of
    fit between the three sensors (2 dof) is far beyond the 2 % / 2 deg noise; the estimate is
    flagged and ``unbalance-grade`` still raises (the grade is G18.9 as the model reads it) with
    the caveat and the fit in its values. The same three-sensor fit on the plant's own rotor passes."""
    from replay.truth import TruthSpec, true_rotor

    data = rotor_dict("air_blower")
    data["sensor"] = list(data["sensor"]) + [{"name": "mid-accel", "position": 0.7, "quantity": "acceleration"}]
    model = build(data)
    plant = true_rotor(model, TruthSpec({"bearing_stiffness_factor": 0.7}, {"impeller": (3.0, 120.0)}), 6.3)
    plant_map = compute_response_map(plant, GRID_RPM)
    i = int(np.flatnonzero(GRID_RPM == 6000.0)[0])
    readings = {s: plant_map.sensor_phasor(s)[i] for s in plant_map.sensor_names}
    config = UnbalanceGradeConfig(limit_mm_s=6.3, delay_s=5.0)
    untested_map, two_readings, _ = _maps()
    two = _feed(UnbalanceEstimator("air-blower", untested_map, config, 6.3), two_readings, seconds=11,
                amp_noise=0.02, phase_noise_deg=2.0)
    assert two and all(e.fit["explained"] is None and e.fit["dof"] == 0 for e in two)
    for label, rotor, explained in (("model", model, False), ("plant", true_rotor(model, TruthSpec({
            "bearing_stiffness_factor": 0.7}, {}), 6.3), True)):
        est = UnbalanceEstimator("air-blower", compute_response_map(rotor, GRID_RPM), config, 6.3)
        estimates = _feed(est, readings, seconds=16, amp_noise=0.02, phase_noise_deg=2.0)
        assert len(estimates) == 3, label
        for e in estimates:
            assert e.fit["dof"] == 2 and e.fit["explained"] is explained, (label, e.fit)
            assert e.to_dict()["fit"] == e.fit
        rule = UnbalanceGrade("air-blower", config)
        raised = [t for e in estimates for t in rule.on_estimate(e)]
        assert [t.state for t in raised] == ["raised"], label
        assert ("does NOT explain" in raised[0].message) is (not explained), raised[0].message
        assert raised[0].values["fit"]["explained"] is explained
    rule = UnbalanceGrade("air-blower", config)
    msg = [t for e in two for t in rule.on_estimate(e)][0].message
    assert "untested" in msg
