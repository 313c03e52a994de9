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

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from .errors import RotorFileError

_STRICT = ConfigDict(extra="forbid", frozen=True, strict=False)

PositiveFloat = Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
NonNegativeFloat = Annotated[float, Field(ge=0.0, allow_inf_nan=False)]
FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]

#: Built-in material (rotor-format.md): structural steel.
STEEL = {"name": "steel", "youngs_modulus": 2.06e11, "density": 7850.0, "poisson_ratio": 0.3}


class _Table(BaseModel):
    model_config = _STRICT


class RotorTable(_Table):
    name: Annotated[str, Field(min_length=1, pattern=r"^[A-Za-z0-9_.-]+$")]
    working_speed_rpm: PositiveFloat
    speed_range_rpm: tuple[NonNegativeFloat, PositiveFloat]
    gyroscopic: bool = False  # paper's model: diametral inertia only (Eq. 11), no gyroscopic moment
    speed_dependent_bearings: bool = False  # tapered-roller k_t, C follow the speed (film term); else at working speed

    @field_validator("speed_range_rpm")
    @classmethod
    def _range_not_empty(cls, value):
        if not value[1] > value[0]:
            raise ValueError(f"speed range is empty: upper {value[1]} must exceed lower {value[0]}")
        return value


class MaterialTable(_Table):
    name: Annotated[str, Field(min_length=1)]
    youngs_modulus: PositiveFloat
    density: NonNegativeFloat  # 0 is allowed: a massless shaft, for verification rotors
    poisson_ratio: Annotated[float, Field(ge=0.0, lt=0.5)] = 0.3


class SegmentTable(_Table):
    length: PositiveFloat
    outer_diameter: PositiveFloat
    inner_diameter: NonNegativeFloat = 0.0
    material: str = "steel"
    elements: Annotated[int, Field(ge=1, le=200)] | None = None

    @model_validator(mode="after")
    def _bore_inside(self):
        if self.inner_diameter >= self.outer_diameter:
            raise ValueError(
                f"inner_diameter {self.inner_diameter} must be smaller than outer_diameter {self.outer_diameter}"
            )
        return self


class DiskTable(_Table):
    name: Annotated[str, Field(min_length=1)]
    position: NonNegativeFloat
    mass: PositiveFloat
    polar_inertia: NonNegativeFloat = 0.0
    diametral_inertia: NonNegativeFloat = 0.0
    damping: NonNegativeFloat = 0.0  # [N s/m] external viscous damping to ground (aerodynamic, seal, belt)


class BearingTable(_Table):
    """A bearing station: explicit coefficients, or ``model = "tapered-roller"`` to compute them."""

    model_config = ConfigDict(extra="allow", frozen=True)  # geometry overrides, checked below

    name: Annotated[str, Field(min_length=1)]
    position: NonNegativeFloat
    model: Literal["explicit", "tapered-roller"] = "explicit"
    radial_stiffness: PositiveFloat | None = None  # k_t [N/m]
    bending_stiffness: NonNegativeFloat | None = None  # k_r [N m/rad]
    damping: NonNegativeFloat | None = None  # C [N s/m]
    designation: str | None = None
    radial_load: PositiveFloat | None = None  # [N]; default: static share of the rotor weight
    support_stiffness: PositiveFloat | None = None  # k_s [N/m] of a pedestal in series; None = rigid foundation
    support_damping: NonNegativeFloat = 0.0  # c_s [N s/m] of the pedestal
    support_mass: NonNegativeFloat = 0.0  # m_s [kg], the pedestal's moving mass

    @model_validator(mode="after")
    def _keys_fit_model(self):
        extra = dict(self.__pydantic_extra__ or {})
        if self.model == "explicit":
            if extra:
                key = sorted(extra)[0]
                raise ValueError(f"unknown key {key!r} = {extra[key]!r}")
            if self.radial_stiffness is None:
                raise ValueError("radial_stiffness is required for an explicit bearing")
            if self.designation is not None or self.radial_load is not None:
                raise ValueError("designation/radial_load need model = \"tapered-roller\"")
        else:
            if self.designation is None:
                raise ValueError("designation is required for model = \"tapered-roller\"")
            from .bearings import OVERRIDABLE_KEYS  # lazy: keeps the file model independent of the bearing model

            for key, value in extra.items():
                if key not in OVERRIDABLE_KEYS:
                    raise ValueError(f"unknown key {key!r} = {value!r} (geometry keys: {', '.join(sorted(OVERRIDABLE_KEYS))})")
                if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
                    raise ValueError(f"key {key!r} = {value!r} must be a finite number")
        if self.support_stiffness is None and (self.support_damping or self.support_mass):
            raise ValueError("support_damping/support_mass need support_stiffness (a pedestal)")
        return self

    @property
    def geometry_overrides(self) -> dict[str, Any]:
        return dict(self.__pydantic_extra__ or {})


class ExtraLoadTable(_Table):
    """A static radial load on the shaft (e.g. a belt pull at the pulley) [N], for bearing load cases."""

    name: Annotated[str, Field(min_length=1)]
    position: NonNegativeFloat
    force: FiniteFloat  # [N]
    direction_deg: FiniteFloat = 0.0  # angle of the force from straight down (gravity): 0 down, 90 horizontal


class SensorTable(_Table):
    name: Annotated[str, Field(min_length=1, pattern=r"^[A-Za-z0-9_.-]+$")]
    position: NonNegativeFloat
    quantity: Literal["acceleration", "velocity", "displacement"] = "acceleration"
    location: Literal["shaft", "housing"] = "shaft"  # housing: on a bearing's pedestal


class UnbalanceTable(_Table):
    disk: str | None = None
    position: NonNegativeFloat | None = None
    magnitude: PositiveFloat  # [kg m]
    phase_deg: FiniteFloat = 0.0

    @model_validator(mode="after")
    def _one_location(self):
        if (self.disk is None) == (self.position is None):
            raise ValueError("give exactly one of disk or position")
        return self


class RotorFile(_Table):
    rotor: RotorTable
    material: list[MaterialTable] = []
    segment: Annotated[list[SegmentTable], Field(min_length=1)]
    disk: list[DiskTable] = []
    bearing: list[BearingTable] = []
    sensor: list[SensorTable] = []
    unbalance: list[UnbalanceTable] = []
    load: list[ExtraLoadTable] = []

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
        parts.append(f"[{table}]")
    if rest:
        parts.append("key " + ".".join(repr(p) for p in rest))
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
    pedestal_positions = [b.position for b in rf.bearing if b.support_stiffness is not None]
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
