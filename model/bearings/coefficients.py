"""The bearing station coefficients k_t, k_r and C (paper Eqs. 7-9) for one load case."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from ..errors import BearingModelError
from .bending import DEFAULT_SLICE_COUNT, PAPER_TOLERANCE, solve_slices
from .damping import kraemer_damping_n_s_m, series_damping_n_s_m
from .geometry import TaperedRollerGeometry
from .radial import (
    elastic_compliance_m_n,
    eq8_coefficients,
    film_coefficient_m_n013,
    film_compliance_m_n,
    film_thickness_m,
    palmgren_radial_stiffness_n_m,
    radial_stiffness_n_m,
)

@dataclass(frozen=True)
class BearingCoefficients:
    """Station coefficients of one tapered roller bearing and the load case behind them (SI).

    Attributes
    ----------
    radial_stiffness_n_m : k_t, Eq. 8 with the film term [N/m].
    bending_stiffness_n_m_rad : k_r = dM/dtheta, Eqs. 1-7 [N m/rad].
    damping_n_s_m : C', Eq. 9 [N s/m].
    radial_load_n : F_r, static radial load of the bearing [N].
    speed_rpm : shaft speed for the film term [rpm].
    tilt_rad : operating tilt at which k_r is the tangent [rad].
    eq8_m_m_n, eq8_n_m_n : m and n of Eq. 8 [m/N] (SI evaluation, see radial.py).
    film_coefficient_m_n013 : C of Eq. 8 [m N^0.13].
    film_thickness_cone_m, film_thickness_cup_m : Dowson-Higginson minimum film at the most
        loaded roller [m].
    contact_compliance_m_n, film_compliance_m_n : the two parts of Eq. 8's denominator [m/N].
    film_damping_n_s_m, structural_damping_n_s_m : C1 and C2 of Eq. 9 [N s/m] (inf = absent).
    radial_deflection_m : delta_r of the slice model [m].
    moment_nm : M of Eq. 6 at the operating tilt [N m].
    max_roller_load_n : largest roller normal load [N].
    contacting_rollers : rollers carrying load [-].
    slice_radial_stiffness_n_m : dF/d delta_r of the slice model at fixed tilt [N/m] (cross-check
        of Eq. 8).
    palmgren_radial_stiffness_n_m : Palmgren's zero-clearance stiffness at F_r [N/m] (sanity bound).
    slice_count, tolerance, iterations : numerics of the slice model.
    geometry : the bearing geometry used.
    """

    radial_stiffness_n_m: float
    bending_stiffness_n_m_rad: float
    damping_n_s_m: float
    radial_load_n: float
    speed_rpm: float
    tilt_rad: float
    eq8_m_m_n: float
    eq8_n_m_n: float
    film_coefficient_m_n013: float
    film_thickness_cone_m: float
    film_thickness_cup_m: float
    contact_compliance_m_n: float
    film_compliance_m_n: float
    film_damping_n_s_m: float
    structural_damping_n_s_m: float
    radial_deflection_m: float
    moment_nm: float
    max_roller_load_n: float
    contacting_rollers: int
    slice_radial_stiffness_n_m: float
    palmgren_radial_stiffness_n_m: float
    slice_count: int
    tolerance: float
    iterations: int
    geometry: TaperedRollerGeometry

    def to_dict(self) -> dict:
        """JSON-ready dict; the geometry nested; an infinite damping path becomes None."""
        out = asdict(self)
        for key, value in out.items():
            if isinstance(value, float) and math.isinf(value):
                out[key] = None
        return out


def tapered_roller_coefficients(
    geometry: TaperedRollerGeometry,
    radial_load_n: float,
    speed_rpm: float,
    *,
    tilt_rad: float = 0.0,
    slice_count: int = DEFAULT_SLICE_COUNT,
    tolerance: float = PAPER_TOLERANCE,
) -> BearingCoefficients:
    """k_t (Eq. 8), k_r (Eqs. 1-7) and C' (Eq. 9) of a tapered roller bearing at one load case.

    Parameters
    ----------
    geometry : the bearing (see :func:`catalogue_geometry`).
    radial_load_n : static radial load F_r [N], > 0 (weight share plus extra loads such as belt pull).
    speed_rpm : shaft speed [rpm], >= 0; sets the film term (0 = no film).
    tilt_rad : static tilt of the shaft in the bearing [rad] at which k_r is the tangent; 0 (the
        default) gives the small-vibration stiffness about the untilted state.
    slice_count : slices per roller n.
    tolerance : relative convergence of M between iterations (the paper's 2e-4).

    Raises
    ------
    BearingModelError : non-positive or non-finite load, negative speed, or a load outside the
        range of the model (the message names the value).
    """
    if isinstance(radial_load_n, bool) or not isinstance(radial_load_n, (int, float)) or not math.isfinite(radial_load_n) or radial_load_n <= 0.0:
        raise BearingModelError(
            f"bearing '{geometry.designation}': radial_load_n = {radial_load_n!r}; the tapered-roller model needs a positive radial load [N]"
        )
    if isinstance(speed_rpm, bool) or not isinstance(speed_rpm, (int, float)) or not math.isfinite(speed_rpm) or speed_rpm < 0.0:
        raise BearingModelError(f"bearing '{geometry.designation}': speed_rpm = {speed_rpm!r}; need a finite speed >= 0 [rpm]")
    radial_load_n = float(radial_load_n)
    m, n = eq8_coefficients(geometry)
    film = film_coefficient_m_n013(geometry, speed_rpm)
    radial = radial_stiffness_n_m(radial_load_n, m, n, film)
    contact_compliance = elastic_compliance_m_n(radial_load_n, m, n)
    film_compliance = film_compliance_m_n(radial_load_n, film)
    film_damping = geometry.film_damping_n_s_m
    if film_damping is None:
        film_damping = kraemer_damping_n_s_m(geometry.damping_stiffness_ratio_s, film_compliance)
    structural_damping = geometry.structural_damping_n_s_m
    if structural_damping is None:
        structural_damping = kraemer_damping_n_s_m(geometry.damping_stiffness_ratio_s, contact_compliance)
    damping = series_damping_n_s_m(film_damping, structural_damping)
    slices = solve_slices(geometry, radial_load_n, tilt_rad, slice_count=slice_count, tolerance=tolerance)
    film_cone, film_cup = film_thickness_m(geometry, radial_load_n, speed_rpm)
    return BearingCoefficients(
        radial_stiffness_n_m=radial,
        bending_stiffness_n_m_rad=slices.bending_stiffness_n_m_rad,
        damping_n_s_m=damping,
        radial_load_n=radial_load_n,
        speed_rpm=float(speed_rpm),
        tilt_rad=float(tilt_rad),
        eq8_m_m_n=m,
        eq8_n_m_n=n,
        film_coefficient_m_n013=film,
        film_thickness_cone_m=film_cone,
        film_thickness_cup_m=film_cup,
        contact_compliance_m_n=contact_compliance,
        film_compliance_m_n=film_compliance,
        film_damping_n_s_m=float(film_damping),
        structural_damping_n_s_m=float(structural_damping),
        radial_deflection_m=slices.radial_deflection_m,
        moment_nm=slices.moment_nm,
        max_roller_load_n=slices.max_roller_load_n,
        contacting_rollers=slices.contacting_rollers,
        slice_radial_stiffness_n_m=slices.radial_stiffness_n_m,
        palmgren_radial_stiffness_n_m=palmgren_radial_stiffness_n_m(geometry, radial_load_n),
        slice_count=slice_count,
        tolerance=tolerance,
        iterations=slices.iterations,
        geometry=geometry,
    )
