"""Undamped lateral critical speeds: roots of the frequency determinant (paper Eq. 16).

A vectorized scan of the frequency function and Sylvester's eigenvalue count
(:func:`model.tmm.frequency_function`, one condensation of the dynamic stiffness per call, vectorized
over stations and speeds) brackets every root: where the count is exact (constant bearing coefficients,
:func:`count_is_exact`) on a coarse grid, the count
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
#: Points per bracket of the scan function's one pass in :func:`refine_counted_brackets` (a bracket
#: of the 65-point scan to 1/31 of its width, where the inverse cubic interpolation's error is some
#: (1/31)^4 of it), the polish pass's ladder start (relative), the ladder's reach in estimated errors,
#: and the most points per bracket of a uniform pass on ``D`` (the fallback, and the band where the
#: scan's round-off sets the error: up to 1.4e-6 relative seen at 1 600 stations).
_SHRINK_POINTS, _LADDER_RTOL, _ERROR_MARGIN, _POLISH_POINTS = 64, 1e-13, 4.0, 512
#: Stations times points of the scan function's pass: its cost per point grows with the stations
#: (each level of the condensation copies its superelements), its fixed cost per call is small; so the
#: pass takes ``_SCAN_BUDGET / (stations x brackets)`` points per bracket, 16 to ``_SHRINK_POINTS``.
_SCAN_BUDGET = 1 << 16
#: Most passes of the scan function, and the estimated error (relative, times ``_ERROR_MARGIN``) below
#: which they stop: the polish's uniform band of ``_POLISH_POINTS`` then steps under half
#: ``_INTERPOLATE_BELOW`` (38 stations: one pass; 1 600 stations, whose condensation's round-off is
#: ~1e-6: two or three).
_SHRINK_PASSES, _BAND_RTOL = 6, 1.25e-5
#: How far (relative) the polish looks beyond the scan's bracket: the scan function's round-off near a
#: root, 1.4e-6 seen at 1 600 stations, with a margin; no further, so that it does not reach into the
#: bracket of a neighbouring root (the count separates close roots into adjacent brackets).
_ROUNDOFF_RTOL = 1e-5
#: The scan function's round-off near a root (relative) per station: the polish looks at least this
#: times the stations either side of the scan's estimate (:func:`refine_counted_brackets`). The
#: condensation's error estimate does not show its round-off: on the 1 601-station, 5-support rotor
#: the estimates said 2.4e-10 to 9.2e-8 where the roots lay 1.4e-8 to 2.4e-7 off (1.4e-6 seen on
#: another 1 600-station rotor), and each such miss cost the fallback two 512-point passes of D; at
#: 2e-9 per station the band covers 3.2e-6 there (129 points per root), and on 38 stations (7.6e-8)
#: stays under the band's threshold ``_INTERPOLATE_BELOW`` (no band: the ladder only).
_ROUNDOFF_PER_STATION_RTOL = 2e-9
#: The scan function's round-off near a root that the fallback allows for whatever its estimate (1.4e-6
#: seen at 1 600 stations).
_ROUNDOFF_FLOOR_RTOL = 2e-6
#: Largest difference (relative) between the linear and the inverse cubic interpolation of the polish's
#: bracket at which the linear one is taken (:func:`_polish_about`); above it D is curved there and the
#: bracket is subdivided once more.
_CURVED_RTOL = 1e-13
#: Refine until brackets are this narrow (relative), then interpolate linearly: the interpolation
#: error is about width^2 |f''/f'| / 8, below 1e-15 relative for a smooth determinant at 1e-7.
_INTERPOLATE_BELOW = 1e-7


def _refine_brackets(stations, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """:func:`refine_counted_brackets` on the rotor's scan function and Riccati ``D``."""
    return refine_counted_brackets(lambda w: frequency_function(stations, w, count=False)[0],
                                   lambda w: frequency_determinant(stations, w), stations.n_stations, lo, hi)


def refine_counted_brackets(scan, polish, n_stations: int, lo: np.ndarray, hi: np.ndarray,
                            labels: np.ndarray | None = None) -> np.ndarray:
    """Roots in the sign-change brackets ``[lo, hi]`` (one root each: the count's), all at once, in
    two passes. First one pass of the scan's function ``scan`` (the condensation's, vectorized (n,) ->
    (n,)) at up to ``_SHRINK_POINTS`` points per bracket (``_SCAN_BUDGET``), and the root's estimate ``x1`` by inverse cubic
    interpolation through the four points about its sign change (:func:`_interpolated_root`,
    whose error is estimated from the quadratic's). Then one pass of ``polish`` (the Riccati ``D``)
    at points about ``x1`` (:func:`_polish_points`): a geometric ladder ``x1 +- 2^k 1e-13 x1`` out
    to a few times the estimated error (where the scan's round-off sets it, as on many stations, a
    uniform band there too; all within the bracket and ``_ROUNDOFF_RTOL`` beyond); the sign change of
    ``D`` nearest ``x1`` brackets the root, which
    is interpolated linearly when that bracket is ``_INTERPOLATE_BELOW`` narrow (the error is about
    width^2 |f''/f'| / 8). A bracket left wider, or without a sign change of ``D`` near ``x1`` (the
    scan's round-off beyond the estimate), goes on to :func:`refine_sign_changes` on ``D``. Equivalent
    to Brent's method per bracket (the tests compare both to 1e-12) but one call per pass for all
    roots; serves the single-plane criticals and ``model.lateral_tmm``'s. ``labels`` (one int per
    bracket): brackets of several problems in the same calls, ``scan(x, labels_of_x)`` and
    ``polish(x, labels_of_x)`` then (:func:`_per_row`)."""
    points = int(np.clip(_SCAN_BUDGET // max(1, n_stations * lo.size), 16, _SHRINK_POINTS))
    t = np.linspace(0.0, 1.0, points)
    x1, error = np.zeros(lo.size), np.full(lo.size, np.inf)
    a, b = lo.copy(), hi.copy()
    todo = np.arange(lo.size)
    for _ in range(_SHRINK_PASSES):  # until one polish pass can bracket the root to interpolation width
        grid = a[todo, None] + (b - a)[todo, None] * t[None, :]
        values = _per_row(scan, labels, todo)(grid.ravel()).reshape(grid.shape)
        x1[todo], error[todo] = _interpolated_root(grid, values, a[todo], b[todo])
        j = np.argmax(np.sign(values[:, :-1]) * np.sign(values[:, 1:]) <= 0, axis=1)
        rows = np.arange(todo.size)
        a[todo], b[todo] = grid[rows, j], grid[rows, j + 1]
        todo = todo[_ERROR_MARGIN * error[todo] > _BAND_RTOL * np.abs(x1[todo])]
        if not todo.size:
            break
    # the estimate's own error is no better than the scan function's round-off near the root
    error = np.maximum(error, _ROUNDOFF_PER_STATION_RTOL * n_stations * np.abs(x1) / _ERROR_MARGIN)
    return _polish_about(polish, x1, error, lo, hi, a, b, labels)


def _per_row(f, labels: np.ndarray | None, rows: np.ndarray):
    """``f`` on points laid out row-major over the brackets ``rows`` (indices or a mask), each row the
    same number of points: ``f`` itself without ``labels``, else ``x -> f(x, the label of each x)``."""
    if labels is None:
        return f
    mine = labels[rows]
    return lambda x: f(x, np.repeat(mine, x.size // max(1, mine.size)))


def polish_roots(polish, grid: np.ndarray, values: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The polish of :func:`refine_counted_brackets`: per row of ``grid`` (m, P) a function's
    ``values`` with one sign change (in ``[lo, hi]``, the row's bracket) give the estimate
    :func:`_interpolated_root`; one pass of ``polish`` at :func:`_polish_points` about it brackets the
    root narrowly and interpolates it (fallbacks as :func:`refine_counted_brackets` says). Also the
    polish of a plain scan of ``D`` itself (``model.lateral_tmm``'s), from the scan's own points."""
    x1, error = _interpolated_root(grid, values, lo, hi)
    return _polish_about(polish, x1, error, lo, hi, lo, hi)


def _polish_about(polish, x1: np.ndarray, error: np.ndarray, lo: np.ndarray, hi: np.ndarray, a_scan: np.ndarray,
                  b_scan: np.ndarray, labels: np.ndarray | None = None) -> np.ndarray:
    """The one pass of ``polish`` about the estimates ``x1`` (:func:`polish_roots`); ``[a_scan,
    b_scan]`` the scan function's last sign-change bracket, where the fallback looks (widened by twice
    its width and the round-off margin either side)."""
    margin = _ROUNDOFF_RTOL * np.abs(x1)
    points = np.clip(_polish_points(x1, error, lo, hi), (lo - margin)[:, None], (hi + margin)[:, None])
    d = _per_row(polish, labels, np.arange(lo.size))(points.ravel()).reshape(points.shape)
    change = np.sign(d[:, :-1]) * np.sign(d[:, 1:]) <= 0
    # the sign change nearest the estimate (a neighbouring root may lie just beyond the bracket)
    distance = np.where(change, np.abs(0.5 * (points[:, 1:] + points[:, :-1]) - x1[:, None]), np.inf)
    j = np.argmin(distance, axis=1)
    rows = np.arange(lo.size)
    a, b, f_a, f_b = points[rows, j], points[rows, j + 1], d[rows, j], d[rows, j + 1]
    with np.errstate(invalid="ignore", divide="ignore"):
        root = np.where(f_a == f_b, 0.5 * (a + b), a - f_a * (b - a) / (f_b - f_a))
    found = np.isfinite(distance[rows, j])
    narrow = found & (b - a <= _INTERPOLATE_BELOW * b)
    # the linear interpolation assumes a smooth D over the bracket; the inverse cubic through the four
    # points about it tells where it is not (a pole of S_n close by: seen 3.8e-9 off D's sign change
    # in a 5e-8 band bracket of a thin-disk rotor's forward circle): there one more pass subdivides it
    near = np.clip(j - 1, 0, points.shape[1] - 4)[:, None] + np.arange(4)[None, :]
    with np.errstate(invalid="ignore"):  # infinite D at a pole: no cubic there, the linear one is kept
        cubic, _ = _interpolated_root(points[rows[:, None], near], d[rows[:, None], near], a, b)
    wide = found & ~(narrow & (np.abs(cubic - root) <= _CURVED_RTOL * np.abs(root)))
    if np.any(wide):  # the scan's round-off beyond its estimate: subdivide the bracket on D
        root[wide] = refine_sign_changes(_per_row(polish, labels, wide), a[wide], b[wide], points=_POLISH_POINTS)
    if np.any(~found):  # no sign change of D near x1 (round-off beyond the estimate): the scan's last bracket, widened
        widen = 2 * (b_scan - a_scan)[~found] + _ROUNDOFF_FLOOR_RTOL * np.abs(x1[~found])
        root[~found] = refine_sign_changes(_per_row(polish, labels, ~found), np.maximum(a_scan[~found] - widen, lo[~found] - margin[~found]),
                                           np.minimum(b_scan[~found] + widen, hi[~found] + margin[~found]),
                                           points=_POLISH_POINTS)
    return root


def _interpolated_root(grid: np.ndarray, values: np.ndarray, lo: np.ndarray, hi: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray]:
    """Per row of ``grid`` (m, P) with ``values`` changing sign in ``[lo, hi]``: the inverse cubic interpolation
    ``x1`` of the root (Lagrange's polynomial of ``x`` in ``f`` through the four points about the sign
    change; Press et al., *Numerical Recipes* 3rd ed. Sec. 9.3 for the inverse quadratic of Brent's
    method) and an estimate of its error, ``|x1 - x_quadratic|`` (the quadratic's error bounds the
    cubic's where the function is smooth; round-off in ``f`` shows in both). Where the four values are
    not monotone (a pole or an extremum nearby) the linear interpolation and the bracket's width."""
    m, n = grid.shape
    rows = np.arange(m)
    inside = (grid[:, :-1] >= lo[:, None]) & (grid[:, 1:] <= hi[:, None])
    j = np.argmax((np.sign(values[:, :-1]) * np.sign(values[:, 1:]) <= 0) & inside, axis=1)
    first = np.clip(j - 1, 0, n - 4)
    idx = first[:, None] + np.arange(4)[None, :]
    x, f = grid[rows[:, None], idx], values[rows[:, None], idx]
    a, b, f_a, f_b = grid[rows, j], grid[rows, j + 1], values[rows, j], values[rows, j + 1]
    with np.errstate(invalid="ignore", divide="ignore"):
        linear = np.where(f_a == f_b, 0.5 * (a + b), a - f_a * (b - a) / (f_b - f_a))

        def lagrange(xs, fs):
            out = np.zeros(m)
            for k in range(xs.shape[1]):
                term = xs[:, k].copy()
                for q in range(xs.shape[1]):
                    if q != k:
                        term *= (0.0 - fs[:, q]) / (fs[:, k] - fs[:, q])
                out += term
            return out

        cubic = lagrange(x, f)
        near = np.where((j - first)[:, None] == 0, np.array([[0, 1, 2]]), np.array([[1, 2, 3]]))
        quadratic = lagrange(np.take_along_axis(x, near, 1), np.take_along_axis(f, near, 1))
    df = np.diff(f, axis=1)
    monotone = np.all(df > 0, axis=1) | np.all(df < 0, axis=1)
    good = monotone & np.isfinite(cubic) & (cubic >= a) & (cubic <= b) & np.isfinite(quadratic)
    return np.where(good, cubic, linear), np.where(good, np.abs(cubic - quadratic), b - a)


def _polish_points(x1: np.ndarray, error: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(m, K) sorted points about each estimate ``x1`` for the polish pass of
    :func:`refine_counted_brackets`: ``x1``, the ladder ``x1 +- 2^k _LADDER_RTOL x1`` out to the
    reach ``_ERROR_MARGIN`` times the estimated ``error`` (at least one rung, at most the scan's
    bracket), and, where that reach exceeds ``_INTERPOLATE_BELOW``, a uniform band over it whose
    step is half ``_INTERPOLATE_BELOW`` (at most ``_POLISH_POINTS`` points), so that the sign change is
    found in a bracket narrow enough to interpolate whatever the error within the reach."""
    reach = np.clip(_ERROR_MARGIN * error, _LADDER_RTOL * np.abs(x1), np.maximum(hi - lo, _LADDER_RTOL * np.abs(x1)))
    rungs = int(np.ceil(np.log2(np.max(reach / (_LADDER_RTOL * np.abs(x1)))))) + 1
    step = _LADDER_RTOL * np.abs(x1)[:, None] * 2.0 ** np.arange(rungs)[None, :]
    step = np.minimum(step, reach[:, None])
    band = int(np.clip(np.ceil(np.max(4 * reach / (_INTERPOLATE_BELOW * np.abs(x1)))) + 1, 0, _POLISH_POINTS))
    band_points = x1[:, None] + reach[:, None] * np.linspace(-1.0, 1.0, band)[None, :] if band > 2 else np.empty((x1.size, 0))
    points = np.concatenate([x1[:, None] - step, x1[:, None], x1[:, None] + step, band_points], axis=1)
    return np.sort(points, axis=1)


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
    a speed: constant bearing coefficients. Then the dynamic stiffness is ``Z(W) = K - W^2 M`` with
    ``K`` constant and positive semi-definite (shaft, bearings and pedestals; the fields are massless)
    and ``M`` constant and diagonal, the masses and the effective rotary inertias, which may be
    negative (``J_d - J_p < 0`` of the gyroscopic forward option). Proof that every root adds its
    multiplicity to the count: at a root ``W0`` let ``N`` span the null space of ``Z(W0)``; the
    eigenvalues of ``Z`` through zero move as those of ``N^T Z'(W0) N = -2 W0 N^T M N`` (first-order
    perturbation of a symmetric matrix), and ``N^T M N = N^T K N / W0^2`` is positive definite
    (``K x = 0`` for some ``x`` in ``N`` would give ``M x = 0`` too and ``det Z`` identically zero).
    So every eigenvalue crosses zero downwards, at a root, whatever the sign of ``M`` (the congruence
    ``K^-1/2 Z K^-1/2 = I - W^2 K^-1/2 M K^-1/2`` says the same for positive definite ``K``: its
    negative eigenvalues are the positive ``1 / W_i^2`` below ``W^2``). Speed-dependent coefficients
    add ``x^T K'(W) x`` to the crossing's slope, which can turn it upwards: the count is then the net
    number of crossings only, and the scan stays on the fine grid."""
    return stations.speed_dependence is None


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
