"""The model report: Bode plots, mode shapes, a rotor sketch and a critical-speed table (PNG + Markdown).

Plotting lives here only; the numerics never import matplotlib.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .critical_speeds import critical_speeds_rpm, mode_shapes
from .response import bearing_dynamic_force_n, compute_response_map
from .rotor import Rotor

#: The paper's computed bending stiffness of a 30218 bearing [N m/rad] (paper Section 3.1).
PAPER_BENDING_STIFFNESS_N_M_RAD = 6.38e4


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


def _sketch(ax, rotor: Rotor) -> None:
    st = rotor.stations
    x = st.position_m
    ei = st.field_ei_n_m2
    diameter = (64 * ei / (np.pi * 2.06e11)) ** 0.25  # display only: nominal-steel diameter from EI
    for x0, x1, d in zip(x[:-1], x[1:], diameter):
        ax.add_patch(__import__("matplotlib.patches").patches.Rectangle((x0, -d / 2), x1 - x0, d, color="0.6"))
    span = max(diameter.max() * 4, 0.2)
    for name, k in rotor.disk_stations.items():
        ax.plot([x[k], x[k]], [-span / 2, span / 2], color="tab:blue", lw=4)
        ax.annotate(name, (x[k], span / 2), ha="center", va="bottom", fontsize=8)
    for b in rotor.bearings:
        ax.plot(b.position_m, -diameter.max(), marker="^", ms=12, color="tab:red")
        ax.annotate(b.name, (b.position_m, -diameter.max()), xytext=(0, -18), textcoords="offset points", ha="center", fontsize=8)
    for s in rotor.sensors:
        ax.plot(s.position_m, diameter.max(), marker="v", ms=7, color="tab:green")
    ax.set_ylim(-span * 0.8, span * 0.8)
    ax.set_xlim(x[0] - 0.05, x[-1] + 0.05)
    ax.set_xlabel("axial position [m]")
    ax.set_yticks([])
    ax.set_title(f"{rotor.name}: shaft (grey), disks (blue), bearings (red), sensors (green)")


def write_report(rotor: Rotor, out_dir: Path, variants=()) -> list[Path]:
    """Write ``bode.png``, ``modes.png``, ``rotor.png`` and ``report.md`` into ``out_dir``;
    ``variants`` are extra ``(label, Rotor)`` rows of the critical-speed table."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    rmap = compute_response_map(rotor)
    paths = []

    fig, (ax_a, ax_p) = plt.subplots(2, 1, figsize=(9, 7), sharex=True)
    for i, name in enumerate(rmap.sensor_names):
        acc = rmap.acceleration_m_s2[i]
        ax_a.semilogy(rmap.speed_rpm, np.abs(acc), label=name)
        ax_p.plot(rmap.speed_rpm, np.rad2deg(np.unwrap(np.angle(acc))), label=name)  # unwrapped: no 360 deg jumps
    # four decades below the largest response: the W^2 rise from standstill would squeeze the peaks
    ax_a.set_ylim(np.abs(rmap.acceleration_m_s2).max() * 1e-4, np.abs(rmap.acceleration_m_s2).max() * 3)
    for nc, af in zip(rmap.critical_speeds_rpm, rmap.amplification_factors):
        for ax in (ax_a, ax_p):
            ax.axvline(nc, color="k", ls="--", lw=0.8)
        ax_a.annotate(f"{nc:.0f} rpm\nAF {af:.1f}", (nc, ax_a.get_ylim()[1]), ha="left", va="top", fontsize=8)
    for ax in (ax_a, ax_p):
        ax.axvline(rotor.working_speed_rpm, color="tab:red", lw=0.8)
    ax_a.set_ylabel("1X acceleration [m/s^2, 0-peak]")
    ax_p.set_ylabel("phase [deg]")
    ax_p.set_xlabel("speed [rpm]")
    ax_a.set_title(f"{rotor.name}: unbalance response, {rmap.reference_unbalance_kg_m * 1e6:.0f} g mm reference unbalance")
    ax_a.legend()
    fig.tight_layout()
    paths.append(out_dir / "bode.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)

    fig, (ax_m, ax_s) = plt.subplots(2, 1, figsize=(9, 7), gridspec_kw={"height_ratios": [2, 1]}, sharex=True)
    for i, m in enumerate(mode_shapes(rotor), 1):
        ax_m.plot(m["position_m"], m["y"], marker=".", label=f"mode {i}: {m['speed_rpm']:.0f} rpm")
    ax_m.axhline(0, color="k", lw=0.5)
    ax_m.set_ylabel("Y (normalized, max |Y| = 1)")
    ax_m.set_title("undamped lateral mode shapes (TMM, paper Eq. 16 initial vector)")
    ax_m.legend()
    _sketch(ax_s, rotor)
    fig.tight_layout()
    paths.append(out_dir / "modes.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(9, 3))
    _sketch(ax, rotor)
    fig.tight_layout()
    paths.append(out_dir / "rotor.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)

    lines = [f"# Model report: {rotor.name}", "", f"Source: `{rotor.source}`. Undamped lateral critical speeds "
             "(torsional and axial modes are not modelled). Amplitudes are 0-peak.", "",
             "| case | critical speeds [rpm] | change vs point support [%] |", "| --- | --- | --- |"]
    for row in bending_stiffness_table(rotor, variants):
        ncs = ", ".join(f"{v:.1f}" for v in row["critical_speeds_rpm"])
        ch = ", ".join(f"{v:+.2f}" for v in row["change_vs_point_support_pct"])
        lines.append(f"| {row['case']} | {ncs} | {ch} |")
    lines += ["", "| critical [rpm] | AF (API 684 half-power) | N1 [rpm] | N2 [rpm] |", "| --- | --- | --- | --- |"]
    for nc, af, (n1, n2) in zip(rmap.critical_speeds_rpm, rmap.amplification_factors, rmap.half_power_speeds_rpm):
        lines.append(f"| {nc:.1f} | {af:.2f} | {n1:.1f} | {n2:.1f} |")
    lines += ["", "| bearing | source | load [N] | k_t [N/m] | k_r [N m/rad] | C [N s/m] |", "| --- | --- | --- | --- | --- | --- |"]
    for b in rotor.bearings:
        load = f"{b.radial_load_n:.0f}" if b.radial_load_n else "-"
        lines.append(f"| {b.name} | {b.source} | {load} | {b.radial_stiffness_n_m:.3e} | {b.bending_stiffness_n_m_rad:.3e} | {b.damping_n_s_m:.3e} |")
    speeds = np.concatenate([[rotor.working_speed_rpm], rmap.critical_speeds_rpm])
    forces = bearing_dynamic_force_n(rotor, speeds)
    lines += ["", "Dynamic bearing force for the reference unbalance (0-peak [N]) beside the static load: where it",
              "exceeds the static load the load zone reverses and the linearised bearing coefficients are an",
              "approximation.", "",
              "| bearing | static load [N] | " + " | ".join(f"at {s:.0f} rpm" for s in speeds) + " |",
              "| --- | --- | " + " | ".join("---" for _ in speeds) + " |"]
    for b in rotor.bearings:
        load = f"{b.radial_load_n:.0f}" if b.radial_load_n else "-"
        lines.append(f"| {b.name} | {load} | " + " | ".join(f"{f:.0f}" for f in forces[b.name]) + " |")
    lines += ["", "![Bode](bode.png)", "", "![Modes](modes.png)", ""]
    paths.append(out_dir / "report.md")
    paths[-1].write_text("\n".join(lines))
    return paths
