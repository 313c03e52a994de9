"""``blower-model``: critical speeds, response maps, mode shapes, bearings, reports, and the model service.

Command-line contract: ``shared/design/rotor-format.md`` and ``interfaces.md``. Speeds in rpm;
amplitudes 0-peak.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import sys

from .clikit import (Parser, UsageError, add_logging_args, check_output_dir, output_file_arg, positive_int, positive_number, run_cli,
                     setup_logging)
from .reading_args import add_balance_arguments

# Numerics (numpy, the pydantic rotor-file schema, the TMM) are imported by the command that runs:
# the parser, ``--help`` and a refused flag need none of them (about 0.7 s of CPU per start-up).

log = logging.getLogger("blower-model")


def parse_speeds(text: str):
    """``START:STOP:STEP`` [rpm] -> the inclusive grid START, START+STEP, ..., <= STOP (numpy array)."""
    parts = text.split(":")
    try:
        start, stop, step = (float(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--speeds {text!r}: expected START:STOP:STEP in rpm, e.g. 0:8000:10") from None
    if not (all(map(math.isfinite, (start, stop, step))) and step > 0 and stop >= start >= 0):
        raise argparse.ArgumentTypeError(f"--speeds {text!r}: need 0 <= START <= STOP and STEP > 0")
    n = math.floor((stop - start) / step + 1e-9) + 1
    from .response import MAX_MAP_POINTS

    if n > MAX_MAP_POINTS:  # checked before the grid exists: its size is the user's to choose
        raise argparse.ArgumentTypeError(f"--speeds {text!r} gives {n} speeds; at most {MAX_MAP_POINTS}: use a larger STEP")
    if n < 2:
        raise argparse.ArgumentTypeError(f"--speeds {text!r} gives one speed; need START <= STOP spanning at least one STEP")
    import numpy as np

    return start + step * np.arange(n)


def _print_json(obj) -> None:
    json.dump(obj, sys.stdout, indent=None, separators=(",", ":"))
    sys.stdout.write("\n")


def cmd_critical_speeds(args) -> int:
    from .critical_speeds import critical_speeds_rpm
    from .response import response_model, two_plane_map_criticals
    from .rotor import load_rotor

    rotor = load_rotor(args.rotor, two_plane=True)  # anisotropic: the two-plane synchronous criticals
    two_plane = response_model(rotor)
    if two_plane is None:
        rpm, whirl = critical_speeds_rpm(rotor, n=args.count).tolist(), None
        note = "undamped lateral critical speeds (paper Eq. 16)"
    else:
        found = two_plane_map_criticals(rotor, two_plane)[:args.count]
        rpm, whirl = [c.speed_rpm for c in found], [c.whirl for c in found]
        note = ("undamped synchronous critical speeds of the two-plane model (anisotropic supports: split pairs, "
                "forward and backward; the response map's list)")
    if args.json:
        out = {"asset": rotor.name, "critical_speeds_rpm": rpm, "speed_range_rpm": list(rotor.speed_range_rpm), "note": note}
        if whirl is not None:
            out["whirl"] = whirl
        _print_json(out)
    else:
        for i, nc in enumerate(rpm, 1):
            print(f"critical speed {i}: {nc:9.1f} rpm" + ("" if whirl is None else f"  {whirl[i - 1]}"))
    return 0


def cmd_map(args) -> int:
    import numpy as np

    from .phase import QUANTITY_UNITS, phase_lag_deg
    from .response import compute_response_map, response_model
    from .rotor import load_rotor

    rotor = load_rotor(args.rotor, two_plane=True)  # anisotropic or cross-coupled: the two-plane map
    if args.orbits and not args.json:
        raise UsageError("--orbits is printed with --json only")
    if args.json:
        speeds = args.speeds if args.speeds is not None else parse_speeds(f"{rotor.speed_range_rpm[0]}:{rotor.speed_range_rpm[1]}:10")
        rmap = compute_response_map(rotor, speeds)
        sensors = {}
        for s in rotor.sensors:
            phasor = rmap.sensor_phasor(s.name)
            sensors[s.name] = {"amplitude": np.abs(phasor).tolist(), "phase_deg": phase_lag_deg(phasor).tolist(),
                               "unit": QUANTITY_UNITS[s.quantity], "quantity": s.quantity, "position_m": s.position_m,
                               "angle_deg": s.angle_deg, "location": s.location}
        out = {"asset": rotor.name, "speed_rpm": speeds.tolist(), "sensors": sensors,
               "critical_speeds_rpm": rmap.critical_speeds_rpm.tolist(),
               "amplitude_convention": "0-peak", "unbalance_kg_m": rotor.reference_unbalance_kg_m,
               "phase_convention": "lag behind the keyphasor [deg, 0..360), in each sensor's own quantity",
               "model": "single-plane" if response_model(rotor) is None else "two-plane"}
        if args.orbits:
            out["orbits"] = orbits_json(rotor, speeds)
        _print_json(out)
        return 0
    if args.output is None:
        raise UsageError("give -o MAP.npz (a response-map file) or --json (print the response)")
    rmap = compute_response_map(rotor, args.speeds)
    path = rmap.save(args.output)
    print(f"{path}: response map of {rotor.name!r}, {rmap.speed_rpm.size} speeds, sensors {', '.join(rmap.sensor_names)}, "
          f"hash {rmap.content_hash}")
    return 0


def orbits_json(rotor, speed_rpm) -> dict:
    """Every station's orbit for the reference unbalance at ``speed_rpm`` (``model.response.station_orbits``,
    the map's model): per station (rows) and speed (columns) the semi-major and semi-minor axis [m,
    0-peak], the major axis's tilt from x (0 deg, the keyphasor probe) towards y (90 deg, direction of
    rotation) [deg], and the whirl (forward, backward, linear)."""
    from .response import response_model, station_orbits

    orbits = station_orbits(rotor, speed_rpm, response_model(rotor))
    return {"position_m": rotor.stations.position_m.tolist(), "major_m": orbits.major_m.tolist(),
            "minor_m": orbits.minor_m.tolist(), "tilt_deg": orbits.tilt_deg.tolist(), "whirl": orbits.whirl.tolist(),
            "convention": "semi-axes 0-peak [m]; tilt of the major axis from x (0 deg) towards y (90 deg) [deg]"}


def cmd_modes(args) -> int:
    from .critical_speeds import mode_shapes
    from .response import response_model
    from .rotor import load_rotor

    rotor = load_rotor(args.rotor, two_plane=True)  # anisotropic: the two-plane model's modes
    two_plane = response_model(rotor)  # the model critical-speeds takes (cross-coupled: refused there too)
    if two_plane is not None:
        from .two_plane_modes import CONVENTION, NORMALIZATION, format_modes, two_plane_mode_shapes

        modes = two_plane_mode_shapes(rotor, two_plane)
        if args.json:
            _print_json({"asset": rotor.name, "modes": modes, "normalization": NORMALIZATION, "convention": CONVENTION,
                         "model": "two-plane"})
        else:
            print(format_modes(modes))
        return 0
    out = [{"speed_rpm": m["speed_rpm"], "position_m": m["position_m"].tolist(), "y": m["y"].tolist(), "theta": m["theta"].tolist()}
           for m in mode_shapes(rotor)]
    if args.json:
        _print_json({"asset": rotor.name, "modes": out, "normalization": "max |Y| = 1", "model": "single-plane"})
    else:
        for i, m in enumerate(out, 1):
            print(f"mode {i} at {m['speed_rpm']:.1f} rpm")
            for x, y in zip(m["position_m"], m["y"]):
                print(f"  x = {x:7.3f} m   Y = {y:+.4f}")
    return 0


def cmd_campbell(args) -> int:
    import numpy as np

    from .lateral_tmm_campbell import MAX_CAMPBELL_MODES, MAX_CAMPBELL_SPEEDS, campbell, format_table
    from .rotor import load_rotor

    rotor = load_rotor(args.rotor, two_plane=True)
    speeds = args.speeds if args.speeds is not None else np.linspace(*rotor.speed_range_rpm, 101)
    if speeds.size > MAX_CAMPBELL_SPEEDS:
        raise UsageError(f"--speeds gives {speeds.size} speeds; a Campbell diagram takes at most {MAX_CAMPBELL_SPEEDS}: "
                         "use a larger STEP")
    if args.modes > MAX_CAMPBELL_MODES:
        raise UsageError(f"--modes {args.modes}: at most {MAX_CAMPBELL_MODES}")
    return _emit(args, campbell(rotor, speeds, args.modes), format_table)


def _emit(args, result: dict, format_table) -> int:
    """A command's result: one JSON object with ``--json``, else its table."""
    if args.json:
        _print_json(result)
    else:
        print(format_table(result))
    return 0


def cmd_stability(args) -> int:
    from .rotor import load_rotor
    from .stability import format_table, screening_json, stability_screening

    rotor = load_rotor(args.rotor, two_plane=True)
    station = None
    if args.disk is not None:
        if args.disk not in rotor.disk_stations:
            raise UsageError(f"--disk {args.disk!r}: {args.rotor} has no such [[disk]]; its disks are "
                             f"{', '.join(rotor.disk_stations) or 'none'}")
        station = rotor.disk_stations[args.disk]
    return _emit(args, screening_json(stability_screening(rotor, args.speed_rpm, station)), format_table)


def cmd_bearings(args) -> int:
    from .rotor import load_rotor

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
    from .report import write_rotor_report  # matplotlib only when a report is asked for

    out_dir = check_output_dir(args.output, "the report")
    for path in write_rotor_report(args.rotor, out_dir):
        print(path)
    return 0


def cmd_balance(args) -> int:
    from .balance_cli import format_table, run_balance  # reads MCAP logs: monitor.log_phasors

    return _emit(args, run_balance(args), format_table)


def cmd_serve(argv) -> int:
    from .serve import main as serve_main  # zenoh only in the service

    return serve_main(argv)


ROTOR_HELP = "rotor file (TOML, shared/design/rotor-format.md), e.g. model/rotors/air_blower.toml"


def build_parser() -> argparse.ArgumentParser:
    p = Parser(prog="blower-model", description=__doc__.splitlines()[0].replace("``", ""))
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def command(name: str, help_text: str, func, *, json_help: str | None = None) -> argparse.ArgumentParser:
        c = sub.add_parser(name, help=help_text, description=help_text)
        c.add_argument("rotor", metavar="ROTOR", help=ROTOR_HELP)
        if json_help:
            c.add_argument("--json", action="store_true", help=json_help)
        add_logging_args(c)
        c.set_defaults(func=func)
        return c

    c = command("critical-speeds", "undamped lateral critical speeds [rpm]", cmd_critical_speeds,
                json_help="print one JSON object (critical_speeds_rpm, speed_range_rpm) instead of lines")
    c.add_argument("-n", "--count", type=positive_int, default=None, metavar="N", help="report the first N (N >= 1)")
    m = command("map", "unbalance response map (0-peak)", cmd_map,
                json_help="print the sensors' amplitude and phase at --speeds as one JSON object")
    m.add_argument("-o", "--output", type=output_file_arg((".npz",), "response map"), metavar="MAP.npz",
                   help="write the map file (.npz, read by blower-monitor run --map)")
    m.add_argument("--speeds", type=parse_speeds, default=None, metavar="START:STOP:STEP",
                   help="speed grid [rpm], inclusive (default with --json: the rotor's speed range in 10 rpm steps)")
    m.add_argument("--orbits", action="store_true", help="with --json: every station's orbit ellipse at each speed "
                   "(major_m, minor_m, tilt_deg, whirl)")
    command("modes", "mode shapes at the critical speeds", cmd_modes,
            json_help="print positions, Y and theta of every mode as one JSON object (an anisotropic rotor's two-plane "
                      "modes add the X and Y phasors and the whirl per station)")
    cb = command("campbell", "Campbell diagram of the two-plane model: damped modes per speed, 1X crossings", cmd_campbell,
                 json_help="print one JSON object (speed_rpm, modes[], crossings_rpm)")
    cb.add_argument("--speeds", type=parse_speeds, default=None, metavar="START:STOP:STEP",
                    help="spin speeds [rpm], inclusive (default: the rotor's speed range, 101 speeds)")
    cb.add_argument("--modes", type=positive_int, default=8, metavar="N", help="modes per speed, lowest first (default 8)")
    sc = command("stability", "stability screening (API 684 Level I): log decrement of the first forward mode "
                 "against cross-coupled stiffness at the impeller", cmd_stability,
                 json_help="print one JSON object (first_forward_mode, onset_cross_coupling_n_m, curve)")
    sc.add_argument("--speed-rpm", type=positive_number, default=None, metavar="S",
                    help="spin speed [rpm] (default: the rotor's working speed)")
    sc.add_argument("--disk", default=None, metavar="NAME", help="the disk that takes the cross-coupling "
                    "(default: the heaviest, the impeller)")
    command("bearings", "bearing coefficients and their load case", cmd_bearings,
            json_help="print every bearing's coefficients and load case as one JSON object")
    r = command("report", "PNG plots and Markdown tables of the rotor", cmd_report)
    r.add_argument("-o", "--output", required=True, metavar="DIR", help="output directory (created if missing)")
    b = command("balance", "unbalance per balancing plane from a log's 1X phasors (least squares, ISO 21940-11)",
                cmd_balance, json_help="print one JSON object (planes, residual_rms_m_s2, speeds_used_rpm, ...)")
    add_balance_arguments(b)
    sub.add_parser("serve", help="serve response maps over Zenoh (see blower-model serve --help)", add_help=False)
    from .calibrate_cli import add_parser as add_calibrate  # calibrate (issue 11 item 4): its own module
    add_calibrate(sub, command)
    return p


def _main(argv: list[str]) -> int:
    if argv and argv[0] == "serve":
        return cmd_serve(argv[1:])
    args = build_parser().parse_args(argv)
    setup_logging(args.log_level)
    return args.func(args)


COMMANDS = ("critical-speeds", "map", "modes", "campbell", "stability", "bearings", "report", "balance", "serve", "calibrate")


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    return run_cli(f"blower-model {argv[0]}" if argv[:1] and argv[0] in COMMANDS else "blower-model", _main, argv)


if __name__ == "__main__":
    sys.exit(main())
