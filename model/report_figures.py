"""The report's figures: Bode plot with the API 684 bands, mode shapes, rotor sketch.

Each function takes precomputed data and returns a ``matplotlib.figure.Figure`` (no pyplot, no
global state), so a test can read the artists before anything is saved. Plotting lives here only;
the numerics never import matplotlib.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from .api684 import SeparationMargin
from .phase import QUANTITY_UNITS
from .response_map import ResponseMap
from .rotor import Rotor

#: ``gid`` of the artists a reader (or a test) looks for.
GID_BAND = "api684-band"
GID_HALF_POWER = "half-power"
GID_OPERATING = "operating-speed"
GID_CRITICAL = "critical-speed"

_BAND_COLOR = "tab:orange"
_LABEL_BOX = {"facecolor": "white", "edgecolor": "none", "alpha": 0.75, "pad": 0.8}
#: The amplitude axis spans this many decades below the largest response: the W^2 rise from
#: standstill would otherwise squeeze the peaks.
_DECADES = 4


def bode_figure(rmap: ResponseMap, operating_speed_rpm: float, margins: Sequence[SeparationMargin],
                title: str) -> Figure:
    """Amplitude and unwrapped phase of every sensor, the API 684 band of each critical (shaded;
    ``margins[i].band_rpm``), the half-power points N1 / N2 of the map and the operating speed."""
    fig = Figure(figsize=(10, 8))
    ax_a, ax_p = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [3, 2]})
    amplitude = np.abs(np.array([rmap.sensor_phasor(name) for name in rmap.sensor_names]))
    for i, name in enumerate(rmap.sensor_names):
        ax_a.semilogy(rmap.speed_rpm, amplitude[i], lw=1.4, label=f"sensor {name}")
        # lag behind the keyphasor in the sensor's own quantity (interfaces.md "Phase"), unwrapped
        lag_deg = np.rad2deg(np.unwrap(np.deg2rad(rmap.sensor_phase_lag_deg(name))))
        ax_p.plot(rmap.speed_rpm, lag_deg, lw=1.4, label=f"sensor {name}")
    top = amplitude.max() * 6
    ax_a.set_ylim(amplitude.max() * 10.0**-_DECADES, top)
    for k, (m, (n1, n2)) in enumerate(zip(margins, rmap.half_power_speeds_rpm)):
        low, high = m.band_rpm
        for ax in (ax_a, ax_p):
            ax.axvspan(low, high, color=_BAND_COLOR, alpha=0.18, lw=0, gid=GID_BAND,
                       label="API 684 separation-margin band" if k == 0 and ax is ax_a else None)
            ax.axvline(m.critical_speed_rpm, color="k", ls="--", lw=0.8, gid=GID_CRITICAL,
                       label="undamped critical speed" if k == 0 and ax is ax_a else None)
        if high > low:
            # each side's required margin at its edge, stacked so that a narrow band stays readable
            bottom = ax_a.get_ylim()[0]
            ax_a.annotate(f"SM {m.required_above_pct:.1f} %", (low, bottom), xytext=(3, 16), textcoords="offset points",
                          ha="left", va="bottom", fontsize=8, color="saddlebrown", bbox=_LABEL_BOX)
            ax_a.annotate(f"SM {m.required_below_pct:.1f} %", (high, bottom), xytext=(-3, 3), textcoords="offset points",
                          ha="right", va="bottom", fontsize=8, color="saddlebrown", bbox=_LABEL_BOX)
        af = f"{m.amplification_factor:.1f}" if np.isfinite(m.amplification_factor) else "n/a"
        ax_a.annotate(f"Nc{k + 1} = {m.critical_speed_rpm:.0f} rpm\nAF {af}",
                      (m.critical_speed_rpm, top), xytext=(3, -3), textcoords="offset points", ha="left", va="top",
                      fontsize=8, fontweight="bold")
        if np.isfinite(n1) and np.isfinite(n2):
            # on the sensor that responds most at this critical: where the reader looks
            s = int(np.argmax([np.interp(m.critical_speed_rpm, rmap.speed_rpm, a) for a in amplitude]))
            at = np.interp([n1, n2], rmap.speed_rpm, amplitude[s])
            ax_a.plot([n1, n2], at, ls="none", marker="D", ms=5, mfc="white", mec="k", gid=GID_HALF_POWER,
                      label="half-power points (AF = Nc / (N2 - N1))" if k == 0 else None)
            for label, n, y, side in (("N1", n1, at[0], "right"), ("N2", n2, at[1], "left")):
                ax_a.annotate(f"{label} {n:.0f}", (n, y), xytext=(-5 if side == "right" else 5, -2),
                              textcoords="offset points", ha=side, va="top", fontsize=7)
    for ax in (ax_a, ax_p):
        ax.axvline(operating_speed_rpm, color="tab:red", lw=1.6, gid=GID_OPERATING,
                   label=f"operating speed {operating_speed_rpm:.0f} rpm" if ax is ax_a else None)
        ax.grid(True, which="major", alpha=0.3)
    units = sorted({QUANTITY_UNITS[q].split()[0] for q in rmap.sensor_quantities}) or ["m/s^2"]
    ax_a.set_ylabel("1X acceleration [m/s^2, 0-peak]" if units == ["m/s^2"]
                    else f"1X, each sensor's own quantity [{', '.join(units)}, 0-peak]")
    ax_p.set_ylabel("phase lag [deg], unwrapped")
    ax_p.set_xlabel("speed [rpm]")
    ax_a.set_xlim(rmap.speed_rpm[0], rmap.speed_rpm[-1])
    ax_a.set_title(title, fontsize=10)
    ax_a.legend(loc="lower right", fontsize=8, framealpha=0.9)
    ax_p.legend(loc="lower left", fontsize=8, framealpha=0.9)
    fig.text(0.01, 0.005, "Shaded: operating speeds that violate API 684's separation margin SM.\nLower edge (N < Nc): "
             "SM = min(26, 10 + 17 (1 - 1/(AF - 1.5))) %; upper edge (N > Nc): SM = min(16, 17 (1 - 1/(AF - 1.5))) %.",
             fontsize=7, color="0.3")
    fig.tight_layout(rect=(0, 0.035, 1, 1))
    return fig


def modes_figure(rotor: Rotor, modes: Sequence[dict]) -> Figure:
    """Undamped lateral mode shapes above the rotor sketch."""
    fig = Figure(figsize=(10, 7))
    ax_m, ax_s = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [2, 1]})
    for i, m in enumerate(modes, 1):
        ax_m.plot(m["position_m"], m["y"], marker=".", label=f"mode {i}: {m['speed_rpm']:.0f} rpm")
    ax_m.axhline(0, color="k", lw=0.5)
    ax_m.set_ylabel("Y (normalized, max |Y| = 1)")
    ax_m.set_title("undamped lateral mode shapes (TMM, paper Eq. 16 initial vector)", fontsize=10)
    ax_m.legend(fontsize=8)
    ax_m.grid(True, alpha=0.3)
    sketch(ax_s, rotor)
    fig.tight_layout()
    return fig


def rotor_figure(rotor: Rotor) -> Figure:
    fig = Figure(figsize=(10, 3.2))
    sketch(fig.subplots(), rotor)
    fig.tight_layout()
    return fig


def sketch(ax, rotor: Rotor) -> None:
    """The shaft (grey, diameter from EI for nominal steel), disks, bearings and sensors, named."""
    st = rotor.stations
    x = st.position_m
    diameter = (64 * st.field_ei_n_m2 / (np.pi * 2.06e11)) ** 0.25  # display only
    for x0, x1, d in zip(x[:-1], x[1:], diameter):
        ax.add_patch(Rectangle((x0, -d / 2), x1 - x0, d, color="0.6"))
    dmax = diameter.max()
    span = max(dmax * 4, 0.2)
    for name, k in rotor.disk_stations.items():
        ax.plot([x[k], x[k]], [-span / 2, span / 2], color="tab:blue", lw=4)
        ax.annotate(name, (x[k], span / 2), ha="center", va="bottom", fontsize=8)
    for b in rotor.bearings:
        ax.plot(b.position_m, -dmax, marker="^", ms=12, color="tab:red")
        ax.annotate(f"bearing {b.name}", (b.position_m, -dmax), xytext=(0, -20), textcoords="offset points",
                    ha="center", fontsize=8)
    for s in rotor.sensors:
        ax.plot(s.position_m, dmax, marker="v", ms=8, color="tab:green")
        ax.annotate(s.name, (s.position_m, dmax), xytext=(0, 8), textcoords="offset points", ha="center",
                    fontsize=8, color="tab:green")
    ax.set_ylim(-span * 0.85, span * 0.85)
    ax.set_xlim(x[0] - 0.05, x[-1] + 0.05)
    ax.set_xlabel("axial position [m]")
    ax.set_yticks([])
    ax.set_title(f"{rotor.name}: shaft (grey), disks (blue), bearings (red), sensors (green)", fontsize=10)
