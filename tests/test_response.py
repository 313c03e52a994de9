"""Unbalance response and the response map: linearity, SDOF amplification factor, file round trip."""

import numpy as np
import pytest

import model
from model.api684 import amplification_factor, required_separation_margin_pct
from model.response import resonance_peak, station_response
from model.response_map import ResponseMap
from model.errors import ResponseMapError
from tests.rotor_helpers import ROTORS, build, rotor_dict


@pytest.fixture(scope="module")
def blower():
    return model.load_rotor(ROTORS / "air_blower.toml")


@pytest.fixture(scope="module")
def blower_map(blower):
    return model.compute_response_map(blower)


def test_response_is_linear_in_unbalance():
    d = rotor_dict("air_blower")
    one = build(d)
    d["unbalance"][0]["magnitude"] *= 2
    two = build(d)
    speeds = np.linspace(100.0, 8000.0, 300)
    np.testing.assert_allclose(station_response(two, speeds), 2 * station_response(one, speeds), rtol=1e-12)


def test_unbalance_phase_rotates_the_response():
    d = rotor_dict("air_blower")
    base = station_response(build(d), [3000.0])
    d["unbalance"][0]["phase_deg"] = 90.0
    np.testing.assert_allclose(station_response(build(d), [3000.0]), 1j * base, rtol=1e-12, atol=1e-20)


def test_sdof_amplification_factor_matches_damping_ratio():
    # Jeffcott rotor with damping ratio zeta: |X| = (U/m) r^2 / sqrt((1 - r^2)^2 + (2 zeta r)^2), r = W/Wn;
    # its half-power points, measured on that closed form, against the TMM's; and AF ~ 1/(2 zeta)
    d = rotor_dict("jeffcott")
    rotor = build(d)
    k = 1.0 / (1.0 / (48 * 2e11 * np.pi / 64 * 0.05**4) + 1 / 2e15)
    m = 20.0
    zeta = 0.01
    d["disk"][0]["damping"] = 2 * zeta * np.sqrt(k * m)
    rotor = build(d)
    nc = model.critical_speeds_rpm(rotor)[0]
    af, n1, n2, _ = resonance_peak(rotor, nc)
    z = zeta
    # peak of the W^2-forced response sits at r = 1/sqrt(1 - 2 zeta^2)
    peak = nc / np.sqrt(1 - 2 * z**2)
    # the half-power level is measured against the peak: solve it numerically from the closed form
    r = np.linspace(0.9, 1.1, 400001)
    amp = r**2 / np.sqrt((1 - r**2) ** 2 + (2 * z * r) ** 2)
    af_exact, n1_exact, n2_exact, _ = amplification_factor(r * nc, amp, peak)
    assert af == pytest.approx(af_exact, rel=1e-3)
    assert n1 == pytest.approx(n1_exact, rel=1e-5)
    assert n2 == pytest.approx(n2_exact, rel=1e-5)
    assert af == pytest.approx(1 / (2 * zeta), rel=0.02)


def test_reference_map_peaks_sit_at_the_critical_speeds(blower, blower_map):
    assert blower_map.critical_speeds_rpm.size == 2
    assert np.all(blower_map.amplification_factors > 2.5)
    for (n1, n2), nc in zip(blower_map.half_power_speeds_rpm, blower_map.critical_speeds_rpm):
        assert n1 < nc < n2
        # the response of the station that moves most peaks inside the half-power band, near Nc
        _, _, _, station = resonance_peak(blower, nc)
        grid = np.linspace(0.7 * nc, 1.3 * nc, 6001)
        amp = np.abs(station_response(blower, grid)[station])
        assert n1 < grid[np.argmax(amp)] < n2
        assert np.interp(n1, grid, amp) == pytest.approx(amp.max() / np.sqrt(2), rel=1e-3)


def test_map_acceleration_is_w2_times_displacement(blower_map):
    w = model.rpm_to_rad_s(blower_map.speed_rpm)
    np.testing.assert_allclose(np.abs(blower_map.acceleration_m_s2), w**2 * np.abs(blower_map.displacement_m))
    i = blower_map.sensor_index("DE-accel")
    s = blower_map.speed_rpm[5000]
    assert blower_map.predict_acceleration_m_s2("DE-accel", s) == pytest.approx(abs(blower_map.acceleration_m_s2[i, 5000]))
    assert blower_map.predict_acceleration_m_s2("DE-accel", s, scale=3.0) == pytest.approx(3 * abs(blower_map.acceleration_m_s2[i, 5000]))
    assert np.isnan(blower_map.predict_acceleration_m_s2("DE-accel", 9000.0))


def test_map_round_trips_through_its_file(tmp_path, blower_map):
    path = blower_map.save(tmp_path / "blower.npz")
    back = ResponseMap.load(path)
    assert back.content_hash == blower_map.content_hash
    np.testing.assert_array_equal(back.displacement_m, blower_map.displacement_m)
    np.testing.assert_array_equal(back.speed_rpm, blower_map.speed_rpm)
    assert back.sensor_names == blower_map.sensor_names
    assert back.asset == "air-blower"


def test_map_hash_detects_changed_content(tmp_path, blower_map):
    d = rotor_dict("air_blower")
    d["unbalance"][0]["magnitude"] *= 1.001
    other = model.compute_response_map(build(d))
    assert other.content_hash != blower_map.content_hash
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a map")
    with pytest.raises(ResponseMapError, match="bad.npz"):
        ResponseMap.load(bad)


def test_required_separation_margin_api684():
    assert required_separation_margin_pct(2.0, True) == 0.0
    assert required_separation_margin_pct(3.5, True) == pytest.approx(17 * (1 - 1 / 2.0))
    assert required_separation_margin_pct(50.0, True) == 16.0
    assert required_separation_margin_pct(3.5, False) == pytest.approx(10 + 17 * 0.5)
    assert required_separation_margin_pct(50.0, False) == 26.0


def test_separation_band_uses_each_sides_api684_formula():
    from model.api684 import separation_band_rpm

    af, nc = 9.5, 2000.0
    low, high = separation_band_rpm(nc, af)
    # above Nc the critical is below the operating speed: 100 (N - Nc) / N = SM_below at the upper edge
    assert 100 * (high - nc) / high == pytest.approx(required_separation_margin_pct(af, True))
    # below Nc it is above the operating speed: 100 (Nc - N) / N = SM_above at the lower edge
    assert 100 * (nc - low) / low == pytest.approx(required_separation_margin_pct(af, False))
    assert required_separation_margin_pct(af, False) == pytest.approx(10 + 17 * (1 - 1 / 8.0))
    assert separation_band_rpm(nc, 2.0) == (nc, nc)
