"""Stability screening (issue 10, API 684 Level I style): the onset of instability under impeller
cross-coupling against the cross-coupled Jeffcott closed form, the sign convention, the command."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

import model
from model import lateral_tmm
from model.stability import first_forward_mode, stability_screening, with_cross_coupling
from tests.rotor_helpers import ROTORS

JEFFCOTT = ROTORS / "jeffcott.toml"
ENV = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}"}


def jeffcott_closed_form():
    """``(w_n [rad/s], c [N s/m])`` of model/rotors/jeffcott.toml: 1/k = L^3/(48 E I) + 1/(2 k_b),
    w_n = sqrt(k/m); c the disk's damping to ground."""
    e, d, length, k_b, m, c = 2.0e11, 0.05, 1.0, 1.0e15, 20.0, 50.0
    k = 1.0 / (length**3 / (48 * e * np.pi / 64 * d**4) + 1 / (2 * k_b))
    return np.sqrt(k / m), c


def test_jeffcott_onset_is_c_times_the_natural_frequency():
    # m s^2 + c s + k - i q = 0 on s = i w: k = m w^2 and q = c w, so q0 = c w_n exactly. The damped
    # root search resolves Re s to ~5e-8 |s| (seen against the two-plane FE); through the slope of
    # the log decrement in q (0.0205 over q0) that is ~1e-5 of q0 (seen 1.15e-5): bound 5e-5
    rotor = model.load_rotor(JEFFCOTT, two_plane=True)
    result = stability_screening(rotor)
    w_n, c = jeffcott_closed_form()
    assert result.onset_n_m is not None
    np.testing.assert_allclose(result.onset_n_m, c * w_n, rtol=5e-5)
    np.testing.assert_allclose(result.frequency_hz, w_n / (2 * np.pi), rtol=1e-5)   # damped: -zeta^2/2 = -5e-6
    # the log decrement falls through zero at the onset and nowhere else on the curve
    delta = result.curve_log_decrement
    assert np.all(np.diff(delta) < 0)
    crossing = np.interp(0.0, delta[::-1], result.cross_coupling_n_m[::-1])
    np.testing.assert_allclose(crossing, result.onset_n_m, rtol=1e-3)   # the curve is linear in q to 1e-3 here
    assert result.position_m == 0.5


def test_the_sign_convention_drives_forward_whirl():
    # k_xy = +q, k_yx = -q feeds the forward mode (its log decrement falls); the opposite sign
    # damps it; q = 0 adds nothing
    rotor = model.load_rotor(JEFFCOTT, two_plane=True)
    tp = lateral_tmm.two_plane_rotor(rotor)
    disk = rotor.disk_stations["disk"]
    _, base = first_forward_mode(tp, 3000.0)
    _, same = first_forward_mode(with_cross_coupling(tp, disk, 0.0), 3000.0)
    _, plus = first_forward_mode(with_cross_coupling(tp, disk, 5000.0), 3000.0)
    _, minus = first_forward_mode(with_cross_coupling(tp, disk, -5000.0), 3000.0)
    assert same == base
    assert plus < base < minus


def test_command_prints_the_screening_and_refuses_an_unknown_disk():
    # three independent console-script runs, started together (each screening is ~1.5 s of CPU; the
    # test measures no time): the JSON, the table, the refused disk
    argv = {"json": [str(JEFFCOTT), "--json"], "table": [str(JEFFCOTT)], "bad": [str(JEFFCOTT), "--disk", "impeller"]}
    procs = {name: subprocess.Popen(["blower-model", "stability", *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                    text=True, env=ENV) for name, args in argv.items()}
    runs = {name: (proc, *proc.communicate(timeout=120)) for name, proc in procs.items()}
    proc, stdout, stderr = runs["json"]
    assert proc.returncode == 0, stderr
    result = json.loads(stdout)
    w_n, c = jeffcott_closed_form()
    np.testing.assert_allclose(result["onset_cross_coupling_n_m"], c * w_n, rtol=5e-5)
    assert result["speed_rpm"] == 3000.0 and len(result["curve"]["log_decrement"]) == 9
    assert result["first_forward_mode"]["log_decrement"] > 0
    proc, stdout, stderr = runs["table"]
    assert proc.returncode == 0 and "onset of instability at q0 = " in stdout, stderr
    proc, stdout, stderr = runs["bad"]
    assert proc.returncode == 2 and stdout == ""
    assert stderr.strip().count("\n") == 0 and "'impeller'" in stderr and "disk" in stderr
