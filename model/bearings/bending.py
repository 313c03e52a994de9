"""Bending (tilt) stiffness of a tapered roller bearing by roller slicing (paper Eqs. 1-4, 6, 7).

How the paper's terse equations are read here, and why
--------------------------------------------------------
Kinematics (Eqs. 1-4). The cup is fixed; the cone (with the shaft) moves by a radial displacement
``delta_r`` along the load line and tilts by ``theta`` about an axis perpendicular to the load plane
through the bearing's pressure centre ``O`` (the point where the contact normal through the rollers'
mid-length meets the bearing axis). Each roller is cut into ``n`` slices along its generatrix; slice
``i`` sits at ``x_i = (i - 1/2) L / n - L / 2`` from the roller's mid-length. Roller ``j`` sits at
azimuth ``psi_j = j psi``, ``psi = 2 pi / Z``, measured from the load line. A rigid-ring motion then
gives the normal approach of slice ``(j, i)``

    delta_ji = (delta_r cos(alpha) + theta x_i) cos(psi_j),             q_ji = 0 where delta_ji <= 0,

because the radial displacement projects on the contact normal with ``cos alpha`` and the
rotation about ``O`` moves a point of the raceway along the normal by ``theta`` times its distance
from ``O`` measured along the generatrix, which is ``x_i`` by the choice of ``O``; both in-plane
motions project on roller ``j``'s plane with ``cos psi_j`` (Eqs. 3-4).
- Lower half circle (``cos psi_j > 0``, the "bottom rollers" of Eq. 2): ``delta_r`` compresses them
  and the tilt adds ``theta x``. Eq. 2's ``delta_r + i theta L / n`` is this with the roller end
  ``x = -L/2`` as origin: the paper's ``delta_r`` is the approach at that end.
- Upper half circle (``cos psi_j < 0``, Eq. 1): the radial displacement lifts them off by
  ``delta_r cos(alpha) |cos psi_j|`` and the tilt presses the half ``x < 0`` against the cup.
  Eq. 1, ``theta (L/2 - x)`` on ``x in [0, L/2]``, is this case with ``delta_r = 0``: the paper's
  upper rollers stay in contact, as in a bearing set to zero clearance with no radial load.
  Here the rings are rigid and the same ``delta_r`` acts on every roller, so the upper rollers take
  load only when the tilt exceeds ``delta_r cos(alpha) / (L/2)`` (about 2.5e-4 rad for the 30218 at
  3 kN). This is the one place the paper's equations are changed, and it is why the paper's Eq. 1
  must not be used literally with a radial load: it would press the upper rollers into a ring that
  has moved away from them.
- Slices are centred, ``(i - 1/2) L / n``, not at the paper's ``i L / n``: end-point slices are
  lopsided and would produce a moment at zero tilt.

Load per slice (Eq. 5): ``q_ji`` by inverting the line-contact law (:mod:`.hertz`); the slice force
is ``q_ji L / n`` (Eq. 6 as printed sums ``q`` [N/m] times an arm [m], which is a force; the slice
length ``L / n`` makes it a moment).

Radial equilibrium: ``F_r = sum_j sum_i q_ji (L/n) cos(alpha) cos(psi_j)`` fixes ``delta_r`` for a
given load and tilt. The paper leaves this implicit; without it ``delta_r`` has no value.

Moment (Eq. 6): ``M = M_1 + M_2 = sum_j sum_i q_ji (L/n) x_i cos(psi_j)`` (upper and lower rollers
both contribute with the same sign, as in the paper's ``M_1 + M_2``). The arm ``x_i cos psi_j`` is
``d delta_ji / d theta``: the moment is the work-conjugate of the tilt, so the bearing's stiffness
matrix is symmetric. The paper prints the arm ``L - i L / n + D_0 sin(alpha)``: the perpendicular
distance from a point on the bearing axis in the plane of the roller end (where the raceway radius
is ``D_0``) to the line of action of the normal force at slice ``i``. That arm differs from ``x_i``
by a constant per roller, so it shifts ``M`` by the moment of the contact forces about a different
point; at constant radial load (the condition under which Eq. 7 differentiates) that shift does not
depend on ``theta`` to first order at zero tilt, so ``k_r`` is unchanged. ``x_i`` is used because
it is the arm consistent with the kinematics above, it makes ``M(0) = 0`` and ``M(-theta) =
-M(theta)``, and it gives the moment about the point where the TMM station is placed. The paper
also omits the ``cos psi_j`` projection of each roller's moment onto the tilt axis; it is kept.

Iteration (the paper's tolerance): Newton-Raphson on ``delta_r`` (the slice loads themselves by
Newton on Eq. 5) until successive ``M`` and ``delta_r`` change by less than ``tolerance`` relative
(default 2e-4, the paper's) and the radial force residual is below ``tolerance F_r``.

Stiffness (Eq. 7): ``k_r = dM/dtheta`` at constant radial load, evaluated exactly at the converged
state by implicit differentiation (no finite-difference step): with ``s_ji = dq/d delta`` per slice,
``M_theta = sum s x^2 c^2 dx``, ``M_delta = F_theta = sum s x cos(alpha) c^2 dx``,
``F_delta = sum s cos^2(alpha) c^2 dx`` (``c = cos psi_j``, ``dx = L/n``), and
``k_r = M_theta - M_delta F_theta / F_delta``. At zero tilt the coupling vanishes and
``k_r = M_theta``. ``F_delta`` is the slice model's own radial stiffness (tilt held), reported for
comparison with Eq. 8.

Not modelled (as in the paper): roller crowning (profiling would soften the edge-loaded slices),
ring flexibility, centrifugal roller loads, the rib contact, clearance or preload other than zero,
and the cage position (the rollers are phased with one roller on the load line; ``phase_rad``
shifts them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import BearingModelError
from .geometry import TaperedRollerGeometry
from .hertz import approach_m, compliance_m2_n, line_contact_coefficients, load_per_length_n_m

PAPER_TOLERANCE = 2e-4  # relative change of M between iterations (paper Sec. 2.2)
DEFAULT_SLICE_COUNT = 40
MAX_ITERATIONS = 100
# Stribeck-Palmgren: Q_max = 4.08 F_r / (Z cos alpha) for line contact at zero clearance
# (standards.md). Only the starting value of the Newton iteration here.
STRIBECK_LINE_CONTACT = 4.08


@dataclass(frozen=True)
class SliceSolution:
    """Converged state of the sliced bearing at one radial load and tilt (SI units).

    Attributes
    ----------
    radial_load_n : F_r, the radial load the state carries [N].
    tilt_rad : theta, tilt of the cone relative to the cup [rad].
    radial_deflection_m : delta_r, radial displacement of the cone [m].
    moment_nm : M of Eq. 6 [N m].
    load_per_length_n_m : (Z, n) slice loads q_ji [N/m].
    roller_loads_n : (Z,) normal load of each roller [N].
    bending_stiffness_n_m_rad : k_r = dM/dtheta at constant radial load (Eq. 7) [N m/rad].
    radial_stiffness_n_m : dF_r/d delta_r at constant tilt [N/m].
    coupling_n_rad : dF_r/d theta = dM/d delta_r [N/rad] (0 at zero tilt).
    iterations : outer Newton iterations used.
    """

    radial_load_n: float
    tilt_rad: float
    radial_deflection_m: float
    moment_nm: float
    load_per_length_n_m: np.ndarray
    roller_loads_n: np.ndarray
    bending_stiffness_n_m_rad: float
    radial_stiffness_n_m: float
    coupling_n_rad: float
    iterations: int

    @property
    def max_roller_load_n(self) -> float:
        """Largest roller normal load [N]."""
        return float(np.max(self.roller_loads_n))

    @property
    def contacting_rollers(self) -> int:
        """Number of rollers carrying any load [-]."""
        return int(np.count_nonzero(self.roller_loads_n > 0.0))


def slice_positions_m(roller_length_m: float, slice_count: int) -> np.ndarray:
    """x_i [m]: slice centres along the generatrix, from the roller's mid-length, shape (n,)."""
    return ((np.arange(slice_count) + 0.5) / slice_count - 0.5) * roller_length_m


def roller_azimuths_rad(roller_count: int, phase_rad: float = 0.0) -> np.ndarray:
    """psi_j = j 2 pi / Z + phase [rad], from the load line, shape (Z,)."""
    return 2.0 * np.pi * np.arange(roller_count) / roller_count + phase_rad


def slice_approach_m(radial_deflection_m: float, tilt_rad: float, x_m: np.ndarray, cos_psi: np.ndarray, cos_alpha: float) -> np.ndarray:
    """delta_ji = (delta_r cos(alpha) + theta x_i) cos(psi_j) [m], shape (Z, n) (Eqs. 1-4)."""
    return (radial_deflection_m * cos_alpha + tilt_rad * x_m[np.newaxis, :]) * cos_psi[:, np.newaxis]


def _check_inputs(radial_load_n: float, tilt_rad: float, slice_count: int, tolerance: float) -> None:
    if not (isinstance(radial_load_n, (int, float)) and math.isfinite(radial_load_n)) or radial_load_n <= 0.0:
        raise BearingModelError(f"radial_load_n = {radial_load_n!r}: the bearing model needs a positive radial load [N]")
    if not math.isfinite(tilt_rad):
        raise BearingModelError(f"tilt_rad = {tilt_rad!r} is not finite")
    if not isinstance(slice_count, int) or slice_count < 2:
        raise BearingModelError(f"slice_count = {slice_count!r}: need an integer >= 2")
    if not 0.0 < tolerance < 0.1:
        raise BearingModelError(f"tolerance = {tolerance!r}: need 0 < tolerance < 0.1")


def solve_slices(
    geometry: TaperedRollerGeometry,
    radial_load_n: float,
    tilt_rad: float = 0.0,
    *,
    slice_count: int = DEFAULT_SLICE_COUNT,
    tolerance: float = PAPER_TOLERANCE,
    phase_rad: float = 0.0,
) -> SliceSolution:
    """Slice loads, moment and tangent stiffnesses at radial load F_r [N] and tilt theta [rad].

    See the module docstring for the equations. Vectorised over rollers and slices: one Newton
    step on ``delta_r`` is a handful of numpy operations on a (Z, n) array.
    """
    _check_inputs(radial_load_n, tilt_rad, slice_count, tolerance)
    a, b = line_contact_coefficients(geometry)
    cos_alpha = math.cos(geometry.contact_angle_rad)
    x = slice_positions_m(geometry.roller_length_m, slice_count)
    cos_psi = np.cos(roller_azimuths_rad(geometry.roller_count, phase_rad))
    dx = geometry.roller_length_m / slice_count
    weight_sq = cos_psi[:, np.newaxis] ** 2 * dx  # c_j^2 dx: both projections and the slice length

    # Start from Stribeck's maximum roller load spread evenly along the roller.
    q_max_start = STRIBECK_LINE_CONTACT * radial_load_n / (geometry.roller_count * cos_alpha * geometry.roller_length_m)
    deflection = float(approach_m(q_max_start, a, b)) / cos_alpha
    lower, upper = 0.0, math.inf  # bracket on delta_r: F(lower) < F_r <= F(upper)
    previous_moment = None
    for iteration in range(1, MAX_ITERATIONS + 1):
        q = load_per_length_n_m(slice_approach_m(deflection, tilt_rad, x, cos_psi, cos_alpha), a, b)
        slice_force = q * dx
        force = float(np.sum(slice_force * cos_psi[:, np.newaxis])) * cos_alpha
        moment = float(np.sum(slice_force * cos_psi[:, np.newaxis] * x[np.newaxis, :]))
        stiffness = np.where(q > 0.0, 1.0 / compliance_m2_n(q, a, b), 0.0)  # s = dq/d delta [N/m^2]
        force_stiffness = float(np.sum(stiffness * weight_sq)) * cos_alpha**2
        residual = force - radial_load_n
        if residual < 0.0:
            lower = max(lower, deflection)
        else:
            upper = min(upper, deflection)
        step = residual / force_stiffness if force_stiffness > 0.0 else -deflection
        proposal = deflection - step
        if not lower < proposal < upper:  # keep Newton inside the bracket
            proposal = 0.5 * (lower + upper) if math.isfinite(upper) else 2.0 * max(deflection, lower)
        moment_settled = previous_moment is not None and abs(moment - previous_moment) <= tolerance * max(abs(moment), 1e-12 * radial_load_n * geometry.roller_length_m)
        if moment_settled and abs(step) <= tolerance * deflection and abs(residual) <= tolerance * radial_load_n:
            break
        previous_moment = moment
        deflection = proposal
    else:
        raise BearingModelError(
            f"bearing '{geometry.designation}': radial equilibrium did not converge in {MAX_ITERATIONS} "
            f"iterations at radial_load_n = {radial_load_n!r}, tilt_rad = {tilt_rad!r}"
        )

    moment_tilt = float(np.sum(stiffness * weight_sq * x[np.newaxis, :] ** 2))
    coupling = float(np.sum(stiffness * weight_sq * x[np.newaxis, :])) * cos_alpha
    bending = moment_tilt - coupling * coupling / force_stiffness
    return SliceSolution(
        radial_load_n=float(radial_load_n),
        tilt_rad=float(tilt_rad),
        radial_deflection_m=deflection,
        moment_nm=moment,
        load_per_length_n_m=q,
        roller_loads_n=np.sum(slice_force, axis=1),
        bending_stiffness_n_m_rad=bending,
        radial_stiffness_n_m=force_stiffness,
        coupling_n_rad=coupling,
        iterations=iteration,
    )


def bearing_moment_nm(geometry: TaperedRollerGeometry, radial_load_n: float, tilt_rad: float, **options) -> float:
    """M(theta) of Eq. 6 [N m] at constant radial load F_r [N] (keyword options of solve_slices)."""
    return solve_slices(geometry, radial_load_n, tilt_rad, **options).moment_nm


def bending_stiffness_n_m_rad(geometry: TaperedRollerGeometry, radial_load_n: float, tilt_rad: float = 0.0, **options) -> float:
    """k_r = dM/dtheta [N m/rad] at F_r [N] and operating tilt theta [rad] (Eq. 7)."""
    return solve_slices(geometry, radial_load_n, tilt_rad, **options).bending_stiffness_n_m_rad
