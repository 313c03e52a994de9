"""Synchronous unbalance response of the two-plane FE model, orbits as ellipses, sensor readings.

Response (Lalanne and Ferraris 1998, Sec. 4.4): with ``q = Re(Q exp(i Omega t))``,

    (K + i Omega (C + Omega G) - Omega^2 M) Q = F,

``F`` the unbalance forces: a heavy spot of ``U = m e exp(i theta)`` [kg m] (``theta`` from the
keyphasor notch in the direction of rotation) pulls with ``m e Omega^2`` along the direction
``Omega t + theta``, i.e. ``F_x = U Omega^2``, ``F_y = -i U Omega^2`` [N] (interfaces.md "Phase":
``cos`` along x, ``sin = Re(-i exp(...))`` along y). Phasors are 0-peak; DOFs as in
``model.fem_lateral``. One sparse LU per speed.

Orbit of a station (Genta 2005, Sec. 4.5; API 684 Sec. 2.10): with ``x + i y = R_f exp(i (Omega t
+ a_f)) + R_b exp(-i (Omega t - a_b))``, ``R_f = |X + i Y| / 2`` (forward circle) and ``R_b = |X -
i Y| / 2`` (backward circle), the ellipse has semi-axes ``R_f + R_b`` and ``|R_f - R_b|``, its major
axis at ``(arg(X + i Y) - arg(X - i Y)) / 2`` from x towards y, and it is run forward where ``R_f >
R_b``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from .fem_lateral import STATION_DOFS, X, Y, LateralMatrices, assemble_lateral
from .phase import quantity_factor
from .rotor import Rotor
from .units import rpm_to_rad_s


def unbalance_response(rotor: Rotor, speed_rpm, unbalance_kg_m=None, gyroscopic: bool | None = None,
                       matrices: LateralMatrices | None = None) -> np.ndarray:
    """(n_dofs, n_speeds) complex 0-peak displacement [m] / rotation [rad] phasors for the unbalance
    ``unbalance_kg_m`` (n_stations,) complex [kg m] (default: the rotor's reference unbalance)."""
    lm = matrices if matrices is not None else assemble_lateral(rotor, gyroscopic)
    u = np.asarray(rotor.stations.unbalance_kg_m if unbalance_kg_m is None else unbalance_kg_m, dtype=complex)
    speeds = np.atleast_1d(np.asarray(speed_rpm, dtype=float))
    x_dofs, y_dofs = lm.translation_dofs()
    out = np.zeros((lm.n_dofs, speeds.size), dtype=complex)
    K, C, G, M = (sp.csc_matrix(m, dtype=complex) for m in (lm.stiffness, lm.damping, lm.gyroscopic, lm.mass))
    for j, omega in enumerate(rpm_to_rad_s(speeds)):
        if omega == 0.0:
            continue  # no unbalance force at standstill
        force = np.zeros(lm.n_dofs, dtype=complex)
        force[x_dofs] = u * omega**2
        force[y_dofs] = -1j * u * omega**2
        out[:, j] = splu(K + 1j * omega * (C + omega * G) - omega**2 * M).solve(force)
    return out


@dataclass(frozen=True)
class Orbits:
    """Orbit ellipses, arrays of the phasors' shape: semi-major / semi-minor axis [m] (0-peak),
    tilt [deg] of the major axis from x towards y in (-90, 90], whirl "forward" | "backward"
    (| "linear" where the minor axis vanishes to round-off)."""

    major_m: np.ndarray
    minor_m: np.ndarray
    tilt_deg: np.ndarray
    whirl: np.ndarray


#: Minor / major axis ratio below which an orbit is a straight line (round-off of ``|R_f - R_b|``).
LINEAR_ORBIT_RATIO = 1.0e-9


def orbit_ellipses(x_phasor, y_phasor) -> Orbits:
    """Ellipses of the orbits ``(Re(X exp(i W t)), Re(Y exp(i W t)))`` (module docstring)."""
    x = np.asarray(x_phasor, dtype=complex)
    y = np.asarray(y_phasor, dtype=complex)
    fwd, bwd = 0.5 * (x + 1j * y), 0.5 * (x - 1j * y)
    r_f, r_b = np.abs(fwd), np.abs(bwd)
    major, minor = r_f + r_b, np.abs(r_f - r_b)
    tilt = np.rad2deg(0.5 * (np.angle(fwd) - np.angle(bwd)))
    tilt = 90.0 - np.mod(90.0 - tilt, 180.0)  # the axis is a line: fold into (-90, 90]
    linear = minor <= LINEAR_ORBIT_RATIO * major
    whirl = np.where(linear, "linear", np.where(r_f > r_b, "forward", "backward"))
    return Orbits(major, minor, tilt, whirl)


def station_orbits(matrices: LateralMatrices, response: np.ndarray) -> Orbits:
    """Orbit ellipses (n_stations, n_speeds) of every station from :func:`unbalance_response`."""
    x_dofs, y_dofs = matrices.translation_dofs()
    return orbit_ellipses(response[x_dofs], response[y_dofs])


def sensor_phasors(rotor: Rotor, matrices: LateralMatrices, response: np.ndarray, speed_rpm) -> dict[str, np.ndarray]:
    """Each sensor's 1X phasor (n_speeds,) in its own direction and quantity (interfaces.md "Phase"):
    ``P = X cos(phi) + Y sin(phi)`` of its station (``location = "housing"``: of its bearing's
    pedestal), times ``1``, ``i W`` or ``-W^2`` (``model.phase.quantity_factor``). Its reported
    phase lag is ``model.phase.phase_lag_deg(P)``."""
    omega = rpm_to_rad_s(np.atleast_1d(np.asarray(speed_rpm, dtype=float)))
    sup = rotor.lateral_supports
    out = {}
    for s in rotor.sensors:
        dof = STATION_DOFS * s.station
        if s.location == "housing":
            j = np.flatnonzero((sup.stations == s.station) & (matrices.pedestal_dof >= 0))[0]
            dof = int(matrices.pedestal_dof[j])
        phi = np.deg2rad(s.angle_deg)
        p = response[dof + X] * np.cos(phi) + response[dof + Y] * np.sin(phi)
        out[s.name] = p * quantity_factor(s.quantity, omega)
    return out

