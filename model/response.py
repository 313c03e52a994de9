"""Unbalance response over a speed grid and the :class:`ResponseMap` built from it."""

from __future__ import annotations

import numpy as np

from .api684 import amplification_factor
from .critical_speeds import critical_speeds_rpm, require_finite
from .errors import RotorFileError
from .response_map import ResponseMap
from .rotor import Rotor
from .tmm import pedestal_transmissibility, support_dynamic_stiffness, unbalance_response, unbalance_responses
from .phase import quantity_factor, sensor_projection
from .units import rpm_to_rad_s

#: Default map resolution [rpm]: fine enough to resolve the half-power band of a lightly damped peak
#: (a critical at 2000 rpm with AF 100 is 20 rpm wide).
MAP_STEP_RPM = 1.0
#: Most points of a map's uniform grid (and of a ``--speeds`` grid): beyond 20 000 rpm of range the
#: step grows past 1 rpm instead of the map's size following the range; the resonance bands keep
#: their own refined points, so peaks stay resolved.
MAX_MAP_POINTS = 20_001
#: Most critical speeds a map measures the resonance of (each costs up to 6 x 2001 response
#: evaluations): a machine with more lateral criticals in its speed range than this is not one a
#: response map can monitor; narrow ``speed_range_rpm``.
MAX_MAP_CRITICAL_SPEEDS = 16
#: Station-speed pairs per block of a response computation: bounds its temporary memory (three
#: complex state columns, recorded at every station: ~100 bytes a pair, 50 MB a block).
RESPONSE_BLOCK_STATION_SPEEDS = 500_000


def default_speed_grid_rpm(rotor: Rotor, step_rpm: float = MAP_STEP_RPM) -> np.ndarray:
    lo, hi = rotor.speed_range_rpm
    n = min(MAX_MAP_POINTS, max(2, int(round((hi - lo) / step_rpm)) + 1))
    return np.linspace(lo, hi, n)


def _speed_blocks(rotor: Rotor, speed_rpm: np.ndarray, cases: int = 1):
    """Slices of ``speed_rpm`` of at most ``RESPONSE_BLOCK_STATION_SPEEDS / n_stations`` speeds (fewer
    when ``cases`` unbalance cases share the propagation: its state has ``2 + cases`` columns)."""
    size = max(1, RESPONSE_BLOCK_STATION_SPEEDS * 3 // (rotor.stations.n_stations * (2 + cases)))
    return [slice(i, i + size) for i in range(0, speed_rpm.size, size)]


def station_response(rotor: Rotor, speed_rpm, damped: bool = True) -> np.ndarray:
    """Complex 0-peak displacement phasors [m], shape (n_stations, n_speeds), for the reference unbalance."""
    speed = np.atleast_1d(np.asarray(speed_rpm, dtype=float))
    y = np.empty((rotor.stations.n_stations, speed.size), dtype=complex)
    for block in _speed_blocks(rotor, speed):
        y[:, block], _ = unbalance_response(rotor.stations, rpm_to_rad_s(speed[block]), damped=damped)
    return y


def bearing_dynamic_force_n(rotor: Rotor, speed_rpm) -> dict[str, np.ndarray]:
    """0-peak dynamic force [N] that each bearing station transmits for the reference unbalance:
    ``|Z(W) Y|`` with ``Z`` the station's support dynamic stiffness (``k_t + i W C``, speed-dependent
    and in series with a pedestal where the rotor has them). Set beside the static load, it says
    whether the bearing stays loaded on one side, which the linearised coefficients assume."""
    speed = np.atleast_1d(np.asarray(speed_rpm, dtype=float))
    w = rpm_to_rad_s(speed)
    y = station_response(rotor, speed)
    supports = support_dynamic_stiffness(rotor.stations, w)
    out = {}
    for b in rotor.bearings:
        k = int(np.argmin(np.abs(rotor.stations.position_m - b.position_m)))
        z = supports[k][:, 0] if k in supports else rotor.stations.k_t_n_m[k] + 1j * w * rotor.stations.c_n_s_m[k]
        out[b.name] = np.abs(z * y[k])
    return out


def sensor_response(rotor: Rotor, y_station: np.ndarray, speed_rpm) -> np.ndarray:
    """(n_sensors, n_speeds, ...) complex 0-peak displacement [m] each sensor sees along its own
    direction: the journal at its station, or for ``location = "housing"`` the pedestal,
    ``Y_p = Z_b / (Z_b + Z_s) Y``, projected on the mounting angle, ``P = X_x exp(-i phi)``
    (``model.phase``: circular forward whirl). ``y_station`` is (n_stations, n_speeds, ...) along x."""
    y_station = np.asarray(y_station)
    extra = (1,) * (y_station.ndim - 2)
    rows = [y_station[s.station] * sensor_projection(s.angle_deg) for s in rotor.sensors]
    if any(s.location == "housing" for s in rotor.sensors):
        ratio = pedestal_transmissibility(rotor.stations, rpm_to_rad_s(np.atleast_1d(speed_rpm)))
        rows = [ratio[s.station].reshape(-1, *extra) * row if s.location == "housing" else row
                for s, row in zip(rotor.sensors, rows)]
    # also with no sensors
    return np.array(rows, dtype=complex).reshape(len(rows), np.size(speed_rpm), *y_station.shape[2:])


def sensor_displacements(rotor: Rotor, speed_rpm, unbalance_kg_m) -> np.ndarray:
    """(n_sensors, n_speeds, k) complex 0-peak displacement [m] each sensor sees (:func:`sensor_response`)
    for ``k`` unbalance cases ``unbalance_kg_m`` (n_stations, k) [kg m], all cases in one propagation
    per block of speeds (``model.tmm.unbalance_responses``); only the sensors' rows are kept."""
    speed = np.atleast_1d(np.asarray(speed_rpm, dtype=float))
    u = np.asarray(unbalance_kg_m, dtype=complex).reshape(rotor.stations.n_stations, -1)
    out = np.empty((len(rotor.sensors), speed.size, u.shape[1]), dtype=complex)
    for block in _speed_blocks(rotor, speed, cases=u.shape[1]):
        y, _ = unbalance_responses(rotor.stations, rpm_to_rad_s(speed[block]), u)
        out[:, block] = sensor_response(rotor, y, speed[block])
    return out


#: Points per half-power bandwidth in the local grids that measure a resonance peak.
PEAK_POINTS_PER_BANDWIDTH = 200
#: Half-width of the refined band kept in the map around each critical, in half-power bandwidths.
PEAK_BAND_BANDWIDTHS = 5.0


def resonance_peak(rotor: Rotor, critical_speed_rpm: float) -> tuple[float, float, float, int]:
    """API 684 amplification factor of the resonance at ``critical_speed_rpm``, measured on local grids.

    Lightly damped rotors on rolling bearings have half-power bands far narrower than a map's step,
    so the peak is measured on its own grid, narrowed until the band holds
    ``PEAK_POINTS_PER_BANDWIDTH`` points. The response is that of the station that moves most at the
    critical speed, so the result does not depend on where the sensors are.

    Returns ``(af, n1_rpm, n2_rpm, station)``; NaN values where no half-power band exists (a
    critically damped mode, or one whose band leaves the speed range).
    """
    lo, hi = rotor.speed_range_rpm
    half_width = 0.1 * critical_speed_rpm
    af = n1 = n2 = np.nan
    station = int(np.argmax(np.abs(station_response(rotor, [critical_speed_rpm])[:, 0])))
    for _ in range(6):  # each pass narrows the band; 6 passes reach AF ~ 1e6
        grid = np.linspace(max(lo, critical_speed_rpm - half_width), min(hi, critical_speed_rpm + half_width), 2001)
        amp = np.abs(station_response(rotor, grid)[station])
        af, n1, n2, peak = amplification_factor(grid, amp, critical_speed_rpm)
        if not np.isfinite(af):
            break
        bandwidth = n2 - n1
        if bandwidth / (grid[1] - grid[0]) >= PEAK_POINTS_PER_BANDWIDTH:
            break
        critical_speed_rpm = peak
        half_width = 4.0 * bandwidth
    return float(af), float(n1), float(n2), station


def map_speed_grid_rpm(rotor: Rotor, peaks, step_rpm: float = MAP_STEP_RPM) -> np.ndarray:
    """The uniform grid plus refined points across each resonance's half-power band, so that
    interpolating the map near a sharp peak stays accurate."""
    parts = [default_speed_grid_rpm(rotor, step_rpm)]
    lo, hi = rotor.speed_range_rpm
    for n1, n2 in peaks:
        if np.isfinite(n1) and np.isfinite(n2):
            centre, bandwidth = 0.5 * (n1 + n2), n2 - n1
            band = np.linspace(centre - PEAK_BAND_BANDWIDTHS * bandwidth, centre + PEAK_BAND_BANDWIDTHS * bandwidth, 201)
            parts.append(band[(band >= lo) & (band <= hi)])
    grid = np.unique(np.concatenate(parts))
    return grid[np.concatenate([[True], np.diff(grid) > 1e-9 * max(hi, 1.0)])]


def compute_response_map(rotor: Rotor, speed_rpm=None) -> ResponseMap:
    """Precompute the sensors' unbalance response, critical speeds and their amplification factors.

    ``speed_rpm`` defaults to :func:`map_speed_grid_rpm` (1 rpm steps plus the resonance bands).
    """
    lo, hi = rotor.speed_range_rpm if speed_rpm is None else (float(np.min(speed_rpm)), float(np.max(speed_rpm)))
    criticals = critical_speeds_rpm(rotor, None if speed_rpm is None else (lo, hi))
    if criticals.size > MAX_MAP_CRITICAL_SPEEDS:
        raise RotorFileError(
            f"{rotor.source}: "
            + (f"[rotor] key 'speed_range_rpm' = {[lo, hi]}" if speed_rpm is None else f"speeds {lo:g} to {hi:g} rpm")
            + f": {criticals.size} lateral critical speeds in "
            f"the range, more than the {MAX_MAP_CRITICAL_SPEEDS} a response map measures: narrow the range"
        )
    afs, half_power = [], []
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):  # said below as one named error
        for nc in criticals:
            af, n1, n2, _ = resonance_peak(rotor, nc)
            afs.append(af)
            half_power.append((n1, n2))
        speed = map_speed_grid_rpm(rotor, half_power) if speed_rpm is None else np.asarray(speed_rpm, dtype=float)
        # the reference unbalance and a unit unbalance on each balancing plane, in one propagation
        cases = np.column_stack([rotor.stations.unbalance_kg_m, plane_unbalance_columns(rotor)])
        both = sensor_displacements(rotor, speed, cases)
        displacement = both[:, :, 0]
        w = rpm_to_rad_s(speed)
        influence = np.stack([both[i, :, 1:].T * quantity_factor(s.quantity, w) for i, s in enumerate(rotor.sensors)]) \
            if rotor.sensors else np.zeros((0, len(rotor.balancing_planes), speed.size), dtype=complex)
    require_finite(rotor, displacement, "the unbalance response")
    require_finite(rotor, influence, "the influence coefficients")
    planes = rotor.balancing_planes

    return ResponseMap(
        asset=rotor.name,
        speed_rpm=speed,
        sensor_names=tuple(s.name for s in rotor.sensors),
        sensor_quantities=tuple(s.quantity for s in rotor.sensors),
        sensor_positions_m=np.array([s.position_m for s in rotor.sensors]),
        displacement_m=displacement,
        reference_unbalance_kg_m=rotor.reference_unbalance_kg_m,
        rotor_mass_kg=rotor.total_mass_kg,
        working_speed_rpm=rotor.working_speed_rpm,
        critical_speeds_rpm=criticals,
        amplification_factors=np.array(afs),
        half_power_speeds_rpm=np.array(half_power).reshape(-1, 2),
        plane_names=tuple(p.name for p in planes),
        plane_positions_m=np.array([p.position_m for p in planes], dtype=float),
        plane_radii_m=np.array([p.radius_m for p in planes], dtype=float),
        plane_masses_kg=plane_mass_shares_kg(rotor, planes),
        influence=influence,
    )


def plane_unbalance_columns(rotor: Rotor, planes=None) -> np.ndarray:
    """(n_stations, n_planes) forcing columns: 1 kg m at 0 deg at each balancing plane's station."""
    planes = rotor.balancing_planes if planes is None else planes
    u = np.zeros((rotor.stations.n_stations, len(planes)), dtype=complex)
    for j, p in enumerate(planes):
        u[p.station, j] = 1.0
    return u


def plane_mass_shares_kg(rotor: Rotor, planes=None) -> np.ndarray:
    """(n_planes,) the rotor mass [kg] each balancing plane carries, for its ISO 21940-11 permissible
    residual unbalance ``U_per = G m / W``.

    ISO 21940-11:2016 allocates the rotor's permissible unbalance to the correction planes by the
    static load each carries (the lever rule about the centre of mass, for the planes' statics as if
    they were supports). Generalised to any number of planes: the mass of every station between two
    neighbouring planes is split between them by the lever rule (linear in position); mass outboard of
    the outermost plane goes to that plane (an overhung end is carried by its nearest plane, never a
    negative share). The shares add up to the rotor mass; for two planes with all mass between them
    this is exactly the lever rule about the centre of mass. (For the reference blower: impeller
    380.8 kg, pulley 193.0 kg of 573.8 kg: the disks, 264.45 and 158.97 kg, plus the shaft around them.)
    """
    planes = rotor.balancing_planes if planes is None else planes
    x = np.array([p.position_m for p in planes], dtype=float)
    out = np.zeros(x.size)
    if x.size == 0:
        return out
    order = np.argsort(x)
    xs = x[order]
    pos, mass = rotor.stations.position_m, rotor.stations.mass_kg
    if xs.size == 1:
        out[0] = mass.sum()
        return out
    k = np.clip(np.searchsorted(xs, pos, side="right") - 1, 0, xs.size - 2)
    frac = np.clip((pos - xs[k]) / (xs[k + 1] - xs[k]), 0.0, 1.0)
    shares = np.zeros(xs.size)
    np.add.at(shares, k, mass * (1.0 - frac))
    np.add.at(shares, k + 1, mass * frac)
    out[order] = shares
    return out
