"""``excess-response``: the measured 1X amplitude against the model's prediction.

The prediction is the map's response scaled from its reference unbalance to the permissible
residual unbalance of the configured balance grade (standards.md "Balance quality (ISO 21940-11)"):
``U_per [kg m] = G [mm/s] 1e-3 m [kg] / W [rad/s]``, with m the static mass share of the plane the
reference unbalance sits on (``model.balance.reference_permissible_scale``: the permissible that
``blower-model balance`` and the simulated plant use) and W the working speed. Ratio 1 means "responds like a rotor exactly at the balance-grade limit". Raised
(``alarm``) when the ratio stays above ``threshold_ratio`` for ``delay_s``; cleared below
``threshold_ratio - hysteresis_ratio`` (standards.md "Alarm practice"). While a critical-speed
passage is under way the raise threshold is multiplied (standards.md "Alarm practice": setpoints x2
or x3 through a resonance). Below ``min_speed_rpm`` or ``min_predicted_m_s2`` the ratio is noise:
such samples neither raise nor clear, and restart the delay.
"""

from __future__ import annotations

from model.balance import permissible_unbalance_kg_m, reference_permissible_scale
from .base import NEVER_NS, DelayedCondition, earliest, s_to_ns, transition

RULE = "excess-response"
SEVERITY = "alarm"
__all__ = ["RULE", "SEVERITY", "ExcessResponse", "balance_grade_scale", "permissible_unbalance_kg_m"]


def balance_grade_scale(balance_grade_mm_s: float, response_map) -> float:
    """Factor from the map's reference unbalance to the balance grade's permissible unbalance [-]:
    each plane's ISO 21940-11 permissible for its mass share, as ``blower-model balance`` and the
    simulated plant read it (``model.balance.reference_permissible_scale``)."""
    return reference_permissible_scale(balance_grade_mm_s, response_map)


class _Sensor:
    __slots__ = ("cond", "ratio", "speed_rpm", "predicted", "measured")

    def __init__(self, delay_ns, hold_ns):
        self.cond = DelayedCondition(delay_ns, hold_ns)
        self.ratio = self.speed_rpm = self.predicted = self.measured = 0.0


class ExcessResponse:
    """Per-asset excess-response state, one delayed condition per sensor."""

    def __init__(self, asset: str, sensors, config, hold_ns: int):
        self.asset = asset
        self.threshold = config.threshold_ratio
        self.clear_below = config.threshold_ratio - config.hysteresis_ratio
        self.min_speed_rpm = config.min_speed_rpm
        self.min_predicted_m_s2 = config.min_predicted_m_s2
        delay_ns = s_to_ns(config.delay_s)
        self._sensors = {s: _Sensor(delay_ns, hold_ns) for s in sensors}
        self.next_due_ns = NEVER_NS  # lower bound of the next deadline (see base.earliest)

    def active(self) -> list[str]:
        return [s for s, st in self._sensors.items() if st.cond.active]

    def condition(self, sensor):
        """The sensor's delayed condition, or None for an unknown sensor. While it is not active
        and not timing (``since_ns`` None), a ratio at or below ``threshold x multiplier`` changes
        nothing; while it is active, only a ratio below ``clear_below`` does (the comparator
        visits only those samples, ``monitor.comparator._AssetBatch``)."""
        st = self._sensors.get(sensor)
        return None if st is None else st.cond

    def applies(self, speed_rpm: float, predicted_m_s2: float) -> bool:
        return speed_rpm >= self.min_speed_rpm and predicted_m_s2 >= self.min_predicted_m_s2

    def _raise(self, sensor, st, at_ns) -> object:
        st.cond.activate()
        return transition(
            at_ns, self.asset, RULE, "raised", SEVERITY,
            f"{sensor}: 1X {st.measured:.3g} m/s^2 is {st.ratio:.2f} x the predicted {st.predicted:.3g} m/s^2 "
            f"at {st.speed_rpm:.0f} rpm (threshold {self.threshold:g})",
            sensor=sensor, values=self._values(st),
        )

    @staticmethod
    def _values(st) -> dict:
        return {"ratio": st.ratio, "speed_rpm": st.speed_rpm,
                "measured_amplitude_m_s2": st.measured, "predicted_amplitude_m_s2": st.predicted}

    def advance(self, now_ns: int) -> list:
        if now_ns < self.next_due_ns:
            return []
        alerts = []
        for sensor, st in self._sensors.items():
            deadline = st.cond.due(now_ns)
            if deadline is not None:
                alerts.append(self._raise(sensor, st, deadline))
        self.next_due_ns = earliest(st.cond for st in self._sensors.values())
        return alerts

    def on_ratio(self, sensor, ratio, speed_rpm, predicted_m_s2, measured_m_s2, now_ns, multiplier=1.0) -> list:
        """One 1X sample with a valid prediction (call only when :meth:`applies`)."""
        st = self._sensors.get(sensor)
        if st is None:
            return []
        if st.cond.active:
            if ratio < self.clear_below:
                st.cond.deactivate()
                return [transition(
                    now_ns, self.asset, RULE, "cleared", SEVERITY,
                    f"{sensor}: 1X back to {ratio:.2f} x the prediction at {speed_rpm:.0f} rpm",
                    sensor=sensor,
                    values={"ratio": ratio, "speed_rpm": speed_rpm, "measured_amplitude_m_s2": measured_m_s2,
                            "predicted_amplitude_m_s2": predicted_m_s2},
                )]
            return []
        above = ratio > self.threshold * multiplier
        st.cond.observe(above, now_ns)
        if above:
            st.ratio, st.speed_rpm, st.predicted, st.measured = ratio, speed_rpm, predicted_m_s2, measured_m_s2
            deadline = st.cond.due(now_ns)
            if deadline is not None:
                return [self._raise(sensor, st, deadline)]
            deadline = st.cond.since_ns + st.cond.delay_ns
            if deadline < self.next_due_ns:
                self.next_due_ns = deadline
        return []

    def not_applicable(self, sensor) -> None:
        """A 1X sample at too low a speed or prediction: restarts the delay, clears nothing."""
        st = self._sensors.get(sensor)
        if st is not None and not st.cond.active:
            st.cond.since_ns = None
