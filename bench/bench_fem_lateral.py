"""Two-plane FE reference benchmark (the baseline the two-plane TMM is to beat): damped modes at 200
spin speeds x 8 modes and the synchronous critical speeds, on the reference rotor (gyroscopic) and
on a 1 600-station rotor (uniform 4 m, 100 mm shaft, one 10 kg disk, 5 bearings of 1e12 N/m).

Baselines in the same run: one dense QZ of the reference rotor's state-space pencil (what a direct
dense eigen solve costs per speed) and one sparse LU solve of the forced response on the same
stations (the cheapest direct FE solve). Run: ``python bench/bench_fem_lateral.py``.
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import scipy.linalg as la
from _timing import best

from model.fem_lateral import assemble_lateral
from model.lateral_modes import damped_modes, synchronous_critical_speeds
from model.lateral_response import unbalance_response
from model.rotor import build_rotor
from model.rotor_file import load_rotor_file, parse_rotor_file

ROTOR = Path(__file__).resolve().parents[1] / "model" / "rotors" / "air_blower.toml"
SPEEDS_RPM = np.linspace(0.0, 8000.0, 200)


def many_supports(stations: int) -> dict:
    """The issue-10 rotor: uniform 4 m, 100 mm steel shaft, a 10 kg disk, 5 bearings of 1e12 N/m."""
    return {
        "rotor": {"name": "five", "working_speed_rpm": 3000.0, "speed_range_rpm": [0.0, 30000.0]},
        "segment": [{"length": 0.5, "outer_diameter": 0.1, "elements": (stations - 1) // 8} for _ in range(8)],
        "disk": [{"name": "d", "position": 1.5, "mass": 10.0}],
        "bearing": [{"name": f"B{i}", "position": float(i), "radial_stiffness": 1e12} for i in range(5)],
        "unbalance": [{"disk": "d", "magnitude": 1e-4}],
    }


def main() -> None:
    rf = load_rotor_file(ROTOR)
    ref = build_rotor(rf.model_copy(update={"rotor": rf.rotor.model_copy(update={"gyroscopic": True})}), two_plane=True)
    lm = assemble_lateral(ref)
    n = lm.n_dofs
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-lm.stiffness.toarray(), -(lm.damping + 600.0 * lm.gyroscopic).toarray()]])
    b = np.block([[np.eye(n), np.zeros((n, n))], [np.zeros((n, n)), lm.mass.toarray()]])
    qz = best(lambda: la.eig(a, b), 2)
    modes = best(lambda: damped_modes(ref, SPEEDS_RPM, 8, matrices=lm), 1)
    crit = best(lambda: synchronous_critical_speeds(ref, matrices=lm), 3)
    solve = best(lambda: unbalance_response(ref, [6000.0], matrices=lm), 5)
    print(f"reference rotor ({ref.stations.n_stations} stations, state {2 * n}):")
    print(f"  damped modes, 200 speeds x 8 modes : {modes:8.3f} s  ({modes / 200 / qz:.3f} x one dense QZ per speed, QZ {qz * 1e3:.0f} ms)")
    print(f"  synchronous criticals              : {crit * 1e3:8.1f} ms ({crit / solve:.0f} x one forced solve, {solve * 1e3:.2f} ms)")

    big = build_rotor(parse_rotor_file(copy.deepcopy(many_supports(1601))), two_plane=True)
    lm_big = assemble_lateral(big)
    crit_big = synchronous_critical_speeds(big, matrices=lm_big)
    t_crit = best(lambda: synchronous_critical_speeds(big, matrices=lm_big), 1)
    speeds = SPEEDS_RPM[::20]  # 10 speeds: the per-speed cost, scaled to 200 below
    t_modes = best(lambda: damped_modes(big, speeds, 8, matrices=lm_big), 1) * SPEEDS_RPM.size / speeds.size
    t_solve = best(lambda: unbalance_response(big, [6000.0], matrices=lm_big), 3)
    print(f"5 supports of 1e12 N/m ({big.stations.n_stations} stations, state {2 * lm_big.n_dofs}):")
    print(f"  synchronous criticals ({len(crit_big)} up to 30 000 rpm, first {crit_big[0].speed_rpm:.1f} rpm): "
          f"{t_crit:.3f} s ({t_crit / t_solve:.0f} x one forced solve, {t_solve * 1e3:.1f} ms)")
    print(f"  damped modes, 200 speeds x 8 modes (from 10 speeds): {t_modes:.2f} s ({t_modes / 200 / t_solve:.0f} x one forced solve per speed)")


if __name__ == "__main__":
    main()
