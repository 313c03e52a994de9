"""Line-contact load-deflection law of a tapered roller between cone and cup (paper Eq. 5).

Eq. 5 writes the elastic approach of a roller slice as ``delta = A q + B q ln q`` with ``q`` the load
per unit length of generatrix [N/m]. A and B follow from the two-dimensional Hertz contact: the
approach of two elastic cylinders pressed together by ``q`` (Johnson, Contact Mechanics, eq. 4.45;
standards.md, "Rolling bearing formulas") is

    delta = q c1 (2 ln(4 R1 / a) - 1) + q c2 (2 ln(4 R2 / a) - 1),
    c_i = (1 - nu_i^2) / (pi E_i),  a^2 = 4 q R / (pi E*),  1/R = 1/R1 + 1/R2,  E* = E' / 2.

For rollers and rings of one steel (c1 = c2 = 1 / (pi E')) this is exactly the Eq. 5 form with

    A_contact = (2 / (pi E')) (ln(2 pi E' R1 R2 / R) - 1),   B_contact = -2 / (pi E'),

where ``R1 R2 / R = R1 + R2`` for the convex cone raceway and ``R3 - R1`` for the concave cup
raceway (its radius enters Johnson's per-body term by magnitude: that term only sets the depth
datum of the displacement, so the approximation is logarithmic). The roller carries the same ``q``
at both raceways (the roller axis is only ``beta`` away from either contact normal, so the two
normal loads differ by ``1 - cos 2 beta``, under 0.2 % for the 30218), and the two approaches add:
``A = A_cone + A_cup``, ``B = -4 / (pi E')``. Note the sign: the paper's ``B`` is negative.

Units: ``q`` in N/m inside the logarithm (SI throughout), ``A`` and ``B`` in m^2/N, ``delta`` in m.

The law is increasing (the physical branch) for ``q < q* = exp(-A/B - 1)``; for steel rollers
``q*`` is of order 1e10 N/m, three to four orders of magnitude above any rated load.
Inversion: ``q = 0`` where ``delta <= 0`` (Eq. 1's condition); elsewhere Newton-Raphson on
``h(u) = e^u (A + B u) - delta`` with ``u = ln q``. On the physical branch ``h`` is increasing and
convex, so Newton started above the root descends monotonically onto it. The start is an upper
bound: ``delta / |B|`` bounds the root (the chord to ``q*``), and the fixed-point map
``q -> delta / (A + B ln q)`` keeps an upper bound an upper bound while closing on the root.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import BearingModelError
from .geometry import TaperedRollerGeometry

NEWTON_STEP_TOLERANCE = 1e-13  # |d ln q|: relative change of q at which the inversion stops
NEWTON_MAX_ITERATIONS = 60
_FIXED_POINT_STARTS = 2
_TINY_APPROACH_M = 1e-300  # stands in for delta <= 0 so the vectorised loop needs no masks


def contact_coefficients(reduced_modulus_pa: float, roller_radius_m: float, raceway_radius_m: float, concave: bool) -> tuple[float, float]:
    """A [m^2/N] and B [m^2/N] of one roller-raceway line contact (Johnson eq. 4.45).

    Parameters
    ----------
    reduced_modulus_pa : E' = E / (1 - nu^2) [Pa].
    roller_radius_m, raceway_radius_m : transverse radii of curvature [m] (magnitudes).
    concave : True for the cup (outer raceway), which wraps round the roller.
    """
    radius_product_over_effective = (raceway_radius_m - roller_radius_m) if concave else (raceway_radius_m + roller_radius_m)
    if radius_product_over_effective <= 0.0:
        raise BearingModelError(
            f"raceway radius {raceway_radius_m!r} m does not enclose roller radius {roller_radius_m!r} m"
        )
    compliance = 2.0 / (math.pi * reduced_modulus_pa)
    a = compliance * (math.log(2.0 * math.pi * reduced_modulus_pa * radius_product_over_effective) - 1.0)
    return a, -compliance


def line_contact_coefficients(geometry: TaperedRollerGeometry) -> tuple[float, float]:
    """A [m^2/N] and B [m^2/N] of Eq. 5 for a roller between cone and cup (sum of both contacts)."""
    roller, cone, cup = geometry.curvature_radii_m()
    e_reduced = geometry.reduced_modulus_pa
    a_cone, b_cone = contact_coefficients(e_reduced, roller, cone, concave=False)
    a_cup, b_cup = contact_coefficients(e_reduced, roller, cup, concave=True)
    return a_cone + a_cup, b_cone + b_cup


def approach_m(load_per_length_n_m, a_m2_n: float, b_m2_n: float):
    """Eq. 5 forward: slice approach delta [m] from load per length q [N/m] (q = 0 gives 0)."""
    q = np.asarray(load_per_length_n_m, dtype=float)
    safe = np.where(q > 0.0, q, 1.0)
    return np.where(q > 0.0, q * (a_m2_n + b_m2_n * np.log(safe)), 0.0)


def compliance_m2_n(load_per_length_n_m, a_m2_n: float, b_m2_n: float):
    """d delta / d q = A + B (ln q + 1) [m^2/N] (tangent compliance of a loaded slice)."""
    q = np.asarray(load_per_length_n_m, dtype=float)
    return a_m2_n + b_m2_n * (np.log(np.where(q > 0.0, q, 1.0)) + 1.0)


def branch_limit_n_m(a_m2_n: float, b_m2_n: float) -> float:
    """q* = exp(-A/B - 1) [N/m]: end of the increasing (physical) branch of Eq. 5."""
    return math.exp(-a_m2_n / b_m2_n - 1.0)


def load_per_length_n_m(approach, a_m2_n: float, b_m2_n: float):
    """Eq. 5 inverted: q [N/m] from the approach delta [m], vectorised over any array shape.

    ``q = 0`` where ``delta <= 0``. Raises BearingModelError if an approach lies beyond the law's
    physical branch (a load the line-contact law cannot describe) or Newton fails to converge.
    """
    if not b_m2_n < 0.0 < a_m2_n:
        raise BearingModelError(f"Eq. 5 needs A > 0 > B, got A = {a_m2_n!r}, B = {b_m2_n!r} m^2/N")
    delta = np.asarray(approach, dtype=float)
    loaded = delta > 0.0
    target = np.where(loaded, delta, _TINY_APPROACH_M)
    limit_n_m = branch_limit_n_m(a_m2_n, b_m2_n)
    # Newton's convexity argument holds below q*/e; the margin is far above any rated load.
    usable_m = float(approach_m(limit_n_m / math.e, a_m2_n, b_m2_n))
    if np.any(target >= usable_m):
        worst = float(np.max(target))
        raise BearingModelError(
            f"slice approach {worst!r} m exceeds the line-contact law's physical range ({usable_m:.3g} m)"
        )
    q = target / (-b_m2_n)
    for _ in range(_FIXED_POINT_STARTS):
        q = target / (a_m2_n + b_m2_n * np.log(q))
    u = np.log(q)
    for _ in range(NEWTON_MAX_ITERATIONS):
        exp_u = np.exp(u)
        g = a_m2_n + b_m2_n * u
        step = (exp_u * g - target) / (exp_u * (g + b_m2_n))
        u = u - step
        if float(np.max(np.abs(step))) < NEWTON_STEP_TOLERANCE:
            break
    else:
        raise BearingModelError("Eq. 5 Newton-Raphson inversion did not converge")
    return np.where(loaded, np.exp(u), 0.0)
