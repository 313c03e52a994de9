"""The TMM critical speeds against an independent FE model (beam elements, scipy.linalg.eigh)."""

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import model
from model.fem import natural_frequencies_rad_s
from tests.rotor_helpers import ROTORS, build, rotor_dict


def assert_same_modes(rotor, lo_rpm, hi_rpm):
    tmm = model.critical_speeds_rad_s(rotor, (lo_rpm, hi_rpm))
    fem = natural_frequencies_rad_s(rotor.stations)
    lo, hi = model.rpm_to_rad_s(lo_rpm), model.rpm_to_rad_s(hi_rpm)
    fem = fem[(fem > lo) & (fem < hi)]
    assert tmm.size == fem.size, f"TMM found {model.rad_s_to_rpm(tmm)} rpm, FEM {model.rad_s_to_rpm(fem)} rpm"
    # 2e-6: each float64 method carries up to ~7e-7 of round-off on the generator's worst rotors
    # (a 1 kg tip disk on a thin overhang, bearings at the 1e7 N/m floor: TMM 1919.20382, FE
    # 1919.20145 rpm against 1919.20279 from a 40-digit eigensolution of the same FE matrices),
    # so their difference reaches ~1.2e-6; the reference rotor agrees to 3e-11.
    np.testing.assert_allclose(tmm, fem, rtol=2e-6)


def test_reference_rotor_tmm_equals_fem():
    rotor = model.load_rotor(ROTORS / "air_blower.toml")
    assert_same_modes(rotor, *rotor.speed_range_rpm)
    assert_same_modes(rotor, 100.0, 20000.0)


@st.composite
def random_rotor(draw):
    # Elements no shorter than their diameter (where Euler-Bernoulli holds at all) and bearings no
    # softer than 1e7 N/m keep cond(K) below ~1e9, so that both float64 solvers resolve the
    # frequencies to better than 1e-7; beyond that the comparison measures round-off, not the method
    # (seen: cond(K) 3e11 gave eigh errors of 3e-6 against a 40-digit root of the same FE model).
    n_seg = draw(st.integers(2, 5))
    segments = []
    for _ in range(n_seg):
        diameter = draw(st.floats(0.04, 0.16))
        length = draw(st.floats(max(0.1, diameter), 0.6))
        segments.append(
            {"length": length, "outer_diameter": diameter, "elements": draw(st.integers(1, max(1, int(length / diameter))))}
        )
    length = sum(s["length"] for s in segments)
    frac = st.floats(0.0, 1.0)
    # positions on a 5 mm grid, as on a drawing; closer features merge into one station anyway
    def place(fraction):
        return min(round(fraction * length / 0.005), int(length / 0.005)) * 0.005
    bearings = []
    # two bearings at least 10 % of the shaft apart: two at one point would leave a pivot mechanism
    # (a zero-frequency mode) whose conditioning, not the method, limits both float64 solvers
    fractions = [draw(st.floats(0.0, 0.45)), draw(st.floats(0.55, 1.0))] + draw(st.lists(frac, max_size=1))
    for i, x in enumerate(sorted(fractions)):
        bearings.append(
            {
                "name": f"B{i}",
                "position": place(x),
                "radial_stiffness": 10 ** draw(st.floats(7.0, 9.5)),
                "bending_stiffness": draw(st.sampled_from([0.0, 6.38e4, 1e6])),
            }
        )
    disks = [
        {
            "name": f"D{i}",
            "position": place(draw(frac)),
            "mass": draw(st.floats(1.0, 300.0)),
            "diametral_inertia": draw(st.floats(0.0, 20.0)),
        }
        for i in range(draw(st.integers(0, 3)))
    ]
    return {
        "rotor": {"name": "random", "working_speed_rpm": 1000.0, "speed_range_rpm": [0.0, 30000.0]},
        "segment": segments,
        "disk": disks,
        "bearing": bearings,
    }


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(random_rotor())
def test_random_rotors_tmm_equals_fem(data):
    rotor = build(data)
    assert_same_modes(rotor, 60.0, 30000.0)


def test_vectorized_root_polish_equals_brentq():
    rotor = model.load_rotor(ROTORS / "air_blower.toml")
    fast = model.critical_speeds_rad_s(rotor, (100.0, 20000.0))
    reference = model.critical_speeds_rad_s(rotor, (100.0, 20000.0), polish="brentq")
    np.testing.assert_allclose(fast, reference, rtol=1e-12)


def test_gyroscopic_reference_rotor_tmm_equals_fem():
    # negative effective rotary inertia (J_d - J_p) makes M indefinite: the FE side must not
    # condense those DOFs as massless
    data = rotor_dict("air_blower")
    data["rotor"]["gyroscopic"] = True
    rotor = build(data)
    assert np.any(rotor.stations.inertia_kg_m2 < 0)
    assert_same_modes(rotor, 100.0, 20000.0)
