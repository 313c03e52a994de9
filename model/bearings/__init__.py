"""Tapered roller bearing model: radial stiffness, bending stiffness and damping (paper Eqs. 1-9).

Public API (used by the rotor builder and ``blower-model bearings``):

- :class:`TaperedRollerGeometry` and :data:`OVERRIDABLE_KEYS` (geometry keys a rotor file's
  ``[[bearing]]`` table with ``model = "tapered-roller"`` may override);
- :func:`catalogue_geometry` (catalogue entry, internal dimensions estimated, overrides applied);
- :func:`tapered_roller_coefficients` -> :class:`BearingCoefficients` (k_t, k_r, C and the load case).

Modules: ``geometry`` (dimensions, estimate rule), ``hertz`` (Eq. 5), ``bending`` (Eqs. 1-4, 6, 7),
``radial`` (Eq. 8), ``damping`` (Eq. 9), ``coefficients`` (the three together).
"""

from .coefficients import BearingCoefficients, tapered_roller_coefficients
from .geometry import CATALOGUE, OVERRIDABLE_KEYS, TaperedRollerGeometry, catalogue_geometry

__all__ = [
    "BearingCoefficients",
    "CATALOGUE",
    "OVERRIDABLE_KEYS",
    "TaperedRollerGeometry",
    "catalogue_geometry",
    "tapered_roller_coefficients",
]
