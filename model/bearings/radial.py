"""Radial stiffness of a tapered roller bearing (paper Eq. 8) with its elastohydrodynamic film term.

Eq. 8 is the derivative of the load-deflection law

    delta(F) = n F + m F ln F - C F^-0.13                                     [m], F in N,

    K_t = dF/d delta = 1 / (n + m + m ln F + 0.13 C F^-1.13)                 [N/m].

``n F + m F ln F`` is the elastic approach (Eq. 5's line-contact law summed over the loaded rollers
by the Stribeck maximum roller load); ``-C F^-0.13`` is the lubricant film: the film at the most
loaded roller thins as the load grows, by Dowson and Higginson's load exponent -0.13, and the cone
moves towards the cup by as much.

m and n (paper nomenclature), read with these symbol meanings:
- the paper's ``alpha`` in m and n is the *cone* (inner raceway) contact angle, ``alpha_cone =
  alpha - 2 beta`` with our ``alpha`` the cup angle: the nomenclature pairs ``alpha`` with the
  convex-convex curvature sum ``A1 + A2`` (the cone) and ``alpha + 2 beta`` with the convex-concave
  ``A1 A3 / (A3 - A1)`` (the cup), and ``alpha + beta`` is the roller axis. ``A1 D1 = D1 / (2 cos
  beta)`` is the roller's transverse radius, ``A2 D1`` and ``A3 D1`` the cone and cup raceway
  radii of an on-apex bearing;
- ``D1`` is the mean roller diameter, ``l`` the effective roller length, ``E' = E / (1 - nu^2)``;
- 2.60 = 4.08 x 2 / pi: Stribeck's 4.08 times the line-contact compliance 2 / (pi E').
The first (cone) term has the form of Johnson's line-contact approach (see :mod:`.hertz`) and is
dimensionally consistent. The second (cup) term is not as printed: the argument of its logarithm,
``D1 A1 A3 / (2 Z l E' (A3 - A1) cos(alpha + beta))``, has units m^2/N, so its value depends on
the unit system. It is evaluated in SI (m, N, Pa), where the cup term is of the size Hertz theory
gives; in the paper's N-mm-MPa it collapses to about zero at a few kN. This is a defect of the
printed formula; :func:`eq8_coefficients` reproduces it as printed and the tests compare the result
with Palmgren's formula and with the slice model, not with itself.

Film coefficient C (Dowson-Higginson, standards.md): for each contact k (cone, cup),
``h_k = 2.65 (eta0 u)^0.70 alpha_p^0.54 R_k^0.43 E'^-0.03 (w / l)^-0.13`` with ``R_k`` the
effective radius of the contact in the rolling direction, ``u`` the mean entrainment speed and
``w`` the load of the most loaded roller, ``w = 4.08 F / (Z cos alpha)`` (Stribeck, standards.md).
Both films lie along the contact normal; the radial displacement that closes them is
``(h_cone + h_cup) / cos(alpha)``, so ``C F^-0.13 = (h_cone + h_cup) / cos(alpha)`` and

    C = 2.65 (eta0 u)^0.70 alpha_p^0.54 E'^-0.03 (4.08 / (Z l cos alpha))^-0.13
        (R_cone^0.43 + R_cup^0.43) / cos(alpha)                              [m N^0.13].

Entrainment speed (pure rolling, inner ring rotating, on-apex): ``u = omega d_m (1 - gamma^2) / 4``,
``gamma = D_w cos(alpha - beta) / d_m`` (Harris & Kotzalas, Rolling Bearing Analysis).
"""

from __future__ import annotations

import math

from ..errors import BearingModelError
from ..units import rpm_to_rad_s
from .geometry import TaperedRollerGeometry

STRIBECK_LINE_CONTACT = 4.08  # Q_max Z cos(alpha) / F_r, line contact, zero clearance (standards.md)
FILM_LOAD_EXPONENT = 0.13  # Dowson-Higginson W'^-0.13 (standards.md)
DOWSON_HIGGINSON_CONSTANT = 2.65
DOWSON_HIGGINSON_SPEED_EXPONENT = 0.70
DOWSON_HIGGINSON_MATERIAL_EXPONENT = 0.54
# Palmgren, one roller-raceway contact, steel: delta [mm] = 3.84e-5 Q^0.9 / l^0.8 (standards.md);
# its zero-clearance radial stiffness K_r [N/mm] = 4.08e3 Z^0.9 l^0.8 F^0.1 cos^1.9(alpha).
PALMGREN_STIFFNESS_N_MM = 4.08e3

# Paper nomenclature constants of m and n.
_EQ8_CONE_FACTOR = 2.60
_EQ8_CUP_FACTOR = 8.16
_EQ8_CONE_OFFSET = 0.58
_EQ8_CUP_OFFSET = 0.51


def _paper_a(angle_rad: float) -> float:
    """The nomenclature's 1/2 (1 + tan x tan 2x) / (cos x + sin x tan 2x) (= 1 / (2 cos x))."""
    return 0.5 * (1.0 + math.tan(angle_rad) * math.tan(2.0 * angle_rad)) / (
        math.cos(angle_rad) + math.sin(angle_rad) * math.tan(2.0 * angle_rad)
    )


def eq8_coefficients(geometry: TaperedRollerGeometry) -> tuple[float, float]:
    """m [m/N] and n [m/N] of Eq. 8 from the paper's nomenclature, evaluated in SI units.

    Symbol mapping in the module docstring (paper alpha = cone angle alpha - 2 beta).
    """
    beta = geometry.half_cone_angle_rad
    alpha_p = geometry.cone_contact_angle_rad
    z, length, e_reduced = geometry.roller_count, geometry.roller_length_m, geometry.reduced_modulus_pa
    d1 = geometry.roller_mean_diameter_m
    a1 = _paper_a(beta)
    a2 = _paper_a(alpha_p) * math.sin(alpha_p) / math.sin(beta)
    a3 = _paper_a(alpha_p + 2.0 * beta) * math.sin(alpha_p + 2.0 * beta) / math.sin(beta)
    cone = _EQ8_CONE_FACTOR * math.cos(alpha_p + beta) / (z * length * e_reduced * math.cos(alpha_p))
    cup = _EQ8_CUP_FACTOR * math.cos(alpha_p + beta) / (z * length * e_reduced * math.cos(alpha_p + 2.0 * beta))
    m = -cone - cup
    cone_log = math.log(d1 * z * length * e_reduced * (a1 + a2) * math.cos(alpha_p) / 2.0)
    cup_log = 0.5 * math.log(d1 * a1 * a3 / (2.0 * z * length * e_reduced * (a3 - a1) * math.cos(alpha_p + beta)))
    n = cone * (cone_log + _EQ8_CONE_OFFSET) - cup * (cup_log + _EQ8_CUP_OFFSET)
    return m, n


def entrainment_speed_m_s(geometry: TaperedRollerGeometry, speed_rpm: float) -> float:
    """Mean entrainment (rolling) speed u [m/s] at both contacts, inner ring at speed_rpm [rpm]."""
    gamma = geometry.roller_mean_diameter_m * math.cos(geometry.roller_axis_angle_rad) / geometry.pitch_diameter_m
    return abs(rpm_to_rad_s(speed_rpm)) * geometry.pitch_diameter_m * (1.0 - gamma**2) / 4.0


def contact_effective_radii_m(geometry: TaperedRollerGeometry) -> tuple[float, float]:
    """Effective radii R of the cone (convex-convex) and cup (convex-concave) contacts [m]."""
    roller, cone, cup = geometry.curvature_radii_m()
    return roller * cone / (roller + cone), roller * cup / (cup - roller)


def film_coefficient_m_n013(geometry: TaperedRollerGeometry, speed_rpm: float) -> float:
    """C of Eq. 8 [m N^0.13] from Dowson-Higginson (module docstring); 0 at standstill."""
    u = entrainment_speed_m_s(geometry, speed_rpm)
    if u == 0.0:
        return 0.0
    e_reduced = geometry.reduced_modulus_pa
    cos_alpha = math.cos(geometry.contact_angle_rad)
    radius_cone, radius_cup = contact_effective_radii_m(geometry)
    load_per_length_per_newton = STRIBECK_LINE_CONTACT / (geometry.roller_count * geometry.roller_length_m * cos_alpha)
    return (
        DOWSON_HIGGINSON_CONSTANT
        * (geometry.viscosity_pa_s * u) ** DOWSON_HIGGINSON_SPEED_EXPONENT
        * geometry.pressure_viscosity_coefficient_1_pa**DOWSON_HIGGINSON_MATERIAL_EXPONENT
        * e_reduced**-0.03
        * load_per_length_per_newton**-FILM_LOAD_EXPONENT
        * (radius_cone**0.43 + radius_cup**0.43)
        / cos_alpha
    )


def film_thickness_m(geometry: TaperedRollerGeometry, radial_load_n: float, speed_rpm: float) -> tuple[float, float]:
    """Dowson-Higginson minimum film at the most loaded roller, (cone, cup) [m]."""
    u = entrainment_speed_m_s(geometry, speed_rpm)
    e_reduced = geometry.reduced_modulus_pa
    cos_alpha = math.cos(geometry.contact_angle_rad)
    load_per_length = STRIBECK_LINE_CONTACT * radial_load_n / (geometry.roller_count * geometry.roller_length_m * cos_alpha)
    common = (
        DOWSON_HIGGINSON_CONSTANT
        * (geometry.viscosity_pa_s * u) ** DOWSON_HIGGINSON_SPEED_EXPONENT
        * geometry.pressure_viscosity_coefficient_1_pa**DOWSON_HIGGINSON_MATERIAL_EXPONENT
        * e_reduced**-0.03
        * load_per_length**-FILM_LOAD_EXPONENT
    )
    radius_cone, radius_cup = contact_effective_radii_m(geometry)
    return common * radius_cone**0.43, common * radius_cup**0.43


def load_deflection_m(radial_load_n, m: float, n: float, film_coefficient: float):
    """delta(F) = n F + m F ln F - C F^-0.13 [m]: the law Eq. 8 differentiates (F [N] > 0)."""
    return n * radial_load_n + m * radial_load_n * math.log(radial_load_n) - film_coefficient * radial_load_n**-FILM_LOAD_EXPONENT


def elastic_compliance_m_n(radial_load_n: float, m: float, n: float) -> float:
    """n + m + m ln F [m/N]: the rolling-contact part of Eq. 8's denominator."""
    return n + m + m * math.log(radial_load_n)


def film_compliance_m_n(radial_load_n: float, film_coefficient: float) -> float:
    """0.13 C F^-1.13 [m/N]: the lubricant-film part of Eq. 8's denominator."""
    return FILM_LOAD_EXPONENT * film_coefficient * radial_load_n ** (-1.0 - FILM_LOAD_EXPONENT)


def radial_stiffness_n_m(radial_load_n: float, m: float, n: float, film_coefficient: float) -> float:
    """Eq. 8: K_t = 1 / (n + m + m ln F + 0.13 C F^-1.13) [N/m] at radial load F [N]."""
    if not math.isfinite(radial_load_n) or radial_load_n <= 0.0:
        raise BearingModelError(f"radial_load_n = {radial_load_n!r}: Eq. 8 needs a positive radial load [N]")
    compliance = elastic_compliance_m_n(radial_load_n, m, n) + film_compliance_m_n(radial_load_n, film_coefficient)
    if compliance <= 0.0:
        raise BearingModelError(
            f"radial_load_n = {radial_load_n!r}: Eq. 8's compliance is {compliance!r} m/N (<= 0), the load is "
            "outside the range of the printed m, n coefficients"
        )
    return 1.0 / compliance


def palmgren_radial_stiffness_n_m(geometry: TaperedRollerGeometry, radial_load_n: float) -> float:
    """Palmgren's zero-clearance radial stiffness [N/m] (standards.md; a sanity bound only)."""
    length_mm = geometry.roller_length_m * 1e3
    return 1e3 * (
        PALMGREN_STIFFNESS_N_MM
        * geometry.roller_count**0.9
        * length_mm**0.8
        * radial_load_n**0.1
        * math.cos(geometry.contact_angle_rad) ** 1.9
    )
