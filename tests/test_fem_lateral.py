"""The two-plane FE reference (model.fem_lateral, model.lateral_modes, model.lateral_response) against
closed forms, the single-plane TMM and the single-plane FE (issue 10, verification).

Tolerances: the closed forms below are exact for the lumped model (massless shafts, point disks), so
the FE must match them to round-off; 1e-9 relative leaves three decades above what the solvers show
(~1e-12 here) and is still far below any modelling difference. Against the single-plane TMM and FE
the issue's 1e-6 is the contract (the two agree to ~1e-11 on these rotors).
"""

from __future__ import annotations

import copy
import dataclasses
import math
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import model
import model.lateral_modes as lateral_modes
from model.fem import natural_frequencies_rad_s
from model.fem_lateral import STATION_DOFS, X, Y, assemble_lateral
from model.lateral_modes import damped_modes, synchronous_critical_speeds
from model.lateral_response import orbit_ellipses, sensor_phasors, station_orbits, unbalance_response
from model.phase import quantity_factor
from model.response import sensor_response, station_response
from model.rotor import build_rotor
from model.rotor_file import parse_rotor_file
from tests.rotor_helpers import rotor_dict
from tests.test_fem_crosscheck import MIN_FIELD_M, random_rotor

E_PA = 2.0e11
CLOSED_FORM_RTOL = 1e-9


def two_plane(data: dict):
    return build_rotor(parse_rotor_file(copy.deepcopy(data)), two_plane=True)


def jeffcott(length_m=0.6, diameter_m=0.04, mass_kg=20.0, disk_damping=0.0, bearings=None, extra_bearings=(), gyroscopic=False):
    """A massless shaft on two end bearings with a point disk (no inertia) at midspan."""
    end = bearings or {"radial_stiffness": 1.0e9}
    return {
        "rotor": {"name": "j", "working_speed_rpm": 1000.0, "speed_range_rpm": [0.0, 60000.0], "gyroscopic": gyroscopic},
        "material": [{"name": "ml", "youngs_modulus": E_PA, "massless": True}],
        "segment": [{"length": length_m, "outer_diameter": diameter_m, "material": "ml", "elements": 2}],
        "disk": [{"name": "disk", "position": length_m / 2, "mass": mass_kg, "damping": disk_damping}],
        "bearing": [{"name": "A", "position": 0.0, **end}, {"name": "B", "position": length_m, **end}, *extra_bearings],
        "sensor": [{"name": "x", "position": length_m / 2, "quantity": "displacement"},
                   {"name": "y", "position": length_m / 2, "quantity": "acceleration", "angle_deg": 90.0}],
        "unbalance": [{"disk": "disk", "magnitude": 1.0e-4, "phase_deg": 30.0}],
    }


def jeffcott_stiffness(support_n_m, length_m=0.6, diameter_m=0.04):
    """Disk stiffness [N/m] of the Jeffcott rotor: 1/k = L^3/(48 EI) + 1/(2 k_support) (midspan
    deflection of a simply supported beam, plus the mean of two equal supports' deflections)."""
    ei = E_PA * math.pi * diameter_m**4 / 64
    return 1.0 / (length_m**3 / (48 * ei) + 1.0 / (2 * support_n_m))


# -- rigid disk on anisotropic supports: two split criticals, straight-line modes ------------------------

SPLIT_CASES = {
    # the bearing itself anisotropic
    "bearing": ({"k_xx": 2.0e6, "k_yy": 8.0e6}, 2.0e6, 8.0e6),
    # isotropic bearing on a pedestal, massless, softer in y: series springs k_b k_s / (k_b + k_s)
    "pedestal": ({"radial_stiffness": 1.0e7, "support_stiffness_x": 4.0e7, "support_stiffness_y": 5.0e6},
                 1e7 * 4e7 / 5e7, 1e7 * 5e6 / 1.5e7),
}


@pytest.mark.parametrize("case", SPLIT_CASES)
def test_rigid_disk_on_anisotropic_supports_has_split_criticals_with_straight_orbits(case):
    keys, k_x, k_y = SPLIT_CASES[case]
    rotor = two_plane(jeffcott(bearings=keys))
    crit = synchronous_critical_speeds(rotor)
    # the soft direction first: its critical, and a mode along x (tilt 0) or y (tilt 90 deg)
    (k_1, tilt_1), (k_2, tilt_2) = sorted([(k_x, 0.0), (k_y, 90.0)])
    expected = model.rad_s_to_rpm(np.sqrt(np.array([jeffcott_stiffness(k_1), jeffcott_stiffness(k_2)]) / 20.0))
    np.testing.assert_allclose([c.speed_rpm for c in crit], expected, rtol=CLOSED_FORM_RTOL)
    disk = rotor.disk_stations["disk"] * STATION_DOFS
    for c, tilt in zip(crit, (tilt_1, tilt_2)):
        orbit = orbit_ellipses(c.shape[disk + X], c.shape[disk + Y])
        assert c.whirl == "linear" and orbit.whirl == "linear"
        assert orbit.minor_m <= 1e-9 * orbit.major_m
        assert orbit.tilt_deg == pytest.approx(tilt, abs=1e-7)


def test_anisotropic_unbalance_response_is_the_closed_form_and_whirls_backward_between_the_criticals():
    rotor = two_plane(jeffcott(bearings={"k_xx": 2.0e6, "k_yy": 8.0e6}))
    k_x, k_y = jeffcott_stiffness(2.0e6), jeffcott_stiffness(8.0e6)
    w_x, w_y = math.sqrt(k_x / 20.0), math.sqrt(k_y / 20.0)
    omega = np.array([0.5 * w_x, 0.5 * (w_x + w_y), 2.0 * w_y])
    lm = assemble_lateral(rotor)
    q = unbalance_response(rotor, model.rad_s_to_rpm(omega), matrices=lm)
    disk = rotor.disk_stations["disk"] * STATION_DOFS
    u = 1.0e-4 * np.exp(1j * np.deg2rad(30.0))
    # undamped single-DOF per direction: X = U W^2 / (k_x - m W^2), Y = -i U W^2 / (k_y - m W^2)
    np.testing.assert_allclose(q[disk + X], u * omega**2 / (k_x - 20.0 * omega**2), rtol=CLOSED_FORM_RTOL)
    np.testing.assert_allclose(q[disk + Y], -1j * u * omega**2 / (k_y - 20.0 * omega**2), rtol=CLOSED_FORM_RTOL)
    assert station_orbits(lm, q).whirl[rotor.disk_stations["disk"]].tolist() == ["forward", "backward", "forward"]
    # each sensor in its own direction and quantity: x displacement, y (90 deg) acceleration
    readings = sensor_phasors(rotor, lm, q, model.rad_s_to_rpm(omega))
    np.testing.assert_array_equal(readings["x"], q[disk + X])
    np.testing.assert_allclose(readings["y"], -(omega**2) * q[disk + Y], rtol=1e-12)


# -- overhung disk: forward and backward gyroscopic criticals ---------------------------------------------

def overhung(length_m=0.3, diameter_m=0.05, mass_kg=10.0, j_d=0.05, j_p=0.1, k_t=1.0e9, k_r=1.0e6):
    """A massless cantilever held at x = 0 by two coincident bearings (k_t and k_r each), disk at its tip."""
    bearing = {"position": 0.0, "radial_stiffness": k_t, "bending_stiffness": k_r}
    return {
        "rotor": {"name": "o", "working_speed_rpm": 1000.0, "speed_range_rpm": [0.0, 250000.0], "gyroscopic": True},
        "material": [{"name": "ml", "youngs_modulus": E_PA, "massless": True}],
        "segment": [{"length": length_m, "outer_diameter": diameter_m, "material": "ml", "elements": 1}],
        "disk": [{"name": "tip", "position": length_m, "mass": mass_kg, "diametral_inertia": j_d, "polar_inertia": j_p}],
        "bearing": [{"name": "A", **bearing}, {"name": "B", **bearing}],
    }


def overhung_criticals_rpm(j_eff, length_m=0.3, diameter_m=0.05, mass_kg=10.0, k_t=2.0e9, k_r=2.0e6):
    """Synchronous criticals [rpm] of the 2-DOF overhung disk (Lalanne and Ferraris 1998, Sec. 3.5;
    Genta 2005, Sec. 4.8): tip flexibility of a cantilever on a support (k_t, k_r),
    ``x = F (L^3/3EI + 1/k_t + L^2/k_r) + M (L^2/2EI + L/k_r)``, ``theta = F (L^2/2EI + L/k_r) + M
    (L/EI + 1/k_r)``; with ``K = F^-1``, ``det(K - W^2 diag(m, J)) = 0`` where ``J = J_d - J_p``
    (forward, ``w = Omega``) or ``J_d + J_p`` (backward): a quadratic in ``W^2``."""
    ei = E_PA * math.pi * diameter_m**4 / 64
    L = length_m
    flex = np.array([[L**3 / (3 * ei) + 1 / k_t + L**2 / k_r, L**2 / (2 * ei) + L / k_r],
                     [L**2 / (2 * ei) + L / k_r, L / ei + 1 / k_r]])
    K = np.linalg.inv(flex)
    roots = np.roots([mass_kg * j_eff, -(K[0, 0] * j_eff + K[1, 1] * mass_kg), np.linalg.det(K)])
    return np.sort(model.rad_s_to_rpm(np.sqrt(roots[roots > 0])))


def test_overhung_disk_forward_and_backward_gyroscopic_criticals():
    rotor = two_plane(overhung())
    crit = synchronous_critical_speeds(rotor)
    forward = [c.speed_rpm for c in crit if c.whirl == "forward"]
    backward = [c.speed_rpm for c in crit if c.whirl == "backward"]
    # J_p > J_d: the forward tilt mode's effective inertia is negative, so one forward critical only
    np.testing.assert_allclose(forward, overhung_criticals_rpm(0.05 - 0.1), rtol=CLOSED_FORM_RTOL)
    np.testing.assert_allclose(backward, overhung_criticals_rpm(0.05 + 0.1), rtol=CLOSED_FORM_RTOL)
    assert len(forward) == 1 and len(backward) == 2
    assert all(abs(c.whirl_ratio) == pytest.approx(1.0, abs=1e-9) for c in crit)  # isotropic: circular
    # the single-plane gyroscopic model (J_d - J_p) finds the same forward critical
    np.testing.assert_allclose(model.critical_speeds_rpm(rotor, rotor.speed_range_rpm), forward, rtol=1e-9)


# -- damped Jeffcott rotor: damping ratio c / (2 sqrt(k m)) ------------------------------------------------

def test_damped_jeffcott_damping_ratio_frequency_and_log_decrement():
    k = jeffcott_stiffness(1.0e9)
    zeta = 0.05
    c = 2 * zeta * math.sqrt(k * 20.0)
    rotor = two_plane(jeffcott(disk_damping=c))
    modes = damped_modes(rotor, [0.0, 3000.0], n_modes=2)
    w_n = math.sqrt(k / 20.0)
    # m s^2 + c s + k = 0: s = -zeta w_n +- i w_n sqrt(1 - zeta^2), twice (x and y)
    np.testing.assert_allclose(modes.damping_ratio, zeta, rtol=CLOSED_FORM_RTOL)
    np.testing.assert_allclose(modes.frequency_hz, w_n * math.sqrt(1 - zeta**2) / (2 * math.pi), rtol=CLOSED_FORM_RTOL)
    np.testing.assert_allclose(modes.log_decrement, 2 * math.pi * zeta / math.sqrt(1 - zeta**2), rtol=CLOSED_FORM_RTOL)
    # the repeated pair resolved into its circular forward and backward orbits
    assert sorted(modes.whirl[0]) == ["backward", "forward"]
    np.testing.assert_allclose(np.sort(modes.whirl_ratio[0]), [-1.0, 1.0], atol=1e-9)


# -- cross-coupled Jeffcott rotor: onset of instability at k_xy = c w_n ------------------------------------

def cross_coupled(q_n_m, c=400.0, k_s=1.0e6):
    """The Jeffcott rotor with a cross-coupled support at the disk (a seal or an impeller's
    aerodynamic cross-coupling): ``k_xx = k_yy = k_s``, ``k_xy = q``, ``k_yx = -q``."""
    seal = {"name": "seal", "position": 0.3, "k_xx": k_s, "k_yy": k_s, "k_xy": q_n_m, "k_yx": -q_n_m}
    return two_plane(jeffcott(disk_damping=c, extra_bearings=[seal]))


def test_cross_coupled_jeffcott_eigenvalues_and_stability_threshold():
    c, k_s = 400.0, 1.0e6
    k = jeffcott_stiffness(1.0e9) + k_s
    w_n = math.sqrt(k / 20.0)
    onset = c * w_n  # z = x + i y: m z'' + c z' + (k - i q) z = 0 has a root on the imaginary axis at q = c w_n
    for q in (0.3 * onset, onset, 1.5 * onset):
        modes = damped_modes(cross_coupled(q, c, k_s), [1000.0], n_modes=2)
        # closed form: the forward root of m s^2 + c s + (k - i q) = 0 with Im s > 0, and the
        # conjugate of the one with Im s < 0 (the backward mode)
        roots = np.roots([20.0, c, k - 1j * q])
        forward, backward = roots[roots.imag > 0][0], np.conj(roots[roots.imag < 0][0])
        order = np.argsort(modes.frequency_hz[0])
        got_whirl = list(modes.whirl[0][order])
        expected = sorted([(forward.imag, forward, "forward"), (backward.imag, backward, "backward")], key=lambda t: t[0])
        assert got_whirl == [e[2] for e in expected]
        for j, (_, s, _) in zip(order, expected):
            assert modes.frequency_hz[0, j] == pytest.approx(s.imag / (2 * math.pi), rel=CLOSED_FORM_RTOL)
            assert modes.log_decrement[0, j] == pytest.approx(-2 * math.pi * s.real / s.imag, rel=1e-9, abs=1e-12)
        fwd = modes.log_decrement[0][modes.whirl[0] == "forward"][0]
        if q < onset:
            assert fwd > 0
        elif q > onset:
            assert fwd < 0
        else:
            assert abs(fwd) < 1e-9  # the threshold itself, to round-off of the eigenvalue


# -- the isotropic rotor is today's single-plane model -----------------------------------------------------

def assert_forward_equals_single_plane(rotor, lo_rpm, hi_rpm):
    crit = synchronous_critical_speeds(rotor, (lo_rpm, hi_rpm))
    forward = np.array([c.speed_rpm for c in crit if c.whirl == "forward"])
    tmm = model.critical_speeds_rpm(rotor, (lo_rpm, hi_rpm))
    fem = model.rad_s_to_rpm(natural_frequencies_rad_s(rotor.stations))
    fem = fem[(fem > lo_rpm) & (fem < hi_rpm)]
    assert forward.size == tmm.size == fem.size, (forward, tmm, fem)
    # the issue asks 1e-9 for the isotropic special case; the two methods agree to ~1e-11 (round-off of
    # the eigen solvers and the bracket refinement), so 1e-9 leaves two decades of margin
    np.testing.assert_allclose(forward, tmm, rtol=1e-9)
    np.testing.assert_allclose(forward, fem, rtol=1e-9)
    return crit


@pytest.mark.parametrize("gyroscopic", [False, True])
def test_reference_rotor_forward_criticals_equal_the_single_plane_models(gyroscopic):
    data = rotor_dict("air_blower")
    data["rotor"]["gyroscopic"] = gyroscopic
    crit = assert_forward_equals_single_plane(two_plane(data), 100.0, 20000.0)
    if not gyroscopic:  # without gyroscopic moments each critical is a forward and backward pair
        speeds = np.array([c.speed_rpm for c in crit])
        np.testing.assert_allclose(speeds[0::2], speeds[1::2], rtol=1e-9)


def test_reference_rotor_backward_criticals_against_the_external_fe():
    # issue 10 quotes an FE code on the same rotor, gyroscopics on: 2025.5, 4732.3, 6545.7 rpm
    # (rounded to 0.1 rpm, so +-0.05 rpm is the comparison's resolution)
    data = rotor_dict("air_blower")
    data["rotor"]["gyroscopic"] = True
    crit = synchronous_critical_speeds(two_plane(data), (100.0, 8000.0))
    backward = [c.speed_rpm for c in crit if c.whirl == "backward"]
    np.testing.assert_allclose(backward, [2025.5, 4732.3, 6545.7], atol=0.05)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(random_rotor(), st.booleans())
def test_random_rotors_forward_criticals_equal_the_single_plane_models(data, gyroscopic):
    data["rotor"]["gyroscopic"] = gyroscopic
    rotor = two_plane(data)
    assume(rotor.stations.field_length_m.min() >= MIN_FIELD_M)  # the premise of the generator
    assert_forward_equals_single_plane(rotor, 60.0, 30000.0)


@pytest.mark.parametrize("gyroscopic", [False, True])
def test_isotropic_unbalance_response_is_circular_forward_with_the_single_plane_phasor(gyroscopic):
    data = rotor_dict("air_blower")
    data["rotor"]["gyroscopic"] = gyroscopic
    data["sensor"][1]["angle_deg"] = 30.0
    rotor = two_plane(data)
    speeds = np.linspace(100.0, 8000.0, 17)
    lm = assemble_lateral(rotor)
    q = unbalance_response(rotor, speeds, matrices=lm)
    x_dofs, y_dofs = lm.translation_dofs()
    single = station_response(rotor, speeds)  # the single-plane TMM, X_x
    scale = np.abs(single).max()
    assert np.abs(q[x_dofs] - single).max() <= 1e-9 * scale
    assert np.abs(q[y_dofs] + 1j * q[x_dofs]).max() <= 1e-9 * scale  # X_y = -i X_x (interfaces.md "Phase")
    orbits = station_orbits(lm, q)
    assert set(orbits.whirl.ravel()) == {"forward"}
    readings = sensor_phasors(rotor, lm, q, speeds)
    planar = sensor_response(rotor, single, speeds)
    for s, row in zip(rotor.sensors, planar):
        expected = row * quantity_factor(s.quantity, model.rpm_to_rad_s(speeds))
        assert np.abs(readings[s.name] - expected).max() <= 1e-9 * np.abs(expected).max()


def test_dense_and_sparse_eigen_paths_agree(monkeypatch):
    data = rotor_dict("air_blower")
    data["rotor"]["gyroscopic"] = True
    rotor = two_plane(data)
    lm = assemble_lateral(rotor)
    assert 2 * lm.n_dofs > lateral_modes.DENSE_MAX_SIZE  # the default takes the sparse path here
    sparse = damped_modes(rotor, [6000.0], n_modes=6, matrices=lm)
    monkeypatch.setattr(lateral_modes, "DENSE_MAX_SIZE", 10**6)
    dense = damped_modes(rotor, [6000.0], n_modes=6, matrices=lm)
    # both solve the same pencil; QZ round-off on it is ~1e-11 relative
    np.testing.assert_allclose(sparse.frequency_hz, dense.frequency_hz, rtol=1e-8)
    # zeta = -Re(lambda) / |lambda| inherits lambda's relative round-off (~1e-11) as an absolute error
    # (seen 6e-11): relative to a small zeta that is 1e-8, so the bound is absolute
    np.testing.assert_allclose(sparse.damping_ratio, dense.damping_ratio, rtol=0, atol=2e-10)
    assert sparse.whirl.tolist() == dense.whirl.tolist()


def test_five_stiff_supports_forward_criticals_equal_the_single_plane_fe():
    # issue 10's hard case: a uniform 4 m, 100 mm shaft on 5 bearings of 1e12 N/m; the sparse
    # shift-invert path (324 DOFs) against model.fem's banded, polished eigenvalues on the same 81 stations
    data = {
        "rotor": {"name": "five", "working_speed_rpm": 3000.0, "speed_range_rpm": [0.0, 30000.0]},
        "segment": [{"length": 0.5, "outer_diameter": 0.1, "elements": 10} for _ in range(8)],
        "disk": [{"name": "d", "position": 1.5, "mass": 10.0}],
        "bearing": [{"name": f"B{i}", "position": float(i), "radial_stiffness": 1e12} for i in range(5)],
    }
    rotor = two_plane(data)
    assert assemble_lateral(rotor).n_dofs > lateral_modes.DENSE_MAX_SIZE
    fem = model.rad_s_to_rpm(natural_frequencies_rad_s(rotor.stations))
    fem = fem[fem < 30000.0]
    crit = synchronous_critical_speeds(rotor)
    for whirl in ("forward", "backward"):  # no gyroscopic moments: both equal the planar modes
        np.testing.assert_allclose([c.speed_rpm for c in crit if c.whirl == whirl], fem, rtol=1e-6)


def test_repeated_modes_of_the_isotropic_rotor_split_into_forward_and_backward():
    # without gyroscopic moments every damped mode is a repeated pair; each pair must come out as
    # one circular forward and one circular backward orbit, not two arbitrary straight lines
    rotor = two_plane(rotor_dict("air_blower"))
    modes = damped_modes(rotor, [6000.0], n_modes=8)
    np.testing.assert_allclose(modes.frequency_hz[0, 0::2], modes.frequency_hz[0, 1::2], rtol=1e-9)
    for pair in modes.whirl_ratio[0].reshape(4, 2):
        np.testing.assert_allclose(np.sort(pair), [-1.0, 1.0], atol=1e-8)


def test_readme_two_plane_numbers_are_the_models():
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    text = " ".join(readme[readme.index("### Two-plane reference model"):readme.index("### Limits of a rotor file")].split())
    data = rotor_dict("air_blower")
    data["rotor"]["gyroscopic"] = True
    rotor = two_plane(data)
    crit = synchronous_critical_speeds(rotor)
    fwd = re.search(r"forward synchronous criticals ([\d.]+) and ([\d.]+) rpm", text).groups()
    bwd = re.search(r"ours ([\d.]+), ([\d.]+), ([\d.]+) rpm", text).groups()
    assert [float(v) for v in fwd] == [round(c.speed_rpm, 1) for c in crit if c.whirl == "forward"]
    assert [float(v) for v in bwd] == [round(c.speed_rpm, 2) for c in crit if c.whirl == "backward"]
    m = re.search(r"([\d.]+) Hz backward \(damping ratio ([\d.]+), log decrement ([\d.]+)\) and ([\d.]+) Hz forward "
                  r"\(([\d.]+), ([\d.]+)\)", text).groups()
    modes = damped_modes(rotor, [6000.0], n_modes=2)
    assert list(modes.whirl[0]) == ["backward", "forward"]
    for j, (f, z, d) in enumerate((m[0:3], m[3:6])):
        assert float(f) == round(modes.frequency_hz[0, j], 2)
        assert float(z) == round(modes.damping_ratio[0, j], 3) and float(d) == round(modes.log_decrement[0, j], 2)


def test_stations_edited_after_build_are_refused_not_silently_mixed():
    rotor = two_plane(jeffcott(bearings={"k_xx": 2.0e6, "k_yy": 8.0e6}))
    stiffer = dataclasses.replace(rotor.stations, k_t_n_m=2 * rotor.stations.k_t_n_m)
    with pytest.raises(ValueError, match=r"station \d+ at [\d.]+ m: bearing radial stiffness [\d.e+]+ differs from the [\d.e+]+ of the two-plane supports"):
        assemble_lateral(dataclasses.replace(rotor, stations=stiffer))


def test_modes_near_a_frequency_are_those_of_the_full_list():
    # the sparse solver shifted to 80 Hz finds the reference rotor's 3rd and 4th modes (78.4 and
    # 82.0 Hz at 6000 rpm, gyroscopic) as the lowest-mode solve does
    data = rotor_dict("air_blower")
    data["rotor"]["gyroscopic"] = True
    rotor = two_plane(data)
    lm = assemble_lateral(rotor)
    low = damped_modes(rotor, [6000.0], n_modes=6, matrices=lm)
    near = damped_modes(rotor, [6000.0], n_modes=2, matrices=lm, near_hz=80.0)
    np.testing.assert_allclose(near.frequency_hz[0], low.frequency_hz[0, 2:4], rtol=1e-9)
    np.testing.assert_allclose(near.damping_ratio[0], low.damping_ratio[0, 2:4], rtol=1e-7)
    assert near.whirl[0].tolist() == low.whirl[0, 2:4].tolist() == ["backward", "forward"]
