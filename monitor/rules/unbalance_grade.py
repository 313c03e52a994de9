"""``unbalance-grade``: the live unbalance estimate's ISO 21940-11 grade stays above a limit.

Input: each :class:`monitor.unbalance_estimate.UnbalanceEstimate` (made at most every
``interval_s`` at a steady speed). Raised (``warning``) when the largest equivalent grade of the
planes, ``G = 1000 U W / m`` (ISO 21940-11; ``standards.md`` "Balance quality"), stays above
``limit_mm_s`` for ``delay_s`` of measurement time; cleared by an estimate below ``limit_mm_s x (1 -
hysteresis_pct / 100)`` (``standards.md`` "Alarm practice": a delay before raising, a hysteresis
before clearing). Consecutive estimates are continuous while no more than ``hold_s`` apart
(``rules.base.DelayedCondition``): leaving the steady speed, where no estimate is made, restarts
the delay rather than carrying an old estimate forward.
"""

from __future__ import annotations

from .base import NEVER_NS, DelayedCondition, s_to_ns, transition

RULE = "unbalance-grade"
SEVERITY = "warning"


class UnbalanceGrade:
    """Per-asset state of ``unbalance-grade``: one delayed condition on the worst plane's grade."""

    def __init__(self, asset: str, config):
        self.asset = asset
        self.limit_mm_s = config.limit_mm_s
        self.clear_below_mm_s = config.limit_mm_s * (1.0 - config.hysteresis_pct / 100.0)
        self.cond = DelayedCondition(s_to_ns(config.delay_s), s_to_ns(config.hold_s))
        self.last = None
        self.next_due_ns = NEVER_NS

    def _raise(self, at_ns: int):
        self.cond.activate()
        self.next_due_ns = NEVER_NS
        worst = max(self.last.planes, key=lambda p: p["equivalent_grade_mm_s"])
        return transition(
            at_ns, self.asset, RULE, "raised", SEVERITY,
            f"estimated unbalance on plane {worst['name']!r} is G{worst['equivalent_grade_mm_s']:.1f} "
            f"({worst['unbalance_kg_m'] * 1e6:.0f} g mm at {worst['angle_deg']:.0f} deg, "
            f"{worst['ratio_to_permissible']:.1f} x permissible) at {self.last.speed_rpm:.0f} rpm, above G{self.limit_mm_s:g}",
            values=self._values(),
        )

    def _values(self) -> dict:
        e = self.last
        return {"max_grade_mm_s": e.max_grade_mm_s, "speed_rpm": e.speed_rpm,
                "planes": [{k: p[k] for k in ("name", "unbalance_kg_m", "angle_deg", "equivalent_grade_mm_s",
                                               "ratio_to_permissible")} for p in e.planes]}

    def advance(self, now_ns: int) -> list:
        """Raise at the deadline once the timeline passes it (as every timeline rule, ``rules.base``)."""
        if now_ns < self.next_due_ns:
            return []
        deadline = self.cond.due(now_ns)
        if deadline is not None:
            return [self._raise(deadline)]
        pending = self.cond.pending_deadline()
        self.next_due_ns = NEVER_NS if pending is None else pending
        return []

    def on_estimate(self, estimate) -> list:
        """One estimate at its timeline time ``estimate.timestamp_ns``."""
        at = estimate.timestamp_ns
        alerts = self.advance(at)
        self.last = estimate
        grade = estimate.max_grade_mm_s
        if self.cond.active:
            if grade < self.clear_below_mm_s:
                self.cond.deactivate()
                self.cond.observe(False, at)
                alerts.append(transition(at, self.asset, RULE, "cleared", SEVERITY,
                                         f"estimated unbalance back to G{grade:.1f} (below G{self.clear_below_mm_s:.3g})",
                                         values=self._values()))
            else:
                self.cond.observe(True, at)
            return alerts
        self.cond.observe(grade > self.limit_mm_s, at)
        pending = self.cond.pending_deadline()
        self.next_due_ns = NEVER_NS if pending is None else pending
        return alerts + self.advance(at)
