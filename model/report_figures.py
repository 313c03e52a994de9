"""The report's figures: Bode plot and Campbell diagram with the API 684 bands, stability screening
with the API 684 Level I limits, orbits at the operating speed, mode shapes, rotor sketch.

Each function takes precomputed data and returns a ``matplotlib.figure.Figure`` (no pyplot, no
global state), so a test can read the artists before anything is saved. Plotting lives here only;
the numerics never import matplotlib.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from .api684 import LEVEL1_MIN_LOG_DECREMENT, Level1Limit, SeparationMargin
from .phase import QUANTITY_UNITS
from .response_map import ResponseMap
from .rotor import Rotor

#: ``gid`` of the artists a reader (or a test) looks for.
GID_BAND = "api684-band"
GID_HALF_POWER = "half-power"
GID_OPERATING = "operating-speed"
GID_CRITICAL = "critical-speed"
GID_MODE = "campbell-mode"          # one line per mode (its frequency at each speed)
GID_1X = "1x-line"
GID_CROSSING = "1x-crossing"
GID_LOG_DECREMENT = "log-decrement"
GID_LEVEL1 = "api684-level1"        # the 0.1 log-decrement line
GID_LEAST_STABLE = "least-stable"    # the least stable mode's log decrement
GID_ONSET = "onset"                 # q0, and q0 / 2 (ratio 2)
GID_ORBIT = "orbit"
GID_MODE_SHAPE = "mode-shape"       # one line per two-plane mode and direction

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
    for ax in (ax_a, ax_p):
        _bands(ax, margins, legend=ax is ax_a)
    for k, (m, (n1, n2)) in enumerate(zip(margins, rmap.half_power_speeds_rpm)):
        low, high = m.band_rpm
        for ax in (ax_a, ax_p):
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


def two_plane_modes_figure(rotor: Rotor, modes: Sequence[dict]) -> Figure:
    """The two-plane model's mode shapes (``model.two_plane_modes.two_plane_mode_shapes``): the x and
    the y deflection of each mode (each direction's real shape, ``two_plane_modes.direction_shape``:
    the mode's phasors normalized to a largest ``|X|`` or ``|Y|`` of 1; x and y are in phase or in
    quadrature, the legend says each direction's phase) above the rotor sketch."""
    from .two_plane_modes import direction_shape

    fig = Figure(figsize=(10, 8.5))
    ax_x, ax_y, ax_s = fig.subplots(3, 1, sharex=True, gridspec_kw={"height_ratios": [2, 2, 1]})
    for i, m in enumerate(modes, 1):
        color = f"C{(i - 1) % 10}"
        for ax, name in ((ax_x, "x"), (ax_y, "y")):
            shape, phase = direction_shape(np.asarray(m[f"{name}_re"]) + 1j * np.asarray(m[f"{name}_im"]))
            ax.plot(m["position_m"], shape, marker=".", color=color, gid=GID_MODE_SHAPE,
                    label=f"mode {i}: {m['speed_rpm']:.0f} rpm, {m['whirl']}, phase {phase:+.0f} deg")
    for ax, name in ((ax_x, "x (0 deg)"), (ax_y, "y (90 deg, direction of rotation)")):
        ax.axhline(0, color="k", lw=0.5)
        ax.set_ylabel(f"{name}")
        ax.grid(True, alpha=0.3)
        if modes:
            ax.legend(fontsize=7, loc="upper right")
    ax_x.set_title("undamped synchronous mode shapes of the two-plane model (largest |X| or |Y| = 1; each direction "
                   "with its phase)", fontsize=10)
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


_WHIRL_STYLE = {"forward": ("tab:blue", "^"), "backward": ("tab:orange", "v"), "linear": ("tab:green", "o")}


def _bands(ax, margins: Sequence[SeparationMargin], legend: bool = True) -> None:
    """The API 684 separation-margin band of each critical (``margins[i].band_rpm``), shaded."""
    for k, m in enumerate(margins):
        ax.axvspan(*m.band_rpm, color=_BAND_COLOR, alpha=0.18, lw=0, gid=GID_BAND,
                   label="API 684 separation-margin band" if k == 0 and legend else None)


def campbell_figure(result: dict, operating_speed_rpm: float, margins: Sequence[SeparationMargin], title: str) -> Figure:
    """Campbell diagram of :func:`model.lateral_tmm_campbell.campbell`'s ``result`` (the command's JSON):
    each mode's damped natural frequency [Hz] against the speed [rpm], marked by whirl at each speed,
    the 1X line ``f = N / 60``, its crossings by whirl, the operating speed and the API 684 bands of
    the unbalance response's criticals (``margins``, the Bode plot's)."""
    fig = Figure(figsize=(10, 6))
    ax = fig.subplots()
    speed = np.asarray(result["speed_rpm"], dtype=float)
    seen = set()
    for j, mode in enumerate(result["modes"]):
        freq = np.array([np.nan if f is None else f for f in mode["frequency_hz"]])
        ax.plot(speed, freq, color="0.45", lw=1.0, gid=GID_MODE, label="damped natural frequency" if j == 0 else None)
        for whirl, (color, marker) in _WHIRL_STYLE.items():
            at = np.array([w == whirl for w in mode["whirl"]])
            if at.any():
                ax.plot(speed[at], freq[at], ls="none", marker=marker, ms=4, color=color,
                        label=f"{whirl} whirl" if whirl not in seen else None)
                seen.add(whirl)
    ax.plot(speed, speed / 60.0, color="k", lw=1.4, gid=GID_1X, label="1X (f = N / 60)")
    for whirl, crossings in result["crossings_rpm"].items():
        color, marker = _WHIRL_STYLE.get(whirl, ("k", "s"))
        nc = np.asarray(crossings, dtype=float)
        ax.plot(nc, nc / 60.0, ls="none", marker=marker, ms=9, mfc="white", mec=color, mew=1.6, gid=GID_CROSSING,
                label=f"1X crossing, {whirl}" if nc.size else None)
    _bands(ax, margins)
    ax.axvline(operating_speed_rpm, color="tab:red", lw=1.6, gid=GID_OPERATING,
               label=f"operating speed {operating_speed_rpm:.0f} rpm")
    top_1x = speed[-1] / 60.0
    ax.set_xlim(speed[0], speed[-1])
    ax.set_ylim(0.0, 1.5 * top_1x)   # the modes that 1X can meet, and some above
    ax.set_xlabel("speed [rpm]")
    ax.set_ylabel("damped natural frequency [Hz]")
    ax.set_title(title, fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", fontsize=8, framealpha=0.9)
    fig.tight_layout()
    return fig


def stability_figure(result: dict, limit: Level1Limit) -> Figure:
    """Log decrement of the first forward mode and of the least stable mode against the cross-coupling
    ``q`` at the impeller (``model.stability.screening_json``'s ``result``, the command's JSON), the API
    684 Level I line (log decrement 0.1), both onsets and the lower one's half (``limit``,
    :func:`model.api684.level1_limit` on ``model.stability.governing_onset_n_m``)."""
    fig = Figure(figsize=(10, 5))
    ax = fig.subplots()
    q = np.asarray(result["curve"]["cross_coupling_n_m"], dtype=float)
    delta = np.array([np.nan if d is None else d for d in result["curve"]["log_decrement"]])
    least = np.array([np.nan if d is None else d for d in result["curve"]["least_log_decrement"]])
    ax.plot(q, delta, marker="o", color="tab:blue", gid=GID_LOG_DECREMENT,
            label=f"first forward mode at {result['speed_rpm']:.0f} rpm")
    ax.plot(q, least, marker=".", color="tab:orange", ls="--", gid=GID_LEAST_STABLE,
            label=f"least stable of the lowest {result['rotor_onset']['modes_watched']} modes")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.axhline(LEVEL1_MIN_LOG_DECREMENT, color="tab:red", ls="--", lw=1.2, gid=GID_LEVEL1,
               label=f"API 684 Level I: log decrement >= {LEVEL1_MIN_LOG_DECREMENT:g} at Q_A")
    onset, rotor_onset = result["onset_cross_coupling_n_m"], result["rotor_onset"]
    if onset is not None:
        ax.axvline(onset, color="k", ls=":", lw=1.2, gid=GID_ONSET, label=f"first forward mode's onset q0 = {onset:.3g} N/m")
    if rotor_onset["cross_coupling_n_m"] is not None and rotor_onset["cross_coupling_n_m"] != onset:
        ax.axvline(rotor_onset["cross_coupling_n_m"], color="tab:orange", ls=":", lw=1.2, gid=GID_ONSET,
                   label=f"rotor's onset {rotor_onset['cross_coupling_n_m']:.3g} N/m ({rotor_onset['whirl']}, "
                         f"{rotor_onset['frequency_hz']:.1f} Hz)")
    if limit.ratio_limit_n_m is not None:
        ax.axvline(limit.ratio_limit_n_m, color="tab:purple", ls="-.", lw=1.2, gid=GID_ONSET,
                   label=f"lower onset / 2 = {limit.ratio_limit_n_m:.3g} N/m (API 684 Level I: Q_A <= q0 / 2)")
    if limit.largest_n_m is not None:
        ax.axvspan(0.0, limit.largest_n_m, color="tab:green", alpha=0.12, lw=0,
                   label=f"Q_A passing both: <= {limit.largest_n_m:.3g} N/m")
    ax.set_xlim(q[0], q[-1])
    ax.set_xlabel(f"cross-coupled stiffness q at x = {result['position_m']:.3f} m [N/m] (k_xy = +q, k_yx = -q)")
    ax.set_ylabel("log decrement [-]")
    ax.set_title("stability screening in the manner of API 684 Level I (two-plane TMM damped modes)", fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=8, framealpha=0.9)
    fig.tight_layout()
    return fig


def orbits_figure(position_m, major_m, minor_m, named: Sequence[tuple[str, int, complex, complex]],
                  speed_rpm: float) -> Figure:
    """Unbalance-response orbits at one speed: the semi-major and semi-minor axes [m, 0-peak] along the
    shaft (``position_m``, ``major_m``, ``minor_m`` per station) above the orbit ellipses
    ``(Re(X e^{i W t}), Re(Y e^{i W t}))`` of the ``named`` stations ``(name, station, X, Y)`` side by
    side, each scaled to its own semi-major axis (printed under it): x to the right, y up, so that
    forward whirl runs counter-clockwise; the dot at t = 0 (the keyphasor), the arrow the direction."""
    fig = Figure(figsize=(10, 6.5))
    ax, axe = fig.subplots(2, 1, gridspec_kw={"height_ratios": [3, 2]})
    um = 1e6
    ax.plot(position_m, np.asarray(major_m) * um, color="tab:blue", marker=".", label="semi-major axis")
    ax.plot(position_m, np.asarray(minor_m) * um, color="tab:orange", ls="--", marker=".", label="semi-minor axis")
    for name, k, _, _ in named:
        ax.annotate(name, (position_m[k], major_m[k] * um), xytext=(0, 5), textcoords="offset points", ha="center",
                    fontsize=7)
    ax.set_xlabel("axial position [m]")
    ax.set_ylabel("orbit [um, 0-peak]")
    ax.set_title(f"unbalance-response orbits at {speed_rpm:.0f} rpm (two-plane TMM, reference unbalance)", fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    t = np.linspace(0.0, 2 * np.pi, 181)
    for i, (name, k, x, y) in enumerate(named):
        scale = major_m[k] if major_m[k] > 0 else 1.0
        path_x, path_y = (np.real(v * np.exp(1j * t)) / scale for v in (x, y))
        centre = 2.6 * i
        axe.plot(centre + path_x, path_y, color="tab:blue", gid=GID_ORBIT)
        axe.plot(centre + path_x[0], path_y[0], "o", color="k", ms=4)
        axe.annotate("", (centre + path_x[10], path_y[10]), (centre + path_x[0], path_y[0]),
                     arrowprops={"arrowstyle": "->", "color": "tab:red"})
        axe.annotate(f"{name}\n{major_m[k] * um:.3g} um", (centre, -1.15), ha="center", va="top", fontsize=7)
    axe.set_xlim(-1.4, 2.6 * max(len(named) - 1, 0) + 1.4)
    axe.set_ylim(-1.9, 1.2)
    axe.set_aspect("equal")
    axe.axis("off")
    fig.tight_layout()
    return fig
