"""Tapered roller bearing geometry and the catalogue estimate of its internal dimensions.

The boundary dimensions of a catalogue bearing (bore d, outside diameter D, width T, cone width B,
cup width C, calculation factor e) are published; the internal dimensions that the paper's model
needs (roller count Z, effective roller length L, mean roller diameter, half cone angle beta) are
not. :func:`estimate_internal_geometry` estimates them by the rule below; every value can be
overridden (a rotor file's ``[[bearing]]`` table with ``model = "tapered-roller"`` may set any key in
:data:`OVERRIDABLE_KEYS`).

Estimation rule (each step is the source or the stated assumption):

1. Cup contact angle ``alpha = atan(e / 1.5)``: ISO 281 defines ``e = 1.5 tan(alpha)`` for
   single-row tapered roller bearings (standards.md, "Catalogue data, 30218").
2. Pitch (mean) diameter ``d_m = (d + D) / 2``: the bearing mean diameter that bearing catalogues use
   in their friction and speed-rating models (SKF: ``dm = 0.5 (d + D)``).
3. Mean roller diameter ``D_w = 0.25 (D - d)``: half of the radial section ``(D - d) / 2``; the other
   half is cup and cone wall. Assumption, not a published value (the analogous ball-bearing rule,
   ``D_w ~ 0.3 (D - d)``, leaves no room for a cone rib).
4. Effective roller length ``L = 0.8 C``: the cup width less the roller end chamfers and the
   crowned ends that carry no load. Assumption.
5. Roller count ``Z = floor(pi d_m / (1.15 D_w))``: rollers at the pitch circle spaced by their own
   diameter plus a cage bar of 15 % of it. Assumption.
6. Half cone angle ``beta`` from the on-apex condition (the generatrices of cup, cone and roller meet
   at one point on the bearing axis, the condition for pure rolling; Harris & Kotzalas, Rolling
   Bearing Analysis, ch. 2): with the roller axis inclined at ``alpha - beta`` and its mid-length on
   the pitch circle, ``tan(beta) = D_w sin(alpha - beta) / d_m``, solved by fixed point.

For the 30218 this gives d_m 125 mm, D_w 17.5 mm, L 20.8 mm, Z 19, alpha 15.64 deg, beta 1.90 deg.
Conventions: ``alpha`` is the cup (outer raceway) contact angle, the catalogue's contact angle;
the cone (inner raceway) angle is ``alpha - 2 beta``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace

from ..errors import BearingModelError

# Estimation-rule ratios (module docstring, steps 3-5). Named so an override is visible.
ROLLER_DIAMETER_PER_SECTION = 0.25  # D_w / (D - d)
ROLLER_LENGTH_PER_CUP_WIDTH = 0.8  # L / C
ROLLER_PITCH_PER_DIAMETER = 1.15  # (pi d_m / Z) / D_w, roller plus cage bar
ISO281_E_PER_TAN_ALPHA = 1.5  # e = 1.5 tan(alpha), ISO 281 (standards.md)

# Material and lubricant defaults.
STEEL_YOUNGS_MODULUS_PA = 2.06e11  # the project's built-in steel (rotor-format.md)
STEEL_POISSON_RATIO = 0.3
# ISO VG 68 mineral oil near 60 degC: about 30 mm^2/s at 870 kg/m^3 (ISO 3448 grade, assumed
# operating temperature). Override with the plant's oil and temperature.
DEFAULT_VISCOSITY_PA_S = 0.026
# Pressure-viscosity coefficient of mineral oils, 1.5e-8 to 2.5e-8 1/Pa (Hamrock, Fundamentals of
# Fluid Film Lubrication, table of lubricant properties); the middle value.
DEFAULT_PRESSURE_VISCOSITY_1_PA = 2.0e-8
# Kraemer's damping rule c = (0.25 ... 2.5) x 1e-5 s x k (standards.md, unconfirmed): the
# logarithmic centre of that range, sqrt(0.25e-5 * 2.5e-5) s.
KRAEMER_RATIO_MIN_S = 0.25e-5
KRAEMER_RATIO_MAX_S = 2.5e-5
DEFAULT_DAMPING_STIFFNESS_RATIO_S = math.sqrt(KRAEMER_RATIO_MIN_S * KRAEMER_RATIO_MAX_S)


@dataclass(frozen=True)
class BoundaryDimensions:
    """Published catalogue dimensions of a single-row tapered roller bearing (SI)."""

    bore_diameter_m: float  # d
    outside_diameter_m: float  # D
    total_width_m: float  # T
    cone_width_m: float  # B
    cup_width_m: float  # C
    calculation_factor_e: float  # e (ISO 281)


# standards.md, "Catalogue data, 30218".
CATALOGUE: dict[str, BoundaryDimensions] = {
    "30218": BoundaryDimensions(
        bore_diameter_m=0.090,
        outside_diameter_m=0.160,
        total_width_m=0.0325,
        cone_width_m=0.030,
        cup_width_m=0.026,
        calculation_factor_e=0.42,
    ),
}


@dataclass(frozen=True)
class TaperedRollerGeometry:
    """Geometry, material and lubricant of one single-row tapered roller bearing (SI units).

    Attributes
    ----------
    designation : catalogue designation or a free label.
    roller_count : Z, number of rollers [-]; roller-to-roller angle psi = 2 pi / Z.
    roller_length_m : L, effective contact length of a roller along its generatrix [m].
    roller_mean_diameter_m : D_w, roller diameter at mid-length [m].
    contact_angle_deg : alpha, cup (outer raceway) contact angle [deg].
    half_cone_angle_deg : beta, half of the roller's cone angle 2 beta [deg].
    pitch_diameter_m : d_m, diameter of the circle through the rollers' mid-length centres [m].
    youngs_modulus_pa, poisson_ratio : elastic constants of rollers and rings [Pa], [-].
    viscosity_pa_s : dynamic viscosity of the oil at the operating temperature [Pa s].
    pressure_viscosity_coefficient_1_pa : Barus pressure-viscosity coefficient [1/Pa].
    damping_stiffness_ratio_s : Kraemer ratio c / k used for the default C1 and C2 [s].
    film_damping_n_s_m : C1 of Eq. 9 [N s/m]; None = Kraemer ratio x film stiffness.
    structural_damping_n_s_m : C2 of Eq. 9 [N s/m]; None = Kraemer ratio x contact stiffness.
    bore_diameter_m, outside_diameter_m, total_width_m : catalogue boundary dimensions the
        estimate came from [m] (informative; None when the geometry was given directly).
    """

    designation: str
    roller_count: int
    roller_length_m: float
    roller_mean_diameter_m: float
    contact_angle_deg: float
    half_cone_angle_deg: float
    pitch_diameter_m: float
    youngs_modulus_pa: float = STEEL_YOUNGS_MODULUS_PA
    poisson_ratio: float = STEEL_POISSON_RATIO
    viscosity_pa_s: float = DEFAULT_VISCOSITY_PA_S
    pressure_viscosity_coefficient_1_pa: float = DEFAULT_PRESSURE_VISCOSITY_1_PA
    damping_stiffness_ratio_s: float = DEFAULT_DAMPING_STIFFNESS_RATIO_S
    film_damping_n_s_m: float | None = None
    structural_damping_n_s_m: float | None = None
    bore_diameter_m: float | None = None
    outside_diameter_m: float | None = None
    total_width_m: float | None = None

    def __post_init__(self) -> None:
        _validate(self)

    # Derived angles and radii, all from the fields above.
    @property
    def contact_angle_rad(self) -> float:
        """alpha, cup contact angle [rad]."""
        return math.radians(self.contact_angle_deg)

    @property
    def half_cone_angle_rad(self) -> float:
        """beta [rad]."""
        return math.radians(self.half_cone_angle_deg)

    @property
    def cone_contact_angle_rad(self) -> float:
        """Cone (inner raceway) contact angle alpha - 2 beta [rad] (on-apex geometry)."""
        return self.contact_angle_rad - 2.0 * self.half_cone_angle_rad

    @property
    def roller_axis_angle_rad(self) -> float:
        """Inclination of the roller axis to the bearing axis, alpha - beta [rad]."""
        return self.contact_angle_rad - self.half_cone_angle_rad

    @property
    def reduced_modulus_pa(self) -> float:
        """E' = E / (1 - nu^2) for rollers and rings of the same steel [Pa].

        Dowson-Higginson's E' (2 / E' = sum (1 - nu_i^2) / E_i) and twice Johnson's E*.
        """
        return self.youngs_modulus_pa / (1.0 - self.poisson_ratio**2)

    def curvature_radii_m(self) -> tuple[float, float, float]:
        """Transverse radii of curvature at mid-length [m]: roller, cone raceway, cup raceway.

        Measured normal to the generatrix (the plane of the 2-D Hertz contact). For a cone of local
        radius r inclined at angle phi, the radius normal to its generatrix is r / cos(phi); the
        cup is concave (returned positive, used with a minus sign where it matters).
        """
        alpha, beta = self.contact_angle_rad, self.half_cone_angle_rad
        roller = 0.5 * self.roller_mean_diameter_m / math.cos(beta)
        axis_angle = self.roller_axis_angle_rad
        centre_radius = 0.5 * self.pitch_diameter_m
        half_diameter = 0.5 * self.roller_mean_diameter_m
        cone = (centre_radius - half_diameter * math.cos(axis_angle)) / math.cos(self.cone_contact_angle_rad)
        cup = (centre_radius + half_diameter * math.cos(axis_angle)) / math.cos(alpha)
        return roller, cone, cup

    def to_dict(self) -> dict:
        """Plain dict of the fields (JSON-ready)."""
        return asdict(self)


# Fields that describe the catalogue entry rather than the model input: overriding them would
# not re-run the estimate and would leave an inconsistent record.
_NOT_OVERRIDABLE = {"designation", "bore_diameter_m", "outside_diameter_m", "total_width_m"}
OVERRIDABLE_KEYS: frozenset[str] = frozenset(f.name for f in fields(TaperedRollerGeometry)) - _NOT_OVERRIDABLE

_OPTIONAL_POSITIVE = ("film_damping_n_s_m", "structural_damping_n_s_m", "bore_diameter_m", "outside_diameter_m", "total_width_m")
_POSITIVE = (
    "roller_length_m",
    "roller_mean_diameter_m",
    "pitch_diameter_m",
    "youngs_modulus_pa",
    "viscosity_pa_s",
    "pressure_viscosity_coefficient_1_pa",
    "damping_stiffness_ratio_s",
)


def _is_real(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _fail(geometry: TaperedRollerGeometry, name: str, why: str) -> None:
    raise BearingModelError(
        f"bearing '{geometry.designation}': {name} = {getattr(geometry, name)!r} {why}"
    )


def _validate(g: TaperedRollerGeometry) -> None:
    """Refuse impossible geometry with a message that names the field and its value."""
    if not isinstance(g.designation, str):
        raise BearingModelError(f"bearing designation must be a string, got {g.designation!r}")
    if not isinstance(g.roller_count, int) or isinstance(g.roller_count, bool):
        _fail(g, "roller_count", "is not an integer")
    if g.roller_count < 3:
        _fail(g, "roller_count", "is below 3: fewer rollers cannot centre the rings")
    for name in _POSITIVE + ("contact_angle_deg", "half_cone_angle_deg", "poisson_ratio"):
        if not _is_real(getattr(g, name)):
            _fail(g, name, "is not a finite number")
    for name in _POSITIVE:
        if getattr(g, name) <= 0.0:
            _fail(g, name, "must be positive")
    for name in _OPTIONAL_POSITIVE:
        value = getattr(g, name)
        if value is not None and (not _is_real(value) or value <= 0.0):
            _fail(g, name, "must be a positive number (or absent)")
    if not 0.0 < g.contact_angle_deg < 90.0:
        _fail(g, "contact_angle_deg", "must lie in (0, 90) deg: alpha <= 0 is not a tapered bearing")
    if g.half_cone_angle_deg <= 0.0:
        _fail(g, "half_cone_angle_deg", "must be positive (beta = 0 is a cylindrical roller)")
    if 2.0 * g.half_cone_angle_deg >= g.contact_angle_deg:
        _fail(g, "half_cone_angle_deg", f"must be below alpha / 2 = {g.contact_angle_deg / 2:.4g} deg (cone angle alpha - 2 beta > 0)")
    if not 0.0 <= g.poisson_ratio < 0.5:
        _fail(g, "poisson_ratio", "must lie in [0, 0.5)")
    if g.roller_mean_diameter_m >= g.pitch_diameter_m:
        _fail(g, "roller_mean_diameter_m", f"must be below pitch_diameter_m = {g.pitch_diameter_m!r}")
    if g.roller_count * g.roller_mean_diameter_m >= math.pi * g.pitch_diameter_m:
        _fail(
            g,
            "roller_count",
            f"rollers of diameter {g.roller_mean_diameter_m!r} m do not fit on a pitch circle of "
            f"{g.pitch_diameter_m!r} m",
        )


def on_apex_half_cone_angle_rad(contact_angle_rad: float, roller_mean_diameter_m: float, pitch_diameter_m: float) -> float:
    """Half cone angle beta [rad] of an on-apex tapered roller (module docstring, step 6).

    Solves ``tan(beta) = D_w sin(alpha - beta) / d_m``; the map is a contraction (its slope is about
    D_w / d_m), so a fixed-point loop of bounded length converges.
    """
    beta = 0.0
    for _ in range(100):
        updated = math.atan(roller_mean_diameter_m * math.sin(contact_angle_rad - beta) / pitch_diameter_m)
        if abs(updated - beta) < 1e-15:
            return updated
        beta = updated
    return beta


def estimate_internal_geometry(designation: str, boundary: BoundaryDimensions) -> TaperedRollerGeometry:
    """Internal geometry estimated from the boundary dimensions (module docstring, steps 1-6)."""
    d, outside = boundary.bore_diameter_m, boundary.outside_diameter_m
    alpha = math.atan(boundary.calculation_factor_e / ISO281_E_PER_TAN_ALPHA)
    pitch = 0.5 * (d + outside)
    roller_diameter = ROLLER_DIAMETER_PER_SECTION * (outside - d)
    roller_length = ROLLER_LENGTH_PER_CUP_WIDTH * boundary.cup_width_m
    roller_count = int(math.floor(math.pi * pitch / (ROLLER_PITCH_PER_DIAMETER * roller_diameter)))
    beta = on_apex_half_cone_angle_rad(alpha, roller_diameter, pitch)
    return TaperedRollerGeometry(
        designation=designation,
        roller_count=roller_count,
        roller_length_m=roller_length,
        roller_mean_diameter_m=roller_diameter,
        contact_angle_deg=math.degrees(alpha),
        half_cone_angle_deg=math.degrees(beta),
        pitch_diameter_m=pitch,
        bore_diameter_m=d,
        outside_diameter_m=outside,
        total_width_m=boundary.total_width_m,
    )


def catalogue_geometry(designation: str, **overrides) -> TaperedRollerGeometry:
    """Geometry of a catalogue bearing, internal dimensions estimated, then ``overrides`` applied.

    Parameters
    ----------
    designation : catalogue designation, e.g. "30218" (see :data:`CATALOGUE`).
    **overrides : any key of :data:`OVERRIDABLE_KEYS` with its SI value.

    Raises
    ------
    BearingModelError : unknown designation, unknown override key, or an impossible value (the
        message names it).
    """
    key = str(designation).strip()
    if key not in CATALOGUE:
        raise BearingModelError(
            f"unknown bearing designation {designation!r}; known designations: {', '.join(sorted(CATALOGUE))}"
        )
    unknown = sorted(set(overrides) - OVERRIDABLE_KEYS)
    if unknown:
        raise BearingModelError(
            f"bearing '{key}': unknown geometry key(s) {', '.join(unknown)}; allowed: {', '.join(sorted(OVERRIDABLE_KEYS))}"
        )
    roller_count = overrides.get("roller_count")
    if isinstance(roller_count, float) and roller_count.is_integer():
        # TOML writes 19 and 19.0 differently; an integral float is unambiguous.
        overrides = {**overrides, "roller_count": int(roller_count)}
    estimate = estimate_internal_geometry(key, CATALOGUE[key])
    return replace(estimate, **overrides) if overrides else estimate
