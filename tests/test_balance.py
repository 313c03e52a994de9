"""Balancing (model/balance.py, model/balance_cli.py): least squares, ISO 21940-11, steady speeds,
the phase convention round trip through the simulated plant, trial weights against the model."""

from __future__ import annotations

import numpy as np
import pytest

from balance_helpers import blower_with, steady_scenario, write_plant_log
from model.balance import (BalanceInputError, correction_weight, equivalent_grade_mm_s, least_squares_unbalance,
                           permissible_unbalance_kg_m, row_weights, steady_speeds, trial_weight_influence)
from model.balance_cli import TrialRun, balance, trial_weight_check
from monitor.log_phasors import read_log_phasors
from rotor_helpers import build


def test_two_plane_least_squares_is_the_hand_solution():
    """H = [[1, 0], [0, 1], [1, 1]]: A^H A = [[2, 1], [1, 2]], (A^H A)^-1 = [[2, -1], [-1, 2]] / 3, so
    U = ((2a - b + c) / 3, (-a + 2b + c) / 3) for readings (a, b, c); the residual is
    r = Q - H U = (a + b - c) / 3 x (1, 1, -1), |r|^2 = |a + b - c|^2 / 3. With unit weights and a
    noise of 1 in amplitude and in phase (isotropic: the complex least squares), the covariance of
    [Re U, Im U] is the real form of (A^H A)^-1, so each plane's radius is sqrt(2 x 2 / 3); chi2 =
    |r|^2 with 2 x 3 - 2 x 2 = 2 degrees of freedom (here 1 / 12: no Birge scaling)."""
    h = np.array([[1, 0], [0, 1], [1, 1]], dtype=complex)
    a, b, c = 1.0 + 0.5j, -2.0j, 1.0 - 1.0j
    fit = least_squares_unbalance(h, [a, b, c], np.ones(3), sigma_amplitude_rel=1.0, sigma_phase_rad=1.0)
    np.testing.assert_allclose(fit.unbalance_kg_m, [(2 * a - b + c) / 3, (-a + 2 * b + c) / 3], atol=1e-14)
    e = (a + b - c) / 3
    np.testing.assert_allclose(fit.residual, [e, e, -e], atol=1e-14)
    chi2 = abs(a + b - c) ** 2 / 3
    assert fit.chi2 == pytest.approx(chi2) and fit.dof == 2 and fit.lack_of_fit_dof == 2
    assert fit.lack_of_fit_chi2 == pytest.approx(chi2) and fit.pure_error_dof == 0
    assert fit.p_value == pytest.approx(np.exp(-chi2 / 2))      # chi-square with 2 dof: P(X > x) = exp(-x / 2)
    assert fit.birge_ratio == pytest.approx(np.sqrt(chi2 / 2))
    g_inv = np.array([[2, -1], [-1, 2]]) / 3
    np.testing.assert_allclose(fit.covariance, np.block([[g_inv, 0 * g_inv], [0 * g_inv, g_inv]]), atol=1e-14)
    np.testing.assert_allclose(fit.uncertainty_kg_m, np.sqrt(4 / 3))
    assert fit.condition_number == pytest.approx(np.sqrt(3.0))  # singular values sqrt(3), 1
    # weights: a row weighted 2 counts as that row twice: the hand solution with (1, 1, 2) becomes
    # the normal equations [[1 + 4, 4], [4, 1 + 4]] U = [a + 4c, b + 4c]
    fit_w = least_squares_unbalance(h, [a, b, c], np.array([1.0, 1.0, 2.0]), sigma_amplitude_rel=1.0, sigma_phase_rad=1.0)
    np.testing.assert_allclose(fit_w.unbalance_kg_m, np.linalg.solve([[5, 4], [4, 5]], [a + 4 * c, b + 4 * c]), atol=1e-14)


def test_lack_of_fit_is_between_the_groups_and_the_birge_ratio_scales_the_uncertainty():
    """Each row of the hand case read twice, x (1 +/- delta) (an amplitude scatter: both readings
    keep x's phase, so their amplitude/phase frames coincide): the fit is the hand solution on the
    group means; the pure error is 2 (delta |x|)^2 per group; the lack of fit is 2 |abar + bbar -
    cbar|^2 / 3 (each group mean weighs 2) with 2 x 3 - 4 = 2 dof. A lack of fit far above the noise
    is flagged, and the covariance is (A^H A)^-1 / 2 times its chi2 / dof (Birge)."""
    h = np.repeat(np.array([[1, 0], [0, 1], [1, 1]], dtype=complex), 2, axis=0)
    means = np.array([1.0 + 0.5j, -2.0j, 1.0 - 1.0j])
    delta = np.array([0.01, 0.02, 0.015])
    q = np.ravel(np.column_stack([means * (1 + delta), means * (1 - delta)]))
    fit = least_squares_unbalance(h, q, np.ones(6), groups=[0, 0, 1, 1, 2, 2], sigma_amplitude_rel=0.01,
                                  sigma_phase_rad=0.01)
    a, b, c = means
    np.testing.assert_allclose(fit.unbalance_kg_m, [(2 * a - b + c) / 3, (-a + 2 * b + c) / 3], atol=1e-13)
    assert fit.pure_error_chi2 == pytest.approx(2 * np.sum((delta * np.abs(means)) ** 2) / 0.01**2) and fit.pure_error_dof == 6
    lack = 2 * abs(a + b - c) ** 2 / 3 / 0.01**2
    assert fit.lack_of_fit_chi2 == pytest.approx(lack) and fit.lack_of_fit_dof == 2
    assert fit.p_value < 1e-6 and not fit.explained
    assert fit.uncertainty_kg_m == pytest.approx(np.sqrt(2 * (2 / 3) / 2 * 0.01**2 * lack / 2))


def test_least_squares_refuses_too_few_readings_and_planes_it_cannot_separate():
    with pytest.raises(BalanceInputError, match="too sparse: 2 1X reading"):
        least_squares_unbalance(np.eye(2, dtype=complex), [1.0, 1.0], np.ones(2), ["impeller", "pulley"])
    same = np.array([[1.0, 2.0], [2.0, 4.0], [3.0, 6.0]], dtype=complex)  # plane 2 = 2 x plane 1 everywhere
    with pytest.raises(BalanceInputError, match=r"rank-deficient.*plane\(s\) 'impeller' and 'pulley'"):
        least_squares_unbalance(same, [1.0, 2.0, 3.0], np.ones(3), ["impeller", "pulley"])
    unseen = np.array([[1.0, 0.0, 2.0], [2.0, 0.0, 1.0], [3.0, 0.0, 1.0], [1.0, 0.0, 0.0]], dtype=complex)
    with pytest.raises(BalanceInputError, match=r"plane\(s\) 'seat' apart"):  # no sensor sees plane 2
        least_squares_unbalance(unseen, [1.0, 2.0, 3.0, 4.0], np.ones(4), ["impeller", "seat", "pulley"])


def test_weights_are_relative_with_a_floor_per_sensor():
    w = row_weights(np.array([2.0, 1.0, 1e-9, 10.0]), np.array([0, 0, 0, 1]))
    np.testing.assert_allclose(w, [0.5, 1.0, 1 / 0.02, 0.1])  # floor 1 % of sensor 0's largest, 2.0


def test_iso_21940_permissible_unbalance_and_grade():
    """standards.md (firm): at 6000 rpm and G6.3, 264.45 kg -> 2652 g mm, 158.97 kg -> 1594 g mm."""
    u = permissible_unbalance_kg_m(6.3, np.array([264.45, 158.97]), 6000.0)
    np.testing.assert_allclose(u * 1e6, [2652, 1594], atol=0.5)
    np.testing.assert_allclose(equivalent_grade_mm_s(u, [264.45, 158.97], 6000.0), 6.3)
    mass, angle = correction_weight(2.652e-3 * np.exp(1j * np.radians(300.0)), 0.35)
    assert mass == pytest.approx(2.652e-3 / 0.35) and angle == pytest.approx(120.0)


def test_steady_speeds_find_the_holds_and_not_the_ramps():
    t = np.arange(0, 60_000, 100) * 10**6  # 60 s at 10 Hz [ns]
    ts = t / 1e9
    v = np.interp(ts, [0, 10, 30, 35, 60], [300, 3000, 3000, 6000, 6000]) + np.random.default_rng(0).normal(0, 0.5, t.size)
    found = steady_speeds(t, v, min_speed_rpm=600.0)
    assert [round(s.speed_rpm) for s in found] == [3000, 6000]
    assert abs(found[0].start_ns / 1e9 - 10.0) < 1.0 and abs(found[0].end_ns / 1e9 - 30.0) < 0.2
    assert abs(found[1].start_ns / 1e9 - 35.0) < 1.0 and found[1].end_ns == t[-1]
    assert steady_speeds(t, np.interp(ts, [0, 60], [300, 6000])) == []  # a run-up alone has none


def test_trial_weight_influence_is_the_vector_difference_over_the_trial():
    h = np.array([[1.0 + 1.0j, 0.5], [2.0j, -1.0]])
    q0 = np.array([0.3 - 0.1j, 0.2j])
    t = np.array([0.01 * np.exp(0.4j), 0.02 * np.exp(-1.0j)])
    trial = q0[:, None] + h * t[None, :]
    np.testing.assert_allclose(trial_weight_influence(q0, trial, t), h, rtol=1e-12)


# -- the phase convention, through the simulated plant and balance -------------------------------
# Heavy spots of the issue's figure: 3 x the G6.3 permissible (standards.md) on the impeller at
# 120 deg, 1 x on the pulley at 250 deg.
TRUE_SPOTS = (("impeller", 3 * 2.652e-3, 120.0), ("pulley", 1.594e-3, 250.0))


@pytest.mark.parametrize("quantity,angles_deg", [("acceleration", (0.0, 90.0)), ("velocity", (45.0, 200.0)),
                                                 ("displacement", (300.0, 135.0))])
def test_known_heavy_spots_read_back_through_the_plant_and_balance(tmp_path, quantity, angles_deg):
    """The plant writes each sensor's phase lag in its own quantity on its mounting angle
    (interfaces.md "Phase"); balance, with the same rotor, must give back the heavy spots. Noise
    2 % / 2 deg over 3 steady speeds x 80 samples x 2 sensors: the 1-sigma scatter of the estimate
    is below 1 % and 0.5 deg, so 3 % and 2 deg tolerances are 3+ sigma; a wrong sign or offset in
    any convention (lag vs lead, +180 for acceleration, -90 for velocity, the mounting angle)
    moves an angle by 90 to 360 deg and fails."""
    sensors = [("NDE-probe", 0.06, quantity, angles_deg[0]), ("DE-probe", 1.314, quantity, angles_deg[1])]
    data = blower_with(TRUE_SPOTS, sensors)
    log = write_plant_log(tmp_path / "plant.mcap", data, steady_scenario([2000.0, 4000.0, 6000.0]))
    result = balance(build(data), read_log_phasors(log))
    assert result["speeds_used_rpm"] == pytest.approx([2000.0, 4000.0, 6000.0], abs=1.0)
    for plane, (_, u, angle) in zip(result["planes"], TRUE_SPOTS):
        assert plane["unbalance_kg_m"] == pytest.approx(u, rel=0.03)
        assert abs((plane["angle_deg"] - angle + 180.0) % 360.0 - 180.0) < 2.0
        assert plane["uncertainty_kg_m"] < 0.02 * u
        assert plane["correction"]["angle_deg"] == pytest.approx((plane["angle_deg"] + 180.0) % 360.0)
    if quantity == "acceleration":
        # a grade scales the permissible unbalance and nothing else; --speed-rpm takes one steady speed
        g25 = balance(build(data), read_log_phasors(log), grade_mm_s=2.5)
        for a, b in zip(result["planes"], g25["planes"]):
            assert b["permissible_kg_m"] == pytest.approx(a["permissible_kg_m"] * 2.5 / 6.3)
            assert b["unbalance_kg_m"] == a["unbalance_kg_m"]
        at = balance(build(data), read_log_phasors(log), speed_rpm=4000.0)
        assert at["speeds_used_rpm"] == pytest.approx([4000.0], abs=1.0)


def test_run_up_fit_reads_back_the_heavy_spots(tmp_path):
    """The whole run-up through both criticals, 100 rpm/s as in the issue (--run-up)."""
    data = blower_with(TRUE_SPOTS)
    from replay.simulate import Scenario

    from balance_helpers import ISSUE_NOISE

    scenario = Scenario(name="run-up", description="", duration_s=60.0, speed_knots=((0.0, 0.0), (60.0, 6000.0)),
                        unbalance_knots=((0.0, 1.0),), noise=ISSUE_NOISE)
    result = balance(build(data), read_log_phasors(write_plant_log(tmp_path / "r.mcap", data, scenario)), run_up=True)
    assert result["mode"] == "run-up"
    for plane, (_, u, angle) in zip(result["planes"], TRUE_SPOTS):
        assert plane["unbalance_kg_m"] == pytest.approx(u, rel=0.05)
        assert abs((plane["angle_deg"] - angle + 180.0) % 360.0 - 180.0) < 5.0


def test_trial_weights_agree_with_the_model_coefficients(tmp_path):
    """Reference run plus one run per plane with a trial mass (50 g at the impeller's rim at 30 deg,
    40 g on the pulley at 200 deg) on the same simulated plant: the classical coefficients
    (Q_trial - Q_ref) / T match the model's within the noise (each trial moves the readings by
    about as much as the unbalance; 2 % noise averaged over 80 samples gives well under 2 %), and
    the trial-weight unbalance is the model's least-squares estimate from the same reference run.
    At one speed the pulley is poorly separated from the impeller (its 1-sigma is ~20 %), so both
    are held to the truth within 3 sigma of the model fit, and to each other within 1 sigma (the
    trial coefficients carry the trial runs' own noise)."""
    rotor = build(blower_with(TRUE_SPOTS))
    scenario = steady_scenario([6000.0], hold_s=8.0)
    ref = read_log_phasors(write_plant_log(tmp_path / "ref.mcap", blower_with(TRUE_SPOTS), scenario, seed=1))
    trials = []
    for k, (plane, mass_kg, angle_deg) in enumerate((("impeller", 0.05, 30.0), ("pulley", 0.04, 200.0))):
        radius = next(p.radius_m for p in rotor.balancing_planes if p.name == plane)
        spots = [(d, u, a) for d, u, a in TRUE_SPOTS] + [(plane, mass_kg * radius, angle_deg)]
        log = write_plant_log(tmp_path / f"trial{k}.mcap", blower_with(spots), scenario, seed=2 + k)
        trials.append((TrialRun(plane, mass_kg, angle_deg, str(log)), read_log_phasors(log)))
    check = trial_weight_check(rotor, ref, trials, [6000.0])
    assert len(check["coefficients"]) == 4
    for c in check["coefficients"]:
        assert c["amplitude_ratio"] == pytest.approx(1.0, abs=0.03), c
        assert abs(c["phase_difference_deg"]) < 2.0, c
    fit = balance(rotor, ref)["planes"]
    for plane, model, (_, u, angle) in zip(check["unbalance"][0]["planes"], fit, TRUE_SPOTS):
        sigma = model["uncertainty_kg_m"]
        trial_u = plane["unbalance_kg_m"] * np.exp(1j * np.radians(plane["angle_deg"]))
        model_u = model["unbalance_kg_m"] * np.exp(1j * np.radians(model["angle_deg"]))
        assert abs(trial_u - model_u) < 1.0 * sigma
        assert abs(model_u - u * np.exp(1j * np.radians(angle))) < 3.0 * sigma


def _plant_log(path, plant, scenario, seed=1):
    """``scenario`` on the rotor ``plant`` (a Rotor, its [[unbalance]] the truth) into ``path``."""
    from model.response import compute_response_map
    from replay.mcap_out import mcap_output
    from replay.simulate import simulate

    from balance_helpers import MAP_GRID_RPM, START_NS

    samples = simulate(scenario, compute_response_map(plant, MAP_GRID_RPM), unbalance_scale=1.0, start_ns=START_NS,
                       seed=seed)
    with mcap_output(path) as log:
        for s in samples:
            log.write_sample(s)
    return path


def test_a_model_that_is_not_the_plant_is_flagged_and_its_uncertainty_scaled(tmp_path):
    """The issue-11 mismatch: the truth 3 x permissible at 120 deg on the impeller, its bearings 0.7 x
    as stiff as the model's. Right model (the plant's own rotor): the lack of fit is noise (p not
    tiny; at 2 % / 2 deg the stated noise equals the plant's). Wrong model: flagged (p < 1e-6), the
    warning names calibrate, and the uncertainty is scaled by the Birge ratio (the unscaled one,
    from the right model's fit of the same design, is about the same size). What the scaled
    uncertainty cannot do is cover a bias the unbalance absorbs (the 0.7 x bearings make every
    coefficient smaller by a similar factor): the estimate is still off by ~1.4 x permissible, which
    the assertions state rather than hide (README "Balancing")."""
    from replay.truth import TruthSpec, true_rotor

    model = build(blower_with([]))
    truth = TruthSpec({"bearing_stiffness_factor": 0.7}, {"impeller": (3.0, 120.0)})
    plant = true_rotor(model, truth, 6.3)
    right = true_rotor(model, TruthSpec({"bearing_stiffness_factor": 0.7}, {}), 6.3)   # the plant, without unbalance
    scenario = steady_scenario([3000.0, 4500.0, 6000.0], hold_s=20.0)
    log = read_log_phasors(_plant_log(tmp_path / "plant.mcap", plant, scenario))
    good = balance(right, log)
    bad = balance(model, log)
    u_true = 3.0 * good["planes"][0]["permissible_kg_m"] * np.exp(1j * np.radians(120.0))
    assert good["fit"]["explained"] is True and good["fit"]["p_value"] > 1e-3
    assert 0.5 < good["fit"]["chi2_per_dof"] < 2.0 and good["fit"]["uncertainty_scale"] < 1.5
    u_good = good["planes"][0]["unbalance_kg_m"] * np.exp(1j * np.radians(good["planes"][0]["angle_deg"]))
    assert abs(u_good - u_true) < 4.0 * good["planes"][0]["uncertainty_kg_m"]   # Rayleigh tail exp(-16)
    assert not any("does not explain" in w for w in good["warnings"])
    assert bad["fit"]["explained"] is False and bad["fit"]["p_value"] < 1e-6
    assert any("does not explain" in w and "blower-model calibrate" in w for w in bad["warnings"])
    scale = bad["fit"]["uncertainty_scale"]
    assert scale == pytest.approx(bad["fit"]["birge_ratio"]) and scale > 10.0
    # Birge scaling = stating R times the noise: the same estimate, chi2/dof of the lack of fit 1, the same uncertainty
    sa, sp = bad["fit"]["noise"]["amplitude_pct"] / 100, np.radians(bad["fit"]["noise"]["phase_deg"])
    stated = balance(model, log, noise=(scale * sa, scale * sp))
    assert stated["fit"]["chi2_per_dof"] == pytest.approx(1.0) and stated["fit"]["uncertainty_scale"] == pytest.approx(1.0)
    for p_bad, p_stated in zip(bad["planes"], stated["planes"]):
        assert p_stated["unbalance_kg_m"] == pytest.approx(p_bad["unbalance_kg_m"], rel=1e-9)
        assert p_stated["uncertainty_kg_m"] == pytest.approx(p_bad["uncertainty_kg_m"], rel=1e-6)
    u_bad = bad["planes"][0]["unbalance_kg_m"] * np.exp(1j * np.radians(bad["planes"][0]["angle_deg"]))
    error = abs(u_bad - u_true)
    assert error > 0.3 * abs(u_true)                                   # biased, as the review measured
    assert error < 5.0 * bad["planes"][0]["uncertainty_kg_m"]        # now within a few (scaled) sigma


def test_near_coincident_planes_are_refused_and_separated_ones_accepted(tmp_path):
    """Condition number limit 100 (a 1 % reading error could give > 100 % unbalance error): two
    planes 1 mm apart at the impeller see the same influence coefficients to ~1e-3, condition
    ~1e3 -> one line naming both planes and the condition number; the impeller and the pulley
    (1.1 m apart) give a condition number of a few."""
    extra = {"balancing_plane": [{"name": "inner", "disk": "impeller"},
                                 {"name": "outer", "position": 0.0, "radius": 0.5}]}
    data = blower_with(TRUE_SPOTS[:1])
    impeller_x = next(p.position_m for p in build(data).balancing_planes if p.name == "impeller")
    extra["balancing_plane"][1]["position"] = impeller_x + 1e-3
    close = build(blower_with(TRUE_SPOTS[:1], extra=extra))
    log = read_log_phasors(write_plant_log(tmp_path / "p.mcap", data, steady_scenario([2000.0, 4000.0, 6000.0])))
    with pytest.raises(BalanceInputError, match=r"'inner' and 'outer'.*condition number [0-9.e+]+ > 100"):
        balance(close, log)
    ok = balance(build(data), log)
    assert ok["condition_number"] < 10.0 and not any("ill-conditioned" in w for w in ok["warnings"])
