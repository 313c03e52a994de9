"""Building the lumped-mass rotor model from a rotor file (paper Section 3.1, lumped-mass method).

Meshing: stations at every segment end, disk, bearing, sensor, unbalance and extra-load position, and
at the ends of each segment's ``elements`` equal sub-elements. Each sub-element between two stations is a
massless Euler-Bernoulli field; its mass ``rho A l`` [kg] and its diametral inertia ``rho I l`` [kg m^2]
(thin-slice rotary inertia, ``I`` the area moment) are lumped half to each end station. Disks add
their mass and diametral inertia at their station, bearings their coefficients.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from .errors import RotorFileError
from .rotor_file import STEEL, BalancingPlaneTable, RotorFile, load_rotor_file
from .tmm import Pedestals, SpeedDependentCoefficients, StationArrays
from .units import rpm_to_rad_s

#: Default sub-element length [m] when a segment gives no ``elements``: about a shaft diameter, which
#: puts the lumped-mass error of the first modes of the reference rotor far below 0.1 %.
DEFAULT_ELEMENT_LENGTH_M = 0.05
#: Most default sub-elements over the whole shaft: beyond 10 m the default element grows past
#: 0.05 m (still far shorter than any mode's half wavelength in the speed range) instead of the
#: station count following the shaft length.
DEFAULT_MAX_ELEMENTS = 200
#: Most stations of a mesh: each costs work at every speed of every command (about 0.1-0.3 us per
#: station and speed for the frequency function, 0.4 us for the response; at 2 000 stations and the
#: widest accepted range, criticals ~10 s and the map ~20 s). The Riccati transfer matrices make
#: results independent of the station count, so the bound is on work only, set where the
#: verification rotors of issue 10 (1 600 stations on 5 stiff supports) are valid files.
MAX_STATIONS = 2000
GRAVITY_M_S2 = 9.80665
#: Features closer than this [m] share one station: a field shorter than a millimetre changes no
#: result that matters and only adds round-off (its flexibility goes as L^3).
_MERGE_TOL_M = 1.0e-3
#: A subdivision point closer to a feature than this fraction of its element length is dropped.
_SUBDIVISION_CLEARANCE = 0.25


@dataclass(frozen=True)
class BearingCoefficients:
    """Linear coefficients of one bearing station and where they came from."""

    name: str
    position_m: float
    radial_stiffness_n_m: float
    bending_stiffness_n_m_rad: float
    damping_n_s_m: float
    source: str  # "explicit" or "tapered-roller <designation>"
    radial_load_n: float | None = None
    details: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Sensor:
    name: str
    position_m: float
    quantity: str
    station: int
    location: str = "shaft"  # "housing": the pedestal of the bearing at this station
    angle_deg: float = 0.0  # mounting angle from the keyphasor probe, in the direction of rotation [deg]


@dataclass(frozen=True)
class BalancingPlane:
    """A plane where correction weights go: ``[[balancing_plane]]`` or, by default, each disk.

    name : the ``[[balancing_plane]] name``, else its disk's name (else ``plane@POSITION``);
    position_m [m] and station (mesh index); radius_m : correction radius [m], where a correction
    mass is placed (default :func:`default_correction_radius_m`); disk : the disk it sits on, if any.
    """

    name: str
    position_m: float
    station: int
    radius_m: float
    disk: str | None = None


@dataclass(frozen=True)
class LateralSupports:
    """Bearings and pedestals in both lateral planes, for the two-plane model (``model.fem_lateral``).

    Directions: x at 0 deg (the keyphasor probe), y at 90 deg in the direction of rotation
    (interfaces.md "Phase"). Bearing ``j`` at station ``stations[j]`` pushes on its journal with
    ``-K_j (u - u_p) - C_j (du/dt - du_p/dt)``, ``u = (x, y)`` the journal [m] and ``u_p`` its
    pedestal (0 on a rigid foundation), ``K_j = [[k_xx, k_xy], [k_yx, k_yy]]`` [N/m] (``k_xy`` the
    x-force per metre of y), ``C_j`` likewise [N s/m] (Lund's bearing-coefficient convention, API 684
    Sec. 2.4). A pedestal of mass ``m_s`` [kg] rests on the foundation through ``diag(k_sx, k_sy)``
    [N/m] and ``diag(c_sx, c_sy)`` [N s/m].

    stations (k,) int; names (k,); stiffness_n_m, damping_n_s_m (k, 2, 2); on_pedestal (k,) bool;
    pedestal_stiffness_n_m, pedestal_damping_n_s_m (k, 2), zero where there is no pedestal;
    pedestal_mass_kg (k,); ground_damping_n_s_m (n_stations,) isotropic viscous damping to ground
    at each station (``[[disk]] damping``) [N s/m], bearings excluded. The bending stiffness ``k_r``
    (isotropic, on both tilts) stays in ``StationArrays.k_r_n_m_rad``.
    """

    stations: np.ndarray
    names: tuple[str, ...]
    stiffness_n_m: np.ndarray
    damping_n_s_m: np.ndarray
    on_pedestal: np.ndarray
    pedestal_stiffness_n_m: np.ndarray
    pedestal_damping_n_s_m: np.ndarray
    pedestal_mass_kg: np.ndarray
    ground_damping_n_s_m: np.ndarray


def _lateral_supports(rf: RotorFile, bearings, station_of, ground_damping: np.ndarray) -> LateralSupports:
    """2x2 coefficients of every bearing: the per-direction keys where given, else the isotropic
    value (``radial_stiffness``/``damping`` or the tapered-roller model's ``k_t``/``C``) on the diagonal."""
    k = len(bearings)
    stiffness = np.zeros((k, 2, 2))
    damping = np.zeros((k, 2, 2))
    ped_k = np.zeros((k, 2))
    ped_c = np.zeros((k, 2))
    for j, (table, b) in enumerate(zip(rf.bearing, bearings)):
        def given(key, default):
            value = getattr(table, key)
            return float(default if value is None else value)

        stiffness[j] = [[given("k_xx", b.radial_stiffness_n_m), given("k_xy", 0.0)],
                        [given("k_yx", 0.0), given("k_yy", b.radial_stiffness_n_m)]]
        damping[j] = [[given("c_xx", b.damping_n_s_m), given("c_xy", 0.0)],
                      [given("c_yx", 0.0), given("c_yy", b.damping_n_s_m)]]
        if table.has_pedestal:
            ped_k[j] = given("support_stiffness_x", table.support_stiffness), given("support_stiffness_y", table.support_stiffness)
            ped_c[j] = given("support_damping_x", table.support_damping), given("support_damping_y", table.support_damping)
    return LateralSupports(
        stations=np.array([station_of(b.position_m) for b in bearings], dtype=int),
        names=tuple(b.name for b in bearings),
        stiffness_n_m=stiffness,
        damping_n_s_m=damping,
        on_pedestal=np.array([t.has_pedestal for t in rf.bearing], dtype=bool),
        pedestal_stiffness_n_m=ped_k,
        pedestal_damping_n_s_m=ped_c,
        pedestal_mass_kg=np.array([t.support_mass for t in rf.bearing], dtype=float),
        ground_damping_n_s_m=ground_damping.copy(),
    )


def station_coefficients(supports: LateralSupports, n_stations: int) -> tuple[np.ndarray, np.ndarray]:
    """The single-plane stations' ``k_t`` [N/m] and ``C`` [N s/m]: the mean of each bearing's two
    directions (its diagonal), summed per station, plus the damping to ground. Equal to the isotropic
    value where the directions are equal; ``build_rotor`` writes them, ``model.fem_lateral`` checks them."""
    k_t, c = np.zeros(n_stations), supports.ground_damping_n_s_m.copy()
    np.add.at(k_t, supports.stations, np.diagonal(supports.stiffness_n_m, axis1=1, axis2=2).mean(axis=1))
    np.add.at(c, supports.stations, np.diagonal(supports.damping_n_s_m, axis1=1, axis2=2).mean(axis=1))
    return k_t, c


def support_anisotropy(supports: LateralSupports, j: int) -> dict[str, bool]:
    """Which coefficients of bearing ``j`` the single-plane model (one isotropic ``k_t``, ``C`` and
    pedestal per bearing) cannot hold, by the rotor-format key that makes it so: a cross term, the
    two directions differing (under ``k_yy``, ``c_yy``, ``support_*_y``)."""
    K, C = supports.stiffness_n_m[j], supports.damping_n_s_m[j]
    ped_k, ped_c = supports.pedestal_stiffness_n_m[j], supports.pedestal_damping_n_s_m[j]
    return {"k_xy": K[0, 1] != 0, "k_yx": K[1, 0] != 0, "k_yy": K[0, 0] != K[1, 1], "c_xy": C[0, 1] != 0,
            "c_yx": C[1, 0] != 0, "c_yy": C[0, 0] != C[1, 1], "support_stiffness_y": ped_k[0] != ped_k[1],
            "support_damping_y": ped_c[0] != ped_c[1]}


def needs_two_plane(rotor: "Rotor") -> bool:
    """The rotor has a support the single-plane model cannot hold (:func:`support_anisotropy`):
    its response map comes from the two-plane model (``model.response``)."""
    sup = rotor.lateral_supports
    return sup is not None and any(any(support_anisotropy(sup, j).values()) for j in range(len(sup.names)))


def _refuse_two_plane_supports(rf: RotorFile, supports: LateralSupports, source: str) -> None:
    """The single-plane model (``StationArrays``) holds one isotropic coefficient per bearing: a
    rotor whose supports differ between x and y or couple them would be silently wrong there."""
    for j, table in enumerate(rf.bearing):
        for key, anisotropic in support_anisotropy(supports, j).items():
            if anisotropic:
                if key in ("k_yy", "c_yy") and getattr(table, key) is None:
                    key = key.replace("yy", "xx")  # the key the file gave
                takers = "report, campbell and stability" if key in ("k_xy", "k_yx") else \
                    ("the response map (map, serve, the monitor, blower-replay simulate), critical-speeds, modes, report, "
                     "campbell and stability")
                raise RotorFileError(
                    f"{source}: [[bearing]] #{j + 1} ({table.name!r}) key {key!r} = {getattr(table, key)!r}: an anisotropic or "
                    f"cross-coupled support needs the two-plane model: {takers} take it, this command does not"
                )


def default_correction_radius_m(disk_mass_kg: float, polar_inertia_kg_m2: float, shaft_radius_m: float) -> float:
    """Correction radius [m] of a plane whose rotor file gives none: the rim of the uniform thin disk
    of the same mass and polar inertia, ``r = sqrt(2 J_p / m)`` (``J_p = m r^2 / 2``), where weights
    are normally fitted; without a disk inertia, the shaft's surface ``shaft_radius_m``."""
    if disk_mass_kg > 0 and polar_inertia_kg_m2 > 0:
        return math.sqrt(2.0 * polar_inertia_kg_m2 / disk_mass_kg)
    return shaft_radius_m


@dataclass(frozen=True)
class Rotor:
    """A built rotor: the station arrays plus names. Results are computed by pure functions of it."""

    name: str
    working_speed_rpm: float
    speed_range_rpm: tuple[float, float]
    stations: StationArrays
    sensors: tuple[Sensor, ...]
    bearings: tuple[BearingCoefficients, ...]
    disk_stations: dict
    shaft_length_m: float
    shaft_mass_kg: float
    gyroscopic: bool = False
    source: str = "<rotor>"
    balancing_planes: tuple[BalancingPlane, ...] = ()
    #: two-plane supports (:class:`LateralSupports`) and polar inertia J_p per station [kg m^2]
    #: (shaft slices and disks), which the two-plane model needs beside ``stations``
    lateral_supports: LateralSupports | None = None
    polar_inertia_kg_m2: np.ndarray | None = None

    @property
    def total_mass_kg(self) -> float:
        return float(self.stations.mass_kg.sum())

    @property
    def reference_unbalance_kg_m(self) -> float:
        return float(np.abs(self.stations.unbalance_kg_m).sum())

    def with_bending_stiffness(self, k_r_n_m_rad: float) -> "Rotor":
        """The same rotor with every bearing's bending stiffness set to ``k_r`` [N m/rad]."""
        k_r = np.zeros_like(self.stations.k_r_n_m_rad)
        for b in self.bearings:
            k_r[np.argmin(np.abs(self.stations.position_m - b.position_m))] = k_r_n_m_rad
        bearings = tuple(replace(b, bending_stiffness_n_m_rad=float(k_r_n_m_rad)) for b in self.bearings)
        return replace(self, stations=replace(self.stations, k_r_n_m_rad=k_r), bearings=bearings)


def _section(outer_m: float, inner_m: float) -> tuple[float, float]:
    """Area [m^2] and second moment of area [m^4] of a (hollow) circular section."""
    area = math.pi / 4 * (outer_m**2 - inner_m**2)
    second_moment = math.pi / 64 * (outer_m**4 - inner_m**4)
    return area, second_moment


def static_bearing_loads_n(rf: RotorFile, shaft_mass_per_station: np.ndarray, positions: np.ndarray,
                           source: str = "<rotor>") -> dict[str, float]:
    """Static radial load [N] on each of two bearings from the rotor's weight and the extra loads.

    Lever rule (statics of a beam on two supports), applied separately to the vertical components
    (weight, and ``force cos(direction)``) and the horizontal ones (``force sin(direction)``); each
    bearing's radial load is the magnitude of its reaction vector. A rotor on more than two bearings
    is statically indeterminate: its tapered-roller bearings need an explicit ``radial_load``.
    """
    if len(rf.bearing) != 2:
        raise RotorFileError(
            f"{source}: [[bearing]]: {len(rf.bearing)} bearings; the static load share (lever rule) needs exactly two, "
            "so give each tapered-roller bearing its radial_load"
        )
    xa, xb = sorted((b.position for b in rf.bearing))
    x = np.concatenate([positions, [d.position for d in rf.disk], [ld.position for ld in rf.load]])
    angle = np.deg2rad([ld.direction_deg for ld in rf.load])
    force = np.array([ld.force for ld in rf.load])
    weight = np.concatenate([shaft_mass_per_station, [d.mass for d in rf.disk]]) * GRAVITY_M_S2
    vertical = np.concatenate([weight, force * np.cos(angle)])
    horizontal = np.concatenate([np.zeros_like(weight), force * np.sin(angle)])

    def reactions(f):
        rb = float(np.sum(f * (x - xa)) / (xb - xa))
        return float(np.sum(f)) - rb, rb

    (va, vb), (ha, hb) = reactions(vertical), reactions(horizontal)
    by_pos = {xa: float(np.hypot(va, ha)), xb: float(np.hypot(vb, hb))}
    return {b.name: by_pos[b.position] for b in rf.bearing}


def _bearing_coefficients(rf: RotorFile, loads: dict[str, float] | None, source: str, speed_rpm: float) -> list[BearingCoefficients]:
    """Every bearing's coefficients; tapered-roller ones evaluated at ``speed_rpm`` [rpm] (film term)."""
    out = []
    for i, b in enumerate(rf.bearing):
        if b.model == "explicit":
            out.append(
                BearingCoefficients(
                    name=b.name,
                    position_m=b.position,
                    # per-direction keys instead: their mean, which is the single-plane value of an
                    # isotropic bearing (build_rotor refuses the others for the single-plane model)
                    radial_stiffness_n_m=float(b.radial_stiffness if b.radial_stiffness is not None else 0.5 * (b.k_xx + b.k_yy)),
                    bending_stiffness_n_m_rad=float(b.bending_stiffness or 0.0),
                    damping_n_s_m=float(b.damping if b.damping is not None else 0.5 * ((b.c_xx or 0.0) + (b.c_yy or 0.0))),
                    source="explicit",
                )
            )
            continue
        from . import bearings as tr  # lazy: explicit-only rotors need not load the bearing model

        load = b.radial_load if b.radial_load is not None else loads[b.name]
        label = f"{source}: [[bearing]] #{i + 1} ({b.name!r})"
        try:
            geometry = tr.catalogue_geometry(b.designation, **b.geometry_overrides)
            coeffs = tr.tapered_roller_coefficients(geometry, radial_load_n=load, speed_rpm=float(speed_rpm))
        except ValueError as exc:
            raise RotorFileError(f"{label}: {exc}") from exc
        out.append(
            BearingCoefficients(
                name=b.name,
                position_m=b.position,
                radial_stiffness_n_m=float(b.radial_stiffness or coeffs.radial_stiffness_n_m),
                bending_stiffness_n_m_rad=float(
                    coeffs.bending_stiffness_n_m_rad if b.bending_stiffness is None else b.bending_stiffness
                ),
                damping_n_s_m=float(coeffs.damping_n_s_m if b.damping is None else b.damping),
                source=f"tapered-roller {b.designation}",
                radial_load_n=float(load),
                details=coeffs.to_dict(),
            )
        )
    return out


#: Table speeds for speed-dependent bearing coefficients: smooth (film ~ speed^0.7), so a coarse
#: table with linear interpolation is enough; the lowest entry is a small fraction of the top speed
#: because the film term vanishes at standstill.
SPEED_TABLE_POINTS = 33
SPEED_TABLE_LOWEST_FRACTION = 0.01


def _assemble_bearings(bearings, station_of, base_damping: np.ndarray):
    """Station arrays ``k_t`` [N/m], ``k_r`` [N m/rad], ``C`` [N s/m] from bearing coefficients."""
    k_t = np.zeros_like(base_damping)
    k_r = np.zeros_like(base_damping)
    c = base_damping.copy()
    for b in bearings:
        k = station_of(b.position_m)
        k_t[k] += b.radial_stiffness_n_m
        k_r[k] += b.bending_stiffness_n_m_rad
        c[k] += b.damping_n_s_m
    return k_t, k_r, c


def _speed_table(rf: RotorFile, loads, source, station_of, base_damping) -> SpeedDependentCoefficients:
    lo, hi = rf.rotor.speed_range_rpm
    speeds_rpm = np.linspace(max(lo, SPEED_TABLE_LOWEST_FRACTION * hi), hi, SPEED_TABLE_POINTS)
    stations = np.array(sorted({station_of(b.position) for b in rf.bearing if b.model == "tapered-roller"}), dtype=int)
    k_t = np.empty((stations.size, speeds_rpm.size))
    c = np.empty_like(k_t)
    for j, speed in enumerate(speeds_rpm):  # ~0.5 ms per bearing and speed, at build time only
        kt_j, _, c_j = _assemble_bearings(_bearing_coefficients(rf, loads, source, speed), station_of, base_damping)
        k_t[:, j], c[:, j] = kt_j[stations], c_j[stations]
    return SpeedDependentCoefficients(stations, rpm_to_rad_s(speeds_rpm), k_t, c)


def field_segments(rf: RotorFile, station_position_m) -> list[tuple[object, dict]]:
    """The shaft segment (a ``[[segment]]`` table) and its material (``youngs_modulus`` [Pa],
    ``density`` [kg/m^3], ``poisson_ratio``) of each field between consecutive stations
    ``station_position_m`` [m], found at the field's midpoint (so any mesh works, not only one whose
    stations include the segment ends)."""
    materials = {"steel": STEEL} | {m.name: m.model_dump() for m in rf.material}
    x = np.asarray(station_position_m, dtype=float)
    ends = np.concatenate([[0.0], np.cumsum([s.length for s in rf.segment])])
    seg_index = np.clip(np.searchsorted(ends, 0.5 * (x[:-1] + x[1:])) - 1, 0, len(rf.segment) - 1)
    return [(rf.segment[i], materials[rf.segment[i].material]) for i in seg_index]


def build_rotor(rf: RotorFile, source: str = "<rotor>", coefficient_speed_rpm: float | None = None,
                two_plane: bool = False) -> Rotor:
    """Mesh a validated rotor file into lumped-mass stations (module docstring).

    A rotor whose supports are anisotropic or cross-coupled (``k_xx != k_yy``, ``k_xy``, ...) is
    refused with a :class:`RotorFileError` naming the key unless ``two_plane`` says the caller uses
    ``rotor.lateral_supports`` (the two-plane model); its ``stations`` then carry the mean of the
    two directions, which no single-plane result may use.

    Tapered-roller bearings are evaluated at ``coefficient_speed_rpm`` (default: the working speed),
    or, with ``[rotor] speed_dependent_bearings = true``, tabulated over the speed range so that
    ``k_t`` and ``C`` follow the speed in every computation (critical speeds included).
    """
    ends = np.concatenate([[0.0], np.cumsum([s.length for s in rf.segment])])
    features = [d.position for d in rf.disk] + [b.position for b in rf.bearing] + [s.position for s in rf.sensor]
    features += [u.position for u in rf.unbalance if u.position is not None] + [ld.position for ld in rf.load]
    features += [p.position for p in rf.balancing_plane if p.position is not None]
    fixed = np.concatenate([ends, np.asarray(features, dtype=float)])
    points = [fixed]
    element_m = max(DEFAULT_ELEMENT_LENGTH_M, ends[-1] / DEFAULT_MAX_ELEMENTS)
    for number, (seg, x0) in enumerate(zip(rf.segment, ends[:-1]), start=1):
        n_el = seg.elements or max(1, math.ceil(seg.length / element_m - 1e-9))
        if n_el > 1 and seg.length / n_el <= _MERGE_TOL_M:
            # stations closer than the merge tolerance are one station: such a mesh would silently be
            # far coarser than asked (seen: 1000 elements on 0.587 m gave no sub-element at all)
            raise RotorFileError(
                f"{source}: [[segment]] #{number} key 'elements' = {n_el}: elements {seg.length / n_el * 1e3:.3g} mm long "
                f"on its {seg.length:g} m, not longer than the {_MERGE_TOL_M * 1e3:g} mm within which stations merge: "
                f"give at most {math.ceil(seg.length / _MERGE_TOL_M) - 1}"
            )
        sub = x0 + seg.length * np.arange(1, n_el) / n_el
        # a subdivision point next to a feature would leave a sliver field that only adds round-off
        # (seen: a 0.17 mm field cost 2e-5 in the critical speeds): the feature takes its place
        gap = np.min(np.abs(sub[:, None] - fixed[None, :]), axis=1) if sub.size else sub
        points.append(sub[gap > _SUBDIVISION_CLEARANCE * seg.length / n_el])
    x = np.unique(np.concatenate(points))
    x = x[np.concatenate([[True], np.diff(x) > _MERGE_TOL_M])]
    x[-1] = ends[-1]
    if x.size > MAX_STATIONS:
        raise RotorFileError(
            f"{source}: [[segment]] key 'elements': the mesh has {x.size} stations (segment ends, sub-elements and "
            f"disk, bearing, sensor, unbalance and load positions), more than {MAX_STATIONS}: give fewer elements"
        )

    def station_of(pos: float) -> int:
        return int(np.argmin(np.abs(x - pos)))

    n = x.size
    mass = np.zeros(n)
    inertia_d = np.zeros(n)
    inertia_p = np.zeros(n)
    lengths = np.diff(x)
    ei = np.empty(n - 1)
    for j, (L, (seg, mat)) in enumerate(zip(lengths, field_segments(rf, x))):
        area, second = _section(seg.outer_diameter, seg.inner_diameter)
        ei[j] = mat["youngs_modulus"] * second
        m_el = mat["density"] * area * L
        j_el = mat["density"] * second * L
        mass[j] += m_el / 2
        mass[j + 1] += m_el / 2
        inertia_d[j] += j_el / 2
        inertia_d[j + 1] += j_el / 2
        inertia_p[j] += j_el  # polar = 2 x diametral for a circular slice; half to each end
        inertia_p[j + 1] += j_el
    shaft_mass = float(mass.sum())
    shaft_mass_per_station = mass.copy()
    disk_stations = {}
    for d in rf.disk:
        k = station_of(d.position)
        mass[k] += d.mass
        inertia_d[k] += d.diametral_inertia
        inertia_p[k] += d.polar_inertia
        disk_stations[d.name] = k
    external_damping = np.zeros(n)
    for d in rf.disk:
        external_damping[disk_stations[d.name]] += d.damping

    needs_loads = any(b.model == "tapered-roller" and b.radial_load is None for b in rf.bearing)
    loads = static_bearing_loads_n(rf, shaft_mass_per_station, x, source) if needs_loads else None
    speed_rpm = rf.rotor.working_speed_rpm if coefficient_speed_rpm is None else coefficient_speed_rpm
    bearings = _bearing_coefficients(rf, loads, source, speed_rpm)
    _, k_r, _ = _assemble_bearings(bearings, station_of, external_damping)
    lateral = _lateral_supports(rf, bearings, station_of, external_damping)
    k_t, c = station_coefficients(lateral, n)   # a per-direction key moves the mean, not only lateral
    if not two_plane:
        _refuse_two_plane_supports(rf, lateral, source)
    varying = None
    if rf.rotor.speed_dependent_bearings and any(b.model == "tapered-roller" for b in rf.bearing):
        varying = _speed_table(rf, loads, source, station_of, external_damping)

    unbalance = np.zeros(n, dtype=complex)
    for u in rf.unbalance:
        k = disk_stations[u.disk] if u.disk is not None else station_of(u.position)
        unbalance[k] += u.magnitude * np.exp(1j * np.deg2rad(u.phase_deg))

    # synchronous forward whirl: the gyroscopic moment acts as a negative rotary inertia J_p
    inertia = inertia_d - inertia_p if rf.rotor.gyroscopic else inertia_d
    on_pedestal = [b for b in rf.bearing if b.has_pedestal]
    pedestals = None
    if on_pedestal:
        ped = lateral.on_pedestal
        pedestals = Pedestals(  # the mean of x and y: equal unless two_plane (refused above)
            stations=np.array([station_of(b.position) for b in on_pedestal], dtype=int),
            stiffness_n_m=lateral.pedestal_stiffness_n_m[ped].mean(axis=1),
            damping_n_s_m=lateral.pedestal_damping_n_s_m[ped].mean(axis=1),
            mass_kg=lateral.pedestal_mass_kg[ped],
        )
        bearing_stations = [station_of(b.position) for b in rf.bearing]
        for b, k in zip(on_pedestal, pedestals.stations):
            if bearing_stations.count(int(k)) > 1:
                key = "support_stiffness" if b.support_stiffness is not None else "support_stiffness_x"
                raise RotorFileError(
                    f"{source}: [[bearing]] {b.name!r} key {key!r} = {getattr(b, key)!r}: another bearing "
                    f"shares its station at {b.position!r} m; a pedestal carries one bearing"
                )
    stations = StationArrays(
        position_m=x,
        mass_kg=mass,
        inertia_kg_m2=inertia,
        k_t_n_m=k_t,
        k_r_n_m_rad=k_r,
        c_n_s_m=c,
        unbalance_kg_m=unbalance,
        field_length_m=lengths,
        field_ei_n_m2=ei,
        speed_dependence=varying,
        pedestals=pedestals,
    )
    sensors = tuple(Sensor(s.name, s.position, s.quantity, station_of(s.position), s.location, s.angle_deg)
                    for s in rf.sensor)
    planes = _balancing_planes(rf, station_of, x)
    return Rotor(
        name=rf.rotor.name,
        working_speed_rpm=rf.rotor.working_speed_rpm,
        speed_range_rpm=tuple(rf.rotor.speed_range_rpm),
        stations=stations,
        sensors=sensors,
        bearings=tuple(bearings),
        disk_stations=disk_stations,
        shaft_length_m=float(ends[-1]),
        shaft_mass_kg=shaft_mass,
        gyroscopic=rf.rotor.gyroscopic,
        source=source,
        balancing_planes=planes,
        lateral_supports=lateral,
        polar_inertia_kg_m2=inertia_p,
    )


def _balancing_planes(rf: RotorFile, station_of, station_position_m) -> tuple[BalancingPlane, ...]:
    """The ``[[balancing_plane]]`` tables, or one plane per disk when there are none (rotor-format.md)."""
    disks = {d.name: d for d in rf.disk}
    fields = field_segments(rf, station_position_m)

    def shaft_radius_m(pos: float) -> float:
        k = min(max(int(np.searchsorted(station_position_m, pos)) - 1, 0), len(fields) - 1)
        return 0.5 * fields[k][0].outer_diameter

    tables = rf.balancing_plane or [BalancingPlaneTable(disk=d.name) for d in rf.disk]
    out = []
    for t in tables:
        disk = disks.get(t.disk) if t.disk is not None else None
        pos = disk.position if disk is not None else t.position
        radius = t.radius if t.radius is not None else default_correction_radius_m(
            disk.mass if disk else 0.0, disk.polar_inertia if disk else 0.0, shaft_radius_m(pos))
        out.append(BalancingPlane(t.name or t.disk or f"plane@{pos:g}", float(pos), station_of(pos), float(radius), t.disk))
    return tuple(out)


def load_rotor(path, two_plane: bool = False) -> Rotor:
    """Read, validate and mesh a rotor file (``two_plane``: :func:`build_rotor`). Raises
    :class:`~model.errors.RotorFileError`."""
    path = Path(path)
    return build_rotor(load_rotor_file(path), source=str(path), two_plane=two_plane)
