"""Influence coefficients: each sensor's complex 1X reading per unit unbalance at each balancing plane.

``H[s, p, n]`` is what sensor ``s`` reads, in its own quantity (displacement [m], velocity [m/s],
acceleration [m/s^2], 0-peak phasors, ``model.phase``), on its mounting angle, at speed ``n``, for a
heavy spot of 1 kg m at 0 deg (the keyphasor notch) on plane ``p``: units m/(kg m), (m/s)/(kg m),
(m/s^2)/(kg m). The response is linear in unbalance (the TMM of ``model.tmm`` is linear), so a set of
heavy spots ``U_p = m_p e_p exp(i theta_p)`` [kg m] gives the reading ``Q_s(n) = sum_p H[s, p, n] U_p``;
its phase lag behind the keyphasor is ``model.phase.phase_lag_deg(Q_s)``. This is the model's version of
the influence coefficients of the classical trial-weight method (ISO 21940-13 field balancing;
``model.balance.trial_weight_influence``).

All planes are computed in one propagation through the stations (``model.tmm.unbalance_responses``,
one forcing column per plane), blocked over speeds to bound memory.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .critical_speeds import require_finite
from .phase import quantity_factor
from .response import plane_unbalance_columns, sensor_displacements
from .rotor import BalancingPlane, Rotor
from .units import rpm_to_rad_s


@dataclass(frozen=True)
class InfluenceCoefficients:
    """Influence coefficients of a rotor on a speed grid.

    speed_rpm : (n_speeds,) [rpm]; sensor_names, sensor_quantities : per sensor;
    planes : the balancing planes (name, position_m, station, radius_m, disk);
    coefficients : (n_sensors, n_planes, n_speeds) complex, sensor quantity per kg m (module docstring).
    """

    speed_rpm: np.ndarray
    sensor_names: tuple[str, ...]
    sensor_quantities: tuple[str, ...]
    planes: tuple[BalancingPlane, ...]
    coefficients: np.ndarray

    @property
    def plane_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.planes)

    def reading(self, unbalance_kg_m) -> np.ndarray:
        """(n_sensors, n_speeds) complex reading of every sensor for ``unbalance_kg_m`` (n_planes,)
        complex heavy spots [kg m] (superposition)."""
        return np.einsum("spn,p->sn", self.coefficients, np.asarray(unbalance_kg_m, dtype=complex))


def influence_coefficients(rotor: Rotor, speed_rpm, planes: tuple[BalancingPlane, ...] | None = None
                           ) -> InfluenceCoefficients:
    """Every sensor's reading per unit unbalance at each balancing plane (module docstring), at
    ``speed_rpm`` [rpm]; ``planes`` default: the rotor's (``[[balancing_plane]]`` or every disk).

    Raises RotorFileError (via ``require_finite``) when the response overflows; ValueError when the
    rotor has no balancing plane.
    """
    planes = rotor.balancing_planes if planes is None else tuple(planes)
    if not planes:
        raise ValueError(f"{rotor.source}: no balancing plane (no [[disk]] and no [[balancing_plane]])")
    speed = np.atleast_1d(np.asarray(speed_rpm, dtype=float))
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):  # said below as one named error
        disp = sensor_displacements(rotor, speed, plane_unbalance_columns(rotor, planes))
    w = rpm_to_rad_s(speed)
    own = np.stack([disp[i] * quantity_factor(s.quantity, w)[:, None] for i, s in enumerate(rotor.sensors)]) \
        if rotor.sensors else disp
    require_finite(rotor, own, "the influence coefficients")
    return InfluenceCoefficients(
        speed_rpm=speed,
        sensor_names=tuple(s.name for s in rotor.sensors),
        sensor_quantities=tuple(s.quantity for s in rotor.sensors),
        planes=planes,
        coefficients=np.ascontiguousarray(own.transpose(0, 2, 1)),
    )
