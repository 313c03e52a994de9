"""Frequency function and eigenvalue count of a chain of stations by pairwise condensation of its
dynamic stiffness, vectorized over stations and speeds.

The lumped-mass rotor of ``model/tmm.py`` (stations joined by massless fields) has the symmetric
block-tridiagonal dynamic stiffness matrix ``Z(W)`` on the stations' displacement halves ``d = [Y,
theta]`` [m, rad] (external forces ``[F_Y, F_theta]`` [N, N m]): each field ``i`` contributes its
``2p x 2p`` stiffness between stations ``i`` and ``i + 1``, each station its ``p x p`` block. The
Riccati sweep (``model/riccati.py``) is block Gaussian elimination of ``Z`` from the left end, one
station after the other; its pivots are ``-E T12_i^-1 A_i`` (below). Here the same
elimination runs in a balanced-tree order (nested dissection of the chain; Gaussian elimination's
Schur complements do not depend on the order in which the interior stations are eliminated): a
*superelement* is a stretch of the chain condensed onto its two end stations,

    [[K_ll, K_lr], [K_rl, K_rr]]   (p x p blocks, symmetric),

and two neighbours that share a station are joined by eliminating it (pivot ``P = K_rr' + K_ll''``):

    K_ll <- K_ll' - K_lr' P^-1 K_rl',   K_lr <- -K_lr' P^-1 K_lr'',   K_rr <- K_rr'' - K_rl'' P^-1 K_lr''.

All pairs of one level are one set of numpy calls, so a sweep's ``n`` sequential station steps (a
fixed cost of some 40 numpy calls each: most of the time of a critical-speed search on few speeds)
become ``log2 n`` levels. Finally the left end is eliminated (pivot ``K_ll``) and ``det`` of the
remaining ``p x p`` block, times the signs of the pivots' determinants, is the frequency function:

- ``det Z = prod det(pivots) det(end block)`` whatever the order, so the function has the sign of
  ``det Z``; for ``p = 2`` that is the sign of Eq. 16 (``det Z = Delta prod_i det(-E T12_i^-1)``
  with ``det(-E T12_i^-1) = 12 EI^2 / L^4 > 0``, ``riccati.free_end_determinant``'s proof), and like
  the Riccati ``D`` it never changes sign at a pole (a vanishing pivot), it only tends to infinity;
- Sylvester's law of inertia: the number of negative eigenvalues of ``Z`` is the sum over the
  pivots and the end block (``model.tmm.frequency_function`` for what it counts).

Field stiffness from the field's transfer blocks (``d_R = T11 d_L + T12 f_L``, ``f_R = T22 f_L``,
``f = [M, Q]``) and the external forces ``F = E f`` at a field's left face, ``-E f`` at its right
face (``E = [[0, 1], [-1, 0]]``: with ``M = EI Y''`` and ``Q = dM/dx`` a tip force ``P`` on the part
left of a cut gives ``Q = -P``, a tip couple ``C`` gives ``M = C``, so that part's dynamic stiffness
is ``-E S`` for the Riccati ``f = S d``, and the Riccati pivot above is that plus the next field's
left-end stiffness): ``K_ll = -E T12^-1 T11``, ``K_lr = E
T12^-1``, ``K_rl = E T22 T12^-1 T11``, ``K_rr = -E T22 T12^-1``; for the Euler-Bernoulli field this
is the textbook beam element (``EI / L^3 [[12, 6L], [6L, 4L^2]]`` ...; ``tests/test_riccati.py``).
A station's internal-force stiffness ``K`` (``f_R = f_L + K d``) is ``-E K`` externally: ``diag(k_t
- m W^2, k_r - J W^2)`` for the single-plane Eq. 11.
"""

from __future__ import annotations

import numpy as np

from . import riccati

#: Speeds per chunk times stations: bounds the superelement arrays (3 blocks of ``p^2`` floats per
#: station and speed) to some tens of megabytes on a 1 600-station rotor.
_CHUNK_ELEMENTS = 1 << 18

_E = np.array([[0.0, 1.0], [-1.0, 0.0]])


def field_stiffness(fields: riccati.FieldBlocks) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(K_ll, K_lr, K_rr)``, each (n_fields, 2, 2): the fields' external stiffness (module docstring);
    ``K_rl = K_lr^T``."""
    t12_inv = np.linalg.inv(fields.t12)
    k_ll = -_E @ t12_inv @ fields.t11
    k_lr = _E @ t12_inv
    k_rr = -_E @ fields.t22 @ t12_inv
    return k_ll, k_lr, k_rr


def _as_columns(k: np.ndarray, n_w: int) -> np.ndarray:
    """(n, p, p) constant blocks -> (p, p, n, n_w)."""
    return np.broadcast_to(np.moveaxis(k, 0, -1)[..., None], k.shape[1:] + (k.shape[0], n_w))


def _transpose(a: np.ndarray) -> np.ndarray:
    return np.swapaxes(a, 0, 1)


def _pivot(p: np.ndarray, count: bool):
    """``(P^-1, sign det P, negative eigenvalues of P or None)`` of (2, 2, ...) symmetric pivots."""
    inv, det = riccati.batched_inverse(p)
    return inv, np.sign(det), (riccati.negative_eigenvalues(p) if count else None)


def frequency_function(fields: riccati.FieldBlocks, station_stiffness: np.ndarray, count: bool = True
                       ) -> tuple[np.ndarray, np.ndarray | None]:
    """``(F, J)`` over speeds: ``F`` (n_w,) the end block's determinant times the signs of every
    pivot's (the sign and roots of ``det Z``, module docstring), ``J`` (n_w,) int the number of
    negative eigenvalues of ``Z`` (``None`` without ``count``).

    fields : the ``n - 1`` fields' blocks (``p = 2``); station_stiffness : (2, 2, n, n_w) each
    station's external dynamic stiffness block (symmetric, real) at each speed.
    """
    n, n_w = station_stiffness.shape[2], station_stiffness.shape[3]
    chunk = max(1, _CHUNK_ELEMENTS // max(n, 1))
    if n_w > chunk:
        parts = [frequency_function(fields, station_stiffness[:, :, :, a:a + chunk], count) for a in range(0, n_w, chunk)]
        return np.concatenate([f for f, _ in parts]), (np.concatenate([j for _, j in parts]) if count else None)
    sign = np.ones(n_w)
    negatives = np.zeros(n_w, dtype=np.int64) if count else None
    if n == 1:
        end = station_stiffness[:, :, 0]
    else:
        k_ll, k_lr, k_rr = (np.array(_as_columns(k, n_w)) for k in field_stiffness(fields))
        k_ll[:, :, 0] += station_stiffness[:, :, 0]     # station 0 on the first field's left end,
        k_rr += station_stiffness[:, :, 1:]             # station i + 1 on field i's right end
        # every pivot enters the sign and the count once, whichever superelement eliminated it: summed
        # per level over the pairs (no per-superelement bookkeeping)
        while k_ll.shape[2] > 1:
            n_e = k_ll.shape[2]
            m = n_e // 2 * 2  # pairs (0, 1), (2, 3), ...; an odd last one waits a level
            # strided views of the pairs' members: the products below read them in place
            a_ll, a_lr, a_rr, b_ll, b_lr, b_rr = (x[:, :, j:m:2] for j in (0, 1) for x in (k_ll, k_lr, k_rr))
            inv, s, neg = _pivot(a_rr + b_ll, count)
            x = riccati.mat_mul(a_lr, inv)                  # K_lr' P^-1
            y = riccati.mat_mul(_transpose(b_lr), inv)      # K_rl'' P^-1
            size = (2, 2, m // 2 + n_e - m, n_w)
            new_ll, new_lr, new_rr = np.empty(size), np.empty(size), np.empty(size)
            np.subtract(a_ll, riccati.mat_mul(x, _transpose(a_lr)), out=new_ll[:, :, :m // 2])
            np.negative(riccati.mat_mul(x, b_lr), out=new_lr[:, :, :m // 2])
            np.subtract(b_rr, riccati.mat_mul(y, b_lr), out=new_rr[:, :, :m // 2])
            sign *= np.prod(s, axis=0)
            if count:
                negatives += np.sum(neg, axis=0)
            if m < n_e:
                new_ll[:, :, -1], new_lr[:, :, -1], new_rr[:, :, -1] = k_ll[:, :, -1], k_lr[:, :, -1], k_rr[:, :, -1]
            k_ll, k_lr, k_rr = new_ll, new_lr, new_rr
        # eliminate the left end: pivot K_ll, end block K_rr - K_rl K_ll^-1 K_lr
        inv, s, neg = _pivot(k_ll[:, :, 0], count)
        sign *= s
        if count:
            negatives += neg
        k_lr0 = k_lr[:, :, 0]
        end = k_rr[:, :, 0] - riccati.mat_mul(riccati.mat_mul(_transpose(k_lr0), inv), k_lr0)
    det = riccati.determinant(end) * sign
    if count:
        negatives += riccati.negative_eigenvalues(end)
    return det, negatives
