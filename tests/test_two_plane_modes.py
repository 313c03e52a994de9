"""``blower-model modes`` of a two-plane rotor (``model.two_plane_modes``): the mode shape at each
synchronous critical speed ``critical-speeds`` prints, x and y per station, the orbit's whirl.

Tolerances: the lumped Jeffcott rotor's closed form is exact for the model, 1e-9 as in
tests/test_fem_lateral.py (round-off of one Riccati sweep and an SVD). Against the two-plane FE
(an independent method on the same stations: state vector, sparse eigenproblem
``(K - Omega^2 (M - i G)) Q = 0``) 1e-6 of the largest deflection (1): both normalize by the same
entry, the criticals agree to ~1e-10 (tests/test_two_plane_map.py), and a shape's error is the
root's error over the relative gap to the next critical of its factor (>= 3 % here), far below 1e-6.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import model
from model import lateral_modes
from model.cli import main as blower_model
from model.fem_lateral import STATION_DOFS, X, Y
from model.response import response_model
from model.two_plane_modes import two_plane_mode_shapes
from tests.rotor_helpers import write_rotor
from tests.test_fem_lateral import CLOSED_FORM_RTOL, SPLIT_CASES, jeffcott, jeffcott_stiffness, two_plane
from tests.test_two_plane_map import FE_RTOL, anisotropic_blower

ENV = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}"}


@pytest.mark.parametrize("case", SPLIT_CASES)
def test_anisotropic_jeffcott_modes_are_the_closed_form_pure_x_and_pure_y_shapes(case):
    # massless shaft, 20 kg disk at midspan on two equal supports of k_x, k_y: criticals sqrt(k / m) with
    # 1/k = L^3 / (48 EI) + 1 / (2 k_s); the mode along the soft direction first, the other direction
    # exactly 0 (the planes decouple), every orbit a straight line; each support carries half the disk's
    # inertia force k X_disk, so it deflects k / (2 k_s) of the disk's (X_disk = 1, the largest)
    keys, k_x, k_y = SPLIT_CASES[case]
    rotor = two_plane(jeffcott(bearings=keys))
    modes = two_plane_mode_shapes(rotor, response_model(rotor))
    disk = rotor.disk_stations["disk"]
    expected = sorted([(k_x, "x"), (k_y, "y")])
    assert len(modes) == 2
    for mode, (k_s, direction) in zip(modes, expected):
        k = jeffcott_stiffness(k_s)
        assert mode["speed_rpm"] == pytest.approx(model.rad_s_to_rpm(np.sqrt(k / 20.0)), rel=CLOSED_FORM_RTOL)
        along, across = (mode["x_re"], mode["y_re"]) if direction == "x" else (mode["y_re"], mode["x_re"])
        shape = np.zeros(rotor.stations.n_stations)
        shape[disk] = 1.0
        shape[[0, -1]] = k / (2 * k_s)
        np.testing.assert_allclose(along, shape, rtol=CLOSED_FORM_RTOL, atol=CLOSED_FORM_RTOL)
        assert np.max(np.abs(across)) <= CLOSED_FORM_RTOL and np.max(np.abs(mode["x_im"] + mode["y_im"])) <= CLOSED_FORM_RTOL
        assert mode["plane"] == direction and mode["y"] == along  # the single-plane field: the mode's own plane
        assert mode["whirl"] == "linear" and set(mode["station_whirl"]) == {"linear"}


@pytest.fixture(scope="module")
def blower(tmp_path_factory):
    """The anisotropic blower with gyroscopic moments (split, forward and backward, elliptical modes):
    its file, the command's JSON (run as a user would), and the two-plane FE's criticals."""
    path = write_rotor(tmp_path_factory.mktemp("modes"), anisotropic_blower(gyroscopic=True), "aniso.toml")
    out = subprocess.run(["blower-model", "modes", str(path), "--json"], capture_output=True, text=True, timeout=120,
                         env=ENV)
    assert out.returncode == 0, out.stderr
    rotor = model.load_rotor(path, two_plane=True)
    return path, json.loads(out.stdout), rotor, lateral_modes.synchronous_critical_speeds(rotor)


def test_anisotropic_blower_modes_equal_the_two_plane_fe_eigenvectors(blower):
    _, doc, rotor, fe = blower
    assert doc["model"] == "two-plane" and doc["normalization"].startswith("largest |X| or |Y|")
    assert [m["speed_rpm"] for m in doc["modes"]] == pytest.approx([c.speed_rpm for c in fe], rel=FE_RTOL)
    base = STATION_DOFS * np.arange(rotor.stations.n_stations)
    for mode, c in zip(doc["modes"], fe):
        x = np.array(mode["x_re"]) + 1j * np.array(mode["x_im"])
        y = np.array(mode["y_re"]) + 1j * np.array(mode["y_im"])
        assert max(np.abs(x).max(), np.abs(y).max()) == pytest.approx(1.0, abs=1e-12)
        assert np.abs(x - c.shape[base + X]).max() <= FE_RTOL and np.abs(y - c.shape[base + Y]).max() <= FE_RTOL
        assert mode["whirl"] == c.whirl
        # elliptical: x and y in quadrature (undamped, gyroscopic), each orbit's whirl the sign of Im(X conj Y)
        assert np.abs(x * np.conj(y)).max() > 1e-3 and np.abs(np.real(x * np.conj(y))).max() <= 1e-9
        station = np.where(np.imag(x * np.conj(y)) > 0, "forward", "backward")
        big = np.abs(x * y) > 1e-6
        assert list(np.array(mode["station_whirl"])[big]) == list(station[big])
    assert {m["whirl"] for m in doc["modes"]} == {"forward", "backward"}


def test_modes_text_of_an_anisotropic_rotor_and_the_single_plane_json_unchanged(blower, capsys):
    path, doc, _, _ = blower
    assert blower_model(["modes", str(path)]) == 0
    text = capsys.readouterr().out.splitlines()
    heads = [line for line in text if line.startswith("mode ")]
    assert heads == [f"mode {i} at {m['speed_rpm']:.1f} rpm, {m['whirl']} whirl" for i, m in enumerate(doc["modes"], 1)]
    assert blower_model(["modes", str(Path(model.__file__).parent / "rotors" / "jeffcott.toml"), "--json"]) == 0
    single = json.loads(capsys.readouterr().out)
    assert single["model"] == "single-plane" and set(single["modes"][0]) == {"speed_rpm", "position_m", "y", "theta"}
