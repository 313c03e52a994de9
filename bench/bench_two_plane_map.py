"""Two-plane response map benchmark (issue 10, speed: "map at 8001 speeds, two planes, every station:
<= 100 ms"), as ratios against a direct FE solve on the same stations in the same run.

Three rotors of the reference blower's 38 stations, one per path of ``lateral_tmm.unbalance_responses``:
the rotor as shipped (isotropic: the forward circle only, one p = 2 sweep), on anisotropic bearings
and a pedestal (``tests/test_two_plane_map.anisotropic_blower``: x and y planes, two p = 2 sweeps),
and the same with gyroscopic moments (one p = 4 sweep). For each: the unbalance response of every
station at 8 001 speeds (0..8 000 rpm), the two-plane FE's sparse LU solve per speed
(``model.lateral_response.unbalance_response``, timed on 81 of the speeds and scaled), the
single-plane TMM's response where the rotor is isotropic, and the whole map
(``model.compute_response_map(..., two_plane=True)`` at the 8 001 speeds: criticals, resonance peaks, sensors and
influence coefficients). Run: ``python bench/bench_two_plane_map.py`` (say the load, ``uptime``).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np
from _timing import best

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests.test_two_plane_map builds the rotors

from model import lateral_tmm  # noqa: E402
from model.fem_lateral import assemble_lateral  # noqa: E402
from model.lateral_response import unbalance_response  # noqa: E402
from model.response import compute_response_map, station_response  # noqa: E402
from tests.rotor_helpers import rotor_dict  # noqa: E402
from tests.test_fem_lateral import two_plane  # noqa: E402
from tests.test_two_plane_map import anisotropic_blower  # noqa: E402

SPEEDS_RPM = np.linspace(0.0, 8000.0, 8001)
FE_EVERY = 100  # the FE is timed on every 100th speed (81 solves) and scaled to 8 001


def main() -> None:
    print(f"load: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    rotors = {"reference (isotropic)": rotor_dict("air_blower"), "anisotropic": anisotropic_blower(False),
              "anisotropic, gyroscopic": anisotropic_blower(True)}
    for label, data in rotors.items():
        rotor = two_plane(data)
        tp = lateral_tmm.two_plane_rotor(rotor)
        lm = assemble_lateral(rotor)
        factors = lateral_tmm.problems(tp, real=False)
        path = "p = 4" if factors[0].block is None else ("forward circle, p = 2" if tp.symmetric else "x and y, 2 x p = 2")
        t_tmm = best(lambda: lateral_tmm.unbalance_response(tp, SPEEDS_RPM, rotor.stations.unbalance_kg_m), 3)
        t_fe = best(lambda: unbalance_response(rotor, SPEEDS_RPM[::FE_EVERY], matrices=lm), 1) \
            * SPEEDS_RPM.size / SPEEDS_RPM[::FE_EVERY].size
        t_map = best(lambda: compute_response_map(rotor, SPEEDS_RPM, two_plane=True), 1)
        print(f"{label} ({rotor.stations.n_stations} stations, {path}):")
        print(f"  response, 8001 speeds, every station: TMM {t_tmm * 1e3:7.1f} ms   FE {t_fe:6.2f} s   "
              f"({t_tmm / t_fe:.4f} x FE)")
        if tp.symmetric:
            t_single = best(lambda: station_response(rotor, SPEEDS_RPM), 3)
            print(f"  single-plane TMM response           : {t_single * 1e3:7.1f} ms   (two-plane {t_tmm / t_single:.2f} x)")
        print(f"  whole map (compute_response_map)    : {t_map:7.3f} s    ({t_map / t_fe:.3f} x the FE response)")


if __name__ == "__main__":
    main()
