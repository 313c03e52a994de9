"""Comparator rules, one module each; thresholds from ``monitor.config``; time only from arguments.

- ``critical_speed_proximity``: ``critical-speed-proximity`` and ``critical-speed-passage``
- ``excess_response``: ``excess-response``
- ``severity_zone``: ``severity-zone``
- ``sensor_fault``: ``sensor-fault``
- ``stale_data``: ``stale-data``
- ``unbalance_grade``: ``unbalance-grade`` (on the live unbalance estimate, ``monitor.unbalance_estimate``)
"""

from .critical_speed_proximity import CriticalSpeedProximity
from .excess_response import ExcessResponse, balance_grade_scale, permissible_unbalance_kg_m
from .sensor_fault import SensorFault
from .severity_zone import SeverityZone, velocity_mm_s_rms
from .stale_data import StaleData

RULE_NAMES = (
    "critical-speed-proximity",
    "critical-speed-passage",
    "excess-response",
    "severity-zone",
    "sensor-fault",
    "stale-data",
    "unbalance-grade",
)

__all__ = [
    "CriticalSpeedProximity", "ExcessResponse", "SensorFault", "SeverityZone", "StaleData",
    "balance_grade_scale", "permissible_unbalance_kg_m", "velocity_mm_s_rms", "RULE_NAMES",
]
