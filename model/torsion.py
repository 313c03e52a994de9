"""Free-free torsional natural frequencies of a shaft with disks (finite elements).

The lateral transfer-matrix model cannot see torsional modes, yet one can sit near the running speed
of a rotor whose lateral criticals are all below it (physics-notes.md), so the report prints the first
torsional natural frequencies as information.

Each field between two stations is a uniform circular shaft element of length ``L``: stiffness
``G J / L [[1, -1], [-1, 1]]`` and consistent mass ``rho J L / 6 [[2, 1], [1, 2]]`` (``J`` the polar
second moment of area, ``G = E / (2 (1 + nu))``); each disk adds its polar inertia at its station.
The ends are free: the rotor file describes neither the motor nor the belt, so the belt-drive mode
(motor against rotor through the belt's compliance) is not here, only the shaft's own modes.

Source: the two-node torsion element of a uniform circular shaft, e.g. Friswell, Penny, Garvey and
Lees, *Dynamics of Rotating Machines* (Cambridge, 2010), on torsional vibration; the closed
forms the tests use are the two-disk system ``w^2 = k (J1 + J2) / (J1 J2)`` and the free-free uniform
shaft ``w_n = n pi / L sqrt(G / rho)`` (Rao, *Mechanical Vibrations*, torsional vibration of shafts).
Angles are rad, positive by the right-hand rule about the shaft axis; frequencies rad/s.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import eigh

from .rotor import field_segments
from .rotor_file import RotorFile
from .units import rad_s_to_rpm


def shear_modulus_pa(youngs_modulus_pa: float, poisson_ratio: float) -> float:
    """Isotropic shear modulus ``G = E / (2 (1 + nu))`` [Pa]."""
    return youngs_modulus_pa / (2.0 * (1.0 + poisson_ratio))


def torsional_natural_frequencies_rad_s(element_length_m, element_gj_n_m2, element_rho_j_kg_m,
                                        node_inertia_kg_m2) -> np.ndarray:
    """Nonzero free-free torsional natural frequencies [rad/s], ascending.

    Parameters
    ----------
    element_length_m : (e,) element lengths [m], element ``i`` joins nodes ``i`` and ``i + 1``.
    element_gj_n_m2 : (e,) torsional rigidity ``G J`` [N m^2] of each element.
    element_rho_j_kg_m : (e,) polar inertia per unit length ``rho J`` [kg m] of each element.
    node_inertia_kg_m2 : (e + 1,) polar inertia lumped at each node (disks) [kg m^2].

    Nodes that carry no inertia at all (massless elements on both sides, no disk) are condensed out
    statically, which is exact for them; the rigid-body mode (0 rad/s) is dropped.
    """
    length = np.asarray(element_length_m, dtype=float)
    gj = np.asarray(element_gj_n_m2, dtype=float)
    rho_j = np.asarray(element_rho_j_kg_m, dtype=float)
    node_j = np.asarray(node_inertia_kg_m2, dtype=float)
    n = length.size + 1
    if node_j.shape != (n,) or gj.shape != length.shape or rho_j.shape != length.shape:
        raise ValueError(f"torsion: {length.size} elements need {n} node inertias and one GJ and rho J per element")
    stiffness = np.zeros((n, n))
    mass = np.diag(node_j)
    for i, (L, k, m) in enumerate(zip(length, gj / length, rho_j * length / 6.0)):
        stiffness[i:i + 2, i:i + 2] += k * np.array([[1.0, -1.0], [-1.0, 1.0]])
        mass[i:i + 2, i:i + 2] += m * np.array([[2.0, 1.0], [1.0, 2.0]])
    keep = np.diag(mass) > 0.0
    if keep.sum() < 2:
        return np.empty(0)
    if not keep.all():
        # a node without inertia is a spring joint: eliminate it (Guyan, exact when it has no mass)
        drop = ~keep
        k_kd = stiffness[np.ix_(keep, drop)]
        stiffness = stiffness[np.ix_(keep, keep)] - k_kd @ np.linalg.solve(stiffness[np.ix_(drop, drop)], k_kd.T)
        mass = mass[np.ix_(keep, keep)]
    eigenvalues = eigh(stiffness, mass, eigvals_only=True)
    return np.sqrt(np.clip(eigenvalues[1:], 0.0, None))


def rotor_torsion_rpm(rf: RotorFile, station_position_m, n_modes: int = 2) -> np.ndarray:
    """The first ``n_modes`` free-free torsional natural frequencies [rpm-equivalent, i.e. cycles per
    minute] of a rotor file, meshed at the lateral model's stations ``station_position_m`` [m]."""
    x = np.asarray(station_position_m, dtype=float)
    gj = np.empty(x.size - 1)
    rho_j = np.empty(x.size - 1)
    for j, (seg, mat) in enumerate(field_segments(rf, x)):
        polar = math.pi / 32.0 * (seg.outer_diameter**4 - seg.inner_diameter**4)
        gj[j] = shear_modulus_pa(mat["youngs_modulus"], mat["poisson_ratio"]) * polar
        rho_j[j] = mat["density"] * polar
    node_j = np.zeros(x.size)
    for d in rf.disk:
        node_j[int(np.argmin(np.abs(x - d.position)))] += d.polar_inertia
    omega = torsional_natural_frequencies_rad_s(np.diff(x), gj, rho_j, node_j)
    return rad_s_to_rpm(omega[:n_modes])
