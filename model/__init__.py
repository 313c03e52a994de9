"""Transfer-matrix rotor model of an air blower on tapered roller bearings.

``import model`` loads numerics only: no zenoh, rerun, mcap or matplotlib. The names below are
loaded on first use (PEP 562 module ``__getattr__``): ``model.clikit``, the argument layer every
console script starts with, is a subpackage, and importing it must not pay for numpy and the
pydantic rotor-file schema (about 0.6 s of CPU) when a command only prints its help or refuses a
bad flag.
"""

from __future__ import annotations

import importlib

#: exported name -> the submodule that defines it
_EXPORTS = {
    "critical_speeds_rad_s": "critical_speeds", "critical_speeds_rpm": "critical_speeds", "mode_shapes": "critical_speeds",
    "BearingModelError": "errors", "ResponseMapError": "errors", "RotorFileError": "errors",
    "compute_response_map": "response", "station_response": "response",
    "ResponseMap": "response_map",
    "Rotor": "rotor", "build_rotor": "rotor", "load_rotor": "rotor",
    "load_rotor_file": "rotor_file", "parse_rotor_file": "rotor_file",
    "rad_s_to_rpm": "units", "rpm_to_rad_s": "units",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    try:
        module = _EXPORTS[name]
    except KeyError:
        raise AttributeError(f"module 'model' has no attribute {name!r}") from None
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value   # later look-ups are ordinary module attributes
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
