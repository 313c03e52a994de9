"""The model report: ``bode.png``, ``modes.png``, ``rotor.png`` and ``report.md``.

:func:`write_rotor_report` is the one report, written by ``blower-model report`` and by
``blower-monitor demo``. Figures are in :mod:`model.report_figures`, tables in
:mod:`model.report_tables`; this module computes what they show and writes the files.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .api684 import separation_margin
from .critical_speeds import critical_speeds_rpm, mode_shapes
from .response import bearing_dynamic_force_n, compute_response_map
from .rotor import Rotor, build_rotor
from .rotor_file import RotorFile, load_rotor_file
from .torsion import rotor_torsion_rpm

#: The paper's computed bending stiffness of a 30218 bearing [N m/rad] (paper Section 3.1).
PAPER_BENDING_STIFFNESS_N_M_RAD = 6.38e4
#: Torsional natural frequencies listed in the report.
TORSIONAL_MODES = 2
_DPI = 120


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


def write_rotor_report(rotor_path, out_dir) -> list[Path]:
    """The report of a rotor file (module docstring); returns the paths written, ``report.md`` last."""
    rf = load_rotor_file(rotor_path)
    source = str(rotor_path)
    rotor = build_rotor(rf, source=source)
    torsion = rotor_torsion_rpm(rf, rotor.stations.position_m, TORSIONAL_MODES)
    return write_report(rotor, out_dir, modelling_variants(rf, source), torsion)


def write_report(rotor: Rotor, out_dir, variants=(), torsion_rpm=()) -> list[Path]:
    """Write the figures and ``report.md`` of a built rotor; ``variants`` are extra ``(label, Rotor)``
    rows of the critical-speed table, ``torsion_rpm`` torsional natural frequencies to list."""
    from .report_figures import bode_figure, modes_figure, rotor_figure  # matplotlib only here
    from .report_tables import (bearing_table, critical_speed_table, dynamic_force_table,
                                separation_margin_table, torsion_lines)

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    rmap = compute_response_map(rotor)
    op = rotor.working_speed_rpm
    margins = [separation_margin(nc, af, op) for nc, af in zip(rmap.critical_speeds_rpm, rmap.amplification_factors)]
    title = (f"{rotor.name}: unbalance response, {rmap.reference_unbalance_kg_m * 1e6:.0f} g mm reference unbalance"
             + (", gyroscopic" if rotor.gyroscopic else ""))
    figures = {"rotor.png": rotor_figure(rotor), "bode.png": bode_figure(rmap, op, margins, title),
               "modes.png": modes_figure(rotor, mode_shapes(rotor))}
    paths = []
    for name, fig in figures.items():
        paths.append(out_dir / name)
        fig.savefig(paths[-1], dpi=_DPI)

    speeds = np.concatenate([[op], rmap.critical_speeds_rpm])
    lines = [f"# Model report: {rotor.name}", "",
             f"Source: `{rotor.source}`. Undamped lateral critical speeds (torsional modes are listed below for "
             "information; axial modes are not modelled). Amplitudes are 0-peak.", "",
             "![Rotor](rotor.png)", "",
             *critical_speed_table(bending_stiffness_table(rotor, variants)), "",
             *separation_margin_table(margins, rmap.half_power_speeds_rpm), "",
             "![Bode](bode.png)", ""]
    torsion = torsion_lines(list(torsion_rpm), op)
    lines += [*torsion, ""] if torsion else []
    lines += [*bearing_table(rotor), "", *dynamic_force_table(rotor, speeds, bearing_dynamic_force_n(rotor, speeds)), "",
              "![Modes](modes.png)", ""]
    paths.append(out_dir / "report.md")
    paths[-1].write_text("\n".join(lines))
    return paths
