"""An independent finite-element model of the same lumped rotor, to cross-check the TMM.

Euler-Bernoulli beam elements (cubic Hermite; Przemieniecki, *Theory of Matrix Structural Analysis*,
1968, Eq. 5.116) join the TMM's stations; each node carries the same lumped mass ``m`` [kg] on its
displacement and diametral inertia ``J`` [kg m^2] on its slope, and the bearings' ``k_t`` [N/m] and
``k_r`` [N m/rad] as grounded springs (a pedestal adds one translational DOF). DOFs per node:
``[y, theta]`` with ``theta = dy/dx``. The matrices are sparse (``scipy.sparse``; a beam couples only
neighbouring nodes, so ``K`` is banded with half-bandwidth 3): cost and memory grow with the number
of stations, not its square (the dense version took 3 min 21 s at 481 stations).

- Natural frequencies (undamped, constant ``k_t``: they check the critical speeds of Eq. 16):
  DOFs without inertia are condensed out statically (exact, they carry no inertia force); with
  ``M > 0`` the symmetric banded problem ``M^-1/2 K M^-1/2 psi = W^2 psi`` is solved by
  ``scipy.linalg.eig_banded`` for the eigenvalues up to a bound only, each polished by inverse
  iteration with a sparse LU.
- Forced response: a direct sparse solve of ``(K + i W C - W^2 M) x = F`` per speed, ``F = U W^2``.
"""

from __future__ import annotations

import numpy as np
from scipy import sparse
from scipy.linalg import eig, eig_banded
from scipy.sparse.linalg import splu, spsolve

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


def assemble(stations: StationArrays, omega_rad_s: float | None = None, damped: bool = True
             ) -> tuple[sparse.csc_matrix, np.ndarray]:
    """Sparse stiffness ``K`` (``omega_rad_s`` None: real, the constant ``k_t``) or dynamic
    stiffness without inertia ``K(W) + i W C(W)`` (at ``omega_rad_s``, speed-dependent ``k_t`` and
    ``C`` evaluated there, ``i W C`` only when ``damped``), and the diagonal of ``M``.

    2 DOF per station, then one translational DOF per pedestal (mass ``m_s``, the bearing
    ``k_t + i W C`` to its journal and ``k_s + i W c_s`` to the ground).
    """
    n = stations.n_stations
    ped = stations.pedestals
    n_ped = 0 if ped is None else ped.stations.size
    size = 2 * n + n_ped
    w = 0.0 if omega_rad_s is None else float(omega_rad_s)
    iw = 1j * w if (damped and omega_rad_s is not None) else 0.0
    ke = np.array([beam_element_stiffness(L, ei) for L, ei in zip(stations.field_length_m, stations.field_ei_n_m2)])
    base = 2 * np.arange(n - 1)[:, None] + np.arange(4)[None, :]
    rows = [np.repeat(base, 4, axis=1).ravel(), 2 * np.arange(n) + 1]
    cols = [np.tile(base, (1, 4)).ravel(), 2 * np.arange(n) + 1]
    vals = [ke.ravel().astype(complex), stations.k_r_n_m_rad.astype(complex)]
    k_t = stations.k_t_n_m.astype(complex) + iw * stations.c_n_s_m
    if stations.speed_dependence is not None and omega_rad_s is not None:
        varying_k, varying_c = stations.speed_dependence.at(np.array([w]))
        for i in varying_k:
            k_t[i] = varying_k[i][0, 0] + iw * varying_c[i][0, 0]
    M = np.zeros(size)
    M[0 : 2 * n : 2] = stations.mass_kg
    M[1 : 2 * n : 2] = stations.inertia_kg_m2
    for j in range(n_ped):  # the few pedestals
        i, p = int(ped.stations[j]), 2 * n + j
        z_b, z_s = k_t[i], ped.stiffness_n_m[j] + iw * ped.damping_n_s_m[j]
        k_t[i] = 0.0  # the bearing now ties the journal to its pedestal, not to the ground
        rows.append(np.array([2 * i, p, 2 * i, p]))
        cols.append(np.array([2 * i, p, p, 2 * i]))
        vals.append(np.array([z_b, z_b + z_s, -z_b, -z_b]))
        M[p] = ped.mass_kg[j]
    rows.append(2 * np.arange(n))
    cols.append(2 * np.arange(n))
    vals.append(k_t)
    K = sparse.csc_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(size, size))
    return (K.real.tocsc() if omega_rad_s is None else K), M


def _slope_scale(stations: StationArrays, size: int) -> np.ndarray:
    """DOF scale that expresses slopes in units of a mean element length: the same eigenvalues and
    responses, far better conditioning (``k_t`` and ``E I / L^3`` against ``E I / L``)."""
    scale = np.ones(size)
    scale[1 : 2 * stations.n_stations : 2] = 1.0 / np.mean(stations.field_length_m)
    return scale


def natural_frequencies_rad_s(stations: StationArrays, max_rad_s: float | None = None) -> np.ndarray:
    """Ascending undamped natural frequencies [rad/s] of the lumped FE model (all, or those up to
    ``max_rad_s``).

    Only DOFs with exactly zero inertia are condensed. A negative rotary inertia (``J_d - J_p`` of
    the gyroscopic option) leaves ``M`` indefinite, which the symmetric banded solver cannot take:
    then the general dense eigensolver is used and the real, non-negative eigenvalues ``W^2`` kept
    (the reference rotor's few stations; the many-station rotors of the tests have ``M > 0``).
    """
    K, M = assemble(stations)
    scale = sparse.diags(_slope_scale(stations, K.shape[0]))
    K = (scale @ K @ scale).tocsc()
    M = M * scale.diagonal() ** 2
    keep = M != 0
    if not keep.all():  # static condensation of the inertia-free DOFs
        drop = ~keep
        K_kd = K[keep][:, drop]
        K = (K[keep][:, keep] - K_kd @ sparse.csc_matrix(spsolve(K[drop][:, drop].tocsc(), K_kd.T.tocsc()))).tocsc()
        M = M[keep]
    top = np.inf if max_rad_s is None else float(max_rad_s) ** 2
    if np.all(M > 0):
        root = 1.0 / np.sqrt(M)
        a = sparse.tril(sparse.diags(root) @ K @ sparse.diags(root)).tocoo()
        band = int(np.max(a.row - a.col)) if a.nnz else 0
        ab = np.zeros((band + 1, M.size))
        np.add.at(ab, (a.row - a.col, a.col), a.data)
        # eigenvalues only (the banded reduction without its dense n x n rotation, which costs n^3:
        # 23 s at 1 604 stations); each eigenvector comes from inverse iteration in _polish
        lam = eig_banded(ab, lower=True, eigvals_only=True, **({"select": "v", "select_range": (-np.inf, top)}
                                                                 if np.isfinite(top) else {}))
        start = np.random.default_rng(0).standard_normal(M.size)  # generic: no eigenvector is orthogonal to it
        vec = np.repeat(start[:, None], lam.size, axis=1)
    else:
        lam_c, vec_c = eig(K.toarray(), np.diag(M))
        real = np.isfinite(lam_c) & (np.abs(lam_c.imag) <= 1e-9 * np.abs(lam_c)) & (lam_c.real >= 0) & (lam_c.real <= top)
        lam, vec = lam_c[real].real, np.array([_real_unit(v) for v in vec_c.T[real]]).T.reshape(M.size, -1)
    lam = np.array([_polish(K, M, l, v) for l, v in zip(lam, vec.T)])
    return np.sqrt(np.clip(np.sort(lam), 0.0, None))


def _real_unit(vec: np.ndarray) -> np.ndarray:
    """The real unit vector of a complex eigenvector of a real eigenvalue (rotate it real first)."""
    v = (vec / vec[np.argmax(np.abs(vec))]).real
    return v / np.linalg.norm(v)


def _polish(K: sparse.csc_matrix, M: np.ndarray, lam: float, vec: np.ndarray, iterations: int = 3) -> float:
    """Refine one eigenpair by shifted inverse iteration (sparse LU) and a Rayleigh quotient; ``vec``
    may be any start vector not orthogonal to the eigenvector (each iteration divides the other
    components by ``|lam_other - shift| / |lam - shift|``, ~1e6 and more here).

    The eigensolvers resolve the small eigenvalues of a stiff, badly scaled ``K`` only to about
    ``eps cond(K)`` (seen: 3e-6 relative at cond(K) ~ 3e11); a Rayleigh quotient of the refined
    eigenvector recovers them to ~1e-10, checked against 40-digit roots of ``det(K - W^2 M)``.
    """
    shift = lam * (1.0 - 1e-9) if lam > 0 else lam - 1e-9
    vec = vec / np.linalg.norm(vec)
    try:
        lu = splu((K - shift * sparse.diags(M)).tocsc())
    except RuntimeError:  # exactly singular: the shift sits on the eigenvalue, which is then exact
        lu = None
    for _ in range(iterations if lu is not None else 0):
        x = lu.solve(M * vec)
        if not np.all(np.isfinite(x)):
            break
        vec = x / np.linalg.norm(x)
    return float(vec @ (K @ vec) / (vec @ (M * vec)))


def unbalance_responses(stations: StationArrays, omega_rad_s, unbalance_kg_m, damped: bool = True) -> np.ndarray:
    """Synchronous unbalance response by a direct sparse solve of ``(K + i W C - W^2 M) x = U W^2``
    at each speed (``U`` (n_stations, k) complex [kg m], the force phasor along +y, as in the TMM).

    Returns the complex 0-peak displacement phasors ``y`` [m], (n_stations, n_w, k).
    """
    w_all = np.atleast_1d(np.asarray(omega_rad_s, dtype=float))
    u = np.asarray(unbalance_kg_m, dtype=complex).reshape(stations.n_stations, -1)
    n = stations.n_stations
    out = np.empty((n, w_all.size, u.shape[1]), dtype=complex)
    for j, w in enumerate(w_all):  # one sparse factorisation per speed: the direct reference solve
        Z, M = assemble(stations, w, damped=damped)
        scale = _slope_scale(stations, M.size)
        S = sparse.diags(scale)
        force = np.zeros((M.size, u.shape[1]), dtype=complex)
        force[0 : 2 * n : 2] = u * w * w
        x = splu((S @ (Z - w * w * sparse.diags(M)) @ S).tocsc()).solve(scale[:, None] * force)
        out[:, j] = (scale[:, None] * x)[0 : 2 * n : 2]
    return out
