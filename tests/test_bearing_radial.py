"""Radial stiffness (paper Eq. 8) and its film term."""

import math

import pytest

from model.bearings import catalogue_geometry, tapered_roller_coefficients
from model.bearings.bending import solve_slices
from model.bearings.radial import (
    eq8_coefficients,
    film_coefficient_m_n013,
    film_thickness_m,
    load_deflection_m,
    palmgren_radial_stiffness_n_m,
    radial_stiffness_n_m,
)
from model.errors import BearingModelError

GEOMETRY = catalogue_geometry("30218")
LOADS_N = (500.0, 3000.0, 10000.0, 50000.0)


@pytest.mark.parametrize("speed_rpm", [0.0, 1500.0, 6000.0])
@pytest.mark.parametrize("load_n", LOADS_N)
def test_eq8_is_the_derivative_of_its_load_deflection_law(speed_rpm, load_n):
    m, n = eq8_coefficients(GEOMETRY)
    film = film_coefficient_m_n013(GEOMETRY, speed_rpm)
    step = 1e-4 * load_n
    slope = (load_deflection_m(load_n + step, m, n, film) - load_deflection_m(load_n - step, m, n, film)) / (2.0 * step)
    assert radial_stiffness_n_m(load_n, m, n, film) == pytest.approx(1.0 / slope, rel=1e-6)


@pytest.mark.parametrize("load_n", LOADS_N)
def test_dry_radial_stiffness_within_a_factor_of_two_of_palmgren(load_n):
    # Palmgren's formula is for dry contacts: compare like with like, at standstill (no film).
    k_t = tapered_roller_coefficients(GEOMETRY, load_n, 0.0).radial_stiffness_n_m
    assert 0.5 < k_t / palmgren_radial_stiffness_n_m(GEOMETRY, load_n) < 2.0


@pytest.mark.parametrize("load_n", [3000.0, 10000.0, 50000.0])
def test_running_radial_stiffness_within_a_factor_of_two_of_palmgren(load_n):
    # With the film term at 6000 rpm. Not at light loads: the film compliance grows as F^-1.13 and
    # at 500 N it exceeds the contact compliance, so Eq. 8 falls to 0.38 x Palmgren's dry value
    # there (reported in notes/bearing.md, not hidden by a looser bound).
    k_t = tapered_roller_coefficients(GEOMETRY, load_n, 6000.0).radial_stiffness_n_m
    assert 0.5 < k_t / palmgren_radial_stiffness_n_m(GEOMETRY, load_n) < 2.0


@pytest.mark.parametrize("load_n", LOADS_N)
def test_slice_model_radial_stiffness_within_a_factor_of_two_of_palmgren(load_n):
    k_slices = solve_slices(GEOMETRY, load_n, 0.0).radial_stiffness_n_m
    assert 0.5 < k_slices / palmgren_radial_stiffness_n_m(GEOMETRY, load_n) < 2.0


def test_eq8_elastic_part_agrees_with_the_slice_model():
    # Two independent routes to the contact stiffness: the paper's printed m, n and our Johnson-based
    # slice model. They differ by the printed cup term (radial.py docstring); 25 % bounds that.
    m, n = eq8_coefficients(GEOMETRY)
    for load_n in LOADS_N:
        eq8 = radial_stiffness_n_m(load_n, m, n, 0.0)
        slices = solve_slices(GEOMETRY, load_n, 0.0).radial_stiffness_n_m
        assert eq8 == pytest.approx(slices, rel=0.25)


def test_film_term_softens_the_bearing_and_vanishes_at_standstill():
    at_rest = tapered_roller_coefficients(GEOMETRY, 3000.0, 0.0)
    running = tapered_roller_coefficients(GEOMETRY, 3000.0, 6000.0)
    assert at_rest.film_coefficient_m_n013 == 0.0 and at_rest.film_compliance_m_n == 0.0
    assert running.radial_stiffness_n_m < at_rest.radial_stiffness_n_m
    m, n = eq8_coefficients(GEOMETRY)
    assert at_rest.radial_stiffness_n_m == pytest.approx(1.0 / (n + m + m * math.log(3000.0)), rel=1e-12)


def test_film_coefficient_is_the_films_at_the_most_loaded_roller():
    # C F^-0.13 is the radial displacement that closes both films (radial.py docstring).
    load_n = 4000.0
    cone, cup = film_thickness_m(GEOMETRY, load_n, 6000.0)
    film = film_coefficient_m_n013(GEOMETRY, 6000.0)
    assert film * load_n**-0.13 == pytest.approx((cone + cup) / math.cos(GEOMETRY.contact_angle_rad), rel=1e-12)
    # A plausible EHL film for an industrial oil at 6000 rpm: of order a micrometre.
    assert 0.1e-6 < cone < 10e-6 and 0.1e-6 < cup < 10e-6


def test_eq8_refuses_a_non_positive_load():
    m, n = eq8_coefficients(GEOMETRY)
    with pytest.raises(BearingModelError, match=r"radial_load_n = -1\.0"):
        radial_stiffness_n_m(-1.0, m, n, 0.0)
