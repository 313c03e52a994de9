"""An independent finite-element model of the same lumped rotor, to cross-check the TMM.

Euler-Bernoulli beam elements (cubic Hermite; Przemieniecki, *Theory of Matrix Structural Analysis*,
1968, Eq. 5.116) join the TMM's stations; each node carries the same lumped mass ``m`` [kg] on its
displacement and diametral inertia ``J`` [kg m^2] on its slope, and the bearings' ``k_t`` [N/m] and
``k_r`` [N m/rad] as grounded springs. DOFs per node: ``[y, theta]`` with ``theta = dy/dx``.
Degrees of freedom without inertia are condensed out statically (exact, since they carry no inertia
force) and the generalized symmetric eigenproblem ``K phi = W^2 M phi`` is solved with
``scipy.linalg.eigh``. Undamped, so it checks the critical speeds of Eq. 16.
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy.linalg import LinAlgWarning, eig, eigh, solve

from .tmm import StationArrays


def beam_element_stiffness(length_m: float, ei_n_m2: float) -> np.ndarray:
    """4x4 stiffness of an Euler-Bernoulli element on ``[y1, theta1, y2, theta2]`` [N/m, N, N m/rad]."""
    L = length_m
    return (ei_n_m2 / L**3) * np.array(
        [
            [12.0, 6 * L, -12.0, 6 * L],
            [6 * L, 4 * L * L, -6 * L, 2 * L * L],
            [-12.0, -6 * L, 12.0, -6 * L],
            [6 * L, 2 * L * L, -6 * L, 4 * L * L],
        ]
    )


def assemble(stations: StationArrays) -> tuple[np.ndarray, np.ndarray]:
    """Global stiffness and (diagonal) mass matrices: 2 DOF per station, then one translational DOF
    per pedestal (mass ``m_s``, spring ``k_t`` to its journal and ``k_s`` to the ground)."""
    n = stations.n_stations
    ped = stations.pedestals
    n_ped = 0 if ped is None else ped.stations.size
    size = 2 * n + n_ped
    K = np.zeros((size, size))
    for e in range(n - 1):
        dofs = slice(2 * e, 2 * e + 4)
        K[dofs, dofs] += beam_element_stiffness(stations.field_length_m[e], stations.field_ei_n_m2[e])
    k_t = stations.k_t_n_m.astype(float).copy()
    M = np.zeros(size)
    M[0 : 2 * n : 2] = stations.mass_kg
    M[1 : 2 * n : 2] = stations.inertia_kg_m2
    for j in range(n_ped):
        i, p = int(ped.stations[j]), 2 * n + j
        k_b = k_t[i]
        k_t[i] = 0.0  # the bearing now ties the journal to its pedestal, not to the ground
        K[2 * i, 2 * i] += k_b
        K[p, p] += k_b + ped.stiffness_n_m[j]
        K[2 * i, p] -= k_b
        K[p, 2 * i] -= k_b
        M[p] = ped.mass_kg[j]
    K[0 : 2 * n : 2, 0 : 2 * n : 2] += np.diag(k_t)
    K[1 : 2 * n : 2, 1 : 2 * n : 2] += np.diag(stations.k_r_n_m_rad)
    return K, np.diag(M)


def natural_frequencies_rad_s(stations: StationArrays) -> np.ndarray:
    """Ascending undamped natural frequencies [rad/s] of the lumped FE model.

    Only DOFs with exactly zero inertia are condensed. A negative rotary inertia (``J_d - J_p`` of
    the gyroscopic option) leaves ``M`` indefinite, which ``eigh`` cannot take: then the general
    eigensolver is used and the real, non-negative eigenvalues ``W^2`` are kept.
    """
    K, M = assemble(stations)
    # express slopes in units of a mean element length: the same eigenvalues, far better conditioning
    scale = np.ones(K.shape[0])
    scale[1 : 2 * stations.n_stations : 2] = 1.0 / np.mean(stations.field_length_m)
    K = K * np.outer(scale, scale)
    M = M * np.outer(scale, scale)
    diag = np.diag(M)
    keep = diag != 0
    drop = ~keep
    if drop.any():  # static condensation of the inertia-free DOFs
        K_kk, K_kd, K_dd = K[np.ix_(keep, keep)], K[np.ix_(keep, drop)], K[np.ix_(drop, drop)]
        K = K_kk - K_kd @ solve(K_dd, K_kd.T, assume_a="sym")
        M = M[np.ix_(keep, keep)]
    if np.all(np.diag(M) > 0):
        lam, vec = eigh(K, M)
        lam = np.array([_polish(K, M, l, v) for l, v in zip(lam, vec.T)])
    else:
        lam_c, vec = eig(K, M)
        real = np.isfinite(lam_c) & (np.abs(lam_c.imag) <= 1e-9 * np.abs(lam_c)) & (lam_c.real >= 0)
        lam = np.array([_polish(K, M, l.real, _real_unit(v)) for l, v in zip(lam_c[real], vec.T[real])])
    return np.sqrt(np.clip(np.sort(lam), 0.0, None))


def _real_unit(vec: np.ndarray) -> np.ndarray:
    """The real unit vector of a complex eigenvector of a real eigenvalue (rotate it real first)."""
    v = (vec / vec[np.argmax(np.abs(vec))]).real
    return v / np.linalg.norm(v)


def _polish(K: np.ndarray, M: np.ndarray, lam: float, vec: np.ndarray, iterations: int = 2) -> float:
    """Refine one eigenpair by shifted inverse iteration and a Rayleigh quotient.

    ``eigh`` resolves the small eigenvalues of a stiff, badly scaled ``K`` only to about
    ``eps cond(K)`` (seen: 3e-6 relative at cond(K) ~ 3e11); a Rayleigh quotient of the refined
    eigenvector recovers them to ~1e-10, checked against 40-digit roots of ``det(K - W^2 M)``.
    """
    shift = lam * (1.0 - 1e-9) if lam > 0 else lam - 1e-9
    for _ in range(iterations):
        try:
            with warnings.catch_warnings():  # near-singular by design: the shift sits on an eigenvalue
                warnings.simplefilter("ignore", LinAlgWarning)
                x = solve(K - shift * M, M @ vec, assume_a="sym")
        except np.linalg.LinAlgError:
            break
        if not np.all(np.isfinite(x)):
            break
        vec = x / np.linalg.norm(x)
    return float(vec @ K @ vec / (vec @ M @ vec))
