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

import numpy as np
from scipy.optimize import brentq

from . import lateral_tmm
from .rotor import Rotor

#: Points of the log-decrement curve between 0 and the bracket above the onset.
CURVE_POINTS = 9
#: Most doublings of ``q`` while bracketing the onset (from 1e-3 of the largest support stiffness:
#: 2^40 covers twelve decades), and iterations of Brent's method within the bracket.
MAX_DOUBLINGS, MAX_ITERATIONS = 40, 40
#: Bracket the onset to this relative width [-].
ONSET_RTOL = 1e-6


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
    cross-coupling at ``station`` (default: the heaviest disk's). The onset is bracketed by doubling
    ``q`` from 1e-3 of the largest support stiffness and then refined by Brent's method to ``ONSET_RTOL``."""
    tp = lateral_tmm.two_plane_rotor(rotor)
    speed = float(rotor.working_speed_rpm if speed_rpm is None else speed_rpm)
    if station is None:
        if not rotor.disk_stations:
            raise ValueError(f"{rotor.source}: no [[disk]] to apply the cross-coupling at")
        station = max(rotor.disk_stations.values(), key=lambda i: rotor.stations.mass_kg[i])

    def log_dec(q: float) -> float:
        return first_forward_mode(with_cross_coupling(tp, station, q), speed)[1]

    def damped(q: float) -> float:
        # no forward mode among the lowest counts as not damped, as in the bracketing
        delta = log_dec(q)
        return delta if np.isfinite(delta) else -1.0

    frequency_hz, delta_0 = first_forward_mode(tp, speed)
    q_hi = 1e-3 * float(np.abs(tp.support_k_n_m).max(initial=1.0))
    onset = 0.0 if not delta_0 > 0 else None    # unstable (or no forward mode) without cross-coupling
    if onset is None:
        q_lo, bracketed = 0.0, False
        for _ in range(MAX_DOUBLINGS):
            if not log_dec(q_hi) > 0:
                bracketed = True
                break
            q_lo, q_hi = q_hi, 2 * q_hi
        if bracketed:
            # Brent keeps the sign-change bracket as bisection does, in 8 evaluations instead of 40 on the
            # Jeffcott rotor (each one a damped-mode search): log_dec is smooth in q near the onset
            onset = brentq(damped, q_lo, q_hi, xtol=1e-12 * q_hi, rtol=ONSET_RTOL, maxiter=MAX_ITERATIONS)
    top = 1.5 * onset if onset else q_hi     # the curve shows the crossing, or the range tried
    q = np.linspace(0.0, top, CURVE_POINTS)
    curve = np.array([delta_0] + [log_dec(x) for x in q[1:]])
    return Screening(speed_rpm=speed, station=int(station), position_m=float(rotor.stations.position_m[station]),
                     frequency_hz=frequency_hz, log_decrement=delta_0, onset_n_m=onset,
                     cross_coupling_n_m=q, curve_log_decrement=curve)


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
