"""Influence coefficients (model/influence.py) and the phase convention of the map (model/phase.py)."""

from __future__ import annotations

import numpy as np
import pytest

from model.influence import influence_coefficients
from model.response import plane_unbalance_columns
from model.phase import phase_lag_deg, phasor_from_lag, quantity_factor
from model.response import compute_response_map
from model.tmm import unbalance_response, unbalance_responses
from model.units import rpm_to_rad_s
from dataclasses import replace
from rotor_helpers import build, rotor_dict

SPEEDS_RPM = np.linspace(0.0, 8000.0, 161)


@pytest.fixture(scope="module")
def blower():
    return build(rotor_dict("air_blower"))


def test_all_planes_in_one_propagation_equal_one_plane_at_a_time(blower):
    """Superposition: the multi-column propagation gives, per plane, the one-column response of the
    existing solver with the unit unbalance put on that plane's station (round-off only: 1e-9)."""
    w = rpm_to_rad_s(SPEEDS_RPM)
    u = plane_unbalance_columns(blower)
    y_all, th_all = unbalance_responses(blower.stations, w, u)
    for j in range(u.shape[1]):
        one = replace(blower.stations, unbalance_kg_m=u[:, j])
        y, th = unbalance_response(one, w)
        np.testing.assert_allclose(y_all[:, :, j], y, rtol=1e-9, atol=1e-9 * np.abs(y).max())
        np.testing.assert_allclose(th_all[:, :, j], th, rtol=1e-9, atol=1e-9 * np.abs(th).max())
    # and a combination of planes is the sum of their responses (linearity)
    combo = u @ np.array([2.0 * np.exp(0.3j), 0.5 * np.exp(-2.0j)])
    y_combo, _ = unbalance_response(replace(blower.stations, unbalance_kg_m=combo), w)
    np.testing.assert_allclose(y_combo, y_all @ np.array([2.0 * np.exp(0.3j), 0.5 * np.exp(-2.0j)]),
                               rtol=1e-9, atol=1e-9 * np.abs(y_combo).max())


def test_coefficients_reproduce_the_reference_unbalance_response_of_the_map(blower):
    """The rotor file's [[unbalance]] (2.652e-3 kg m on the impeller at 0 deg) through the
    coefficients is the map's own prediction for every sensor, in its quantity."""
    ic = influence_coefficients(blower, SPEEDS_RPM)
    assert ic.coefficients.shape == (2, 2, SPEEDS_RPM.size)
    assert ic.plane_names == ("impeller", "pulley")
    rmap = compute_response_map(blower, SPEEDS_RPM)
    reading = ic.reading([2.652e-3, 0.0])
    for i, name in enumerate(ic.sensor_names):
        np.testing.assert_allclose(reading[i], rmap.sensor_phasor(name), rtol=1e-9, atol=1e-12)


def _with_sensors(angle_deg: float, theta_deg: float, quantities=("displacement", "velocity", "acceleration")):
    data = rotor_dict("air_blower")
    data["sensor"] = [{"name": f"{q}-{angle_deg:g}", "position": 0.687, "quantity": q, "angle_deg": angle_deg}
                      for q in quantities]
    data["unbalance"] = [{"disk": "impeller", "magnitude": 1e-3, "phase_deg": theta_deg}]
    return build(data)


@pytest.mark.parametrize("angle_deg,theta_deg", [(0.0, 0.0), (90.0, 30.0), (225.0, 300.0), (-45.0, 120.0)])
def test_phase_lag_far_below_the_first_critical_is_the_angle_from_heavy_spot_to_sensor(angle_deg, theta_deg):
    """Physics, not the formula: far below the first critical (300 rpm, 0.14 x 2165 rpm) the shaft
    bows toward the heavy spot in phase with it (|arg H| < 2 deg: the dynamic magnification
    1 / (1 - r^2) with r = 0.14 is real to within the light damping). A displacement probe at phi
    peaks when the heavy spot at theta has turned under it, (phi - theta) degrees after the notch
    passes the keyphasor; the accelerometer reads that + 180, a velocity sensor - 90."""
    rotor = _with_sensors(angle_deg, theta_deg)
    rmap = compute_response_map(rotor, np.array([250.0, 300.0, 350.0]))
    expected_disp = (angle_deg - theta_deg) % 360.0
    for name, offset in zip(rmap.sensor_names, (0.0, -90.0, 180.0)):
        lag = rmap.sensor_phase_lag_deg(name)[1]
        assert 0.0 <= lag < 360.0
        diff = (lag - (expected_disp + offset) + 180.0) % 360.0 - 180.0
        assert abs(diff) < 2.0, (name, lag, expected_disp + offset)


def test_lag_follows_mounting_and_heavy_spot_angles_at_every_speed():
    """At any speed, the lag is (phi - theta - arg H) mod 360 with H the zero-angle response: a
    sensor turned by phi lags by phi more, a heavy spot turned by theta leads by theta (the
    contract's closed form for circular forward whirl), for all three quantities."""
    base = compute_response_map(_with_sensors(0.0, 0.0), SPEEDS_RPM[1:])
    turned = compute_response_map(_with_sensors(70.0, 200.0), SPEEDS_RPM[1:])
    for a, b in zip(base.sensor_names, turned.sensor_names):
        np.testing.assert_allclose(np.abs(turned.sensor_phasor(b)), np.abs(base.sensor_phasor(a)), rtol=1e-12)
        diff = (turned.sensor_phase_lag_deg(b) - base.sensor_phase_lag_deg(a) - (70.0 - 200.0)) % 360.0
        np.testing.assert_allclose(np.minimum(diff, 360.0 - diff), 0.0, atol=1e-6)


def test_lag_and_phasor_are_inverse_and_quantities_differ_by_quarter_turns():
    lag = np.array([0.0, 10.0, 179.0, 181.0, 359.5])
    np.testing.assert_allclose(phase_lag_deg(phasor_from_lag(2.0, lag)), lag, atol=1e-9)
    w = rpm_to_rad_s(np.array([3000.0]))
    p = phasor_from_lag(1.0, 40.0)
    assert phase_lag_deg(p * quantity_factor("acceleration", w))[0] == pytest.approx(220.0)
    assert phase_lag_deg(p * quantity_factor("velocity", w))[0] == pytest.approx(310.0)
    with pytest.raises(ValueError, match="quantity"):
        quantity_factor("strain", w)


def test_balancing_planes_default_to_disks_and_follow_the_rotor_file():
    data = rotor_dict("air_blower")
    rotor = build(data)
    # default radius: rim of the thin disk of the same mass and polar inertia, sqrt(2 J_p / m)
    assert rotor.balancing_planes[0].radius_m == pytest.approx(np.sqrt(2 * 37.49 / 264.45))
    data["balancing_plane"] = [{"name": "rim", "disk": "impeller", "radius": 0.35},
                               {"position": 1.0}]
    rotor = build(data)
    names = [p.name for p in rotor.balancing_planes]
    assert names == ["rim", "plane@1"]
    assert rotor.balancing_planes[0].radius_m == 0.35
    assert rotor.balancing_planes[1].radius_m == pytest.approx(0.065)  # the 130 mm body's surface
    assert rotor.stations.position_m[rotor.balancing_planes[1].station] == pytest.approx(1.0)


@pytest.mark.parametrize("plane,match", [({"disk": "fan"}, "no such disk"), ({"position": 9.0}, "outside the shaft"),
                                         ({"disk": "impeller", "position": 0.6}, "exactly one"),
                                         ({"disk": "impeller", "radius": 0.0}, "radius")])
def test_bad_balancing_plane_is_a_named_error(plane, match):
    from model.errors import RotorFileError

    data = rotor_dict("air_blower")
    data["balancing_plane"] = [plane]
    with pytest.raises(RotorFileError, match=match):
        build(data)


def test_the_map_holds_the_influence_coefficients_and_keeps_them_through_a_file(blower, tmp_path):
    from model.response_map import ResponseMap

    rmap = compute_response_map(blower, SPEEDS_RPM)
    ic = influence_coefficients(blower, SPEEDS_RPM)
    assert rmap.plane_names == ic.plane_names
    np.testing.assert_allclose(rmap.influence, ic.coefficients, rtol=1e-12, atol=0)
    # plane mass shares: lever rule between the planes, overhung mass to the outer plane; they add up
    assert rmap.plane_masses_kg.sum() == pytest.approx(blower.total_mass_kg, rel=1e-12)
    assert np.all(rmap.plane_masses_kg > [264.45, 158.97])
    back = ResponseMap.load(rmap.save(tmp_path / "m.npz"))
    assert back.content_hash == rmap.content_hash and back.plane_names == rmap.plane_names
    np.testing.assert_array_equal(back.influence, rmap.influence)
    np.testing.assert_array_equal(back.plane_radii_m, rmap.plane_radii_m)


def test_plane_mass_shares_follow_the_lever_rule():
    """Two planes and a massless shaft with one disk between them: the static load shares."""
    from model.response import plane_mass_shares_kg

    data = rotor_dict("jeffcott")
    rotor = build(data)
    planes = rotor.balancing_planes
    assert len(planes) == 1
    assert plane_mass_shares_kg(rotor)[0] == pytest.approx(rotor.total_mass_kg)
    a, b = 0.2, 0.6  # m: the disk (all the mass, massless shaft) at 0.5 m carries 3/4 to B
    data["balancing_plane"] = [{"name": "A", "position": a}, {"name": "B", "position": b}]
    rotor = build(data)
    x = rotor.stations.position_m
    m = rotor.stations.mass_kg
    centre = float((m * x).sum() / m.sum())
    expected_b = m.sum() * (centre - a) / (b - a)  # moments about A
    shares = plane_mass_shares_kg(rotor)
    assert shares[1] == pytest.approx(expected_b, rel=1e-9) == pytest.approx(15.0)
    assert shares.sum() == pytest.approx(m.sum())
