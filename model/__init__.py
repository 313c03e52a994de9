"""Transfer-matrix rotor model of an air blower on tapered roller bearings.

``import model`` loads numerics only: no zenoh, rerun, mcap or matplotlib.
"""

from .critical_speeds import critical_speeds_rad_s, critical_speeds_rpm, mode_shapes
from .errors import BearingModelError, ResponseMapError, RotorFileError
from .response import compute_response_map, station_response
from .response_map import ResponseMap
from .rotor import Rotor, build_rotor, load_rotor
from .rotor_file import load_rotor_file, parse_rotor_file
from .units import rad_s_to_rpm, rpm_to_rad_s

__all__ = [
    "BearingModelError",
    "ResponseMap",
    "ResponseMapError",
    "Rotor",
    "RotorFileError",
    "build_rotor",
    "compute_response_map",
    "critical_speeds_rad_s",
    "critical_speeds_rpm",
    "load_rotor",
    "load_rotor_file",
    "mode_shapes",
    "parse_rotor_file",
    "rad_s_to_rpm",
    "rpm_to_rad_s",
    "station_response",
]
