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


def separation_margin_table(margins: Sequence[SeparationMargin], half_power_rpm, whirl: Sequence[str] | None = None
                            ) -> list[str]:
    """API 684 separation margin of each critical from the operating speed, both sides' requirement
    (:func:`model.api684.separation_margin`; ``standards.md`` "Critical speeds (API 617 / API 684)":
    margin ``100 |N - Nc| / N`` [%], speeds [rpm], AF the half-power ``Nc / (N2 - N1)``); with
    ``whirl`` (the two-plane model's, per critical) a whirl column after Nc."""
    if not margins:
        return ["No critical speed in the speed range: no separation margin to check."]
    op = margins[0].operating_speed_rpm
    lines = [f"API 684 separation margin from the operating speed {op:.0f} rpm (standards.md, \"Critical speeds\"). "
             "Required SM if the critical is below the operating speed: min(16, 17 (1 - 1/(AF - 1.5))) %, "
             "if above: min(26, 10 + 17 (1 - 1/(AF - 1.5))) %, none for AF < 2.5; the margin is "
             "100 |N - Nc| / N. The band is where the operating speed would fail.", "",
             "| critical | Nc [rpm] | " + ("whirl | " if whirl is not None else "") + "N1 / N2 [rpm] | AF | required SM, "
             "Nc below N [%] | required SM, Nc above N [%] | Nc is | actual margin [%] | band [rpm] | result |",
             "| --- " * (10 if whirl is None else 11) + "|"]
    for k, (m, (n1, n2)) in enumerate(zip(margins, half_power_rpm), 1):
        side = "below N" if m.critical_below_operating else "above N"
        low, high = m.band_rpm
        lines.append(
            f"| {k} | {m.critical_speed_rpm:.1f} | " + ("" if whirl is None else f"{whirl[k - 1]} | ")
            + f"{_fmt(n1, '.1f')} / {_fmt(n2, '.1f')} | "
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


def support_table(rotor: Rotor) -> list[str]:
    """The two-plane model's supports (``rotor.lateral_supports``): each bearing's 2x2 stiffness [N/m]
    and damping [N s/m] (``k_xy`` the x force per metre of y; the force on the journal is
    ``-K u - C u'``, ``model.lateral_tmm``'s convention, API 684 Sec. 2.4) and its pedestal per
    direction (stiffness [N/m], damping [N s/m], mass [kg])."""
    sup = rotor.lateral_supports
    loads = {b.name: b for b in rotor.bearings}
    lines = ["Supports of the two-plane model (x at 0 deg, the keyphasor probe; y at 90 deg in the direction of rotation; "
             "`k_xy` is the x force per metre of y, the force on the journal `-K u - C u'`).", "",
             "| bearing | source | load [N] | k_xx / k_xy / k_yx / k_yy [N/m] | c_xx / c_xy / c_yx / c_yy [N s/m] "
             "| pedestal k_x / k_y [N/m], c_x / c_y [N s/m], mass [kg] |", "| --- | --- | --- | --- | --- | --- |"]
    for j, name in enumerate(sup.names):
        b = loads.get(name)
        load = f"{b.radial_load_n:.0f}" if b is not None and b.radial_load_n else "-"
        k, c = sup.stiffness_n_m[j], sup.damping_n_s_m[j]
        pedestal = "-"
        if sup.on_pedestal[j]:
            pk, pc = sup.pedestal_stiffness_n_m[j], sup.pedestal_damping_n_s_m[j]
            pedestal = f"{pk[0]:.3e} / {pk[1]:.3e}, {pc[0]:.3e} / {pc[1]:.3e}, {sup.pedestal_mass_kg[j]:g}"
        lines.append(f"| {name} | {b.source if b is not None else '-'} | {load} | "
                     + " / ".join(f"{v:.3e}" for v in (k[0, 0], k[0, 1], k[1, 0], k[1, 1])) + " | "
                     + " / ".join(f"{v:.3e}" for v in (c[0, 0], c[0, 1], c[1, 0], c[1, 1])) + f" | {pedestal} |")
    return lines


def two_plane_mode_table(modes: Sequence[dict]) -> list[str]:
    """One row per mode of ``model.two_plane_modes.two_plane_mode_shapes``: speed, whirl, the
    direction and place of its largest deflection."""
    if not modes:
        return ["No critical speed in the speed range: no mode shape."]
    lines = ["| mode | Nc [rpm] | whirl | largest deflection (1) | stations whirling forward / backward / linear |",
             "| --- | --- | --- | --- | --- |"]
    for i, m in enumerate(modes, 1):
        k = int(np.argmax(np.abs(np.asarray(m["y"]))))
        counts = " / ".join(str(m["station_whirl"].count(w)) for w in ("forward", "backward", "linear"))
        lines.append(f"| {i} | {m['speed_rpm']:.1f} | {m['whirl']} | {m['plane']} at x = {m['position_m'][k]:.3f} m | {counts} |")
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


def campbell_table(result: dict, operating_speed_rpm: float, command: str) -> list[str]:
    """The 1X crossings of :func:`model.lateral_tmm_campbell.campbell`'s ``result`` by whirl, each with its
    margin from the operating speed ``100 |N - Nc| / N`` [%], and the command that prints the data."""
    lines = [f"1X crossings of the Campbell diagram (the synchronous critical speeds, by whirl); its data, `campbell.json`, "
             f"is what `{command}` prints. "
             "The shaded bands are the API 684 separation-margin bands of the unbalance response's criticals (the "
             "separation-margin table above): unbalance excites forward whirl; a backward crossing of an isotropic "
             "rotor shows no unbalance response.", "",
             "| whirl | 1X crossing [rpm] | margin from the operating speed [%] |", "| --- | --- | --- |"]
    for whirl, crossings in result["crossings_rpm"].items():
        for nc in crossings:
            lines.append(f"| {whirl} | {nc:.1f} | {100 * abs(operating_speed_rpm - nc) / operating_speed_rpm:.1f} |")
    if len(lines) == 4:
        lines.append("| - | no crossing in the diagram's speed range | - |")
    return lines


def stability_table(result: dict, limit) -> list[str]:
    """The screening (``model.stability.screening_json``) and its API 684 Level I limits
    (:class:`model.api684.Level1Limit`) as Markdown."""
    def value(v) -> str:
        return "-" if v is None else _fmt(v, ".4g")

    mode, rotor_onset = result["first_forward_mode"], result["rotor_onset"]
    lines = [f"Cross-coupled stiffness `k_xy = +q`, `k_yx = -q` at x = {result['position_m']:.3f} m (the impeller), the "
             f"first forward mode's log decrement at {result['speed_rpm']:.0f} rpm (two-plane TMM damped modes; its data, "
             "`stability.json`, is what `blower-model stability ROTOR --json` prints). API 684 Level I (2nd ed. Sec. 6.8.5; API 617 "
             "Sec. 2.6.5; not in standards.md, known from secondary sources) asks for a Level II analysis where "
             "`Q_0 / Q_A < 2` or the log decrement at `Q_A` is below 0.1; `Q_A`, the anticipated cross-coupling "
             "(Wachel's formula: rated power, gas density ratio, impeller diameter and restriction), is not in a "
             "rotor file: the largest `Q_A` that passes both is listed for the engineer to compare. The ratio is taken "
             "on the lower of two onsets: the first forward mode's (API 684's `Q_0`) and the rotor's, where any of its "
             "lowest modes loses stability (on an overhung impeller that can be a higher forward mode, first); the "
             "log-decrement criterion on the first forward mode.", "",
             "| quantity | value |", "| --- | --- |",
             f"| first forward mode, q = 0 | {value(mode['frequency_hz'])} Hz, log decrement {value(mode['log_decrement'])} |",
             f"| onset of instability q0 [N/m] | {value(result['onset_cross_coupling_n_m'])} |",
             f"| the rotor loses stability (any of its lowest {rotor_onset['modes_watched']} modes) at q [N/m] | "
             + (f"{value(rotor_onset['cross_coupling_n_m'])}: its {rotor_onset['whirl']} mode at {value(rotor_onset['frequency_hz'])} Hz"
                if rotor_onset["cross_coupling_n_m"] is not None else "-") + " |",
             f"| Level I ratio limit: the lower onset / 2 [N/m] | {value(limit.ratio_limit_n_m)} |",
             f"| Level I log-decrement limit: q where it falls to 0.1 [N/m] (linear between the curve's points) | "
             f"{value(limit.decrement_limit_n_m)} |",
             "| largest Q_A passing Level I [N/m] | "
             + ("beyond the curve's range" if limit.largest_n_m is None else f"{limit.largest_n_m:.4g}") + " |", "",
             "| q [N/m] | log decrement, first forward mode | least stable mode |", "| --- | --- | --- |"]
    for q, d, least in zip(result["curve"]["cross_coupling_n_m"], result["curve"]["log_decrement"],
                           result["curve"]["least_log_decrement"]):
        lines.append(f"| {q:.4g} | {'-' if d is None else f'{d:+.4f}'} | {'-' if least is None else f'{least:+.4f}'} |")
    return lines


#: An orbit whose semi-minor axis is within this fraction of its semi-major axis is a circle: no tilt.
CIRCLE_RTOL = 1e-6


def orbit_table(rows: Sequence[dict], speed_rpm: float) -> list[str]:
    """Orbit ellipses of the stations of ``model.report.orbit_rows`` at ``speed_rpm``."""
    lines = [f"Unbalance-response orbits at the operating speed {speed_rpm:.0f} rpm (two-plane TMM, the reference "
             "unbalance; 0-peak): semi-axes of the ellipse, tilt of its major axis from x (0 deg, the keyphasor "
             "probe) towards y (90 deg, in the direction of rotation), whirl; a sensor reads the orbit's projection "
             "on its own direction, `X cos(angle) + Y sin(angle)`, in its own quantity (a housing sensor: its pedestal's "
             "orbit).", "",
             "| where | x [m] | semi-major [um] | semi-minor [um] | tilt [deg] | whirl | sensor reading (angle) |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        tilt = "circle" if r["major_m"] - r["minor_m"] <= CIRCLE_RTOL * r["major_m"] else f"{r['tilt_deg']:.1f}"
        reading = ", ".join(f"{name} {v:.4g} {unit} ({angle:g} deg)" for name, v, unit, angle in r["readings"]) or "-"
        lines.append(f"| {' / '.join(r['names'])} | {r['position_m']:.3f} | {r['major_m'] * 1e6:.3f} | "
                     f"{r['minor_m'] * 1e6:.3f} | {tilt} | {r['whirl']} | {reading} |")
    return lines
