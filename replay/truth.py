"""The "true" machine of a simulated plant: a rotor that is not the monitor's model.

Identification (``blower-model balance``, ``blower-model calibrate``) is only tested when the plant
differs from the model in known ways. The truth is either another rotor file (``--true-rotor``) or
the monitor's rotor with knobs (``--truth KEY=VALUE``):

- ``bearing_stiffness_factor``, ``bearing_damping_factor``: every bearing's ``k_t`` [N/m] and ``C``
  [N s/m] times the factor (``model.parameters``: a tapered-roller bearing's computed values);
- ``support_stiffness_factor``, ``support_damping_factor``: every pedestal's likewise;
- ``disk_damping_factor``: every disk's external damping [N s/m] times the factor;
- ``unbalance_ratio.PLANE`` and ``unbalance_deg.PLANE``: the unbalance at a plane as a multiple of
  the plane's ISO 21940-11 permissible unbalance ``U_per = G m_p / W`` at the working speed, ``m_p``
  the plane's static mass share (``model.response.plane_mass_shares_kg``: the same permissible that
  ``blower-model balance`` and the live estimate report, so 3 x here reads 3 x there; on the
  reference blower 380.8 kg and 193.0 kg, 3818 and 1935 g mm at G6.3, where ``standards.md``'s
  example of the disks alone gives 2652 and 1594 g mm), and its angle [deg] from the keyphasor
  notch in the direction of rotation (``interfaces.md`` "Phase");
  planes are the rotor's balancing planes (``[[balancing_plane]]`` or every disk).
  Given for any plane, the truth's unbalance is exactly the planes given (the others balanced).

Pure functions; the command line parses ``--truth`` pairs with :func:`parse_truth`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from model.parameters import Parameter, has_pedestal, parameter_value, with_parameters, with_unbalance
from model.rotor import Rotor
from model.balance import permissible_unbalance_kg_m
from model.response import plane_mass_shares_kg

#: Factor knobs: name -> (table, key) of the parameters they scale.
FACTOR_KNOBS = {
    "bearing_stiffness_factor": ("bearing", "radial_stiffness"),
    "bearing_damping_factor": ("bearing", "damping"),
    "support_stiffness_factor": ("bearing", "support_stiffness"),
    "support_damping_factor": ("bearing", "support_damping"),
    "disk_damping_factor": ("disk", "damping"),
}
#: A factor knob scales a support or a damping by at most this much either way: a machine 100 times
#: stiffer or softer than its model is a different machine, not a calibration case.
MAX_FACTOR = 100.0
#: Largest scripted unbalance, a multiple of the plane's permissible (as ``MAX_UNBALANCE_RATIO`` of
#: the scenarios: G630 on a fan).
MAX_PLANE_UNBALANCE_RATIO = 100.0


@dataclass(frozen=True)
class TruthSpec:
    """Knobs of the true machine: factors by knob name, unbalance per plane as (ratio, angle_deg)."""

    factors: dict[str, float] = field(default_factory=dict)
    unbalance: dict[str, tuple[float, float]] = field(default_factory=dict)

    @property
    def empty(self) -> bool:
        return not self.factors and not self.unbalance


def _number(pair: str, text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"--truth {pair!r}: {text!r} is not a number") from None
    if not math.isfinite(value):
        raise ValueError(f"--truth {pair!r}: not a finite number")
    return value


def parse_truth(pairs, planes) -> TruthSpec:
    """``["bearing_stiffness_factor=0.7", "unbalance_ratio.impeller=3", "unbalance_deg.impeller=120"]``
    -> :class:`TruthSpec`; ValueError naming the pair for an unknown knob, plane or a value out of range."""
    factors: dict[str, float] = {}
    ratios: dict[str, float] = {}
    angles: dict[str, float] = {}
    known = ", ".join(list(FACTOR_KNOBS) + ["unbalance_ratio.PLANE", "unbalance_deg.PLANE"])
    for pair in pairs:
        key, sep, text = (part.strip() for part in pair.partition("="))
        if not sep or not key:
            raise ValueError(f"--truth {pair!r}: expected KEY=VALUE; keys: {known}")
        value = _number(pair, text)
        head, dot, plane = key.partition(".")
        if key in FACTOR_KNOBS:
            if not 1.0 / MAX_FACTOR <= value <= MAX_FACTOR:
                raise ValueError(f"--truth {pair!r}: a factor must be within {1 / MAX_FACTOR:g} .. {MAX_FACTOR:g}")
            factors[key] = value
        elif dot and head in ("unbalance_ratio", "unbalance_deg"):
            if plane not in planes:
                raise ValueError(f"--truth {pair!r}: no balancing plane {plane!r} (planes: {', '.join(planes)})")
            if head == "unbalance_ratio":
                if not 0.0 <= value <= MAX_PLANE_UNBALANCE_RATIO:
                    raise ValueError(f"--truth {pair!r}: the ratio to the permissible unbalance must be within "
                                     f"0 .. {MAX_PLANE_UNBALANCE_RATIO:g}")
                ratios[plane] = value
            else:
                if not -360.0 <= value <= 360.0:
                    raise ValueError(f"--truth {pair!r}: an angle within -360 .. 360 deg")
                angles[plane] = value
        else:
            raise ValueError(f"--truth {pair!r}: unknown key {key!r}; keys: {known}")
    orphans = sorted(set(angles) - set(ratios))
    if orphans:
        raise ValueError(f"--truth unbalance_deg.{orphans[0]}: give unbalance_ratio.{orphans[0]} as well")
    return TruthSpec(factors, {p: (ratios[p], angles.get(p, 0.0)) for p in ratios})


def true_rotor(rotor: Rotor, spec: TruthSpec, balance_grade_mm_s: float) -> Rotor:
    """``rotor`` with the factors and the unbalance of ``spec`` (module docstring)."""
    params, values = [], []
    for knob, factor in spec.factors.items():
        table, key = FACTOR_KNOBS[knob]
        names = list(rotor.disk_stations) if table == "disk" else [b.name for b in rotor.bearings]
        for name in names:
            if key.startswith("support_") and not has_pedestal(rotor, name):
                continue                      # a bearing on the rigid foundation has no support to scale
            p = Parameter(table, name, key)
            params.append(p)
            values.append(parameter_value(rotor, p) * factor)
    out = with_parameters(rotor, params, values) if params else rotor
    if spec.unbalance:
        planes = rotor.balancing_planes
        index = {p.name: j for j, p in enumerate(planes)}
        shares_kg = plane_mass_shares_kg(rotor, planes)
        stations, u = [], []
        for name, (ratio, angle) in spec.unbalance.items():
            plane = planes[index[name]]
            stations.append(plane.station)
            u_per = permissible_unbalance_kg_m(balance_grade_mm_s, shares_kg[index[name]], rotor.working_speed_rpm)
            u.append(ratio * float(u_per) * np.exp(1j * np.deg2rad(angle)))
        out = with_unbalance(out, stations, u)
    return out


def describe_truth(spec: TruthSpec, source: str | None) -> dict:
    """The truth as JSON-ready metadata: what the plant was, so a test can compare against it."""
    return {"true_rotor": source or "", "factors": dict(spec.factors),
            "unbalance": {p: {"ratio_to_permissible": r, "angle_deg": a} for p, (r, a) in spec.unbalance.items()}}
