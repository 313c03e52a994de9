"""Torsional natural frequencies (model.torsion) against closed forms, and the reference rotor's."""

from __future__ import annotations

import math

import numpy as np
import pytest

from model.rotor import build_rotor
from model.rotor_file import load_rotor_file
from model.torsion import rotor_torsion_rpm, shear_modulus_pa, torsional_natural_frequencies_rad_s
from rotor_helpers import ROTORS


def test_two_disks_on_a_massless_shaft_match_the_closed_form():
    # omega^2 = k (J1 + J2) / (J1 J2), k = G J / L; the shaft has interior massless nodes (condensed)
    j1, j2, gj, length = 37.49, 3.27, 3.2e5, 1.1
    n_el = 7
    omega = torsional_natural_frequencies_rad_s(np.full(n_el, length / n_el), np.full(n_el, gj), np.zeros(n_el),
                                                np.r_[j1, np.zeros(n_el - 1), j2])
    k = gj / length
    assert omega.size == 1
    assert omega[0] == pytest.approx(math.sqrt(k * (j1 + j2) / (j1 * j2)), rel=1e-12)


def test_uniform_free_free_shaft_matches_n_pi_over_l_sqrt_g_over_rho():
    e, nu, rho, length, d = 2.06e11, 0.3, 7850.0, 1.2, 0.1
    g = shear_modulus_pa(e, nu)
    assert g == pytest.approx(e / 2.6)
    polar = math.pi * d**4 / 32
    n_el = 200
    omega = torsional_natural_frequencies_rad_s(np.full(n_el, length / n_el), np.full(n_el, g * polar),
                                                np.full(n_el, rho * polar), np.zeros(n_el + 1))
    exact = np.arange(1, 4) * math.pi / length * math.sqrt(g / rho)
    np.testing.assert_allclose(omega[:3], exact, rtol=1e-4)


def test_reference_rotor_first_torsional_mode_is_about_4530_rpm_not_4700():
    rf = load_rotor_file(ROTORS / "air_blower.toml")
    rotor = build_rotor(rf)
    first = rotor_torsion_rpm(rf, rotor.stations.position_m, n_modes=1)[0]
    assert first == pytest.approx(4532, abs=5)
    # mesh-converged: a 4x finer mesh moves it by less than 0.1 %
    fine = np.unique(np.concatenate([rotor.stations.position_m,
                                     np.linspace(0.0, rotor.shaft_length_m, 4 * rotor.stations.position_m.size)]))
    assert rotor_torsion_rpm(rf, fine, n_modes=1)[0] == pytest.approx(first, rel=1e-3)


def test_mismatched_arrays_are_refused():
    with pytest.raises(ValueError, match="node inertias"):
        torsional_natural_frequencies_rad_s([1.0], [1.0], [1.0], [1.0])
