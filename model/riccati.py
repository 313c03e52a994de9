"""Riccati transfer matrices (G. C. Horner and W. D. Pilkey, "The Riccati transfer matrix method",
J. Mech. Design 100 (1978) 297-302; E. C. Pestel and F. A. Leckie, *Matrix Methods in
Elastomechanics*, 1963, for the transfer matrices themselves), vectorized over speeds and generic in the size ``p`` of the state halves.

The state at a point of the rotor is split into a displacement half ``d`` and a force half ``f`` of
``p`` rows each (``p = 2`` for one lateral plane: ``d = [Y, theta]`` [m, rad], ``f = [M, Q]``
[N m, N], with the sign convention of ``model/tmm.py``). Instead of carrying the state itself from
one end to the other (the plain transfer-matrix product, whose columns grow like the product of the
support stiffnesses and cancel in the end conditions), the Riccati method carries the relation

    f = S d + e

(``S`` a ``p x p`` dynamic stiffness seen from the left [N/m ...], ``e`` a ``p x k`` force offset for
``k`` forcing cases), which stays of the size of the stiffnesses present:

- left free end (``f = 0`` whatever ``d``): ``S = 0``, ``e = 0``;
- a station with dynamic stiffness ``K`` (``f_R = f_L + K d + F``): ``S <- S + K``, ``e <- e + F``;
- a field with blocks ``d_R = T11 d + T12 f``, ``f_R = T22 f`` (``T21 = 0``: the massless field
  carries forces through unchanged by displacements): with ``A = T11 + T12 S``,
  ``d = A^-1 (d_R - T12 e)`` and therefore ``S <- T22 S A^-1``, ``e <- T22 e - (T22 S A^-1) (T12 e)``
  (the new ``S`` times the field's ``T12 e``, which back-substitution needs again);
- right free end ``f = 0``: free vibration needs ``det S_n = 0``; the forced state is
  ``d_n = -S_n^-1 e_n``, and back-substitution ``d_i = A_i^-1 (d_{i+1} - T12_i e_i)`` gives the
  displacement at every station, right to left (Horner and Pilkey's forward sweep and
  back-substitution, here derived directly from the block relations above).

A forcing column is zero left of its first loaded station, and so is its ``e`` there: the sweep
carries only the columns loaded so far (the first ``j`` columns, ``j`` one past the last column
loaded at or left of the station), so a column loaded near the right end costs little (callers
order their columns by first loaded station where it matters).

Arrays keep the speed axis last: ``S`` is ``(p, p, n_w)``, ``e`` is ``(p, k, n_w)``, so that each
matrix entry is one contiguous numpy column over speeds (measured at 6 000 speeds, ``p = 2``: a
batched ``(n_w, p, p)`` ``matmul`` costs ~14 times, ``np.linalg.inv`` ~6 times the column form).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np


def _det(a: np.ndarray, rows: tuple, cols: tuple, memo: dict | None = None) -> np.ndarray:
    """Determinant of the submatrix ``a[rows][:, cols]`` by Laplace expansion along its first row,
    reading entries as views (no copies of the speed columns). ``memo`` keeps the minors already
    formed: the cofactors of one matrix share them (a 4 x 4's sixteen 3 x 3 cofactors need 36 of its
    2 x 2 minors, not 48 recomputed)."""
    if len(rows) == 1:
        return a[rows[0], cols[0]]
    key = (rows, cols)
    if memo is not None and key in memo:
        return memo[key]
    value = sum((-1) ** j * a[rows[0], c] * _det(a, rows[1:], cols[:j] + cols[j + 1:], memo) for j, c in enumerate(cols))
    if memo is not None:
        memo[key] = value
    return value


def _row_pair_minors(a: np.ndarray) -> tuple[list, list]:
    """The six 2 x 2 minors of rows (0, 1) and the six of rows (2, 3) of ``(4, 4, ...)`` matrices,
    ``s[k]`` on columns ``_PAIRS[k]``, ``c[k]`` on the complementary columns ``_PAIRS[5 - k]``."""
    top = [a[0, i] * a[1, j] - a[1, i] * a[0, j] for i, j in _PAIRS]
    bottom = [a[2, i] * a[3, j] - a[3, i] * a[2, j] for i, j in _PAIRS[::-1]]
    return top, bottom


#: Column pairs of the 2 x 2 minors, ordered so that ``_PAIRS[5 - k]`` is ``_PAIRS[k]``'s complement.
_PAIRS = ((0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3))
#: Sign of the term ``s[k] c[k]`` in the Laplace expansion along rows 0 and 1 (the parity of the
#: permutation ``(pair, complement)`` of ``(0, 1, 2, 3)``).
_PAIR_SIGNS = (1.0, -1.0, 1.0, 1.0, -1.0, 1.0)


def _det4(top: list, bottom: list) -> np.ndarray:
    """``det`` of a 4 x 4 from its row-pair minors: Laplace's expansion along rows 0 and 1 by
    complementary minors (the generalized Laplace expansion, e.g. Horn & Johnson, *Matrix Analysis*),
    ``sum_k sign_k s_k c_k``, ``sign_k = (-1)^(0 + 1 + i_k + j_k)`` for the columns ``(i_k, j_k) =
    _PAIRS[k]`` (``_PAIR_SIGNS``): six products instead of the 24 of the permutation expansion."""
    det = top[0] * bottom[0]
    for k in range(1, 6):
        term = top[k] * bottom[k]
        det = det + term if _PAIR_SIGNS[k] > 0 else det - term
    return det


def determinant(a: np.ndarray) -> np.ndarray:
    """Determinant of ``(p, p, ...)`` matrices batched over the trailing axes, by Laplace expansion
    (``p!`` products: meant for ``p <= 4``; for ``p = 4`` along the first two rows, :func:`_det4`)."""
    if a.shape[0] == 4:
        return _det4(*_row_pair_minors(a))
    idx = tuple(range(a.shape[0]))
    return _det(a, idx, idx)


def _inverse4(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(a^-1, det a)`` of ``(4, 4, ...)`` matrices by the adjugate, every cofactor a three-term
    expansion in the row-pair minors of :func:`_row_pair_minors` (the 3 x 3 cofactors of rows 0-1
    by the minors of rows 2-3 and conversely: some 150 column operations, not the ~400 of the
    recursive expansion); the same formula as Cramer's rule, so the same rounding class."""
    s, c = _row_pair_minors(a)  # s[k]: rows 0-1 on _PAIRS[k]; c[k]: rows 2-3 on _PAIRS[5 - k]
    s0, s1, s2, s3, s4, s5 = s
    c5, c4, c3, c2, c1, c0 = c  # c_m: rows 2-3 on _PAIRS[m]
    det = _det4(s, c)
    adj = [
        [a[1, 1] * c5 - a[1, 2] * c4 + a[1, 3] * c3, -a[0, 1] * c5 + a[0, 2] * c4 - a[0, 3] * c3,
         a[3, 1] * s5 - a[3, 2] * s4 + a[3, 3] * s3, -a[2, 1] * s5 + a[2, 2] * s4 - a[2, 3] * s3],
        [-a[1, 0] * c5 + a[1, 2] * c2 - a[1, 3] * c1, a[0, 0] * c5 - a[0, 2] * c2 + a[0, 3] * c1,
         -a[3, 0] * s5 + a[3, 2] * s2 - a[3, 3] * s1, a[2, 0] * s5 - a[2, 2] * s2 + a[2, 3] * s1],
        [a[1, 0] * c4 - a[1, 1] * c2 + a[1, 3] * c0, -a[0, 0] * c4 + a[0, 1] * c2 - a[0, 3] * c0,
         a[3, 0] * s4 - a[3, 1] * s2 + a[3, 3] * s0, -a[2, 0] * s4 + a[2, 1] * s2 - a[2, 3] * s0],
        [-a[1, 0] * c3 + a[1, 1] * c1 - a[1, 2] * c0, a[0, 0] * c3 - a[0, 1] * c1 + a[0, 2] * c0,
         -a[3, 0] * s3 + a[3, 1] * s1 - a[3, 2] * s0, a[2, 0] * s3 - a[2, 1] * s1 + a[2, 2] * s0],
    ]
    inv = np.empty(a.shape, dtype=np.result_type(a, 1.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = np.reciprocal(det)  # one ufunc: 84 against 114 us for 1.0 / det at 8 001 complex columns
        for i in range(4):
            for j in range(4):
                np.multiply(adj[i][j], scale, out=inv[i, j])
    return inv, det


def batched_inverse(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(a^-1, det a)`` of ``(p, p, ...)`` matrices batched over the trailing axes, by the adjugate
    (Cramer's rule; the cofactors share their minors): for ``p = 2`` four products and one division
    per matrix. ``det a = 0`` gives infinite entries; the callers treat those speeds (a pole of the
    Riccati matrix) themselves."""
    p = a.shape[0]
    if p == 2:  # the same products as the expansion below, without its bookkeeping (most calls are p = 2)
        det = a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]
        inv = np.empty(a.shape, dtype=np.result_type(a, 1.0))
        with np.errstate(divide="ignore", invalid="ignore"):
            scale = np.reciprocal(det)  # one ufunc: 84 against 114 us for 1.0 / det at 8 001 complex columns
            np.multiply(a[1, 1], scale, out=inv[0, 0])
            np.multiply(a[0, 0], scale, out=inv[1, 1])
            np.multiply(a[0, 1], -scale, out=inv[0, 1])
            np.multiply(a[1, 0], -scale, out=inv[1, 0])
        return inv, det
    if p == 4:
        return _inverse4(a)
    idx = tuple(range(p))
    memo: dict = {}
    cof = [[(-1) ** (i + j) * _det(a, idx[:i] + idx[i + 1:], idx[:j] + idx[j + 1:], memo) for j in idx] for i in idx]
    det = sum(a[0, j] * cof[0][j] for j in idx)
    inv = np.empty(a.shape, dtype=np.result_type(a, 1.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = np.reciprocal(det)  # one ufunc: 84 against 114 us for 1.0 / det at 8 001 complex columns
        for i in idx:
            for j in idx:
                np.multiply(cof[j][i], scale, out=inv[i, j])
    return inv, det


#: Most columns ``r n_w`` for which a constant left factor is one matrix product (:func:`mat_mul`).
_PRODUCT_COLUMNS = 4096
#: Most result entries ``p r n_w`` for which a product of two speed-dependent factors is one
#: ``np.einsum`` call (:func:`mat_mul`): below it the column form's ``3 p q r`` numpy calls cost more
#: than einsum's slower inner loop (measured, (2, 2, 100) real: 8 against 104 us; (4, 4, 100)
#: complex: 73 against 1 243 us; above: (4, 4, 1 600) complex 3.3 against 2.3 ms, (2, 2, 8 001)
#: complex 1.6 against 1.0 ms).
_EINSUM_ENTRIES = 8192


def mat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a @ b`` per speed for ``(p, q, n_w)`` and ``(q, r, n_w)`` (either may be a constant ``(p, q)``;
    any trailing axes, the same in both, stand for ``n_w``, e.g. ``(p, q, n_elements, n_w)`` strided views):
    each entry of the result is accumulated in place over ``q`` products of speed columns (whole
    ``(p, r, n_w)`` broadcast temporaries cost 3-7 times more at thousands of speeds). A constant
    ``a`` (the fields' blocks) is one matrix product with ``b`` read as ``(q, r n_w)``: the same sums,
    one numpy call instead of ``3 p r`` (a sweep on few speeds costs numpy's per-call overhead: 49 -> 7
    us at 8 columns); a real ``a`` at any number of columns (a complex ``b`` through its real view), a
    complex one up to ``_PRODUCT_COLUMNS`` (above it the column form was the cheaper: 7 894 speeds and 3
    cases, 1.6 against 5.3 ms, BLAS threads and copies); two speed-dependent factors with few result
    entries (``_EINSUM_ENTRIES``) are one ``np.einsum`` call. In the
    column form the zero entries of a constant operand are skipped: the fields' blocks are sparse
    (``T22 = [[1, L], [0, 1]]`` per plane; the two-plane fields block-diagonal, half their entries zero)."""
    p, q = a.shape[:2]
    r = b.shape[1]
    if a.ndim == 2 and b.ndim > 2 and a.dtype.kind == "f" and b.flags.c_contiguous:
        # a real constant (the fields' blocks) acts alike on real and imaginary parts: one real matrix
        # product on b's real view, at any number of columns (measured, 8 001 speeds, (2, 2) @ (2, 3,
        # 8 001): complex 103 against 239 us column form, real 39 against 135; (4, 4) @ (4, 4, 8 001)
        # complex 0.45 against 2.0 ms; one BLAS thread or the default alike)
        complex_b = b.dtype.kind == "c"
        flat = (b.view(b.real.dtype) if complex_b else b).reshape(q, -1)
        out = a @ flat
        if complex_b:
            out = out.view(np.result_type(out.dtype, 1j))
        return out.reshape((p,) + b.shape[1:])
    if a.ndim == 2 and b.ndim == 3 and r * b.shape[2] <= _PRODUCT_COLUMNS:
        return (a @ b.reshape(q, -1)).reshape(p, r, b.shape[2])
    if a.ndim > 2 and b.ndim > 2 and p * r * math.prod(b.shape[2:]) <= _EINSUM_ENTRIES:
        return np.einsum("ij...,jk...->ik...", a, b)
    out = np.empty((p, r) + (b.shape[2:] if b.ndim > 2 else a.shape[2:]), dtype=np.result_type(a, b))
    for i in range(p):
        for j in range(r):
            terms = [k for k in range(q) if not ((a.ndim == 2 and a[i, k] == 0) or (b.ndim == 2 and b[k, j] == 0))]
            acc = out[i, j]
            if not terms:
                acc[...] = 0
                continue
            np.multiply(a[i, terms[0]], b[terms[0], j], out=acc)
            for k in terms[1:]:
                acc += a[i, k] * b[k, j]
    return out


@dataclass(frozen=True)
class FieldBlocks:
    """The blocks of the fields' transfer matrices ``[[T11, T12], [0, T22]]``: each ``(n_fields, p, p)``,
    constant over speed (massless fields)."""

    t11: np.ndarray
    t12: np.ndarray
    t22: np.ndarray


@dataclass(frozen=True)
class Sweep:
    """Result of a left-to-right Riccati sweep over ``n`` stations and ``n - 1`` fields.

    s_end : (p, p, n_w) ``S`` after the last station.
    e_end : (p, k, n_w) ``e`` after the last station (``None`` without forcing).
    det_sign : (n_w,) ``prod_i sign(det A_i)`` over the fields (real sweeps only, else ``None``).
    log_abs_det : (n_w,) ``sum_i log|det A_i|`` (``prod_i |det A_i|`` without its overflow), or ``None``.
    a_inv, offset : per field ``A_i^-1`` (p, p, n_w) and ``T12_i e_i`` (p, j_i, n_w) when recorded (``j_i``
        the columns loaded up to station ``i``; ``None`` where none is: :func:`back_substitute`).
    arg_det : (n_w,) ``sum_i arg(det A_i)`` [rad] (complex sweeps with ``phase``, else ``None``).
    """

    s_end: np.ndarray
    e_end: np.ndarray | None
    det_sign: np.ndarray | None
    log_abs_det: np.ndarray | None
    a_inv: list | None
    offset: list | None
    arg_det: np.ndarray | None = None


def sweep(n_stations: int, fields: FieldBlocks, station_stiffness: Callable[[int], dict],
          station_force: Callable[[int], np.ndarray | None] | None = None, n_speeds: int = 1,
          n_cases: int = 0, dtype=float, record: bool = False, magnitude: bool = False, phase: bool = False) -> Sweep:
    """Carry ``f = S d + e`` from the free left end across every station and field.

    station_stiffness(i) : the nonzero entries of station ``i``'s dynamic stiffness,
        ``{(row, col): (n_w,) array}`` (a station couples few of the ``p x p`` entries).
    station_force(i) : (p, k, n_w) external force at station ``i``, or ``None`` where there is none.
    n_cases : number ``k`` of forcing columns (0: free vibration, no ``e``).
    record : keep ``A_i^-1`` and ``T12_i e_i`` for :func:`back_substitute`.
    magnitude : also sum ``log|det A_i|`` (real sweeps; for checking ``D`` against Eq. 16).
    phase : also sum ``arg(det A_i)`` (complex sweeps: the phase of ``Delta = det S_n prod det A_i``
        for an argument-principle count, ``model.lateral_tmm.zeros_in_region``).

    The sweep is block Gaussian elimination of the rotor's dynamic stiffness matrix, left to right:
    its pivot at field ``i`` is ``-E T12_i^-1 A_i`` (``E = [[0, 1], [-1, 0]]`` for ``p = 2``); the same
    elimination in a balanced-tree order is :mod:`model.condensation` (the frequency function and
    Sylvester's count on few speeds, where this loop's per-station numpy calls cost the most).
    """
    p = fields.t11.shape[1]
    s = np.zeros((p, p, n_speeds), dtype=dtype)
    e = None  # the columns loaded so far, (p, j, n_w) (module docstring); None before the first load
    real = np.dtype(dtype).kind == "f"
    sign = np.ones(n_speeds) if real else None
    log_abs = np.zeros(n_speeds) if (real and magnitude) else None
    arg = np.zeros(n_speeds) if (phase and not real) else None
    a_invs, offsets = ([], []) if record else (None, None)
    for i in range(n_stations):  # a loop over stations only; every operation is vectorized over speeds
        for (r, c), k in station_stiffness(i).items():
            s[r, c] += k  # s is this loop's own array (zeros, or the last mat_mul's result)
        if n_cases and station_force is not None:
            force = station_force(i)
            loaded = np.flatnonzero(np.any(force != 0, axis=(0, 2))) if force is not None else ()
            if len(loaded):
                j = max(loaded[-1] + 1, 0 if e is None else e.shape[1])
                if e is None or j > e.shape[1] or not np.can_cast(force.dtype, e.dtype):
                    grown = np.zeros((p, j, n_speeds), dtype=np.result_type(dtype, force))
                    if e is not None:
                        grown[:, :e.shape[1]] = e
                    e = grown
                e += force[:, :j]  # e is this loop's own array; force's columns past j are zero
        if i == n_stations - 1:
            break
        t11, t12, t22 = fields.t11[i], fields.t12[i], fields.t22[i]
        a = mat_mul(t12, s)
        a += t11[:, :, None]
        a_inv, det_a = batched_inverse(a)
        if sign is not None:
            sign *= np.sign(det_a)
        if log_abs is not None:
            with np.errstate(divide="ignore"):
                log_abs += np.log(np.abs(det_a))
        if arg is not None:
            arg += np.angle(det_a)
        s = mat_mul(mat_mul(t22, s), a_inv)
        offset = None
        if e is not None:
            offset = mat_mul(t12, e)
            e = mat_mul(t22, e)
            e -= mat_mul(s, offset)
        if record:
            a_invs.append(a_inv)
            offsets.append(offset)
    if n_cases:  # every column, the unloaded ones zero
        e_end = np.zeros((p, n_cases, n_speeds), dtype=dtype if e is None else e.dtype)
        if e is not None:
            e_end[:, :e.shape[1]] = e
        e = e_end
    return Sweep(s_end=s, e_end=e, det_sign=sign, log_abs_det=log_abs, a_inv=a_invs, offset=offsets, arg_det=arg)


def negative_eigenvalues(sym: np.ndarray) -> np.ndarray:
    """Number of negative eigenvalues of real symmetric ``(2, 2, n_w)`` matrices, (n_w,) int: one where
    the determinant is negative, two where it is positive and the trace negative (the eigenvalues'
    product and sum). ``p = 2`` only: the count serves the single-plane model."""
    if sym.shape[:2] != (2, 2):
        raise ValueError(f"negative_eigenvalues counts 2x2 matrices, not {sym.shape[:2]}")
    det = sym[0, 0] * sym[1, 1] - sym[0, 1] * sym[1, 0]
    return (det < 0).astype(np.int64) + 2 * ((det > 0) & (sym[0, 0] + sym[1, 1] < 0))


def free_end_determinant(result: Sweep) -> np.ndarray:
    """``D(W) = det(S_n) prod_i sign(det A_i)``, (n_w,): the frequency function of the free-free rotor.

    Claim: ``D`` has the sign of the plain transfer-matrix determinant ``Delta = det(T_fd)`` (the
    force-from-displacement block of the overall matrix; for ``p = 2`` Eq. 16's ``T31 T42 - T32 T41``),
    is zero where ``Delta`` is, and changes sign only where ``Delta`` does, never at a pole of ``S_n``.

    Proof. Start with ``f_0 = 0`` and any ``d_0``. Stations do not change ``d``; field ``i`` maps
    ``d_{i+1} = A_i d_i + T12_i e_i`` with ``e = 0`` here, so ``d_n = A_{n-1} ... A_1 d_0`` and
    ``f_n = S_n d_n = S_n A_{n-1} ... A_1 d_0``. The same ``f_n`` is ``T_fd d_0`` by the plain product,
    for every ``d_0``, hence ``T_fd = S_n A_{n-1} ... A_1`` and

        Delta = det(S_n) prod_i det(A_i),   so   D = Delta / prod_i |det(A_i)|.

    ``Delta`` is continuous in ``W`` (a polynomial in ``W^2`` for constant coefficients) and
    ``prod_i |det A_i| > 0`` except at isolated speeds; there ``det S_n`` has its poles, and ``D``
    tends to infinity with the sign ``Delta`` has on both sides, so it does not change sign. Where
    ``Delta`` changes sign so does ``D``. Its magnitude is ``|det S_n|``: a product of ``p``
    stiffnesses of the rotor's own size, never the product over all stations that overflows ``Delta``.
    ``Delta = D prod_i |det A_i|`` recovers Eq. 16 itself (``test_riccati.py`` checks it against
    ``model.tmm.overall_matrix``).
    """
    return determinant(result.s_end) * result.det_sign


def back_substitute(result: Sweep, d_end: np.ndarray) -> np.ndarray:
    """Displacement half at every station, (n_stations, p, k, n_w), from the right end's ``d_end``
    (p, k, n_w): ``d_i = A_i^-1 (d_{i+1} - T12_i e_i)``, right to left (needs ``record``; the columns
    not yet loaded at field ``i`` have no ``e`` there)."""
    offsets = [o for o in result.offset if o is not None]
    d = np.array(d_end, dtype=np.result_type(d_end, *offsets[:1]))  # its own copy: changed in place below
    out = np.empty((len(result.a_inv) + 1,) + d.shape, dtype=np.result_type(d, *result.a_inv[:1]))
    out[-1] = d
    for i in range(len(result.a_inv) - 1, -1, -1):
        offset = result.offset[i]
        if offset is not None:
            d[:, :offset.shape[1]] -= offset  # d: the copy above, or the last mat_mul's result
        d = mat_mul(result.a_inv[i], d)
        out[i] = d
    return out


def forced_end_displacement(result: Sweep) -> np.ndarray:
    """(p, k, n_w) displacement half at the free right end (``f_n = 0``): ``d_n = -S_n^-1 e_n``."""
    s_inv, _ = batched_inverse(result.s_end)
    return -mat_mul(s_inv, result.e_end)


def null_vector(s: np.ndarray) -> np.ndarray:
    """(p,) unit vector ``d`` with ``S d`` smallest for one ``(p, p)`` matrix at a root of ``det S``:
    the right singular vector of its smallest singular value."""
    _, _, vh = np.linalg.svd(np.asarray(s))
    return vh[-1].conj()


def field_blocks(lengths_m: Sequence[float], ei_n_m2: Sequence[float]) -> FieldBlocks:
    """Blocks of the massless Euler-Bernoulli field on ``d = [Y, theta]``, ``f = [M, Q]`` (``p = 2``,
    sign convention of ``model/tmm.py``: ``M = EI Y''``, ``Q = dM/dx``):
    ``T11 = T22 = [[1, L], [0, 1]]``, ``T12 = [[L^2/2EI, L^3/6EI], [L/EI, L^2/2EI]]`` (L [m], EI [N m^2])."""
    L = np.asarray(lengths_m, dtype=float)
    ei = np.asarray(ei_n_m2, dtype=float)
    one, zero = np.ones_like(L), np.zeros_like(L)
    t11 = np.moveaxis(np.array([[one, L], [zero, one]]), -1, 0)
    t12 = np.moveaxis(np.array([[L * L / (2 * ei), L**3 / (6 * ei)], [L / ei, L * L / (2 * ei)]]), -1, 0)
    return FieldBlocks(t11=t11, t12=t12, t22=t11)
