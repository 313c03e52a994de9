"""The work of ``blower-model calibrate`` (``model.calibrate_cli`` declares its arguments).

Reads the log's 1X phasors (``monitor.log_phasors``), checks that the log can identify what is
asked (phase present, a run-up or coast-down through the model's critical speeds, enough readings
in each half-power band), fits (``model.calibrate``) and writes the calibrated rotor file (the
original text with the fitted values, ``model.rotor_edit``) and a before/after Bode PNG. Every
output is computed and checked before the first byte is written, then each file is written to a
temporary name and renamed, so a failure leaves nothing half-written.
"""

from __future__ import annotations

import json
import logging
import math
import os
import sys
import tempfile
import tomllib
from pathlib import Path

import numpy as np

from .balance import (correction_weight, equivalent_grade_mm_s, heavy_spot_angle_deg, least_squares_unbalance,
                      permissible_unbalance_kg_m)
from .calibrate import (MIN_POINTS_PER_BAND, MIN_SPEED_FRACTION, FitResult, bin_readings, bode_curves, fit, fitted_rotor,
                        measured_resonances, model_resonances, points_in_bands, unbalance_std_kg_m)
from .clikit import UsageError, check_output_file
from .errors import RotorFileError
from .influence import influence_coefficients
from .parameters import Parameter, default_parameters, parameter_value, parse_parameter
from .reading_args import sigmas_from_args
from .response import plane_mass_shares_kg
from .rotor import Rotor, build_rotor
from .rotor_edit import edited_rotor_text, toml_value
from .rotor_file import load_rotor_file, parse_rotor_file

log = logging.getLogger("blower-model")

#: A log whose speeds span less than this fraction of the working speed is no run-up or coast-down.
MIN_SPAN_FRACTION = 0.2
#: A fitted value must read back from the written file to this relative precision (7 digits written).
READBACK_RTOL = 1e-5


def _output_paths(args) -> tuple[Path, Path]:
    """-o and the plot's path (argparse checked both folders and suffixes)."""
    out = Path(args.output)
    plot = Path(args.plot) if args.plot else check_output_file(out.with_suffix(".bode.png"), (".png",), "Bode plot")
    if plot.resolve() == out.resolve():
        raise UsageError(f"--plot {plot}: the same file as -o")
    return out, plot


def _readings(rotor: Rotor, args):
    from monitor.log_phasors import read_log_phasors  # mcap only when a log is read

    phasors = read_log_phasors(args.log, asset=args.asset or None)
    names = [s.name for s in rotor.sensors]
    unknown = [n for n in phasors.sensor_names if n not in names]
    if unknown:
        raise UsageError(f"{args.log}: sensor {unknown[0]!r} is not in {args.rotor} (its sensors: {', '.join(names)})")
    index = np.array([names.index(n) for n in phasors.sensor_names], dtype=int)[phasors.sensor_index]
    # a zero reading has no phase and no relative error: nothing to weigh it by
    keep = (phasors.speed_rpm >= MIN_SPEED_FRACTION * rotor.working_speed_rpm) & (np.abs(phasors.phasor) > 0)
    if not keep.any():
        raise UsageError(f"{args.log}: no 1X reading above {MIN_SPEED_FRACTION * rotor.working_speed_rpm:.0f} rpm "
                         f"({MIN_SPEED_FRACTION:.0%} of the working speed): not a run-up or coast-down")
    return bin_readings(index[keep], phasors.speed_rpm[keep], phasors.phasor[keep])


def _check_identifiable(rotor: Rotor, readings, args, nc_rpm, bandwidth_rpm) -> None:
    """Refuse (exit 2) a log that cannot identify a dynamic model: no run-up or coast-down, no
    critical speed crossed, or too few readings in a crossed critical's half-power band."""
    lo, hi = float(readings.speed_rpm.min()), float(readings.speed_rpm.max())
    if hi - lo < MIN_SPAN_FRACTION * rotor.working_speed_rpm:
        raise UsageError(f"{args.log}: the 1X readings span {lo:.0f} to {hi:.0f} rpm only; calibration needs a run-up "
                         f"or coast-down over at least {MIN_SPAN_FRACTION:.0%} of the working speed "
                         f"{rotor.working_speed_rpm:.0f} rpm, through the critical speeds")
    crossed = [(c, b) for c, b in zip(nc_rpm, bandwidth_rpm) if lo < c < hi]
    if not crossed:
        raise UsageError(f"{args.log}: the readings ({lo:.0f} to {hi:.0f} rpm) cross none of the model's critical "
                         f"speeds ({', '.join(f'{c:.0f}' for c in nc_rpm) or 'none'} rpm): the damping and supports "
                         "are identified at resonance; log a run-up or coast-down through them")
    counts = points_in_bands(readings, len(rotor.sensors), [c for c, _ in crossed], [b for _, b in crossed])
    for (c, b), n in zip(crossed, counts):
        if n < MIN_POINTS_PER_BAND:
            raise UsageError(f"{args.log}: {n} readings per sensor inside the half-power band of the critical speed at "
                             f"{c:.0f} rpm ({b:.0f} rpm wide), fewer than {MIN_POINTS_PER_BAND}: the run-up or "
                             "coast-down is too fast or the 1X readings too sparse to identify its damping; pass the "
                             "critical slower or log faster")


def _check_planes_seen(rotor: Rotor, readings, influence) -> None:
    """Refuse (exit 2) readings that cannot tell the balancing planes apart at the model's values:
    ``model.balance.least_squares_unbalance`` on the same readings, relative weights, names the
    plane(s) no sensor separates (the linear half of the fit; the nonlinear one cannot fix it)."""
    speeds, index = np.unique(readings.speed_rpm, return_inverse=True)
    h = influence(rotor, speeds)[readings.sensor, :, index]
    least_squares_unbalance(h, readings.phasor, np.sqrt(readings.count) / np.abs(readings.phasor),
                            [p.name for p in rotor.balancing_planes])


def _parameters(rotor: Rotor, args) -> tuple[list[Parameter], list[str]]:
    warnings = []
    if args.fit:
        params = []
        for text in args.fit:
            p = parse_parameter(text, rotor)
            if parameter_value(rotor, p) <= 0:
                raise UsageError(f"--fit {text}: its value in {args.rotor} is 0; a parameter is fitted as a factor of "
                                 "its model value, so give it a nonzero estimate in the rotor file")
            if p not in params:
                params.append(p)
        return params, warnings
    params = []
    for p in default_parameters(rotor):
        if parameter_value(rotor, p) > 0:
            params.append(p)
        else:
            warnings.append(f"{p.label}: 0 in {args.rotor}, not fitted (give an estimate to fit it)")
    return params, warnings


def plane_entries(rotor: Rotor, result: FitResult, grade_mm_s: float) -> list[dict]:
    """The fitted unbalance per plane with the fields of ``blower-model balance --json``'s planes and
    its formulas (``model.balance``: ISO 21940-11 on each plane's static mass share, the correction
    opposite the heavy spot); the uncertainty is that of the magnitude from the joint fit."""
    masses = plane_mass_shares_kg(rotor, rotor.balancing_planes)
    n_service = rotor.working_speed_rpm
    permissible = permissible_unbalance_kg_m(grade_mm_s, masses, n_service)
    out = []
    for j, (p, u, sd) in enumerate(zip(rotor.balancing_planes, result.unbalance_kg_m, unbalance_std_kg_m(result))):
        mass, angle = correction_weight(u, p.radius_m)
        out.append({"name": p.name, "unbalance_kg_m": float(abs(u)), "angle_deg": float(heavy_spot_angle_deg(u)),
                    "uncertainty_kg_m": float(sd), "permissible_kg_m": float(permissible[j]),
                    "ratio_to_permissible": float(abs(u) / permissible[j]),
                    "equivalent_grade_mm_s": float(equivalent_grade_mm_s(abs(u), masses[j], n_service)),
                    "correction": {"mass_kg": mass, "radius_m": float(p.radius_m), "angle_deg": angle},
                    "position_m": float(p.position_m), "mass_share_kg": float(masses[j])})
    return out


def _rotor_text(rf, text: str, rotor: Rotor, result: FitResult, log_name: str, speed_dependent: bool) -> str:
    """The calibrated rotor file's text (``model.rotor_edit``): fitted keys set with a comment each,
    tapered-roller bearings with a fitted coefficient made explicit, the fitted unbalance."""
    note = f"fitted by blower-model calibrate from {log_name}"
    sets: dict = {}
    comment_out: dict = {}
    bearing_index = {b.name: i for i, b in enumerate(rf.bearing)}
    disk_index = {d.name: i for i, d in enumerate(rf.disk)}
    fitted = {p: (v, s) for p, v, s, h in zip(result.parameters, result.values, result.std_error, result.held) if not h}
    for p, (value, sd) in fitted.items():
        where = ("bearing", bearing_index[p.name]) if p.table == "bearing" else ("disk", disk_index[p.name])
        sets.setdefault(where, {})[p.key] = (float(value), f"{note} (model {parameter_value(rotor, p):.4g}, "
                                                          f"+/- {sd:.2g} {p.unit})")
    for b_rf, b in zip(rf.bearing, rotor.bearings):
        where = ("bearing", bearing_index[b.name])
        coefficient_keys = {"radial_stiffness", "bending_stiffness", "damping"}
        if b_rf.model != "tapered-roller" or not coefficient_keys & set(sets.get(where, {})):
            continue
        keys = sets.setdefault(where, {})
        computed = {"radial_stiffness": b.radial_stiffness_n_m, "bending_stiffness": b.bending_stiffness_n_m_rad,
                    "damping": b.damping_n_s_m}
        for key in coefficient_keys - set(keys):
            keys[key] = (computed[key], f"as computed by the tapered-roller model ({b_rf.designation}) at "
                                        f"{rotor.working_speed_rpm:.0f} rpm; not fitted")
        keys["model"] = ("explicit", f"was \"tapered-roller\" ({b_rf.designation}); coefficients {note}"
                         + ("; the speed dependence of k_t and C is dropped" if speed_dependent else ""))
        why = "input of the tapered-roller model, unused by the explicit coefficients"
        comment_out[where] = {k: why for k in ["designation", "radial_load", *b_rf.geometry_overrides]}
    blocks = []
    for plane, u in zip(rotor.balancing_planes, result.unbalance_kg_m):
        where = f"disk = {toml_value(plane.disk)}" if plane.disk else f"position = {toml_value(plane.position_m)}"
        blocks.append(f"[[unbalance]]   # {note} (plane {plane.name!r})\n{where}\nmagnitude = {toml_value(abs(u))}\n"
                      f"phase_deg = {toml_value(round(float(np.mod(np.rad2deg(np.angle(u)), 360.0)), 4))}")
    header = (f"# CALIBRATED from {log_name} by blower-model calibrate: the lines marked 'fitted' hold fitted values\n"
              "# (blower-model calibrate --json gives their standard errors and warnings); the rest is the original.\n")
    return edited_rotor_text(text, sets, comment_out, blocks, header)


def _check_readback(text: str, out: Path, rotor: Rotor, result: FitResult) -> None:
    """The written text must parse and give back the fitted rotor (else a layout defeated the editor)."""
    try:
        back = build_rotor(parse_rotor_file(tomllib.loads(text), source=str(out)), source=str(out))
    except (RotorFileError, ValueError) as exc:   # TOMLDecodeError is a ValueError
        raise RuntimeError(f"{out}: the calibrated file would not read back ({exc}); nothing written") from None
    for p, v in zip(result.parameters, result.values):
        got = parameter_value(back, p)
        if not math.isclose(got, v, rel_tol=READBACK_RTOL):
            raise RuntimeError(f"{out}: {p.label} reads back as {got:.6g}, fitted {v:.6g}; nothing written")
    want = result.unbalance_kg_m
    got = np.array([back.stations.unbalance_kg_m[p.station] for p in back.balancing_planes])
    if not np.allclose(got, want, rtol=READBACK_RTOL, atol=READBACK_RTOL * np.abs(want).max()):
        raise RuntimeError(f"{out}: the fitted unbalance does not read back; nothing written")


def _write_atomically(path: Path, data: bytes) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            # mkstemp makes the file 0600; the output is an ordinary file, with the user's umask
            f.flush()
            os.fchmod(f.fileno(), 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _umask() -> int:
    """The process's umask (read by setting it and setting it back: there is no getter)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _sensor_quantities(rotor: Rotor) -> list[str]:
    return [s.quantity for s in rotor.sensors]


def run(args) -> int:
    out, plot = _output_paths(args)
    rotor_path = Path(args.rotor)
    rf = load_rotor_file(rotor_path)
    rotor = build_rotor(rf, source=str(rotor_path))
    params, warnings = _parameters(rotor, args)
    if not Path(args.log).is_file():
        raise UsageError(f"{args.log}: no such file; give the MCAP log of a run-up or coast-down")
    readings = _readings(rotor, args)
    nc_model, af_model, band_model = model_resonances(rotor)
    _check_identifiable(rotor, readings, args, nc_model, band_model)
    planes = [p.station for p in rotor.balancing_planes]

    def influence(r, speed_rpm):
        return influence_coefficients(r, speed_rpm).coefficients

    _check_planes_seen(rotor, readings, influence)
    sigma_a, sigma_phi = sigmas_from_args(args)
    result = fit(rotor, params, readings, influence, planes, sigma_amplitude_rel=sigma_a, sigma_phase_rad=sigma_phi)
    log.info("calibrate: %d readings, %d parameters, %d model evaluations in %.2f s", readings.size, len(params),
             result.evaluations, result.elapsed_s)
    calibrated = fitted_rotor(rotor, result, planes)
    nc_cal, af_cal, band_cal = model_resonances(calibrated)
    measured = measured_resonances(readings, _sensor_quantities(rotor), nc_cal, band_cal)
    speed_dependent = rf.rotor.speed_dependent_bearings
    if speed_dependent and any(p.table == "bearing" for p, h in zip(result.parameters, result.held) if not h):
        warnings.append("speed_dependent_bearings: the calibrated file gives the fitted bearings explicit, "
                        "speed-independent coefficients")
    warnings += list(result.warnings)
    for label, afs in (("model", af_model), ("calibrated", af_cal)):
        for k, a in enumerate(afs):
            if not np.isfinite(a):
                warnings.append(f"amplification_factors.{label}[{k}] is null: the {label} model's response "
                                f"(model.response.resonance_peak: the station moving most, within +/-10 % of "
                                f"{nc_model[k] if label == 'model' else nc_cal[k]:.0f} rpm) does not fall to 1/sqrt(2) of "
                                "its peak on both sides there: a band wider than that window (AF below about 5, a well "
                                "damped mode) or one overlapping the next; the measured AF is independent of it")
    text = _rotor_text(rf, rotor_path.read_text(encoding="utf-8"), rotor, result, Path(args.log).name, speed_dependent)
    _check_readback(text, out, calibrated, result)
    from .calibration_figure import before_after_png  # matplotlib only once the numbers are in

    curves = bode_curves(rotor, calibrated, result, influence, readings)
    png = before_after_png(curves, readings, [s.name for s in rotor.sensors], nc_cal,
                           title=f"{rotor.name}: calibration from {Path(args.log).name}")
    report = {
        "asset": rotor.name, "log": str(args.log), "output": str(out), "plot": str(plot),
        "parameters": [{"name": p.label, "unit": p.unit, "initial": float(a), "fitted": float(v),
                        "std_error": None if not np.isfinite(s) else float(s), "held": bool(h)}
                       for p, a, v, s, h in zip(result.parameters, result.initial, result.values, result.std_error,
                                                result.held)],
        "unbalance": plane_entries(rotor, result, args.grade),
        "critical_speeds_rpm": {"model": nc_model.tolist(), "calibrated": nc_cal.tolist(),
                                "measured": [None if not np.isfinite(m[0]) else float(m[0]) for m in measured],
                                "measured_at_sensor": [rotor.sensors[m[2]].name if m[2] >= 0 else None for m in measured]},
        "amplification_factors": {"model": [None if not np.isfinite(a) else float(a) for a in af_model],
                                  "calibrated": [None if not np.isfinite(a) else float(a) for a in af_cal],
                                  "measured": [None if not np.isfinite(m[1]) else float(m[1]) for m in measured]},
        "residual": {"before": result.residual_before, "after": result.residual_after,
                     "unit": "rms of |measured - model| / |measured| over the 1X readings"},
        "noise_scale": result.noise_scale, "readings": readings.size, "model_evaluations": result.evaluations,
        "elapsed_s": round(result.elapsed_s, 3), "warnings": warnings,
    }
    _write_atomically(out, text.encode("utf-8"))
    _write_atomically(plot, png)
    if args.json:
        json.dump(report, sys.stdout, separators=(",", ":"))
        sys.stdout.write("\n")
    else:
        _print_table(report)
    return 0


def _print_table(report: dict) -> None:
    for p in report["parameters"]:
        fitted = "held (not determined)" if p["held"] else f"{p['fitted']:.4g} +/- {p['std_error']:.2g}"
        print(f"{p['name']:<32} {p['initial']:.4g} -> {fitted} {p['unit']}")
    for u in report["unbalance"]:
        print(f"unbalance {u['name']:<12} {u['unbalance_kg_m'] * 1e6:.0f} g mm at {u['angle_deg']:.1f} deg "
              f"(+/- {u['uncertainty_kg_m'] * 1e6:.0f} g mm)")
    cs = report["critical_speeds_rpm"]
    for i, (m, c) in enumerate(zip(cs["model"], cs["calibrated"])):
        meas = cs["measured"][i] if i < len(cs["measured"]) else None
        print(f"critical speed {i + 1}: model {m:.0f}, calibrated {c:.0f}, measured "
              + (f"{meas:.0f}" if meas else "n/a") + " rpm")
    r = report["residual"]
    print(f"residual {r['before']:.3g} -> {r['after']:.3g} ({r['unit']}); {report['model_evaluations']} model "
          f"evaluations in {report['elapsed_s']:.2f} s")
    for w in report["warnings"]:
        print(f"warning: {w}")
    print(f"wrote {report['output']} and {report['plot']}")
