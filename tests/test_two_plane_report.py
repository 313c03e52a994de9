"""``blower-model report`` of a rotor the two-plane model needs (``model.report.write_two_plane_report``):
the anisotropic blower's report holds the two-plane criticals with whirl and API 684 margins, the x
and y mode shapes, the two-plane map's Bode plot, the Campbell diagram, the stability screening, the
orbits, the supports' 2x2 coefficients and dynamic force, and one line per single-plane section left out; its numbers are what ``critical-speeds --json``
and the report's ``campbell`` command line print (run as a user would, beside the report). A
cross-coupled rotor's report (no undamped critical) works too.

Numbers are compared as the Markdown prints them (``.1f`` rpm): the same computation, so equal to the
last digit.
"""

from __future__ import annotations

import json
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import model
from model import lateral_tmm
from model.errors import RotorFileError
from model.response import bearing_dynamic_force_n
from model.two_plane_bearing_force import bearing_dynamic_force_n as two_plane_force_n, support_force_phasors_n
from model.report import SINGLE_PLANE_ONLY, campbell_command, write_rotor_report
from tests.rotor_helpers import write_rotor
from tests.test_fem_lateral import jeffcott, two_plane
from tests.test_two_plane_map import anisotropic_blower

ENV = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}"}
FILES = ("rotor.png", "bode.png", "modes.png", "campbell.png", "stability.png", "orbits.png", "campbell.json",
         "stability.json", "report.md")


def table_rows(md: str, heading: str) -> list[list[str]]:
    """The cells of the first Markdown table after ``heading`` (header and rule dropped)."""
    lines = md[md.index(heading):].splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("| "))
    rows = []
    for line in lines[start + 2:]:
        if not line.startswith("| "):
            break
        rows.append([cell.strip() for cell in line.strip("|").split("|")])
    return rows


@pytest.fixture(scope="module")
def anisotropic(tmp_path_factory):
    """The anisotropic blower (no gyroscopic moments: four split, straight-line criticals): the
    report through the console script, and what ``critical-speeds --json`` and the report's Campbell
    command line print, the three run at once (the report is the long one)."""
    tmp = tmp_path_factory.mktemp("aniso-report")
    path = write_rotor(tmp, anisotropic_blower(gyroscopic=False), "aniso.toml")
    rotor = model.load_rotor(path, two_plane=True)
    argv = {"report": ["blower-model", "report", str(path), "-o", str(tmp / "rep")],
            "critical-speeds": ["blower-model", "critical-speeds", str(path), "--json"],
            "campbell": shlex.split(campbell_command(rotor))}
    procs = {k: subprocess.Popen(a, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV) for k, a in argv.items()}
    out = {}
    try:
        for name, proc in procs.items():
            stdout, stderr = proc.communicate(timeout=300)
            assert proc.returncode == 0, stderr
            out[name] = stdout
    finally:
        for proc in procs.values():
            proc.kill()
    return path, tmp / "rep", out


def test_anisotropic_report_files_and_sections(anisotropic):
    _, rep, out = anisotropic
    assert out["report"].split() == [str(rep / name) for name in FILES]
    for name in FILES[:6]:
        data = (rep / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    md = (rep / "report.md").read_text()
    for heading in ("## Critical speeds (two-plane model)", "![Bode](bode.png)", "## Mode shapes (two-plane model)",
                    "![Modes](modes.png)", "Supports of the two-plane model", "## Campbell diagram",
                    "## Stability screening (API 684 Level I)", "## Orbits at the operating speed",
                    "## Left out (single-plane only)", "Torsional natural frequencies"):
        assert heading in md, heading
    assert md.count("- Not in this report: ") == len(SINGLE_PLANE_ONLY) == 2
    # the single-plane sections are not there (they would be silently wrong for these supports)
    assert "k_r = 0 (point support)" not in md and "| bearing | source | load [N] | k_t [N/m] |" not in md
    assert json.loads((rep / "campbell.json").read_text()) == json.loads(out["campbell"])


def test_anisotropic_report_numbers_are_the_commands(anisotropic):
    _, rep, out = anisotropic
    md = (rep / "report.md").read_text()
    doc = json.loads(out["critical-speeds"])
    criticals, whirl = doc["critical_speeds_rpm"], doc["whirl"]
    assert len(criticals) == 4 and set(whirl) == {"linear"}  # split pairs, straight lines (no gyroscopics)
    margin_rows = table_rows(md, "## Critical speeds (two-plane model)")
    mode_rows = table_rows(md, "## Mode shapes (two-plane model)")
    op = 6000.0
    assert [r[1] for r in margin_rows] == [r[1] for r in mode_rows] == [f"{nc:.1f}" for nc in criticals]
    assert [r[2] for r in margin_rows] == [r[2] for r in mode_rows] == whirl
    # API 684 actual margin 100 |N - Nc| / N (standards.md), from the command's criticals
    assert [r[8] for r in margin_rows] == [f"{100 * abs(op - nc) / op:.1f}" for nc in criticals]
    # the modes along y come first in each split pair (y is the soft direction here: k_yy = 2e8 N/m)
    assert [r[3].split()[0] for r in mode_rows] == ["y", "x", "y", "x"]
    campbell = json.loads(out["campbell"])
    crossings = [(w, f"{nc:.1f}") for w, ncs in campbell["crossings_rpm"].items() for nc in ncs]
    assert [(r[0], r[1]) for r in table_rows(md, "## Campbell diagram")] == crossings
    # the two-plane bearing force at the operating speed and at each critical, both bearings
    force_header = next(line for line in md.splitlines() if line.startswith("| bearing | static load [N] |"))
    assert force_header.split("|")[3:-1] == [f" at {s:.0f} rpm " for s in [op, *criticals]]
    assert [r[0] for r in table_rows(md, "| bearing | static load [N] |")] == ["NDE", "DE"]
    np.testing.assert_allclose(sorted(float(nc) for _, nc in crossings), criticals, atol=0.05)


def test_the_refusal_names_the_commands_that_take_a_two_plane_rotor(anisotropic, tmp_path):
    path, _, _ = anisotropic
    with pytest.raises(RotorFileError) as refused:
        model.load_rotor(path)  # bearings, balance, calibrate: single-plane
    for command in ("map", "serve", "simulate", "critical-speeds", "modes", "report", "campbell", "stability"):
        assert re.search(rf"\b{command}\b", str(refused.value)), command
    seal = {"name": "seal", "position": 0.3, "k_xx": 1.0e6, "k_yy": 1.0e6, "k_xy": 2.0e3, "k_yx": -2.0e3}
    cross = write_rotor(tmp_path, jeffcott(disk_damping=400.0, extra_bearings=[seal]), "cross.toml")
    with pytest.raises(RotorFileError, match=r"'k_xy' = 2000.0: .*: report, campbell and stability take it"):
        model.load_rotor(cross)


def test_two_plane_bearing_force_is_the_single_plane_one_when_isotropic_and_balances_the_jeffcott_disk():
    # isotropic reference rotor: circular forward whirl, so the force ellipse's semi-major axis is the
    # single-plane |Z Y| (1e-9, as the isotropic special case everywhere; seen 3e-15)
    rotor = model.load_rotor(Path(model.__file__).parent / "rotors" / "air_blower.toml")
    speeds = [1000.0, 2165.0, 6000.0]
    single = bearing_dynamic_force_n(rotor, speeds)
    double = two_plane_force_n(rotor, lateral_tmm.two_plane_rotor(rotor), speeds)
    for name in single:
        np.testing.assert_allclose(double[name], single[name], rtol=1e-9)
    # anisotropic damped supports under a massless shaft: the supports carry the disk's unbalance and
    # inertia force, F_A + F_B = (U W^2, -i U W^2) + m W^2 u_disk (equilibrium; round-off, seen 7e-16)
    jeff = two_plane(jeffcott(bearings={"k_xx": 2.0e6, "k_yy": 8.0e6, "c_xx": 30.0, "c_yy": 50.0}))
    tp = lateral_tmm.two_plane_rotor(jeff)
    speeds = np.array([500.0, 3000.0, 9000.0])
    forces = support_force_phasors_n(jeff, tp, speeds)
    w, disk = model.rpm_to_rad_s(speeds), jeff.disk_stations["disk"]
    u = lateral_tmm.unbalance_response(tp, speeds, jeff.stations.unbalance_kg_m)[disk][[0, 2]]
    unbalance = jeff.stations.unbalance_kg_m[disk]
    expected = np.array([unbalance * w**2, -1j * unbalance * w**2]) + 20.0 * w**2 * u
    assert np.abs(forces["A"] + forces["B"] - expected).max() <= 1e-9 * np.abs(expected).max()


def test_cross_coupled_rotor_report_has_what_applies(tmp_path):
    # the Jeffcott rotor with a cross-coupled seal at the disk: no undamped synchronous critical, so no
    # map, margins or mode shapes (said in one paragraph); the Campbell diagram's damped 1X crossing,
    # the stability screening and the orbits are there
    seal = {"name": "seal", "position": 0.3, "k_xx": 1.0e6, "k_yy": 1.0e6, "k_xy": 2.0e3, "k_yx": -2.0e3}
    data = jeffcott(disk_damping=400.0, extra_bearings=[seal])
    data["rotor"]["speed_range_rpm"] = [0.0, 20000.0]
    path = write_rotor(tmp_path, data, "cross.toml")
    paths = write_rotor_report(path, tmp_path / "rep")
    assert [p.name for p in paths] == [n for n in FILES if n not in ("bode.png", "modes.png")]
    md = paths[-1].read_text()
    assert "Not computed: cross-coupled supports" in md and "## Critical speeds (two-plane model)" not in md
    for heading in ("## Campbell diagram", "## Stability screening (API 684 Level I)", "## Orbits at the operating speed",
                    "## Left out (single-plane only)"):
        assert heading in md, heading
    campbell = json.loads((tmp_path / "rep" / "campbell.json").read_text())
    crossings = [(w, f"{nc:.1f}") for w, ncs in campbell["crossings_rpm"].items() for nc in ncs]
    assert crossings and [(r[0], r[1]) for r in table_rows(md, "## Campbell diagram")] == crossings
    supports = table_rows(md, "Supports of the two-plane model")
    assert supports[-1][0] == "seal" and supports[-1][3].split(" / ")[1:3] == ["2.000e+03", "-2.000e+03"]
