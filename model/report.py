"""The model report: ``bode.png``, ``modes.png``, ``rotor.png``, the two-plane model's
``campbell.png``, ``stability.png``, ``orbits.png`` with their data ``campbell.json`` and
``stability.json`` (what the commands print), and ``report.md``. A rotor with anisotropic or
cross-coupled supports gets the two-plane model's report (:func:`write_two_plane_report`).

:func:`write_rotor_report` is the one report, written by ``blower-model report`` and by
``blower-monitor demo``. Figures are in :mod:`model.report_figures`, tables in
:mod:`model.report_tables`; this module computes what they show and writes the files.
"""

from __future__ import annotations

import json
import shlex
from pathlib import Path

import numpy as np

from . import lateral_tmm
from .api684 import level1_limit, separation_margin
from .critical_speeds import critical_speeds_rpm, mode_shapes
from .lateral_tmm_campbell import campbell
from .phase import QUANTITY_UNITS
from .response import bearing_dynamic_force_n, compute_response_map
from .rotor import Rotor, build_rotor, needs_two_plane
from .rotor_file import RotorFile, load_rotor_file
from .stability import governing_onset_n_m, screening_json, stability_screening
from .torsion import rotor_torsion_rpm
from .two_plane_bearing_force import bearing_dynamic_force_n as bearing_dynamic_force_2p_n
from .two_plane_modes import two_plane_mode_shapes

#: The paper's computed bending stiffness of a 30218 bearing [N m/rad] (paper Section 3.1).
PAPER_BENDING_STIFFNESS_N_M_RAD = 6.38e4
#: Torsional natural frequencies listed in the report.
TORSIONAL_MODES = 2
_DPI = 120
#: The report's Campbell diagram: speeds over the rotor's speed range (coarse: a summary; the
#: command takes a finer grid) and modes (the command's default).
CAMPBELL_SPEEDS, CAMPBELL_MODES = 41, 8


def bending_stiffness_table(rotor: Rotor, variants=()) -> list[dict]:
    """Critical speeds [rpm] with k_r = 0, with the paper's 6.38e4 N m/rad, as the rotor file has it,
    and for each ``(label, Rotor)`` of ``variants`` (e.g. speed-dependent bearing coefficients)."""
    cases = [("k_r = 0 (point support)", 0.0), ("k_r = 6.38e4 N m/rad (paper)", PAPER_BENDING_STIFFNESS_N_M_RAD)]
    rows = [{"case": label, "critical_speeds_rpm": critical_speeds_rpm(rotor.with_bending_stiffness(k)).tolist()} for label, k in cases]
    sources = sorted({b.source for b in rotor.bearings})
    k_rs = ", ".join(f"{b.name} {b.bending_stiffness_n_m_rad:.3g}" for b in rotor.bearings)
    rows.append({"case": f"as built ({'/'.join(sources)}: {k_rs} N m/rad)", "critical_speeds_rpm": critical_speeds_rpm(rotor).tolist()})
    rows += [{"case": label, "critical_speeds_rpm": critical_speeds_rpm(variant).tolist()} for label, variant in variants]
    base = np.asarray(rows[0]["critical_speeds_rpm"])
    for row in rows:
        nc = np.asarray(row["critical_speeds_rpm"])
        n = min(nc.size, base.size)
        row["change_vs_point_support_pct"] = (100 * (nc[:n] / base[:n] - 1)).tolist()
    return rows


def modelling_variants(rf: RotorFile, source: str) -> list[tuple[str, Rotor]]:
    """The same rotor with each modelling option the other way, so the report shows what it is worth:
    gyroscopic moments, and (tapered-roller bearings only) speed-dependent bearing coefficients."""
    def flipped(flag: str) -> Rotor:
        table = rf.rotor.model_copy(update={flag: not getattr(rf.rotor, flag)})
        return build_rotor(rf.model_copy(update={"rotor": table}), source=source)

    variants = [("gyroscopic moments neglected (paper)" if rf.rotor.gyroscopic
                 else "with gyroscopic moments (J_d - J_p, synchronous forward whirl)", flipped("gyroscopic"))]
    if any(b.model == "tapered-roller" for b in rf.bearing):
        variants.append(("bearing coefficients frozen at the working speed" if rf.rotor.speed_dependent_bearings
                         else "speed-dependent bearing coefficients (Eq. 8 film term follows the speed)",
                         flipped("speed_dependent_bearings")))
    return variants


def campbell_speeds_option(rotor: Rotor) -> str:
    """``--speeds START:STOP:STEP`` of the report's Campbell diagram: ``CAMPBELL_SPEEDS`` over the
    rotor's speed range."""
    low, high = rotor.speed_range_rpm
    return f"{low:g}:{high:g}:{(high - low) / (CAMPBELL_SPEEDS - 1):g}"


def campbell_speeds_rpm(rotor: Rotor) -> np.ndarray:
    """The report's Campbell speeds [rpm]: the grid ``blower-model campbell --speeds`` makes of
    :func:`campbell_speeds_option` (``model.cli.parse_speeds``), so that the command reproduces them."""
    from .cli import parse_speeds  # the command's own grid; cli imports this module only when it reports

    return parse_speeds(campbell_speeds_option(rotor))


def campbell_command(rotor: Rotor) -> str:
    """The ``blower-model campbell`` command line that prints the report's Campbell data."""
    return f"blower-model campbell {shlex.quote(rotor.source)} --speeds {campbell_speeds_option(rotor)} --modes {CAMPBELL_MODES} --json"


def orbit_rows(rotor: Rotor, tp: lateral_tmm.TwoPlaneRotor, speed_rpm: float) -> tuple[list[dict], object]:
    """The unbalance-response orbits at ``speed_rpm`` (two-plane TMM, the rotor's reference unbalance):
    one row per station with a sensor, disk or bearing (``names``, ``station``, ``position_m``,
    ``major_m``, ``minor_m``, ``tilt_deg``, ``whirl``, the ``x_m`` and ``y_m`` phasors, ``readings``:
    each sensor's ``(name, amplitude, unit, angle_deg)`` in its own direction and quantity), in the
    order sensors, disks, bearings; and the orbits of every station (``lateral_tmm.station_orbits``)."""
    response = lateral_tmm.unbalance_response(tp, [speed_rpm], rotor.stations.unbalance_kg_m)
    orbits = lateral_tmm.station_orbits(response)
    readings = lateral_tmm.sensor_phasors(rotor, tp, response, [speed_rpm])
    x = rotor.stations.position_m
    named = [(f"sensor {s.name}", s.station, s) for s in rotor.sensors]
    named += [(f"disk {name}", k, None) for name, k in rotor.disk_stations.items()]
    sup = rotor.lateral_supports
    named += [(f"bearing {name}", int(k), None) for name, k in zip(sup.names, sup.stations)]
    rows: dict[int, dict] = {}
    for name, k, sensor in named:
        row = rows.setdefault(k, {
            "names": [], "readings": [], "station": k, "position_m": float(x[k]), "major_m": float(orbits.major_m[k, 0]),
            "minor_m": float(orbits.minor_m[k, 0]), "tilt_deg": float(orbits.tilt_deg[k, 0]),
            "whirl": str(orbits.whirl[k, 0]), "x_m": complex(response[k, 0, 0]), "y_m": complex(response[k, 2, 0])})
        row["names"].append(name)
        if sensor is not None:
            row["readings"].append((sensor.name, float(abs(readings[sensor.name][0])),
                                    QUANTITY_UNITS[sensor.quantity].split()[0], sensor.angle_deg))
    return list(rows.values()), orbits


def two_plane_sections(rotor: Rotor, margins) -> tuple[dict, dict, list[str]]:
    """The report's two-plane part: figures ``{name: Figure}``, data ``{name: JSON object}`` and
    ``report.md`` lines of the Campbell diagram (``campbell``: ``campbell.json`` is what
    ``blower-model campbell`` prints for the same speeds), the stability screening
    (``stability_screening``: ``stability.json`` is what ``blower-model stability --json`` prints)
    with its API 684 Level I limits, and the orbits at the operating speed. A rotor the two-plane
    model refuses gets one line saying why."""
    from .report_figures import campbell_figure, orbits_figure, stability_figure  # matplotlib only here
    from .report_tables import campbell_table, orbit_table, stability_table

    try:
        tp = lateral_tmm.two_plane_rotor(rotor)
    except ValueError as exc:
        return {}, {}, ["## Two-plane model", "", f"Not computed: {exc}.", ""]
    op = rotor.working_speed_rpm
    diagram = campbell(rotor, campbell_speeds_rpm(rotor), CAMPBELL_MODES)
    title = f"{rotor.name}: Campbell diagram (two-plane TMM, damped modes" + (", gyroscopic)" if rotor.gyroscopic else ")")
    figures = {"campbell.png": campbell_figure(diagram, op, margins, title)}
    data = {"campbell.json": diagram}
    lines = ["## Campbell diagram", "", "![Campbell](campbell.png)", "", *campbell_table(diagram, op, campbell_command(rotor)), ""]
    lines += ["## Stability screening (API 684 Level I)", ""]
    if rotor.disk_stations:
        screening = screening_json(stability_screening(rotor))
        limit = level1_limit(screening["curve"]["cross_coupling_n_m"],
                             [np.nan if d is None else d for d in screening["curve"]["log_decrement"]],
                             governing_onset_n_m(screening))
        figures["stability.png"] = stability_figure(screening, limit)
        data["stability.json"] = screening
        lines += ["![Stability](stability.png)", "", *stability_table(screening, limit), ""]
    else:
        lines += ["Not computed: the rotor has no [[disk]] to apply the cross-coupling at.", ""]
    rows, orbits = orbit_rows(rotor, tp, op)
    named = [(" / ".join(r["names"]), r["station"], r["x_m"], r["y_m"]) for r in rows]
    figures["orbits.png"] = orbits_figure(rotor.stations.position_m, orbits.major_m[:, 0], orbits.minor_m[:, 0], named, op)
    lines += ["## Orbits at the operating speed", "", *orbit_table(rows, op), "", "![Orbits](orbits.png)", ""]
    return figures, data, lines


def write_rotor_report(rotor_path, out_dir) -> list[Path]:
    """The report of a rotor file (module docstring); returns the paths written, ``report.md`` last.
    A rotor whose supports need the two-plane model (``model.rotor.needs_two_plane``: anisotropic or
    cross-coupled) gets :func:`write_two_plane_report`; the others the paper's single-plane report."""
    rf = load_rotor_file(rotor_path)
    source = str(rotor_path)
    rotor = build_rotor(rf, source=source, two_plane=True)  # isotropic: the same rotor as without the flag
    torsion = rotor_torsion_rpm(rf, rotor.stations.position_m, TORSIONAL_MODES)
    if needs_two_plane(rotor):
        return write_two_plane_report(rotor, out_dir, torsion)
    return write_report(rotor, out_dir, modelling_variants(rf, source), torsion)


def map_margins(rmap, operating_speed_rpm: float) -> list:
    """API 684 separation margin (:func:`model.api684.separation_margin`) of each of the map's criticals
    with its measured amplification factor."""
    return [separation_margin(nc, af, operating_speed_rpm) for nc, af in zip(rmap.critical_speeds_rpm, rmap.amplification_factors)]


def _header(rotor: Rotor, what: str) -> list[str]:
    return [f"# Model report: {rotor.name}", "",
            f"Source: `{rotor.source}`. {what} (torsional modes are listed below for information; axial modes are not "
            "modelled). Amplitudes are 0-peak.", "", "![Rotor](rotor.png)", ""]


def _write_files(out_dir, figures: dict, data: dict, lines: list[str]) -> list[Path]:
    """Save the figures (PNG), the JSON data and ``report.md``; the paths, ``report.md`` last."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, fig in figures.items():
        paths.append(out_dir / name)
        fig.savefig(paths[-1], dpi=_DPI)
    for name, obj in data.items():
        paths.append(out_dir / name)
        paths[-1].write_text(json.dumps(obj, separators=(",", ":")) + "\n")
    paths.append(out_dir / "report.md")
    paths[-1].write_text("\n".join(lines))
    return paths


def write_report(rotor: Rotor, out_dir, variants=(), torsion_rpm=()) -> list[Path]:
    """Write the figures and ``report.md`` of a built rotor; ``variants`` are extra ``(label, Rotor)``
    rows of the critical-speed table, ``torsion_rpm`` torsional natural frequencies to list."""
    from .report_figures import bode_figure, modes_figure, rotor_figure  # matplotlib only here
    from .report_tables import (bearing_table, critical_speed_table, dynamic_force_table,
                                separation_margin_table, torsion_lines)

    rmap = compute_response_map(rotor)
    op = rotor.working_speed_rpm
    margins = map_margins(rmap, op)
    title = (f"{rotor.name}: unbalance response, {rmap.reference_unbalance_kg_m * 1e6:.0f} g mm reference unbalance"
             + (", gyroscopic" if rotor.gyroscopic else ""))
    figures = {"rotor.png": rotor_figure(rotor), "bode.png": bode_figure(rmap, op, margins, title),
               "modes.png": modes_figure(rotor, mode_shapes(rotor))}
    two_plane_figures, data, two_plane_lines = two_plane_sections(rotor, margins)
    figures |= two_plane_figures

    speeds = np.concatenate([[op], rmap.critical_speeds_rpm])
    lines = [*_header(rotor, "Undamped lateral critical speeds"),
             *critical_speed_table(bending_stiffness_table(rotor, variants)), "",
             *separation_margin_table(margins, rmap.half_power_speeds_rpm), "",
             "![Bode](bode.png)", ""]
    torsion = torsion_lines(list(torsion_rpm), op)
    lines += [*torsion, ""] if torsion else []
    lines += [*bearing_table(rotor), "", *dynamic_force_table(rotor, speeds, bearing_dynamic_force_n(rotor, speeds)), "",
              "![Modes](modes.png)", "", *two_plane_lines]
    return _write_files(out_dir, figures, data, lines)


#: Sections of the single-plane report a two-plane rotor's report leaves out, and why (one line each).
SINGLE_PLANE_ONLY = (
    "the critical-speed table with the bearing bending stiffness k_r = 0, the paper's k_r and the gyroscopic and "
    "speed-dependent-bearing options the other way: variants of the single-plane model (one isotropic k_t per "
    "bearing), which cannot hold these supports",
    "the single-plane bearing-coefficient table: the supports' 2x2 coefficients are in the table above instead",
)


def write_two_plane_report(rotor: Rotor, out_dir, torsion_rpm=()) -> list[Path]:
    """The report of a rotor whose supports need the two-plane model (anisotropic or cross-coupled),
    with what applies to it: the two-plane synchronous criticals with their whirl and API 684
    separation margins (the response map's, ``model.response``: AF and N1 / N2 on the orbit's
    semi-major axis), each sensor's unbalance response in its own direction (``bode.png``), the mode
    shapes in x and y (``modes.png``, ``model.two_plane_modes``), the supports' 2x2 coefficients and
    dynamic force (``model.two_plane_bearing_force``), the torsional information and :func:`two_plane_sections` (Campbell, stability, orbits); one
    line per single-plane section left out (``SINGLE_PLANE_ONLY``). A cross-coupled rotor has no
    undamped synchronous critical (``lateral_tmm.synchronous_critical_speeds``): its criticals are the
    Campbell diagram's damped 1X crossings, and the map, the margins and the mode shapes are left out,
    saying so."""
    from .report_figures import bode_figure, rotor_figure, two_plane_modes_figure  # matplotlib only here
    from .report_tables import (dynamic_force_table, separation_margin_table, support_table, torsion_lines,
                                two_plane_mode_table)

    op = rotor.working_speed_rpm
    tp = lateral_tmm.two_plane_rotor(rotor)
    figures = {"rotor.png": rotor_figure(rotor)}
    lines = _header(rotor, "Two-plane model, for its anisotropic or cross-coupled supports (`model/lateral_tmm.py`; README "
                           "\"Two-plane reference model\"): undamped synchronous lateral critical speeds")
    margins, criticals = [], []
    if tp.cross_coupled:
        lines += ["## Critical speeds, unbalance response and mode shapes", "",
                  "Not computed: cross-coupled supports (`k_xy`, `k_yx`) leave no undamped synchronous critical speed, so "
                  "there is no response map (its criticals, their AF and API 684 separation margins, `bode.png`) and no "
                  "undamped mode shape; the Campbell diagram's damped 1X crossings below, with their margin from the "
                  "operating speed, stand for the criticals, and the orbits at the operating speed for the response.", ""]
    else:
        rmap = compute_response_map(rotor)
        modes = two_plane_mode_shapes(rotor, tp)  # at the map's criticals: both are two_plane_map_criticals' list
        margins, criticals = map_margins(rmap, op), rmap.critical_speeds_rpm.tolist()
        title = (f"{rotor.name}: unbalance response (two-plane model, each sensor in its own direction), "
                 f"{rmap.reference_unbalance_kg_m * 1e6:.0f} g mm reference unbalance" + (", gyroscopic" if rotor.gyroscopic else ""))
        figures["bode.png"] = bode_figure(rmap, op, margins, title)
        figures["modes.png"] = two_plane_modes_figure(rotor, modes)
        lines += ["## Critical speeds (two-plane model)", "",
                  "Undamped synchronous critical speeds of the two-plane model (`blower-model critical-speeds` prints the same "
                  "list), with their whirl from the mode shape; AF and N1 / N2 measured on the semi-major axis of the orbit "
                  "of the station that moves most.", "",
                  *separation_margin_table(margins, rmap.half_power_speeds_rpm, [m["whirl"] for m in modes]), "",
                  "Unbalance response of each sensor in its own direction and quantity (`X cos(angle) + Y sin(angle)`):", "",
                  "![Bode](bode.png)", "",
                  "## Mode shapes (two-plane model)", "",
                  "At each critical speed above (`blower-model modes` prints them): x and y deflections, normalized so that "
                  "the largest |X| or |Y| is 1; x and y in phase (a straight line) or in quadrature (an ellipse).", "",
                  *two_plane_mode_table(modes), "", "![Modes](modes.png)", ""]
    torsion = torsion_lines(list(torsion_rpm), op)
    lines += [*torsion, ""] if torsion else []
    speeds = [op, *criticals]
    lines += [*support_table(rotor), "",
              "Two-plane model: each support's force `Z_j u` (its 2x2 dynamic stiffness, the pedestal in series, on the "
              "journal's orbit); the amplitude is the semi-major axis of the force's ellipse, the largest in any direction.",
              "", *dynamic_force_table(rotor, speeds, bearing_dynamic_force_2p_n(rotor, tp, speeds)), ""]
    two_plane_figures, data, two_plane_lines = two_plane_sections(rotor, margins)
    figures |= two_plane_figures
    lines += two_plane_lines
    lines += ["## Left out (single-plane only)", "", *(f"- Not in this report: {why}." for why in SINGLE_PLANE_ONLY), ""]
    return _write_files(out_dir, figures, data, lines)
