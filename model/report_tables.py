"""The report's tables as Markdown lines (pure formatting of computed results)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .api684 import SeparationMargin
from .rotor import Rotor


def _fmt(value: float, spec: str) -> str:
    return format(value, spec) if np.isfinite(value) else "n/a"


def critical_speed_table(rows: Sequence[dict]) -> list[str]:
    """Rows of :func:`model.report.bending_stiffness_table`."""
    lines = ["| case | critical speeds [rpm] | change vs point support [%] |", "| --- | --- | --- |"]
    for row in rows:
        ncs = ", ".join(f"{v:.1f}" for v in row["critical_speeds_rpm"])
        ch = ", ".join(f"{v:+.2f}" for v in row["change_vs_point_support_pct"])
        lines.append(f"| {row['case']} | {ncs} | {ch} |")
    return lines


def separation_margin_table(margins: Sequence[SeparationMargin], half_power_rpm) -> list[str]:
    """API 684 separation margin of each critical from the operating speed, both sides' requirement."""
    if not margins:
        return ["No critical speed in the speed range: no separation margin to check."]
    op = margins[0].operating_speed_rpm
    lines = [f"API 684 separation margin from the operating speed {op:.0f} rpm (standards.md, \"Critical speeds\"). "
             "Required SM if the critical is below the operating speed: min(16, 17 (1 - 1/(AF - 1.5))) %, "
             "if above: min(26, 10 + 17 (1 - 1/(AF - 1.5))) %, none for AF < 2.5; the margin is "
             "100 |N - Nc| / N. The band is where the operating speed would fail.", "",
             "| critical | Nc [rpm] | N1 / N2 [rpm] | AF | required SM, Nc below N [%] | required SM, Nc above N [%] "
             "| Nc is | actual margin [%] | band [rpm] | result |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for k, (m, (n1, n2)) in enumerate(zip(margins, half_power_rpm), 1):
        side = "below N" if m.critical_below_operating else "above N"
        low, high = m.band_rpm
        lines.append(
            f"| {k} | {m.critical_speed_rpm:.1f} | {_fmt(n1, '.1f')} / {_fmt(n2, '.1f')} | "
            f"{_fmt(m.amplification_factor, '.2f')} | {m.required_below_pct:.1f} | {m.required_above_pct:.1f} | {side} | "
            f"{m.margin_pct:.1f} | {low:.0f}-{high:.0f} | {'pass' if m.passes else 'FAIL'} "
            f"({m.margin_pct:.1f} {'>=' if m.passes else '<'} {m.required_pct:.1f}) |")
    return lines


def torsion_lines(torsion_rpm: Sequence[float], operating_speed_rpm: float) -> list[str]:
    if not len(torsion_rpm):
        return []
    freqs = ", ".join(f"{f:.0f} cpm ({f / 60:.1f} Hz)" for f in torsion_rpm)
    nearest = min(torsion_rpm, key=lambda f: abs(f - operating_speed_rpm))
    return [f"Torsional natural frequencies, for information (`model.torsion`: shaft finite elements with G J / L and "
            f"the disks' polar inertias, free-free: the motor and belt are not in the rotor file): {freqs}. "
            f"The nearest is {100 * (nearest - operating_speed_rpm) / operating_speed_rpm:+.1f} % from the operating "
            "speed. Unbalance does not excite a torsional mode; torque pulsation (motor, belt) does, and the radial "
            "accelerometers see it only through coupling."]


def bearing_table(rotor: Rotor) -> list[str]:
    lines = ["| bearing | source | load [N] | k_t [N/m] | k_r [N m/rad] | C [N s/m] |",
             "| --- | --- | --- | --- | --- | --- |"]
    for b in rotor.bearings:
        load = f"{b.radial_load_n:.0f}" if b.radial_load_n else "-"
        lines.append(f"| {b.name} | {b.source} | {load} | {b.radial_stiffness_n_m:.3e} | "
                     f"{b.bending_stiffness_n_m_rad:.3e} | {b.damping_n_s_m:.3e} |")
    return lines


def dynamic_force_table(rotor: Rotor, speeds_rpm, forces_n: dict) -> list[str]:
    lines = ["Dynamic bearing force for the reference unbalance (0-peak [N]) beside the static load: where it",
             "exceeds the static load the load zone reverses and the linearised bearing coefficients are an",
             "approximation.", "",
             "| bearing | static load [N] | " + " | ".join(f"at {s:.0f} rpm" for s in speeds_rpm) + " |",
             "| --- | --- | " + " | ".join("---" for _ in speeds_rpm) + " |"]
    for b in rotor.bearings:
        load = f"{b.radial_load_n:.0f}" if b.radial_load_n else "-"
        lines.append(f"| {b.name} | {load} | " + " | ".join(f"{f:.0f}" for f in forces_n[b.name]) + " |")
    return lines
