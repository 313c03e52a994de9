"""Helpers of the comparator and rule tests: a hand-built two-resonance response map and a feeder
that drives a Comparator with samples at given times (seconds after T0), collecting alerts."""

from __future__ import annotations

import numpy as np

from model.response_map import ResponseMap
from monitor.comparator import Comparator
from monitor.config import MonitorConfig
from monitor.events import AccelSample, Rejected, SpeedSample
from tests.synthetic_maps import graded_gains_m, modal_map

T0 = 1_700_000_000 * 10**9
ASSET = "air-blower"
SENSORS = ("NDE-accel", "DE-accel")


def ns(t_s: float) -> int:
    """Time [ns] of t_s seconds after T0."""
    return T0 + round(t_s * 1e9)


def two_peak_map(criticals_rpm=(2167.0, 4819.0), zeta=(0.04, 0.03), asset=ASSET, sensors=SENSORS,
                 speed_rpm=None, rotor_mass_kg=423.0, reference_unbalance_kg_m=2.652e-3,
                 working_speed_rpm=6000.0) -> ResponseMap:
    """Two SDOF unbalance responses superposed (``tests.synthetic_maps.modal_map``)."""
    speed = np.linspace(0.0, 8000.0, 1601) if speed_rpm is None else speed_rpm
    return modal_map(speed, graded_gains_m(len(sensors), len(criticals_rpm)), criticals_rpm, zeta, asset=asset,
                     sensors=sensors, rotor_mass_kg=rotor_mass_kg, reference_unbalance_kg_m=reference_unbalance_kg_m,
                     working_speed_rpm=working_speed_rpm)


def config(**rules) -> MonitorConfig:
    """Default configuration with some rule sections overridden: ``config(excess_response={...})``."""
    return MonitorConfig().with_overrides(rules=rules) if rules else MonitorConfig()


class Feed:
    """Drive a comparator; ``alerts`` collects every transition, ``predictions`` every prediction."""

    def __init__(self, cfg: MonitorConfig | None = None, response_map: ResponseMap | None = None):
        self.map = response_map if response_map is not None else two_peak_map()
        self.comparator = Comparator(cfg or MonitorConfig(), {self.map.asset: self.map})
        self.alerts = []
        self.predictions = []

    def _take(self, evaluation):
        self.alerts += evaluation.alerts
        if evaluation.prediction is not None:
            self.predictions.append(evaluation.prediction)
        return evaluation

    def speed(self, t_s, speed_rpm):
        return self._take(self.comparator.evaluate(SpeedSample(self.map.asset, ns(t_s), speed_rpm, ns(t_s)), ns(t_s)))

    def accel(self, t_s, sensor, amplitude_m_s2, kind="1x-peak"):
        event = AccelSample(self.map.asset, sensor, ns(t_s), amplitude_m_s2, kind, ns(t_s))
        return self._take(self.comparator.evaluate(event, ns(t_s)))

    def rejected(self, t_s, key, reason, detail="test"):
        event = Rejected(key=key, payload=b"", reason=reason, detail=detail, receive_ns=ns(t_s))
        return self._take(self.comparator.evaluate(event, ns(t_s)))

    def tick(self, t_s):
        fired = self.comparator.tick(ns(t_s))
        self.alerts += fired
        return fired

    def steady(self, t_from, t_to, speed_rpm, amplitudes=None, period_s=0.1):
        """Speed and (optionally) 1X samples ``{sensor: amplitude}`` every period on [t_from, t_to)."""
        n = int(round((t_to - t_from) / period_s))
        for i in range(n):
            t = t_from + i * period_s
            self.speed(t, speed_rpm)
            for sensor, amp in (amplitudes or {}).items():
                self.accel(t + 0.001, sensor, amp)

    def of(self, rule, state=None):
        return [a for a in self.alerts if a.rule == rule and (state is None or a.state == state)]
