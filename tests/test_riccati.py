"""Riccati transfer matrices (model/riccati.py) against the plain transfer-matrix product (today's
path, model.tmm.overall_matrix / propagate) and against the sparse FE model (model/fem.py)."""

import numpy as np
import pytest
from scipy.optimize import brentq

import model
from model import fem, riccati
from model.tmm import _station_stiffness, frequency_determinant, frequency_function, overall_matrix, propagate, riccati_sweep, unbalance_responses
from model.units import rpm_to_rad_s
from tests.riccati_rotors import as_rotor, many_support_rotor, twin_overhung_rotor
from tests.rotor_helpers import ROTORS, build, rotor_dict


def eq16(stations, w):
    """Eq. 16 from the explicit 4x4 product (the documented reference path)."""
    t = overall_matrix(stations, w, damped=False).real
    return t[2, 0] * t[3, 1] - t[2, 1] * t[3, 0]


def plain_responses(stations, w, u):
    """Today's forced response: the plain product with the extended columns and the 2x2 end solve."""
    k = u.shape[1]
    initial = np.zeros((4, 2 + k))
    initial[0, 0] = initial[1, 1] = 1.0
    prop = propagate(stations, w, initial, forced_column=2, record=True, forcing_kg_m=u)
    m_end, q_end = prop.end[2], prop.end[3]
    a11, a12, a21, a22 = m_end[:, 0, None], m_end[:, 1, None], q_end[:, 0, None], q_end[:, 1, None]
    det = a11 * a22 - a12 * a21
    y0 = (-m_end[:, 2:] * a22 + a12 * q_end[:, 2:]) / det
    th0 = (-a11 * q_end[:, 2:] + a21 * m_end[:, 2:]) / det
    return prop.y[:, :, 0, None] * y0 + prop.y[:, :, 1, None] * th0 + prop.y[:, :, 2:]


def reference_variants():
    plain = model.load_rotor(ROTORS / "air_blower.toml")
    gyro = rotor_dict("air_blower")
    gyro["rotor"]["gyroscopic"] = True
    pedestals = rotor_dict("air_blower")
    for b in pedestals["bearing"]:
        b.update(support_stiffness=5e8, support_mass=80.0, support_damping=2e4)
    speed = rotor_dict("air_blower")
    speed["rotor"]["speed_dependent_bearings"] = True
    return {"paper": plain, "gyroscopic": build(gyro), "pedestals": build(pedestals), "speed-dependent": build(speed)}


def test_function_times_the_pivot_magnitudes_is_eq16():
    # the proof in riccati.free_end_determinant: D prod |det A_i| = Delta of Eq. 16
    rotor = model.load_rotor(ROTORS / "air_blower.toml")
    w = rpm_to_rad_s(np.array([300.0, 2100.0, 3000.0, 4800.0, 9000.0]))
    result = riccati_sweep(rotor.stations, w, damped=False, magnitude=True)
    d = riccati.free_end_determinant(result)
    np.testing.assert_allclose(d * np.exp(result.log_abs_det), [eq16(rotor.stations, x) for x in w], rtol=1e-9)


@pytest.mark.parametrize("variant", ["paper", "gyroscopic", "pedestals"])
def test_reference_rotor_critical_speeds_equal_the_plain_product(variant):
    # today's result: Brent's method on Eq. 16 from the explicit product, bracketed 5 rpm either side;
    # 1e-9 is the brief's bound (both polish to ~1e-13; the two paths differ by round-off only)
    rotor = reference_variants()[variant]
    new = model.critical_speeds_rad_s(rotor, (100.0, 20000.0))
    step = rpm_to_rad_s(5.0)
    old = [brentq(lambda x: eq16(rotor.stations, x), w - step, w + step, xtol=1e-13, rtol=1e-14) for w in new]
    # how many: the FE model's own count in the range (an independent method, not the scan's)
    fe = fem.natural_frequencies_rad_s(rotor.stations, rpm_to_rad_s(20000.0))
    assert new.size == np.count_nonzero(fe > rpm_to_rad_s(100.0)) >= 2
    np.testing.assert_allclose(new, old, rtol=1e-9)


@pytest.mark.parametrize("variant", ["paper", "gyroscopic", "pedestals", "speed-dependent"])
def test_reference_rotor_response_equals_the_plain_product(variant):
    # the map's columns: the reference unbalance and a unit unbalance on each balancing plane
    rotor = reference_variants()[variant]
    from model.response import plane_unbalance_columns

    u = np.column_stack([rotor.stations.unbalance_kg_m, plane_unbalance_columns(rotor)])
    w = rpm_to_rad_s(np.linspace(10.0, 8000.0, 400))
    new, _ = unbalance_responses(rotor.stations, w, u)
    old = plain_responses(rotor.stations, w, u)
    np.testing.assert_allclose(new, old, rtol=1e-9, atol=1e-9 * np.abs(old).max())


def test_scan_finds_no_root_at_a_pole():
    # det(S_n) alone changes sign where a pivot det(A_i) does (a pole); D must not, and the roots
    # must be the FE model's only
    rotor = model.load_rotor(ROTORS / "air_blower.toml")
    w = rpm_to_rad_s(np.linspace(100.0, 20000.0, 4000))
    result = riccati_sweep(rotor.stations, w, damped=False)
    raw = riccati.determinant(result.s_end)
    d = riccati.free_end_determinant(result)
    pole = np.flatnonzero(result.det_sign[:-1] != result.det_sign[1:])
    assert pole.size > 0, "the reference rotor has Riccati poles in this range"
    assert np.all(np.sign(raw[pole]) != np.sign(raw[pole + 1])), "det(S_n) changes sign at each pole"
    assert np.all(np.sign(d[pole]) == np.sign(d[pole + 1]))
    fe = fem.natural_frequencies_rad_s(rotor.stations, w[-1])
    np.testing.assert_allclose(model.critical_speeds_rad_s(rotor, (100.0, 20000.0)), fe[fe > w[0]], rtol=1e-6)


MANY = [(5, 1e12), (5, 1e11), (3, 1e12)]


@pytest.mark.parametrize("n_stations", [100, 400, 1600])
@pytest.mark.parametrize("n_bearings, k_n_m", MANY)
def test_many_stiff_supports_tmm_equals_fem(n_bearings, k_n_m, n_stations):
    # the rotor: the plain product gave 16 to 3 256 sign changes here; 1e-6 is the bound of
    # the two-bearing FE cross-check (both are the same discrete system: round-off only)
    rotor = as_rotor(many_support_rotor(n_stations, n_bearings, k_n_m))
    lo, hi = rpm_to_rad_s(np.array(rotor.speed_range_rpm))
    fe = fem.natural_frequencies_rad_s(rotor.stations, hi)
    fe = fe[fe > lo]
    tmm = model.critical_speeds_rad_s(rotor)
    assert fe.size >= 3
    assert tmm.size == fe.size, f"TMM {model.rad_s_to_rpm(tmm)} rpm, FE {model.rad_s_to_rpm(fe)} rpm"
    np.testing.assert_allclose(tmm, fe, rtol=1e-6)


def test_plain_product_fails_on_many_stiff_supports():
    # why the Riccati path exists: the same determinant by the plain product changes sign far more
    # often than the rotor has modes (the test above would fail on it)
    st = many_support_rotor(400)
    w = rpm_to_rad_s(np.linspace(100.0, 30000.0, 500))
    end = propagate(st, w, np.eye(4)[:, :2], damped=False).end  # the plain product, vectorized
    plain = end[2, :, 0] * end[3, :, 1] - end[2, :, 1] * end[3, :, 0]
    riccati_d = frequency_determinant(st, w)
    changes = [np.count_nonzero(np.sign(f[:-1]) != np.sign(f[1:])) for f in (plain, riccati_d)]
    assert changes[1] == fem.natural_frequencies_rad_s(st, w[-1]).size
    assert changes[0] > 3 * changes[1]


def long_double_responses(stations, w, u):
    """The same Riccati sweep in extended precision (``np.clongdouble``, 64-bit mantissa on x86):
    the reference that tells the method's round-off from the FE solve's."""
    fields = riccati.field_blocks(stations.field_length_m, stations.field_ei_n_m2)
    fields = riccati.FieldBlocks(*(np.asarray(x, dtype=np.longdouble) for x in (fields.t11, fields.t12, fields.t22)))
    stiffness = _station_stiffness(stations, w, damped=True)
    w2 = np.asarray(w, dtype=np.longdouble) ** 2

    def force(i):
        if not np.any(u[i]):
            return None
        return np.stack([np.zeros((u.shape[1], w.size)), u[i][:, None] * w2[None, :]]).astype(np.clongdouble)

    result = riccati.sweep(stations.n_stations, fields, lambda i: {k: v.astype(np.clongdouble) for k, v in stiffness(i).items()},
                           force, n_speeds=w.size, n_cases=u.shape[1], dtype=np.clongdouble, record=True)
    return np.moveaxis(riccati.back_substitute(result, riccati.forced_end_displacement(result))[:, 0], -1, 1)


@pytest.mark.parametrize("n_stations", [100, 400, 1600])
def test_many_stiff_supports_response_equals_fem_direct_solve(n_stations):
    # damped bearings and disk; speeds between the criticals (11 612, 14 025, 18 218, 23 217 rpm) and
    # at two of them. Both solve (K + i W C - W^2 M) y = U W^2 on the same stations.
    st = many_support_rotor(n_stations, damping_n_s_m=2.0e3)
    w = rpm_to_rad_s(np.array([3000.0, 9000.0, 13000.0, 16000.0, 21000.0, 27000.0, 11611.8, 18218.3]))
    u = np.column_stack([st.unbalance_kg_m, np.roll(st.unbalance_kg_m, 7)])
    y, _ = unbalance_responses(st, w, u)
    # the method's own round-off, against itself in extended precision: seen 2e-14 off resonance and
    # 8e-12 at a critical at 1 601 stations; 1e-10 of each speed's largest amplitude
    exact = long_double_responses(st, w, u)
    scale = np.abs(exact).max(axis=0, keepdims=True)
    assert np.all(np.abs(y - exact) <= 1e-10 * scale)
    # the FE direct solve is the less accurate of the two: a sparse LU of a matrix of condition
    # ~ (E I / L^3) / (m W^2) loses eps * cond (seen 1.5e-6 at 1 601 stations off resonance against the
    # long-double solution, 6e-4 at a critical where the response is a near-singular solve; no
    # scaling or pivoting choice did better than 3e-7): 1e-5 off resonance, the figure it can defend
    ref = fem.unbalance_responses(st, w[:6], u)
    assert np.all(np.abs(y[:, :6] - ref) <= 1e-5 * scale[:, :6])


def test_slender_shaft_high_modes_equal_fem():
    # a slender uniform shaft (2 m, 20 mm, 20 elements: 42 mass degrees of freedom) up to 84 500 rpm:
    # above about 72 000 rpm the plain product's Eq. 16 lost its sign to round-off and flipped every
    # scan step (refused then as more sign changes than modes); the Riccati function finds the modes
    d = rotor_dict("uniform_shaft")
    d["rotor"]["speed_range_rpm"] = [0.0, 84500.0]
    d["segment"][0].update(length=2.0, elements=20)
    d["bearing"][1]["position"] = 2.0
    rotor = build(d)
    top = rpm_to_rad_s(84500.0)
    fe = fem.natural_frequencies_rad_s(rotor.stations, top)
    tmm = model.critical_speeds_rad_s(rotor)
    assert fe.size >= 10
    np.testing.assert_allclose(tmm, fe, rtol=1e-6)


@pytest.mark.parametrize("k_r", [0.0, 1e7, 1e9, 1e12])
def test_roots_closer_than_the_scan_step_are_found_by_the_eigenvalue_count(k_r):
    # twin overhung disks on clamping bearings: two modes 0.3 rpm apart at k_r = 1e9 give no sign
    # change between 5 rpm scan points (the scan alone reported 27 407 rpm as the first critical,
    # missing 12 351.24 and 12 351.56); the count of the same sweep equals the FE model's at every speed
    stations = twin_overhung_rotor(k_r)
    fe = fem.natural_frequencies_rad_s(stations, rpm_to_rad_s(30000.0))
    fe = fe[fe > rpm_to_rad_s(100.0)]
    w = rpm_to_rad_s(np.linspace(100.0, 30000.0, 997))
    _, count = frequency_function(stations, w)
    np.testing.assert_array_equal(count, np.searchsorted(fe, w))
    found = model.critical_speeds_rad_s(as_rotor(stations, (100.0, 30000.0)))
    assert found.size == fe.size
    # 1e-9: both sides polish to ~1e-12 here (the FE eigenvalues by inverse iteration, the TMM by
    # bracket refinement); the pair's separation (2.6e-5 relative) is far above it
    np.testing.assert_allclose(found, fe, rtol=1e-9)
