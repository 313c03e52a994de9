"""Stability screening (issue 10, API 684 Level I style): the onset of instability under impeller
cross-coupling against the cross-coupled Jeffcott closed form, the sign convention, the command."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

import model
from model import lateral_modes, lateral_tmm
from model.fem_lateral import assemble_lateral
from model.stability import first_forward_mode, stability_screening, with_cross_coupling
from tests.rotor_helpers import ROTORS, rotor_dict, write_rotor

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
    assert proc.returncode == 0 and "onset of instability of the first forward mode at q0 = " in stdout, stderr
    proc, stdout, stderr = runs["bad"]
    assert proc.returncode == 2 and stdout == ""
    assert stderr.strip().count("\n") == 0 and "'impeller'" in stderr and "disk" in stderr

def test_anisotropic_jeffcott_onset_is_the_closed_form(tmp_path):
    # m s^2 + c s + k_x, m s^2 + c s + k_y coupled by +-q: (m s^2 + c s + k_x)(m s^2 + c s + k_y) + q^2 = 0.
    # On s = i w the imaginary part gives m w^2 = (k_x + k_y) / 2 and the real part
    # q0^2 = (c w)^2 + ((k_x - k_y) / 2)^2: anisotropy raises the onset (a rotor classic, e.g. Vance,
    # Zeidan and Murphy, Machinery Vibration and Rotordynamics, 2010, Sec. 5). The bearings are rigid in
    # x and soft in y so that both terms are of one size; the modes at q = 0 whirl in straight lines
    # (no gyroscopic moments), which the screening once could not name (a crash). Tolerance as above.
    data = rotor_dict("jeffcott")
    for b in data["bearing"]:
        b.update({"k_xx": 1.0e15, "k_yy": 1.35e8})
        del b["radial_stiffness"]
    rotor = model.load_rotor(write_rotor(tmp_path, data, "aniso-jeffcott.toml"), two_plane=True)
    result = stability_screening(rotor)
    e, d, length, m, c = 2.0e11, 0.05, 1.0, 20.0, 50.0
    k_shaft = 48 * e * np.pi / 64 * d**4 / length**3
    k_x, k_y = (1.0 / (1.0 / k_shaft + 1.0 / (2.0 * k_b)) for k_b in (1.0e15, 1.35e8))
    w = np.sqrt((k_x + k_y) / (2.0 * m))
    q0 = np.hypot(c * w, (k_x - k_y) / 2.0)
    assert 0.5 < (c * w) / ((k_x - k_y) / 2.0) < 2.0          # both terms matter
    np.testing.assert_allclose(result.rotor_onset_n_m, q0, rtol=5e-5)
    np.testing.assert_allclose(result.onset_n_m, q0, rtol=5e-5)
    np.testing.assert_allclose(result.rotor_onset_frequency_hz, w / (2 * np.pi), rtol=1e-5)


def test_the_reference_rotor_loses_stability_first_in_its_second_forward_mode_as_the_fe_finds():
    # The overhung impeller dominates the second forward mode (80 Hz): impeller cross-coupling
    # destabilises it at about a sixth of the first forward mode's onset. The two-plane FE (state-space
    # eigenvalues, the same stations, the cross-coupling added to its stiffness matrix) at each onset
    # the TMM found: the mode that loses stability there has log decrement ~0. Near the onsets the
    # log decrement moves 0.2-0.25 per unit relative change of q (seen), so |delta| <= 2e-6 is the
    # onset to 1e-5 (brentq's tolerance is 1e-6; TMM and FE agree to ~3e-8 in delta here).
    rotor = model.load_rotor(ROTORS / "air_blower.toml", two_plane=True)
    result = stability_screening(rotor)
    assert result.rotor_onset_n_m < result.onset_n_m / 3
    assert result.rotor_onset_whirl == "forward" and 75.0 < result.rotor_onset_frequency_hz < 85.0
    lm = assemble_lateral(rotor)
    x, y = (dofs[result.station] for dofs in lm.translation_dofs())

    def fe_modes(q):
        k = lm.stiffness.tolil()
        k[x, y] += q
        k[y, x] -= q
        return lateral_modes.damped_modes(rotor, [result.speed_rpm], n_modes=6,
                                          matrices=dataclasses.replace(lm, stiffness=k.tocsr()))

    at_rotor_onset = fe_modes(result.rotor_onset_n_m)
    j = int(np.nanargmin(at_rotor_onset.log_decrement[0]))
    assert abs(at_rotor_onset.log_decrement[0, j]) <= 2e-6 and at_rotor_onset.whirl[0, j] == "forward"
    np.testing.assert_allclose(at_rotor_onset.frequency_hz[0, j], result.rotor_onset_frequency_hz, rtol=1e-6)
    assert at_rotor_onset.log_decrement[0, 0] > 0.2          # the first forward mode is still well damped
    at_onset = fe_modes(result.onset_n_m)
    assert at_onset.whirl[0, 0] == "forward" and abs(at_onset.log_decrement[0, 0]) <= 2e-6
    # the curve: the least stable mode through zero at the rotor's onset, the first forward at its own
    q, least, first = result.cross_coupling_n_m, result.curve_least_log_decrement, result.curve_log_decrement
    assert np.all(least <= first) and least[q < result.rotor_onset_n_m].min() > 0 > least[-1]
    assert first[q < result.onset_n_m].min() > 0 > first[-1]
