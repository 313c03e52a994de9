"""``critical-speed-proximity`` (dwell near a critical speed) and ``critical-speed-passage``.

Required margin (standards.md "Critical speeds (API 617 / API 684)"; ``model.api684``). The standard
measures the margin against the operating speed, and a monitor's operating speed is the current
speed N, so ``margin_pct(N) = 100 |N - Nc| / N``. Which formula applies depends on the side:

- N above Nc (the critical is *below* the operating speed, as both are for the reference blower at
  6000 rpm): ``SM_below = min(16, 17 (1 - 1/(AF - 1.5))) %``;
- N below Nc (the critical is *above* the operating speed, e.g. while running slowly before the
  second critical): ``SM_above = min(26, 10 + 17 (1 - 1/(AF - 1.5))) %``.

Both are 0 for AF < 2.5 (critically damped, no band); an unknown AF takes the caps. Hence the band
``Nc / (1 + SM_above) < N < Nc / (1 - SM_below)`` (``model.api684.separation_band_rpm``). Any speed
outside it satisfies API 684 for that critical. A speed that stays inside the band longer than
``dwell_s`` raises a ``warning``; it is cleared once the margin is at least the side's required
margin plus ``hysteresis_pct``.

A visit shorter than the dwell that crosses Nc (enters on one side, leaves on the other, or two
speed samples straddle the whole band) is a run-up or coast-down: normal for this blower, it raises
no proximity alert. It is reported as one ``critical-speed-passage`` info event, emitted when the
band is left as a ``raised`` / ``cleared`` pair with the same timestamp and values (interfaces.md
wants transitions; a passage has no duration worth holding open), carrying the peak 1X amplitude
seen during the visit. A visit that turns back without crossing Nc emits nothing.
"""

from __future__ import annotations

import math

from model.api684 import required_separation_margin_pct, separation_band_rpm
from .base import NEVER_NS, DelayedCondition, earliest, s_to_ns, transition

RULE = "critical-speed-proximity"
PASSAGE_RULE = "critical-speed-passage"
SEVERITY = "warning"


def margin_pct(speed_rpm: float, critical_speed_rpm: float) -> float:
    """Separation margin [%] of the current speed from a critical speed, referred to the current
    speed as the operating speed (standards.md, API 684). Infinite at standstill."""
    if speed_rpm <= 0.0:
        return math.inf
    return 100.0 * abs(speed_rpm - critical_speed_rpm) / speed_rpm


class _Critical:
    __slots__ = ("nc", "af", "sm", "sm_above", "low", "high", "dwell", "visit", "entry_side", "entry_speed",
                 "entry_ns", "peak", "peak_sensor", "peak_speed", "speed_rpm")

    def __init__(self, nc, af, dwell_ns, hold_ns):
        self.nc, self.af = nc, af
        self.sm = required_separation_margin_pct(af, critical_below_operating=True)  # speeds above Nc
        self.sm_above = required_separation_margin_pct(af, critical_below_operating=False)  # speeds below Nc
        self.low, self.high = separation_band_rpm(nc, af)
        self.dwell = DelayedCondition(dwell_ns, hold_ns)
        self.visit = False
        self.entry_side = 0
        self.entry_speed = 0.0
        self.entry_ns = 0
        self.peak = -1.0
        self.peak_sensor = None
        self.peak_speed = 0.0
        self.speed_rpm = 0.0


def _required_pct(c: _Critical, speed_rpm: float) -> float:
    """The required margin [%] on the side of Nc where ``speed_rpm`` lies (module docstring)."""
    return c.sm_above if speed_rpm < c.nc else c.sm


def _side(speed_rpm, nc) -> int:
    return -1 if speed_rpm < nc else 1


class CriticalSpeedProximity:
    """Per-asset state over the map's critical speeds (those with a required margin > 0)."""

    def __init__(self, asset: str, critical_speeds_rpm, amplification_factors, config, hold_ns: int):
        self.asset = asset
        self.hysteresis_pct = config.hysteresis_pct
        self.emit_passage = config.emit_passage
        dwell_ns = s_to_ns(config.dwell_s)
        self.criticals = []
        for nc, af in zip(critical_speeds_rpm, amplification_factors):
            if required_separation_margin_pct(af, critical_below_operating=True) > 0.0:
                self.criticals.append(_Critical(float(nc), float(af), dwell_ns, hold_ns))
        self._last_speed: float | None = None
        self._last_ns = 0
        self.next_due_ns = NEVER_NS  # lower bound of the next deadline (see base.earliest)
        # Read on every accelerometer sample, so kept as attributes and refreshed by _flags()
        # wherever a visit or a dwell alert starts or ends (on_speed, advance):
        #: inside a band without a dwell alert: the window of standards.md's setpoint multiplier
        self.in_passage = False
        #: inside some band (on_amplitude has a peak to keep)
        self.visiting = False

    def _flags(self) -> None:
        in_passage = visiting = False
        for c in self.criticals:
            if c.visit:
                visiting = True
                if not c.dwell.active:
                    in_passage = True
        self.in_passage, self.visiting = in_passage, visiting

    def active(self) -> list[float]:
        return [c.nc for c in self.criticals if c.dwell.active]

    def describe(self) -> list[dict]:
        """Critical speeds, AF, required margins and bands, for status / Rerun reference lines."""
        return [{"critical_speed_rpm": c.nc, "amplification_factor": None if math.isnan(c.af) else c.af,
                 "required_margin_pct": c.sm, "required_margin_above_pct": c.sm_above,
                 "band_rpm": [c.low, c.high]} for c in self.criticals]

    def _raise(self, c, at_ns) -> object:
        c.dwell.activate()
        m = margin_pct(c.speed_rpm, c.nc)
        required = _required_pct(c, c.speed_rpm)
        return transition(
            at_ns, self.asset, RULE, "raised", SEVERITY,
            f"dwelling at {c.speed_rpm:.0f} rpm, {m:.1f} % from critical speed {c.nc:.0f} rpm "
            f"(required margin {required:.1f} %)",
            values={"speed_rpm": c.speed_rpm, "critical_speed_rpm": c.nc, "margin_pct": m,
                    "required_margin_pct": required},
        )

    def advance(self, now_ns: int) -> list:
        if now_ns < self.next_due_ns:
            return []
        alerts = []
        for c in self.criticals:
            deadline = c.dwell.due(now_ns)
            if deadline is not None:
                alerts.append(self._raise(c, deadline))
        self.next_due_ns = earliest(c.dwell for c in self.criticals)
        if alerts:
            self._flags()
        return alerts

    def _passage(self, c, exit_speed, now_ns, entry_speed, entry_ns) -> list:
        if not self.emit_passage:
            return []
        direction = "run-up" if exit_speed > entry_speed else "coast-down"
        peak = None if c.peak < 0.0 else c.peak
        values = {"critical_speed_rpm": c.nc, "required_margin_pct": c.sm, "direction": direction,
                  "entry_speed_rpm": entry_speed, "exit_speed_rpm": exit_speed,
                  "duration_s": (now_ns - entry_ns) / 1e9, "peak_amplitude_m_s2": peak,
                  "peak_sensor": c.peak_sensor, "peak_speed_rpm": c.peak_speed if peak is not None else None}
        seen = "no 1X sample inside the band" if peak is None else (
            f"peak 1X {peak:.3g} m/s^2 at {c.peak_speed:.0f} rpm on {c.peak_sensor}")
        message = f"{direction} through critical speed {c.nc:.0f} rpm in {values['duration_s']:.1f} s, {seen}"
        return [transition(now_ns, self.asset, PASSAGE_RULE, state, "info", message, values=values)
                for state in ("raised", "cleared")]

    def on_speed(self, speed_rpm: float, now_ns: int) -> list:
        alerts = []
        last = self._last_speed
        changed = False     # some visit or dwell alert may have started or ended: refresh _flags
        for c in self.criticals:
            m = margin_pct(speed_rpm, c.nc)
            inside = m < _required_pct(c, speed_rpm)
            if not inside and not c.visit and not c.dwell.active:
                # outside the band and not visiting (every sample of steady running): observe(False)
                # and the straddle check are all that applies
                c.dwell.since_ns = None
                if last is not None and ((last <= c.low and speed_rpm >= c.high) or (last >= c.high and speed_rpm <= c.low)):
                    c.peak = -1.0
                    alerts += self._passage(c, speed_rpm, now_ns, last, self._last_ns)
                continue
            changed = True
            c.dwell.observe(inside, now_ns)
            if inside:
                c.speed_rpm = speed_rpm
            if c.dwell.active:
                required = _required_pct(c, speed_rpm)
                if m >= required + self.hysteresis_pct:
                    c.dwell.deactivate()
                    c.visit = False
                    alerts.append(transition(
                        now_ns, self.asset, RULE, "cleared", SEVERITY,
                        f"speed {speed_rpm:.0f} rpm is {m:.1f} % from critical speed {c.nc:.0f} rpm",
                        values={"speed_rpm": speed_rpm, "critical_speed_rpm": c.nc, "margin_pct": m,
                                "required_margin_pct": required},
                    ))
                continue
            if inside:
                if not c.visit:
                    c.visit = True
                    c.entry_side = _side(last, c.nc) if last is not None and not (c.low < last < c.high) else _side(speed_rpm, c.nc)
                    c.entry_speed = last if last is not None else speed_rpm
                    c.entry_ns = now_ns
                    c.peak, c.peak_sensor, c.peak_speed = -1.0, None, 0.0
                deadline = c.dwell.due(now_ns)
                if deadline is not None:
                    alerts.append(self._raise(c, deadline))
                elif c.dwell.since_ns + c.dwell.delay_ns < self.next_due_ns:
                    self.next_due_ns = c.dwell.since_ns + c.dwell.delay_ns
            elif c.visit:
                c.visit = False
                if _side(speed_rpm, c.nc) != c.entry_side:
                    alerts += self._passage(c, speed_rpm, now_ns, c.entry_speed, c.entry_ns)
            elif last is not None and ((last <= c.low and speed_rpm >= c.high) or (last >= c.high and speed_rpm <= c.low)):
                # two samples straddle the whole band: crossed without a sample inside
                c.peak = -1.0
                alerts += self._passage(c, speed_rpm, now_ns, last, self._last_ns)
        self._last_speed = speed_rpm
        self._last_ns = now_ns
        if changed:
            self._flags()
        return alerts

    def on_amplitude(self, sensor: str, amplitude_m_s2: float, speed_rpm: float) -> None:
        """A 1X amplitude: kept as the visit's peak if it is the largest so far."""
        for c in self.criticals:
            if c.visit and amplitude_m_s2 > c.peak:
                c.peak, c.peak_sensor, c.peak_speed = amplitude_m_s2, sensor, speed_rpm
