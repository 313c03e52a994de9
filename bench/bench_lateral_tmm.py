"""Two-plane TMM benchmark (issue 10, speed): the reference rotor's Campbell diagram at 200 speeds x
8 modes (aim < 1 s), its synchronous critical speeds (aim < 10 ms), the unbalance response at 8001
speeds, and the 5-support, 1 601-station rotor's synchronous criticals (aim < 1 s); each as a ratio
against the two-plane FE (``bench_fem_lateral``'s rotors and functions) in the same run.
Run: ``python bench/bench_lateral_tmm.py`` (say the load, ``uptime``, with its numbers). Times are
process CPU times (``time.process_time``: wall times on the shared machine measure the other sessions).
"""

from __future__ import annotations

import os

# one BLAS thread: process CPU times then count the FE's work, not its idle threads' spinning on the
# shared 2-core machine (the TMM uses no BLAS threads)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import copy
import cProfile
import pstats
import time

import numpy as np
from _timing import best as _best
from bench_fem_lateral import ROTOR, SPEEDS_RPM, many_supports

from model import lateral_tmm
from model.fem_lateral import assemble_lateral
from model.lateral_modes import damped_modes, synchronous_critical_speeds
from model.lateral_response import unbalance_response
from model.rotor import build_rotor
from model.rotor_file import load_rotor_file, parse_rotor_file


def best(fn, repeat):
    return _best(fn, repeat, clock=time.process_time)


#: The Campbell diagram's stages (``lateral_tmm.damped_modes``): undamped seeds by continuation, the
#: Newton-Aberth polish, the argument-principle count, the whirl from the mode shapes.
CAMPBELL_STAGES = {"seeds": "continued_seeds", "polish": "_polish", "count": "zeros_in_region", "whirl": "mode_shapes"}


def campbell_split(fn) -> dict[str, float]:
    """Each stage's share of ``fn()``'s time under cProfile (cumulative; the profiler's own overhead
    inflates the total, the shares stay comparable)."""
    profile = cProfile.Profile()
    profile.runcall(fn)
    times = {name: t for (_, _, name), (_, _, _, t, _) in pstats.Stats(profile).stats.items()}
    total = times["damped_modes"]
    return {stage: times.get(name, 0.0) / total for stage, name in CAMPBELL_STAGES.items()}


def main() -> None:
    print(f"load: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    rf = load_rotor_file(ROTOR)
    ref = build_rotor(rf.model_copy(update={"rotor": rf.rotor.model_copy(update={"gyroscopic": True})}), two_plane=True)
    lm = assemble_lateral(ref)
    tp = lateral_tmm.two_plane_rotor(ref)
    t_campbell = best(lambda: lateral_tmm.damped_modes(tp, SPEEDS_RPM, 8), 1)
    f_campbell = best(lambda: damped_modes(ref, SPEEDS_RPM, 8, matrices=lm), 1)
    t_crit = best(lambda: lateral_tmm.synchronous_critical_speeds(tp, ref.speed_range_rpm), 3)
    f_crit = best(lambda: synchronous_critical_speeds(ref, matrices=lm), 3)
    map_speeds = np.linspace(0.0, 8000.0, 8001)
    t_map = best(lambda: lateral_tmm.unbalance_response(tp, map_speeds, ref.stations.unbalance_kg_m), 3)
    f_map = best(lambda: unbalance_response(ref, map_speeds[::100], matrices=lm), 1) * 100  # 81 speeds, scaled
    print(f"reference rotor ({ref.stations.n_stations} stations, gyroscopic):")
    print(f"  Campbell, 200 speeds x 8 modes : TMM {t_campbell:7.3f} s   FE {f_campbell:7.3f} s   ({t_campbell / f_campbell:.2f} x FE)")
    split = campbell_split(lambda: lateral_tmm.damped_modes(tp, SPEEDS_RPM, 8))
    print("    shares (cProfile): " + ", ".join(f"{k} {v:.0%}" for k, v in split.items()))
    print(f"  synchronous criticals          : TMM {t_crit * 1e3:7.1f} ms  FE {f_crit * 1e3:7.1f} ms  ({t_crit / f_crit:.2f} x FE)")
    print(f"  response, 8001 speeds          : TMM {t_map * 1e3:7.1f} ms  FE {f_map:7.3f} s (from 81 speeds)  ({t_map / f_map:.3f} x FE)")

    big = build_rotor(parse_rotor_file(copy.deepcopy(many_supports(1601))), two_plane=True)
    lm_big = assemble_lateral(big)
    tp_big = lateral_tmm.two_plane_rotor(big)
    crit = lateral_tmm.synchronous_critical_speeds(tp_big, big.speed_range_rpm)
    t_big = best(lambda: lateral_tmm.synchronous_critical_speeds(tp_big, big.speed_range_rpm), 1)
    f_big = best(lambda: synchronous_critical_speeds(big, matrices=lm_big), 1)
    print(f"5 supports of 1e12 N/m ({big.stations.n_stations} stations): synchronous criticals ({len(crit)} up to "
          f"30 000 rpm, first {crit[0].speed_rpm:.1f} rpm): TMM {t_big:.3f} s  FE {f_big:.3f} s  ({t_big / f_big:.2f} x FE)")
    print(f"load: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
