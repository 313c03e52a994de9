"""Calibration benchmark: the issue's figure (issue 11, "Figures").

A simulated run-up 0 -> 6000 rpm at 100 rpm/s with 2 % amplitude and 2 deg phase noise, from a true
rotor with both bearings' stiffness x 0.7, disk damping x 2, unbalance 3 x the G6.3 permissible on
the impeller at 120 deg and 1 x on the pulley at 250 deg (``blower-replay simulate --truth``), then
``blower-model calibrate`` with its default parameters. Prints the recovered values against the
truth with the issue's tolerances (unbalance 5 %, 5 deg; critical speeds 0.5 %; 1X at 6000 rpm 3 %)
and the command's wall time (< 30 s) with its model evaluations; the ratio of the fit's time to one
model evaluation (influence coefficients at every logged speed, measured in this process) is the
figure to compare across machines.

Run: ``python bench/bench_calibrate.py``.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from _timing import best

from model import load_rotor
from model.critical_speeds import critical_speeds_rpm
from model.influence import influence_coefficients
from model.parameters import Parameter, parameter_value, with_parameters
from model.response import plane_mass_shares_kg
from monitor.log_phasors import read_log_phasors

REPO = Path(__file__).resolve().parents[1]
ROTOR = REPO / "model" / "rotors" / "air_blower.toml"
BIN = Path(sys.executable).parent
TRUTH = ["bearing_stiffness_factor=0.7", "disk_damping_factor=2", "unbalance_ratio.impeller=3",
         "unbalance_deg.impeller=120", "unbalance_ratio.pulley=1", "unbalance_deg.pulley=250"]
W_RAD_S = 6000 * math.pi / 30
#: the truth's heavy spots: 3 x and 1 x each plane's G6.3 permissible on its static mass share (replay.truth)
_SHARES_KG = dict(zip(("impeller", "pulley"), plane_mass_shares_kg(load_rotor(ROTOR))))
TRUE_U = {"impeller": (3 * 6.3e-3 * _SHARES_KG["impeller"] / W_RAD_S, 120.0),
          "pulley": (6.3e-3 * _SHARES_KG["pulley"] / W_RAD_S, 250.0)}


def _run(*args) -> subprocess.CompletedProcess:
    env = dict(os.environ, PATH=f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}")
    return subprocess.run([str(a) for a in args], capture_output=True, text=True, env=env, check=True, timeout=600)


def main() -> None:
    rotor = load_rotor(ROTOR)
    params = [Parameter("bearing", b.name, "radial_stiffness") for b in rotor.bearings] + \
             [Parameter("disk", d, "damping") for d in rotor.disk_stations]
    factors = [0.7] * len(rotor.bearings) + [2.0] * len(rotor.disk_stations)
    truth = with_parameters(rotor, params, [parameter_value(rotor, p) * f for p, f in zip(params, factors)])
    u_true = np.array([TRUE_U[p.name][0] * np.exp(1j * np.deg2rad(TRUE_U[p.name][1])) for p in rotor.balancing_planes])
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "run-up.mcap"
        _run(BIN / "blower-replay", "simulate", ROTOR, "--scenario", "ramp-up", "--set", "rate_rpm_per_s=100",
             *[a for k in TRUTH for a in ("--truth", k)], "--amplitude-noise-pct", "2", "--phase-noise-deg", "2",
             "-o", log)
        speeds = np.unique(read_log_phasors(log).speed_rpm)
        started = time.perf_counter()
        proc = _run(BIN / "blower-model", "calibrate", ROTOR, log, "-o", Path(tmp) / "cal.toml", "--json")
        wall_s = time.perf_counter() - started
        report = json.loads(proc.stdout)
        calibrated = load_rotor(Path(tmp) / "cal.toml")
    one_eval_s = best(lambda: influence_coefficients(rotor, speeds), 5)

    print(f"calibrate: {wall_s:.1f} s wall (limit 30 s), fit {report['elapsed_s']:.2f} s, "
          f"{report['model_evaluations']} model evaluations, {report['readings']} readings")
    print(f"one model evaluation ({speeds.size} speeds, all planes): {one_eval_s * 1e3:.1f} ms; "
          f"fit / evaluation = {report['elapsed_s'] / one_eval_s:.0f}")
    for p in report["parameters"]:
        shown = "held" if p["held"] else f"{p['fitted']:.4g} +/- {p['std_error']:.2g}"
        print(f"  {p['name']:<30} model {p['initial']:.4g} -> {shown}")
    for plane in report["unbalance"]:
        u, a = TRUE_U[plane["name"]]
        da = (plane["angle_deg"] - a + 180) % 360 - 180
        print(f"  unbalance {plane['name']:<9} {plane['unbalance_kg_m'] * 1e6:7.0f} g mm (truth {u * 1e6:.0f}, "
              f"{100 * (plane['unbalance_kg_m'] / u - 1):+.2f} %, limit 5 %), angle {plane['angle_deg']:.2f} deg "
              f"(truth {a:.0f}, {da:+.2f} deg, limit 5 deg)")
    nc_true = critical_speeds_rpm(truth)
    names = [s.name for s in rotor.sensors]
    cs = report["critical_speeds_rpm"]
    for k, (c, t) in enumerate(zip(cs["calibrated"], nc_true)):
        m, sensor = cs["measured"][k], cs["measured_at_sensor"][k]
        line = (f"  Nc{k + 1}: calibrated {c:.1f} rpm, truth {t:.1f} rpm ({100 * (c / t - 1):+.3f} %, limit 0.5 %); "
                f"model {cs['model'][k]:.1f}")
        if m:   # the measured (damped) displacement peak against the truth's own, noise-free, at that sensor
            grid = np.arange(0.85 * t, 1.15 * t)
            reading = influence_coefficients(truth, grid).coefficients[names.index(sensor)].T @ u_true
            peak = grid[np.argmax(np.abs(reading) / grid**2)]
            line += f"; measured peak {m:.0f} rpm at {sensor} (truth's peak there {peak:.0f} rpm)"
        print(line)
    at = influence_coefficients(calibrated, [6000.0]).coefficients[:, :, 0] @ \
        np.array([calibrated.stations.unbalance_kg_m[p.station] for p in calibrated.balancing_planes])
    want = influence_coefficients(truth, [6000.0]).coefficients[:, :, 0] @ u_true
    for s, a, w in zip(rotor.sensors, at, want):
        print(f"  1X at 6000 rpm, {s.name}: {abs(a):.4f} m/s^2 vs truth {abs(w):.4f} "
              f"({100 * (abs(a) / abs(w) - 1):+.2f} %, limit 3 %; complex {100 * abs(a - w) / abs(w):.2f} %)")
    print(f"  residual {report['residual']['before']:.3f} -> {report['residual']['after']:.3f}; "
          f"warnings: {report['warnings']}")


if __name__ == "__main__":
    main()
