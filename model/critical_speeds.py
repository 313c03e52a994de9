"""Undamped lateral critical speeds: roots of the frequency determinant (paper Eq. 16).

A vectorized scan of the frequency function and Sylvester's eigenvalue count
(:func:`model.tmm.frequency_function`, one condensation of the dynamic stiffness per call, vectorized
over stations and speeds) brackets every root: where the count is exact (no negative effective
rotary inertia, constant bearing coefficients: :func:`count_is_exact`) on a coarse grid, the count
telling how many roots an interval holds, else on a 5 rpm grid. The brackets are shrunk all at once
on the same function, then polished on the Riccati ``D = det(S_n) prod sign(det A_i)``
(:func:`model.tmm.frequency_determinant`; it has the sign of Eq. 16, changes sign at its roots only
and never at the poles of the Riccati matrix, and does not lose roots to cancellation on many stiff
supports) (:func:`_refine_brackets`). Only lateral (bending) critical speeds are found: torsional
and axial modes are not in this model.
"""

from __future__ import annotations

import numpy as np

from .errors import RotorFileError
from .rotor import Rotor
from .tmm import frequency_determinant, frequency_function, mode_shape
from .units import rad_s_to_rpm, rpm_to_rad_s

#: Scan resolution [rpm]. Two roots closer than this give no sign change between scan points; the
#: eigenvalue count of the same sweep (:func:`model.tmm.frequency_function`) finds such intervals and
#: :func:`separate_close_roots` subdivides them (seen: twin overhung disks on clamping bearings,
#: 12 351.24 and 12 351.56 rpm).
SCAN_STEP_RPM = 5.0
#: Most scan points: beyond 100 000 rpm of range the step grows past 5 rpm instead of the scan's
#: work and memory following the range (a file's ``speed_range_rpm`` is bounded too, by
#: ``rotor_file.MAX_SPEED_RPM``). At 300 000 rpm the step is 15 rpm, still far below the spacing of
#: lateral criticals at such speeds.
MAX_SCAN_POINTS = 20_001
#: Coarsest scan step [rpm]: that of the widest range a rotor file accepts (300 000 rpm over
#: ``MAX_SCAN_POINTS``). A wider range (an API caller's) would hide close pairs of critical speeds
#: between scan points (seen: 0..3e7 rpm on the reference rotor, 1 500 rpm steps, 72 of the FE
#: model's 76 roots), so it is refused instead of answered short.
MAX_SCAN_STEP_RPM = 15.0
#: Most sign changes of Eq. 16 a scan refines (each costs 256 determinant evaluations per pass). A
#: machine with more lateral criticals than this in its range is not one to monitor, and a
#: determinant that changes sign more often than the rotor has modes is numerical noise (seen with
#: the plain transfer-matrix product before the Riccati form: a 20 mm shaft carrying the 264 kg
#: impeller, 8357 sign changes below 300 000 rpm; 5 bearings of 1e12 N/m, 1 152 to 3 256).
MAX_CRITICAL_SPEEDS = 100
ROOT_RTOL = 1e-13
#: Points per bracket in each refinement pass.
_REFINE_POINTS = 256
#: Scan points where the eigenvalue count is exact (:func:`count_is_exact`): the count, not the grid,
#: separates close roots there (:func:`separate_close_roots`), so the grid only has to be coarse.
COUNTED_SCAN_POINTS = 65
#: Relative width to which brackets are shrunk on the scan's function before the Riccati polish:
#: above its round-off near a root (up to 1.4e-6 seen: 3 bearings of 1e12 N/m, 1 600 stations).
#: The polish evaluates ``_POLISH_POINTS`` over the bracket widened by twice its width on either side
#: (a margin of 20 times that round-off), 1e-7 wide after one pass, then interpolates.
_SCAN_RTOL, _POLISH_POINTS = 1e-5, 512
#: Stations times points per pass of the scan's function: its cost per point grows with the stations
#: (each level of the condensation copies its superelements), its fixed cost per call is small; so
#: a pass takes ``_SCAN_BUDGET / (stations x brackets)`` points per bracket, 16 to 256.
_SCAN_BUDGET = 1 << 16
#: Refine until brackets are this narrow (relative), then interpolate linearly: the interpolation
#: error is about width^2 |f''/f'| / 8, below 1e-15 relative for a smooth determinant at 1e-7.
_INTERPOLATE_BELOW = 1e-7


def _refine_brackets(stations, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """:func:`refine_counted_brackets` on the rotor's scan function and Riccati ``D``."""
    return refine_counted_brackets(lambda w: frequency_function(stations, w, count=False)[0],
                                   lambda w: frequency_determinant(stations, w), stations.n_stations, lo, hi)


def refine_counted_brackets(scan, polish, n_stations: int, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Shrink every sign-change bracket ``[lo, hi]`` at once on the scan's function ``scan`` (the
    condensation's, vectorized (n,) -> (n,)) to ``_SCAN_RTOL`` (vectorized subdivisions,
    ``_SCAN_BUDGET``), then polish on ``polish`` (the Riccati ``D``: one pass over the bracket widened
    by twice its width either side, so that the scan function's round-off cannot have moved the root
    out of it) and interpolate the root linearly in the last sub-bracket. Equivalent to Brent's
    method per bracket (the tests compare both to 1e-12) but one call per pass for all roots, instead
    of one per iteration per root. Serves the single-plane criticals and ``model.lateral_tmm``'s."""
    points = int(np.clip(_SCAN_BUDGET // max(1, n_stations * lo.size), 16, _REFINE_POINTS))
    lo, hi = refine_sign_changes(scan, lo, hi, points=points, rtol=_SCAN_RTOL, brackets=True)
    width = hi - lo
    return refine_sign_changes(polish, lo - 2 * width, hi + 2 * width, points=_POLISH_POINTS)


def refine_sign_changes(f, lo: np.ndarray, hi: np.ndarray, points: int = _REFINE_POINTS,
                        rtol: float = _INTERPOLATE_BELOW, brackets: bool = False):
    """Roots of ``f`` (vectorized, (n,) -> (n,) real) in its sign-change brackets ``[lo, hi]``, all at
    once: each pass evaluates ``points`` points per bracket in one call and keeps the sub-bracket
    with the sign change, until brackets are ``rtol`` narrow (relative); then linear interpolation
    (or, with ``brackets``, the final ``(lo, hi)``). Serves the single-plane determinant and
    ``model.lateral_tmm``'s."""
    t = np.linspace(0.0, 1.0, points)
    rows = np.arange(lo.size)
    f_lo = f_hi = None
    for _ in range(12):
        if np.all(hi - lo <= rtol * hi) and (f_lo is not None or brackets):
            break
        grid = lo[:, None] + (hi - lo)[:, None] * t[None, :]
        det = f(grid.ravel()).reshape(grid.shape)
        j = np.argmax(np.sign(det[:, :-1]) * np.sign(det[:, 1:]) <= 0, axis=1)
        lo, hi = grid[rows, j], grid[rows, j + 1]
        f_lo, f_hi = det[rows, j], det[rows, j + 1]
    if brackets:
        return lo, hi
    with np.errstate(invalid="ignore", divide="ignore"):
        root = lo - f_lo * (hi - lo) / (f_hi - f_lo)
    return np.where(np.isfinite(root) & (root >= lo) & (root <= hi), root, 0.5 * (lo + hi))


#: Points added inside an interval whose count holds more roots than its sign changes show, per pass,
#: and the most passes (64^6: a 5 rpm interval down to 1e-10 rpm; closer roots are one double root).
_SEPARATE_POINTS = 64
_SEPARATE_PASSES = 6


def separate_close_roots(scan, w: np.ndarray, det: np.ndarray, count: np.ndarray):
    """Subdivide the scan intervals that hold two or more roots by the eigenvalue count ``J`` (an
    even number of roots shows no sign change of ``det``) until each holds at most one, all such
    intervals at once per pass (``scan``: ``w -> (det, count)``, :func:`model.tmm.frequency_function`
    or ``model.lateral_tmm``'s). Returns the refined ``(w, det, count)`` and the speeds of the roots
    that stayed together (the midpoint of an interval whose count still exceeds its sign change
    after the last pass: a double root, listed as often as the count says)."""
    for _ in range(_SEPARATE_PASSES):
        crowded = np.nonzero(np.abs(np.diff(count)) >= 2)[0]
        if not crowded.size:
            return w, det, count, np.array([])
        t = np.arange(1, _SEPARATE_POINTS) / _SEPARATE_POINTS
        extra = (w[crowded, None] + (w[crowded + 1] - w[crowded])[:, None] * t[None, :]).ravel()
        extra_det, extra_count = scan(extra)
        order = np.argsort(np.concatenate([w, extra]), kind="stable")
        w = np.concatenate([w, extra])[order]
        det = np.concatenate([det, extra_det])[order]
        count = np.concatenate([count, extra_count])[order]
    crowded = np.nonzero(np.abs(np.diff(count)) >= 2)[0]
    changes = (np.sign(det[crowded]) * np.sign(det[crowded + 1]) < 0).astype(int)
    together = np.repeat(0.5 * (w[crowded] + w[crowded + 1]), np.abs(np.diff(count))[crowded] - changes)
    return w, det, count, together


def count_is_exact(stations) -> bool:
    """Whether Sylvester's count (:func:`model.tmm.frequency_function`) is the number of roots below
    a speed: every effective rotary inertia non-negative (no ``J_d - J_p < 0`` of the gyroscopic
    forward option) and constant bearing coefficients (the count's theorem is for ``K - W^2 M`` with
    constant, positive semi-definite ``M``: each eigenvalue then falls through zero at its root)."""
    return stations.speed_dependence is None and bool(np.all(stations.inertia_kg_m2 >= 0))


def _mass_degrees_of_freedom(rotor: Rotor) -> int:
    """Upper bound on the undamped modes: one per station with mass, one per station with rotary
    inertia, one per pedestal with mass (massless coordinates condense out and add none)."""
    st = rotor.stations
    pedestals = int(np.count_nonzero(st.pedestals.mass_kg)) if st.pedestals is not None else 0
    return int(np.count_nonzero(st.mass_kg) + np.count_nonzero(st.inertia_kg_m2)) + pedestals


def require_finite(rotor: Rotor, values: np.ndarray, what: str) -> None:
    """Refuse a result with an overflow in it: a rotor whose numbers leave floating point (in range
    of every bound one by one, but not together) gets a named error, never NaN criticals or none."""
    if not np.all(np.isfinite(values)):
        raise RotorFileError(
            f"{rotor.source}: {what} overflows floating point for this rotor ({rotor.stations.n_stations} stations, "
            f"speed_range_rpm {list(rotor.speed_range_rpm)}): its stiffness, mass and length values are too far apart "
            "for the transfer-matrix method"
        )


def critical_speeds_rad_s(rotor: Rotor, speed_range_rpm=None, scan_step_rpm: float = SCAN_STEP_RPM, polish: str = "vectorized") -> np.ndarray:
    """Ascending undamped critical speeds [rad/s] inside ``speed_range_rpm`` (default: the rotor's).

    ``polish``: ``"vectorized"`` (default, :func:`_refine_brackets`) or ``"brentq"``
    (``scipy.optimize.brentq`` per bracket, the reference the tests compare against).
    """
    lo_rpm, hi_rpm = speed_range_rpm if speed_range_rpm is not None else rotor.speed_range_rpm
    # the range the user chose: the rotor file's key, or a command's own speeds (map --speeds)
    where = (f"{rotor.source}: [rotor] key 'speed_range_rpm' = {[float(lo_rpm), float(hi_rpm)]}"
             if speed_range_rpm is None else f"{rotor.source}: speeds {lo_rpm:g} to {hi_rpm:g} rpm")
    n = min(MAX_SCAN_POINTS, max(16, int(np.ceil((hi_rpm - lo_rpm) / scan_step_rpm)) + 1))
    step_rpm = (hi_rpm - lo_rpm) / (n - 1)
    if step_rpm > max(MAX_SCAN_STEP_RPM, scan_step_rpm) * (1 + 1e-9):
        raise RotorFileError(
            f"{where}: the frequency determinant would be scanned in {step_rpm:.0f} rpm steps over this range, "
            f"coarser than the {MAX_SCAN_STEP_RPM:g} rpm that separate close critical speeds: narrow the range"
        )
    if count_is_exact(rotor.stations):
        n = min(n, COUNTED_SCAN_POINTS)
    w = np.linspace(rpm_to_rad_s(lo_rpm), rpm_to_rad_s(hi_rpm), n)
    with np.errstate(over="ignore", invalid="ignore"):  # said below as one named error
        det, count = frequency_function(rotor.stations, w)
    require_finite(rotor, det, "the frequency determinant (Eq. 16)")
    w, det, count, together = separate_close_roots(lambda x: frequency_function(rotor.stations, x), w, det, count)
    sign = np.sign(det)
    exact = np.concatenate([w[np.nonzero(sign == 0)[0]], together])
    brackets = np.nonzero(sign[:-1] * sign[1:] < 0)[0]
    if brackets.size + exact.size > MAX_CRITICAL_SPEEDS:
        raise RotorFileError(
            f"{where}: the frequency determinant "
            f"changes sign {brackets.size + exact.size} times in the range, more than the {MAX_CRITICAL_SPEEDS} critical "
            "speeds a scan resolves: narrow the range"
        )
    if brackets.size + exact.size > _mass_degrees_of_freedom(rotor):
        raise RotorFileError(
            f"{where}: the frequency determinant "
            f"changes sign {brackets.size + exact.size} times in the range, more often than the rotor's "
            f"{_mass_degrees_of_freedom(rotor)} mass degrees of freedom have modes: round-off of the transfer-matrix "
            "method at these speeds, not critical speeds; narrow the range"
        )
    if polish == "brentq":
        from scipy.optimize import brentq   # the reference only: scipy.optimize adds ~1 s to every command's start

        def f(x):
            return float(frequency_determinant(rotor.stations, x))

        roots = np.array([brentq(f, w[i], w[i + 1], xtol=1e-12, rtol=ROOT_RTOL) for i in brackets])
    elif polish == "vectorized":
        roots = _refine_brackets(rotor.stations, w[brackets], w[brackets + 1]) if brackets.size else np.array([])
    else:
        raise ValueError(f"polish must be 'vectorized' or 'brentq', not {polish!r}")
    return np.sort(np.concatenate([exact, roots]))


def critical_speeds_rpm(rotor: Rotor, speed_range_rpm=None, n: int | None = None) -> np.ndarray:
    """Ascending undamped lateral critical speeds [rpm] in the speed range; the first ``n`` if given."""
    rpm = rad_s_to_rpm(critical_speeds_rad_s(rotor, speed_range_rpm))
    rpm = np.atleast_1d(rpm)
    return rpm[:n] if n is not None else rpm


def mode_shapes(rotor: Rotor, speed_range_rpm=None) -> list[dict]:
    """Mode shape at each critical speed: ``speed_rpm``, station ``position_m``, ``y`` and ``theta``
    (normalized, largest |Y| = 1)."""
    out = []
    for w in critical_speeds_rad_s(rotor, speed_range_rpm):
        y, th = mode_shape(rotor.stations, w)
        out.append({"speed_rpm": float(rad_s_to_rpm(w)), "position_m": rotor.stations.position_m, "y": y.real, "theta": th.real})
    return out
