"""Two-plane response map benchmark (issue 10, speed: "map at 8001 speeds, two planes, every station:
<= 100 ms (today's single-plane map: 28 ms)"), as ratios in the same run: against the single-plane
TMM response of the reference rotor (the issue's 28 ms, so ``ratio x 28 ms`` estimates the quiet
machine's time) and against a direct FE solve on the same stations.

Three rotors of the reference blower's 38 stations, one per path of ``lateral_tmm.unbalance_responses``:
the rotor as shipped (isotropic: the forward circle only, one p = 2 sweep), on anisotropic bearings
and a pedestal (``tests/test_two_plane_map.anisotropic_blower``: x and y planes, two p = 2 sweeps),
and the same with gyroscopic moments (the backward and forward circles, two p = 2 sweeps with a unit
force at each anisotropic support, coupled by a 2 x 2 solve per speed). For each: the unbalance
response of every station at 8 001 speeds (0..8 000 rpm), the two-plane FE's sparse LU solve per
speed (``model.lateral_response.unbalance_response``, timed on 81 of the speeds and scaled), and the
whole map (``model.compute_response_map(..., two_plane=True)`` at the 8 001 speeds: criticals,
resonance peaks, sensors and influence coefficients). Process CPU time with one BLAS thread (as
``bench_model.py``), the TMM responses timed in interleaved rounds, best of ``ROUNDS``, so that a
busy moment of a shared machine hits every path alike. Run: ``python bench/bench_two_plane_map.py``
(say the load, ``uptime``).
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from _timing import best  # noqa: E402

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
ROUNDS = 7
#: The issue's single-plane map time on its quiet machine [ms]: ``ratio x`` this estimates ours there.
ISSUE_SINGLE_PLANE_MAP_MS = 28.0


def _path(tp) -> str:
    if tp.symmetric:
        return "forward circle, p = 2"
    if lateral_tmm.forced_basis(tp) is lateral_tmm.REAL_PLANES:
        return "x and y, 2 x p = 2"
    return "backward + forward circles coupled at the supports, 2 x p = 2"


def main() -> None:
    print(f"load: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    rotors = {"reference (isotropic)": rotor_dict("air_blower"), "anisotropic": anisotropic_blower(False),
              "anisotropic, gyroscopic": anisotropic_blower(True)}
    built = {label: two_plane(data) for label, data in rotors.items()}
    tps = {label: lateral_tmm.two_plane_rotor(rotor) for label, rotor in built.items()}
    reference = built["reference (isotropic)"]
    jobs = {"single-plane": lambda: station_response(reference, SPEEDS_RPM)}
    for label, rotor in built.items():
        jobs[label] = (lambda tp=tps[label], u=rotor.stations.unbalance_kg_m: lateral_tmm.unbalance_response(tp, SPEEDS_RPM, u))
    times = {name: [] for name in jobs}
    for _ in range(ROUNDS):
        for name, job in jobs.items():
            start = time.process_time()
            job()
            times[name].append(time.process_time() - start)
    t = {name: min(v) for name, v in times.items()}
    t_single = t["single-plane"]
    print(f"single-plane TMM response, reference rotor, 8001 speeds, every station: {t_single * 1e3:7.1f} ms (CPU)")
    for label, rotor in built.items():
        tp, lm = tps[label], assemble_lateral(rotor)
        t_fe = best(lambda: unbalance_response(rotor, SPEEDS_RPM[::FE_EVERY], matrices=lm), 1,
                    time.process_time) * SPEEDS_RPM.size / SPEEDS_RPM[::FE_EVERY].size
        t_map = best(lambda: compute_response_map(rotor, SPEEDS_RPM, two_plane=True), 1, time.process_time)
        ratio = t[label] / t_single
        print(f"{label} ({rotor.stations.n_stations} stations, {_path(tp)}):")
        print(f"  response, 8001 speeds, every station: TMM {t[label] * 1e3:7.1f} ms   FE {t_fe:6.2f} s   "
              f"({t[label] / t_fe:.4f} x FE)   {ratio:.2f} x single-plane "
              f"(~{ratio * ISSUE_SINGLE_PLANE_MAP_MS:.0f} ms at the issue's {ISSUE_SINGLE_PLANE_MAP_MS:.0f} ms)")
        print(f"  whole map (compute_response_map)    : {t_map:7.3f} s    ({t_map / t_fe:.3f} x the FE response, "
              f"{t_map / t_single:.1f} x single-plane response)")
    print(f"load: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
