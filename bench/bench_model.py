"""Model benchmark: critical speeds and the response map (8001 speeds, 0..8000 rpm, every station) of
the reference rotor, and the critical speeds of the issue's many-support rotor (uniform 4 m, 100 mm
shaft, 10 kg disk, 5 bearings of 1e12 N/m, 1 601 stations, 100..30 000 rpm), each against the
independent sparse FE model (``model/fem.py``) on the same stations in the same run: its banded
eigensolver for the criticals, a direct sparse solve per speed for the map.

Run: ``python bench/bench_model.py``. Times are best-of-N process CPU times (``time.process_time``:
on the shared machine wall times measure the other sessions' load); the ratios, measured in the same
process, are the figures to compare across machines. The load (``os.getloadavg``) is printed with them.
"""

from __future__ import annotations

import os

# one BLAS thread: process CPU times then count the FE's work, not its idle threads' spinning on the
# shared 2-core machine (the TMM uses no BLAS threads)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import sys
import time
from pathlib import Path

import numpy as np
from _timing import best as _best

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests.riccati_rotors builds the rotor

import model  # noqa: E402
from model import fem  # noqa: E402
from model.response import station_response  # noqa: E402
from model.units import rpm_to_rad_s  # noqa: E402
from tests.riccati_rotors import as_rotor, many_support_rotor  # noqa: E402

ROTOR = Path(__file__).resolve().parents[1] / "model" / "rotors" / "air_blower.toml"


def best(fn, repeat):
    return _best(fn, repeat, clock=time.process_time)


def main():
    print(f"load: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores (process CPU times)")
    rotor = model.load_rotor(ROTOR)
    speeds = np.linspace(0.0, 8000.0, 8001)
    top = rpm_to_rad_s(rotor.speed_range_rpm[1])
    t_crit = best(lambda: model.critical_speeds_rpm(rotor), 7)
    t_crit_fe = best(lambda: fem.natural_frequencies_rad_s(rotor.stations, top), 7)
    t_map = best(lambda: station_response(rotor, speeds), 7)
    sub = rpm_to_rad_s(speeds[1::40])
    u = rotor.stations.unbalance_kg_m[:, None]
    t_map_fe = best(lambda: fem.unbalance_responses(rotor.stations, sub, u), 3) * speeds.size / sub.size
    np.testing.assert_allclose(fem.unbalance_responses(rotor.stations, sub, u)[:, :, 0],
                               station_response(rotor, speeds[1::40]), rtol=1e-6, atol=1e-9 * np.abs(station_response(rotor, speeds)).max())
    t_full = best(lambda: model.compute_response_map(rotor), 3)

    many = as_rotor(many_support_rotor(1601), (100.0, 30000.0))
    top_many = rpm_to_rad_s(30000.0)
    t_many = best(lambda: model.critical_speeds_rad_s(many), 3)
    t_many_fe = best(lambda: fem.natural_frequencies_rad_s(many.stations, top_many), 3)
    tmm, fe = model.critical_speeds_rad_s(many), fem.natural_frequencies_rad_s(many.stations, top_many)
    np.testing.assert_allclose(tmm, fe[fe > rpm_to_rad_s(100.0)], rtol=1e-6)

    print(f"reference rotor {rotor.name}: {rotor.stations.n_stations} stations")
    print(f"  critical speeds (scan + polish):   {t_crit * 1e3:8.2f} ms  (aim < 10 ms)  FE eigensolver {t_crit_fe * 1e3:8.2f} ms"
          f"  ratio TMM/FE {t_crit / t_crit_fe:.2f}")
    print(f"  map, {speeds.size} speeds, every station: {t_map * 1e3:8.2f} ms  FE direct solves {t_map_fe * 1e3:8.1f} ms"
          f" (extrapolated from {sub.size} speeds)  ratio TMM/FE {t_map / t_map_fe:.4f}")
    print(f"  full ResponseMap (+AF, refined grid): {t_full * 1e3:8.2f} ms")
    print(f"many-support rotor: {many.stations.n_stations} stations, 5 bearings of 1e12 N/m, {tmm.size} criticals")
    print(f"  critical speeds: {t_many * 1e3:8.1f} ms  (aim < 1 s)  FE banded eigensolver {t_many_fe * 1e3:8.1f} ms"
          f"  ratio TMM/FE {t_many / t_many_fe:.2f}")
    print(f"load: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
