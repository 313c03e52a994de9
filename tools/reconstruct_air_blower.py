"""Reconstruct the paper's air-blower shaft geometry (its Fig. 2 dimensions are not in the text).

The masses, inertias, bearings and speeds are the paper's; the shaft is a plausible stepped steel
shaft (90 mm bearing journals for the 30218 bore, a thicker body between the bearings, an 80 mm
pulley seat). Two lengths, the bearing span and the pulley overhang, are fitted so that the model's
first two lateral critical speeds are the paper's TMM values 2167 and 4819 rpm, then rounded to
the millimetre. Run ``python tools/reconstruct_air_blower.py`` to print the fit; the shipped file
``model/rotors/air_blower.toml`` holds its result.
"""

from __future__ import annotations

import sys

import numpy as np
from scipy.optimize import least_squares

import model
from model.rotor import build_rotor
from model.rotor_file import load_rotor_file, parse_rotor_file

PAPER_CRITICALS_RPM = np.array([2167.0, 4819.0])


def geometry(span_m: float, overhang_m: float, base: dict) -> dict:
    """Rotor-file dict with the segment lengths set from the bearing span and the pulley overhang."""
    data = {k: v for k, v in base.items()}
    seg = [dict(s) for s in base["segment"]]
    x_nde = next(b["position"] for b in base["bearing"] if b["name"] == "NDE")
    journal = 0.040  # half bearing width + shoulder either side of a bearing centre [m]
    seg[0]["length"] = x_nde + journal
    body = span_m - 2 * journal
    seg[1]["length"] = body / 2
    seg[2]["length"] = body / 2
    seg[3]["length"] = 2 * journal
    seg[4]["length"] = overhang_m - journal
    data["segment"] = seg
    x_de = x_nde + span_m
    data["disk"] = [dict(d) for d in base["disk"]]
    for d in data["disk"]:
        d["position"] = x_nde + span_m / 2 if d["name"] == "impeller" else x_de + overhang_m
    data["bearing"] = [dict(b, position=(x_nde if b["name"] == "NDE" else x_de)) for b in base["bearing"]]
    data["sensor"] = [dict(s, position=(x_nde if s["name"].startswith("NDE") else x_de)) for s in base["sensor"]]
    data["load"] = [dict(ld, position=x_de + overhang_m) for ld in base.get("load", [])]
    return data


def fit(base: dict):
    def residual(p):
        rotor = build_rotor(parse_rotor_file(geometry(p[0], p[1], base)))
        nc = model.critical_speeds_rpm(rotor, (100.0, 9000.0), n=2)
        return nc / PAPER_CRITICALS_RPM - 1.0 if nc.size == 2 else np.array([1.0, 1.0])

    sol = least_squares(residual, x0=[0.9, 0.3], bounds=([0.3, 0.1], [2.5, 1.0]))
    span, over = np.round(sol.x, 3)
    rotor = build_rotor(parse_rotor_file(geometry(span, over, base)))
    return span, over, model.critical_speeds_rpm(rotor, (100.0, 9000.0), n=2)


if __name__ == "__main__":
    import tomllib

    path = sys.argv[1] if len(sys.argv) > 1 else "model/rotors/air_blower.toml"
    with open(path, "rb") as fh:
        base = tomllib.load(fh)
    span, over, nc = fit(base)
    print(f"bearing span {span:.3f} m, pulley overhang {over:.3f} m -> critical speeds {np.round(nc, 1)} rpm "
          f"({np.round(100 * (nc / PAPER_CRITICALS_RPM - 1), 2)} % from the paper)")
    print("segment lengths:", [round(s["length"], 3) for s in geometry(span, over, base)["segment"]])
