"""Unbalance from measured 1X phasors: least squares on the influence coefficients, ISO 21940-11
grades, and the classical trial-weight influence-coefficient method. Pure functions of arrays.

Model (``model.influence``): a sensor's 1X reading is ``Q = sum_p H_p(n) U_p`` with ``U_p = m e
exp(i theta_p)`` [kg m] the heavy spot on plane ``p`` (``theta`` from the keyphasor notch, in the
direction of rotation) and ``H_p`` the sensor's reading per 1 kg m at 0 deg, in its own quantity
(``model.phase``: the measured phasor is ``A exp(-i lag)``). Every logged 1X sample is one complex
equation; the unknowns are the ``n_planes`` complex ``U_p``.

Noise and weighting (``model.reading_noise``, the model ``blower-model calibrate`` uses too): the
error of a 1X reading from an order tracker is relative, an amplitude scatter ``sigma_a`` [-] and a
phase scatter ``sigma_phi`` [rad], so each equation is split into its amplitude and phase residual,
each divided by its sigma times ``max(|Q_i|, floor_s)``; the floor, ``WEIGHT_FLOOR_FRACTION`` of
the largest reading of that sensor in the data used, keeps near-zero readings (slow speeds, a
sensor at a node) from dominating. The residuals in noise units are dimensionless, which also lets
accelerometers (m/s^2), velocity (m/s) and displacement (m) sensors share one fit.

Uncertainty and goodness of fit (:func:`least_squares_unbalance`): the covariance at the stated
noise, ``(M^T M)^-1``; a chi-square lack-of-fit test between the groups of repeated readings (one
sensor at one speed) against the stated noise, its p-value and Birge ratio; the covariance scaled
by the Birge ratio squared when the model does not explain the readings.

Balance quality (ISO 21940-11:2016; ``standards.md`` "Balance quality"): ``U_per = G m / W``
(``9549 G m / n`` in g mm with ``G`` in mm/s, ``m`` in kg, ``n`` in rpm), at the maximum service
speed (the rotor's working speed); ``m`` per plane is the static load share of the rotor mass
(``model.response.plane_mass_shares_kg``). Equivalent grade ``G = U W / m``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .reading_noise import chi_square_p_value, complex_std, default_sigmas, noise_system
from .units import rpm_to_rad_s

#: Weight floor per sensor, as a fraction of its largest reading used (module docstring).
WEIGHT_FLOOR_FRACTION = 0.01
#: Refuse a fit where a relative reading error of ``REFERENCE_READING_ERROR`` could move the
#: unbalance by more than ``MAX_ERROR_AMPLIFICATION`` times itself (:func:`max_condition_number`):
#: 1 % reading error, 100 % unbalance error, a condition number of 100; the 1X readings of an order
#: tracker err by 1-3 % (``model.reading_noise``), so beyond it the answer is noise.
REFERENCE_READING_ERROR = 0.01
MAX_ERROR_AMPLIFICATION = 1.0
#: Warn above this condition number of the relative system: a 1 % reading error could move the
#: unbalance by more than 10 %.
WARN_CONDITION_NUMBER = 10.0
#: A lack of fit with a p-value below this is not noise: the model does not explain the readings
#: (one in a million of fits of a right model at the stated noise would be flagged).
MIN_FIT_P_VALUE = 1e-6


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


def stretch_of(timestamp_ns, stretches: list[SteadySpeed]) -> np.ndarray:
    """(n,) index into ``stretches`` of the stretch each row (1X sample at ``timestamp_ns``) lies
    in, -1 outside all of them."""
    t = np.asarray(timestamp_ns, dtype=np.int64)
    out = np.full(t.size, -1, dtype=np.int64)
    for k, s in enumerate(stretches):
        out[(t >= s.start_ns) & (t <= s.end_ns)] = k
    return out


def rows_in(timestamp_ns, stretches: list[SteadySpeed]) -> np.ndarray:
    """Boolean mask of the rows (1X samples at ``timestamp_ns``) inside any of ``stretches``."""
    return stretch_of(timestamp_ns, stretches) >= 0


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
    """Weighted least-squares unbalance and its goodness of fit (module docstring).

    unbalance_kg_m : (p,) complex heavy spots [kg m]; covariance : (2p, 2p) of ``[Re U, Im U]``
    [(kg m)^2], ``(M^T M)^-1`` at the stated noise times ``birge_ratio^2`` when that exceeds 1;
    residual : (n,) unweighted ``Q - H U`` in each row's quantity; chi2 : ``|y - M z|^2`` over all
    rows at the stated noise, with ``dof = 2 n - 2 p`` (real) degrees of freedom; lack_of_fit_chi2
    and lack_of_fit_dof ``2 G - 2 p``: its part between the ``G`` groups of independent readings
    (what the model must explain), pure_error_chi2 and pure_error_dof ``2 n - 2 G``: its part
    within them (the noise); p_value : upper tail of the lack-of-fit chi-square (NaN when
    ``G = p``: then the model can always fit and nothing tests it); birge_ratio :
    ``sqrt(lack_of_fit_chi2 / lack_of_fit_dof)`` (NaN untested); condition_number : of the relative
    system (:func:`least_squares_unbalance`); singular_vector : (p,) complex, its weakest direction.
    """

    unbalance_kg_m: np.ndarray
    covariance: np.ndarray
    residual: np.ndarray
    chi2: float
    dof: int
    lack_of_fit_chi2: float
    lack_of_fit_dof: int
    pure_error_chi2: float
    pure_error_dof: int
    p_value: float
    birge_ratio: float
    condition_number: float
    singular_vector: np.ndarray

    @property
    def uncertainty_kg_m(self) -> np.ndarray:
        """(p,) 1-sigma radius of each plane's complex unbalance error [kg m] (``reading_noise.complex_std``)."""
        return complex_std(self.covariance)

    @property
    def explained(self) -> bool:
        """False when the model cannot explain the readings within the stated noise: the lack of fit
        has a p-value below ``MIN_FIT_P_VALUE`` (True when untested)."""
        return not self.p_value < MIN_FIT_P_VALUE


def _group_chi2(r: np.ndarray, omega: np.ndarray, groups: np.ndarray, n_groups: int) -> float:
    """Lack-of-fit part of ``sum r^2`` (``r = omega e``, one component of the noise-unit residual):
    ``sum_g W_g ebar_g^2`` with ``W_g = sum omega^2`` and ``ebar_g`` the ``omega^2``-weighted group
    mean of ``e`` (Draper and Smith, *Applied Regression Analysis*, 3rd ed., 1998, sec. 2.1: the
    residual sum of squares = pure error (within replicates) + lack of fit (between them))."""
    w2 = omega**2
    total_w = np.bincount(groups, weights=w2, minlength=n_groups)
    mean_e = np.bincount(groups, weights=w2 * (r / omega), minlength=n_groups) / total_w
    return float(np.sum(total_w * mean_e**2))


def least_squares_unbalance(coefficients, measured, weights, plane_names=None, groups=None,
                            sigma_amplitude_rel: float | None = None,
                            sigma_phase_rad: float | None = None) -> LeastSquaresUnbalance:
    """Solve for the complex plane unbalances ``U`` [kg m] by least squares on the readings'
    amplitude and phase residuals in units of their stated noise (``model.reading_noise``).

    coefficients : (n, p) complex, ``H`` of each row's sensor and speed per kg m; measured : (n,)
    complex readings ``Q``; weights : (n,) ``1 / scale`` of each reading (:func:`row_weights`);
    groups : (n,) int, rows that are repeated readings of one sensor at one speed share a label
    (default: every row its own), for the lack-of-fit test; sigma_* : the stated noise (default
    ``model.reading_noise``: 2 %, 2 deg).

    Goodness of fit: the lack of fit between groups against the stated noise is chi-square with
    ``2 G - 2 p`` degrees of freedom when the model explains the readings; its p-value and the
    Birge ratio ``R = sqrt(chi2 / dof)`` (R. T. Birge, Phys. Rev. 40, 207 (1932); the Particle Data
    Group's scale factor, PDG Review of Particle Physics, Introduction, sec. 5.2) are reported, and
    the covariance is scaled by ``R^2`` when ``R > 1``: the misfit read as an error common to the
    readings of a group (a model error at that sensor and speed), not averaged away by their number.
    A model error the unbalance can absorb (every coefficient off by one complex factor) shows in
    no residual: the scaled uncertainty is then still a lower bound, and the fix is a calibrated model.

    Conditioning: for least squares ``||dz|| / ||z|| <= kappa ||dy|| / ||y||`` to first order
    (Golub and Van Loan, *Matrix Computations*, 4th ed., 2013, sec. 5.3.8; the residual term is
    second order for a fit that explains its readings), with ``kappa`` the condition number of the
    dimensionless relative system (``noise_system`` at unit sigma: every row of ``y`` is about 1, so
    ``||dy|| / ||y||`` is the relative reading error). ``condition_number`` is that ``kappa``.

    Raises :class:`BalanceInputError` when there are no more equations than planes, or when
    ``kappa > MAX_ERROR_AMPLIFICATION / REFERENCE_READING_ERROR`` (100: a 1 % reading error could
    move the unbalance by more than itself), naming the planes of the weakest direction.
    """
    h = np.asarray(coefficients, dtype=complex)
    fit = least_squares_unbalance_stack(h[None], np.asarray(measured, dtype=complex)[None],
                                        np.asarray(weights, dtype=float)[None], plane_names,
                                        None if groups is None else np.asarray(groups)[None],
                                        sigma_amplitude_rel, sigma_phase_rad)[0]
    if isinstance(fit, BalanceInputError):
        raise fit
    return fit


def least_squares_unbalance_stack(coefficients, measured, weights, plane_names=None, groups=None,
                                  sigma_amplitude_rel: float | None = None,
                                  sigma_phase_rad: float | None = None) -> list:
    """:func:`least_squares_unbalance` of ``K`` problems of one shape at once: coefficients
    (K, n, p) complex, measured and weights (K, n), groups (K, n) or None. Returns per problem its
    :class:`LeastSquaresUnbalance`, or the :class:`BalanceInputError` it would raise.

    Why stacked: the live unbalance estimate (``monitor.unbalance_estimate``) makes one fit per 5 s
    of log, and offline replay reads days of it; a single fit of a few hundred rows costs its
    numpy calls' set-up (~0.7 ms), not its arithmetic. The noise systems and both SVDs are built
    for all problems in one call each (LAPACK's ``gesdd`` per matrix either way: the same numbers,
    bitwise, as one problem at a time); the small products after them stay per problem, in the
    same operations as always."""
    h = np.asarray(coefficients, dtype=complex)
    q = np.asarray(measured, dtype=complex)
    w = np.asarray(weights, dtype=float)
    n_problems, n, p = h.shape
    names = list(plane_names) if plane_names is not None else [f"#{j + 1}" for j in range(p)]
    sigma_a, sigma_phi = default_sigmas()
    sigma_a = sigma_a if sigma_amplitude_rel is None else float(sigma_amplitude_rel)
    sigma_phi = sigma_phi if sigma_phase_rad is None else float(sigma_phase_rad)
    if n <= p:
        message = (f"too sparse: {n} 1X reading(s) for {p} balancing plane(s) ({', '.join(names)}); "
                   "least squares needs more readings than planes (more sensors or more speeds)")
        # one exception per problem: a shared instance raised twice would chain both tracebacks on it
        return [BalanceInputError(message) for _ in range(n_problems)]
    relative, y_relative = noise_system(h, q, w, 1.0, 1.0)
    sv_rel, vh_rel = np.linalg.svd(relative, full_matrices=False)[1:]
    # the system at the stated noise is the relative one with its amplitude rows divided by sigma_a and
    # its phase rows by sigma_phi (noise_system's row scaling, the same products): scaled, not rebuilt
    row_scale = np.concatenate([np.full(n, 1.0 / sigma_a), np.full(n, 1.0 / sigma_phi)])
    ms, ys = relative * row_scale[:, None], y_relative * row_scale
    uas, svs, vhs = np.linalg.svd(ms, full_matrices=False)
    if groups is None:
        labels, firsts, n_groups_k = np.broadcast_to(np.arange(n), (n_problems, n)), [0] * n_problems, [n] * n_problems
    else:
        # each problem's groups numbered 0..G-1 in sorted order (np.unique's inverse), all problems in
        # one call: problem k's labels offset by k x (the largest label + 1) stay apart and in order
        g = np.asarray(groups).reshape(n_problems, n)
        _values, inverse = np.unique(g - g.min() + (g.max() - g.min() + 1) * np.arange(n_problems)[:, None],
                                     return_inverse=True)
        labels = inverse.reshape(n_problems, n)
        firsts, lasts = labels.min(axis=1).tolist(), labels.max(axis=1).tolist()
        n_groups_k = [b - a + 1 for a, b in zip(firsts, lasts)]
    limit = MAX_ERROR_AMPLIFICATION / REFERENCE_READING_ERROR
    out: list = []
    for k in range(n_problems):
        cond = float(sv_rel[k, 0] / sv_rel[k, -1]) if sv_rel[k, -1] > 0 else float("inf")
        weakest = vh_rel[k, -1][:p] + 1j * vh_rel[k, -1][p:]
        if not cond <= limit:
            # the planes in the direction the data do not see: one plane alone when no sensor sees it,
            # several when the sensors see only a combination of them
            part = np.abs(weakest) / np.abs(weakest).max()
            involved = " and ".join(repr(names[j]) for j in np.flatnonzero(part > 0.1))
            out.append(BalanceInputError(
                f"rank-deficient: the logged sensors at the speeds used do not see the unbalance on plane(s) {involved} "
                f"apart from the others (condition number {cond:.3g} > {limit:.3g}: a 1X reading error of "
                f"{REFERENCE_READING_ERROR:.0%} could move the unbalance by more than itself); add a sensor or speeds "
                "where that plane responds, move the planes apart, or balance fewer planes"))
            continue
        m, y, ua, sv, vh = ms[k], ys[k], uas[k], svs[k], vhs[k]
        # the least-squares solution from the SVD, z = V diag(1/s) U^T y (what lstsq computes)
        v = vh.T
        z = v @ ((ua.T @ y) / sv)
        r = y - m @ z
        chi2 = float(r @ r)
        label, n_groups = labels[k] - firsts[k], n_groups_k[k]
        omega_a = w[k] / sigma_a
        omega_p = w[k] / sigma_phi
        lack = _group_chi2(r[:n], omega_a, label, n_groups) + _group_chi2(r[n:], omega_p, label, n_groups)
        lack_dof = 2 * n_groups - 2 * p
        pure, pure_dof = max(chi2 - lack, 0.0), 2 * n - 2 * n_groups
        p_value = chi_square_p_value(lack, lack_dof)
        birge = math.sqrt(lack / lack_dof) if lack_dof > 0 else float("nan")
        # (M^T M)^-1 = V diag(1/s^2) V^T from the SVD: no normal equations formed (their condition is cond^2)
        cov = (v / sv**2) @ v.T * max(1.0, birge**2 if lack_dof > 0 else 1.0)
        u = z[:p] + 1j * z[p:]
        out.append(LeastSquaresUnbalance(u, cov, q[k] - h[k] @ u, chi2, 2 * n - 2 * p, lack, lack_dof, pure, pure_dof,
                                         p_value, birge, cond, weakest))
    return out


def fit_summary(fit: LeastSquaresUnbalance) -> dict:
    """The goodness of fit as JSON (``balance`` and the live estimate; README "Balancing"): the
    lack-of-fit chi-square against the stated noise, its degrees of freedom, per degree of freedom,
    p-value, the Birge ratio, the scale applied to the uncertainty, the pure-error (noise) chi-square
    per degree of freedom, and whether the model explains the readings (``explained``; None when
    there is nothing to test it by)."""
    testable = fit.lack_of_fit_dof > 0
    finite = lambda v: float(v) if math.isfinite(v) else None  # noqa: E731
    return {"chi2": fit.lack_of_fit_chi2, "dof": fit.lack_of_fit_dof,
            "chi2_per_dof": fit.lack_of_fit_chi2 / fit.lack_of_fit_dof if testable else None,
            "p_value": finite(fit.p_value), "birge_ratio": finite(fit.birge_ratio),
            "uncertainty_scale": max(1.0, fit.birge_ratio) if testable else 1.0,
            "noise_chi2_per_dof": fit.pure_error_chi2 / fit.pure_error_dof if fit.pure_error_dof > 0 else None,
            "explained": bool(fit.explained) if testable else None}


def fit_warnings(fit: LeastSquaresUnbalance) -> list[str]:
    """The warnings of a fit: a model that does not explain the readings (or cannot be tested), an
    ill-conditioned problem (``WARN_CONDITION_NUMBER``)."""
    out = []
    if fit.lack_of_fit_dof <= 0:
        out.append("the fit cannot be tested: as many independent readings as unknowns (one speed, as many sensors "
                   "as planes), so any model fits them; use more speeds or sensors to check the model")
    elif not fit.explained:
        out.append(f"the model does not explain the readings within the stated noise (lack of fit chi2/dof "
                   f"{fit.lack_of_fit_chi2 / fit.lack_of_fit_dof:.3g}, p = {fit.p_value:.2g}); the unbalance is biased "
                   f"by the model's error, the uncertainty is scaled by the Birge ratio {fit.birge_ratio:.3g} and is still "
                   "a lower bound: calibrate the model to the machine first (blower-model calibrate)")
    if fit.condition_number > WARN_CONDITION_NUMBER:
        out.append(f"ill-conditioned (condition number {fit.condition_number:.3g}): a 1X reading error of "
                   f"{REFERENCE_READING_ERROR:.0%} could move the unbalance by up to "
                   f"{fit.condition_number * REFERENCE_READING_ERROR:.0%}")
    return out


def disagreement(a: LeastSquaresUnbalance, b: LeastSquaresUnbalance) -> np.ndarray:
    """(p,) ``|U_a - U_b| / sqrt(s_a^2 + s_b^2)`` per plane, ``s`` the 1-sigma radius: for two
    independent estimates of one complex unbalance with circular Gaussian errors ``|d|^2`` is
    ``(s^2 / 2) chi2_2``, so ``P(ratio > k) = exp(-k^2)`` (the Rayleigh tail): above 3 by chance once
    in 8000."""
    s = np.hypot(a.uncertainty_kg_m, b.uncertainty_kg_m)
    return np.abs(a.unbalance_kg_m - b.unbalance_kg_m) / np.where(s > 0, s, np.inf)


#: Two estimates disagree beyond this many combined sigma (:func:`disagreement`).
MAX_DISAGREEMENT_SIGMA = 3.0


# -- ISO 21940-11 ---------------------------------------------------------------------------------
def permissible_unbalance_kg_m(grade_mm_s, mass_kg, speed_rpm):
    """ISO 21940-11 permissible residual unbalance ``U_per = G m / W`` [kg m] for grade ``G`` [mm/s],
    mass ``m`` [kg] and maximum service speed [rpm] (``9549 G m / n`` g mm, ``standards.md``)."""
    return np.asarray(grade_mm_s, dtype=float) * 1e-3 * np.asarray(mass_kg, dtype=float) / rpm_to_rad_s(speed_rpm)


def equivalent_grade_mm_s(unbalance_kg_m, mass_kg, speed_rpm):
    """Balance grade [mm/s] that an unbalance ``U`` [kg m] on mass ``m`` [kg] at ``speed_rpm`` equals:
    ``G = 1000 U W / m`` (the inverse of :func:`permissible_unbalance_kg_m`)."""
    return 1e3 * np.asarray(unbalance_kg_m, dtype=float) * rpm_to_rad_s(speed_rpm) / np.asarray(mass_kg, dtype=float)


#: The reference unbalance resolved onto the planes must reproduce the map's reference response to
#: this relative r.m.s. (it does to round-off when the reference sits on the planes, ``tests/test_influence``).
REFERENCE_ON_PLANES_RTOL = 1e-6


def reference_plane_unbalance_kg_m(response_map) -> np.ndarray | None:
    """(p,) complex: the map's reference unbalance (the rotor file's ``[[unbalance]]``) resolved onto
    its balancing planes, from superposition: the reference response of every sensor at every speed
    is ``sum_p influence[s, p, n] U_p`` (``model.influence``), solved by least squares. None when
    the map has no planes or the reference does not sit on them (relative residual above
    ``REFERENCE_ON_PLANES_RTOL``)."""
    h = np.asarray(response_map.influence)
    if h.shape[1] == 0:
        return None
    reading = np.stack([response_map.sensor_phasor(s) for s in response_map.sensor_names])   # (S, N)
    a = np.transpose(h, (0, 2, 1)).reshape(-1, h.shape[1])
    b = reading.reshape(-1)
    u, *_ = np.linalg.lstsq(a, b, rcond=None)
    scale = np.linalg.norm(b)
    if not scale > 0 or np.linalg.norm(b - a @ u) > REFERENCE_ON_PLANES_RTOL * scale:
        return None
    return u


def reference_permissible_scale(grade_mm_s: float, response_map) -> float:
    """Multiple of the map's reference unbalance that is "1 x permissible" [-]: the one definition
    the monitor's ``excess-response`` prediction, the simulated plant's unbalance ratios and
    ``balance`` share. Each plane's ISO 21940-11 permissible is ``G m_p / W`` with ``m_p`` its static
    mass share (``model.response.plane_mass_shares_kg``); the scale is the largest at which no plane's
    share of the reference exceeds its permissible, ``min_p U_per,p / |U_ref,p|`` (exact for a
    reference on one plane: the reference blower's 2.652e-3 kg m on the impeller, whose 380.8 kg
    share permits 3.818e-3 kg m at G6.3 and 6000 rpm: 1.440). A map without planes, or whose
    reference is not on them, falls back to the whole rotor's mass (``G m / W`` for 573.8 kg on
    the reference blower: 2.169; the definition of maps written before the planes existed)."""
    u_ref = reference_plane_unbalance_kg_m(response_map)
    n = response_map.working_speed_rpm
    if u_ref is not None:
        magnitude = np.abs(u_ref)
        on = magnitude > 1e-9 * magnitude.max()
        permissible = permissible_unbalance_kg_m(grade_mm_s, np.asarray(response_map.plane_masses_kg)[on], n)
        return float(np.min(permissible / magnitude[on]))
    return float(permissible_unbalance_kg_m(grade_mm_s, response_map.rotor_mass_kg, n) / response_map.reference_unbalance_kg_m)


def correction_weight(unbalance_kg_m: complex, radius_m: float) -> tuple[float, float]:
    """``(mass_kg, angle_deg)`` of the correction weight at ``radius_m`` [m] that cancels a heavy spot
    ``U`` [kg m]: ``|U| / r`` placed opposite it, ``(arg U + 180) mod 360`` [deg from the notch, in the
    direction of rotation]."""
    mass, angle = correction_weights(unbalance_kg_m, radius_m)
    return float(mass), float(angle)


def correction_weights(unbalance_kg_m, radius_m) -> tuple[np.ndarray, np.ndarray]:
    """:func:`correction_weight` of arrays (one per plane): masses ``|U| / r`` [kg] (``U`` [kg m],
    ``radius_m`` [m]) and angles ``(arg U + 180) mod 360`` [deg from the notch, in the direction of
    rotation: opposite the heavy spot]."""
    return (complex_magnitude(unbalance_kg_m) / radius_m,
            np.mod(np.degrees(np.angle(unbalance_kg_m)) + 180.0, 360.0))


def complex_magnitude(values) -> np.ndarray:
    """``|u|`` of each complex value by C ``hypot``, as ``abs`` of one value computes it (numpy's
    array ``abs`` of complex may differ from that in the last bit: a plane's result must not depend
    on whether it was computed alone or as a column)."""
    u = np.asarray(values, dtype=complex)
    return np.array([abs(x) for x in u.reshape(-1).tolist()]).reshape(u.shape)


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
    # the planes as columns (the live estimate makes one per 5 s of log: numpy calls per plane and
    # field cost more than the fit)
    u = np.asarray(unbalance_kg_m, dtype=complex)
    radii = np.asarray(radii_m, dtype=float)
    magnitude = complex_magnitude(u)
    permissible = permissible_unbalance_kg_m(grade_mm_s, masses_kg, service_speed_rpm)
    mass, opposite = correction_weights(u, radii)
    columns = zip(names, magnitude.tolist(), heavy_spot_angle_deg(u).tolist(), np.asarray(uncertainty_kg_m).tolist(),
                  np.broadcast_to(permissible, u.shape).tolist(), (magnitude / permissible).tolist(),
                  equivalent_grade_mm_s(magnitude, masses_kg, service_speed_rpm).tolist(), mass.tolist(),
                  opposite.tolist(), radii.tolist(),
                  np.asarray(positions_m, dtype=float).tolist(), np.asarray(masses_kg, dtype=float).tolist())
    return [{"name": name, "unbalance_kg_m": mag, "angle_deg": angle, "uncertainty_kg_m": sigma,
             "permissible_kg_m": per, "ratio_to_permissible": ratio, "equivalent_grade_mm_s": grade,
             "correction": {"mass_kg": mass, "radius_m": radius, "angle_deg": opposite},
             "position_m": position, "mass_share_kg": share}
            for (name, mag, angle, sigma, per, ratio, grade, mass, opposite, radius, position, share) in columns]
