"""The balanced-tree condensation of the dynamic stiffness (model/condensation.py): the scan's frequency
function and Sylvester's count, against the textbook beam element, the FE model's eigenvalues and the
Riccati determinant."""

import numpy as np
import pytest

import model
from model import condensation, fem, riccati
from model.tmm import frequency_determinant, frequency_function
from model.units import rpm_to_rad_s
from tests.riccati_rotors import many_support_rotor, twin_overhung_rotor
from tests.rotor_helpers import ROTORS, build, rotor_dict


def test_field_stiffness_is_the_euler_bernoulli_beam_element():
    # Przemieniecki (1968) / any FE text: EI/L^3 [[12, 6L, -12, 6L], [6L, 4L^2, -6L, 2L^2], ...] on
    # (Y1, theta1, Y2, theta2); built here from the transfer blocks, so the two conventions must agree
    L = np.array([0.05, 0.4, 1.3])
    ei = np.array([2.0e5, 1.7e6, 9.0e6])
    k_ll, k_lr, k_rr = condensation.field_stiffness(riccati.field_blocks(L, ei))
    for i in range(L.size):
        l, c = L[i], ei[i] / L[i] ** 3
        element = c * np.array([[12, 6 * l, -12, 6 * l], [6 * l, 4 * l * l, -6 * l, 2 * l * l],
                                [-12, -6 * l, 12, -6 * l], [6 * l, 2 * l * l, -6 * l, 4 * l * l]])
        ours = np.block([[k_ll[i], k_lr[i]], [k_lr[i].T, k_rr[i]]])
        np.testing.assert_allclose(ours, element, rtol=1e-12, atol=1e-12 * np.abs(element).max())


def _pedestal_rotor():
    d = rotor_dict("air_blower")
    for b in d["bearing"]:
        b.update(support_stiffness=5e8, support_mass=80.0, support_damping=2e4)
    return build(d).stations


@pytest.mark.parametrize("name", ["paper", "pedestals", "five stiff supports", "twin overhung"])
def test_count_is_the_fe_count_and_sign_is_the_riccati_sign(name):
    stations = {"paper": lambda: model.load_rotor(ROTORS / "air_blower.toml").stations, "pedestals": _pedestal_rotor,
                "five stiff supports": lambda: many_support_rotor(400), "twin overhung": lambda: twin_overhung_rotor(1e9)}[name]()
    w = rpm_to_rad_s(np.linspace(100.0, 30000.0, 301))
    fe = fem.natural_frequencies_rad_s(stations, w[-1])
    f, count = frequency_function(stations, w)
    # Sylvester's count: the number of the independent FE eigenvalues below each speed, exactly
    np.testing.assert_array_equal(count, np.searchsorted(fe, w))
    # the sign: the Riccati D's (the sign of Eq. 16), away from the roots, where both are above round-off
    far = np.min(np.abs(w[:, None] / fe[None, :] - 1.0), axis=1) > 1e-4
    assert far.sum() > 250
    np.testing.assert_array_equal(np.sign(f[far]), np.sign(frequency_determinant(stations, w[far])))
