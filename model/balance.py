"""Unbalance from measured 1X phasors: least squares on the influence coefficients, ISO 21940-11
grades, and the classical trial-weight influence-coefficient method. Pure functions of arrays.

Model (``model.influence``): a sensor's 1X reading is ``Q = sum_p H_p(n) U_p`` with ``U_p = m e
exp(i theta_p)`` [kg m] the heavy spot on plane ``p`` (``theta`` from the keyphasor notch, in the
direction of rotation) and ``H_p`` the sensor's reading per 1 kg m at 0 deg, in its own quantity
(``model.phase``: the measured phasor is ``A exp(-i lag)``). Every logged 1X sample is one complex
equation; the unknowns are the ``n_planes`` complex ``U_p``.

Weighting: the error of a 1X reading from an order tracker is relative (an amplitude scatter in
per cent and a phase scatter in degrees, both proportional to ``|Q|``), so each equation is divided
by ``max(|Q_i|, floor_s)``; the floor, ``WEIGHT_FLOOR_FRACTION`` of the largest reading of that
sensor in the data used, keeps near-zero readings (slow speeds, a sensor at a node) from
dominating. The weighted equations are dimensionless, which also lets accelerometers (m/s^2),
velocity (m/s) and displacement (m) sensors share one fit.

Uncertainty (weighted linear least squares, e.g. Bjorck, *Numerical Methods for Least Squares
Problems*, 1996, sec. 1.1): with ``A`` the weighted coefficient matrix and ``r`` the weighted
residual, ``s^2 = |r|^2 / (n - p)`` (complex degrees of freedom) and the covariance of the estimate
is ``C = s^2 (A^H A)^-1``; ``uncertainty_kg_m = sqrt(C_pp)``, the 1-sigma radius of the error of
the complex unbalance (its magnitude alone scatters by about ``sqrt(C_pp / 2)``). The residual
carries both the noise and any model error, and ``(A^H A)^-1`` the condition of the problem. Rows of
one steady speed are treated as independent samples: a model error that repeats at every sample
is not averaged away by their number, so read the uncertainty as a lower bound when the residual
is far above the sensors' noise.

Balance quality (ISO 21940-11:2016; ``standards.md`` "Balance quality"): ``U_per = G m / W``
(``9549 G m / n`` in g mm with ``G`` in mm/s, ``m`` in kg, ``n`` in rpm), at the maximum service
speed (the rotor's working speed); ``m`` per plane is the static load share of the rotor mass
(``model.response.plane_mass_shares_kg``). Equivalent grade ``G = U W / m``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .units import rpm_to_rad_s

#: ISO 21940-11 balance grade of fans [mm/s] (``standards.md``: fans G6.3).
DEFAULT_BALANCE_GRADE_MM_S = 6.3
#: Weight floor per sensor, as a fraction of its largest reading used (module docstring).
WEIGHT_FLOOR_FRACTION = 0.01
#: Largest condition number of the weighted least squares accepted: beyond it a measurement error
#: of 1e-6 (relative) becomes an error of order 1 in some combination of plane unbalances, i.e.
#: the data cannot separate the planes.
MAX_CONDITION_NUMBER = 1.0e6


class BalanceInputError(ValueError):
    """The data cannot give what was asked (too sparse, rank-deficient, no steady speed): one line."""


# -- steady speeds --------------------------------------------------------------------------------
#: A speed sample is steady when the speed changes by less than this over ``STEADY_WINDOW_S``
#: [fraction of the speed, with a floor in rpm]: tachometer noise (~1 rpm) passes, a run-up at
#: 10 rpm/s or faster does not.
STEADY_TOLERANCE_FRACTION = 0.002
STEADY_TOLERANCE_RPM = 5.0
STEADY_WINDOW_S = 1.0
#: A steady stretch counts as a steady speed when it lasts this long [s]: long enough for an order
#: tracker's 1X estimate to settle (seconds) and for tens of samples at 10 Hz.
MIN_STEADY_DURATION_S = 5.0
#: Steady speeds below this fraction of the working speed are not balancing speeds (a machine at
#: rest or turning slowly gives 1X readings near the noise floor).
MIN_BALANCING_SPEED_FRACTION = 0.1


@dataclass(frozen=True)
class SteadySpeed:
    """A stretch of steady speed: ``[start_ns, end_ns]``, mean speed [rpm], speed samples in it."""

    start_ns: int
    end_ns: int
    speed_rpm: float
    samples: int


def steady_speeds(timestamp_ns, speed_rpm, min_speed_rpm: float = 0.0,
                  min_duration_s: float = MIN_STEADY_DURATION_S) -> list[SteadySpeed]:
    """The steady stretches of a speed stream (constants above), in time order.

    A sample is steady when the speed ``STEADY_WINDOW_S`` later (as-of, ``np.searchsorted``) differs
    by less than ``max(STEADY_TOLERANCE_RPM, STEADY_TOLERANCE_FRACTION x speed)``; consecutive steady
    samples form a stretch; stretches shorter than ``min_duration_s`` or slower than
    ``min_speed_rpm`` are dropped.
    """
    t = np.asarray(timestamp_ns, dtype=np.int64)
    v = np.asarray(speed_rpm, dtype=float)
    if t.size < 2:
        return []
    order = np.argsort(t, kind="stable")
    t, v = t[order], v[order]
    window_ns = int(STEADY_WINDOW_S * 1e9)
    ahead = np.minimum(np.searchsorted(t, t + window_ns, side="right") - 1, t.size - 1)
    tolerance = np.maximum(STEADY_TOLERANCE_RPM, STEADY_TOLERANCE_FRACTION * np.abs(v))
    steady = (np.abs(v[ahead] - v) <= tolerance) & (t[ahead] > t)
    edges = np.diff(np.concatenate([[0], steady.astype(np.int8), [0]]))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)  # stop exclusive
    out = []
    for a, b in zip(starts, stops):  # one iteration per steady stretch
        b_last = max(a, min(int(ahead[b - 1]), t.size - 1))  # the window of the last steady sample
        mean = float(v[a:b_last + 1].mean())
        if (t[b_last] - t[a]) / 1e9 >= min_duration_s and mean >= min_speed_rpm:
            out.append(SteadySpeed(int(t[a]), int(t[b_last]), mean, int(b_last + 1 - a)))
    return out


def rows_in(timestamp_ns, stretches: list[SteadySpeed]) -> np.ndarray:
    """Boolean mask of the rows (1X samples at ``timestamp_ns``) inside any of ``stretches``."""
    t = np.asarray(timestamp_ns, dtype=np.int64)
    mask = np.zeros(t.size, dtype=bool)
    for s in stretches:
        mask |= (t >= s.start_ns) & (t <= s.end_ns)
    return mask


# -- least squares --------------------------------------------------------------------------------
def row_weights(measured, sensor_index, floor_fraction: float = WEIGHT_FLOOR_FRACTION) -> np.ndarray:
    """(n,) weights ``1 / max(|Q_i|, floor_s)`` (module docstring); ``floor_s`` is ``floor_fraction``
    x the largest ``|Q|`` of the row's sensor."""
    amplitude = np.abs(np.asarray(measured))
    index = np.asarray(sensor_index)
    largest = np.zeros(int(index.max()) + 1 if index.size else 0)
    np.maximum.at(largest, index, amplitude)
    floor = floor_fraction * largest[index]
    scale = np.maximum(amplitude, floor)
    scale[scale == 0] = 1.0  # a sensor that read exactly zero throughout: its rows still count once
    return 1.0 / scale


@dataclass(frozen=True)
class LeastSquaresUnbalance:
    """Weighted least-squares unbalance.

    unbalance_kg_m : (p,) complex heavy spots [kg m]; covariance : (p, p) ``s^2 (A^H A)^-1``
    [(kg m)^2]; residual : (n,) unweighted ``Q - H U`` in each row's quantity; s2 : weighted residual
    variance [-]; dof : complex degrees of freedom ``n - p``; condition_number : of the weighted
    ``A``; singular_vector : the right singular vector of its smallest singular value.
    """

    unbalance_kg_m: np.ndarray
    covariance: np.ndarray
    residual: np.ndarray
    s2: float
    dof: int
    condition_number: float
    singular_vector: np.ndarray

    @property
    def uncertainty_kg_m(self) -> np.ndarray:
        """(p,) ``sqrt(C_pp)``: 1-sigma radius of each plane's complex unbalance error [kg m]."""
        return np.sqrt(np.maximum(np.real(np.diag(self.covariance)), 0.0))


def least_squares_unbalance(coefficients, measured, weights, plane_names=None) -> LeastSquaresUnbalance:
    """Solve ``min || w (Q - H U) ||`` for the complex plane unbalances ``U`` [kg m].

    coefficients : (n, p) complex, ``H`` of each row's sensor and speed per kg m;
    measured : (n,) complex readings ``Q``; weights : (n,) real.
    Raises :class:`BalanceInputError` when there are no more equations than planes (no residual to
    judge the fit by) or the weighted problem is rank-deficient (``MAX_CONDITION_NUMBER``), naming
    the plane the data see least.
    """
    h = np.asarray(coefficients, dtype=complex)
    q = np.asarray(measured, dtype=complex)
    w = np.asarray(weights, dtype=float)
    n, p = h.shape
    names = list(plane_names) if plane_names is not None else [f"#{j + 1}" for j in range(p)]
    if n <= p:
        raise BalanceInputError(f"too sparse: {n} 1X reading(s) for {p} balancing plane(s) ({', '.join(names)}); "
                                "least squares needs more readings than planes (more sensors or more speeds)")
    a = h * w[:, None]
    b = q * w
    ua, sv, vh = np.linalg.svd(a, full_matrices=False)
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else float("inf")
    weakest = vh[-1].conj()
    if not cond <= MAX_CONDITION_NUMBER:
        # the planes in the direction the data do not see: one plane alone when no sensor sees it,
        # several when the sensors see only a combination of them
        part = np.abs(weakest) / np.abs(weakest).max()
        involved = " and ".join(repr(names[j]) for j in np.flatnonzero(part > 0.1))
        raise BalanceInputError(
            f"rank-deficient: the logged sensors at the speeds used do not see the unbalance on plane(s) {involved} "
            f"apart from the others (condition number {cond:.3g} > {MAX_CONDITION_NUMBER:.0g}); add a sensor or "
            "speeds where that plane responds, or balance fewer planes")
    # the least-squares solution from the same SVD, u = V diag(1/s) U^H b (what lstsq computes)
    v = vh.conj().T
    u = v @ ((ua.conj().T @ b) / sv)
    r_w = b - a @ u
    s2 = float(np.vdot(r_w, r_w).real / (n - p))
    # (A^H A)^-1 = V diag(1/s^2) V^H from the SVD: no normal equations formed (their condition is cond^2)
    cov = s2 * (v / sv**2) @ v.conj().T
    return LeastSquaresUnbalance(u, cov, q - h @ u, s2, n - p, cond, weakest)


# -- ISO 21940-11 ---------------------------------------------------------------------------------
def permissible_unbalance_kg_m(grade_mm_s, mass_kg, speed_rpm):
    """ISO 21940-11 permissible residual unbalance ``U_per = G m / W`` [kg m] for grade ``G`` [mm/s],
    mass ``m`` [kg] and maximum service speed [rpm] (``9549 G m / n`` g mm, ``standards.md``)."""
    return np.asarray(grade_mm_s, dtype=float) * 1e-3 * np.asarray(mass_kg, dtype=float) / rpm_to_rad_s(speed_rpm)


def equivalent_grade_mm_s(unbalance_kg_m, mass_kg, speed_rpm):
    """Balance grade [mm/s] that an unbalance ``U`` [kg m] on mass ``m`` [kg] at ``speed_rpm`` equals:
    ``G = 1000 U W / m`` (the inverse of :func:`permissible_unbalance_kg_m`)."""
    return 1e3 * np.asarray(unbalance_kg_m, dtype=float) * rpm_to_rad_s(speed_rpm) / np.asarray(mass_kg, dtype=float)


def correction_weight(unbalance_kg_m: complex, radius_m: float) -> tuple[float, float]:
    """``(mass_kg, angle_deg)`` of the correction weight at ``radius_m`` [m] that cancels a heavy spot
    ``U`` [kg m]: ``|U| / r`` placed opposite it, ``(arg U + 180) mod 360`` [deg from the notch, in the
    direction of rotation]."""
    return float(abs(unbalance_kg_m) / radius_m), float(np.mod(np.degrees(np.angle(unbalance_kg_m)) + 180.0, 360.0))


def heavy_spot_angle_deg(unbalance_kg_m) -> np.ndarray:
    """Heavy-spot angle [deg, 0..360) from the keyphasor notch in the direction of rotation: ``arg U``."""
    return np.mod(np.degrees(np.angle(unbalance_kg_m)), 360.0)


# -- trial weights --------------------------------------------------------------------------------
def trial_weight_influence(reference, trial_readings, trial_unbalance_kg_m) -> np.ndarray:
    """Classical influence coefficients from trial-weight runs (ISO 21940-13 field balancing; e.g.
    Ehrich, *Handbook of Rotordynamics*, influence-coefficient method): with a trial unbalance
    ``T_j = m_j r_j exp(i phi_j)`` [kg m] added on plane ``j`` alone, ``H[s, j] = (Q_j[s] - Q_0[s]) / T_j``.

    reference : (..., n_sensors) readings without trial weights; trial_readings : (..., n_sensors,
    n_planes) the readings of run ``j`` (column ``j``); trial_unbalance_kg_m : (n_planes,) complex.
    Returns (..., n_sensors, n_planes) in the readings' quantity per kg m.
    """
    q0 = np.asarray(reference, dtype=complex)[..., :, None]
    return (np.asarray(trial_readings, dtype=complex) - q0) / np.asarray(trial_unbalance_kg_m, dtype=complex)


def plane_results(unbalance_kg_m, uncertainty_kg_m, names, positions_m, radii_m, masses_kg, grade_mm_s: float,
                  service_speed_rpm: float) -> list[dict]:
    """Per plane, the JSON fields of a balance result (README "Balancing"): heavy spot ``|U|`` [kg m]
    at ``arg U`` [deg], its 1-sigma uncertainty [kg m], the ISO 21940-11 permissible ``G m / W`` for
    the plane's mass share [kg m], their ratio, the equivalent grade [mm/s] and the correction weight
    at the plane's radius (opposite the heavy spot)."""
    u = np.asarray(unbalance_kg_m, dtype=complex)
    permissible = permissible_unbalance_kg_m(grade_mm_s, masses_kg, service_speed_rpm)
    out = []
    for j, name in enumerate(names):
        mass, angle = correction_weight(u[j], float(radii_m[j]))
        out.append({
            "name": name, "unbalance_kg_m": float(abs(u[j])), "angle_deg": float(heavy_spot_angle_deg(u[j])),
            "uncertainty_kg_m": float(uncertainty_kg_m[j]), "permissible_kg_m": float(permissible[j]),
            "ratio_to_permissible": float(abs(u[j]) / permissible[j]),
            "equivalent_grade_mm_s": float(equivalent_grade_mm_s(abs(u[j]), masses_kg[j], service_speed_rpm)),
            "correction": {"mass_kg": mass, "radius_m": float(radii_m[j]), "angle_deg": angle},
            "position_m": float(positions_m[j]), "mass_share_kg": float(masses_kg[j]),
        })
    return out
