"""``blower-model campbell`` (issue 10): the issue's JSON, run as a user would, against the library
and the two-plane FE; bad input; the README's Campbell numbers."""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np

from model import lateral_modes
from tests.rotor_helpers import ROTORS, rotor_dict, write_rotor
from tests.test_fem_lateral import cross_coupled, jeffcott, jeffcott_stiffness, two_plane

ROTOR = str(ROTORS / "air_blower.toml")
ENV = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}"}


def run(*args):
    return subprocess.run(["blower-model", "campbell", *args], capture_output=True, text=True, timeout=120, env=ENV)


def gyroscopic_reference(tmp_path) -> str:
    data = rotor_dict("air_blower")
    data["rotor"]["gyroscopic"] = True
    return str(write_rotor(tmp_path, data, "gyro.toml"))


def test_campbell_json_is_the_issues_object_and_equals_the_fe(tmp_path):
    path = gyroscopic_reference(tmp_path)
    out = run(path, "--speeds", "0:9000:3000", "--modes", "4", "--json")
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout)
    assert set(got) == {"speed_rpm", "modes", "crossings_rpm"}
    assert got["speed_rpm"] == [0.0, 3000.0, 6000.0, 9000.0]
    assert len(got["modes"]) == 4
    assert all(set(m) == {"frequency_hz", "whirl", "damping_ratio", "log_decrement"} for m in got["modes"])
    assert set(got["crossings_rpm"]) == {"forward", "backward"}
    # the independent two-plane FE on the same rotor: 1e-6 (module test_lateral_tmm's tolerance)
    rotor = two_plane(json.loads(json.dumps(rotor_dict("air_blower") | {"rotor": {**rotor_dict("air_blower")["rotor"], "gyroscopic": True}})))
    fe = lateral_modes.damped_modes(rotor, got["speed_rpm"], 4)
    freq = np.array([m["frequency_hz"] for m in got["modes"]]).T
    np.testing.assert_allclose(freq, fe.frequency_hz, rtol=1e-6)
    np.testing.assert_allclose(np.array([m["log_decrement"] for m in got["modes"]]).T, fe.log_decrement, rtol=1e-6, atol=1e-6)
    assert [m["whirl"][2] for m in got["modes"]] == list(fe.whirl[2])  # 6000 rpm: split, no ambiguity
    crit = lateral_modes.synchronous_critical_speeds(rotor, (1.0, 9000.0))
    for whirl in ("forward", "backward"):
        np.testing.assert_allclose(got["crossings_rpm"][whirl], [c.speed_rpm for c in crit if c.whirl == whirl], rtol=1e-6)


def test_cross_coupled_rotor_crossings_come_from_the_damped_curves(tmp_path):
    # no gyroscopic moments: each mode's frequency is the same at every speed, so the 1X line meets
    # it at 60 f_d exactly (linear interpolation is exact on a line); closed form m s^2 + c s + k - i q
    c, k_s, q = 400.0, 1.0e6, 2.0e4
    data = jeffcott(disk_damping=c, extra_bearings=[{"name": "seal", "position": 0.3, "k_xx": k_s, "k_yy": k_s,
                                                     "k_xy": q, "k_yx": -q}])
    path = write_rotor(tmp_path, data, "cc.toml")
    assert cross_coupled(q, c, k_s).lateral_supports is not None  # the same rotor the FE tests use
    out = run(str(path), "--speeds", "0:60000:500", "--modes", "2", "--json")
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout)
    roots = np.roots([20.0, c, jeffcott_stiffness(1.0e9) + k_s - 1j * q])
    forward = roots[roots.imag > 0][0].imag * 60 / (2 * math.pi)
    backward = -roots[roots.imag < 0][0].imag * 60 / (2 * math.pi)
    np.testing.assert_allclose(got["crossings_rpm"]["forward"], [forward], rtol=1e-9)
    np.testing.assert_allclose(got["crossings_rpm"]["backward"], [backward], rtol=1e-9)


def test_campbell_table_and_bad_input():
    out = run(ROTOR, "--speeds", "0:6000:3000", "--modes", "2")
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[0].split()[:3] == ["speed_rpm", "mode", "1"] and len(lines) == 1 + 3 + 2
    assert lines[-2].startswith("1X crossings [rpm]: forward 2165.0, 4820.1")  # the single-plane criticals
    # the command's own bounds (argparse's type errors are clikit's, tested with the other commands)
    for args, needle in ((("--modes", "41"), "--modes 41"), (("--speeds", "0:10000:1"), "at most 2001")):
        bad = run(ROTOR, *args)
        assert bad.returncode == 2 and needle in bad.stderr and len(bad.stderr.strip().splitlines()) == 1, bad.stderr
    missing = run("no-such-rotor.toml")
    assert missing.returncode == 2 and "no-such-rotor.toml" in missing.stderr and "Traceback" not in missing.stderr


def test_readme_campbell_numbers_are_the_models(tmp_path):
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    text = " ".join(readme[readme.index("### Campbell diagram"):readme.index("### Limits of a rotor file")].split())
    out = run(gyroscopic_reference(tmp_path), "--speeds", "0:8000:2000", "--modes", "4", "--json")
    got = json.loads(out.stdout)
    fwd = [float(v) for v in re.search(r"forward crossings ([\d.]+) and ([\d.]+) rpm", text).groups()]
    bwd = [float(v) for v in re.search(r"backward ([\d.]+), ([\d.]+) and ([\d.]+) rpm", text).groups()]
    assert fwd == [round(v, 1) for v in got["crossings_rpm"]["forward"]]
    assert bwd == [round(v, 1) for v in got["crossings_rpm"]["backward"]]
    m = re.search(r"at 8000 rpm: ([\d.]+) Hz backward \(log decrement ([\d.]+)\) and ([\d.]+) Hz forward \(([\d.]+)\)",
                  text).groups()
    assert [float(v) for v in m] == [round(got["modes"][0]["frequency_hz"][-1], 2), round(got["modes"][0]["log_decrement"][-1], 3),
                                     round(got["modes"][1]["frequency_hz"][-1], 2), round(got["modes"][1]["log_decrement"][-1], 3)]
    assert [got["modes"][0]["whirl"][-1], got["modes"][1]["whirl"][-1]] == ["backward", "forward"]
