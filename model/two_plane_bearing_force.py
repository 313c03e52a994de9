"""Dynamic bearing force of the two-plane model for the reference unbalance (the report's table
beside the static load, for an anisotropic or cross-coupled rotor).

Support ``j`` pushes on its journal with ``-Z_j u`` (``model.lateral_tmm`` module docstring; Lund's
convention, API 684 Sec. 2.4): ``u = (X, Y)`` the journal's 0-peak phasors [m] (x at 0 deg, y at 90 deg
in the direction of rotation), ``Z_j = K_j + i Omega C_j`` [N/m] the bearing's 2x2 dynamic stiffness
at the synchronous frequency, in series with its pedestal ``Z_b (Z_b + Z_s)^-1 Z_s`` where it has one
(the force through the bearing equals the force into the pedestal). The transmitted force's phasors
``F = Z_j u`` [N] trace an ellipse over a revolution; its amplitude is the semi-major axis
(``model.lateral_response.orbit_ellipses``), the largest force in any direction. For circular
forward whirl on an isotropic support it is ``|Z Y|``, the single-plane table's
(``model.response.bearing_dynamic_force_n``).
"""

from __future__ import annotations

import numpy as np

from . import lateral_tmm
from .lateral_response import orbit_ellipses
from .rotor import Rotor
from .units import rpm_to_rad_s


def support_force_phasors_n(rotor: Rotor, tp: lateral_tmm.TwoPlaneRotor, speed_rpm) -> dict[str, np.ndarray]:
    """(2, n_speeds) complex ``F = Z_j u`` [N, 0-peak] (x, y) of each support, by its name, for the
    rotor's reference unbalance at ``speed_rpm`` (module docstring)."""
    speed = np.atleast_1d(np.asarray(speed_rpm, dtype=float))
    s = 1j * rpm_to_rad_s(speed)
    response = lateral_tmm.unbalance_response(tp, speed, rotor.stations.unbalance_kg_m)
    out = {}
    for j, name in enumerate(rotor.lateral_supports.names):
        z, _ = lateral_tmm.support_impedance(tp, j, s, True, True)  # the sweep's own Z_j, pedestal condensed
        out[name] = np.einsum("abn,bn->an", z, response[tp.support_station[j]][[0, 2]])
    return out


def bearing_dynamic_force_n(rotor: Rotor, tp: lateral_tmm.TwoPlaneRotor, speed_rpm) -> dict[str, np.ndarray]:
    """(n_speeds,) 0-peak amplitude [N] of each support's transmitted force: the semi-major axis of
    the ellipse of :func:`support_force_phasors_n`."""
    return {name: orbit_ellipses(f[0], f[1]).major_m for name, f in support_force_phasors_n(rotor, tp, speed_rpm).items()}
