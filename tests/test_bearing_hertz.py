"""Eq. 5 line-contact law: A and B against Johnson's two-cylinder formula, and the inversion."""

import math

import numpy as np
import pytest

from model.bearings import catalogue_geometry
from model.bearings.hertz import (
    approach_m,
    branch_limit_n_m,
    contact_coefficients,
    line_contact_coefficients,
    load_per_length_n_m,
)
from model.errors import BearingModelError

GEOMETRY = catalogue_geometry("30218")


def johnson_two_cylinders_m(q_n_m, youngs_pa, poisson, r1_m, r2_m, concave):
    """Johnson, Contact Mechanics, eq. 4.45, written out independently (standards.md row)."""
    c = (1.0 - poisson**2) / (math.pi * youngs_pa)
    e_star = youngs_pa / (2.0 * (1.0 - poisson**2))
    curvature = 1.0 / r1_m - 1.0 / r2_m if concave else 1.0 / r1_m + 1.0 / r2_m
    a = math.sqrt(4.0 * q_n_m / (curvature * math.pi * e_star))
    return q_n_m * c * (2.0 * math.log(4.0 * r1_m / a) - 1.0) + q_n_m * c * (2.0 * math.log(4.0 * r2_m / a) - 1.0)


@pytest.mark.parametrize("concave", [False, True])
@pytest.mark.parametrize("q_n_m", [1e3, 3e4, 1e6])
def test_eq5_coefficients_reproduce_johnson(concave, q_n_m):
    roller, cone, cup = GEOMETRY.curvature_radii_m()
    raceway = cup if concave else cone
    a, b = contact_coefficients(GEOMETRY.reduced_modulus_pa, roller, raceway, concave)
    expected = johnson_two_cylinders_m(q_n_m, GEOMETRY.youngs_modulus_pa, GEOMETRY.poisson_ratio, roller, raceway, concave)
    assert float(approach_m(q_n_m, a, b)) == pytest.approx(expected, rel=1e-12)


def test_eq5_b_is_the_papers_negative_coefficient():
    a, b = line_contact_coefficients(GEOMETRY)
    assert a > 0.0 > b
    assert b == pytest.approx(-4.0 * (1.0 - GEOMETRY.poisson_ratio**2) / (math.pi * GEOMETRY.youngs_modulus_pa), rel=1e-12)


def test_eq5_inversion_round_trips_over_the_physical_range():
    a, b = line_contact_coefficients(GEOMETRY)
    q = np.logspace(0.0, 8.0, 161).reshape(7, 23)  # 1 N/m to 1e8 N/m, any array shape
    recovered = load_per_length_n_m(approach_m(q, a, b), a, b)
    assert recovered.shape == q.shape
    np.testing.assert_allclose(recovered, q, rtol=1e-11)


def test_eq5_inversion_gives_zero_load_without_approach():
    a, b = line_contact_coefficients(GEOMETRY)
    q = load_per_length_n_m(np.array([-1e-6, 0.0, 1e-7]), a, b)
    assert q[0] == 0.0 and q[1] == 0.0 and q[2] > 0.0


def test_eq5_inversion_refuses_an_approach_beyond_the_physical_branch():
    a, b = line_contact_coefficients(GEOMETRY)
    too_far = float(approach_m(branch_limit_n_m(a, b), a, b))
    with pytest.raises(BearingModelError, match="physical range"):
        load_per_length_n_m(np.array([1e-6, too_far]), a, b)
