"""Stability screening in the manner of API 684 Level I (API RP 684, 2nd ed. 2005, Sec. 4.8; API 617
Sec. 2.6.5): the logarithmic decrement of the first forward mode at the operating speed as a function
of a destabilising cross-coupled stiffness ``q`` [N/m] applied at one station (by default the
heaviest disk: the impeller, where aerodynamic cross-coupling arises), and the ``q_0`` at which it
reaches zero (the onset of instability).

Cross-coupling convention: the station gets the support stiffness ``[[0, q], [-q, 0]]`` in ``(x, y)``
(``model.fem_lateral`` / ``model.lateral_tmm`` convention, x at 0 deg, y at 90 deg in the direction
of rotation): ``k_xy = +q``, ``k_yx = -q``. A positive ``q`` feeds forward whirl: on a Jeffcott rotor of
mass ``m``, stiffness ``k`` and damping ``c`` the forward mode loses stability at ``q_0 = c w_n``
(``tests/test_fem_lateral.py`` and ``tests/test_stability.py`` check it).

What this does not do: API 684 Level I also compares ``q_0`` with the anticipated cross-coupling
``Q_A`` of the machine (Wachel's formula from the rated power, density ratio and impeller geometry)
and asks ``q_0 / Q_A >= 2`` and a log decrement above 0.1 at ``Q_A``. Those inputs are not in a rotor
file; the report gives ``q_0`` and the curve for the engineer to compare.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from . import lateral_tmm
from .rotor import Rotor

#: Points of the log-decrement curve from 0 to twice the onset: steps of ``q_0 / 4``, so that ``q_0 / 2``
#: (API 684 Level I's ratio ``q_0 / Q_A >= 2``, :mod:`model.api684`) and ``q_0`` are points of it.
CURVE_POINTS = 9
#: Most steps while bracketing the onset (each at most ``MAX_STEP_FACTOR`` times the last ``q``:
#: 16^10 covers twelve decades from 1e-3 of the largest support stiffness).
MAX_BRACKET_STEPS, MAX_STEP_FACTOR = 10, 16.0
#: The secant's prediction of the onset is pushed this much further, so that on a near-linear curve
#: (log decrement against ``q``: the cross-coupled Jeffcott rotor's is linear to 1e-3) the next
#: point already lies past it and closes the bracket.
SECANT_OVERSHOOT = 0.1
#: The onset to this relative width (Brent's method on the bracket), and its most iterations; the
#: absolute floor [N/m] is far below any cross-coupling that matters (seals, impellers: 1e3-1e8 N/m).
ONSET_RTOL, ONSET_XTOL_N_M, MAX_BRENT_ITERATIONS = 1e-6, 1e-6, 100


@dataclasses.dataclass(frozen=True)
class Screening:
    """``speed_rpm``; ``station``, ``position_m`` where ``q`` acts; ``frequency_hz`` and
    ``log_decrement`` of the first forward mode without cross-coupling; ``onset_n_m`` (``q_0``; 0 when
    the mode is unstable, or not found, without cross-coupling; ``None`` if it stays stable up to the
    largest ``q`` tried); the curve
    ``cross_coupling_n_m`` / ``curve_log_decrement`` (NaN where no forward mode was found)."""

    speed_rpm: float
    station: int
    position_m: float
    frequency_hz: float
    log_decrement: float
    onset_n_m: float | None
    cross_coupling_n_m: np.ndarray
    curve_log_decrement: np.ndarray


def with_cross_coupling(tp: lateral_tmm.TwoPlaneRotor, station: int, q_n_m: float) -> lateral_tmm.TwoPlaneRotor:
    """``tp`` with the stiffness ``[[0, q], [-q, 0]]`` [N/m] added at ``station`` (module docstring),
    as one more support on the rigid foundation without damping. The entry is rotationally symmetric,
    so ``tp.symmetric`` (the forward/backward split) stays what it was."""
    return dataclasses.replace(
        tp,
        support_station=np.append(tp.support_station, station),
        support_k_n_m=np.concatenate([tp.support_k_n_m, [[[0.0, q_n_m], [-q_n_m, 0.0]]]]),
        support_c_n_s_m=np.concatenate([tp.support_c_n_s_m, np.zeros((1, 2, 2))]),
        pedestal=np.append(tp.pedestal, False),
        pedestal_k_n_m=np.concatenate([tp.pedestal_k_n_m, np.zeros((1, 2))]),
        pedestal_c_n_s_m=np.concatenate([tp.pedestal_c_n_s_m, np.zeros((1, 2))]),
        pedestal_mass_kg=np.append(tp.pedestal_mass_kg, 0.0),
    )


def first_forward_mode(tp: lateral_tmm.TwoPlaneRotor, speed_rpm: float, n_modes: int = 6) -> tuple[float, float]:
    """``(frequency_hz, log_decrement)`` of the lowest forward-whirling damped mode at ``speed_rpm``
    (``lateral_tmm.damped_modes``); NaN, NaN when none of the lowest ``n_modes`` whirls forward."""
    modes = lateral_tmm.damped_modes(tp, [speed_rpm], n_modes)
    forward = np.flatnonzero(modes.whirl[0] == "forward")
    if not forward.size:
        return float("nan"), float("nan")
    j = forward[0]
    return float(modes.frequency_hz[0, j]), float(modes.log_decrement[0, j])


def stability_screening(rotor: Rotor, speed_rpm: float | None = None, station: int | None = None) -> Screening:
    """The screening of ``rotor`` (module docstring) at ``speed_rpm`` (default: its working speed),
    cross-coupling at ``station`` (default: the heaviest disk's). The onset is bracketed by secant
    steps from 1e-3 of the largest support stiffness (:func:`_bracket_onset`) and then found by
    Brent's method (``scipy.optimize.brentq``) to ``ONSET_RTOL`` relative; the curve runs from 0 to
    ``2 q_0``."""
    tp = lateral_tmm.two_plane_rotor(rotor)
    speed = float(rotor.working_speed_rpm if speed_rpm is None else speed_rpm)
    if station is None:
        if not rotor.disk_stations:
            raise ValueError(f"{rotor.source}: no [[disk]] to apply the cross-coupling at")
        station = max(rotor.disk_stations.values(), key=lambda i: rotor.stations.mass_kg[i])

    frequency_hz, delta_0 = first_forward_mode(tp, speed)

    @functools.cache  # brentq evaluates its bracket's ends again, and the curve passes through q0 and q = 0
    def log_dec(q: float) -> float:
        return delta_0 if q == 0 else first_forward_mode(with_cross_coupling(tp, station, q), speed)[1]

    q_first = 1e-3 * float(np.abs(tp.support_k_n_m).max(initial=1.0))
    onset: float | None = 0.0       # unstable (or no forward mode) without cross-coupling
    top = q_first
    if delta_0 > 0:
        bracket = _bracket_onset(log_dec, delta_0, q_first)
        onset, top = None, bracket[-1]
        if bracket[0] is not None:
            from scipy.optimize import brentq  # here only: scipy.optimize costs every command ~1 s at start

            # a missing forward mode (NaN) counts as past the onset, as the bracket's test does
            onset = float(brentq(lambda q: np.nan_to_num(log_dec(q), nan=-1.0), bracket[0], bracket[1],
                                 rtol=ONSET_RTOL, xtol=ONSET_XTOL_N_M, maxiter=MAX_BRENT_ITERATIONS))
    if onset:
        top = 2.0 * onset           # the curve shows the crossing, or the range tried
    q = np.linspace(0.0, top, CURVE_POINTS)
    curve = np.array([log_dec(float(x)) for x in q])
    return Screening(speed_rpm=speed, station=int(station), position_m=float(rotor.stations.position_m[station]),
                     frequency_hz=frequency_hz, log_decrement=delta_0, onset_n_m=onset,
                     cross_coupling_n_m=q, curve_log_decrement=curve)


def _bracket_onset(log_dec, delta_0: float, q_first: float) -> tuple[float | None, float]:
    """``(q_lo, q_hi)`` with ``log_dec(q_lo) > 0`` and not ``log_dec(q_hi) > 0`` (NaN: no forward mode,
    counted as past the onset), or ``(None, q_last)`` when the log decrement stays positive up to the
    last ``q`` tried. From ``q_first``, each next ``q`` is the secant through the last two points
    extrapolated to zero and pushed ``SECANT_OVERSHOOT`` further (at most ``MAX_STEP_FACTOR`` times
    the last ``q``; where the curve does not fall, that factor): on a near-linear curve two or three
    evaluations, where doubling and bisection took some thirty."""
    q_lo, d_lo, q = 0.0, delta_0, q_first
    for _ in range(MAX_BRACKET_STEPS):
        d = log_dec(q)
        if not d > 0:
            return q_lo, q
        slope = (d - d_lo) / (q - q_lo)
        ahead = q + (1.0 + SECANT_OVERSHOOT) * d / -slope if slope < 0 else np.inf
        q_lo, d_lo, q = q, d, float(min(ahead, MAX_STEP_FACTOR * q))
    return None, q_lo


def screening_json(result: Screening) -> dict:
    """The screening as JSON (NaN as null)."""
    def num(v):
        return None if v is None or not np.isfinite(v) else float(v)

    return {
        "speed_rpm": result.speed_rpm,
        "station": result.station,
        "position_m": result.position_m,
        "first_forward_mode": {"frequency_hz": num(result.frequency_hz), "log_decrement": num(result.log_decrement)},
        "onset_cross_coupling_n_m": num(result.onset_n_m),
        "curve": {"cross_coupling_n_m": [float(v) for v in result.cross_coupling_n_m],
                  "log_decrement": [num(v) for v in result.curve_log_decrement]},
        "convention": "k_xy = +q, k_yx = -q at the station (x at 0 deg, y at 90 deg in the direction of rotation)",
    }


def format_table(result: dict) -> str:
    """The screening (:func:`screening_json`) as text: the mode, the onset, the curve."""
    mode = result["first_forward_mode"]
    onset = result["onset_cross_coupling_n_m"]
    rows = [f"first forward mode at {result['speed_rpm']:.0f} rpm: {mode['frequency_hz']:.2f} Hz, "
            f"log decrement {mode['log_decrement']:+.4f} without cross-coupling",
            f"cross-coupling at x = {result['position_m']:.3f} m: onset of instability at q0 = "
            + (f"{onset:.4g} N/m" if onset is not None else "none found in the range tried")]
    for q, d in zip(result["curve"]["cross_coupling_n_m"], result["curve"]["log_decrement"]):
        rows.append(f"  q = {q:11.4g} N/m   log decrement {'-' if d is None else f'{d:+.4f}'}")
    return "\n".join(rows)
