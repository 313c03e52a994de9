"""Catalogue geometry, overrides, the public result object, and refusal of impossible input."""

import json
import math

import pytest

from model.bearings import OVERRIDABLE_KEYS, TaperedRollerGeometry, catalogue_geometry, tapered_roller_coefficients
from model.errors import BearingModelError


def test_30218_estimate_follows_the_documented_rule():
    g = catalogue_geometry("30218")
    assert g.contact_angle_deg == pytest.approx(math.degrees(math.atan(0.42 / 1.5)), rel=1e-12)  # ISO 281 e
    assert g.pitch_diameter_m == pytest.approx(0.125, rel=1e-12)
    # On-apex condition: the roller generatrix meets the bearing axis where the cup's does.
    beta, alpha = g.half_cone_angle_rad, g.contact_angle_rad
    assert math.tan(beta) == pytest.approx(g.roller_mean_diameter_m * math.sin(alpha - beta) / g.pitch_diameter_m, rel=1e-12)
    assert g.roller_count * g.roller_mean_diameter_m < math.pi * g.pitch_diameter_m


def test_overrides_replace_estimated_values():
    g = catalogue_geometry("30218", roller_count=20.0, roller_length_m=0.022, viscosity_pa_s=0.05)
    assert g.roller_count == 20 and isinstance(g.roller_count, int)
    assert g.roller_length_m == 0.022 and g.viscosity_pa_s == 0.05
    assert "designation" not in OVERRIDABLE_KEYS
    assert {"roller_count", "roller_length_m", "contact_angle_deg", "viscosity_pa_s"} <= OVERRIDABLE_KEYS


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"contact_angle_deg": 0.0}, r"contact_angle_deg = 0\.0"),
        ({"contact_angle_deg": -12.0}, r"contact_angle_deg = -12\.0"),
        ({"roller_length_m": 0.0}, r"roller_length_m = 0\.0 must be positive"),
        ({"roller_length_m": -0.01}, r"roller_length_m = -0\.01"),
        ({"roller_count": 2}, r"roller_count = 2 is below 3"),
        ({"roller_count": 19.5}, r"roller_count = 19\.5 is not an integer"),
        ({"roller_count": 40}, r"roller_count = 40 rollers .* do not fit"),
        ({"half_cone_angle_deg": 8.0}, r"half_cone_angle_deg = 8\.0 must be below alpha / 2"),
        ({"poisson_ratio": 0.5}, r"poisson_ratio = 0\.5"),
        ({"youngs_modulus_pa": float("nan")}, r"youngs_modulus_pa = nan is not a finite number"),
    ],
)
def test_bad_geometry_is_refused_naming_the_value(overrides, message):
    with pytest.raises(BearingModelError, match=message):
        catalogue_geometry("30218", **overrides)


def test_unknown_designation_and_key_are_refused():
    with pytest.raises(BearingModelError, match=r"unknown bearing designation '30219'.*30218"):
        catalogue_geometry("30219")
    with pytest.raises(BearingModelError, match=r"unknown geometry key\(s\) roller_cnt"):
        catalogue_geometry("30218", roller_cnt=19)


def test_geometry_can_be_given_directly():
    g = TaperedRollerGeometry(
        designation="custom",
        roller_count=17,
        roller_length_m=0.02,
        roller_mean_diameter_m=0.015,
        contact_angle_deg=14.0,
        half_cone_angle_deg=1.8,
        pitch_diameter_m=0.11,
    )
    assert tapered_roller_coefficients(g, 2000.0, 3000.0).bending_stiffness_n_m_rad > 0.0


@pytest.mark.parametrize("load", [0.0, -250.0, float("nan"), float("inf")])
def test_non_positive_or_non_finite_load_is_refused(load):
    with pytest.raises(BearingModelError, match=rf"radial_load_n = {load!r}"):
        tapered_roller_coefficients(catalogue_geometry("30218"), load, 6000.0)


def test_negative_speed_is_refused():
    with pytest.raises(BearingModelError, match=r"speed_rpm = -10\.0"):
        tapered_roller_coefficients(catalogue_geometry("30218"), 3000.0, -10.0)


def test_result_carries_its_load_case_and_serialises():
    result = tapered_roller_coefficients(catalogue_geometry("30218"), 3000.0, 6000.0, tilt_rad=1e-4)
    data = json.loads(json.dumps(result.to_dict()))
    assert data["radial_load_n"] == 3000.0 and data["speed_rpm"] == 6000.0 and data["tilt_rad"] == 1e-4
    assert data["geometry"]["designation"] == "30218"
    for key in ("radial_stiffness_n_m", "bending_stiffness_n_m_rad", "damping_n_s_m", "max_roller_load_n", "contacting_rollers"):
        assert data[key] > 0
