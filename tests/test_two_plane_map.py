"""The response map of an anisotropic rotor from the two-plane TMM (issue 10: "the monitor keeps
working unchanged on maps from the new model (sensor directions included)", "orbits per sensor in
its own direction").

Tolerances: the isotropic rotor through the two-plane path against today's single-plane map, 1e-9
(the issue's contract; seen ~1e-14 on the response, ~1e-11 rpm on the refined grid); closed forms of
the lumped Jeffcott rotor, 1e-9 (exact for the model; seen ~1e-13); against the two-plane FE
(``model.lateral_response``, an independent method on the same stations), the issue's 1e-6 of the
largest response (the two agree to ~1e-10 here).
"""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import model
from model import lateral_modes, lateral_response, lateral_tmm, riccati
from model.errors import RotorFileError
from model.fem_lateral import assemble_lateral
from model.response import compute_response_map, plane_unbalance_columns, response_model
from model.response_map import ResponseMap
from monitor.testing import accel, alerts_for, predicted_1x_m_s2, resolve_maps, speed
from tests.rotor_helpers import rotor_dict, write_rotor
from tests.test_fem_lateral import CLOSED_FORM_RTOL, jeffcott, jeffcott_stiffness, two_plane

FE_RTOL = 1e-6
ISOTROPIC_RTOL = 1e-9
README = (Path(__file__).resolve().parents[1] / "README.md").read_text()


def readme_two_plane_section() -> str:
    return " ".join(README[README.index("### Two-plane reference model"):README.index("### Campbell diagram")].split())


def anisotropic_blower(gyroscopic: bool = False) -> dict:
    """The reference blower on bearings 3.5-5x softer in y than in x (their tapered-roller k_t stays
    on x), the DE bearing on a pedestal softer in y, and a second accelerometer at each bearing at
    90 deg (plus a housing velocity sensor at 45 deg): a sensor's reading depends on its direction."""
    data = rotor_dict("air_blower")
    data["rotor"]["gyroscopic"] = gyroscopic
    for b in data["bearing"]:
        b["k_yy"] = 2.0e8
    de = data["bearing"][1]
    de.update({"support_stiffness_x": 2.0e9, "support_stiffness_y": 6.0e8, "support_damping_x": 2.0e3,
               "support_damping_y": 1.0e3, "support_mass": 60.0})
    for s in list(data["sensor"]):
        data["sensor"].append({**s, "name": s["name"] + "-y", "angle_deg": 90.0})
    data["sensor"].append({"name": "DE-housing", "position": de["position"], "quantity": "velocity",
                           "location": "housing", "angle_deg": 45.0})
    return data


def test_isotropic_reference_rotor_two_plane_map_equals_the_single_plane_map():
    # gyroscopic: the forward criticals of the two-plane model (J_d, J_p) against the single-plane
    # J_d - J_p reduction; the whole map, default grid (its refined bands follow the measured AFs)
    data = rotor_dict("air_blower")
    data["rotor"]["gyroscopic"] = True
    rotor = two_plane(data)
    assert response_model(rotor) is None  # isotropic: the paper's model by default
    single, double = compute_response_map(rotor), compute_response_map(rotor, two_plane=True)
    np.testing.assert_allclose(double.critical_speeds_rpm, single.critical_speeds_rpm, rtol=ISOTROPIC_RTOL)
    np.testing.assert_allclose(double.amplification_factors, single.amplification_factors, rtol=ISOTROPIC_RTOL)
    np.testing.assert_allclose(double.half_power_speeds_rpm, single.half_power_speeds_rpm, rtol=ISOTROPIC_RTOL)
    assert double.speed_rpm.size == single.speed_rpm.size
    np.testing.assert_allclose(double.speed_rpm, single.speed_rpm, rtol=ISOTROPIC_RTOL)
    for name in ("displacement_m", "influence"):
        a, b = getattr(double, name), getattr(single, name)
        assert np.abs(a - b).max() <= ISOTROPIC_RTOL * np.abs(b).max(), name
    assert double.sensor_names == single.sensor_names and double.plane_names == single.plane_names


def test_anisotropic_jeffcott_map_has_the_split_criticals_and_each_sensor_sees_its_direction():
    # a disk of m = 20 kg with damping c to ground, bearings k_x = 2e6, k_y = 8e6 N/m: undamped
    # criticals sqrt(k_x / m), sqrt(k_y / m) (k the disk stiffness, jeffcott_stiffness); the forced
    # response per direction (k_x + i W c - m W^2) X = U W^2, (k_y + i W c - m W^2) Y = -i U W^2
    # (interfaces.md "Phase"): sensor "x" (0 deg, displacement) reads X, "y" (90 deg, acceleration)
    # -W^2 Y, and one at 30 deg X cos 30 + Y sin 30
    c = 40.0
    data = jeffcott(bearings={"k_xx": 2.0e6, "k_yy": 8.0e6}, disk_damping=c)
    data["sensor"].append({"name": "d30", "position": 0.3, "quantity": "displacement", "angle_deg": 30.0})
    rotor = two_plane(data)
    k = np.array([jeffcott_stiffness(2.0e6), jeffcott_stiffness(8.0e6)])
    w_n = np.sqrt(k / 20.0)
    speeds = np.linspace(100.0, 8000.0, 80)
    rmap = compute_response_map(rotor, speeds)
    np.testing.assert_allclose(rmap.critical_speeds_rpm, model.rad_s_to_rpm(w_n), rtol=CLOSED_FORM_RTOL)
    w = model.rpm_to_rad_s(speeds)
    u = 1.0e-4 * np.exp(1j * np.deg2rad(30.0))
    x = u * w**2 / (k[0] + 1j * w * c - 20.0 * w**2)
    y = -1j * u * w**2 / (k[1] + 1j * w * c - 20.0 * w**2)
    np.testing.assert_allclose(rmap.sensor_phasor("x"), x, rtol=CLOSED_FORM_RTOL)
    np.testing.assert_allclose(rmap.sensor_phasor("y"), -(w**2) * y, rtol=CLOSED_FORM_RTOL)
    d30 = x * math.cos(math.radians(30.0)) + y * math.sin(math.radians(30.0))
    np.testing.assert_allclose(rmap.sensor_phasor("d30"), d30, rtol=CLOSED_FORM_RTOL)
    # the phase the map reports is each direction's own: the lag of X (0 deg) and of -W^2 Y (90 deg)
    np.testing.assert_allclose(rmap.sensor_phase_lag_deg("x"), np.mod(-np.angle(x, deg=True), 360.0), atol=1e-7)
    # influence: 1 kg m at 0 deg on the disk's plane is the response per unit of U
    np.testing.assert_allclose(rmap.influence[0, 0], x / u, rtol=CLOSED_FORM_RTOL)


@pytest.mark.parametrize("gyroscopic", [False, True], ids=["planes-split", "p4"])
def test_anisotropic_blower_map_equals_the_two_plane_fe(gyroscopic):
    # without gyroscopic moments the map sweeps x and y as two p = 2 problems, with them one p = 4
    # problem: both against the FE direct solve, sensors (angled, housing) and influence coefficients
    rotor = two_plane(anisotropic_blower(gyroscopic))
    speeds = np.linspace(200.0, 8000.0, 40)
    rmap = compute_response_map(rotor, speeds)
    lm = assemble_lateral(rotor)
    fe_crit = [c.speed_rpm for c in lateral_modes.synchronous_critical_speeds(rotor, (200.0, 8000.0), matrices=lm)]
    np.testing.assert_allclose(rmap.critical_speeds_rpm, fe_crit, rtol=FE_RTOL)
    assert len(fe_crit) >= 4  # split pairs: more criticals than the isotropic rotor's two
    if not gyroscopic:  # the numbers the README quotes
        quoted = re.search(r"Its criticals: \*\*([\d.]+), ([\d.]+), ([\d.]+) and ([\d.]+) rpm\*\*", readme_two_plane_section())
        assert [float(v) for v in quoted.groups()] == [round(float(c), 1) for c in rmap.critical_speeds_rpm]
    cases = np.column_stack([rotor.stations.unbalance_kg_m, plane_unbalance_columns(rotor)])
    for case in range(cases.shape[1]):
        fe = lateral_response.sensor_phasors(
            rotor, lm, lateral_response.unbalance_response(rotor, speeds, cases[:, case], matrices=lm), speeds)
        for i, s in enumerate(rotor.sensors):
            got = rmap.sensor_phasor(s.name) if case == 0 else rmap.influence[i, case - 1]
            assert np.abs(got - fe[s.name]).max() <= FE_RTOL * np.abs(fe[s.name]).max(), (case, s.name)
    # the direction matters: the y accelerometers read other values than the x ones
    x, y = rmap.sensor_phasor("DE-accel"), rmap.sensor_phasor("DE-accel-y")
    assert np.abs(np.abs(y) / np.abs(x) - 1.0).max() > 0.5


def _p4_riccati_response(tp, speeds_rpm, cases):
    """The whole rotor's p = 4 Riccati sweep in the physical planes (the 4x4 stations of
    ``lateral_tmm.station_stiffness``, the forcing ``F_Qx = U W^2``, ``F_Qy = -i U W^2``): the forced
    sweep the map used before the circles (an independent elimination of the same equations)."""
    omega = model.rpm_to_rad_s(speeds_rpm)
    w2 = omega**2

    def force(i):
        if not np.any(cases[i]):
            return None
        f = np.zeros((4, cases.shape[1], omega.size), dtype=complex)
        f[1] = cases[i][:, None] * w2
        f[3] = -1j * f[1]
        return f

    result = riccati.sweep(tp.n_stations, tp.fields, lateral_tmm.station_stiffness(tp, 1j * omega, omega), force,
                           n_speeds=omega.size, n_cases=cases.shape[1], dtype=complex, record=True)
    return riccati.back_substitute(result, riccati.forced_end_displacement(result))


@pytest.mark.parametrize("cross", [False, True], ids=["anisotropic", "cross-coupled"])
def test_coupled_circles_equal_the_p4_sweep_and_the_fe(cross):
    # the anisotropic gyroscopic blower's forced response: backward and forward circles (two p = 2
    # sweeps) coupled at its two anisotropic supports (lateral_tmm.unbalance_responses), against the
    # p = 4 sweep of the whole rotor (both exact eliminations of one linear problem: 1e-10 of the
    # largest response, seen 2e-13; 801 speeds through both split criticals and the backward ones)
    # and the two-plane FE's direct solve (1e-6); with a cross-coupled NDE bearing too (k_xy,
    # k_yx: the circles then also couple there through Z_xy + Z_yx)
    data = anisotropic_blower(True)
    if cross:
        data["bearing"][0].update({"k_xy": 3.0e7, "k_yx": -1.0e7})
    rotor = two_plane(data)
    tp = lateral_tmm.two_plane_rotor(rotor)
    cases = np.column_stack([rotor.stations.unbalance_kg_m, plane_unbalance_columns(rotor)])
    speeds = np.linspace(0.0, 8000.0, 801)
    got = lateral_tmm.unbalance_responses(tp, speeds, cases)
    ref = _p4_riccati_response(tp, speeds, cases)
    assert np.abs(got - ref).max() <= 1e-10 * np.abs(ref).max()
    few = speeds[10::40]
    lm = assemble_lateral(rotor)
    fe = lateral_response.unbalance_response(rotor, few, cases[:, 0], matrices=lm)
    x_dofs, y_dofs = lm.translation_dofs()
    tmm_xy = got[:, [0, 2], 0, 10::40]
    fe_xy = np.stack([fe[x_dofs], fe[y_dofs]], axis=1)
    assert np.abs(tmm_xy - fe_xy).max() <= FE_RTOL * np.abs(fe_xy).max()


def test_map_json_orbits_of_the_anisotropic_rotor_and_sensors_in_their_direction(tmp_path):
    path = write_rotor(tmp_path, anisotropic_blower(), "aniso.toml")
    out = subprocess.run([sys.executable, "-m", "model.cli", "map", str(path), "--json", "--orbits",
                          "--speeds", "1000:6000:250"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert doc["model"] == "two-plane"
    rotor = model.load_rotor(path, two_plane=True)
    speeds = np.array(doc["speed_rpm"])
    lm = assemble_lateral(rotor)
    fe = lateral_response.unbalance_response(rotor, speeds, matrices=lm)
    fe_orbits = lateral_response.station_orbits(lm, fe)
    orbits = doc["orbits"]
    scale = fe_orbits.major_m.max()
    np.testing.assert_allclose(orbits["major_m"], fe_orbits.major_m, rtol=0, atol=FE_RTOL * scale)
    np.testing.assert_allclose(orbits["minor_m"], fe_orbits.minor_m, rtol=0, atol=FE_RTOL * scale)
    clear = fe_orbits.minor_m > 1e-3 * fe_orbits.major_m  # tilt and whirl are defined on clear ellipses
    assert (np.array(orbits["whirl"])[clear] == fe_orbits.whirl[clear]).all()
    tilt = np.array(orbits["tilt_deg"]) - fe_orbits.tilt_deg
    assert np.abs((tilt + 90.0) % 180.0 - 90.0)[clear & (fe_orbits.major_m > 1e-2 * scale)].max() < 1e-4
    assert {"forward", "backward"} <= set(np.array(orbits["whirl"]).ravel())  # anisotropy: both whirls
    # each sensor's amplitude is the projection of its station's orbit on its axis (<= the major axis)
    fe_read = lateral_response.sensor_phasors(rotor, lm, fe, speeds)
    for s in rotor.sensors:
        got = doc["sensors"][s.name]
        assert got["angle_deg"] == s.angle_deg
        np.testing.assert_allclose(got["amplitude"], np.abs(fe_read[s.name]), rtol=FE_RTOL)
        if s.location == "shaft" and s.quantity == "displacement":
            assert (np.array(got["amplitude"]) <= np.array(orbits["major_m"])[s.station] * (1 + 1e-12)).all()


def test_anisotropic_rotor_through_map_file_and_monitor_raises_excess_response_per_sensor_direction(tmp_path):
    path = write_rotor(tmp_path, anisotropic_blower(), "aniso.toml")
    map_path = tmp_path / "aniso.npz"
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}")
    out = subprocess.run(["blower-model", "map", str(path), "-o", str(map_path)], capture_output=True, text=True,
                         timeout=120, env=env)
    assert out.returncode == 0, out.stderr
    rmap = ResponseMap.load(map_path)
    # the map file carries each sensor's direction (its predictions are along it)
    assert dict(zip(rmap.sensor_names, rmap.sensor_angles_deg)) == {
        "NDE-accel": 0.0, "DE-accel": 0.0, "NDE-accel-y": 90.0, "DE-accel-y": 90.0, "DE-housing": 45.0}
    # the monitor's own --rotor path computes the same map from the rotor file
    assert resolve_maps(path)[rmap.asset].content_hash == rmap.content_hash
    asset = rmap.asset
    config = {"rules.excess_response.delay_s": 2.0, "rules.critical_speed_proximity.dwell_s": 1000.0}
    # steady at the working speed (outside every critical's API 684 band: no passage multiplier),
    # where the soft y direction responds more than the x direction at the DE bearing
    at = rmap.working_speed_rpm
    pred_x = predicted_1x_m_s2(config, rmap, "DE-accel", at)
    pred_y = predicted_1x_m_s2(config, rmap, "DE-accel-y", at)
    assert pred_y > 1.6 * pred_x > 0
    quoted = re.search(r"at 6000 rpm its DE accelerometer at 90 deg is predicted ([\d.]+) x", readme_two_plane_section())
    assert at == 6000.0 and float(quoted.group(1)) == round(pred_y / pred_x, 1)

    nde = {name: predicted_1x_m_s2(config, rmap, name, at) for name in ("NDE-accel", "NDE-accel-y")}

    def run(reading_x, reading_y):
        samples = []
        for k in range(60):  # 6 s at 10 Hz: past the 2 s delay
            t = k * 100_000_000
            samples += [speed(asset, t, at), accel(asset, "DE-accel", t, reading_x), accel(asset, "DE-accel-y", t, reading_y)]
            samples += [accel(asset, name, t, value) for name, value in nde.items()]  # as predicted: no alert
        return [(a.rule, a.state, a.sensor) for a in alerts_for(config, map_path, samples) if a.rule == "excess-response"]

    # one reading of 1.5 x the x prediction on both: an excess for the x accelerometer only, as the
    # same vibration is within the soft y direction's larger prediction (ratio 1.5 / 1.6 < 1.25)
    assert run(1.5 * pred_x, 1.5 * pred_x) == [("excess-response", "raised", "DE-accel")]
    # 1.5 x its own prediction on y: then y raises
    assert run(pred_x, 1.5 * pred_y) == [("excess-response", "raised", "DE-accel-y")]


def test_map_of_a_cross_coupled_or_speed_dependent_anisotropic_rotor_is_one_clear_line(tmp_path):
    data = anisotropic_blower()
    data["bearing"][0]["k_xy"] = 1.0e6
    path = write_rotor(tmp_path, data, "cross.toml")
    with pytest.raises(RotorFileError, match=r"\[\[bearing\]\] #1 \('NDE'\) key 'k_xy' = 1000000.0: .*campbell"):
        compute_response_map(model.load_rotor(path, two_plane=True))
    data = anisotropic_blower()
    data["rotor"]["speed_dependent_bearings"] = True
    path = write_rotor(tmp_path, data, "speed.toml")
    out = subprocess.run([sys.executable, "-m", "model.cli", "map", str(path), "-o", str(tmp_path / "m.npz")],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1 and "'speed_dependent_bearings' = true" in out.stderr
