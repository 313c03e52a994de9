"""Calibration (issue 11 item 4) and the simulated plant that is not the model (item 5).

The plant is the reference blower with a known truth (both bearings' k_t x 0.7, disk damping x 2, a
known unbalance on each plane); identification must find it. Real console scripts in subprocesses,
real MCAP files. The full figure of the issue (100 rpm/s) is in ``bench/bench_calibrate.py``; the
suite runs a run-up twice as fast, which halves the readings.
"""

from __future__ import annotations

import json
import math
import os
import stat
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from model import load_rotor
from model.calibrate import bin_readings, fit
from model.critical_speeds import critical_speeds_rpm
from model.influence import influence_coefficients
from model.parameters import Parameter, default_parameters, parameter_value, with_parameters
from monitor.events import AccelSample, SpeedSample
from monitor.log_phasors import read_log_phasors
from model.response import compute_response_map, plane_mass_shares_kg
from replay.mcap_out import mcap_output
from replay.cli import main as replay_main
from replay.simulate import build_scenario, simulate
from replay.truth import parse_truth

REPO = Path(__file__).resolve().parents[1]
ROTOR = REPO / "model" / "rotors" / "air_blower.toml"
BIN = Path(sys.executable).parent
TIMEOUT_S = 120
GRADE_MM_S = 6.3
TRUTH_KNOBS = ["bearing_stiffness_factor=0.7", "disk_damping_factor=2", "unbalance_ratio.impeller=3",
               "unbalance_deg.impeller=120", "unbalance_ratio.pulley=1", "unbalance_deg.pulley=250"]
# ISO 21940-11 permissible U = G m_p / W at G6.3 and 6000 rpm of each plane's static mass share m_p
# (README "Balancing"; the lever-rule split itself is tested in test_influence.py): impeller
# 380.8 kg -> 3818 g mm, pulley 193.0 kg -> 1935 g mm
_SHARES_KG = dict(zip(("impeller", "pulley"), plane_mass_shares_kg(load_rotor(ROTOR))))
TRUE_UNBALANCE_KG_M = {"impeller": (3 * 6.3e-3 * _SHARES_KG["impeller"] / (6000 * math.pi / 30), 120.0),
                       "pulley": (1 * 6.3e-3 * _SHARES_KG["pulley"] / (6000 * math.pi / 30), 250.0)}


def _run(*args, check=True):
    env = dict(os.environ, PATH=f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}")
    proc = subprocess.run([str(a) for a in args], capture_output=True, text=True, timeout=TIMEOUT_S, env=env, cwd=REPO)
    if check and proc.returncode != 0:
        raise AssertionError(f"{args[0]} exited {proc.returncode}: {proc.stderr}")
    return proc


def _truth(rotor):
    """The true rotor of TRUTH_KNOBS, built independently of replay.truth: the parameters set by hand."""
    params = [p for p in default_parameters(rotor) if p.key == "radial_stiffness" or p.table == "disk"]
    factors = [0.7 if p.key == "radial_stiffness" else 2.0 for p in params]
    return with_parameters(rotor, params, [parameter_value(rotor, p) * f for p, f in zip(params, factors)])


def _true_u(rotor):
    return np.array([TRUE_UNBALANCE_KG_M[p.name][0] * np.exp(1j * np.deg2rad(TRUE_UNBALANCE_KG_M[p.name][1]))
                     for p in rotor.balancing_planes])


@pytest.fixture(scope="module")
def rotor():
    return load_rotor(ROTOR)


@pytest.fixture(scope="module")
def run_up_log(tmp_path_factory):
    """A noisy run-up 0 -> 6000 rpm at 200 rpm/s of the true plant (2 % amplitude, 2 deg phase)."""
    path = tmp_path_factory.mktemp("calib") / "run-up.mcap"
    _run(BIN / "blower-replay", "simulate", ROTOR, "--scenario", "ramp-up", "--set", "rate_rpm_per_s=200",
         *[a for k in TRUTH_KNOBS for a in ("--truth", k)], "--amplitude-noise-pct", "2", "--phase-noise-deg", "2",
         "--seed", "3", "-o", path)
    return path


# -- item 5: the plant is not the model -------------------------------------------------------------
def test_the_plant_reads_what_the_true_rotor_predicts_and_not_what_the_model_does(rotor, tmp_path):
    quiet = tmp_path / "quiet.mcap"
    _run(BIN / "blower-replay", "simulate", ROTOR, "--scenario", "ramp-up", "--set", "rate_rpm_per_s=1000",
         *[a for k in TRUTH_KNOBS for a in ("--truth", k)], "--amplitude-noise-pct", "0", "--phase-noise-deg", "0",
         "-o", quiet)
    got = read_log_phasors(quiet)
    keep = got.speed_rpm > 500.0
    names = [s.name for s in rotor.sensors]
    s_index = np.array([names.index(got.sensor_names[i]) for i in got.sensor_index])[keep]
    speed, measured = got.speed_rpm[keep], got.phasor[keep]
    predicted = {}
    for label, r in (("truth", _truth(rotor)), ("model", rotor)):
        h = influence_coefficients(r, speed).coefficients             # (S, P, N)
        predicted[label] = np.einsum("kp,p->k", h[s_index, :, np.arange(speed.size)], _true_u(rotor))
    # the plant samples its map on a 1 rpm grid (linear interpolation) at the true speed; the log's
    # speed carries the 0.5 rpm tachometer noise: at the steepest phase slope (AF ~5 at the second
    # critical, ~0.002 rad/rpm) that is ~0.2 % of the reading, so 2 % bounds both with room
    rel = np.abs(measured - predicted["truth"]) / np.abs(predicted["truth"])
    assert np.median(rel) < 0.005 and rel.max() < 0.02
    # ... while the model with the same unbalance is off by tens of per cent near the criticals
    assert np.abs(measured - predicted["model"]).max() / np.abs(measured).max() > 0.3


def test_truth_knobs_equal_a_true_rotor_file_with_the_same_values(rotor, tmp_path):
    """Two routes to one plant: --truth knobs (model.parameters on the station arrays) and a rotor
    file with the values written out (parsed and meshed by build_rotor)."""
    truth = _truth(rotor)
    text = ROTOR.read_text()
    for b, b_true in zip(rotor.bearings, truth.bearings):
        text = text.replace('model = "tapered-roller"   # k_t (Eq. 8), k_r (Eqs. 1-7), C (Eq. 9) computed from the bearing\n'
                            'designation = "30218"',
                            f"radial_stiffness = {b_true.radial_stiffness_n_m!r}\nbending_stiffness = "
                            f"{b.bending_stiffness_n_m_rad!r}\ndamping = {b.damping_n_s_m!r}\n#", 1)
    text = text.replace("damping = 12000.0", "damping = 24000.0").replace("damping = 4000.0 ", "damping = 8000.0 ")
    text = text.split("[[unbalance]]")[0] + "".join(
        f'[[unbalance]]\ndisk = "{p}"\nmagnitude = {float(u)!r}\nphase_deg = {a!r}\n' for p, (u, a) in TRUE_UNBALANCE_KG_M.items())
    true_file = tmp_path / "true.toml"
    true_file.write_text(text)
    logs = {}
    for label, extra in (("knobs", [a for k in TRUTH_KNOBS for a in ("--truth", k)]), ("file", ["--true-rotor", true_file])):
        path = tmp_path / f"{label}.mcap"
        argv = ["simulate", ROTOR, "--scenario", "ramp-up", "--set", "rate_rpm_per_s=2000", *extra, "--seed", "1", "-o", path]
        if label == "file":       # the console script once; the other route in-process (the same main)
            _run(BIN / "blower-replay", *argv)
        else:
            assert replay_main([str(a) for a in argv]) == 0
        logs[label] = read_log_phasors(path)
    np.testing.assert_allclose(logs["file"].phasor, logs["knobs"].phasor, rtol=1e-9)


def test_bad_truth_knobs_are_one_line_and_exit_2(tmp_path):
    proc = _run(BIN / "blower-replay", "simulate", ROTOR, "--truth", "unbalance_ratio.rotor=3", "-o", tmp_path / "x.mcap",
                check=False)
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1
    assert "--truth 'unbalance_ratio.rotor=3': no balancing plane 'rotor' (planes: impeller, pulley)" in proc.stderr
    assert not (tmp_path / "x.mcap").exists()
    for pair, named in (("bearing_stiffness_factor=0", "a factor must be within 0.01 .. 100"),
                        ("unbalance_deg.pulley=10", "give unbalance_ratio.pulley as well"), ("stiffness=2", "unknown key")):
        with pytest.raises(ValueError, match=named.replace(".", r"\.")):
            parse_truth([pair], ["impeller", "pulley"])


# -- item 4: the fit --------------------------------------------------------------------------------
FIT = [Parameter("bearing", "NDE", "radial_stiffness"), Parameter("bearing", "DE", "radial_stiffness"),
       Parameter("disk", "impeller", "damping"), Parameter("disk", "pulley", "damping")]


def _synthetic_readings(rotor, rng=None, n=300):
    speed = np.linspace(300.0, 6000.0, n)
    h = influence_coefficients(_truth(rotor), speed).coefficients
    reading = np.einsum("spn,p->sn", h, _true_u(rotor))
    if rng is not None:        # the plant's noise model: 2 % amplitude, 2 deg phase
        reading = reading * (1 + rng.normal(0, 0.02, reading.shape)) * np.exp(1j * np.deg2rad(rng.normal(0, 2, reading.shape)))
    s = np.repeat(np.arange(reading.shape[0]), n)
    return bin_readings(s, np.tile(speed, reading.shape[0]), reading.ravel())


def _influence(r, speed_rpm):
    return influence_coefficients(r, speed_rpm).coefficients


def test_fit_recovers_known_parameters_exactly_from_noise_free_readings(rotor):
    truth = _truth(rotor)
    planes = [p.station for p in rotor.balancing_planes]
    result = fit(rotor, FIT, _synthetic_readings(rotor), _influence, planes)
    want = np.array([parameter_value(truth, p) for p in FIT])
    # noise-free: only the optimizer's tolerances (1e-8 in cost and step) limit the match
    np.testing.assert_allclose(result.values, want, rtol=1e-5)
    np.testing.assert_allclose(result.unbalance_kg_m, _true_u(rotor), rtol=1e-5)
    assert not any(result.held) and result.residual_after < 1e-6 < result.residual_before


def test_a_parameter_the_run_up_cannot_see_is_held_and_named_not_fitted(rotor):
    """The NDE bearing sits near a node of both modes: its damping barely acts (README). With the
    plant's noise the fit cannot determine it: a warning names it and it keeps its model value."""
    planes = [p.station for p in rotor.balancing_planes]
    nde_damping = Parameter("bearing", "NDE", "damping")
    result = fit(rotor, FIT + [nde_damping], _synthetic_readings(rotor, np.random.default_rng(5)), _influence, planes)
    k = len(FIT)
    assert result.held[k] and result.values[k] == parameter_value(rotor, nde_damping)
    assert any(w.startswith("bearing:NDE:damping: not determined") for w in result.warnings)
    truth = np.array([parameter_value(_truth(rotor), p) for p in FIT])
    # the others stay honest: within 4 of their standard errors (a 1-in-15 000 miss for a Gaussian)
    assert np.all(np.abs(result.values[:k] - truth) <= 4 * result.std_error[:k])
    assert np.all(result.std_error[:k] / truth < 0.02)


def test_calibrate_command_recovers_the_plant_from_a_noisy_run_up(rotor, run_up_log, tmp_path):
    out = tmp_path / "cal.toml"
    proc = _run(BIN / "blower-model", "calibrate", ROTOR, run_up_log, "-o", out, "--json")
    report = json.loads(proc.stdout)
    assert set(report) >= {"parameters", "unbalance", "critical_speeds_rpm", "amplification_factors", "residual", "warnings"}
    truth = _truth(rotor)
    by_name = {p["name"]: p for p in report["parameters"]}
    for side in ("NDE", "DE"):
        p = by_name[f"bearing:{side}:radial_stiffness"]
        want = parameter_value(truth, Parameter("bearing", side, "radial_stiffness"))
        assert abs(p["fitted"] - want) <= 4 * p["std_error"] and abs(p["fitted"] / want - 1) < 0.03
    for plane in report["unbalance"]:
        u, angle = TRUE_UNBALANCE_KG_M[plane["name"]]
        assert abs(plane["unbalance_kg_m"] / u - 1) < 0.05
        assert abs((plane["angle_deg"] - angle + 180) % 360 - 180) < 5.0
    true_nc = critical_speeds_rpm(truth)
    np.testing.assert_allclose(report["critical_speeds_rpm"]["calibrated"], true_nc, rtol=0.005)
    # measured: the damped peak of the sensor's displacement (API 684's Nc), not the undamped root;
    # the truth's own noise-free peak at that sensor, on a 1 rpm grid, is the reference. 1 %: the
    # Savitzky-Golay smoothing of a 2 %-noise curve moves a flat-topped peak by tens of rpm
    cs = report["critical_speeds_rpm"]
    names = [s.name for s in rotor.sensors]
    for nc, measured, sensor in zip(true_nc, cs["measured"], cs["measured_at_sensor"]):
        grid = np.arange(0.85 * nc, 1.15 * nc)
        reading = influence_coefficients(truth, grid).coefficients[names.index(sensor)] .T @ _true_u(rotor)
        peak = grid[np.argmax(np.abs(reading) / grid**2)]      # accelerometers: displacement ~ a / W^2
        assert measured is not None and abs(measured / peak - 1) < 0.01
    assert report["residual"]["after"] < 0.5 * report["residual"]["before"]
    assert report["model_evaluations"] > 0
    # the written file: the original's comments kept, the fitted values read back, the PNG beside it
    text = out.read_text()
    for line in ROTOR.read_text().splitlines():
        if line.startswith("#"):
            assert line in text
    calibrated = load_rotor(out)
    # its map predicts the machine: 1X at 6000 rpm within 3 % of the truth's, noise-free (issue figure)
    at = influence_coefficients(calibrated, [6000.0]).coefficients[:, :, 0] @ \
        np.array([calibrated.stations.unbalance_kg_m[p.station] for p in calibrated.balancing_planes])
    want = influence_coefficients(truth, [6000.0]).coefficients[:, :, 0] @ _true_u(rotor)
    np.testing.assert_allclose(np.abs(at), np.abs(want), rtol=0.03)
    assert math.isclose(parameter_value(calibrated, Parameter("bearing", "DE", "radial_stiffness")),
                        by_name["bearing:DE:radial_stiffness"]["fitted"], rel_tol=1e-5)
    assert [u["disk"] for u in tomllib.loads(text)["unbalance"]] == ["impeller", "pulley"]
    assert "fitted by blower-model calibrate from run-up.mcap" in text
    assert out.with_suffix(".bode.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # balance on the same run-up (item 1 of the review): the uncalibrated model is flagged, on stderr
    # too, and its steady and run-up readings disagree; the calibrated file explains the readings
    # (p not tiny) and its uncertainty covers the truth (4 sigma: a Rayleigh tail of exp(-16))
    raw = _run(BIN / "blower-model", "balance", ROTOR, run_up_log, "--run-up", "--json")
    doc = json.loads(raw.stdout)
    assert doc["fit"]["explained"] is False and doc["fit"]["p_value"] < 1e-6 and doc["fit"]["uncertainty_scale"] > 1
    assert "does not explain the readings" in raw.stderr and "blower-model calibrate" in raw.stderr
    fixed = json.loads(_run(BIN / "blower-model", "balance", out, run_up_log, "--run-up", "--json").stdout)
    assert fixed["fit"]["explained"] is True and fixed["fit"]["p_value"] > 1e-3
    for plane in fixed["planes"]:
        u, angle = TRUE_UNBALANCE_KG_M[plane["name"]]
        error = abs(plane["unbalance_kg_m"] * np.exp(1j * np.radians(plane["angle_deg"])) - u * np.exp(1j * np.radians(angle)))
        assert error < 4.0 * plane["uncertainty_kg_m"], (plane, u, angle)
    # ordinary files (the user's umask), not mkstemp's 0600; the subprocess inherits this umask
    mask = os.umask(0o022)
    os.umask(mask)
    for path in (out, out.with_suffix(".bode.png")):
        assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~mask
    # every null amplification factor is explained in the warnings
    for label in ("model", "calibrated"):
        for k, af in enumerate(report["amplification_factors"][label]):
            assert (af is None) == any(w.startswith(f"amplification_factors.{label}[{k}] is null") for w in report["warnings"])


# -- bad input ----------------------------------------------------------------------------------
def _no_phase_log(path):
    t0 = 1_700_000_000 * 10**9
    with mcap_output(path) as log:
        for k in range(600):
            ts = t0 + k * 10**8
            log.write_sample(SpeedSample(asset="air-blower", timestamp_ns=ts, speed_rpm=10.0 * k, receive_ns=ts))
            log.write_sample(AccelSample(asset="air-blower", sensor="DE-accel", timestamp_ns=ts, amplitude_m_s2=1.0,
                                         kind="1x-peak", receive_ns=ts))
    return path


def _model_log(path, scenario, **knobs):
    """A real MCAP log of the model's own plant (no truth needed to be refused), written in-process."""
    rmap = compute_response_map(load_rotor(ROTOR))
    samples = simulate(build_scenario(scenario, rmap, **knobs), rmap, unbalance_scale=1.0, start_ns=1_700_000_000 * 10**9)
    with mcap_output(path) as log:
        for sample in samples:
            log.write_sample(sample)
    return path


@pytest.mark.parametrize("case", ["no-phase", "steady", "too-fast", "unknown-fit", "unseen-plane"])
def test_a_log_that_cannot_identify_the_model_is_one_line_exit_2_and_writes_nothing(case, run_up_log, tmp_path):
    log, extra, rotor_file = run_up_log, [], ROTOR
    if case == "no-phase":
        log, named = _no_phase_log(tmp_path / "no-phase.mcap"), "no phase_deg"
        assert "calibration need" in _run(BIN / "blower-model", "calibrate", ROTOR, log, "-o", tmp_path / "x.toml",
                                          check=False).stderr
    elif case == "steady":
        log, named = _model_log(tmp_path / "steady.mcap", "unbalance-growth", growth_s=5.0, hold_s=5.0), \
            "calibration needs a run-up or coast-down"
    elif case == "too-fast":
        log, named = _model_log(tmp_path / "fast.mcap", "ramp-up", rate_rpm_per_s=3000.0), "too fast"
    elif case == "unknown-fit":
        extra, named = ["--fit", "bearing:NDE:stiffness"], "no fittable key 'stiffness'"
    else:     # a second plane on the impeller: its coefficients equal the first's, no sensor tells them apart
        rotor_file, named = tmp_path / "planes.toml", "do not see the unbalance on plane(s) 'impeller' and 'impeller-2'"
        rotor_file.write_text(ROTOR.read_text() + '\n[[balancing_plane]]\ndisk = "impeller"\n\n'
                              '[[balancing_plane]]\nname = "impeller-2"\ndisk = "impeller"\n')
    out = tmp_path / "cal.toml"
    proc = _run(BIN / "blower-model", "calibrate", rotor_file, log, "-o", out, *extra, check=False)
    assert proc.returncode == 2, proc.stderr
    assert named in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert not out.exists() and not out.with_suffix(".bode.png").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".cal")]


# -- model.parameters: set on the station arrays = written in the file -----------------------------
_PEDESTAL_ROTOR = """
[rotor]
name = "pedestal-blower"
working_speed_rpm = 6000.0
speed_range_rpm = [0.0, 8000.0]
[[segment]]
length = 0.7
outer_diameter = 0.13
[[segment]]
length = 0.6
outer_diameter = 0.13
[[segment]]
length = 0.45
outer_diameter = 0.085
[[disk]]
name = "impeller"
position = 0.687
mass = 264.45
diametral_inertia = 18.7
damping = {impeller_c}
[[disk]]
name = "pulley"
position = 1.7
mass = 159.0
diametral_inertia = 1.6
damping = {pulley_c}
[[bearing]]
name = "NDE"
position = 0.06
radial_stiffness = {nde_k}
damping = {nde_c}
[[bearing]]
name = "DE"
position = 1.3
radial_stiffness = {de_k}
damping = 8000.0
support_stiffness = {de_ks}
support_damping = {de_cs}
support_mass = {de_ms}
[[sensor]]
name = "NDE-accel"
position = 0.06
[[sensor]]
name = "DE-housing"
position = 1.3
location = "housing"
"""


def test_parameters_set_on_the_station_arrays_equal_the_file_written_with_them():
    """Two routes to one rotor: ``with_parameters`` (the station arrays changed by difference) and
    ``build_rotor`` of the file with the values written, pedestal and housing sensor included; their
    influence coefficients agree to round-off."""
    from model.parameters import parse_parameter
    from model.rotor import build_rotor
    from model.rotor_file import parse_rotor_file

    base = {"impeller_c": 12000.0, "pulley_c": 4000.0, "nde_k": 7e8, "nde_c": 5600.0, "de_k": 1e9,
            "de_ks": 5e8, "de_cs": 2e4, "de_ms": 80.0}
    factors = {"impeller_c": 1.0, "pulley_c": 0.5, "nde_k": 1.0, "nde_c": 3.0, "de_k": 0.6, "de_ks": 0.5,
               "de_cs": 2.0, "de_ms": 1.5}
    labels = {"pulley_c": "disk:pulley:damping", "nde_c": "bearing:NDE:damping", "de_k": "bearing:DE:radial_stiffness",
              "de_ks": "bearing:DE:support_stiffness", "de_cs": "bearing:DE:support_damping",
              "de_ms": "bearing:DE:support_mass"}

    def rotor_of(values):
        return build_rotor(parse_rotor_file(tomllib.loads(_PEDESTAL_ROTOR.format(**values))))

    model_rotor = rotor_of(base)
    params = [parse_parameter(labels[k], model_rotor) for k in labels]
    set_rotor = with_parameters(model_rotor, params, [base[k] * factors[k] for k in labels])
    file_rotor = rotor_of({k: base[k] * factors[k] for k in base})
    for p, k in zip(params, labels):
        assert math.isclose(parameter_value(set_rotor, p), base[k] * factors[k], rel_tol=1e-12)
        assert math.isclose(parameter_value(file_rotor, p), base[k] * factors[k], rel_tol=1e-12)
    speeds = np.linspace(500.0, 8000.0, 40)
    np.testing.assert_allclose(influence_coefficients(set_rotor, speeds).coefficients,
                               influence_coefficients(file_rotor, speeds).coefficients, rtol=1e-9)
    # and the change is not nothing: the model's own coefficients differ by tens of per cent
    h0 = influence_coefficients(model_rotor, speeds).coefficients
    assert np.max(np.abs(h0 - influence_coefficients(file_rotor, speeds).coefficients) / np.abs(h0)) > 0.2


def test_a_speed_dependent_bearing_keeps_the_shape_of_its_table():
    """``speed_dependent_bearings = true``: k_t follows the speed (Eq. 8's film term); setting the
    bearing's k_t (its working-speed value) scales the whole table, so k_t(W) x 0.7 at every speed."""
    from model.rotor import build_rotor
    from model.rotor_file import parse_rotor_file
    from model.tmm import support_dynamic_stiffness
    from model.units import rpm_to_rad_s

    data = tomllib.loads(ROTOR.read_text())
    data["rotor"]["speed_dependent_bearings"] = True
    r = build_rotor(parse_rotor_file(data))
    p = Parameter("bearing", "DE", "radial_stiffness")
    scaled = with_parameters(r, [p], [0.7 * parameter_value(r, p)])
    w = rpm_to_rad_s(np.linspace(100.0, 8000.0, 50))
    k = int(np.argmin(np.abs(r.stations.position_m - 1.314)))
    before = support_dynamic_stiffness(r.stations, w, damped=False)[k][:, 0]
    after = support_dynamic_stiffness(scaled.stations, w, damped=False)[k][:, 0]
    assert np.ptp(before) > 0.01 * before.mean()          # the table does vary with speed
    np.testing.assert_allclose(after, 0.7 * before, rtol=1e-12)


def test_the_before_after_figure_draws_measured_before_and_calibrated_for_every_sensor():
    from model.calibration_figure import GID_AFTER, GID_BEFORE, GID_MEASURED, before_after_figure

    grid = np.linspace(500.0, 6000.0, 50)
    curves = {"speed_rpm": grid, "before": np.ones((2, 50)) * (1 + 1j), "after": np.ones((2, 50)) * 2j}
    readings = bin_readings(np.repeat([0, 1], 20), np.tile(np.linspace(600.0, 5900.0, 20), 2), np.full(40, 2j))
    fig = before_after_figure(curves, readings, ["NDE-accel", "DE-accel"], [2158.5, 9000.0], "t")
    amp, phase = fig.axes[:2]
    for ax in (amp, phase):
        gids = [line.get_gid() for line in ax.lines if line.get_gid() in (GID_MEASURED, GID_BEFORE, GID_AFTER)]
        assert sorted(gids) == sorted([GID_MEASURED, GID_BEFORE, GID_AFTER] * 2)
    after = next(line for line in phase.lines if line.get_gid() == GID_AFTER)
    # the lag of 2j (arg 90 deg) is 270 deg behind the keyphasor: interfaces.md "Phase"
    np.testing.assert_allclose(np.mod(after.get_ydata(), 360.0), 270.0)
    assert [v.get_xdata()[0] for v in amp.lines if v.get_linestyle() == ":"] == [2158.5]   # 9000 is off the plot
