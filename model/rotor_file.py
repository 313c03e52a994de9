"""Rotor description files (TOML, SI units): parsing and validation.

Format: ``shared/design/rotor-format.md``. Every problem is a :class:`~model.errors.RotorFileError`
whose message names the file, the table with its index (and name where it has one), the key and the
value, so that a bad rotor file never yields a silently wrong model.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, Strict, ValidationError, field_validator, model_validator

from .errors import RotorFileError

# Strict: TOML has real booleans, integers, floats and strings, and a value of the wrong kind is a
# mistake, not something to coerce (``length = true`` must not become 1.0 m, ``gyroscopic = "yes"``
# must not become true). Pydantic's strict float still takes an integer (``length = 1`` is 1.0 m).
_STRICT = ConfigDict(extra="forbid", frozen=True, strict=True)

# -- Plausibility bounds -------------------------------------------------------------------------
# Every physical quantity has its physical sign (positive lengths, E and density; inner < outer
# diameter; non-negative stiffness, damping, inertia). On top of that, each has a plausibility bound
# wide enough for any real rotor, from instrument spindles to turbine-generator line shafts, and
# narrow enough that every accepted file gives finite numbers: without them, 1e308 m overflows
# the field matrices (L^3 / EI) and 1e-300 m underflows EI to 0. README "Limits of a rotor file".

#: Shaft segment length and total shaft length [m]: a 1 mm step to a 100 m line shaft.
MIN_SEGMENT_LENGTH_M = 1.0e-3
MAX_SHAFT_LENGTH_M = 100.0
#: Shaft diameters [m]: a 1 mm spindle to a 10 m drum.
MIN_DIAMETER_M = 1.0e-3
MAX_DIAMETER_M = 10.0
#: Thinnest tube wall [m], (outer - inner) / 2: below it EI is round-off of D^4 - d^4.
MIN_WALL_M = 0.5e-3
#: Young's modulus [Pa]: soft polymers (1e6) to above diamond (1.2e12).
MIN_YOUNGS_MODULUS_PA = 1.0e6
MAX_YOUNGS_MODULUS_PA = 1.0e13
#: Density [kg/m^3]: foams (10) to above osmium (22 600). 0 only with ``massless = true``.
MIN_DENSITY_KG_M3 = 10.0
MAX_DENSITY_KG_M3 = 1.0e5
#: Disk or pedestal mass [kg] and disk inertia [kg m^2]: a turbine-generator rotor is about 2e5 kg.
MAX_MASS_KG = 1.0e6
MAX_INERTIA_KG_M2 = 1.0e6
#: Support stiffness [N/m] and bending stiffness [N m/rad]: 1e15 N/m is already a rigid support
#: for the verification rotors; stiffer only adds round-off.
MAX_STIFFNESS_N_M = 1.0e16
MAX_BENDING_STIFFNESS_N_M_RAD = 1.0e16
#: Viscous damping [N s/m]: far above any squeeze-film damper (1e7).
MAX_DAMPING_N_S_M = 1.0e10
#: Static loads and bearing radial loads [N]: 1e8 N is 10 000 t.
MAX_FORCE_N = 1.0e8
#: Unbalance [kg m]: ISO 21940 G40 on a 1e6 kg rotor at 10 rad/s is 4e3 kg m.
MAX_UNBALANCE_KG_M = 1.0e5
#: Angles [deg]: one turn either way.
MAX_ABS_ANGLE_DEG = 360.0
#: Speeds [rpm]: the fastest industrial rotors (turbochargers, dental and micro turbines) run below
#: 300 000 rpm; above this a speed is a typo. With the grid caps of the critical-speed scan and of
#: the response map (model.critical_speeds, model.response) this bounds every command's work.
MAX_SPEED_RPM = 300_000.0
#: Narrowest speed range [rpm]: the response map needs at least two speeds of its grid.
MIN_SPEED_SPAN_RPM = 10.0
#: Entries per array table ([[segment]], [[disk]], [[bearing]], ...): each bearing model costs
#: milliseconds at build time and every station costs work at every speed.
MAX_TABLE_ENTRIES = 100
#: Sub-elements per segment: only a parse-time guard, so that a typo (``elements = 1e9``) is refused
#: before its subdivision is allocated. The limit that counts is the mesh's total, ``model.rotor.
#: MAX_STATIONS``, a bound on every command's work: with Riccati transfer matrices (model/riccati.py)
#: the results no longer depend on how finely a segment is divided.
MAX_ELEMENTS_PER_SEGMENT = 100_000


def _bounded(lo: float, hi: float, lo_open: bool = False, hi_open: bool = False):
    """A finite float in ``[lo, hi]`` (open at an end with ``lo_open`` / ``hi_open``); ints accepted,
    bools and strings refused (strict)."""
    bounds = {"gt" if lo_open else "ge": lo, "lt" if hi_open else "le": hi}
    return Annotated[float, Strict(), Field(allow_inf_nan=False, **bounds)]


Length = _bounded(0.0, MAX_SHAFT_LENGTH_M)  # positions along the shaft [m]
Mass = _bounded(0.0, MAX_MASS_KG)
Inertia = _bounded(0.0, MAX_INERTIA_KG_M2)
Damping = _bounded(0.0, MAX_DAMPING_N_S_M)
Stiffness = _bounded(0.0, MAX_STIFFNESS_N_M, lo_open=True)
Force = _bounded(0.0, MAX_FORCE_N, lo_open=True)
Angle = _bounded(-MAX_ABS_ANGLE_DEG, MAX_ABS_ANGLE_DEG)
Speed = _bounded(0.0, MAX_SPEED_RPM)
Name = Annotated[str, Field(min_length=1, max_length=200)]
KeyName = Annotated[str, Field(min_length=1, max_length=200, pattern=r"^[A-Za-z0-9_.-]+$")]


def _entries(item, min_length: int = 0):
    return Annotated[list[item], Field(min_length=min_length, max_length=MAX_TABLE_ENTRIES)]


#: Built-in material (rotor-format.md): structural steel.
STEEL = {"name": "steel", "youngs_modulus": 2.06e11, "density": 7850.0, "poisson_ratio": 0.3}


class _Table(BaseModel):
    model_config = _STRICT


class RotorTable(_Table):
    name: KeyName
    working_speed_rpm: _bounded(0.0, MAX_SPEED_RPM, lo_open=True)
    speed_range_rpm: Annotated[tuple[Speed, Speed], Strict(False)]  # a TOML array; its items stay strict
    gyroscopic: bool = False  # paper's model: diametral inertia only (Eq. 11), no gyroscopic moment
    speed_dependent_bearings: bool = False  # tapered-roller k_t, C follow the speed (film term); else at working speed

    @field_validator("speed_range_rpm")
    @classmethod
    def _range_not_empty(cls, value):
        if not value[1] > value[0]:
            raise ValueError(f"speed range is empty: upper {value[1]} must exceed lower {value[0]}")
        if value[1] - value[0] < MIN_SPEED_SPAN_RPM:
            raise ValueError(f"speed range {value[1] - value[0]:g} rpm is narrower than {MIN_SPEED_SPAN_RPM:g} rpm")
        return value


class MaterialTable(_Table):
    name: Name
    youngs_modulus: _bounded(MIN_YOUNGS_MODULUS_PA, MAX_YOUNGS_MODULUS_PA)
    density: _bounded(0.0, MAX_DENSITY_KG_M3)
    # an idealisation for verification rotors (the Jeffcott rotor): said explicitly, so that a
    # dropped digit (density = 0) never silently removes the shaft's mass
    massless: bool = False
    # -1 < nu < 0.5: the bounds of a stable isotropic solid (0.5 is incompressible)
    poisson_ratio: _bounded(-1.0, 0.5, lo_open=True, hi_open=True) = 0.3

    @model_validator(mode="before")
    @classmethod
    def _massless_density(cls, data):
        if isinstance(data, dict) and data.get("massless") is True and "density" not in data:
            return dict(data, density=0.0)
        return data

    @model_validator(mode="after")
    def _density_fits(self):
        if self.massless and self.density != 0.0:
            raise ValueError(f"key 'density' = {self.density!r} and key 'massless' = true together: a massless material has no density")
        if not self.massless and not MIN_DENSITY_KG_M3 <= self.density:
            raise ValueError(
                f"key 'density' = {self.density!r}: below {MIN_DENSITY_KG_M3:g} kg/m3 "
                "(an idealised massless shaft says massless = true)"
            )
        return self


class SegmentTable(_Table):
    length: _bounded(MIN_SEGMENT_LENGTH_M, MAX_SHAFT_LENGTH_M)
    outer_diameter: _bounded(MIN_DIAMETER_M, MAX_DIAMETER_M)
    inner_diameter: _bounded(0.0, MAX_DIAMETER_M) = 0.0
    material: Name = "steel"
    elements: Annotated[int, Field(ge=1, le=MAX_ELEMENTS_PER_SEGMENT)] | None = None

    @model_validator(mode="after")
    def _bore_inside(self):
        if self.inner_diameter >= self.outer_diameter:
            raise ValueError(
                f"inner_diameter {self.inner_diameter} must be smaller than outer_diameter {self.outer_diameter}"
            )
        if self.inner_diameter > 0 and self.outer_diameter - self.inner_diameter < 2 * MIN_WALL_M:
            raise ValueError(
                f"inner_diameter {self.inner_diameter} leaves a wall thinner than {MIN_WALL_M * 1e3:g} mm "
                f"in outer_diameter {self.outer_diameter}"
            )
        return self


class DiskTable(_Table):
    name: Name
    position: Length
    mass: _bounded(0.0, MAX_MASS_KG, lo_open=True)
    polar_inertia: Inertia = 0.0
    diametral_inertia: Inertia = 0.0
    damping: Damping = 0.0  # [N s/m] external viscous damping to ground (aerodynamic, seal, belt)


#: Keys that give a bearing's coefficients directly: with ``model = "tapered-roller"`` they would
#: silently replace what the model computes, so the two do not go together.
EXPLICIT_COEFFICIENT_KEYS = ("radial_stiffness", "bending_stiffness", "damping")


class BearingTable(_Table):
    """A bearing station: explicit coefficients, or ``model = "tapered-roller"`` to compute them."""

    model_config = ConfigDict(extra="allow", frozen=True, strict=True)  # geometry overrides, checked below

    name: Name
    position: Length
    model: Literal["explicit", "tapered-roller"] = "explicit"
    radial_stiffness: Stiffness | None = None  # k_t [N/m]
    bending_stiffness: _bounded(0.0, MAX_BENDING_STIFFNESS_N_M_RAD) | None = None  # k_r [N m/rad]
    damping: Damping | None = None  # C [N s/m]
    designation: Name | None = None
    radial_load: Force | None = None  # [N]; default: static share of the rotor weight
    support_stiffness: Stiffness | None = None  # k_s [N/m] of a pedestal in series; None = rigid foundation
    support_damping: Damping = 0.0  # c_s [N s/m] of the pedestal
    support_mass: Mass = 0.0  # m_s [kg], the pedestal's moving mass
    # two-plane coefficients (rotor-format.md reserved names; README "Two-plane reference model"):
    # x at 0 deg (keyphasor probe), y at 90 deg in the direction of rotation; the force on the journal
    # is -[k] {x, y} - [c] {x', y'}, so k_xy [N/m] is the x-force per metre of y
    k_xx: Stiffness | None = None  # [N/m], instead of radial_stiffness
    k_yy: Stiffness | None = None
    k_xy: _bounded(-MAX_STIFFNESS_N_M, MAX_STIFFNESS_N_M) | None = None  # cross-coupled [N/m]
    k_yx: _bounded(-MAX_STIFFNESS_N_M, MAX_STIFFNESS_N_M) | None = None
    c_xx: Damping | None = None  # [N s/m], instead of damping
    c_yy: Damping | None = None
    c_xy: _bounded(-MAX_DAMPING_N_S_M, MAX_DAMPING_N_S_M) | None = None  # cross-coupled [N s/m]
    c_yx: _bounded(-MAX_DAMPING_N_S_M, MAX_DAMPING_N_S_M) | None = None
    support_stiffness_x: Stiffness | None = None  # pedestal per direction [N/m], instead of support_stiffness
    support_stiffness_y: Stiffness | None = None
    support_damping_x: Damping | None = None  # [N s/m], instead of support_damping
    support_damping_y: Damping | None = None

    @model_validator(mode="after")
    def _keys_fit_model(self):
        self._check_two_plane_keys()
        extra = dict(self.__pydantic_extra__ or {})
        if self.model == "explicit":
            if extra:
                key = sorted(extra)[0]
                raise ValueError(f"unknown key {key!r} = {extra[key]!r}")
            if self.radial_stiffness is None and (self.k_xx is None or self.k_yy is None):
                raise ValueError("radial_stiffness (or k_xx and k_yy) is required for an explicit bearing")
            if self.designation is not None or self.radial_load is not None:
                raise ValueError("designation/radial_load need model = \"tapered-roller\"")
        else:
            given = [k for k in EXPLICIT_COEFFICIENT_KEYS if getattr(self, k) is not None]
            if given:
                raise ValueError(
                    f"key {given[0]!r} = {getattr(self, given[0])!r} and key 'model' = {self.model!r} together: "
                    "give explicit coefficients or a bearing model, not both"
                )
            if self.designation is None:
                raise ValueError("designation is required for model = \"tapered-roller\"")
            from .bearings import OVERRIDABLE_KEYS  # lazy: keeps the file model independent of the bearing model

            for key, value in extra.items():
                if key not in OVERRIDABLE_KEYS:
                    raise ValueError(f"unknown key {key!r} = {value!r} (geometry keys: {', '.join(sorted(OVERRIDABLE_KEYS))})")
                if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
                    raise ValueError(f"key {key!r} = {value!r} must be a finite number")
                if not MIN_GEOMETRY_MAGNITUDE <= abs(value) <= MAX_GEOMETRY_MAGNITUDE and value != 0:
                    raise ValueError(
                        f"key {key!r} = {value!r}: outside the plausible magnitudes "
                        f"{MIN_GEOMETRY_MAGNITUDE:g} .. {MAX_GEOMETRY_MAGNITUDE:g} of a bearing's geometry, material and oil"
                    )
        return self

    def _check_two_plane_keys(self) -> None:
        """Per-direction keys replace the isotropic one, never join it, and come in pairs (a lone
        ``k_xx`` next to a computed or forgotten ``k_yy`` is a typo more often than a model)."""
        for iso, pair in (("radial_stiffness", ("k_xx", "k_yy")), ("damping", ("c_xx", "c_yy")),
                          ("support_stiffness", ("support_stiffness_x", "support_stiffness_y")),
                          ("support_damping", ("support_damping_x", "support_damping_y"))):
            given = [k for k in pair if getattr(self, k) is not None]
            if not given:
                continue
            iso_value = getattr(self, iso)
            if iso in self.model_fields_set and iso_value is not None:
                raise ValueError(
                    f"key {given[0]!r} = {getattr(self, given[0])!r} and key {iso!r} = {iso_value!r} together: "
                    f"give {iso} or {pair[0]} and {pair[1]}, not both"
                )
            # a tapered-roller bearing computes k_t and C: a per-direction key there replaces the
            # computed value in that direction only (README "Two-plane reference model")
            if len(given) == 1 and not (self.model == "tapered-roller" and iso in ("radial_stiffness", "damping")):
                missing = pair[1] if given[0] == pair[0] else pair[0]
                raise ValueError(f"key {given[0]!r} = {getattr(self, given[0])!r} without key {missing!r}: give both directions")
        damped_pedestal = self.support_damping or self.support_damping_x is not None or self.support_damping_y is not None
        if not self.has_pedestal and (damped_pedestal or self.support_mass):
            raise ValueError("support_damping/support_mass need support_stiffness (a pedestal)")

    @property
    def has_pedestal(self) -> bool:
        """Whether the bearing sits on a flexible support (``support_stiffness`` or its ``_x``/``_y``)."""
        return self.support_stiffness is not None or self.support_stiffness_x is not None

    @property
    def geometry_overrides(self) -> dict[str, Any]:
        return dict(self.__pydantic_extra__ or {})


#: Magnitudes of tapered-roller geometry overrides (lengths [m] ~1e-3, E [Pa] ~2e11, viscosity
#: [Pa s] ~1e-2, pressure-viscosity [1/Pa] ~2e-8, Kraemer ratio [s] ~1e-5): a common envelope that
#: keeps the bearing model's products finite; the bearing model checks each key's own bounds.
MIN_GEOMETRY_MAGNITUDE = 1.0e-12
MAX_GEOMETRY_MAGNITUDE = 1.0e13


class ExtraLoadTable(_Table):
    """A static radial load on the shaft (e.g. a belt pull at the pulley) [N], for bearing load cases."""

    name: Name
    position: Length
    force: _bounded(-MAX_FORCE_N, MAX_FORCE_N)  # [N]
    direction_deg: Angle = 0.0  # angle of the force from straight down (gravity): 0 down, 90 horizontal


class SensorTable(_Table):
    name: KeyName
    position: Length
    quantity: Literal["acceleration", "velocity", "displacement"] = "acceleration"
    location: Literal["shaft", "housing"] = "shaft"  # housing: on a bearing's pedestal
    angle_deg: Angle = 0.0  # mounting angle from the keyphasor probe, direction of rotation (interfaces.md "Phase")


class UnbalanceTable(_Table):
    disk: Name | None = None
    position: Length | None = None
    magnitude: _bounded(0.0, MAX_UNBALANCE_KG_M, lo_open=True)  # [kg m]
    phase_deg: Angle = 0.0

    @model_validator(mode="after")
    def _one_location(self):
        if (self.disk is None) == (self.position is None):
            raise ValueError("give exactly one of disk or position")
        return self


#: Correction radius [m]: a balancing weight sits on the rotor, within the largest disk the format
#: accepts (``MAX_DIAMETER_M`` is the shaft's bound; a disk is larger than its shaft).
MAX_CORRECTION_RADIUS_M = 10.0


class BalancingPlaneTable(_Table):
    """Where correction weights go (rotor-format.md, reserved names; default: every disk)."""

    name: Name | None = None  # default: the disk's name, else "plane@POSITION"
    disk: Name | None = None
    position: Length | None = None
    radius: _bounded(0.0, MAX_CORRECTION_RADIUS_M, lo_open=True) | None = None  # [m]

    @model_validator(mode="after")
    def _one_location(self):
        if (self.disk is None) == (self.position is None):
            raise ValueError("give exactly one of disk or position")
        return self


class RotorFile(_Table):
    rotor: RotorTable
    material: _entries(MaterialTable) = []
    segment: _entries(SegmentTable, min_length=1)
    disk: _entries(DiskTable) = []
    bearing: _entries(BearingTable) = []
    sensor: _entries(SensorTable) = []
    unbalance: _entries(UnbalanceTable) = []
    load: _entries(ExtraLoadTable) = []
    balancing_plane: _entries(BalancingPlaneTable) = []

    @property
    def shaft_length_m(self) -> float:
        return float(sum(s.length for s in self.segment))


def _describe(source: str, loc: tuple, data: dict) -> str:
    """``file: [[bearing]] #2 ('DE') key 'position'`` from a pydantic error location."""
    parts = [str(source) + ":"]
    if not loc:
        return parts[0]
    table = loc[0]
    rest = list(loc[1:])
    entry = None
    if rest and isinstance(rest[0], int):
        index = rest.pop(0)
        try:
            entry = data[table][index]
        except (KeyError, IndexError, TypeError):
            entry = None
        label = f"[[{table}]] #{index + 1}"
        if isinstance(entry, dict) and "name" in entry:
            label += f" ({entry['name']!r})"
        parts.append(label)
    else:
        parts.append(f"[[{table}]]" if isinstance(data.get(table) if isinstance(data, dict) else None, list) else f"[{table}]")
    if rest:
        parts.append("key " + repr(rest[0]) + "".join(f"[{p}]" for p in rest[1:]))
    return " ".join(parts)


def _lookup(data: Any, loc: tuple) -> Any:
    for part in loc:
        try:
            data = data[part]
        except (KeyError, IndexError, TypeError):
            return None
    return data


def _check_consistency(source: str, rf: RotorFile) -> None:
    """Cross-table checks pydantic field validators cannot see."""
    length = rf.shaft_length_m
    if length > MAX_SHAFT_LENGTH_M:
        raise RotorFileError(
            f"{source}: [[segment]] key 'length': the segments add up to {length:g} m, longer than the "
            f"{MAX_SHAFT_LENGTH_M:g} m a rotor file may describe"
        )
    materials = {"steel"} | {m.name for m in rf.material}
    seen_materials: set[str] = set()
    for i, mat in enumerate(rf.material):
        if mat.name in seen_materials:
            raise RotorFileError(f"{source}: [[material]] #{i + 1} key 'name' = {mat.name!r}: duplicate name")
        seen_materials.add(mat.name)
    for i, seg in enumerate(rf.segment):
        if seg.material not in materials:
            raise RotorFileError(
                f"{source}: [[segment]] #{i + 1} key 'material' = {seg.material!r}: unknown material "
                f"(known: {', '.join(sorted(materials))})"
            )
    tol = 1e-12 * max(length, 1.0)
    for table in ("disk", "bearing", "sensor", "load"):
        names: set[str] = set()
        for i, entry in enumerate(getattr(rf, table)):
            label = f"{source}: [[{table}]] #{i + 1} ({entry.name!r})"
            if entry.name in names:
                raise RotorFileError(f"{label} key 'name' = {entry.name!r}: duplicate name")
            names.add(entry.name)
            if entry.position > length + tol:
                raise RotorFileError(
                    f"{label} key 'position' = {entry.position!r}: outside the shaft (0 .. {length:g} m)"
                )
    if len(rf.bearing) < 2:
        raise RotorFileError(f"{source}: [[bearing]]: {len(rf.bearing)} bearing(s) given; a rotor needs at least two supports")
    pedestal_positions = [b.position for b in rf.bearing if b.has_pedestal]
    for i, sensor in enumerate(rf.sensor):
        if sensor.location == "housing" and not any(abs(sensor.position - x) <= 1e-3 for x in pedestal_positions):
            raise RotorFileError(
                f"{source}: [[sensor]] #{i + 1} ({sensor.name!r}) key 'location' = 'housing': no bearing with "
                f"support_stiffness (a pedestal) at position {sensor.position!r}"
            )
    disks = {d.name for d in rf.disk}
    for i, unb in enumerate(rf.unbalance):
        label = f"{source}: [[unbalance]] #{i + 1}"
        if unb.disk is not None and unb.disk not in disks:
            raise RotorFileError(f"{label} key 'disk' = {unb.disk!r}: no such disk (known: {', '.join(sorted(disks)) or 'none'})")
        if unb.position is not None and unb.position > length + tol:
            raise RotorFileError(f"{label} key 'position' = {unb.position!r}: outside the shaft (0 .. {length:g} m)")
    plane_names: set[str] = set()
    for i, plane in enumerate(rf.balancing_plane):
        label = f"{source}: [[balancing_plane]] #{i + 1}" + (f" ({plane.name!r})" if plane.name else "")
        if plane.disk is not None and plane.disk not in disks:
            raise RotorFileError(f"{label} key 'disk' = {plane.disk!r}: no such disk (known: {', '.join(sorted(disks)) or 'none'})")
        if plane.position is not None and plane.position > length + tol:
            raise RotorFileError(f"{label} key 'position' = {plane.position!r}: outside the shaft (0 .. {length:g} m)")
        name = plane.name or plane.disk or f"plane@{plane.position:g}"
        if name in plane_names:
            raise RotorFileError(f"{label} key 'name' = {name!r}: duplicate plane name")
        plane_names.add(name)
    lo, hi = rf.rotor.speed_range_rpm
    if not lo <= rf.rotor.working_speed_rpm <= hi:
        raise RotorFileError(
            f"{source}: [rotor] key 'working_speed_rpm' = {rf.rotor.working_speed_rpm!r}: outside speed_range_rpm [{lo}, {hi}]"
        )


def parse_rotor_file(data: dict, source: str = "<rotor>") -> RotorFile:
    """Validate an already-parsed TOML document. Raises :class:`RotorFileError`."""
    try:
        rf = RotorFile.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = tuple(err["loc"])
        where = _describe(source, loc, data)
        value = _lookup(data, loc)
        msg = err["msg"].removeprefix("Value error, ")
        if err["type"] == "extra_forbidden":
            raise RotorFileError(f"{where} = {value!r}: unknown key (a typo must not change the model)") from None
        if err["type"] == "missing":
            raise RotorFileError(f"{where}: required key is missing") from None
        shown = f" = {value!r}" if value is not None and err["type"] != "value_error" else ""
        if isinstance(value, bool) and err["type"] in ("float_type", "int_type"):
            msg = "a boolean is not a number"
        elif isinstance(value, str) and err["type"] == "bool_type":
            msg = "a string is not a boolean (write true or false, without quotes)"
        elif err["type"] in ("less_than_equal", "less_than", "greater_than_equal", "greater_than", "too_long"):
            msg += ' (limits: README "Limits of a rotor file")'
        raise RotorFileError(f"{where}{shown}: {msg}") from None
    _check_consistency(source, rf)
    return rf


def load_rotor_file(path) -> RotorFile:
    """Read and validate a rotor TOML file. Raises :class:`RotorFileError` naming file, table, key, value."""
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise RotorFileError(f"{path}: cannot read rotor file ({exc})") from exc
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise RotorFileError(f"{path}: not valid TOML ({exc})") from exc
    return parse_rotor_file(data, source=str(path))
