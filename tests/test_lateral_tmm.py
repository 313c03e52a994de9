"""The two-plane TMM (model.lateral_tmm) against the two-plane FE (an independent method on the same
stations), closed forms, and the single-plane TMM (issue 10, verification).

Tolerances: against the FE the issue's 1e-6 on frequencies and damping ratios, and on response
phasors relative to the largest response (the two agree to ~1e-10 on these rotors: seen 6e-11 on the
reference rotor's response, 4e-11 on its damped frequencies). A damping ratio of 3e-4 carries the
frequency's absolute error in its ``Re s``, so damping ratios are compared to 1e-6 of the mode's
``|s|`` (``atol`` on ``zeta``). Closed forms are exact for the lumped model: 1e-9. The isotropic
rotor against the single-plane TMM: 1e-9 (the issue's contract; seen ~1e-11).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, assume, example, given, settings
from hypothesis import strategies as st

import model
from model import lateral_modes, lateral_response
from model import lateral_tmm as tmm2
from model.fem_lateral import assemble_lateral
from model.response import station_response
from tests.rotor_helpers import rotor_dict
from tests.test_fem_crosscheck import MIN_FIELD_M, random_rotor
from tests.test_fem_lateral import (CLOSED_FORM_RTOL, cross_coupled, jeffcott, jeffcott_stiffness, overhung,
                                    overhung_criticals_rpm, two_plane)

FE_RTOL = 1e-6


def reference(gyroscopic=True):
    data = rotor_dict("air_blower")
    data["rotor"]["gyroscopic"] = gyroscopic
    return two_plane(data)


def anisotropic_rotor():
    """The reference rotor on anisotropic, cross-coupled, damped bearings, one on a massive pedestal,
    plus a cross-coupled seal at the impeller, with housing and angled sensors."""
    data = rotor_dict("air_blower")
    data["rotor"]["gyroscopic"] = True
    b0, b1 = data["bearing"][0], data["bearing"][1]
    for b, (kx, ky) in zip((b0, b1), ((2.0e8, 6.0e8), (3.0e8, 1.2e8))):
        for key in [k for k in b if k not in ("name", "position")]:
            del b[key]
        b.update({"k_xx": kx, "k_yy": ky, "k_xy": 0.1 * kx, "k_yx": -0.05 * ky, "c_xx": 3.0e3, "c_yy": 5.0e3,
                  "c_xy": 200.0, "c_yx": -100.0})
    b1.update({"support_stiffness_x": 5.0e8, "support_stiffness_y": 2.0e8, "support_damping_x": 2.0e3, "support_damping_y": 1.0e3,
               "support_mass": 40.0})
    disk = max(data["disk"], key=lambda d: d["mass"])
    data["bearing"].append({"name": "seal", "position": disk["position"], "k_xx": 1.0e6, "k_yy": 1.0e6,
                            "k_xy": 2.0e6, "k_yx": -2.0e6})
    data["sensor"][0]["angle_deg"] = 45.0
    data["sensor"].append({"name": "housing", "position": b1["position"], "quantity": "velocity",
                           "location": "housing", "angle_deg": 90.0})
    return two_plane(data)


def assert_response_equals_fe(rotor, speeds):
    tp = tmm2.two_plane_rotor(rotor)
    lm = assemble_lateral(rotor)
    fe = lateral_response.unbalance_response(rotor, speeds, matrices=lm)
    got = tmm2.unbalance_response(tp, speeds, rotor.stations.unbalance_kg_m)
    x, y = lm.translation_dofs()
    scale = np.abs(fe[np.concatenate([x, y])]).max()
    assert np.abs(got[:, 0] - fe[x]).max() <= FE_RTOL * scale
    assert np.abs(got[:, 2] - fe[y]).max() <= FE_RTOL * scale
    orbits, fe_orbits = tmm2.station_orbits(got), lateral_response.station_orbits(lm, fe)
    np.testing.assert_allclose(orbits.major_m, fe_orbits.major_m, rtol=0, atol=FE_RTOL * scale)
    np.testing.assert_allclose(orbits.minor_m, fe_orbits.minor_m, rtol=0, atol=FE_RTOL * scale)
    # the whirl of clearly elliptical orbits (a near-linear one may flip by round-off)
    clear = np.abs(orbits.minor_m) > 1e-3 * orbits.major_m
    assert (orbits.whirl[clear] == fe_orbits.whirl[clear]).all()
    readings, fe_readings = tmm2.sensor_phasors(rotor, tp, got, speeds), lateral_response.sensor_phasors(rotor, lm, fe, speeds)
    for name, value in fe_readings.items():
        assert np.abs(readings[name] - value).max() <= FE_RTOL * np.abs(value).max()
    return got


def assert_modes_equal_fe(rotor, speeds, n_modes):
    got = tmm2.damped_modes(tmm2.two_plane_rotor(rotor), speeds, n_modes)
    fe = lateral_modes.damped_modes(rotor, speeds, n_modes)
    np.testing.assert_allclose(got.frequency_hz, fe.frequency_hz, rtol=FE_RTOL)
    # zeta = -Re s / |s|: an absolute error of 1e-6 |s| in Re s is 1e-6 in zeta
    np.testing.assert_allclose(got.damping_ratio, fe.damping_ratio, rtol=FE_RTOL, atol=FE_RTOL)
    np.testing.assert_allclose(got.log_decrement, fe.log_decrement, rtol=FE_RTOL, atol=2 * math.pi * FE_RTOL)
    # whirl mode by mode, except within a repeated pair (the isotropic rotor at standstill: its order
    # is the solvers' choice), where the pair's whirls must match as a set
    for f, gw, fw, ratio in zip(fe.frequency_hz, got.whirl, fe.whirl, fe.whirl_ratio):
        repeated = np.zeros(f.size, dtype=bool)
        close = np.abs(np.diff(f)) <= FE_RTOL * f[1:]
        repeated[1:] |= close
        repeated[:-1] |= close
        clear = ~repeated & (np.abs(ratio) > 1e-3)
        assert (gw[clear] == fw[clear]).all()
        assert sorted(gw[repeated]) == sorted(fw[repeated])
    return got


# -- against the two-plane FE --------------------------------------------------------------------------------

@pytest.mark.parametrize("gyroscopic", [False, True])
def test_reference_rotor_response_and_orbits_equal_the_fe(gyroscopic):
    assert_response_equals_fe(reference(gyroscopic), np.linspace(100.0, 8000.0, 41))


def test_anisotropic_cross_coupled_rotor_on_a_pedestal_response_equals_the_fe():
    rotor = anisotropic_rotor()
    got = assert_response_equals_fe(rotor, np.linspace(100.0, 8000.0, 41))
    assert {"forward", "backward"} <= set(tmm2.station_orbits(got).whirl.ravel())  # anisotropy: both whirls occur


def test_reference_rotor_damped_modes_equal_the_fe():
    got = assert_modes_equal_fe(reference(), [0.0, 3000.0, 6000.0, 9000.0], 8)
    assert got.whirl[2, :2].tolist() == ["backward", "forward"]


def test_anisotropic_cross_coupled_rotor_damped_modes_equal_the_fe():
    assert_modes_equal_fe(anisotropic_rotor(), [1000.0, 6000.0], 6)


def test_reference_rotor_synchronous_criticals_equal_the_fe():
    rotor = reference()
    got = tmm2.synchronous_critical_speeds(tmm2.two_plane_rotor(rotor), (100.0, 8000.0))
    fe = lateral_modes.synchronous_critical_speeds(rotor, (100.0, 8000.0))
    np.testing.assert_allclose([c.speed_rpm for c in got], [c.speed_rpm for c in fe], rtol=FE_RTOL)
    assert [c.whirl for c in got] == [c.whirl for c in fe] == ["backward", "forward", "backward", "forward", "backward"]


@st.composite
def random_two_plane(draw):
    """random_rotor (test_fem_crosscheck) with anisotropic, damped (and optionally cross-coupled)
    bearings, polar inertia on the disks and gyroscopics on or off."""
    data = draw(random_rotor())
    data["rotor"]["gyroscopic"] = draw(st.booleans())
    cross = draw(st.booleans())
    for b in data["bearing"]:
        k = b.pop("radial_stiffness")
        # the directions at least 1.5x apart: split modes further apart than the seed scan's step
        ratio = draw(st.floats(1.5, 4.0))
        b.update({"k_xx": k, "k_yy": k * ratio, "c_xx": draw(st.floats(0.0, 1e4)), "c_yy": draw(st.floats(0.0, 1e4))})
        if cross:
            b.update({"k_xy": 0.05 * k, "k_yx": -0.05 * k})
    for d in data["disk"]:
        d["polar_inertia"] = draw(st.floats(0.0, 2.0)) * d["diametral_inertia"]
    return data


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(random_two_plane())
def test_random_anisotropic_rotors_response_and_damped_modes_equal_the_fe(data):
    rotor = two_plane(data)
    assume(rotor.stations.field_length_m.min() >= MIN_FIELD_M)  # the premise of the generator
    assert_response_equals_fe(rotor, np.linspace(500.0, 20000.0, 9))
    assert_modes_equal_fe(rotor, [0.0, 10000.0], 4)


#: Found by the explore profile (session 6): undamped seeds at 89.76 and 92.12 Hz, damped modes at
#: 88.20 Hz (zeta 0.076) and 92.70 Hz (zeta 0.027); polished from the lowest four seeds only, the
#: 89.76 Hz seed went to 92.70 Hz and 88.20 Hz was missed (the damped modes' list skipped a mode).
SKIPPED_MODE_ROTOR = {
    "rotor": {"name": "random", "working_speed_rpm": 1000.0, "speed_range_rpm": [0.0, 30000.0], "gyroscopic": True},
    "segment": [{"length": 0.5, "outer_diameter": 0.11074454676211282, "elements": 3},
                {"length": 0.44414507807701376, "outer_diameter": 0.052656903918935724, "elements": 1},
                {"length": 0.5561094098886601, "outer_diameter": 0.08443803342364103, "elements": 2}],
    "disk": [{"name": "D0", "position": 0.0, "mass": 1.0, "diametral_inertia": 0.0, "polar_inertia": 0.0},
             {"name": "D1", "position": 0.195, "mass": 104.26766806195292, "diametral_inertia": 4.602053842472432,
              "polar_inertia": 0.0}],
    "bearing": [{"name": "B0", "position": 0.64, "bending_stiffness": 0.0, "k_xx": 1.0e7, "k_yy": 20973097.19403695,
                 "c_xx": 1430.8726136866958, "c_yy": 7696.205016494299},
                {"name": "B1", "position": 1.11, "bending_stiffness": 0.0, "k_xx": 1.0e7, "k_yy": 23894315.44375452,
                 "c_xx": 7911.61483259801, "c_yy": 3.4359399228445855}],
}


def test_damped_modes_do_not_skip_a_mode_whose_seed_polished_into_its_neighbour():
    rotor = two_plane(SKIPPED_MODE_ROTOR)
    got = assert_modes_equal_fe(rotor, [0.0, 10000.0], 4)
    assert got.frequency_hz[1, 3] == pytest.approx(88.1663, abs=1e-4)  # the mode that was skipped (FE)


#: A cross-coupled random rotor (a hypothesis draw, shrunk) whose four cross-coupling-free seeds
#: polished into the 1st, 2nd, 3rd and 5th damped roots (263.49 Hz reported as the 4th mode, the FE's
#: 4th is 261.79 Hz): the same defect by another path, repaired by the same count.
SEED_ON_FIFTH_ROOT_ROTOR = {'rotor': {'name': 'random',
           'working_speed_rpm': 1000.0,
           'speed_range_rpm': [0.0, 30000.0],
           'gyroscopic': False},
 'segment': [{'length': 0.3194339249047242, 'outer_diameter': 0.14582905127498955, 'elements': 1},
             {'length': 0.5386009559688267, 'outer_diameter': 0.1091202286959016, 'elements': 1},
             {'length': 0.5615023491074413, 'outer_diameter': 0.09986709419318783, 'elements': 1},
             {'length': 0.33561304334221753, 'outer_diameter': 0.1, 'elements': 1}],
 'disk': [{'name': 'D0',
           'position': 0.0,
           'mass': 94.50329976785329,
           'diametral_inertia': 3.6308428259155083,
           'polar_inertia': 0.0}],
 'bearing': [{'name': 'B0',
              'position': 0.0,
              'bending_stiffness': 0.0,
              'k_xx': 311054393.52776545,
              'k_yy': 466581590.29164815,
              'c_xx': 0.0,
              'c_yy': 0.0,
              'k_xy': 15552719.676388273,
              'k_yx': -15552719.676388273},
             {'name': 'B1',
              'position': 0.965,
              'bending_stiffness': 0.0,
              'k_xx': 10000000.0,
              'k_yy': 15000000.0,
              'c_xx': 3390.0,
              'c_yy': 0.0,
              'k_xy': 500000.0,
              'k_yx': -500000.0},
             {'name': 'B2',
              'position': 1.455,
              'bending_stiffness': 0.0,
              'k_xx': 2216174692.7139206,
              'k_yy': 4432349385.427841,
              'c_xx': 0.0,
              'c_yy': 0.0,
              'k_xy': 110808734.63569604,
              'k_yx': -110808734.63569604}]}


def test_damped_modes_of_a_cross_coupled_rotor_whose_seed_polished_into_the_fifth_root():
    got = assert_modes_equal_fe(two_plane(SEED_ON_FIFTH_ROOT_ROTOR), [0.0, 10000.0], 4)
    assert got.frequency_hz[:, 3] == pytest.approx(261.785, abs=1e-3)  # the FE's 4th mode, not the 5th

def test_argument_principle_counts_the_fe_eigenvalues_in_the_region():
    # the count the damped-mode search checks itself with, against the FE's eigenvalues (an
    # independent method): radii midway between neighbouring |s|, at standstill and 10 000 rpm
    rotor = two_plane(SKIPPED_MODE_ROTOR)
    tp = tmm2.two_plane_rotor(rotor)
    (problem,) = tmm2.problems(tp, real=False)
    fe = lateral_modes.damped_modes(rotor, [0.0, 10000.0], 8)
    s_abs = 2 * np.pi * fe.frequency_hz / np.sqrt(1 - fe.damping_ratio**2)   # |s| = w_d / sqrt(1 - zeta^2)
    radius = 0.5 * (s_abs[:, :-1] + s_abs[:, 1:])                            # (2, 7): 1 to 7 roots inside
    spin = np.repeat(np.array([0.0, 10000.0]) * np.pi / 30, 7)
    counted = tmm2.zeros_in_region(tp, problem, radius.ravel(), spin)
    assert counted.tolist() == [1, 2, 3, 4, 5, 6, 7] * 2


def test_argument_principle_with_the_roots_found_divided_out_still_counts_each_one_left_out():
    # the damped-mode search divides the roots it found out of the determinant and counts the rest
    # on a coarser contour: a root missing from that list (a skipped mode) must still be counted.
    # The list: the FE's eight roots (an independent method, ~1e-10 from the TMM's), whole and with
    # each one dropped in turn; radii midway between neighbouring |s| as above
    rotor = two_plane(SKIPPED_MODE_ROTOR)
    tp = tmm2.two_plane_rotor(rotor)
    (problem,) = tmm2.problems(tp, real=False)
    fe = lateral_modes.damped_modes(rotor, [0.0, 10000.0], 8)
    s_abs = 2 * np.pi * fe.frequency_hz / np.sqrt(1 - fe.damping_ratio**2)
    roots = s_abs * (-fe.damping_ratio + 1j * np.sqrt(1 - fe.damping_ratio**2))   # (2, 8), Im s > 0
    radius = 0.5 * (s_abs[:, :-1] + s_abs[:, 1:])
    spin = np.repeat(np.array([0.0, 10000.0]) * np.pi / 30, 7)
    known = np.repeat(roots, 7, axis=0)                                             # (14, 8): each contour's speed
    expected = [1, 2, 3, 4, 5, 6, 7] * 2
    assert tmm2.zeros_in_region(tp, problem, radius.ravel(), spin, known).tolist() == expected
    for j in range(8):
        dropped = known.copy()
        dropped[:, j] = np.nan
        assert tmm2.zeros_in_region(tp, problem, radius.ravel(), spin, dropped).tolist() == expected, j
        # and the search's own test: fewer listed inside than counted wherever the dropped root was inside
        inside = tmm2.in_region(dropped, radius.reshape(-1, 1)).sum(axis=1)
        assert ((inside < expected) == (np.abs(roots[:, j]).repeat(7) < radius.ravel())).all()


def test_five_stiff_supports_criticals_and_response_equal_the_fe():
    # issue 10's hard case, 5 bearings of 1e12 N/m on a 4 m shaft (81 stations)
    data = {
        "rotor": {"name": "five", "working_speed_rpm": 3000.0, "speed_range_rpm": [0.0, 30000.0]},
        "segment": [{"length": 0.5, "outer_diameter": 0.1, "elements": 10} for _ in range(8)],
        "disk": [{"name": "d", "position": 1.5, "mass": 10.0, "damping": 50.0}],
        "bearing": [{"name": f"B{i}", "position": float(i), "k_xx": 1e12, "k_yy": 5e11} for i in range(5)],
        "unbalance": [{"disk": "d", "magnitude": 1e-4}],
    }
    rotor = two_plane(data)
    got = tmm2.synchronous_critical_speeds(tmm2.two_plane_rotor(rotor), (100.0, 30000.0))
    fe = lateral_modes.synchronous_critical_speeds(rotor, (100.0, 30000.0))
    assert len(got) == len(fe) >= 2
    np.testing.assert_allclose([c.speed_rpm for c in got], [c.speed_rpm for c in fe], rtol=FE_RTOL)
    assert_response_equals_fe(rotor, np.linspace(1000.0, 30000.0, 13))


# -- closed forms ----------------------------------------------------------------------------------------------

def test_rigid_disk_on_anisotropic_bearings_criticals_orbits_and_response_are_the_closed_forms():
    rotor = two_plane(jeffcott(bearings={"k_xx": 2.0e6, "k_yy": 8.0e6}))
    tp = tmm2.two_plane_rotor(rotor)
    disk = rotor.disk_stations["disk"]
    k = np.array([jeffcott_stiffness(2.0e6), jeffcott_stiffness(8.0e6)])  # x, then y
    w_n = np.sqrt(k / 20.0)
    # two split criticals sqrt(k_x / m), sqrt(k_y / m), straight-line modes along x and along y
    crit = tmm2.synchronous_critical_speeds(tp, rotor.speed_range_rpm)
    np.testing.assert_allclose([c.speed_rpm for c in crit], model.rad_s_to_rpm(w_n), rtol=CLOSED_FORM_RTOL)
    assert [c.whirl for c in crit] == ["linear", "linear"]
    orbits = [lateral_response.orbit_ellipses(c.shape[disk, 0], c.shape[disk, 2]) for c in crit]
    np.testing.assert_allclose([o.tilt_deg for o in orbits], [0.0, 90.0], atol=1e-7)
    assert all(o.minor_m <= 1e-9 * o.major_m for o in orbits)
    # one undamped DOF per direction: (k_x - m W^2) X = U W^2, (k_y - m W^2) Y = -i U W^2
    omega = np.array([0.5 * w_n[0], w_n.mean(), 2.0 * w_n[1]])
    q = tmm2.unbalance_response(tp, model.rad_s_to_rpm(omega), rotor.stations.unbalance_kg_m)
    force = 1.0e-4 * np.exp(1j * np.deg2rad(30.0)) * omega**2 * np.array([[1.0], [-1j]])
    np.testing.assert_allclose(q[disk][[0, 2]], force / (k[:, None] - 20.0 * omega**2), rtol=CLOSED_FORM_RTOL)
    assert tmm2.station_orbits(q).whirl[disk].tolist() == ["forward", "backward", "forward"]  # backward between


def test_overhung_disk_forward_and_backward_gyroscopic_criticals():
    rotor = two_plane(overhung())
    crit = tmm2.synchronous_critical_speeds(tmm2.two_plane_rotor(rotor), rotor.speed_range_rpm)
    forward = [c.speed_rpm for c in crit if c.whirl == "forward"]
    backward = [c.speed_rpm for c in crit if c.whirl == "backward"]
    np.testing.assert_allclose(forward, overhung_criticals_rpm(0.05 - 0.1), rtol=CLOSED_FORM_RTOL)
    np.testing.assert_allclose(backward, overhung_criticals_rpm(0.05 + 0.1), rtol=CLOSED_FORM_RTOL)
    assert all(abs(c.whirl_ratio) == pytest.approx(1.0, abs=1e-9) for c in crit)


def test_damped_jeffcott_damping_ratio_and_log_decrement():
    k, zeta = jeffcott_stiffness(1.0e9), 0.05
    c = 2 * zeta * math.sqrt(k * 20.0)
    tp = tmm2.two_plane_rotor(two_plane(jeffcott(disk_damping=c)))
    modes = tmm2.damped_modes(tp, [0.0, 3000.0], n_modes=2)
    s = np.roots([20.0, c, k])[0]  # m s^2 + c s + k = 0, in each direction: zeta = c / (2 sqrt(k m))
    s = complex(s.real, abs(s.imag))
    got = np.stack([modes.frequency_hz, modes.damping_ratio, modes.log_decrement])
    expected = np.array([s.imag / (2 * math.pi), zeta, 2 * math.pi * zeta / math.sqrt(1 - zeta**2)])
    np.testing.assert_allclose(got, np.broadcast_to(expected[:, None, None], got.shape), rtol=CLOSED_FORM_RTOL)
    # the repeated pair comes out as one circle of each whirl (the circular split)
    assert [sorted(row) for row in modes.whirl] == [["backward", "forward"]] * 2
    np.testing.assert_allclose(np.sort(modes.whirl_ratio, axis=1), [[-1.0, 1.0]] * 2, atol=1e-9)


def test_cross_coupled_jeffcott_eigenvalues_and_stability_threshold():
    c, k_s = 400.0, 1.0e6
    k = jeffcott_stiffness(1.0e9) + k_s
    onset = c * math.sqrt(k / 20.0)  # z = x + i y: m z'' + c z' + (k - i q) z = 0 is neutral at q = c w_n
    for q, sign in ((0.3 * onset, 1), (onset, 0), (1.5 * onset, -1)):
        modes = tmm2.damped_modes(tmm2.two_plane_rotor(cross_coupled(q, c, k_s)), [1000.0], n_modes=2)
        whirl = list(modes.whirl[0])
        # the roots of m s^2 + c s + (k - i q): Im s > 0 is the forward mode, the conjugate of the other the backward
        roots = np.roots([20.0, c, k - 1j * q])
        expected = {"forward": roots[roots.imag > 0][0], "backward": np.conj(roots[roots.imag < 0][0])}
        got = {name: (modes.frequency_hz[0, j], modes.log_decrement[0, j]) for j, name in enumerate(whirl)}
        assert sorted(got) == ["backward", "forward"]
        for name, s in expected.items():
            np.testing.assert_allclose(got[name][0], s.imag / (2 * math.pi), rtol=CLOSED_FORM_RTOL)
            np.testing.assert_allclose(got[name][1], -2 * math.pi * s.real / s.imag, rtol=1e-9, atol=1e-12)
        delta = got["forward"][1]
        assert (np.sign(delta) == sign) if sign else abs(delta) < 1e-9  # stable, the threshold, unstable


def test_cross_coupled_rotor_has_no_undamped_synchronous_problem():
    with pytest.raises(ValueError, match="cross-coupled support stiffness"):
        tmm2.synchronous_critical_speeds(tmm2.two_plane_rotor(cross_coupled(1e5)), (0.0, 10000.0))


# -- the isotropic rotor is the single-plane model ----------------------------------------------------------

@pytest.mark.parametrize("gyroscopic", [False, True])
def test_isotropic_reference_rotor_equals_the_single_plane_tmm(gyroscopic):
    rotor = reference(gyroscopic)
    tp = tmm2.two_plane_rotor(rotor)
    assert tp.symmetric
    crit = tmm2.synchronous_critical_speeds(tp, (100.0, 20000.0))
    forward = [c.speed_rpm for c in crit if c.whirl == "forward"]
    np.testing.assert_allclose(forward, model.critical_speeds_rpm(rotor, (100.0, 20000.0)), rtol=1e-9)
    if not gyroscopic:  # each critical a forward and backward pair at one speed
        backward = [c.speed_rpm for c in crit if c.whirl == "backward"]
        np.testing.assert_allclose(backward, forward, rtol=1e-9)
    speeds = np.linspace(100.0, 8000.0, 81)
    q = tmm2.unbalance_response(tp, speeds, rotor.stations.unbalance_kg_m)
    single = station_response(rotor, speeds)
    scale = np.abs(single).max()
    assert np.abs(q[:, 0] - single).max() <= 1e-9 * scale
    assert np.abs(q[:, 2] + 1j * single).max() <= 1e-9 * scale  # X_y = -i X_x: circular forward


def test_cross_coupled_stiff_bearings_keep_near_equal_x_and_y_modes():
    # found by the random test: a bending mode on stiff anisotropic bearings has its x and y
    # frequencies 0.2 Hz apart (76.53 and 76.73 Hz), closer than the seed scan's step; the seeds
    # of the p = 4 factor come from the planes apart, so neither mode is lost
    bearing = {"bending_stiffness": 0.0, "k_xx": 1e9, "k_yy": 2e9, "k_xy": 5e7, "k_yx": -5e7}
    data = {"rotor": {"name": "random", "working_speed_rpm": 1000.0, "speed_range_rpm": [0.0, 30000.0]},
            "segment": [{"length": 0.5, "outer_diameter": 0.048828125, "elements": 1},
                        {"length": 0.34375, "outer_diameter": 0.125, "elements": 1}],
            "bearing": [{"name": "B0", "position": 0.0, **bearing}, {"name": "B1", "position": 0.525, **bearing}]}
    got = assert_modes_equal_fe(two_plane(data), [0.0, 10000.0], 4)
    assert np.all(got.frequency_hz[:, 1] - got.frequency_hz[:, 0] < tmm2.SEED_STEP_HZ)  # the premise: closer than a step


# -- the count with negative effective rotary inertia (J_p > J_d) ------------------------------------------

@st.composite
def thin_disk_rotor(draw):
    """random_rotor (test_fem_crosscheck), isotropic bearings, gyroscopics on, every disk thin:
    ``J_p = r J_d`` with ``r`` in [1.2, 2.5], so that forward whirl sees ``J_d - J_p < 0``."""
    data = draw(random_rotor())
    data["rotor"]["gyroscopic"] = True
    data["disk"].append({"name": "thin", "position": data["bearing"][-1]["position"], "mass": draw(st.floats(5.0, 100.0)),
                         "diametral_inertia": draw(st.floats(0.5, 10.0))})
    for d in data["disk"]:
        d["polar_inertia"] = draw(st.floats(1.2, 2.5)) * d["diametral_inertia"]
    return data


#: Drawn by the test below (session 7): the forward root at 4 271 rpm sits where ``D`` is so curved (a
#: pole of ``S_n`` close by) that the linear interpolation in the polish's 5e-8 band bracket was 3.8e-9
#: off ``D``'s sign change; the curvature check of ``model.critical_speeds._polish_about`` subdivides it.
CURVED_D_ROTOR = {
    "rotor": {"name": "random", "working_speed_rpm": 1000.0, "speed_range_rpm": [0.0, 30000.0], "gyroscopic": True},
    "segment": [{"length": 0.23873821285269797, "outer_diameter": 0.04698297125141664, "elements": 1},
                {"length": 0.3563539402273562, "outer_diameter": 0.08655870573592964, "elements": 1},
                {"length": 0.16903988185114538, "outer_diameter": 0.15481113261436183, "elements": 1},
                {"length": 0.4601630159715485, "outer_diameter": 0.05442199475000996, "elements": 1},
                {"length": 0.5, "outer_diameter": 0.05, "elements": 5}],
    "disk": [{"name": "D0", "position": 0.485, "mass": 121.6938924544396, "diametral_inertia": 17.826539788657094,
              "polar_inertia": 35.89704534042395},
             {"name": "thin", "position": 1.465, "mass": 94.35583366154333, "diametral_inertia": 8.42143733180322,
              "polar_inertia": 14.230560182635555}],
    "bearing": [{"name": "B0", "position": 0.775, "radial_stiffness": 117020189.48138604, "bending_stiffness": 1000000.0},
                {"name": "B1", "position": 1.195, "radial_stiffness": 517389708.3473047, "bending_stiffness": 0.0},
                {"name": "B2", "position": 1.465, "radial_stiffness": 26829149.27070344, "bending_stiffness": 63800.0}],
}


@settings(max_examples=5, deadline=None, suppress_health_check=[HealthCheck.too_slow], phases=[Phase.explicit, Phase.generate])
@example(CURVED_D_ROTOR)
@given(thin_disk_rotor())
def test_count_is_exact_with_negative_effective_inertia(data):
    """The forward circle's Sylvester count counts the FE's forward synchronous criticals below each
    speed although ``J_d - J_p < 0`` (``model.critical_speeds.count_is_exact``'s proof), so the
    counted coarse scan serves it: its roots equal the FE's (1e-6) and a brentq polish of every sign
    change of the Riccati ``D`` on a 5 rpm grid (today's plain scan; 1e-12: both polish the same
    ``D`` to ~1e-15)."""
    rotor = two_plane(data)
    assume(rotor.stations.field_length_m.min() >= MIN_FIELD_M)  # the premise of the generator
    tp = tmm2.two_plane_rotor(rotor)
    assert tmm2.counted_factors(tp) and np.any(tp.j_d_kg_m2 - tp.j_p_kg_m2 < 0)
    top = 30000.0
    fe = lateral_modes.synchronous_critical_speeds(rotor, (1.0, top))
    got = tmm2.synchronous_critical_speeds(tp, (1.0, top))
    np.testing.assert_allclose([c.speed_rpm for c in got], [c.speed_rpm for c in fe], rtol=FE_RTOL)
    assert [c.whirl for c in got] == [c.whirl for c in fe]
    forward_fe = np.array([c.speed_rpm for c in fe if c.whirl == "forward"])
    # the count at speeds between and beyond the FE's forward roots (none within 1e-4 of a root)
    speeds = np.sort(np.concatenate([np.linspace(1.0, top, 9), 0.5 * (forward_fe[1:] + forward_fe[:-1]),
                                     forward_fe * (1 - 1e-4), forward_fe * (1 + 1e-4)]))
    speeds = speeds[np.all(np.abs(speeds[:, None] - forward_fe[None, :]) > 1e-5 * forward_fe[None, :], axis=1)]
    w = model.rpm_to_rad_s(speeds)
    forward = next(p for p in tmm2.problems(tp, real=True) if p.whirl == "forward")
    _, count = tmm2.counted_function(tp, forward, w, w)
    below = np.count_nonzero(forward_fe[None, :] < speeds[:, None], axis=1)
    np.testing.assert_array_equal(count - count[0], below - below[0])
    # the reference polish: every sign change of D on the 5 rpm grid, brentq
    from scipy.optimize import brentq

    def d(x):
        return tmm2.real_determinant(tp, forward, np.atleast_1d(x), np.atleast_1d(x))

    grid = model.rpm_to_rad_s(np.linspace(1.0, top, int(top / 5.0) + 1))
    values = d(grid)
    k = np.flatnonzero(np.sign(values[:-1]) * np.sign(values[1:]) < 0)
    reference = [brentq(lambda x: float(d(x)[0]), grid[i], grid[i + 1], xtol=1e-12, rtol=1e-14) for i in k]
    np.testing.assert_allclose(model.rpm_to_rad_s(np.array([c.speed_rpm for c in got if c.whirl == "forward"])),
                               reference, rtol=1e-12)
