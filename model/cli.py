"""``blower-model``: critical speeds, response maps, mode shapes, bearings, reports, and the model service.

Command-line contract: ``shared/design/rotor-format.md`` and ``interfaces.md``. Speeds in rpm;
amplitudes 0-peak.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path

import numpy as np

from .critical_speeds import critical_speeds_rpm, mode_shapes
from .errors import BearingModelError, ResponseMapError, RotorFileError
from .response import MAX_MAP_POINTS, compute_response_map
from .rotor import build_rotor, load_rotor
from .rotor_file import load_rotor_file

log = logging.getLogger("blower-model")

SENSOR_UNITS = {"acceleration": "m/s^2 0-peak", "velocity": "m/s 0-peak", "displacement": "m 0-peak"}


def parse_speeds(text: str) -> np.ndarray:
    """``START:STOP:STEP`` [rpm] -> the inclusive grid START, START+STEP, ..., <= STOP."""
    parts = text.split(":")
    try:
        start, stop, step = (float(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--speeds {text!r}: expected START:STOP:STEP in rpm, e.g. 0:8000:10") from None
    if not (np.isfinite([start, stop, step]).all() and step > 0 and stop >= start >= 0):
        raise argparse.ArgumentTypeError(f"--speeds {text!r}: need 0 <= START <= STOP and STEP > 0")
    n = int(np.floor((stop - start) / step + 1e-9)) + 1
    if n > MAX_MAP_POINTS:  # checked before the grid exists: its size is the user's to choose
        raise argparse.ArgumentTypeError(f"--speeds {text!r} gives {n} speeds; at most {MAX_MAP_POINTS}: use a larger STEP")
    if n < 2:
        raise argparse.ArgumentTypeError(f"--speeds {text!r} gives one speed; need START <= STOP spanning at least one STEP")
    return start + step * np.arange(n)


def _print_json(obj) -> None:
    json.dump(obj, sys.stdout, indent=None, separators=(",", ":"))
    sys.stdout.write("\n")


def cmd_critical_speeds(args) -> int:
    rotor = load_rotor(args.rotor)
    rpm = critical_speeds_rpm(rotor, n=args.count)
    if args.json:
        _print_json({"asset": rotor.name, "critical_speeds_rpm": rpm.tolist(), "speed_range_rpm": list(rotor.speed_range_rpm),
                     "note": "undamped lateral critical speeds (paper Eq. 16)"})
    else:
        for i, nc in enumerate(rpm, 1):
            print(f"critical speed {i}: {nc:9.1f} rpm")
    return 0


def cmd_map(args) -> int:
    rotor = load_rotor(args.rotor)
    if args.json:
        speeds = args.speeds if args.speeds is not None else parse_speeds(f"{rotor.speed_range_rpm[0]}:{rotor.speed_range_rpm[1]}:10")
        rmap = compute_response_map(rotor, speeds)
        sensors = {}
        for s in rotor.sensors:
            phasor = rmap.sensor_phasor(s.name)
            sensors[s.name] = {"amplitude": np.abs(phasor).tolist(), "phase_deg": np.rad2deg(np.angle(phasor)).tolist(),
                               "unit": SENSOR_UNITS[s.quantity], "quantity": s.quantity, "position_m": s.position_m}
        _print_json({"asset": rotor.name, "speed_rpm": speeds.tolist(), "sensors": sensors,
                     "critical_speeds_rpm": rmap.critical_speeds_rpm.tolist(),
                     "amplitude_convention": "0-peak", "unbalance_kg_m": rotor.reference_unbalance_kg_m})
        return 0
    if args.output is None:
        raise SystemExit("blower-model map: give -o MAP (a .npz file) or --json")
    rmap = compute_response_map(rotor, args.speeds)
    path = rmap.save(args.output)
    print(f"{path}: response map of {rotor.name!r}, {rmap.speed_rpm.size} speeds, sensors {', '.join(rmap.sensor_names)}, "
          f"hash {rmap.content_hash}")
    return 0


def cmd_modes(args) -> int:
    rotor = load_rotor(args.rotor)
    modes = mode_shapes(rotor)
    out = [{"speed_rpm": m["speed_rpm"], "position_m": m["position_m"].tolist(), "y": m["y"].tolist(), "theta": m["theta"].tolist()}
           for m in modes]
    if args.json:
        _print_json({"asset": rotor.name, "modes": out, "normalization": "max |Y| = 1"})
    else:
        for i, m in enumerate(out, 1):
            print(f"mode {i} at {m['speed_rpm']:.1f} rpm")
            for x, y in zip(m["position_m"], m["y"]):
                print(f"  x = {x:7.3f} m   Y = {y:+.4f}")
    return 0


def cmd_bearings(args) -> int:
    rotor = load_rotor(args.rotor)
    rows = []
    for b in rotor.bearings:
        rows.append({"name": b.name, "position_m": b.position_m, "source": b.source, "radial_load_n": b.radial_load_n,
                     "radial_stiffness_n_m": b.radial_stiffness_n_m, "bending_stiffness_n_m_rad": b.bending_stiffness_n_m_rad,
                     "damping_n_s_m": b.damping_n_s_m, "details": b.details})
    if args.json:
        _print_json({"asset": rotor.name, "speed_rpm": rotor.working_speed_rpm, "bearings": rows})
    else:
        for r in rows:
            print(f"{r['name']:>6} ({r['source']}): k_t {r['radial_stiffness_n_m']:.3e} N/m, k_r {r['bending_stiffness_n_m_rad']:.3e} N m/rad, "
                  f"C {r['damping_n_s_m']:.3e} N s/m" + (f", load {r['radial_load_n']:.0f} N" if r["radial_load_n"] else ""))
    return 0


def cmd_report(args) -> int:
    from .report import write_report  # matplotlib only when a report is asked for

    rf = load_rotor_file(args.rotor)
    rotor = build_rotor(rf, source=str(args.rotor))
    def flipped(flag: str):
        rotor_table = rf.rotor.model_copy(update={flag: not getattr(rf.rotor, flag)})
        return build_rotor(rf.model_copy(update={"rotor": rotor_table}), source=str(args.rotor))

    # the same rotor with each modelling option the other way, so the report shows what it is worth
    variants = [("gyroscopic moments neglected (paper)" if rf.rotor.gyroscopic
                 else "with gyroscopic moments (J_d - J_p, synchronous forward whirl)", flipped("gyroscopic"))]
    if any(b.model == "tapered-roller" for b in rf.bearing):
        variants.append(("bearing coefficients frozen at the working speed" if rf.rotor.speed_dependent_bearings
                         else "speed-dependent bearing coefficients (Eq. 8 film term follows the speed)",
                         flipped("speed_dependent_bearings")))
    for path in write_report(rotor, Path(args.output), variants):
        print(path)
    return 0


def cmd_serve(argv) -> int:
    from .serve import main as serve_main  # zenoh only in the service

    return serve_main(argv)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="blower-model", description=__doc__.splitlines()[0])
    p.add_argument("-v", "--verbose", action="store_true")
    sub = p.add_subparsers(dest="command", required=True)
    c = sub.add_parser("critical-speeds", help="undamped lateral critical speeds [rpm]")
    c.add_argument("rotor")
    c.add_argument("--json", action="store_true")
    c.add_argument("-n", "--count", type=int, default=None, help="report the first N")
    c.set_defaults(func=cmd_critical_speeds)
    m = sub.add_parser("map", help="unbalance response map (0-peak)")
    m.add_argument("rotor")
    m.add_argument("-o", "--output", help="write the map file (.npz)")
    m.add_argument("--json", action="store_true", help="print the sensors' response as JSON")
    m.add_argument("--speeds", type=parse_speeds, default=None, help="START:STOP:STEP [rpm], inclusive")
    m.set_defaults(func=cmd_map)
    mo = sub.add_parser("modes", help="mode shapes at the critical speeds")
    mo.add_argument("rotor")
    mo.add_argument("--json", action="store_true")
    mo.set_defaults(func=cmd_modes)
    b = sub.add_parser("bearings", help="bearing coefficients and their load case")
    b.add_argument("rotor")
    b.add_argument("--json", action="store_true")
    b.set_defaults(func=cmd_bearings)
    r = sub.add_parser("report", help="PNG plots and tables")
    r.add_argument("rotor")
    r.add_argument("-o", "--output", required=True, help="output directory")
    r.set_defaults(func=cmd_report)
    sub.add_parser("serve", help="serve response maps over Zenoh (see blower-model serve --help)", add_help=False)
    return p


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] == "serve":
        return cmd_serve(argv[1:])
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    try:
        return args.func(args)
    except (RotorFileError, BearingModelError, ResponseMapError) as exc:
        print(f"blower-model: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
