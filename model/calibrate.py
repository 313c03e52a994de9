"""Calibration: the rotor's uncertain parameters fitted to the 1X phasors of a run-up or coast-down.

Measurement model (``interfaces.md`` "Phase", ``model.influence``): the 1X phasor ``m`` of sensor
``s`` at speed ``n``, in the sensor's own quantity, is ``m = sum_p H_sp(n; theta) u_p + noise``,
with ``H`` the influence coefficients of the model with parameters ``theta`` and ``u_p`` the complex
unbalance at plane ``p`` [kg m] (``U exp(i angle)``, angle from the keyphasor notch in the direction
of rotation). The response is linear in ``u`` and nonlinear in ``theta``.

Noise model (``model.reading_noise``, the one ``blower-model balance`` uses; the plant's order
filter, ``replay.simulate.NoiseModel``): relative amplitude error ``sigma_a`` and phase error
``sigma_phi`` [rad], independent. To first order ``(m - p) / m = eps_a + i eps_phi``, so the
residual of a reading is ``Re((m - p) / m) / sigma_a`` and ``Im((m - p) / m) / sigma_phi``:
amplitude and phase errors, each in units of its noise, and still linear in ``u`` (the weights use
the measured ``m``, whose own 2 % error biases them negligibly).

Estimator: weighted nonlinear least squares (``scipy.optimize.least_squares``, trust-region
reflective) over ``x = ln(theta / theta_0)`` within ``theta_0 / BOUND_FACTOR .. theta_0 x
BOUND_FACTOR``, with ``u`` eliminated at every evaluation by variable projection (Golub and Pereyra,
SIAM J. Numer. Anal. 10, 1973): for given ``theta`` the linear problem for ``u`` is solved exactly
and the residual is its projection ``(I - A A^+) y``, so the optimizer sees only the few nonlinear
parameters. Uncertainty: the covariance ``s^2 (J^T J)^-1`` of the joint problem (``J`` over
``x`` and ``Re u``, ``Im u`` at the solution, ``s^2`` the residual variance per degree of freedom:
the noise level is estimated from the data, not assumed).

Identifiability: a direction of ``x`` whose standard error exceeds ``FLAT_LOG_STD`` (the data do not
determine it to better than a factor ``exp(FLAT_LOG_STD)``), from the singular values of the
projected Jacobian, or whose singular value is round-off beside the largest, is not fitted: the
parameter with the largest share of it is held at its initial value and named in the warnings.
The screen runs first on the Jacobian at the initial values with the noise the weights assume
(holding a parameter there only drops its column), then at the solution with the noise found
(a hold there refits the rest). Remaining pairs with correlation
``|r| > MAX_CORRELATION`` are named in the warnings too (fitted, but only their combination is
determined).

Measured critical speeds and amplification factors: API 684's half-power method
(``model.api684.amplification_factor``) on each sensor's measured displacement amplitude against
speed, smoothed by a local quadratic fit (Savitzky-Golay) over a window shorter than the
calibrated model's half-power band.

Pure functions over numpy arrays; no file or plotting here (``model.calibrate_cli``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from .api684 import amplification_factor
from .critical_speeds import critical_speeds_rpm
from .parameters import Parameter, parameter_value, with_parameters, with_unbalance
from .reading_noise import complex_std, default_sigmas, noise_system
from .response import resonance_peak
from .rotor import Rotor
from .units import rpm_to_rad_s

#: Parameters move at most this factor either way from the model's value: wider than any honest
#: uncertainty of a bearing stiffness (Eq. 8's film term, the catalogue geometry) or an assumed
#: damping, narrow enough that the trust region never wanders into a different machine.
BOUND_FACTOR = 10.0
#: A direction of ln(theta) with a standard error above this is flat: the data leave it uncertain
#: by more than +/-30 % (1 sigma), no better than the estimate it started from (Kramer's damping rule
#: spans a factor 10, standards.md; a catalogue bearing stiffness is good to tens of per cent).
FLAT_LOG_STD = 0.3
#: A direction whose singular value is below this fraction of the largest is flat whatever the
#: noise: the Jacobian is rank-deficient to round-off (two parameters that act as one, such as two
#: dampings at one station).
FLAT_RELATIVE_SINGULAR_VALUE = 1e-8
#: Parameters correlated beyond this are named in the warnings (the issue's threshold).
MAX_CORRELATION = 0.95
#: Readings below this fraction of the working speed are not used: a 1X filter needs revolutions
#: to settle, and the W^2-small slow-roll acceleration is noise in practice.
MIN_SPEED_FRACTION = 0.05
#: Readings of one sensor within this speed bin [rpm] are averaged (complex mean, weight sqrt(n)):
#: a long steady run adds information, not cost.
BIN_RPM = 1.0
#: At least this many readings inside a critical speed's half-power band (per sensor) to identify
#: its damping: fewer and the peak is a few points that any damping fits.
MIN_POINTS_PER_BAND = 5
#: Evaluations per free parameter (and one) a least-squares pass may spend: a converging fit of
#: this problem takes 10-20 iterations; the bound keeps a wandering one finite.
MAX_NFEV_PER_PARAMETER = 40
#: Finite-difference step in ln(theta) (relative 1e-6): far above the TMM's round-off, far below
#: any parameter's uncertainty.
DIFF_STEP = 1e-6


@dataclass(frozen=True)
class Readings:
    """1X readings: per reading its sensor index, speed [rpm], complex phasor in the sensor's own
    quantity (``A exp(-i lag)``) and the number of raw readings averaged into it."""

    sensor: np.ndarray
    speed_rpm: np.ndarray
    phasor: np.ndarray
    count: np.ndarray

    @property
    def size(self) -> int:
        return int(self.speed_rpm.size)


def bin_readings(sensor, speed_rpm, phasor, bin_rpm: float = BIN_RPM) -> Readings:
    """Average each sensor's readings within speed bins of ``bin_rpm`` [rpm] (complex mean)."""
    sensor = np.asarray(sensor, dtype=int)
    speed = np.asarray(speed_rpm, dtype=float)
    phasor = np.asarray(phasor, dtype=complex)
    key = sensor.astype(np.int64) * (1 << 40) + np.floor(speed / bin_rpm).astype(np.int64)
    uniq, inverse, count = np.unique(key, return_inverse=True, return_counts=True)
    mean = lambda v: np.bincount(inverse, weights=v, minlength=uniq.size) / count  # noqa: E731
    s = (uniq >> 40).astype(int)
    ph = mean(phasor.real) + 1j * mean(phasor.imag)
    return Readings(s, mean(speed), ph, count)


@dataclass(frozen=True)
class FitResult:
    """What :func:`fit` found. ``values`` holds every parameter (held ones at their initial value)."""

    parameters: tuple[Parameter, ...]
    initial: np.ndarray
    values: np.ndarray
    std_error: np.ndarray          # NaN for held parameters
    held: tuple[bool, ...]
    unbalance_kg_m: np.ndarray     # (n_planes,) complex
    unbalance_before_kg_m: np.ndarray  # (n_planes,) complex: the best unbalance for the initial parameters
    unbalance_cov: np.ndarray      # (2 n_planes, 2 n_planes) covariance of [Re u, Im u] [kg^2 m^2]
    residual_before: float         # rms relative complex error |m - p| / |m| at the initial parameters
    residual_after: float
    noise_scale: float             # s: rms weighted residual per degree of freedom (1 = the assumed noise)
    correlation: np.ndarray        # over the fitted parameters
    evaluations: int
    elapsed_s: float
    warnings: tuple[str, ...] = field(default=())


class _Problem:
    """The weighted, projected least-squares problem of one parameter set (module docstring)."""

    def __init__(self, rotor, parameters, readings: Readings, influence, sigma_amplitude_rel: float,
                 sigma_phase_rad: float):
        self.rotor, self.parameters, self.readings = rotor, list(parameters), readings
        self.influence = influence
        self.initial = np.array([parameter_value(rotor, p) for p in self.parameters])
        self.speeds, self.speed_index = np.unique(readings.speed_rpm, return_inverse=True)
        # a bin's mean of ``count`` readings errs by 1 / sqrt(count) of one reading's relative error
        self.weights = np.sqrt(readings.count) / np.abs(readings.phasor)
        self.sigmas = (sigma_amplitude_rel, sigma_phase_rad)
        self.evaluations = 0

    def design(self, values) -> np.ndarray:
        """(K, P) complex: each reading's influence coefficient to each plane."""
        rotor = with_parameters(self.rotor, self.parameters, values) if self.parameters else self.rotor
        h = self.influence(rotor, self.speeds)            # (S, P, N)
        self.evaluations += 1
        return h[self.readings.sensor, :, self.speed_index]

    def real_system(self, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``M z ~ y`` with ``z = [Re u, Im u]``: the readings' amplitude and phase residuals in units
        of the noise (``model.reading_noise.noise_system``, shared with ``blower-model balance``)."""
        return noise_system(h, self.readings.phasor, self.weights, *self.sigmas)

    def solve(self, values):
        m, y = self.real_system(self.design(values))
        z, *_ = np.linalg.lstsq(m, y, rcond=None)
        return z, y - m @ z, m

    def relative_rms(self, values, z) -> float:
        q = self.design(values) / self.readings.phasor[:, None]
        u = z[: q.shape[1]] + 1j * z[q.shape[1]:]
        return float(np.sqrt(np.mean(np.abs(1.0 - q @ u) ** 2)))


def fit(rotor: Rotor, parameters, readings: Readings, influence, plane_stations, *,
        sigma_amplitude_rel: float = default_sigmas()[0], sigma_phase_rad: float = default_sigmas()[1]) -> FitResult:
    """Fit ``parameters`` of ``rotor`` and the unbalance at ``plane_stations`` to ``readings``.

    ``influence(rotor, speed_rpm) -> (n_sensors, n_planes, n_speeds)`` complex coefficients in each
    sensor's own quantity per kg m at each plane (``model.influence``). Module docstring for the
    method; ``sigma_*`` set the relative weight of amplitude and phase (their scale is re-estimated).
    """
    started = time.perf_counter()
    problem = _Problem(rotor, parameters, readings, influence, sigma_amplitude_rel, sigma_phase_rad)
    n_par, n_planes = len(problem.parameters), len(plane_stations)
    x0 = np.zeros(n_par)
    z0, _, _ = problem.solve(problem.initial)
    before = problem.relative_rms(problem.initial, z0)
    labels = [p.label for p in problem.parameters]
    warnings: list[str] = []
    x = x0.copy()
    lim = math.log(BOUND_FACTOR)

    def projected(xx):
        return problem.solve(problem.initial * np.exp(xx))[1]

    # screen at the start, at the noise the weights assume (s = 1): the Jacobian of a subset is its
    # columns, so every hold is free; the fit's own check below uses the noise it finds
    r0 = projected(x0)
    jac0 = np.column_stack([(projected(np.where(np.arange(n_par) == j, DIFF_STEP, 0.0)) - r0) / DIFF_STEP
                            for j in range(n_par)]) if n_par else np.zeros((r0.size, 0))
    free = np.ones(n_par, dtype=bool)
    while free.any():
        idx = np.nonzero(free)[0]
        k, why = _weakest_parameter(jac0[:, idx], 1.0, [labels[j] for j in idx])
        if k is None:
            break
        warnings.append(_held_message(problem, idx[k], why))
        free[idx[k]] = False
    for _ in range(n_par + 1):   # each pass fits the free parameters or holds one more
        idx = np.nonzero(free)[0]
        if idx.size == 0:
            break

        def residual(xf, idx=idx):
            xx = np.zeros(n_par)
            xx[idx] = xf
            return projected(xx)

        sol = least_squares(residual, x[idx], bounds=(-lim, lim), method="trf", diff_step=DIFF_STEP,
                            x_scale="jac", max_nfev=MAX_NFEV_PER_PARAMETER * (idx.size + 1))
        x = np.zeros(n_par)
        x[idx] = sol.x
        dof = max(sol.fun.size - idx.size - 2 * n_planes, 1)
        k, why = _weakest_parameter(sol.jac, math.sqrt(2.0 * sol.cost / dof), [labels[j] for j in idx])
        if k is None:
            break
        warnings.append(_held_message(problem, idx[k], why))
        free[idx[k]] = False
        x[idx[k]] = 0.0
    values = problem.initial * np.exp(x)
    idx = np.nonzero(free)[0]
    z, r, m = problem.solve(values)
    after = problem.relative_rms(values, z)
    # joint Jacobian over [x_free, z]: d r / d z = -M; d r / d x by forward differences at fixed z
    cols = []
    for j in idx:
        xx = x.copy()
        xx[j] += DIFF_STEP
        m_j, y_j = problem.real_system(problem.design(problem.initial * np.exp(xx)))
        cols.append(((y_j - m_j @ z) - r) / DIFF_STEP)
    jac = np.column_stack(cols + [-m]) if cols else -m
    dof = max(r.size - jac.shape[1], 1)
    s2 = float(r @ r) / dof
    cov = s2 * np.linalg.pinv(jac.T @ jac)
    std_x = np.sqrt(np.clip(np.diag(cov)[: idx.size], 0.0, None))
    std = np.full(n_par, np.nan)
    std[idx] = values[idx] * std_x            # delta method: d theta = theta d x
    c = cov[: idx.size, : idx.size]
    d = np.sqrt(np.clip(np.diag(c), 1e-300, None))
    corr = c / np.outer(d, d)
    for a in range(idx.size):
        for b in range(a + 1, idx.size):
            if abs(corr[a, b]) > MAX_CORRELATION:
                warnings.append(f"{problem.parameters[idx[a]].label} and {problem.parameters[idx[b]].label}: correlation "
                                f"{corr[a, b]:+.3f}; the log determines their combination, not each alone")
    for j in idx:
        if abs(x[j]) > lim * 0.999:
            warnings.append(f"{problem.parameters[j].label}: at its bound ({values[j]:.4g}, x{math.exp(x[j]):.3g} the "
                            f"initial value); the model may miss something the log shows")
    u = z[:n_planes] + 1j * z[n_planes:]
    u0 = z0[:n_planes] + 1j * z0[n_planes:]
    return FitResult(tuple(problem.parameters), problem.initial, values, std, tuple(not f for f in free), u, u0,
                     cov[idx.size:, idx.size:], before, after, math.sqrt(s2), corr, problem.evaluations,
                     time.perf_counter() - started, tuple(warnings))


def _weakest_parameter(jac: np.ndarray, noise_scale: float, labels) -> tuple[int | None, str]:
    """The column to hold when the weakest direction of ``jac`` (over ln theta) is flat (module
    docstring): its standard error ``noise_scale / sigma_min`` above ``FLAT_LOG_STD``, or ``sigma_min``
    round-off beside ``sigma_max``; ``(None, "")`` when every direction is determined."""
    _, sv, vt = np.linalg.svd(jac, full_matrices=False)
    with np.errstate(divide="ignore"):
        std = noise_scale / sv[-1]
    if not (std > FLAT_LOG_STD or sv[-1] < FLAT_RELATIVE_SINGULAR_VALUE * sv[0]):
        return None, ""
    weakest = vt[-1]
    share = ", ".join(f"{labels[j]} {weakest[j]:+.2f}" for j in np.argsort(-np.abs(weakest)) if abs(weakest[j]) > 0.2)
    return int(np.argmax(np.abs(weakest))), f"standard error x{math.exp(min(std, 50.0)):.3g} along {share}"


def _held_message(problem: _Problem, k: int, why: str) -> str:
    p = problem.parameters[k]
    return (f"{p.label}: not determined by this log (a flat direction of the fit, {why}); kept at its initial "
            f"value {problem.initial[k]:.4g} {p.unit}")


def fitted_rotor(rotor: Rotor, result: FitResult, plane_stations) -> Rotor:
    """The rotor with the fitted parameters and the fitted unbalance (its only unbalance)."""
    out = with_parameters(rotor, result.parameters, result.values) if result.parameters else rotor
    return with_unbalance(out, plane_stations, result.unbalance_kg_m)


def unbalance_std_kg_m(result: FitResult) -> np.ndarray:
    """1-sigma uncertainty of each plane's unbalance [kg m], as ``blower-model balance`` states it
    (``model.balance``): the radius ``sqrt(var Re u + var Im u)`` of the complex estimate's error, from
    the joint covariance (so it includes what the parameters' uncertainty adds)."""
    return complex_std(result.unbalance_cov)


def displacement_amplitude(phasor, quantity: str, speed_rpm) -> np.ndarray:
    """|displacement| [m] of a 1X reading in ``quantity``: |a| / W^2, |v| / W, |x| (1X only)."""
    w = rpm_to_rad_s(np.asarray(speed_rpm, dtype=float))
    power = {"acceleration": 2, "velocity": 1, "displacement": 0}[quantity]
    return np.abs(phasor) / w**power


def measured_resonances(readings: Readings, quantities, guesses_rpm, bandwidths_rpm):
    """Per guessed critical: ``(peak_rpm, af, sensor)`` measured by the half-power method on the
    sensor with the most pronounced peak near the guess. The peak speed is reported even where its
    half-power band is not complete (AF NaN: a mode damped so heavily that the response does not
    fall to 1/sqrt(2) before the next mode); both NaN where no sensor shows a peak inside the
    logged speeds.

    Each sensor's displacement amplitude is put on a uniform grid (the median reading spacing) and
    smoothed by a quadratic Savitzky-Golay fit over a quarter of the model's half-power band
    ``bandwidths_rpm`` (at least 5 points; a quarter of 25 % of the speed for a mode without a band),
    which keeps the peak's shape while removing the noise; the search starts at the highest smoothed
    point within a band of the guess.
    """
    from scipy.signal import savgol_filter   # only here: scipy.signal is slow to import

    out = []
    for guess, band in zip(guesses_rpm, bandwidths_rpm):
        best = (np.nan, np.nan, -1, (False, 0.0))
        for s, quantity in enumerate(quantities):
            sel = readings.sensor == s
            speed, amp = readings.speed_rpm[sel], displacement_amplitude(readings.phasor[sel], quantity, readings.speed_rpm[sel])
            order = np.argsort(speed)
            speed, amp = speed[order], amp[order]
            if speed.size < 2 * MIN_POINTS_PER_BAND or not speed[0] < guess < speed[-1]:
                continue
            step = max(float(np.median(np.diff(speed))), BIN_RPM)
            grid = np.arange(speed[0], speed[-1], step)
            # a mode without a half-power band is broad: smooth over a quarter of 25 % of its speed
            width = band if np.isfinite(band) else 0.25 * guess
            window = max(5, int(0.25 * width / step) | 1)
            if window >= grid.size:
                continue
            smooth = savgol_filter(np.interp(grid, speed, amp), window, 2)
            # start the half-power search at the highest point within a band around the guess, not
            # at the first local maximum climbing from it (noise leaves bumps on a flat peak)
            near = np.abs(grid - guess) <= max(width, 0.05 * guess)
            if not near.any():
                continue
            start = grid[near][np.argmax(smooth[near])]
            af, _, _, peak = amplification_factor(grid, smooth, start)
            interior = grid[0] < peak < grid[-1] and abs(peak - guess) <= max(width, 0.05 * guess)
            if not interior:
                continue
            rank = (bool(np.isfinite(af)), float(np.interp(peak, grid, smooth) / np.median(smooth)))
            if rank > best[3]:
                best = (peak, af, s, rank)
        out.append(best[:3])
    return out


def model_resonances(rotor: Rotor):
    """``(critical_speeds_rpm, af, bandwidth_rpm)`` of ``rotor`` with its own unbalance: the undamped
    roots of Eq. 16 and the API 684 half-power AF of each damped peak (``model.response.resonance_peak``)."""
    nc = critical_speeds_rpm(rotor)
    af, band = [], []
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        for c in nc:
            a, n1, n2, _ = resonance_peak(rotor, c)
            af.append(a)
            band.append(n2 - n1)
    return nc, np.array(af), np.array(band)


def points_in_bands(readings: Readings, n_sensors: int, nc_rpm, bandwidth_rpm) -> np.ndarray:
    """(n_criticals,) fewest readings of any sensor inside each critical's half-power band."""
    out = []
    for c, b in zip(nc_rpm, bandwidth_rpm):
        half = 0.5 * (b if np.isfinite(b) else 0.1 * c)
        inside = np.abs(readings.speed_rpm - c) <= half
        out.append(min(int(np.sum(readings.count[inside & (readings.sensor == s)])) for s in range(n_sensors)))
    return np.array(out, dtype=int)


#: Speeds of the before/after curves: enough to draw a half-power band of AF 50 at 6000 rpm.
BODE_POINTS = 1200


def bode_curves(rotor: Rotor, calibrated: Rotor, result: FitResult, influence, readings: Readings) -> dict:
    """Each sensor's predicted 1X reading over the logged speed range, before (the model's
    parameters with their own best unbalance) and after calibration: ``{"speed_rpm": (n,),
    "before": (S, n), "after": (S, n)}`` complex, in each sensor's own quantity."""
    grid = np.linspace(readings.speed_rpm.min(), readings.speed_rpm.max(), BODE_POINTS)
    return {"speed_rpm": grid,
            "before": np.einsum("spn,p->sn", influence(rotor, grid), result.unbalance_before_kg_m),
            "after": np.einsum("spn,p->sn", influence(calibrated, grid), result.unbalance_kg_m)}
