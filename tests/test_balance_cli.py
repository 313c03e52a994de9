"""``blower-model balance`` as a user runs it: console script in a subprocess, real MCAP logs."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from balance_helpers import blower_with, steady_scenario, write_plant_log
from replay.simulate import Scenario
from rotor_helpers import build, write_rotor

REPO = Path(__file__).resolve().parents[1]
SPOTS = (("impeller", 6e-3, 120.0), ("pulley", 2e-3, 250.0))
PLANE_FIELDS = {"name", "unbalance_kg_m", "angle_deg", "uncertainty_kg_m", "permissible_kg_m", "ratio_to_permissible",
                "equivalent_grade_mm_s", "correction"}


def _run(*args, timeout_s: float = 120.0) -> subprocess.CompletedProcess:
    script = Path(sys.executable).with_name("blower-model")
    argv = [str(script)] if script.exists() else [sys.executable, "-m", "model.cli"]
    env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.run(argv + ["balance", *map(str, args)], capture_output=True, text=True, timeout=timeout_s,
                          env=env, stdin=subprocess.DEVNULL)


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    """A rotor file and its logs: 2 steady speeds; a trial run per plane at 6000 rpm; a log without
    phase; a run-up with no steady speed; a rotor with one sensor."""
    tmp = tmp_path_factory.mktemp("balance")
    data = blower_with(SPOTS)
    rotor = write_rotor(tmp, data, "blower.toml")
    steady = steady_scenario([4000.0, 6000.0])
    out = {"rotor": rotor, "tmp": tmp, "steady": write_plant_log(tmp / "steady.mcap", data, steady)}
    radii = {p.name: p.radius_m for p in build(data).balancing_planes}
    for k, (plane, mass, angle) in enumerate((("impeller", 0.03, 0.0), ("pulley", 0.03, 90.0))):
        trial = blower_with(SPOTS + ((plane, mass * radii[plane], angle),))
        out[plane] = write_plant_log(tmp / f"trial-{plane}.mcap", trial, steady, seed=10 + k)
    out["nophase"] = write_plant_log(tmp / "nophase.mcap", data, steady, drop_phase=True)
    ramp = Scenario(name="ramp", description="", duration_s=30.0, speed_knots=((0.0, 0.0), (30.0, 6000.0)),
                    unbalance_knots=((0.0, 1.0),))
    out["ramp"] = write_plant_log(tmp / "ramp.mcap", data, ramp)
    one = blower_with(SPOTS, sensors=[("NDE-accel", 0.06, "acceleration", 0.0)])
    out["one_sensor_rotor"] = write_rotor(tmp, one, "one-sensor.toml")
    out["one_sensor"] = write_plant_log(tmp / "one.mcap", one, steady_scenario([6000.0]))
    return out


def test_json_has_the_issue_fields_and_finds_the_heavy_spots(logs):
    out = _run(logs["rotor"], logs["steady"], "--json")
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert {"planes", "residual_rms_m_s2", "speeds_used_rpm"} <= set(doc)
    assert doc["speeds_used_rpm"] == pytest.approx([4000.0, 6000.0], abs=1.0)
    for plane, (name, u, angle) in zip(doc["planes"], SPOTS):
        assert PLANE_FIELDS <= set(plane) and set(plane["correction"]) == {"mass_kg", "radius_m", "angle_deg"}
        assert plane["name"] == name
        # within 3 sigma of the fit's own uncertainty (the pulley is the weaker plane at 4000 and 6000 rpm)
        error = plane["unbalance_kg_m"] * np.exp(1j * np.radians(plane["angle_deg"])) - u * np.exp(1j * np.radians(angle))
        assert abs(error) < 3.0 * plane["uncertainty_kg_m"] < 0.2 * u
        assert plane["ratio_to_permissible"] == pytest.approx(plane["unbalance_kg_m"] / plane["permissible_kg_m"])
        c = plane["correction"]
        assert c["mass_kg"] * c["radius_m"] == pytest.approx(plane["unbalance_kg_m"])
    assert doc["grade_mm_s"] == 6.3 and doc["mode"] == "steady"


def test_table_and_trial_weights_beside_the_model(logs):
    out = _run(logs["rotor"], logs["steady"], "--speed-rpm", "6000",
               "--trial", f"impeller:0.03:0:{logs['impeller']}", "--trial", f"pulley:0.03:90:{logs['pulley']}")
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[1].split()[:3] == ["plane", "unbalance", "angle"]
    assert lines[3].startswith("impeller") and lines[4].startswith("pulley")
    assert any(line.startswith("trial-weight unbalance at 6000 rpm: impeller") for line in lines)
    doc = json.loads(_run(logs["rotor"], logs["steady"], "--speed-rpm", "6000", "--json",
                          "--trial", f"impeller:0.03:0:{logs['impeller']}",
                          "--trial", f"pulley:0.03:90:{logs['pulley']}").stdout)
    ratios = [c["amplitude_ratio"] for c in doc["trial_weight"]["coefficients"]]
    assert len(ratios) == 4 and np.allclose(ratios, 1.0, atol=0.05)


BAD_INPUT = {
    "no phase": (("{rotor}", "{nophase}"), ["nophase.mcap", "phase_deg"]),
    "no steady speed": (("{rotor}", "{ramp}"), ["ramp.mcap", "never stays steady", "--run-up"]),
    "no such speed": (("{rotor}", "{steady}", "--speed-rpm", "3000"), ["--speed-rpm 3000", "4000, 6000"]),
    "a plane no sensor separates": (("{one_sensor_rotor}", "{one_sensor}"), ["rank-deficient", "'pulley'"]),
    "bad trial": (("{rotor}", "{steady}", "--trial", "impeller:heavy:0:x.mcap"), ["--trial", "MASS_KG"]),
    "unknown trial plane": (("{rotor}", "{steady}", "--trial", "fan:0.01:0:{steady}"), ["fan", "impeller, pulley"]),
    "missing log": (("{rotor}", "{tmp}/absent.mcap"), ["absent.mcap"]),
}


def test_bad_input_is_one_line_exit_2_and_no_output(logs):
    """Every case in its own process, two at a time (each is a fresh interpreter, ~1 s)."""
    fill = {k: str(v) for k, v in logs.items()}
    with ThreadPoolExecutor(max_workers=2) as pool:
        runs = dict(zip(BAD_INPUT, pool.map(lambda case: _run(*[a.format(**fill) for a in case[0]], "--json"),
                                            BAD_INPUT.values())))
    for case, out in runs.items():
        assert out.returncode == 2, (case, out.stderr)
        assert out.stdout == "", case
        assert len(out.stderr.strip().splitlines()) == 1 and "Traceback" not in out.stderr, (case, out.stderr)
        for name in BAD_INPUT[case][1]:
            assert name in out.stderr, (case, out.stderr)
