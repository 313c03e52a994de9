"""The calibration's before/after Bode plot (``blower-model calibrate``).

Takes precomputed curves (``model.calibrate.bode_curves``) and the readings, returns the PNG bytes
(no pyplot, no global state, as ``model.report_figures``): per sensor, the measured 1X amplitude
and phase lag (dots), the model before calibration (dashed) and after (solid). Phase is the lag
behind the keyphasor (``interfaces.md`` "Phase"), unwrapped along the calibrated curve, and each
measured lag is drawn at the turn nearest that curve.
"""

from __future__ import annotations

import io

import numpy as np
from matplotlib.figure import Figure

from .calibrate import Readings
from .phase import phase_lag_deg

GID_MEASURED = "measured"
GID_BEFORE = "model-before"
GID_AFTER = "model-calibrated"


def before_after_figure(curves: dict, readings: Readings, sensor_names, critical_speeds_rpm, title: str) -> Figure:
    fig = Figure(figsize=(10, 8))
    ax_a, ax_p = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [3, 2]})
    grid = curves["speed_rpm"]
    for s, name in enumerate(sensor_names):
        color = f"C{s}"
        sel = readings.sensor == s
        speed, phasor = readings.speed_rpm[sel], readings.phasor[sel]
        after_lag = np.rad2deg(np.unwrap(-np.angle(curves["after"][s])))
        before_lag = np.rad2deg(np.unwrap(-np.angle(curves["before"][s])))
        before_lag += 360.0 * np.round((after_lag[0] - before_lag[0]) / 360.0)
        ref = np.interp(speed, grid, after_lag)
        lag = phase_lag_deg(phasor)
        lag = lag + 360.0 * np.round((ref - lag) / 360.0)
        ax_a.semilogy(speed, np.abs(phasor), ".", ms=2.5, color=color, alpha=0.5, gid=GID_MEASURED,
                      label=f"{name} measured")
        ax_a.semilogy(grid, np.abs(curves["before"][s]), "--", lw=1.0, color=color, gid=GID_BEFORE,
                      label=f"{name} model before")
        ax_a.semilogy(grid, np.abs(curves["after"][s]), "-", lw=1.4, color=color, gid=GID_AFTER,
                      label=f"{name} calibrated")
        ax_p.plot(speed, lag, ".", ms=2.5, color=color, alpha=0.5, gid=GID_MEASURED)
        ax_p.plot(grid, before_lag, "--", lw=1.0, color=color, gid=GID_BEFORE)
        ax_p.plot(grid, after_lag, "-", lw=1.4, color=color, gid=GID_AFTER)
    for nc in critical_speeds_rpm:
        if grid[0] <= nc <= grid[-1]:
            for ax in (ax_a, ax_p):
                ax.axvline(nc, color="k", ls=":", lw=0.8)
            ax_a.annotate(f"Nc {nc:.0f} rpm (calibrated)", (nc, 1.0), xycoords=("data", "axes fraction"),
                          xytext=(3, -3), textcoords="offset points", ha="left", va="top", fontsize=8)
    for ax in (ax_a, ax_p):
        ax.grid(True, which="major", alpha=0.3)
    ax_a.set_ylabel("1X reading, 0-peak [sensor's own unit]")
    ax_p.set_ylabel("phase lag [deg], unwrapped")
    ax_p.set_xlabel("speed [rpm]")
    ax_a.legend(fontsize=7, ncol=2, loc="lower right")
    ax_a.set_title(title)
    fig.tight_layout()
    return fig


def before_after_png(curves: dict, readings: Readings, sensor_names, critical_speeds_rpm, title: str) -> bytes:
    buf = io.BytesIO()
    before_after_figure(curves, readings, sensor_names, critical_speeds_rpm, title).savefig(buf, format="png", dpi=110)
    return buf.getvalue()
