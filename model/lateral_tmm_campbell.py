"""Campbell diagram of the two-plane TMM (``model.lateral_tmm``): damped natural frequencies, damping
ratio, log decrement and whirl of the lowest modes at each spin speed, and the synchronous (1X)
critical speeds where the 1X line crosses them (API 684 Sec. 2.6-2.8).

Crossings: the undamped synchronous critical speeds (``lateral_tmm.synchronous_critical_speeds``),
by whirl. With cross-coupled supports the undamped synchronous problem is not real; there the
crossings are where a damped mode's frequency meets the 1X line, ``60 f_d(Omega) = Omega`` [rpm],
interpolated linearly between the diagram's speeds, with the whirl of the mode at the nearer speed.
A straight-line (``linear``) critical, of a rotor without gyroscopic moments on anisotropic
supports, is listed under ``linear``, a key present only when there is one.
"""

from __future__ import annotations

import numpy as np

from . import lateral_tmm
from .rotor import Rotor

#: Most speeds and modes of one diagram (each speed x mode is a column of every Riccati sweep).
MAX_CAMPBELL_SPEEDS, MAX_CAMPBELL_MODES = 2001, 40


def _json_list(values) -> list:
    """Floats with NaN (a mode not found at that speed) as JSON null."""
    return [None if not np.isfinite(v) else float(v) for v in values]


def _damped_crossings(modes) -> dict[str, list[float]]:
    """Where ``60 frequency_hz`` meets ``speed_rpm`` on each mode's curve (module docstring)."""
    out: dict[str, list[float]] = {"forward": [], "backward": []}
    speed = modes.speed_rpm
    for j in range(modes.frequency_hz.shape[1]):
        g = 60.0 * modes.frequency_hz[:, j] - speed
        k = np.flatnonzero(np.isfinite(g[:-1]) & np.isfinite(g[1:]) & (np.sign(g[:-1]) * np.sign(g[1:]) <= 0)
                           & (g[:-1] != 0))
        for i in k:
            at = speed[i] - g[i] * (speed[i + 1] - speed[i]) / (g[i + 1] - g[i])
            name = modes.whirl[i if abs(at - speed[i]) <= abs(speed[i + 1] - at) else i + 1, j]
            out.setdefault(name, []).append(float(at))
    return {k: sorted(v) for k, v in out.items()}


def campbell(rotor: Rotor, speed_rpm, n_modes: int = 8) -> dict:
    """The Campbell diagram as the issue's JSON object: ``speed_rpm``, ``modes`` (per mode, lowest
    first at each speed: ``frequency_hz``, ``whirl``, ``damping_ratio``, ``log_decrement``, one
    value per speed), ``crossings_rpm`` {``forward``, ``backward``} (module docstring)."""
    speeds = np.asarray(speed_rpm, dtype=float)
    tp = lateral_tmm.two_plane_rotor(rotor)
    modes = lateral_tmm.damped_modes(tp, speeds, n_modes)
    if tp.cross_coupled:
        crossings = _damped_crossings(modes)
    else:
        crossings = {"forward": [], "backward": []}
        for c in lateral_tmm.synchronous_critical_speeds(tp, (max(speeds.min(), 1.0), speeds.max())):
            crossings.setdefault(c.whirl, []).append(c.speed_rpm)
    return {
        "speed_rpm": speeds.tolist(),
        "modes": [{"frequency_hz": _json_list(modes.frequency_hz[:, j]),
                   "whirl": [w or None for w in modes.whirl[:, j]],
                   "damping_ratio": _json_list(modes.damping_ratio[:, j]),
                   "log_decrement": _json_list(modes.log_decrement[:, j])} for j in range(n_modes)],
        "crossings_rpm": crossings,
    }


def format_table(result: dict) -> str:
    """The diagram as text: one row per speed, each mode's frequency [Hz], whirl (F/B/L) and log decrement."""
    letter = {"forward": "F", "backward": "B", "linear": "L", None: "-"}
    head = "speed_rpm " + " ".join(f"{'mode ' + str(j + 1):>17}" for j in range(len(result["modes"])))
    rows = [head]
    for i, speed in enumerate(result["speed_rpm"]):
        cells = []
        for m in result["modes"]:
            f, d = m["frequency_hz"][i], m["log_decrement"][i]
            cells.append(f"{'-':>17}" if f is None else f"{f:8.2f} {letter[m['whirl'][i]]} {d:+6.3f}")
        rows.append(f"{speed:9.0f} " + " ".join(cells))
    crossings = result["crossings_rpm"]
    rows.append("1X crossings [rpm]: " + "; ".join(f"{k} " + ", ".join(f"{v:.1f}" for v in vals) for k, vals in crossings.items()))
    rows.append("columns: damped natural frequency [Hz], whirl (F forward, B backward, L linear), log decrement")
    return "\n".join(rows)
