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
#: Damped modes watched at each ``q`` (the lowest, both whirls): the rotor's onset is the lowest ``q``
#: at which one of them loses stability. Six are the first three pairs; cross-coupling at one station
#: moves the frequencies of the modes it destabilises by a few per cent only (seen: 36 -> 37 Hz, 80 ->
#: 82 Hz on the reference rotor), so a mode above the sixth at q = 0 stays above the ones that matter.
N_MODES = 6
#: Most steps while bracketing the onset (each at most ``MAX_STEP_FACTOR`` times the last ``q``:
#: 16^10 covers twelve decades from the first guess).
MAX_BRACKET_STEPS, MAX_STEP_FACTOR = 10, 16.0
#: The search stops at this multiple of the stiffest support [-]: a cross-coupling ten times a bearing's
#: own stiffness is no longer an aerodynamic or seal effect (those are 1e3-1e8 N/m), and past it the
#: modes are those of a rotor pinned by a circulatory spring, not the machine's.
MAX_Q_SUPPORT_FACTOR = 10.0
#: The secant's prediction of the onset is pushed this much further, so that on a near-linear curve
#: (log decrement against ``q``: the cross-coupled Jeffcott rotor's is linear to 1e-3) the next
#: point already lies past it and closes the bracket.
SECANT_OVERSHOOT = 0.1
#: The onset to this relative width (Brent's method on the bracket), and its most iterations; the
#: absolute floor [N/m] is far below any cross-coupling that matters (seals, impellers: 1e3-1e8 N/m).
ONSET_RTOL, ONSET_XTOL_N_M, MAX_BRENT_ITERATIONS = 1e-6, 1e-6, 100


@dataclasses.dataclass(frozen=True)
class ModesAtQ:
    """The damped modes that matter at one cross-coupling: the first forward mode's ``frequency_hz``
    and ``log_decrement`` (NaN when none of the watched modes is forward or linear), and the least
    stable of the ``N_MODES`` lowest (``least_*``; its whirl "forward" | "backward" | "linear")."""

    frequency_hz: float
    log_decrement: float
    least_frequency_hz: float
    least_log_decrement: float
    least_whirl: str


@dataclasses.dataclass(frozen=True)
class Screening:
    """``speed_rpm``; ``station``, ``position_m`` where ``q`` acts; ``frequency_hz`` and
    ``log_decrement`` of the first forward mode without cross-coupling; ``onset_n_m``: that mode's
    onset ``q_0`` [N/m] (API 684 Level I's; 0 when it is unstable, or not found, without
    cross-coupling; ``None`` if it stays stable up to the largest ``q`` tried); ``rotor_onset_n_m``:
    the lowest ``q`` at which any of the ``N_MODES`` lowest modes loses stability (the same
    conventions), that mode's frequency at the onset ``rotor_onset_frequency_hz`` and whirl
    ``rotor_onset_whirl`` (NaN / "" without an onset); the curve ``cross_coupling_n_m`` with the
    first forward mode's ``curve_log_decrement`` and the least stable mode's
    ``curve_least_log_decrement`` (NaN where no mode was found)."""

    speed_rpm: float
    station: int
    position_m: float
    frequency_hz: float
    log_decrement: float
    onset_n_m: float | None
    rotor_onset_n_m: float | None
    rotor_onset_frequency_hz: float
    rotor_onset_whirl: str
    cross_coupling_n_m: np.ndarray
    curve_log_decrement: np.ndarray
    curve_least_log_decrement: np.ndarray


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


def modes_at(tp: lateral_tmm.TwoPlaneRotor, speed_rpm: float, n_modes: int = N_MODES) -> ModesAtQ:
    """:class:`ModesAtQ` of the ``n_modes`` lowest damped modes at ``speed_rpm``
    (``lateral_tmm.damped_modes``). The first forward mode is the lowest one that does not whirl
    backward (forward, or linear: an anisotropic rotor without gyroscopic moments has straight-line
    orbits at q = 0, and the least cross-coupling turns the lowest of each pair forward)."""
    modes = lateral_tmm.damped_modes(tp, [speed_rpm], n_modes)
    f, delta, whirl = modes.frequency_hz[0], modes.log_decrement[0], modes.whirl[0]
    found = np.flatnonzero(np.isfinite(delta))
    forward = [j for j in found if whirl[j] != "backward"]
    first = (float(f[forward[0]]), float(delta[forward[0]])) if forward else (float("nan"), float("nan"))
    if not found.size:
        return ModesAtQ(*first, float("nan"), float("nan"), "")
    least = found[np.argmin(delta[found])]
    return ModesAtQ(*first, float(f[least]), float(delta[least]), str(whirl[least]))


def first_forward_mode(tp: lateral_tmm.TwoPlaneRotor, speed_rpm: float, n_modes: int = N_MODES) -> tuple[float, float]:
    """``(frequency_hz, log_decrement)`` of the first forward mode at ``speed_rpm`` (:func:`modes_at`);
    NaN, NaN when none of the lowest ``n_modes`` whirls forward or linear."""
    m = modes_at(tp, speed_rpm, n_modes)
    return m.frequency_hz, m.log_decrement


def stability_screening(rotor: Rotor, speed_rpm: float | None = None, station: int | None = None) -> Screening:
    """The screening of ``rotor`` (module docstring) at ``speed_rpm`` (default: its working speed),
    cross-coupling at ``station`` (default: the heaviest disk's): the rotor's onset (least stable of
    the ``N_MODES`` lowest modes) and the first forward mode's, each bracketed by secant steps
    (:func:`_bracket_onset`) and found by Brent's method (``scipy.optimize.brentq``) to
    ``ONSET_RTOL`` relative; the curve runs from 0 to twice the larger onset found, through both
    onsets and their halves."""
    tp = lateral_tmm.two_plane_rotor(rotor)
    speed = float(rotor.working_speed_rpm if speed_rpm is None else speed_rpm)
    if station is None:
        if not rotor.disk_stations:
            raise ValueError(f"{rotor.source}: no [[disk]] to apply the cross-coupling at")
        station = max(rotor.disk_stations.values(), key=lambda i: rotor.stations.mass_kg[i])

    @functools.cache  # brentq evaluates its bracket's ends again, and the curve passes through the onsets
    def at(q: float) -> ModesAtQ:
        return modes_at(tp if q == 0 else with_cross_coupling(tp, station, q), speed)

    base = at(0.0)
    q_max = MAX_Q_SUPPORT_FACTOR * float(np.abs(tp.support_k_n_m).max(initial=1.0))
    q_first = _first_guess_n_m(base, float(rotor.stations.mass_kg[station]), q_max)
    rotor_onset, rotor_top = _onset(lambda q: at(q).least_log_decrement, q_first, q_max)
    onset, top = _onset(lambda q: at(q).log_decrement, rotor_onset or q_first, q_max)
    found = [v for v in (onset, rotor_onset) if v]
    q = np.linspace(0.0, 2.0 * max(found), CURVE_POINTS) if found else np.linspace(0.0, max(top, rotor_top), CURVE_POINTS)
    q = np.unique(np.concatenate([q, found, [v / 2.0 for v in found]]))
    curve = [at(float(x)) for x in q]
    unstable = at(rotor_onset) if rotor_onset else None
    return Screening(speed_rpm=speed, station=int(station), position_m=float(rotor.stations.position_m[station]),
                     frequency_hz=base.frequency_hz, log_decrement=base.log_decrement, onset_n_m=onset,
                     rotor_onset_n_m=rotor_onset,
                     rotor_onset_frequency_hz=unstable.least_frequency_hz if unstable else float("nan"),
                     rotor_onset_whirl=unstable.least_whirl if unstable else "",
                     cross_coupling_n_m=q, curve_log_decrement=np.array([m.log_decrement for m in curve]),
                     curve_least_log_decrement=np.array([m.least_log_decrement for m in curve]))


def _first_guess_n_m(base: ModesAtQ, mass_kg: float, q_max: float) -> float:
    """Where the bracket starts [N/m]: the onset of a Jeffcott rotor of the station's mass ``m`` with
    the first forward mode's frequency and log decrement, ``q_0 = c w = delta m w^2 / pi`` (from
    ``m s^2 + c s + k - i q = 0`` on ``s = i w`` and ``delta = pi c / (m w)``). A real rotor's
    modal mass at the impeller differs from the disk's, so this is a scale (the reference rotor's
    onset is 3-30 times it), which the secant steps correct; a guess far above the onset (the old
    start, 1e-3 of the stiffest support, was 5e7 times the Jeffcott rotor's onset on its 1e15 N/m
    bearings) costs some thirty Brent steps."""
    w = 2.0 * np.pi * base.frequency_hz
    guess = base.log_decrement * mass_kg * w * w / np.pi
    return float(guess) if np.isfinite(guess) and 0 < guess < q_max else 1e-6 * q_max


def _onset(log_dec, q_first: float, q_max: float) -> tuple[float | None, float]:
    """``(onset, top)``: where ``log_dec`` (a function of q [N/m]) falls through zero, 0 when it is not
    positive at q = 0 (or NaN there), ``None`` when it stays positive up to the last ``q`` tried
    (``top``)."""
    delta_0 = log_dec(0.0)
    if not delta_0 > 0:
        return 0.0, q_first
    q_lo, q_hi = _bracket_onset(log_dec, delta_0, q_first, q_max)
    if q_lo is None:
        return None, q_hi
    from scipy.optimize import brentq  # here only: scipy.optimize costs every command ~1 s at start

    # a missing mode (NaN) counts as past the onset, as the bracket's test does
    onset = brentq(lambda q: np.nan_to_num(log_dec(q), nan=-1.0), q_lo, q_hi,
                   rtol=ONSET_RTOL, xtol=ONSET_XTOL_N_M, maxiter=MAX_BRENT_ITERATIONS)
    return float(onset), q_hi


def _bracket_onset(log_dec, delta_0: float, q_first: float, q_max: float) -> tuple[float | None, float]:
    """``(q_lo, q_hi)`` with ``log_dec(q_lo) > 0`` and not ``log_dec(q_hi) > 0`` (NaN: no mode,
    counted as past the onset), or ``(None, q_last)`` when the log decrement stays positive up to the
    last ``q`` tried (at most ``q_max``). From ``q_first``, each next ``q`` is the secant through the
    last two points extrapolated to zero and pushed ``SECANT_OVERSHOOT`` further (at most
    ``MAX_STEP_FACTOR`` times the last ``q``; where the curve does not fall, that factor): on a
    near-linear curve two or three evaluations, where doubling and bisection took some thirty."""
    q_lo, d_lo, q = 0.0, delta_0, min(q_first, q_max)
    for _ in range(MAX_BRACKET_STEPS):
        d = log_dec(q)
        if not d > 0:
            return q_lo, q
        if q >= q_max:
            return None, q
        slope = (d - d_lo) / (q - q_lo)
        ahead = q + (1.0 + SECANT_OVERSHOOT) * d / -slope if slope < 0 else np.inf
        q_lo, d_lo, q = q, d, float(min(ahead, MAX_STEP_FACTOR * q, q_max))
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
        "rotor_onset": {"cross_coupling_n_m": num(result.rotor_onset_n_m),
                        "frequency_hz": num(result.rotor_onset_frequency_hz),
                        "whirl": result.rotor_onset_whirl or None, "modes_watched": N_MODES},
        "curve": {"cross_coupling_n_m": [float(v) for v in result.cross_coupling_n_m],
                  "log_decrement": [num(v) for v in result.curve_log_decrement],
                  "least_log_decrement": [num(v) for v in result.curve_least_log_decrement]},
        "convention": "k_xy = +q, k_yx = -q at the station (x at 0 deg, y at 90 deg in the direction of rotation)",
    }


def governing_onset_n_m(result: dict) -> float | None:
    """The onset Level I's ratio ``q_0 / Q_A >= 2`` is taken on [N/m]: the lower of the first forward
    mode's and the rotor's (``screening_json``), since the margin is one against instability,
    whichever mode loses stability first; ``None`` when neither was found."""
    found = [v for v in (result["onset_cross_coupling_n_m"], result["rotor_onset"]["cross_coupling_n_m"])
             if v is not None]
    return min(found) if found else None


def format_table(result: dict) -> str:
    """The screening (:func:`screening_json`) as text: the mode, the onsets, the curve."""
    def num(v, spec):
        return "-" if v is None else format(v, spec)

    mode, rotor = result["first_forward_mode"], result["rotor_onset"]
    onset = result["onset_cross_coupling_n_m"]
    rows = [f"first forward mode at {result['speed_rpm']:.0f} rpm: {num(mode['frequency_hz'], '.2f')} Hz, "
            f"log decrement {num(mode['log_decrement'], '+.4f')} without cross-coupling",
            f"cross-coupling at x = {result['position_m']:.3f} m: onset of instability of the first forward mode at q0 = "
            + (f"{onset:.4g} N/m" if onset is not None else "none found in the range tried"),
            f"the rotor (lowest {rotor['modes_watched']} modes) loses stability at q = "
            + (f"{rotor['cross_coupling_n_m']:.4g} N/m ({rotor['whirl']} mode at {rotor['frequency_hz']:.2f} Hz)"
               if rotor["cross_coupling_n_m"] is not None else "none found in the range tried")]
    for q, d, least in zip(result["curve"]["cross_coupling_n_m"], result["curve"]["log_decrement"],
                           result["curve"]["least_log_decrement"]):
        rows.append(f"  q = {q:11.4g} N/m   log decrement {num(d, '+.4f'):>7}   least stable mode {num(least, '+.4f'):>7}")
    return "\n".join(rows)
