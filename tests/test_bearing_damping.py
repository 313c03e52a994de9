"""Radial damping (paper Eq. 9)."""

import json
import math

import pytest

from model.bearings import catalogue_geometry, tapered_roller_coefficients
from model.bearings.damping import series_damping_n_s_m
from model.bearings.geometry import KRAEMER_RATIO_MAX_S, KRAEMER_RATIO_MIN_S
from model.errors import BearingModelError

GEOMETRY = catalogue_geometry("30218")


@pytest.mark.parametrize("speed_rpm", [0.0, 2000.0, 6000.0])
@pytest.mark.parametrize("load_n", [500.0, 3000.0, 20000.0])
def test_damping_inside_kraemers_range(speed_rpm, load_n):
    result = tapered_roller_coefficients(GEOMETRY, load_n, speed_rpm)
    ratio_s = result.damping_n_s_m / result.radial_stiffness_n_m
    assert KRAEMER_RATIO_MIN_S <= ratio_s <= KRAEMER_RATIO_MAX_S


def test_eq9_is_a_series_combination():
    assert series_damping_n_s_m(1000.0, 3000.0) == pytest.approx(750.0, rel=1e-12)
    assert series_damping_n_s_m(math.inf, 3000.0) == 3000.0


def test_overridden_dampers_combine_by_eq9():
    geometry = catalogue_geometry("30218", film_damping_n_s_m=2.0e4, structural_damping_n_s_m=5.0e3)
    result = tapered_roller_coefficients(geometry, 3000.0, 6000.0)
    assert result.damping_n_s_m == pytest.approx(4.0e3, rel=1e-12)
    assert result.damping_n_s_m < min(result.film_damping_n_s_m, result.structural_damping_n_s_m)


def test_without_film_only_the_structural_damper_remains():
    result = tapered_roller_coefficients(GEOMETRY, 3000.0, 0.0)
    assert math.isinf(result.film_damping_n_s_m)
    assert result.damping_n_s_m == pytest.approx(result.structural_damping_n_s_m, rel=1e-12)
    as_json = json.loads(json.dumps(result.to_dict()))
    assert as_json["film_damping_n_s_m"] is None


def test_non_positive_damping_override_is_refused():
    with pytest.raises(BearingModelError, match=r"film_damping_n_s_m = -5\.0"):
        catalogue_geometry("30218", film_damping_n_s_m=-5.0)
