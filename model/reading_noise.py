"""The noise model of a 1X reading, shared by ``blower-model balance`` and ``blower-model calibrate``.

An order tracker's 1X estimate ``m = A exp(-i lag)`` (``interfaces.md`` "Phase", ``model.phase``)
errs by a relative amplitude scatter ``sigma_a`` and a phase scatter ``sigma_phi`` [rad], independent
(the simulated plant's ``replay.simulate.NoiseModel``). To first order a prediction ``p`` is off by
``(m - p) / m = eps_a + i eps_phi``: the real part is the amplitude error, the imaginary part the
phase error, each to be divided by its own sigma. A reading's scale may be floored
(``model.balance.row_weights``: a reading far below its sensor's largest is not trusted to 1 % of
itself), which is the same model with the reading's magnitude replaced by the floor.

In the linear case ``p = sum_k H_k u_k`` (unbalance ``u`` [kg m] on each plane, ``H`` the influence
coefficients, ``model.influence``) the residuals in units of the noise are a real linear system
``M z ~ y`` in ``z = [Re u, Im u]``; its least-squares solution is the maximum-likelihood estimate,
``|y - M z|^2`` is chi-square distributed with ``2 n - 2 p`` degrees of freedom when the model is
right and the noise as stated, and ``(M^T M)^-1`` is the covariance of ``z`` (e.g. Press et al.,
*Numerical Recipes*, 3rd ed., 2007, sec. 15.4, "General linear least squares").
"""

from __future__ import annotations

import math

import numpy as np

from .reading_args import DEFAULT_AMPLITUDE_NOISE_PCT, DEFAULT_PHASE_NOISE_DEG


def default_sigmas() -> tuple[float, float]:
    """``(sigma_amplitude_rel [-], sigma_phase_rad [rad])`` of the defaults above."""
    return DEFAULT_AMPLITUDE_NOISE_PCT / 100.0, math.radians(DEFAULT_PHASE_NOISE_DEG)


def noise_system(coefficients, measured, weights, sigma_amplitude_rel, sigma_phase_rad) -> tuple[np.ndarray, np.ndarray]:
    """The residuals of ``measured ~ coefficients @ u`` in units of the noise, as ``M z ~ y``.

    coefficients : (n, p) complex, each reading's prediction per unit of each unknown (kg m);
    measured : (n,) complex readings ``m``; weights : (n,) real ``1 / scale`` of each reading, the
    magnitude its relative errors are relative to (``1 / |m|`` unfloored; ``sqrt(count) / |m|``
    for the mean of ``count`` readings); sigma_amplitude_rel [-] and sigma_phase_rad [rad]:
    scalars or (n,). Row ``i`` of the residual is ``Re(e_i (m_i - H_i u)) / sigma_a`` (amplitude)
    and ``Im(...) / sigma_phi`` (phase) with ``e_i = w_i conj(m_i) / |m_i|`` (module docstring).
    Returns ``M`` (2n, 2p) over ``z = [Re u, Im u]`` and ``y`` (2n,); with leading axes on
    ``coefficients`` (..., n, p) and the others (..., n), one system per leading index (the same
    operations, ``model.balance.least_squares_unbalance_stack``).
    """
    h = np.asarray(coefficients, dtype=complex)
    m = np.asarray(measured, dtype=complex)
    magnitude = np.abs(m)
    direction = np.where(magnitude > 0, np.conj(m) / np.where(magnitude > 0, magnitude, 1.0), 1.0)
    e = np.asarray(weights, dtype=float) * direction
    c = h * e[..., None]
    d = m * e
    wa = 1.0 / np.broadcast_to(np.asarray(sigma_amplitude_rel, dtype=float), d.shape)
    wp = 1.0 / np.broadcast_to(np.asarray(sigma_phase_rad, dtype=float), d.shape)
    system = np.concatenate([wa[..., None] * np.concatenate([c.real, -c.imag], axis=-1),
                             wp[..., None] * np.concatenate([c.imag, c.real], axis=-1)], axis=-2)
    return system, np.concatenate([wa * d.real, wp * d.imag], axis=-1)


def complex_std(covariance_real: np.ndarray) -> np.ndarray:
    """(p,) 1-sigma radius ``sqrt(var Re u + var Im u)`` of each complex unknown's error, from the
    (2p, 2p) covariance of ``[Re u, Im u]`` (its magnitude alone scatters by about half of it in
    variance, ``sqrt(C / 2)``)."""
    var = np.real(np.diag(covariance_real))
    p = var.size // 2
    return np.sqrt(np.clip(var[:p] + var[p:], 0.0, None))


def preload() -> None:
    """Import what :func:`chi_square_p_value` needs (scipy.special, about 0.5 s) now: a long-running
    process (the monitor's live estimate) calls this at start-up so that its first fit does not
    stall the evaluation of a batch."""
    import importlib

    importlib.import_module("scipy.special")


def chi_square_p_value(chi2: float, dof: int) -> float:
    """Probability that a chi-square variable with ``dof`` degrees of freedom exceeds ``chi2``
    (the upper tail; NaN without degrees of freedom)."""
    from scipy.special import chdtrc   # scipy.special only: scipy.stats costs ~0.5 s to import

    return float(chdtrc(dof, chi2)) if dof > 0 else float("nan")
