"""``severity-zone``: bearing-housing vibration velocity against ISO 14694 fan limits.

Velocity [mm/s r.m.s.] from an acceleration sample (standards.md "At 1X, velocity = acceleration /
W"): ``1x-peak`` (0-peak [m/s^2]) -> ``1e3 a / W / sqrt(2)``; ``overall-rms`` (r.m.s. [m/s^2]) ->
``1e3 a / W``. For a broadband value dividing by the 1X W is exact only for 1X-dominated vibration
and overestimates the velocity of content above 1X (conservative). Each (sensor, kind) has its own
state: the 1X value is only a lower bound of the overall one (standards.md), so they are not mixed.

Levels (standards.md "Fan vibration limits", chosen by ``category`` and ``support``, BV-3 rigid by
default; ``monitor.config.ISO_14694_LIMITS_MM_S``): start-up -> ``warning``,
alarm -> ``alarm``, shutdown -> ``danger``. A level is entered when its limit is exceeded
continuously for its delay; the state is left when the velocity falls below the current level's
``limit - hysteresis``, down to the highest lower level whose ``limit - hysteresis`` it still
reaches. One alert per (sensor, kind) at a time: a change of level is the old level's ``cleared``
followed by the new level's ``raised`` at the same timestamp (values.level names it).
"""

from __future__ import annotations

import math

from .base import NEVER_NS, DelayedCondition, earliest, s_to_ns, transition

RULE = "severity-zone"
LEVELS = (("start-up", "warning"), ("alarm", "alarm"), ("shutdown", "danger"))
_INV_SQRT2 = 1.0 / math.sqrt(2.0)


def velocity_mm_s_rms(amplitude_m_s2: float, kind: str, speed_rad_s: float) -> float:
    """Bearing-housing velocity [mm/s r.m.s.] from an acceleration amplitude [m/s^2] (0-peak for
    ``1x-peak``, r.m.s. for ``overall-rms``) at shaft speed W [rad/s] > 0.

    At 1X, ``v = a / W`` and r.m.s. = 0-peak / sqrt(2) (standards.md, "Fan vibration limits").
    For an ``overall-rms`` acceleration, ``a / W`` is exact only for content at 1X; content above 1X
    has less velocity than that, so the value is an upper bound of the overall velocity whenever
    the spectrum lies at or above running speed (conservative for the zone limits)."""
    velocity = 1e3 * amplitude_m_s2 / speed_rad_s
    return velocity * _INV_SQRT2 if kind == "1x-peak" else velocity


class _Channel:
    __slots__ = ("level", "conds", "velocity", "speed_rpm", "armed")

    def __init__(self, delays_ns, hold_ns):
        self.level = 0  # 0 = below every limit, k = LEVELS[k - 1]
        self.conds = [DelayedCondition(d, hold_ns) for d in delays_ns]
        self.velocity = 0.0
        self.speed_rpm = 0.0
        # False only when no inactive condition has a start time, so a value below every limit
        # has nothing to reset (the hot path of a healthy machine skips the per-level loop)
        self.armed = False


class SeverityZone:
    """Per-asset severity-zone state."""

    def __init__(self, asset: str, sensors, config, hold_ns: int):
        self.asset = asset
        self.category = config.label
        levels = (config.startup, config.alarm, config.shutdown)
        self.limits = list(config.limits_mm_s)  # the category's ISO 14694 limits unless a level sets its own
        self.clear_levels = [limit - lv.hysteresis_mm_s for limit, lv in zip(self.limits, levels)]
        self.delays_ns = [s_to_ns(lv.delay_s) for lv in levels]
        self.lowest_limit_mm_s = min(self.limits)
        self.min_speed_rpm = config.min_speed_rpm
        self._hold_ns = hold_ns
        self._sensors = frozenset(sensors)
        self._channels: dict[tuple[str, str], _Channel] = {}
        self.next_due_ns = NEVER_NS  # lower bound of the next deadline (see base.earliest)

    def active(self) -> dict[tuple[str, str], str]:
        """``{(sensor, kind): level name}`` of the channels above every-clear."""
        return {key: LEVELS[ch.level - 1][0] for key, ch in self._channels.items() if ch.level}

    def _change(self, key, ch, new_level, at_ns) -> list:
        sensor, kind = key
        alerts = []
        if ch.level:
            name, severity = LEVELS[ch.level - 1]
            alerts.append(transition(
                at_ns, self.asset, RULE, "cleared", severity,
                f"{sensor} ({kind}): {ch.velocity:.2f} mm/s rms, below {name} "
                f"{self.clear_levels[ch.level - 1]:.2f} mm/s ({self.category})",
                sensor=sensor, values=self._values(kind, ch, ch.level),
            ))
        ch.level = new_level
        if new_level:
            name, severity = LEVELS[new_level - 1]
            alerts.append(transition(
                at_ns, self.asset, RULE, "raised", severity,
                f"{sensor} ({kind}): {ch.velocity:.2f} mm/s rms above the {name} limit "
                f"{self.limits[new_level - 1]:g} mm/s ({self.category}) at {ch.speed_rpm:.0f} rpm",
                sensor=sensor, values=self._values(kind, ch, new_level),
            ))
        return alerts

    def _values(self, kind, ch, level) -> dict:
        return {"kind": kind, "level": LEVELS[level - 1][0], "velocity_mm_s_rms": ch.velocity,
                "limit_mm_s_rms": self.limits[level - 1], "speed_rpm": ch.speed_rpm}

    def _escalate(self, key, ch, now_ns) -> list:
        alerts = []
        while True:
            best = None
            for k in range(ch.level, len(LEVELS)):
                deadline = ch.conds[k].due(now_ns)
                if deadline is not None and (best is None or deadline <= best[0]):
                    best = (deadline, k)  # earliest deadline first; ties go to the higher level
            if best is None:
                return alerts
            deadline, k = best
            for j in range(k + 1):
                ch.conds[j].activate()
            alerts += self._change(key, ch, k + 1, deadline)

    def advance(self, now_ns: int) -> list:
        if now_ns < self.next_due_ns:
            return []
        alerts = []
        for key, ch in self._channels.items():
            if ch.level < len(LEVELS):
                alerts += self._escalate(key, ch, now_ns)
        self.next_due_ns = earliest(c for ch in self._channels.values() for c in ch.conds)
        return alerts

    def channel(self, sensor, kind):
        """The state of (sensor, kind), or None before its first value. The comparator reads it to
        skip :meth:`on_velocity` where that would only store the value (no deadline due, no
        level's delay started, and at level 0 with ``armed`` False a value at or below
        ``lowest_limit_mm_s``; at level L one from ``clear_levels[L-1]`` up to the next limits)."""
        return self._channels.get((sensor, kind))

    def interrupt(self, sensor) -> None:
        """The sensor delivered a faulty sample: its last good value no longer holds."""
        for (s, _kind), ch in self._channels.items():
            if s == sensor:
                for cond in ch.conds:
                    if not cond.active:
                        cond.since_ns = None

    def on_velocity(self, sensor, kind, velocity_mm_s, speed_rpm, now_ns, multiplier=1.0) -> list:
        """One velocity value [mm/s r.m.s.] of (sensor, kind) at ``now_ns``."""
        if sensor not in self._sensors:
            return []
        key = (sensor, kind)
        ch = self._channels.get(key)
        if ch is None:
            ch = self._channels[key] = _Channel(self.delays_ns, self._hold_ns)
        alerts = []
        ch.velocity, ch.speed_rpm = velocity_mm_s, speed_rpm
        if not ch.level and velocity_mm_s <= self.lowest_limit_mm_s * multiplier:
            # below every (multiplied) limit: each inactive condition is false (multiplier >= 1)
            if ch.armed:
                for cond in ch.conds:
                    if not cond.active:
                        cond.since_ns = None
                ch.armed = False
            if now_ns >= self.next_due_ns:
                alerts += self.advance(now_ns)
            return alerts
        ch.armed = True
        if ch.level and velocity_mm_s < self.clear_levels[ch.level - 1]:
            new_level = 0
            for k in range(ch.level - 1, 0, -1):
                if velocity_mm_s >= self.clear_levels[k - 1]:
                    new_level = k
                    break
            for cond in ch.conds[new_level:]:
                cond.deactivate()
            alerts += self._change(key, ch, new_level, now_ns)
        for k, cond in enumerate(ch.conds):
            if not cond.active:
                cond.observe(velocity_mm_s > self.limits[k] * multiplier, now_ns)
                if cond.since_ns is not None and cond.since_ns + cond.delay_ns < self.next_due_ns:
                    self.next_due_ns = cond.since_ns + cond.delay_ns
        if now_ns >= self.next_due_ns:
            alerts += self.advance(now_ns)
        return alerts
