"""Campbell seeds by continuation over speed (``model/mode_continuation.py``) against the counted scan
run at every speed (``lateral_tmm.mode_seeds``), the method the continuation replaces."""

from __future__ import annotations

import numpy as np
import pytest

from model import lateral_tmm, mode_continuation
from model.units import rpm_to_rad_s
from tests.rotor_helpers import rotor_dict
from tests.test_fem_lateral import two_plane

#: The reference rotor with gyroscopic moments: forward curves rise and backward ones fall with
#: speed and cross each other (e.g. the first forward and second backward modes), the case that
#: could swap or drop modes.
SPEEDS_RPM = np.linspace(0.0, 8000.0, 200)
N_MODES = 8


@pytest.fixture(scope="module")
def rotor():
    data = rotor_dict("air_blower")
    data["rotor"]["gyroscopic"] = True
    return lateral_tmm.two_plane_rotor(two_plane(data))


@pytest.fixture(scope="module")
def scanned(rotor):
    return lateral_tmm.mode_seeds(rotor, rpm_to_rad_s(SPEEDS_RPM), N_MODES, None)


def _per_speed_and_factor(seeds) -> dict:
    out: dict = {}
    for i, p, w in seeds:
        out.setdefault((i, p), []).append(w)
    return {k: np.sort(v) for k, v in out.items()}


def _assert_same_modes(got, want):
    """The same factor and rank at every speed, each seed within the two methods' brackets of the
    other: the scan's seed lies in a 0.5 Hz bracket of its root, the continuation's within ``h``
    (0.25 Hz or 1e-3 of the frequency) of it by Sylvester's count."""
    got, want = _per_speed_and_factor(got), _per_speed_and_factor(want)
    assert got.keys() == want.keys()
    for key, w in want.items():
        assert got[key].size == w.size, key
        bound = 2 * np.pi * 0.5 + mode_continuation._half_width(w)
        assert np.all(np.abs(got[key] - w) <= bound), (key, got[key], w)


def test_continued_seeds_are_the_counted_scans_modes(rotor, scanned):
    _assert_same_modes(mode_continuation.continued_seeds(rotor, rpm_to_rad_s(SPEEDS_RPM), N_MODES, None), scanned)


def test_a_predictor_the_count_rejects_is_reseeded_by_the_scan(rotor, scanned, monkeypatch):
    """Anchors only at 0 and 8000 rpm: the straight-line predictor misses most roots by more than
    the count's half width; those speeds must be found re-seeded, not dropped or doubled."""
    calls = []
    scan = lateral_tmm.mode_seeds

    def recording_scan(tp, omega, n_modes, top_hz):
        calls.append(omega.size)
        return scan(tp, omega, n_modes, top_hz)

    monkeypatch.setattr(mode_continuation, "ANCHOR_EVERY", SPEEDS_RPM.size)
    monkeypatch.setattr(lateral_tmm, "mode_seeds", recording_scan)
    got = mode_continuation.continued_seeds(rotor, rpm_to_rad_s(SPEEDS_RPM), N_MODES, None)
    assert calls[0] == 2 and len(calls) == 2 and calls[1] > SPEEDS_RPM.size // 2  # most speeds re-seeded
    _assert_same_modes(got, scanned)


def test_damped_modes_from_continuation_equal_those_from_the_scan(rotor, monkeypatch):
    """The Campbell diagram itself: the same damped roots (both polished to 1e-13 relative by the
    same Newton-Aberth iteration, so 1e-9 leaves room only for a different root) and whirls."""
    speeds = SPEEDS_RPM[::2]  # 100 speeds, 80 rpm apart: still a continuation (MIN_SPEEDS 48)
    got = lateral_tmm.damped_modes(rotor, speeds, N_MODES)
    monkeypatch.setattr(mode_continuation, "MIN_SPEEDS", speeds.size + 1)  # the scan at every speed
    want = lateral_tmm.damped_modes(rotor, speeds, N_MODES)
    for name in ("frequency_hz", "damping_ratio", "log_decrement"):
        np.testing.assert_allclose(getattr(got, name), getattr(want, name), rtol=1e-9, atol=0.0)
    # at standstill each forward mode has a backward twin of the same frequency: their order is a tie
    assert np.array_equal(got.whirl[1:], want.whirl[1:])
    assert sorted(got.whirl[0]) == sorted(want.whirl[0])


def test_a_mode_the_polish_lost_at_one_speed_of_a_diagram_is_noticed_and_found(rotor, monkeypatch):
    """Every speed's list is checked by the argument principle (``lateral_tmm.zeros_in_region``, the
    roots found divided out): a root taken from the first polish at one speed, as a seed that
    polished into its neighbour loses one, must be noticed there, that speed alone polished again,
    and the diagram be the one without the loss (else its 8th column there is a NaN or a higher mode)."""
    speeds = SPEEDS_RPM[::3]  # 67 speeds: the continuation's path (MIN_SPEEDS 48)
    want = lateral_tmm.damped_modes(rotor, speeds, N_MODES)
    polished, calls = lateral_tmm._polished_roots, []

    def lossy(tp, omega, n_seeds, top_hz):
        rows = polished(tp, omega, n_seeds, top_hz)
        if not calls:
            rows[37] = sorted(rows[37], key=lambda r: abs(r[1]))
            del rows[37][2]  # the third lowest root at 2 960 rpm
        calls.append(omega.size)
        return rows

    monkeypatch.setattr(lateral_tmm, "_polished_roots", lossy)
    got = lateral_tmm.damped_modes(rotor, speeds, N_MODES)
    assert calls == [speeds.size, 1]
    for name in ("frequency_hz", "damping_ratio"):
        np.testing.assert_allclose(getattr(got, name), getattr(want, name), rtol=1e-12, atol=0.0)
    assert np.array_equal(got.whirl, want.whirl)
