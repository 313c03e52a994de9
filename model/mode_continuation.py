"""Undamped natural frequencies of the two-plane TMM over many spin speeds by continuation: the
seeds of a Campbell diagram's damped root search (``model.lateral_tmm.damped_modes``).

The counted seed scan (``lateral_tmm._seeds`` where ``lateral_tmm.counted_factors`` holds: Sylvester's
count on an 8 Hz grid, subdivision, a 17-point bracket refinement) costs some 60 frequency-function
columns per mode and speed. The natural frequencies are smooth functions of the spin (the
gyroscopic ``+-Omega J_p s`` terms are linear in ``Omega``), so here:

1. the counted scan runs at every ``ANCHOR_EVERY``-th speed (in ascending spin) and the last one;
2. each factor's ``r``-th lowest frequency is predicted at the speeds in between by linear
   interpolation in the spin between the two anchors around it (the predictor; a Campbell diagram's
   speeds are a grid, so the anchors bracket every speed and no extrapolation is needed);
3. every speed and rank of a factor is polished at once by Newton's iteration on that factor's real
   frequency function ``F(w)`` (``model.condensation.frequency_function``: the sign and roots of the
   dynamic stiffness determinant; ``F' / F`` by a forward difference, ``h = DIFF_RTOL w``);
4. Sylvester's count ``J(w)`` (the number of the factor's natural frequencies below ``w``, exact: the
   proof in ``lateral_tmm.counted_factors``) confirms that nothing was lost or found twice: at each
   speed, ``J`` at the midpoints between consecutive polished roots of a factor must be 1, 2, ...,
   just above its highest one the number of roots, and just above the ``n_modes``-th lowest root over
   all factors each factor's count must equal its roots there (no untracked root of another factor
   below the diagram's top mode). A speed failing any of this (a predictor that jumped to a
   neighbouring root at a veering, a root entering from above) is seeded by the counted scan itself.

The result is the same set of undamped frequencies as the scan's (to the scan's interpolation, which
the damped polish removes): the lowest ``n_modes`` over the factors at each speed, each factor's
roots counted from the bottom. Modes are tracked by that count within a factor (roots of one p = 2
factor do not cross: they veer, and the count at the midpoints pins each rank), and the factors (the
forward and backward circles, or the x and y planes) are tracked apart, so a forward and a backward
curve crossing never swap inside the tracking; the diagram's columns are, as before, the modes
sorted by damped frequency at each speed.
"""

from __future__ import annotations

import numpy as np

from . import lateral_tmm

#: Every how many speeds (ascending spin) the counted scan seeds the continuation; fewer anchors
#: than ``MIN_SPEEDS`` speeds are not worth it (the scan alone is as cheap).
ANCHOR_EVERY, MIN_SPEEDS = 8, 24
#: Newton iterations at most, relative step at convergence, and the relative difference step.
NEWTON_ITERATIONS, NEWTON_RTOL, DIFF_RTOL = 12, 1.0e-12, 1.0e-7
#: Relative offset above a polished root at which its count is read (far above the polished
#: roots' error, 1e-12, far below the relative spacing of two distinct modes the count separates).
COUNT_OFFSET_RTOL = 1.0e-8


def continued_seeds(tp, omega: np.ndarray, n_modes: int, top_hz: float | None):
    """Seeds as ``lateral_tmm._seeds`` ((speed index, factor index, w [rad/s]) of the lowest
    ``n_modes`` undamped natural frequencies at each spin ``omega`` [rad/s]) by continuation
    (module docstring) where ``lateral_tmm.counted_factors(tp)`` holds; else, or for fewer than
    ``MIN_SPEEDS`` speeds, the scan itself."""
    omega = np.asarray(omega, dtype=float)
    if omega.size < MIN_SPEEDS or not lateral_tmm.counted_factors(tp):
        return lateral_tmm._seeds(tp, omega, n_modes, top_hz)
    order = np.argsort(omega, kind="stable")
    spin = omega[order]
    anchors = np.unique(np.concatenate([np.arange(0, spin.size, ANCHOR_EVERY), [spin.size - 1]]))
    # one more than the diagram's modes: the probe above its top mode sits below the next one
    found = lateral_tmm._seeds(tp, spin[anchors], n_modes + 1, top_hz)
    factors = lateral_tmm.problems(tp, real=True)
    tracks = []
    for p in range(len(factors)):
        per_anchor = [sorted(w for a, q, w in found if a == k and q == p) for k in range(anchors.size)]
        ranks = min(len(r) for r in per_anchor)  # ranks every anchor has (a root entering: the count catches it)
        at = np.array([r[:ranks] for r in per_anchor]).reshape(anchors.size, ranks)
        tracks.append(np.stack([np.interp(spin, spin[anchors], at[:, r]) for r in range(ranks)], axis=1)
                      if ranks else np.zeros((spin.size, 0)))
    union = np.sort(np.concatenate(tracks, axis=1), axis=1)
    good = np.full(spin.size, union.shape[1] > n_modes)
    probe_top = 0.5 * (union[:, n_modes - 1] + union[:, n_modes]) if good.all() else np.full(spin.size, np.nan)
    for problem, roots in zip(factors, tracks):
        ranks = roots.shape[1]
        probe = np.concatenate([0.5 * (roots[:, :-1] + roots[:, 1:]), probe_top[:, None]], axis=1)
        expected = np.concatenate([np.broadcast_to(np.arange(1, ranks), (spin.size, max(ranks - 1, 0))),
                                   np.sum(roots < probe_top[:, None], axis=1)[:, None]], axis=1)
        valid = np.all(np.isfinite(probe), axis=1) & good
        count = np.full(probe.shape, -1)
        if np.any(valid):
            count[valid] = lateral_tmm._counted_function(
                tp, problem, probe[valid].ravel(), np.repeat(spin[valid], probe.shape[1]))[1].reshape(-1, probe.shape[1])
        good &= np.all(count == expected, axis=1)
    out = []
    for k in np.flatnonzero(good):
        row = sorted((w, p) for p, roots in enumerate(tracks) for w in roots[k])[:n_modes]
        out += [(int(order[k]), p, float(w)) for w, p in row]
    bad = np.flatnonzero(~good)
    if bad.size:  # re-seed by the counted scan where the count disagrees (module docstring, step 4)
        out += [(int(order[bad[i]]), p, w) for i, p, w in lateral_tmm._seeds(tp, spin[bad], n_modes, top_hz)]
    return out
