"""Unbalance response over a speed grid and the :class:`ResponseMap` built from it."""

from __future__ import annotations

import numpy as np

from .api684 import amplification_factor
from .critical_speeds import critical_speeds_rpm, require_finite
from .errors import RotorFileError
from .response_map import ResponseMap
from .rotor import Rotor, needs_two_plane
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


def _speed_blocks(rotor: Rotor, speed_rpm: np.ndarray, cases: int = 1, two_plane=None):
    """Slices of ``speed_rpm`` of at most ``RESPONSE_BLOCK_STATION_SPEEDS / n_stations`` speeds (fewer
    when ``cases`` unbalance cases share the propagation: its state has ``2 + cases`` columns; the
    two-plane model's ``p = 2`` sweeps carry ``lateral_tmm.forced_columns`` of them)."""
    if two_plane is not None:
        from . import lateral_tmm

        cases = lateral_tmm.forced_columns(two_plane, cases)
    size = max(1, RESPONSE_BLOCK_STATION_SPEEDS * 12 // (rotor.stations.n_stations * (2 + cases) * 4))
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


def sensor_displacements(rotor: Rotor, speed_rpm, unbalance_kg_m, two_plane=None) -> np.ndarray:
    """(n_sensors, n_speeds, k) complex 0-peak displacement [m] each sensor sees along its own
    direction for ``k`` unbalance cases ``unbalance_kg_m`` (n_stations, k) [kg m], all cases in one
    propagation per block of speeds; only the sensors' rows are kept. Single-plane (``two_plane``
    None): ``model.tmm.unbalance_responses`` and :func:`sensor_response`; with a
    ``model.lateral_tmm.TwoPlaneRotor``: ``lateral_tmm.unbalance_responses`` and the projection of
    each station's orbit on the sensor's axis, ``X cos(phi) + Y sin(phi)``
    (``lateral_tmm.sensor_displacements``), which is :func:`sensor_response`'s ``X exp(-i phi)``
    where the whirl is circular forward."""
    speed = np.atleast_1d(np.asarray(speed_rpm, dtype=float))
    u = np.asarray(unbalance_kg_m, dtype=complex).reshape(rotor.stations.n_stations, -1)
    out = np.empty((len(rotor.sensors), speed.size, u.shape[1]), dtype=complex)
    for block in _speed_blocks(rotor, speed, cases=u.shape[1], two_plane=two_plane):
        if two_plane is None:
            y, _ = unbalance_responses(rotor.stations, rpm_to_rad_s(speed[block]), u)
            out[:, block] = sensor_response(rotor, y, speed[block])
            continue
        from . import lateral_tmm

        response = lateral_tmm.unbalance_responses(two_plane, speed[block], u)
        readings = lateral_tmm.sensor_displacements(rotor, two_plane, response, speed[block])
        for i, s in enumerate(rotor.sensors):
            out[i, block] = readings[s.name].T
    return out


def station_amplitude_m(rotor: Rotor, speed_rpm, two_plane=None) -> np.ndarray:
    """(n_stations, n_speeds) 0-peak displacement amplitude [m] of every station for the reference
    unbalance, in its direction of largest motion: ``|Y|`` of the single-plane model (circular whirl),
    the semi-major axis of the orbit (``model.lateral_response.orbit_ellipses``) with a two-plane
    ``model.lateral_tmm.TwoPlaneRotor``."""
    if two_plane is None:
        return np.abs(station_response(rotor, speed_rpm))
    return station_orbits(rotor, speed_rpm, two_plane).major_m


def station_orbits(rotor: Rotor, speed_rpm, two_plane=None):
    """Orbit ellipses (``model.lateral_response.Orbits``, (n_stations, n_speeds)) of every station
    for the reference unbalance: semi-major, semi-minor axis [m, 0-peak], tilt of the major axis
    from x towards y [deg], whirl. Single-plane: the circle ``X_y = -i X_x`` (``model.phase``);
    two-plane: the ellipse of ``lateral_tmm.unbalance_response``'s ``x, y`` phasors."""
    from .lateral_response import orbit_ellipses

    speed = np.atleast_1d(np.asarray(speed_rpm, dtype=float))
    if two_plane is None:
        y = station_response(rotor, speed)
        return orbit_ellipses(y, -1j * y)
    from . import lateral_tmm

    xy = np.empty((2, rotor.stations.n_stations, speed.size), dtype=complex)
    for block in _speed_blocks(rotor, speed, two_plane=two_plane):
        response = lateral_tmm.unbalance_response(two_plane, speed[block], rotor.stations.unbalance_kg_m)
        xy[:, :, block] = response[:, 0], response[:, 2]
    return orbit_ellipses(xy[0], xy[1])


def response_model(rotor: Rotor, two_plane: bool | None = None):
    """The model a response map of ``rotor`` is computed with: ``None`` for the paper's single-plane
    TMM, or the rotor's ``model.lateral_tmm.TwoPlaneRotor``. ``two_plane`` None: the two-plane model
    exactly where the single-plane one cannot hold a support (``model.rotor.needs_two_plane``:
    anisotropic or cross-coupled); the single-plane model is exact for the others (an unbalance drives
    a rotationally symmetric rotor in circular forward whirl only) and keeps speed-dependent
    bearings. True forces the two-plane model (the test that it equals the single-plane map)."""
    if not (needs_two_plane(rotor) if two_plane is None else two_plane):
        return None
    if rotor.stations.speed_dependence is not None:
        raise RotorFileError(f"{rotor.source}: [rotor] key 'speed_dependent_bearings' = true: an anisotropic or "
                             "cross-coupled rotor's map comes from the two-plane model, which takes constant bearing "
                             "coefficients: set it false")
    from . import lateral_tmm

    tp = lateral_tmm.two_plane_rotor(rotor)
    if tp.cross_coupled:
        sup = rotor.lateral_supports
        j, key = next((j, key) for j in range(len(sup.names)) for key, (r, c) in (("k_xy", (0, 1)), ("k_yx", (1, 0)))
                      if sup.stiffness_n_m[j, r, c] != 0)
        raise RotorFileError(f"{rotor.source}: [[bearing]] #{j + 1} ({sup.names[j]!r}) key {key!r} = "
                             f"{float(sup.stiffness_n_m[j, *((0, 1) if key == 'k_xy' else (1, 0))])!r}: a response map needs "
                             "undamped synchronous critical speeds, which cross-coupled supports do not have; "
                             "`blower-model campbell` gives the damped 1X crossings")
    return tp


def map_critical_speeds_rpm(rotor: Rotor, speed_range_rpm=None, two_plane=None) -> np.ndarray:
    """Undamped lateral critical speeds [rpm] a response map lists, ascending. Single-plane: the roots
    of Eq. 16 (``model.critical_speeds``). Two-plane: the synchronous criticals
    (``lateral_tmm.synchronous_critical_speeds``, API 684 Sec. 2.6) that an unbalance excites: all of
    an anisotropic rotor's (split pairs, backward ones included: anisotropy makes the forced orbit
    elliptical, part backward); on a rotationally symmetric rotor the forward ones only (its backward
    circle gets no unbalance force, :func:`lateral_tmm.unbalance_responses`), which are the
    single-plane roots."""
    if two_plane is None:
        return critical_speeds_rpm(rotor, speed_range_rpm)
    return np.array([c.speed_rpm for c in two_plane_map_criticals(rotor, two_plane, speed_range_rpm)], dtype=float)


def two_plane_map_criticals(rotor: Rotor, two_plane, speed_range_rpm=None) -> list:
    """The ``lateral_tmm.SynchronousCritical`` s (speed [rpm], whirl) behind
    :func:`map_critical_speeds_rpm`'s two-plane list, ascending, within the speed range."""
    from . import lateral_tmm

    lo, hi = rotor.speed_range_rpm if speed_range_rpm is None else speed_range_rpm
    found = lateral_tmm.synchronous_critical_speeds(two_plane, (lo, hi))
    return [c for c in found if not (two_plane.symmetric and c.whirl == "backward") and lo <= c.speed_rpm <= hi]


#: Points per half-power bandwidth in the local grids that measure a resonance peak.
PEAK_POINTS_PER_BANDWIDTH = 200
#: Half-width of the refined band kept in the map around each critical, in half-power bandwidths.
PEAK_BAND_BANDWIDTHS = 5.0


def resonance_peak(rotor: Rotor, critical_speed_rpm: float, two_plane=None) -> tuple[float, float, float, int]:
    """API 684 amplification factor of the resonance at ``critical_speed_rpm``, measured on local grids.

    Lightly damped rotors on rolling bearings have half-power bands far narrower than a map's step,
    so the peak is measured on its own grid, narrowed until the band holds
    ``PEAK_POINTS_PER_BANDWIDTH`` points. The response is that of the station that moves most at the
    critical speed, so the result does not depend on where the sensors are (its amplitude in its
    direction of largest motion, :func:`station_amplitude_m`, with the two-plane model ``two_plane``).

    Returns ``(af, n1_rpm, n2_rpm, station)``; NaN values where no half-power band exists (a
    critically damped mode, or one whose band leaves the speed range).
    """
    lo, hi = rotor.speed_range_rpm
    half_width = 0.1 * critical_speed_rpm
    af = n1 = n2 = np.nan
    station = int(np.argmax(station_amplitude_m(rotor, [critical_speed_rpm], two_plane)[:, 0]))
    for _ in range(6):  # each pass narrows the band; 6 passes reach AF ~ 1e6
        grid = np.linspace(max(lo, critical_speed_rpm - half_width), min(hi, critical_speed_rpm + half_width), 2001)
        amp = station_amplitude_m(rotor, grid, two_plane)[station]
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


def compute_response_map(rotor: Rotor, speed_rpm=None, two_plane: bool | None = None) -> ResponseMap:
    """Precompute the sensors' unbalance response, critical speeds and their amplification factors.

    ``speed_rpm`` defaults to :func:`map_speed_grid_rpm` (1 rpm steps plus the resonance bands).
    The model: :func:`response_model` (``two_plane`` None: the two-plane TMM for anisotropic
    supports, else the single-plane one). The map is the same payload either way: each sensor's
    phasor along its own direction.
    """
    tp = response_model(rotor, two_plane)
    lo, hi = rotor.speed_range_rpm if speed_rpm is None else (float(np.min(speed_rpm)), float(np.max(speed_rpm)))
    criticals = map_critical_speeds_rpm(rotor, None if speed_rpm is None else (lo, hi), tp)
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
            af, n1, n2, _ = resonance_peak(rotor, nc, tp)
            afs.append(af)
            half_power.append((n1, n2))
        speed = map_speed_grid_rpm(rotor, half_power) if speed_rpm is None else np.asarray(speed_rpm, dtype=float)
        # the reference unbalance and a unit unbalance on each balancing plane, in one propagation
        cases = np.column_stack([rotor.stations.unbalance_kg_m, plane_unbalance_columns(rotor)])
        both = sensor_displacements(rotor, speed, cases, tp)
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
        sensor_angles_deg=tuple(s.angle_deg for s in rotor.sensors),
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
