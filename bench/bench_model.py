"""Model benchmark: response map at 8001 speeds (0..8000 rpm, step 1) at every station, critical
speeds, and a naive per-speed Python loop of the same map (explicit 4x4 products), with the ratio.

Run: ``python bench/bench_model.py``. Times are best-of-N wall times on this machine; the ratio
against the naive loop, measured in the same process, is the figure to compare across machines.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from _timing import best

import model
from model.response import station_response
from model.tmm import field_matrix
from model.units import rpm_to_rad_s

ROTOR = Path(__file__).resolve().parents[1] / "model" / "rotors" / "air_blower.toml"


def naive_map(rotor, speeds_rpm):
    """One speed at a time: extended 5x5 transfer matrices multiplied in Python (the baseline)."""
    st = rotor.stations
    out = np.empty((st.n_stations, speeds_rpm.size), dtype=complex)
    for j, w in enumerate(rpm_to_rad_s(speeds_rpm)):
        mats, t = [], np.eye(5, dtype=complex)
        for i in range(st.n_stations):
            s = np.eye(5, dtype=complex)
            s[2, 1] = st.k_r_n_m_rad[i] - st.inertia_kg_m2[i] * w * w
            s[3, 0] = -(st.k_t_n_m[i] + 1j * w * st.c_n_s_m[i] - st.mass_kg[i] * w * w)
            s[3, 4] = st.unbalance_kg_m[i] * w * w
            mats.append(t)
            t = s @ t
            if i < st.n_stations - 1:
                f = np.eye(5, dtype=complex)
                f[:4, :4] = field_matrix(st.field_length_m[i], st.field_ei_n_m2[i])
                t = f @ t
        a = t[2:4, :2]
        x0 = np.linalg.solve(a, -t[2:4, 4])
        v0 = np.array([x0[0], x0[1], 0, 0, 1])
        out[:, j] = [(m @ v0)[0] for m in mats]
    return out


def main():
    rotor = model.load_rotor(ROTOR)
    speeds = np.linspace(0.0, 8000.0, 8001)
    t_map = best(lambda: station_response(rotor, speeds), 7)
    t_crit = best(lambda: model.critical_speeds_rpm(rotor), 7)
    t_full = best(lambda: model.compute_response_map(rotor), 3)
    sub = speeds[::20]
    t_naive_sub = best(lambda: naive_map(rotor, sub), 1)
    t_naive = t_naive_sub * speeds.size / sub.size
    np.testing.assert_allclose(naive_map(rotor, sub[1:50]), station_response(rotor, sub[1:50]), rtol=1e-8)
    print(f"rotor: {rotor.name}, {rotor.stations.n_stations} stations, {speeds.size} speeds")
    print(f"vectorized map, every station:  {t_map * 1e3:8.2f} ms   (aim <= 50 ms)")
    print(f"critical speeds (scan + polish): {t_crit * 1e3:8.2f} ms   (aim <= 10 ms)")
    print(f"full ResponseMap (+AF, refined grid): {t_full * 1e3:8.2f} ms")
    print(f"naive per-speed loop (extrapolated from {sub.size} speeds): {t_naive * 1e3:8.1f} ms")
    print(f"ratio naive / vectorized: {t_naive / t_map:.0f}x")


if __name__ == "__main__":
    main()
