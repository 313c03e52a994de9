"""Mode shapes of the two-plane model at its undamped synchronous critical speeds (``blower-model
modes`` and the report for an anisotropic rotor).

The criticals are those ``blower-model critical-speeds`` prints for the rotor (the response map's
list, :func:`model.response.two_plane_map_criticals`); each carries its shape from
:func:`model.lateral_tmm.synchronous_critical_speeds`: the null vector of the Riccati matrix at the
root, carried back to every station, ``d = [x, psi_x, y, psi_y]`` (x at 0 deg, the keyphasor probe;
y at 90 deg in the direction of rotation; ``psi_x = dx/dz``, ``psi_y = dy/dz``).

Convention: the motion in the mode is ``x(t) = Re(X exp(i Omega t))``, ``y(t) = Re(Y exp(i Omega
t))``; the phasors are normalized so that the largest ``|X|`` or ``|Y|`` over the stations is 1
and real positive (``lateral_tmm.synchronous_critical_speeds`` does this). Undamped, the two
directions are then in phase or in quadrature (the real basis ``y = i y'`` of ``model.lateral_tmm``),
so each direction is one real shape times a phase of 0 or +-90 deg (:func:`direction_shape`). Each
station's orbit (an ellipse, :func:`model.lateral_tmm.station_orbits`: forward where
``Im(X conj Y) > 0``, the orbit turning from x towards y; linear for a straight line) and the mode's
whirl (``lateral_tmm.shape_whirl``, Genta 2005 Sec. 4.5) come with it.
"""

from __future__ import annotations

import numpy as np

from . import lateral_tmm
from .response import two_plane_map_criticals
from .rotor import Rotor

NORMALIZATION = "largest |X| or |Y| over the stations = 1, real positive"
CONVENTION = ("x(t) = Re(X exp(i Omega t)), y(t) = Re(Y exp(i Omega t)); x at 0 deg (the keyphasor probe), y at 90 deg "
              "in the direction of rotation; psi = dx/dz, dy/dz [rad per unit deflection]; whirl forward where the orbit "
              "turns from x towards y (Im(X conj Y) > 0)")


def direction_shape(phasor: np.ndarray) -> tuple[np.ndarray, float]:
    """One direction's deflections (n,) complex as a real shape and its phase [deg]: ``phasor = shape
    exp(i phase)`` with ``phase`` that of the largest entry (so that entry is positive); exact where the
    direction is in one phase (undamped modes, module docstring), else the projection on that phase."""
    phasor = np.asarray(phasor, dtype=complex)
    k = int(np.argmax(np.abs(phasor)))
    if phasor[k] == 0:
        return np.zeros(phasor.size), 0.0
    turn = phasor[k] / abs(phasor[k])
    return np.real(phasor / turn), float(np.degrees(np.angle(turn)))


def two_plane_mode_shapes(rotor: Rotor, two_plane: lateral_tmm.TwoPlaneRotor) -> list[dict]:
    """The mode at each critical :func:`model.response.two_plane_map_criticals` lists, ascending, as
    the ``modes --json`` entries: ``speed_rpm``, ``position_m``, ``whirl`` and ``whirl_ratio`` of the
    mode; ``x_re``, ``x_im``, ``y_re``, ``y_im`` (the phasors ``X``, ``Y``, module docstring) and
    ``psi_x_re`` ... ``psi_y_im`` (slopes) per station; ``station_whirl`` per station (its orbit's);
    and, as the single-plane entries have them, ``y`` and ``theta``: the real deflection and slope
    in the direction that holds the largest deflection (``plane``: "x" or "y"), so that a planar mode's
    ``y`` is its shape as the single-plane model draws it."""
    out = []
    for c in two_plane_map_criticals(rotor, two_plane):
        d = c.shape
        orbit = lateral_tmm.station_orbits(d[:, :, None])
        plane = 0 if np.abs(d[:, 0]).max() >= np.abs(d[:, 2]).max() else 1
        mode = {"speed_rpm": c.speed_rpm, "position_m": rotor.stations.position_m.tolist(),
                "y": d[:, 2 * plane].real.tolist(), "theta": d[:, 2 * plane + 1].real.tolist(), "plane": "xy"[plane],
                "whirl": c.whirl, "whirl_ratio": float(c.whirl_ratio), "station_whirl": orbit.whirl[:, 0].tolist()}
        for name, col in (("x", 0), ("psi_x", 1), ("y", 2), ("psi_y", 3)):
            mode[f"{name}_re"], mode[f"{name}_im"] = d[:, col].real.tolist(), d[:, col].imag.tolist()
        out.append(mode)
    return out


def format_modes(modes: list[dict]) -> str:
    """The ``blower-model modes`` table of :func:`two_plane_mode_shapes`: per mode its speed and whirl,
    per station ``X``, ``Y`` (complex, the module's convention) and the orbit's whirl."""
    lines = [f"two-plane model mode shapes ({CONVENTION}; {NORMALIZATION})"]
    for i, m in enumerate(modes, 1):
        lines.append(f"mode {i} at {m['speed_rpm']:.1f} rpm, {m['whirl']} whirl")
        for k, z in enumerate(m["position_m"]):
            x, y = complex(m["x_re"][k], m["x_im"][k]), complex(m["y_re"][k], m["y_im"][k])
            lines.append(f"  x = {z:7.3f} m   X = {x.real:+.4f}{x.imag:+.4f}i   Y = {y.real:+.4f}{y.imag:+.4f}i   "
                         f"{m['station_whirl'][k]}")
    return "\n".join(lines)
