"""Speed-dependent tapered-roller coefficients (``[rotor] speed_dependent_bearings``, issue 3 option)."""

import numpy as np
import pytest

import model
from model.rotor import build_rotor
from model.rotor_file import parse_rotor_file
from model.tmm import overall_matrix, propagate
from model.units import rpm_to_rad_s
from tests.rotor_helpers import build, rotor_dict


@pytest.fixture(scope="module")
def varying():
    d = rotor_dict("air_blower")
    d["rotor"]["speed_dependent_bearings"] = True
    return d


def test_off_by_default_and_without_tapered_bearings():
    assert build(rotor_dict("air_blower")).stations.speed_dependence is None
    d = rotor_dict("jeffcott")
    d["rotor"]["speed_dependent_bearings"] = True
    assert build(d).stations.speed_dependence is None  # explicit bearings do not vary


def test_critical_speeds_are_fixed_points_of_the_constant_coefficient_model(varying):
    # At a critical speed Nc of the speed-dependent rotor, the rotor with its coefficients frozen at
    # Nc has a critical at Nc. Tolerance: the coefficient table is linear between 250 rpm steps,
    # and the film term (~speed^0.7) bends by about 1e-4 of k_t across a step.
    criticals = model.critical_speeds_rpm(build(varying))
    assert criticals.size == 2
    for nc in criticals:
        frozen = build_rotor(parse_rotor_file(rotor_dict("air_blower")), coefficient_speed_rpm=float(nc))
        nearest = model.critical_speeds_rpm(frozen)
        assert np.min(np.abs(nearest - nc)) / nc < 2e-5


def test_film_softens_the_bearings_with_speed(varying):
    table = build(varying).stations.speed_dependence
    assert np.all(np.diff(table.k_t_n_m, axis=1) < 0)
    frozen_at_working = build(rotor_dict("air_blower"))
    w = rpm_to_rad_s(6000.0)
    for j, station in enumerate(table.stations):
        assert np.interp(w, table.omega_rad_s, table.k_t_n_m[j]) == pytest.approx(frozen_at_working.stations.k_t_n_m[station], rel=1e-4)


def test_matrix_path_equals_elementwise_path_with_speed_dependence(varying):
    st = build(varying).stations
    for speed in (1234.0, 5000.0):
        w = rpm_to_rad_s(speed)
        t = overall_matrix(st, w)
        prop = propagate(st, np.array([w]), np.eye(4))
        np.testing.assert_allclose(prop.end[:, 0, :], t, rtol=1e-12, atol=1e-12 * np.abs(t).max())
