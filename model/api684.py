"""API 684 / API 617 amplification factor and required separation margin; the Level I stability criteria.

Source: ``shared/design/standards.md``, section "Critical speeds (API 617 / API 684)" (formulas firm).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Below this amplification factor a resonance is critically damped: no margin is required.
AF_CRITICALLY_DAMPED = 2.5
#: Upper bounds of the required margin [%] for criticals below / above the operating range.
SM_CAP_BELOW_PCT = 16.0
SM_CAP_ABOVE_PCT = 26.0


def amplification_factor(speed_rpm, amplitude, critical_speed_rpm):
    """Half-power amplification factor ``AF = Nc / (N2 - N1)`` of the peak nearest ``critical_speed_rpm``.

    Parameters
    ----------
    speed_rpm : (n,) ascending speed grid [rpm].
    amplitude : (n,) response amplitude on that grid (any unit; only ratios matter).
    critical_speed_rpm : the critical speed whose peak is measured [rpm].

    Returns
    -------
    (af, n1_rpm, n2_rpm, peak_speed_rpm): N1 < Nc < N2 are the speeds where the amplitude falls to
    ``peak / sqrt(2)`` on each side of the local peak (linear interpolation). ``af`` uses the peak
    speed as Nc, as API 684 does. NaN where a half-power point is not inside the grid or where
    another peak is reached before the amplitude falls to the half-power level.
    """
    speed = np.asarray(speed_rpm, dtype=float)
    amp = np.asarray(amplitude, dtype=float)
    i = int(np.clip(np.searchsorted(speed, critical_speed_rpm), 0, speed.size - 1))
    # climb to the local maximum from the grid point nearest the critical speed
    while 0 < i < speed.size - 1 and (amp[i + 1] > amp[i] or amp[i - 1] > amp[i]):
        i = i + 1 if amp[i + 1] > amp[i] else i - 1
    peak = amp[i]
    level = peak / np.sqrt(2.0)
    n1 = n2 = np.nan
    left = np.nonzero(amp[: i + 1] <= level)[0]
    if left.size:
        j = left[-1]
        if np.all(np.diff(amp[j : i + 1]) >= 0):
            n1 = np.interp(level, amp[j : j + 2], speed[j : j + 2])
    right = np.nonzero(amp[i:] <= level)[0]
    if right.size:
        j = i + right[0]
        if np.all(np.diff(amp[i : j + 1]) <= 0):
            n2 = np.interp(level, amp[j - 1 : j + 1][::-1], speed[j - 1 : j + 1][::-1])
    af = speed[i] / (n2 - n1) if np.isfinite(n1) and np.isfinite(n2) and n2 > n1 else np.nan
    return float(af), float(n1), float(n2), float(speed[i])


def required_separation_margin_pct(af, critical_below_operating: bool):
    """Required separation margin [%] of a critical speed from the operating range (API 684).

    ``AF < 2.5``: 0 (critically damped). Otherwise, for a critical below the minimum operating speed
    ``SM = min(16, 17 (1 - 1/(AF - 1.5)))``, measured as ``100 (N_min - Nc) / N_min``; above the
    maximum continuous speed ``SM = min(26, 10 + 17 (1 - 1/(AF - 1.5)))``, measured as
    ``100 (Nc - N_mc) / N_mc``. An unknown AF (NaN) is treated conservatively as the cap.
    """
    af = float(af)
    if not np.isfinite(af):
        return SM_CAP_BELOW_PCT if critical_below_operating else SM_CAP_ABOVE_PCT
    if af < AF_CRITICALLY_DAMPED:
        return 0.0
    base = 17.0 * (1.0 - 1.0 / (af - 1.5))
    if critical_below_operating:
        return float(min(SM_CAP_BELOW_PCT, base))
    return float(min(SM_CAP_ABOVE_PCT, 10.0 + base))


def separation_band_rpm(critical_speed_rpm: float, af: float) -> tuple[float, float]:
    """Open speed band [rpm] around a critical speed ``Nc`` in which continuous operation violates the
    API 684 separation margin (module docstring), for an operating speed ``N`` [rpm]:

    - ``N > Nc``: the critical lies *below* the operating speed, margin ``100 (N - Nc) / N`` must
      reach ``SM_below`` (:func:`required_separation_margin_pct` with ``critical_below_operating``),
      so the band's upper edge is ``Nc / (1 - SM_below / 100)``;
    - ``N < Nc``: the critical lies *above* it, margin ``100 (Nc - N) / N`` must reach ``SM_above``,
      so the lower edge is ``Nc / (1 + SM_above / 100)``.

    Empty (``(Nc, Nc)``) for a critically damped mode (AF < 2.5).
    """
    below = required_separation_margin_pct(af, critical_below_operating=True) / 100.0
    above = required_separation_margin_pct(af, critical_below_operating=False) / 100.0
    if below == 0.0 and above == 0.0:
        return float(critical_speed_rpm), float(critical_speed_rpm)
    high = critical_speed_rpm / (1.0 - below) if below < 1.0 else float("inf")
    return float(critical_speed_rpm / (1.0 + above)), float(high)


@dataclass(frozen=True)
class SeparationMargin:
    """One critical speed checked against an operating speed (API 684, module docstring).

    ``required_below_pct`` applies when the critical lies below the operating speed,
    ``required_above_pct`` when it lies above; ``required_pct`` is the one that applies here and
    ``margin_pct`` the actual margin, measured on that side's reference speed (the operating speed).
    ``band_rpm`` is :func:`separation_band_rpm`: the operating speed passes exactly when it is outside.
    """

    critical_speed_rpm: float
    amplification_factor: float
    operating_speed_rpm: float
    required_below_pct: float
    required_above_pct: float
    band_rpm: tuple[float, float]

    @property
    def critical_below_operating(self) -> bool:
        return self.critical_speed_rpm < self.operating_speed_rpm

    @property
    def required_pct(self) -> float:
        return self.required_below_pct if self.critical_below_operating else self.required_above_pct

    @property
    def margin_pct(self) -> float:
        return 100.0 * abs(self.operating_speed_rpm - self.critical_speed_rpm) / self.operating_speed_rpm

    @property
    def passes(self) -> bool:
        return self.margin_pct >= self.required_pct


def separation_margin(critical_speed_rpm: float, af: float, operating_speed_rpm: float) -> SeparationMargin:
    """The API 684 separation-margin check of one critical speed (:class:`SeparationMargin`)."""
    return SeparationMargin(
        critical_speed_rpm=float(critical_speed_rpm),
        amplification_factor=float(af),
        operating_speed_rpm=float(operating_speed_rpm),
        required_below_pct=required_separation_margin_pct(af, critical_below_operating=True),
        required_above_pct=required_separation_margin_pct(af, critical_below_operating=False),
        band_rpm=separation_band_rpm(critical_speed_rpm, af),
    )


# -- stability, Level I -------------------------------------------------------------------------------------
#
# API 684 (2nd ed. 2005) Sec. 6.8.5 / API 617 Sec. 2.6.5 (Level I screening; not in standards.md, known
# here from secondary sources only: the open-source rotordynamics library ROSS implements the same
# criteria, citing API 684 SP6.8.5.6-6.8.5.10; firmness "likely"): the log decrement of the first forward
# mode at the operating speed is computed with a destabilising cross-coupling Q applied at the impeller
# (overhung) or mid-span, Q from 0 to 10 Q_A (Q_A the anticipated cross-coupling, Wachel's formula); a
# Level II analysis is required where Q_0 / Q_A < 2 or where the log decrement at Q_A is below 0.1.

#: Least log decrement [-] at the anticipated cross-coupling Q_A (API 684 Level I).
LEVEL1_MIN_LOG_DECREMENT = 0.1
#: Least ratio of the onset Q_0 to the anticipated cross-coupling Q_A [-] (API 684 Level I).
LEVEL1_MIN_ONSET_RATIO = 2.0


@dataclass(frozen=True)
class Level1Limit:
    """What a log-decrement curve says about API 684 Level I (section comment above), without Q_A:

    ``ratio_limit_n_m`` = ``Q_0 / 2`` [N/m] (``None`` without an onset), ``decrement_limit_n_m`` the
    first ``Q`` [N/m] where the curve falls to 0.1 (linear between its points; ``None`` if it stays
    above; 0 if it starts below), ``largest_n_m`` the largest ``Q_A`` that passes both (``None`` when
    neither limit lies in the curve's range: larger than its last point). A ``Q_A`` at or below
    ``largest_n_m`` needs no Level II analysis on these two criteria.
    """

    ratio_limit_n_m: float | None
    decrement_limit_n_m: float | None
    largest_n_m: float | None


def level1_limit(cross_coupling_n_m, log_decrement, onset_n_m: float | None) -> Level1Limit:
    """:class:`Level1Limit` of a curve ``log_decrement`` (n,) [-] over ascending ``cross_coupling_n_m``
    (n,) [N/m] starting at 0 and its onset ``onset_n_m`` (``model.stability``). NaN points (no forward
    mode) are skipped."""
    q = np.asarray(cross_coupling_n_m, dtype=float)
    d = np.asarray(log_decrement, dtype=float)
    keep = np.isfinite(d)
    q, d = q[keep], d[keep]
    below = np.flatnonzero(d < LEVEL1_MIN_LOG_DECREMENT)
    if not below.size:
        decrement = None
    elif below[0] == 0:
        decrement = float(q[0])
    else:
        k = below[0]
        decrement = float(np.interp(LEVEL1_MIN_LOG_DECREMENT, [d[k], d[k - 1]], [q[k], q[k - 1]]))
    ratio = None if onset_n_m is None else float(onset_n_m) / LEVEL1_MIN_ONSET_RATIO
    limits = [v for v in (ratio, decrement) if v is not None]
    return Level1Limit(ratio_limit_n_m=ratio, decrement_limit_n_m=decrement, largest_n_m=min(limits) if limits else None)
