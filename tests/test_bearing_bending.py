"""Bending stiffness by roller slicing (paper Eqs. 1-4, 6, 7)."""

import math

import numpy as np
import pytest

from model.bearings import catalogue_geometry
from model.bearings.bending import bearing_moment_nm, solve_slices

GEOMETRY = catalogue_geometry("30218")
TIGHT = 1e-11


def test_zero_tilt_gives_zero_moment():
    for load_n in (500.0, 3000.0, 20000.0):
        moment = bearing_moment_nm(GEOMETRY, load_n, 0.0, tolerance=TIGHT)
        assert abs(moment) < 1e-9 * load_n * GEOMETRY.roller_length_m


@pytest.mark.parametrize("tilt_rad", [1e-5, 2e-4, 6e-4, 2e-3])
def test_moment_is_odd_in_tilt(tilt_rad):
    plus = bearing_moment_nm(GEOMETRY, 3000.0, tilt_rad, tolerance=TIGHT)
    minus = bearing_moment_nm(GEOMETRY, 3000.0, -tilt_rad, tolerance=TIGHT)
    assert plus > 0.0
    assert minus == pytest.approx(-plus, rel=1e-8)


@pytest.mark.parametrize("load_n", [300.0, 3000.0, 30000.0])
@pytest.mark.parametrize("tilt_rad", [0.0, 1e-4, 5e-4])
def test_bending_stiffness_is_positive(load_n, tilt_rad):
    assert solve_slices(GEOMETRY, load_n, tilt_rad).bending_stiffness_n_m_rad > 0.0


@pytest.mark.parametrize("tilt_rad", [0.0, 1e-4])
def test_bending_stiffness_matches_finite_difference_of_moment(tilt_rad):
    # Eq. 7 by implicit differentiation against a central difference of M(theta) at constant load.
    step = 1e-7
    k_r = solve_slices(GEOMETRY, 3000.0, tilt_rad, tolerance=TIGHT).bending_stiffness_n_m_rad
    upper = bearing_moment_nm(GEOMETRY, 3000.0, tilt_rad + step, tolerance=TIGHT)
    lower = bearing_moment_nm(GEOMETRY, 3000.0, tilt_rad - step, tolerance=TIGHT)
    assert (upper - lower) / (2.0 * step) == pytest.approx(k_r, rel=1e-4)


@pytest.mark.parametrize("tilt_rad", [0.0, 3e-4])
def test_bending_stiffness_converges_with_slice_count(tilt_rad):
    coarse = solve_slices(GEOMETRY, 3000.0, tilt_rad, slice_count=20).bending_stiffness_n_m_rad
    fine = solve_slices(GEOMETRY, 3000.0, tilt_rad, slice_count=80).bending_stiffness_n_m_rad
    assert coarse == pytest.approx(fine, rel=0.01)


def test_untilted_ratio_of_tilt_to_radial_stiffness_is_kinematic():
    # At zero tilt every loaded roller carries a uniform load along its length, so whatever the
    # contact law, M_theta / F_delta = sum(x_i^2 dx) / (L cos^2 alpha) = L^2 (1 - 1/n^2) / (12 cos^2 alpha).
    n = 25
    state = solve_slices(GEOMETRY, 3000.0, 0.0, slice_count=n)
    length = GEOMETRY.roller_length_m
    expected = length**2 * (1.0 - 1.0 / n**2) / (12.0 * math.cos(GEOMETRY.contact_angle_rad) ** 2)
    assert state.bending_stiffness_n_m_rad / state.radial_stiffness_n_m == pytest.approx(expected, rel=1e-9)


def test_state_carries_the_radial_load_and_matches_stribeck():
    load_n = 3000.0
    state = solve_slices(GEOMETRY, load_n, 0.0)
    psi = 2.0 * np.pi * np.arange(GEOMETRY.roller_count) / GEOMETRY.roller_count
    carried = float(np.sum(state.roller_loads_n * np.cos(psi))) * math.cos(GEOMETRY.contact_angle_rad)
    assert carried == pytest.approx(load_n, rel=2e-4)
    # Stribeck's Q_max = 4.08 F_r / (Z cos alpha) for line contact, zero clearance (standards.md).
    stribeck = 4.08 * load_n / (GEOMETRY.roller_count * math.cos(GEOMETRY.contact_angle_rad))
    assert state.max_roller_load_n == pytest.approx(stribeck, rel=0.03)
    assert state.contacting_rollers == int(np.count_nonzero(np.cos(psi) > 1e-12))


def test_upper_rollers_engage_only_beyond_the_lift_off_tilt():
    load_n = 3000.0
    base = solve_slices(GEOMETRY, load_n, 0.0)
    lift_off = base.radial_deflection_m * math.cos(GEOMETRY.contact_angle_rad) / (0.5 * GEOMETRY.roller_length_m)
    below = solve_slices(GEOMETRY, load_n, 0.5 * lift_off)
    above = solve_slices(GEOMETRY, load_n, 2.0 * lift_off)
    assert below.contacting_rollers == base.contacting_rollers
    assert above.contacting_rollers == GEOMETRY.roller_count


@pytest.mark.parametrize("tilt_rad", [0.0, 3e-4])
def test_papers_tolerance_is_enough_for_k_r(tilt_rad):
    default = solve_slices(GEOMETRY, 3000.0, tilt_rad).bending_stiffness_n_m_rad
    tight = solve_slices(GEOMETRY, 3000.0, tilt_rad, tolerance=TIGHT).bending_stiffness_n_m_rad
    assert default == pytest.approx(tight, rel=1e-3)
