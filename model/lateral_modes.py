"""Eigen analysis of the two-plane FE model (``model.fem_lateral``): damped modes at a spin speed
and the synchronous (1X) critical speeds, forward and backward.

Damped modes (Lalanne and Ferraris 1998, Sec. 4.2; Genta 2005, Sec. 4.6): with ``z = [q, q']`` the
equations of motion become the pencil ``A z = lambda B z``,

    A = [[0, I], [-K, -(C + Omega G)]],   B = [[I, 0], [0, M]],

whose eigenvalues ``lambda = -zeta w_n + i w_d`` give the damped natural frequency ``w_d = Im
lambda`` [rad/s], the damping ratio ``zeta = -Re lambda / |lambda|`` and the logarithmic decrement
``delta = 2 pi zeta / sqrt(1 - zeta^2) = -2 pi Re lambda / Im lambda`` (API 684, Sec. 2.8: a mode
is stable where ``delta > 0``). Massless DOFs make ``B`` singular: their eigenvalues are infinite and
dropped. Each conjugate pair is reported once (``Im lambda > 0``).

Synchronous critical speeds, undamped (API 684 Sec. 2.6): the spin speeds at which a natural
frequency equals the spin, ``w = Omega``. With ``q = Q exp(i Omega t)`` and ``C = 0``:
``(K - Omega^2 (M - i G)) Q = 0``, a linear eigenproblem in ``Omega^2`` (``M - i G`` is Hermitian).
Its real positive eigenvalues are the criticals, forward and backward in one solve.

Whirl (Genta 2005, Sec. 4.5): the orbit ``x = Re(X exp(i w t))``, ``y = Re(Y exp(i w t))`` turns
from x towards y, the direction of rotation, where ``Im(X conj(Y)) > 0`` (``x y' - y x'`` averaged
over a period is ``w Im(X conj(Y))``). The mode's whirl ratio ``2 sum Im(X conj Y) / sum (|X|^2 +
|Y|^2)`` over its stations is +1 for circular forward whirl, -1 for circular backward, 0 for a
straight-line orbit.

Solvers: dense QZ (``scipy.linalg.eig``) up to ``DENSE_MAX_SIZE``, beyond it ARPACK in shift-invert
mode on a sparse LU of ``A - sigma B`` (``scipy.sparse.linalg.eigs``). Rotations are scaled by a
mean field length (``LateralMatrices.rotation_scale_m``) and time by ``1 / OMEGA_UNIT`` so that the
matrix entries are of one order; eigenvalues do not change.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as la
import scipy.sparse as sp
from scipy.sparse.linalg import LinearOperator, eigs, splu

from .fem_lateral import LateralMatrices, assemble_lateral
from .rotor import Rotor
from .units import rad_s_to_rpm, rpm_to_rad_s

#: Largest pencil solved densely. QZ costs ~size^3 and takes all eigenpairs (1.1 s at 304 here, the
#: reference rotor's state) where shift-invert ARPACK takes the few wanted ones (0.13 s, same
#: eigenvalues to 1e-10); below this size ARPACK's Krylov space would be most of the problem.
DENSE_MAX_SIZE = 120
#: |whirl ratio| below which an orbit is called a straight line ("linear").
LINEAR_WHIRL_RATIO = 1.0e-6
#: An eigenvalue ``Omega^2`` of the synchronous problem counts as real when its imaginary part is
#: below this fraction of its modulus (round-off of the QZ on the reference rotor is ~1e-13).
REAL_EIGENVALUE_TOL = 1.0e-8
#: Eigenvalues requested beyond those wanted in the sparse path (overdamped and infinite ones
#: crowd in near the shift), and the most doublings of the request.
SPARSE_EXTRA, SPARSE_DOUBLINGS = 8, 6
#: Time unit of the state-space scaling [rad/s]: the order of the lateral modes of interest.
OMEGA_UNIT = 1.0e3


@dataclass(frozen=True)
class DampedModes:
    """Damped modes at each spin speed, lowest ``w_d`` first; arrays (n_speeds, n_modes), NaN
    where fewer modes exist. frequency_hz = w_d / 2 pi [Hz]; damping_ratio zeta [-]; log_decrement
    delta [-]; whirl_ratio in [-1, 1] (module docstring); whirl "forward" | "backward" | "linear"."""

    speed_rpm: np.ndarray
    frequency_hz: np.ndarray
    damping_ratio: np.ndarray
    log_decrement: np.ndarray
    whirl_ratio: np.ndarray
    whirl: np.ndarray


@dataclass(frozen=True)
class SynchronousCritical:
    """One undamped synchronous critical speed [rpm] with its whirl and mode shape ``shape``
    (n_dofs,) complex, DOFs as in ``model.fem_lateral``, largest translation 1."""

    speed_rpm: float
    whirl: str
    whirl_ratio: float
    shape: np.ndarray


def _dof_scale(lm: LateralMatrices) -> np.ndarray:
    scale = np.ones(lm.n_dofs)
    scale[lm.rotation_dofs()] = 1.0 / lm.rotation_scale_m
    return scale


def whirl_ratio(x: np.ndarray, y: np.ndarray) -> float | np.ndarray:
    """``2 sum Im(X conj Y) / sum(|X|^2 + |Y|^2)`` of translation phasors (module docstring), the sums
    over the first axis (stations): a float for (n,) phasors, an array per column for (n, ...)."""
    power = np.sum(np.abs(x) ** 2 + np.abs(y) ** 2, axis=0)
    cross = 2.0 * np.sum(np.imag(x * np.conj(y)), axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(power > 0, cross / power, 0.0)
    return float(ratio) if ratio.ndim == 0 else ratio


def whirl_name(ratio: float) -> str:
    if abs(ratio) < LINEAR_WHIRL_RATIO:
        return "linear"
    return "forward" if ratio > 0 else "backward"


def split_repeated_modes(lam: np.ndarray, vec: np.ndarray, x_dofs: np.ndarray, y_dofs: np.ndarray) -> np.ndarray:
    """Eigenvectors with each repeated eigenvalue's basis turned into its extreme-whirl orbits.

    An isotropic rotor without gyroscopic moments has every mode twice; its eigensolver returns an
    arbitrary basis of each pair (often two straight lines). The whirl ratio is a ratio of
    Hermitian forms, ``v^H W v / v^H P v`` (``W`` pairs x with y, ``P`` the translations' power),
    so its extremes over a pair's span are the eigenvectors of the 2x2 pencil ``(V^H W V, V^H P
    V)``: the circular forward and backward orbits (ratios +1 and -1) of an isotropic rotor.
    Eigenvalues within ``REPEATED_EIGENVALUE_TOL`` relative count as repeated.
    """
    vec = vec.copy()
    # conjugate pairs share |lambda|, so no sort key keeps a repeated eigenvalue's copies adjacent:
    # group by distance (the few hundred eigenvalues at most make the n^2 table cheap)
    close = np.abs(lam[:, None] - lam[None, :]) <= REPEATED_EIGENVALUE_TOL * np.abs(lam)[:, None]
    done = np.zeros(lam.size, dtype=bool)
    for i in range(lam.size):
        if done[i]:
            continue
        cols = np.flatnonzero(close[i] & ~done)
        done[cols] = True
        if cols.size > 1:
            vx, vy = vec[x_dofs][:, cols], vec[y_dofs][:, cols]
            cross = vx.conj().T @ vy  # V^H W V = -i (X^H Y - Y^H X) with W[x, y] = i
            w_form = 1j * (cross - cross.conj().T)
            p_form = vx.conj().T @ vx + vy.conj().T @ vy
            _, a = la.eigh(0.5 * (w_form + w_form.conj().T), 0.5 * (p_form + p_form.conj().T))
            vec[:, cols] = vec[:, cols] @ a
    return vec


#: Eigenvalues this close (relative) are one repeated eigenvalue in :func:`split_repeated_modes`:
#: an exact pair differs by round-off (~1e-12 here); a gyroscopic split at 1 rpm is ~1e-5.
REPEATED_EIGENVALUE_TOL = 1.0e-9


def _eigenpairs(A: sp.spmatrix, B: sp.spmatrix, want: int, accept, sigma: complex = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Eigenpairs of ``A v = lambda B v``: every finite one (dense), or at least ``want`` accepted
    by ``accept(lambda) -> bool array`` nearest ``sigma`` (sparse shift-invert: the largest ``nu``
    of ``(A - sigma B)^-1 B v = nu v``, ``lambda = sigma + 1 / nu``; at ``sigma = 0`` the supports
    make ``K``, hence ``A``, regular)."""
    n = A.shape[0]
    if n <= DENSE_MAX_SIZE:
        lam, vec = la.eig(A.toarray(), B.toarray())
        finite = np.isfinite(lam)
        return lam[finite], vec[:, finite]
    Bc = sp.csr_matrix(B, dtype=complex)
    lu = splu(sp.csc_matrix(A - sigma * Bc, dtype=complex))
    op = LinearOperator((n, n), matvec=lambda z: lu.solve(Bc @ z), dtype=complex)
    count = want + SPARSE_EXTRA
    for _ in range(SPARSE_DOUBLINGS):
        nu, vec = eigs(op, k=min(count, n - 2), which="LM")
        lam = sigma + 1.0 / nu
        if accept(lam).sum() >= want or count >= n - 2:
            break
        count *= 2
    return lam, vec


def damped_modes(rotor: Rotor, speed_rpm, n_modes: int = 8, gyroscopic: bool | None = None,
                 matrices: LateralMatrices | None = None, near_hz: float | None = None) -> DampedModes:
    """Damped complex modes at each spin speed ``speed_rpm`` [rpm] (module docstring): the lowest
    ``n_modes``, or with ``near_hz`` [Hz] the ``n_modes`` whose eigenvalues lie nearest ``i 2 pi
    near_hz`` (the sparse solver's shift), in ascending frequency either way."""
    lm = matrices if matrices is not None else assemble_lateral(rotor, gyroscopic)
    speeds = np.atleast_1d(np.asarray(speed_rpm, dtype=float))
    s = sp.diags(_dof_scale(lm))
    w0 = OMEGA_UNIT
    K, C, G, M = (s @ m @ s for m in (lm.stiffness, lm.damping, lm.gyroscopic, lm.mass))
    n = lm.n_dofs
    eye, zero = sp.identity(n, format="csr"), sp.csr_matrix((n, n))
    B = sp.bmat([[eye, None], [None, M]], format="csr")
    x_dofs, y_dofs = lm.translation_dofs()
    shape = (speeds.size, n_modes)
    out = {k: np.full(shape, np.nan) for k in ("frequency_hz", "damping_ratio", "log_decrement", "whirl_ratio")}
    whirl = np.full(shape, "", dtype=object)
    sigma = 0.0 if near_hz is None else 2j * np.pi * near_hz / w0
    for i, omega in enumerate(rpm_to_rad_s(speeds)):
        # time in units of 1/w0: lambda' = lambda / w0, velocities q'/w0
        A = sp.bmat([[zero, eye], [-K / w0**2, -(C + omega * G) / w0]], format="csr")
        lam, vec = _eigenpairs(A, B, n_modes, lambda l: l.imag > 0, sigma)
        vec = split_repeated_modes(lam, vec, x_dofs, y_dofs)
        keep = np.flatnonzero(lam.imag > 0)
        keep = keep[np.argsort(np.abs(lam[keep] - sigma))][:n_modes]
        keep = keep[np.argsort(lam.imag[keep])]
        lam_phys = lam[keep] * w0
        m = keep.size
        out["frequency_hz"][i, :m] = lam_phys.imag / (2 * np.pi)
        out["damping_ratio"][i, :m] = -lam_phys.real / np.abs(lam_phys)
        out["log_decrement"][i, :m] = -2 * np.pi * lam_phys.real / lam_phys.imag
        for j, k in enumerate(keep):
            ratio = whirl_ratio(vec[x_dofs, k], vec[y_dofs, k])
            out["whirl_ratio"][i, j] = ratio
            whirl[i, j] = whirl_name(ratio)
    return DampedModes(speed_rpm=speeds, whirl=whirl, **out)


def synchronous_critical_speeds(rotor: Rotor, speed_range_rpm=None, gyroscopic: bool | None = None,
                                matrices: LateralMatrices | None = None) -> list[SynchronousCritical]:
    """Undamped synchronous critical speeds within ``speed_range_rpm`` (default: the rotor's),
    ascending, forward and backward (module docstring). Only real eigenvalues count: cross-coupled
    stiffness can leave none real, and then the rotor has no undamped synchronous critical there."""
    lm = matrices if matrices is not None else assemble_lateral(rotor, gyroscopic)
    lo, hi = rpm_to_rad_s(np.asarray(speed_range_rpm if speed_range_rpm is not None else rotor.speed_range_rpm, dtype=float))
    scale = _dof_scale(lm)
    s = sp.diags(scale)
    K = s @ lm.stiffness @ s / OMEGA_UNIT**2
    B = s @ (lm.mass - 1j * lm.gyroscopic) @ s

    def real_in_range(lam):
        return (np.abs(lam.imag) <= REAL_EIGENVALUE_TOL * np.abs(lam)) & (lam.real > 0) & (lam.real * OMEGA_UNIT**2 <= hi * hi)

    want = 1
    for _ in range(SPARSE_DOUBLINGS):  # sparse: widen until a found eigenvalue lies above the range
        lam, vec = _eigenpairs(K, B, want, real_in_range)
        if K.shape[0] <= DENSE_MAX_SIZE or np.max(np.abs(lam)) * OMEGA_UNIT**2 > hi * hi:
            break
        want *= 4
    keep = np.flatnonzero(real_in_range(lam) & (lam.real * OMEGA_UNIT**2 >= lo * lo))
    keep = keep[np.argsort(lam.real[keep])]
    x_dofs, y_dofs = lm.translation_dofs()
    vec = split_repeated_modes(lam, vec, x_dofs, y_dofs)
    out = []
    for k in keep:
        shape = vec[:, k] * scale
        trans = np.concatenate([shape[x_dofs], shape[y_dofs]])
        shape = shape / trans[np.argmax(np.abs(trans))]
        ratio = whirl_ratio(shape[x_dofs], shape[y_dofs])
        out.append(SynchronousCritical(float(rad_s_to_rpm(np.sqrt(lam[k].real) * OMEGA_UNIT)), whirl_name(ratio), ratio, shape))
    return out
