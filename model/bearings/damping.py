"""Radial damping of a tapered roller bearing (paper Eq. 9): two dampers in series.

    C' = 1 / (1/C1 + 1/C2)                                                   [N s/m]

The paper does not say what C1 and C2 are. Eq. 9 is the series combination, the same topology as
the two compliances that Eq. 8 adds in its denominator: the elastohydrodynamic film of the loaded
contacts (``0.13 C F^-1.13``) and the elastic rolling contact (``n + m + m ln F``). They are read
here as
- C1: damping of the lubricant film in the loaded contacts (it acts across the film, in series with
  the contact), and
- C2: damping of the elastic rolling contact and the ring structure behind it (material and
  interface losses).

Defaults (when the geometry does not set ``film_damping_n_s_m`` / ``structural_damping_n_s_m``):
Kraemer's rule for rolling bearings, c = (0.25 ... 2.5) x 1e-5 s x k (standards.md, unconfirmed),
applied to each path with its own stiffness, ``C1 = r / (0.13 C F^-1.13)``, ``C2 = r / (n + m + m ln F)``,
with ``r`` = ``damping_stiffness_ratio_s`` (default the logarithmic centre of Kraemer's range,
7.9e-6 s). With one ratio for both paths, Eq. 9 gives exactly ``C' = r K_t``: the split between C1
and C2 matters only when one of them is overridden from measurements. With no film (standstill)
C1 is infinite and ``C' = C2``.
"""

from __future__ import annotations

import math

from ..errors import BearingModelError


def series_damping_n_s_m(film_damping_n_s_m: float, structural_damping_n_s_m: float) -> float:
    """Eq. 9: C' = 1 / (1/C1 + 1/C2) [N s/m]; an infinite C1 or C2 drops out."""
    for name, value in (("film_damping_n_s_m", film_damping_n_s_m), ("structural_damping_n_s_m", structural_damping_n_s_m)):
        if math.isnan(value) or value <= 0.0:
            raise BearingModelError(f"{name} = {value!r}: damping must be positive")
    return 1.0 / (1.0 / film_damping_n_s_m + 1.0 / structural_damping_n_s_m)


def kraemer_damping_n_s_m(ratio_s: float, compliance_m_n: float) -> float:
    """Kraemer's c = r k [N s/m] for a path of compliance 1/k [m/N] (infinite for zero compliance)."""
    if compliance_m_n <= 0.0:
        return math.inf
    return ratio_s / compliance_m_n
