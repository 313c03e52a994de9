"""Bearings on flexible pedestals (``support_stiffness``, ``support_mass``, ``support_damping``) and
housing-mounted sensors: closed forms, the FE model with the pedestal DOFs kept, bad files."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import model
from model.errors import RotorFileError
from tests.rotor_helpers import build, rotor_dict
from tests.test_fem_crosscheck import assert_same_modes, random_rotor

EI = 2.0e11 * np.pi / 64 * 0.05**4
K_SHAFT = 48 * EI  # L = 1 m
M_DISK = 20.0


def jeffcott_on_pedestals(k_b, k_s, m_s, c_s=0.0, c_disk=0.0, housing=False):
    d = rotor_dict("jeffcott")
    d["disk"][0]["damping"] = c_disk
    for b in d["bearing"]:
        b.update(radial_stiffness=k_b, support_stiffness=k_s, support_mass=m_s, support_damping=c_s)
    if housing:
        d["sensor"] = [{"name": "A-housing", "position": 0.0, "location": "housing"},
                       {"name": "A-journal", "position": 0.0}, {"name": "disk", "position": 0.5}]
    return build(d)


def test_jeffcott_on_pedestals_three_closed_form_modes():
    # symmetric modes: disk m on k1 = (1/k_shaft + 1/(2 k_b))^-1 to the two pedestals (2 m_s) on 2 k_s;
    # antisymmetric mode: the massless shaft rocks freely about the disk, each pedestal alone on k_s
    k_b, k_s, m_s = 4.0e6, 2.5e6, 15.0
    k1 = 1 / (1 / K_SHAFT + 1 / (2 * k_b))
    K = np.array([[k1, -k1], [-k1, k1 + 2 * k_s]])
    M = np.diag([M_DISK, 2 * m_s])
    from scipy.linalg import eigh

    expected = np.sort(np.concatenate([np.sqrt(eigh(K, M, eigvals_only=True)), [np.sqrt(k_s / m_s)]]))
    w = model.critical_speeds_rad_s(jeffcott_on_pedestals(k_b, k_s, m_s))
    np.testing.assert_allclose(w, expected, rtol=1e-6)


def test_damped_jeffcott_on_massless_pedestals_housing_response():
    k_b, k_s, c_s, c_disk = 4.0e6, 2.5e6, 800.0, 30.0
    rotor = jeffcott_on_pedestals(k_b, k_s, 0.0, c_s, c_disk, housing=True)
    speeds = np.array([1500.0, 2500.0, 3200.0, 6000.0])
    rmap = model.compute_response_map(rotor, speeds)
    w = model.rpm_to_rad_s(speeds)
    z_b, z_s = k_b + 0j * w, k_s + 1j * w * c_s
    z_eq = z_b * z_s / (z_b + z_s)  # one support
    k_eff = 1 / (1 / K_SHAFT + 1 / (2 * z_eq))  # shaft in series with the two supports in parallel
    x_disk = rotor.reference_unbalance_kg_m * w**2 / (k_eff - M_DISK * w**2 + 1j * w * c_disk)
    y_journal = k_eff * x_disk / 2 / z_eq  # each support carries half the shaft force
    y_housing = z_b / (z_b + z_s) * y_journal
    np.testing.assert_allclose(rmap.displacement_m[rmap.sensor_index("disk")], x_disk, rtol=1e-9)
    np.testing.assert_allclose(rmap.displacement_m[rmap.sensor_index("A-journal")], y_journal, rtol=1e-9)
    np.testing.assert_allclose(rmap.displacement_m[rmap.sensor_index("A-housing")], y_housing, rtol=1e-9)
    # each support transmits half the shaft force
    from model.response import bearing_dynamic_force_n

    forces = bearing_dynamic_force_n(rotor, speeds)
    for name in ("A", "B"):
        np.testing.assert_allclose(forces[name], np.abs(k_eff * x_disk / 2), rtol=1e-9)


def test_reference_rotor_on_pedestals_tmm_equals_fem():
    d = rotor_dict("air_blower")
    for b in d["bearing"]:
        b.update(support_stiffness=5e8, support_mass=80.0, support_damping=2e4)
    rotor = build(d)
    assert_same_modes(rotor, 50.0, 30000.0)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(random_rotor(), st.data())
def test_random_rotors_on_pedestals_tmm_equals_fem(data, draw):
    # the pedestal masses put poles into the condensed determinant; none may show up as a root
    positions = [round(b["position"], 3) for b in data["bearing"]]
    for b, x in zip(data["bearing"], positions):
        if positions.count(x) > 1:  # a pedestal carries one bearing (a shared station is refused)
            continue
        b.update(support_stiffness=10 ** draw.draw(st.floats(7.0, 9.5)), support_mass=draw.draw(st.one_of(st.just(0.0), st.floats(1.0, 200.0))))
    assert_same_modes(build(data), 60.0, 30000.0)


def test_pedestal_file_errors(tmp_path):
    from tests.test_rotor_file import write

    d = rotor_dict("air_blower")
    d["sensor"][0]["location"] = "housing"
    path = write(tmp_path, d)
    with pytest.raises(RotorFileError, match=r"\[\[sensor\]\] #1 \('NDE-accel'\) key 'location' = 'housing': no bearing with support_stiffness"):
        model.load_rotor(path)
    d = rotor_dict("air_blower")
    d["bearing"][1]["support_mass"] = 50.0
    with pytest.raises(RotorFileError, match=r"\[\[bearing\]\] #2 \('DE'\).*support_mass need support_stiffness"):
        model.load_rotor(write(tmp_path, d, "b.toml"))
    d = rotor_dict("jeffcott")
    d["bearing"][1]["support_stiffness"] = 5e8
    d["bearing"].append({"name": "B2", "position": d["bearing"][1]["position"], "radial_stiffness": 1e9})
    with pytest.raises(RotorFileError, match="another bearing shares its station"):
        model.load_rotor(write(tmp_path, d, "c.toml"))
