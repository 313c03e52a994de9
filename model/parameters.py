"""Named physical parameters of a built rotor, read and set on its station arrays.

A parameter is ``TABLE:NAME:KEY`` as the rotor file names it (``rotor-format.md``): a bearing's
``radial_stiffness`` k_t [N/m], ``bending_stiffness`` k_r [N m/rad], ``damping`` C [N s/m], its
pedestal's ``support_stiffness`` [N/m], ``support_damping`` [N s/m], ``support_mass`` [kg], or a
disk's external ``damping`` [N s/m]. Calibration fits them (``model.calibrate``); the simulated
plant scales them to make a "true" machine that is not the model (``replay.truth``).

Values are read from the built :class:`~model.rotor.Rotor` (for a tapered-roller bearing: what the
bearing model computed at the working speed) and set by changing the station arrays by the
difference, so a station shared by a disk and a bearing keeps the other's contribution
(``model.rotor``: ``C = disk damping + bearing damping`` at a station, ``k_t`` summed likewise).
A speed-dependent tapered-roller bearing (``speed_dependent_bearings = true``) keeps the shape of
its table: its ``k_t`` (or ``C``) row is scaled by new / old.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .rotor import Rotor

#: Keys a parameter may name, per table, with their units.
BEARING_KEYS = {"radial_stiffness": "N/m", "bending_stiffness": "N m/rad", "damping": "N s/m",
                "support_stiffness": "N/m", "support_damping": "N s/m", "support_mass": "kg"}
DISK_KEYS = {"damping": "N s/m"}
_PEDESTAL_FIELDS = {"support_stiffness": "stiffness_n_m", "support_damping": "damping_n_s_m",
                    "support_mass": "mass_kg"}


@dataclass(frozen=True)
class Parameter:
    """One named parameter: ``table`` ("bearing" or "disk"), the entry's ``name``, its ``key``."""

    table: str
    name: str
    key: str

    @property
    def label(self) -> str:
        return f"{self.table}:{self.name}:{self.key}"

    @property
    def unit(self) -> str:
        return (BEARING_KEYS if self.table == "bearing" else DISK_KEYS)[self.key]


def parse_parameter(text: str, rotor: Rotor) -> Parameter:
    """``"bearing:NDE:radial_stiffness"`` -> :class:`Parameter`; ValueError naming what is unknown."""
    parts = text.split(":")
    if len(parts) != 3:
        raise ValueError(f"--fit {text!r}: expected TABLE:NAME:KEY, e.g. bearing:{rotor.bearings[0].name}:radial_stiffness")
    table, name, key = parts
    tables = {"bearing": ([b.name for b in rotor.bearings], BEARING_KEYS), "disk": (list(rotor.disk_stations), DISK_KEYS)}
    if table not in tables:
        raise ValueError(f"--fit {text!r}: unknown table {table!r}; fittable tables: bearing, disk")
    names, keys = tables[table]
    if name not in names:
        raise ValueError(f"--fit {text!r}: no {table} named {name!r} in {rotor.source} (known: {', '.join(names) or 'none'})")
    if key not in keys:
        raise ValueError(f"--fit {text!r}: a {table} has no fittable key {key!r} (keys: {', '.join(keys)})")
    parameter = Parameter(table, name, key)
    if key.startswith("support_") and _pedestal_index(rotor, parameter) is None:
        raise ValueError(f"--fit {text!r}: bearing {name!r} has no pedestal (support_stiffness) in {rotor.source}")
    return parameter


def default_parameters(rotor: Rotor) -> list[Parameter]:
    """Every bearing's ``radial_stiffness`` and ``damping``, its pedestal's stiffness, damping and
    mass where it has one, and every disk's ``damping``: the uncertain parameters of a rotor model
    (its geometry and masses are drawings and weights; its supports and damping are estimates)."""
    out = []
    for b in rotor.bearings:
        out += [Parameter("bearing", b.name, "radial_stiffness"), Parameter("bearing", b.name, "damping")]
        if has_pedestal(rotor, b.name):
            out += [Parameter("bearing", b.name, k) for k in ("support_stiffness", "support_damping", "support_mass")]
    out += [Parameter("disk", name, "damping") for name in rotor.disk_stations]
    return out


def _bearing(rotor: Rotor, name: str):
    return next(b for b in rotor.bearings if b.name == name)


def _station(rotor: Rotor, p: Parameter) -> int:
    if p.table == "disk":
        return int(rotor.disk_stations[p.name])
    return int(np.argmin(np.abs(rotor.stations.position_m - _bearing(rotor, p.name).position_m)))


def has_pedestal(rotor: Rotor, bearing: str) -> bool:
    """True when bearing ``bearing`` sits on a pedestal (``support_stiffness`` given)."""
    return _pedestal_index(rotor, Parameter("bearing", bearing, "support_stiffness")) is not None


def _pedestal_index(rotor: Rotor, p: Parameter) -> int | None:
    ped = rotor.stations.pedestals
    if ped is None:
        return None
    hits = np.nonzero(ped.stations == _station(rotor, p))[0]
    return int(hits[0]) if hits.size else None


def parameter_value(rotor: Rotor, p: Parameter) -> float:
    """The value of ``p`` in ``rotor`` [its unit]."""
    if p.key.startswith("support_"):
        return float(getattr(rotor.stations.pedestals, _PEDESTAL_FIELDS[p.key])[_pedestal_index(rotor, p)])
    if p.table == "disk":
        k = _station(rotor, p)
        bearing_c = sum(b.damping_n_s_m for b in rotor.bearings if _station(rotor, Parameter("bearing", b.name, "damping")) == k)
        return float(rotor.stations.c_n_s_m[k] - bearing_c)
    b = _bearing(rotor, p.name)
    return float({"radial_stiffness": b.radial_stiffness_n_m, "bending_stiffness": b.bending_stiffness_n_m_rad,
                  "damping": b.damping_n_s_m}[p.key])


def with_parameters(rotor: Rotor, parameters, values) -> Rotor:
    """A copy of ``rotor`` with each parameter set to its value (module docstring: by difference)."""
    st = rotor.stations
    k_t, k_r, c = st.k_t_n_m.copy(), st.k_r_n_m_rad.copy(), st.c_n_s_m.copy()
    ped = st.pedestals
    ped_arrays = {f: getattr(ped, f).copy() for f in _PEDESTAL_FIELDS.values()} if ped is not None else {}
    table = st.speed_dependence
    tab_k, tab_c = (table.k_t_n_m.copy(), table.c_n_s_m.copy()) if table is not None else (None, None)
    bearings = {b.name: b for b in rotor.bearings}
    for p, new in zip(parameters, np.asarray(values, dtype=float)):
        old = parameter_value(rotor, p)
        k = _station(rotor, p)
        if p.key.startswith("support_"):
            ped_arrays[_PEDESTAL_FIELDS[p.key]][_pedestal_index(rotor, p)] = new
            continue
        target = {"radial_stiffness": k_t, "bending_stiffness": k_r, "damping": c}[p.key]
        target[k] += new - old
        if p.table == "bearing":
            field = {"radial_stiffness": "radial_stiffness_n_m", "bending_stiffness": "bending_stiffness_n_m_rad",
                     "damping": "damping_n_s_m"}[p.key]
            bearings[p.name] = replace(bearings[p.name], **{field: float(new)})
        if table is not None and p.key in ("radial_stiffness", "damping") and k in table.stations:
            row = int(np.nonzero(table.stations == k)[0][0])
            tab = tab_k if p.key == "radial_stiffness" else tab_c
            tab[row] *= new / old if old else 1.0
    stations = replace(st, k_t_n_m=k_t, k_r_n_m_rad=k_r, c_n_s_m=c,
                       pedestals=replace(ped, **ped_arrays) if ped is not None else None,
                       speed_dependence=replace(table, k_t_n_m=tab_k, c_n_s_m=tab_c) if table is not None else None)
    return replace(rotor, stations=stations, bearings=tuple(bearings[b.name] for b in rotor.bearings))


def with_unbalance(rotor: Rotor, stations, unbalance_kg_m) -> Rotor:
    """A copy of ``rotor`` whose only unbalance is ``unbalance_kg_m`` (complex ``m e exp(i angle)``
    [kg m], angle from the keyphasor notch in the direction of rotation) at ``stations``."""
    u = np.zeros(rotor.stations.n_stations, dtype=complex)
    np.add.at(u, np.asarray(stations, dtype=int), np.asarray(unbalance_kg_m, dtype=complex))
    return replace(rotor, stations=replace(rotor.stations, unbalance_kg_m=u))
