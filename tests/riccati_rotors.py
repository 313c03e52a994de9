"""The issue's many-support test rotor as station arrays: a uniform 4 m steel shaft of 100 mm on
several rigid bearings with one 10 kg disk, lumped like ``model.rotor`` (half of each element's mass
``rho A l`` and diametral inertia ``rho I l`` to each end), at any number of stations."""

from __future__ import annotations

import numpy as np

from model.tmm import StationArrays

LENGTH_M = 4.0
DIAMETER_M = 0.100
E_PA = 2.1e11
RHO_KG_M3 = 7850.0
DISK_KG = 10.0
DISK_AT_M = 1.5


def _lumped_shaft(x: np.ndarray):
    """Field lengths [m], station mass [kg] and diametral inertia [kg m^2] of the 100 mm steel shaft on
    the grid ``x``, lumped like ``model.rotor`` (half of each element's to each end), and its ``I`` [m^4]."""
    area, second = np.pi / 4 * DIAMETER_M**2, np.pi / 64 * DIAMETER_M**4
    lengths = np.diff(x)
    mass, inertia = np.zeros(x.size), np.zeros(x.size)
    for m_el, arr in ((RHO_KG_M3 * area * lengths, mass), (RHO_KG_M3 * second * lengths, inertia)):
        arr[:-1] += m_el / 2
        arr[1:] += m_el / 2
    return lengths, mass, inertia, second


def many_support_rotor(n_stations: int, n_bearings: int = 5, k_n_m: float = 1e12, damping_n_s_m: float = 0.0,
                       unbalance_kg_m: float = 1e-4) -> StationArrays:
    """``n_bearings`` equally spaced over the shaft (both ends included), the disk at 1.5 m carrying
    the unbalance (and any ``damping_n_s_m`` of the bearings, a tenth of it), on a uniform grid of
    about ``n_stations`` stations whose elements divide 0.5 m, so that every feature sits on a node
    (no sliver field: its ``E I / L^3`` would set the FE model's conditioning, not the method's)."""
    n_el = 8 * max(1, round((n_stations - 1) / 8))
    x = np.linspace(0.0, LENGTH_M, n_el + 1)
    features = np.concatenate([np.linspace(0.0, LENGTH_M, n_bearings), [DISK_AT_M]])
    assert np.allclose(np.interp(features, x, np.arange(x.size)) % 1, 0.0), "features on the grid"
    n = x.size
    lengths, mass, inertia, second = _lumped_shaft(x)
    k_t, c = np.zeros(n), np.zeros(n)
    bearing = np.round(np.interp(features[:-1], x, np.arange(n))).astype(int)
    k_t[bearing] = k_n_m
    c[bearing] = damping_n_s_m
    disk = int(round(np.interp(DISK_AT_M, x, np.arange(n))))
    mass[disk] += DISK_KG
    c[disk] += 0.1 * damping_n_s_m
    unbalance = np.zeros(n, dtype=complex)
    unbalance[disk] = unbalance_kg_m
    return StationArrays(position_m=x, mass_kg=mass, inertia_kg_m2=inertia, k_t_n_m=k_t, k_r_n_m_rad=np.zeros(n),
                         c_n_s_m=c, unbalance_kg_m=unbalance, field_length_m=lengths,
                         field_ei_n_m2=np.full(n - 1, E_PA * second))


def as_rotor(stations: StationArrays, speed_range_rpm=(100.0, 30000.0)):
    """The station arrays as a :class:`model.rotor.Rotor` without sensors, for the critical-speed search."""
    from model.rotor import Rotor

    return Rotor(name="many-support", working_speed_rpm=float(np.mean(speed_range_rpm)),
                 speed_range_rpm=tuple(speed_range_rpm), stations=stations, sensors=(), bearings=(),
                 disk_stations={}, shaft_length_m=LENGTH_M, shaft_mass_kg=float(stations.mass_kg.sum() - DISK_KG),
                 source="many-support")


def twin_overhung_rotor(k_r_n_m_rad: float, k_t_n_m: float = 1e12, disk_kg: float = 50.0,
                        disk_diametral_kg_m2: float = 0.5) -> StationArrays:
    """A 100 mm steel shaft, 1 m between two bearings and 0.3 m overhung past each, with equal disks
    on both overhung ends. On bearings that clamp the slope (``k_r`` large) the two overhangs are
    nearly uncoupled twins: their modes lie a fraction of an rpm apart (12 351.24 and 12 351.56 rpm
    at ``k_r`` = 1e9 N m/rad, by the FE model), closer than the critical-speed scan's step."""
    x = np.concatenate([np.linspace(0.0, 0.3, 7), np.linspace(0.3, 1.3, 21)[1:], np.linspace(1.3, 1.6, 7)[1:]])
    n = x.size
    lengths, mass, inertia, second = _lumped_shaft(x)
    mass[[0, -1]] += disk_kg
    inertia[[0, -1]] += disk_diametral_kg_m2
    k_t, k_r = np.zeros(n), np.zeros(n)
    k_t[[6, 26]] = k_t_n_m
    k_r[[6, 26]] = k_r_n_m_rad
    return StationArrays(position_m=x, mass_kg=mass, inertia_kg_m2=inertia, k_t_n_m=k_t, k_r_n_m_rad=k_r,
                         c_n_s_m=np.zeros(n), unbalance_kg_m=np.zeros(n, dtype=complex), field_length_m=lengths,
                         field_ei_n_m2=np.full(n - 1, E_PA * second))
