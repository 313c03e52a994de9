"""The blower-model command-line contract (rotor-format.md), run as a user would."""

import json
import subprocess
import sys

import numpy as np
import pytest

import model
from model.response_map import ResponseMap
from tests.rotor_helpers import ROTORS, write_rotor

ROTOR = str(ROTORS / "air_blower.toml")


def run(*args):
    return subprocess.run([sys.executable, "-m", "model.cli", *args], capture_output=True, text=True, timeout=120)


def test_critical_speeds_json_matches_the_paper_within_2_percent():
    out = run("critical-speeds", ROTOR, "--json")
    assert out.returncode == 0, out.stderr
    rpm = json.loads(out.stdout)["critical_speeds_rpm"]
    assert len(rpm) == 2
    # published values: the paper's TMM critical speeds (Section 3.1)
    np.testing.assert_allclose(rpm, [2167.0, 4819.0], rtol=0.02)


def test_map_json_with_speeds():
    out = run("map", ROTOR, "--json", "--speeds", "1000:6000:500")
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert doc["speed_rpm"] == [1000.0 + 500 * i for i in range(11)]
    rotor = model.load_rotor(ROTOR)
    y = model.station_response(rotor, np.array(doc["speed_rpm"]))
    for s in rotor.sensors:
        got = doc["sensors"][s.name]
        assert got["unit"] == "m/s^2 0-peak"
        np.testing.assert_allclose(got["amplitude"], model.rpm_to_rad_s(np.array(doc["speed_rpm"])) ** 2 * np.abs(y[s.station]), rtol=1e-9)
        assert len(got["phase_deg"]) == 11
        # interfaces.md "Phase": lag behind the keyphasor of the acceleration -W^2 Y (sensor at 0 deg)
        lag = np.mod(-np.degrees(np.angle(-model.rpm_to_rad_s(np.array(doc["speed_rpm"])) ** 2 * y[s.station])), 360.0)
        diff = (np.array(got["phase_deg"]) - lag + 180.0) % 360.0 - 180.0
        assert np.max(np.abs(diff)) < 1e-6 and min(got["phase_deg"]) >= 0.0 and max(got["phase_deg"]) < 360.0
    assert doc["critical_speeds_rpm"] == pytest.approx(model.critical_speeds_rpm(rotor, (1000.0, 6000.0)).tolist())


def test_map_file_and_bad_speeds(tmp_path):
    out = run("map", ROTOR, "-o", str(tmp_path / "m.npz"))
    assert out.returncode == 0, out.stderr
    rmap = ResponseMap.load(tmp_path / "m.npz")
    assert rmap.asset == "air-blower" and rmap.critical_speeds_rpm.size == 2
    bad = run("map", ROTOR, "--json", "--speeds", "8000:0:10")
    assert bad.returncode != 0 and "START <= STOP" in bad.stderr


def test_bad_rotor_file_exit_code_and_message(tmp_path):
    path = tmp_path / "r.toml"
    path.write_text((ROTORS / "air_blower.toml").read_text().replace("mass = 264.45", "mass = -1.0"))
    out = run("critical-speeds", str(path), "--json")
    assert out.returncode == 2
    assert str(path) in out.stderr and "'mass'" in out.stderr and "-1.0" in out.stderr


def test_modes_json():
    # the report command through its console script: tests/test_two_plane_report.py (the anisotropic
    # blower's, file list and PNGs); the single-plane report's content: tests/test_report.py
    out = run("modes", ROTOR, "--json")
    assert out.returncode == 0, out.stderr
    modes = json.loads(out.stdout)["modes"]
    assert len(modes) == 2 and max(abs(v) for v in modes[0]["y"]) == pytest.approx(1.0)


def test_import_model_loads_numerics_only():
    # model's names load on first use (PEP 562): touch every one, so the whole numerics package is imported
    code = ("import sys, model; [getattr(model, name) for name in model.__all__]; "
            "bad = [m for m in ('zenoh', 'rerun', 'mcap', 'matplotlib') if m in sys.modules]; print(bad)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.stdout.strip() == "[]", out.stdout + out.stderr


def test_critical_speeds_of_an_anisotropic_rotor_are_the_two_plane_fe_s_with_their_whirl(tmp_path):
    # the anisotropic blower with gyroscopic moments: split pairs, one backward critical each, as the
    # two-plane FE (state-space, the same stations) finds them; 1e-6 as in tests/test_two_plane_map.py
    from model import lateral_modes
    from tests.test_two_plane_map import FE_RTOL, anisotropic_blower

    path = write_rotor(tmp_path, anisotropic_blower(gyroscopic=True), "aniso.toml")
    out = run("critical-speeds", str(path), "--json")
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    rotor = model.load_rotor(path, two_plane=True)
    fe = lateral_modes.synchronous_critical_speeds(rotor)
    np.testing.assert_allclose(doc["critical_speeds_rpm"], [c.speed_rpm for c in fe], rtol=FE_RTOL)
    assert doc["whirl"] == [c.whirl for c in fe] and {"forward", "backward"} <= set(doc["whirl"])
    first_two = run("critical-speeds", str(path), "-n", "2")
    assert first_two.returncode == 0 and first_two.stdout.count("critical speed") == 2
    assert first_two.stdout.splitlines()[0].endswith(doc["whirl"][0])
