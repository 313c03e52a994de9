"""``unbalance-grade``: the live unbalance estimate's ISO 21940-11 grade stays above a limit.

Input: each :class:`monitor.unbalance_estimate.UnbalanceEstimate` (made at most every
``interval_s`` at a steady speed). Raised (``warning``) when the largest equivalent grade of the
planes, ``G = 1000 U W / m`` (ISO 21940-11; ``standards.md`` "Balance quality"), stays above
``limit_mm_s`` for ``delay_s`` of measurement time (judged on the estimates: raised by the first
estimate at or past the deadline); cleared by an estimate below ``limit_mm_s x (1 -
hysteresis_pct / 100)`` (``standards.md`` "Alarm practice": a delay before raising, a hysteresis
before clearing). Consecutive estimates are continuous while no more than ``hold_s`` apart
(``rules.base.DelayedCondition``): leaving the steady speed, where no estimate is made, restarts
the delay rather than carrying an old estimate forward.

An estimate the model cannot explain (``fit.explained`` False: the lack of fit against the stated
noise is not noise, ``model.balance``) still raises: the readings are real and a large unbalance
may be one, but the message says that the model does not explain them and the grade is biased by
the model's error (calibrate it); an untested fit (one speed, as many sensors as planes) says so too.
Suppressing the alert would hide a real fault behind a model error; raising without the caveat
would state a number the model cannot back.
"""

from __future__ import annotations

from .base import DelayedCondition, s_to_ns, transition

RULE = "unbalance-grade"
SEVERITY = "warning"


def fit_caveat(fit: dict | None) -> str:
    """What the alert adds about the estimate's goodness of fit (module docstring)."""
    if not fit or fit.get("explained") is None:
        return ("; the model's fit is untested (one speed, as many sensors as planes: any model fits), so the grade "
                "is only as good as the model's calibration")
    if fit["explained"] is False:
        return (f"; the model does NOT explain the readings (lack of fit chi2/dof {fit['chi2_per_dof']:.3g}, "
                f"p = {fit['p_value']:.2g}): the grade is biased by the model's error; calibrate the model "
                "(blower-model calibrate)")
    return ""


class UnbalanceGrade:
    """Per-asset state of ``unbalance-grade``: one delayed condition on the worst plane's grade."""

    def __init__(self, asset: str, config):
        self.asset = asset
        self.limit_mm_s = config.limit_mm_s
        self.clear_below_mm_s = config.limit_mm_s * (1.0 - config.hysteresis_pct / 100.0)
        self.cond = DelayedCondition(s_to_ns(config.delay_s), s_to_ns(config.hold_s))
        self.last = None

    def _raise(self, at_ns: int):
        self.cond.activate()
        worst = max(self.last.planes, key=lambda p: p["equivalent_grade_mm_s"])
        return transition(
            at_ns, self.asset, RULE, "raised", SEVERITY,
            f"estimated unbalance on plane {worst['name']!r} is G{worst['equivalent_grade_mm_s']:.1f} "
            f"({worst['unbalance_kg_m'] * 1e6:.0f} g mm at {worst['angle_deg']:.0f} deg, "
            f"{worst['ratio_to_permissible']:.1f} x permissible) at {self.last.speed_rpm:.0f} rpm, above G{self.limit_mm_s:g}"
            + fit_caveat(self.last.fit),
            values=self._values(),
        )

    def _values(self) -> dict:
        e = self.last
        return {"max_grade_mm_s": e.max_grade_mm_s, "speed_rpm": e.speed_rpm, "fit": e.fit,
                "planes": [{k: p[k] for k in ("name", "unbalance_kg_m", "angle_deg", "equivalent_grade_mm_s",
                                               "ratio_to_permissible")} for p in e.planes]}

    def on_estimate(self, estimate) -> list:
        """One estimate at its timeline time ``estimate.timestamp_ns``: raised by the first estimate
        at or past the delay's deadline (the rule is judged on estimates only, so the condition must
        still hold when the delay has run out; estimates come every ``interval_s``)."""
        at = estimate.timestamp_ns
        self.last = estimate
        grade = estimate.max_grade_mm_s
        cond = self.cond
        if cond.active:
            if grade >= self.clear_below_mm_s:
                cond.observe(True, at)
                return []
            cond.deactivate()
            return [transition(at, self.asset, RULE, "cleared", SEVERITY,
                               f"estimated unbalance back to G{grade:.1f} (below G{self.clear_below_mm_s:.3g})",
                               values=self._values())]
        cond.observe(grade > self.limit_mm_s, at)
        if cond.since_ns is not None and at - cond.since_ns >= cond.delay_ns:
            return [self._raise(at)]
        return []
