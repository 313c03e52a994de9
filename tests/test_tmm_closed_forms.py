"""TMM against closed forms: Jeffcott rotor, disk tilt, overhung disk, uniform shaft, k_r limits."""

import numpy as np
import pytest

import model
from model.tmm import StationArrays, frequency_determinant, overall_matrix, propagate, unbalance_response
from model.units import rpm_to_rad_s
from tests.rotor_helpers import build, rotor_dict

E = 2.0e11
D = 0.05
EI = E * np.pi / 64 * D**4
L = 1.0
M_DISK = 20.0


def jeffcott(k_b=1.0e15, inertia=0.0, damping=0.0):
    d = rotor_dict("jeffcott")
    for b in d["bearing"]:
        b["radial_stiffness"] = k_b
    d["disk"][0]["diametral_inertia"] = inertia
    d["disk"][0]["damping"] = damping
    return build(d)


def test_jeffcott_rigid_supports_matches_48EI_over_mL3():
    w = model.critical_speeds_rad_s(jeffcott())
    expected = np.sqrt(48 * EI / (M_DISK * L**3))
    assert w.size == 1
    assert w[0] == pytest.approx(expected, rel=1e-6)


@pytest.mark.parametrize("k_b", [1.0e9, 1.0e8, 1.0e7, 3.0e6])
def test_jeffcott_flexible_supports_in_series(k_b):
    w = model.critical_speeds_rad_s(jeffcott(k_b))
    k_eff = 1.0 / (L**3 / (48 * EI) + 1.0 / (2 * k_b))
    assert w[0] == pytest.approx(np.sqrt(k_eff / M_DISK), rel=1e-6)


def test_jeffcott_disk_tilt_mode_uses_moment_row_sign():
    # centred disk on a pinned-pinned massless shaft: translation and tilt decouple;
    # the tilt stiffness at midspan is 12 EI / L
    J = 0.4
    w = model.critical_speeds_rad_s(jeffcott(inertia=J))
    expected = sorted([np.sqrt(48 * EI / (M_DISK * L**3)), np.sqrt(12 * EI / (L * J))])
    np.testing.assert_allclose(w, expected, rtol=1e-6)


def test_damped_jeffcott_unbalance_response_matches_sdof():
    c = 120.0
    rotor = jeffcott(damping=c)
    u = rotor.reference_unbalance_kg_m
    k = 48 * EI / L**3
    wn = np.sqrt(k / M_DISK)
    w = wn * np.array([0.3, 0.8, 0.97, 1.0, 1.03, 1.5, 3.0])
    y, _ = unbalance_response(rotor.stations, w)
    disk = rotor.disk_stations["disk"]
    expected = u * w**2 / (k - M_DISK * w**2 + 1j * w * c)
    np.testing.assert_allclose(np.abs(y[disk]), np.abs(expected), rtol=1e-6)
    np.testing.assert_allclose(np.angle(y[disk]), np.angle(expected), atol=1e-6)
    # at resonance the displacement lags the unbalance force by 90 degrees
    assert np.rad2deg(np.angle(y[disk, 3])) == pytest.approx(-90.0, abs=1e-4)


def overhung(k_t, k_r, m, J, length=0.4, ei=EI):
    """One bearing at the left end, a massless shaft, a disk at the free right end."""
    return StationArrays(
        position_m=np.array([0.0, length]),
        mass_kg=np.array([0.0, m]),
        inertia_kg_m2=np.array([0.0, J]),
        k_t_n_m=np.array([k_t, 0.0]),
        k_r_n_m_rad=np.array([k_r, 0.0]),
        c_n_s_m=np.zeros(2),
        unbalance_kg_m=np.zeros(2, dtype=complex),
        field_length_m=np.array([length]),
        field_ei_n_m2=np.array([ei]),
    )


def overhung_closed_form(k_t, k_r, m, J, length=0.4, ei=EI):
    """Natural frequencies from the 2x2 tip flexibility of a cantilever on a translational and a
    rotational spring: tip force F and couple C give y, theta."""
    a = length
    flex = np.array(
        [
            [a**3 / (3 * ei) + 1 / k_t + a**2 / k_r, a**2 / (2 * ei) + a / k_r],
            [a**2 / (2 * ei) + a / k_r, a / ei + 1 / k_r],
        ]
    )
    from scipy.linalg import eigh

    lam = eigh(np.linalg.inv(flex), np.diag([m, J]), eigvals_only=True)
    return np.sqrt(lam)


@pytest.mark.parametrize("k_r", [6.38e4, 1.0e6, 1.0e8])
def test_overhung_disk_on_one_bearing_with_bending_stiffness(k_r):
    args = dict(k_t=5.0e8, k_r=k_r, m=50.0, J=0.8)
    expected = overhung_closed_form(**args)
    st = overhung(**args)
    from scipy.optimize import brentq

    roots = []
    grid = np.linspace(1.0, 1.2 * expected[-1], 20001)
    det = frequency_determinant(st, grid)
    for i in np.nonzero(np.sign(det[:-1]) * np.sign(det[1:]) < 0)[0]:
        roots.append(brentq(lambda x: float(frequency_determinant(st, x)), grid[i], grid[i + 1], xtol=1e-12, rtol=1e-14))
    np.testing.assert_allclose(roots, expected, rtol=1e-6)


def test_elementwise_propagation_equals_matrix_product():
    rotor = model.load_rotor(model.rotor.Path(__file__).parents[1] / "model" / "rotors" / "air_blower.toml")
    w = rpm_to_rad_s(3000.0)
    t = overall_matrix(rotor.stations, w, damped=True)
    cols = np.eye(4)
    prop = propagate(rotor.stations, np.array([w]), cols, damped=True)
    np.testing.assert_allclose(prop.end[:, 0, :], t, rtol=1e-12, atol=1e-12 * np.abs(t).max())
    t_undamped = overall_matrix(rotor.stations, w, damped=False).real
    det = t_undamped[2, 0] * t_undamped[3, 1] - t_undamped[2, 1] * t_undamped[3, 0]
    # the Riccati function has Eq. 16's sign (its magnitude: tests/test_riccati.py)
    assert np.sign(frequency_determinant(rotor.stations, w)) == np.sign(det)


def uniform(elements, k_r=0.0):
    d = rotor_dict("uniform_shaft")
    d["segment"][0]["elements"] = elements
    for b in d["bearing"]:
        b["bending_stiffness"] = k_r
    return build(d)


RHO = 7850.0
E_STEEL = 2.06e11
D_U = 0.02
A_U = np.pi / 4 * D_U**2
I_U = np.pi / 64 * D_U**4


def beam_frequencies(beta_l):
    return np.asarray(beta_l) ** 2 * np.sqrt(E_STEEL * I_U / (RHO * A_U)) / L**2


def test_uniform_shaft_converges_monotonically_to_euler_bernoulli():
    exact = beam_frequencies(np.pi * np.arange(1, 4))
    history = []
    for elements in (4, 8, 16, 32, 64):
        w = model.critical_speeds_rad_s(uniform(elements), speed_range_rpm=(10.0, 1.2 * model.rad_s_to_rpm(exact[-1])))
        assert w.size >= 3, elements
        history.append(w[:3])
    history = np.array(history)
    assert np.all(np.diff(history, axis=0) > 0), "lumped-mass frequencies rise monotonically with refinement"
    # 0.5 % at the finest mesh; the residual is the lumped rotary inertia (Rayleigh beam) and the mesh
    np.testing.assert_allclose(history[-1], exact, rtol=5e-3)


@pytest.mark.parametrize(
    "k_r, beta_l",
    [
        (0.0, np.pi * np.arange(1, 4)),  # pinned-pinned
        (1.0e10, np.array([4.730040745, 7.853204624, 10.995607838])),  # clamped-clamped
    ],
)
def test_bearing_bending_stiffness_limits(k_r, beta_l):
    exact = beam_frequencies(beta_l)
    w = model.critical_speeds_rad_s(uniform(64, k_r), speed_range_rpm=(10.0, 1.2 * model.rad_s_to_rpm(exact[-1])))
    np.testing.assert_allclose(w[:3], exact, rtol=5e-3)


def test_bending_stiffness_raises_critical_speeds_monotonically():
    first = [model.critical_speeds_rad_s(uniform(32, k_r), speed_range_rpm=(10.0, 8000.0))[0] for k_r in (0.0, 1e2, 1e3, 1e4, 1e6)]
    assert np.all(np.diff(first) > 0)


def test_gyroscopic_option_uses_jd_minus_jp_for_forward_synchronous_whirl():
    # forward synchronous whirl: the gyroscopic moment J_p W^2 theta opposes the diametral inertia,
    # so the tilt mode of the centred disk sits at sqrt(12 EI / (L (J_d - J_p)))
    d = rotor_dict("jeffcott")
    d["rotor"]["gyroscopic"] = True
    d["disk"][0].update(diametral_inertia=0.4, polar_inertia=0.1)
    w = model.critical_speeds_rad_s(build(d))
    expected = sorted([np.sqrt(48 * EI / (M_DISK * L**3)), np.sqrt(12 * EI / (L * (0.4 - 0.1)))])
    np.testing.assert_allclose(w, expected, rtol=1e-6)
    # a thin disk (J_p = 2 J_d) has no forward tilt critical at all
    d["disk"][0].update(diametral_inertia=0.4, polar_inertia=0.8)
    np.testing.assert_allclose(model.critical_speeds_rad_s(build(d)), [np.sqrt(48 * EI / (M_DISK * L**3))], rtol=1e-6)


def test_uniform_shaft_converges_to_the_rayleigh_beam():
    # the lumped model carries the slices' rotary inertia rho I l, so its limit is the Rayleigh beam
    # (Euler-Bernoulli plus rotary inertia), simply supported:
    # W_n^2 = (E I / rho A) k^4 / (1 + k^2 I / A), k = n pi / L (Rao, Vibration of Continuous Systems, Eq. 11.105)
    k = np.pi * np.arange(1, 4) / L
    rayleigh = np.sqrt(E_STEEL * I_U / (RHO * A_U) * k**4 / (1 + k**2 * I_U / A_U))
    w = model.critical_speeds_rad_s(uniform(64), speed_range_rpm=(10.0, 1.2 * model.rad_s_to_rpm(rayleigh[-1])))
    # remaining error: the lumped-mass discretisation, seen falling as ~1/n^4 (mode 3: 8.9e-5 at 16,
    # 5.3e-6 at 32, 3.6e-7 at 64 elements); rotary inertia alone shifts mode 3 by 1.1e-3, so a model
    # without it fails this by a factor of 500
    np.testing.assert_allclose(w[:3], rayleigh, rtol=2e-6)
