"""Undamped natural frequencies of the two-plane TMM over many spin speeds by continuation: the
seeds of a Campbell diagram's damped root search (``model.lateral_tmm.damped_modes``).

The counted seed scan (``lateral_tmm.mode_seeds`` where ``lateral_tmm.counted_factors`` holds: Sylvester's
count on an 8 Hz grid, subdivision on the count, a 17-point bracket refinement of the frequency
function) costs some 60 frequency-function columns per mode and speed. The natural frequencies are
smooth functions of the spin (the gyroscopic ``+-Omega J_p s`` terms are linear in ``Omega``), so:

1. the counted scan runs at every ``ANCHOR_EVERY``-th speed (in ascending spin) and the last one,
   for one mode more than the diagram's (a factor's share of the lowest modes may grow between
   anchors);
2. each factor's ``r``-th lowest frequency (``r`` counted from the bottom: its Sylvester rank) is
   predicted at the speeds in between by linear interpolation in the spin between the two anchors
   around it (a Campbell diagram's speeds are a grid: the anchors bracket every speed, so the
   predictor never extrapolates);
3. Sylvester's count ``J(w)`` of each factor (the number of its natural frequencies below ``w``,
   exact: the proof in ``lateral_tmm.counted_factors``) confirms the prediction at every speed, in
   one batched call per factor: ``J(w_r - h) = r - 1`` and ``J(w_r + h) = r`` for each predicted
   rank ``r`` up to the diagram's top mode (``h`` half the scan's 0.5 Hz step, or 1e-3 of ``w_r``
   where that is more: the ``r``-th root lies within ``h`` of its seed, about as close as the scan's
   own brackets put it, and no other root does: none lost, none twice), and ``h`` above the
   diagram's top mode (the ``n_modes``-th lowest over all factors) each factor's count equals its
   predicted frequencies below that (no root of any factor entered below the top unseen). A speed failing any of this (a predictor off by more than ``h``, a
   veering, a root entering from above between anchors, two roots closer than ``h``) is seeded by
   the counted scan itself;
4. the seeds are the lowest ``n_modes`` predicted frequencies over the factors, which the damped
   Newton-Aberth iteration (``lateral_tmm._polish``) polishes as it polishes the scan's (the scan's
   seeds are linear interpolations in 0.5 Hz brackets; these are counted to lie as close).

Mode order: inside the continuation each factor (the forward and backward circles of a symmetric
rotor, the x and y planes of one without gyroscopic moments) is tracked by its own count, so a
forward and a backward curve crossing cannot swap or merge (different factors), and two roots of
one factor cannot either (they veer, and the count around each seed pins its rank). The diagram's
columns are, as before, the damped modes sorted by damped frequency at each speed (the j-th column
is the j-th lowest mode at that speed, whichever curve it lies on).
"""

from __future__ import annotations

import numpy as np

from . import lateral_tmm

#: Every how many speeds (ascending spin) the counted scan seeds the continuation (200 speeds over
#: 0-8 000 rpm: every 640 rpm; the count at every speed, not the spacing, is what makes it safe);
#: below ``MIN_SPEEDS`` speeds the scan alone is about as cheap.
ANCHOR_EVERY, MIN_SPEEDS = 16, 48
#: Relative half width of the interval each seed's count is read around (module docstring, step 3),
#: where it exceeds half the scan's step: a relative prediction error, 1e-4 on the reference rotor's
#: 2 kHz modes over 1 200 rpm, is 0.2 Hz there; 1e-3 is still a tenth of its closest modes' spacing.
HALF_WIDTH_RTOL = 1.0e-3


def _half_width(w: np.ndarray) -> np.ndarray:
    """``h`` [rad/s] at the seeds ``w`` [rad/s]: half the scan's step or ``HALF_WIDTH_RTOL w``, the larger."""
    return np.maximum(np.pi * lateral_tmm.SEED_STEP_HZ, HALF_WIDTH_RTOL * w)


def continued_seeds(tp, omega: np.ndarray, n_modes: int, top_hz: float | None):
    """Seeds as ``lateral_tmm.mode_seeds`` ((speed index, factor index, w [rad/s]) of the lowest
    ``n_modes`` undamped natural frequencies at each spin ``omega`` [rad/s]) by continuation
    (module docstring) where ``lateral_tmm.counted_factors(tp)`` holds; else, for fewer than
    ``MIN_SPEEDS`` speeds, or below a given ``top_hz``, the scan itself."""
    omega = np.asarray(omega, dtype=float)
    if omega.size < MIN_SPEEDS or top_hz is not None or not lateral_tmm.counted_factors(tp):
        return lateral_tmm.mode_seeds(tp, omega, n_modes, top_hz)
    order = np.argsort(omega, kind="stable")
    spin = omega[order]
    anchors = np.unique(np.concatenate([np.arange(0, spin.size, ANCHOR_EVERY), [spin.size - 1]]))
    # one more than the diagram's modes (module docstring, step 1)
    found = lateral_tmm.mode_seeds(tp, spin[anchors], n_modes + 1, top_hz)
    factors = lateral_tmm.problems(tp, real=True)
    tracks = []
    for p in range(len(factors)):
        per_anchor = [sorted(w for a, q, w in found if a == k and q == p) for k in range(anchors.size)]
        ranks = min(len(r) for r in per_anchor)  # ranks every anchor has (a root entering: the count catches it)
        at = np.array([r[:ranks] for r in per_anchor]).reshape(anchors.size, ranks)
        tracks.append(np.stack([np.interp(spin, spin[anchors], at[:, r]) for r in range(ranks)], axis=1)
                      if ranks else np.zeros((spin.size, 0)))
    union = np.sort(np.concatenate(tracks, axis=1), axis=1)
    good = np.full(spin.size, union.shape[1] >= n_modes)
    top = union[:, n_modes - 1] if good.all() else np.full(spin.size, np.nan)
    top = top + _half_width(top)  # just above the top mode
    for problem, roots in zip(factors, tracks):
        below = roots < top[:, None]  # the seeds that matter: their ranks are checked, the others' not
        half = _half_width(roots)
        probe = np.concatenate([roots - half, roots + half, top[:, None]], axis=1)
        rank = np.broadcast_to(np.arange(1, roots.shape[1] + 1), roots.shape)
        expected = np.concatenate([rank - 1, rank, np.sum(below, axis=1)[:, None]], axis=1)
        checked = np.concatenate([below, below, np.ones((spin.size, 1), dtype=bool)], axis=1)
        valid = np.all(np.isfinite(probe) & (probe > 0) | ~checked, axis=1) & good
        count = np.full(probe.shape, -1)
        row, col = np.nonzero(checked & valid[:, None])  # only the probes that are checked
        if row.size:
            count[row, col] = lateral_tmm.counted_function(tp, problem, probe[row, col], spin[row])[1]
        good &= np.all((count == expected) | ~checked, axis=1)
    out = []
    for k in np.flatnonzero(good):
        row = sorted((w, p) for p, roots in enumerate(tracks) for w in roots[k])[:n_modes]
        out += [(int(order[k]), p, float(w)) for w, p in row]
    bad = np.flatnonzero(~good)
    if bad.size:  # re-seed by the counted scan where the count disagrees (module docstring, step 3)
        out += [(int(order[bad[i]]), p, w) for i, p, w in lateral_tmm.mode_seeds(tp, spin[bad], n_modes, top_hz)]
    return out
