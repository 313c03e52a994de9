"""A monitor's fixed cost (issue 12): one ``blower-monitor run`` process, its CPU idle and per sample
at a trickle on a shard against a busy whole-fleet monitor (a benchmark, not a test).

Two configurations, each a process started with the same maps and logging as ``bench_fleet.py``
(MCAP and Rerun, status period 0.5 s):
1. a shard monitor: ``--assets`` the first ``--shard`` asset names (one subscriber per asset), the
   generator putting only those assets' samples at ``--shard-rate``;
2. the whole-fleet monitor: no ``--assets`` (one ``PREFIX/*/**`` subscriber), every asset's samples
   at ``--fleet-rate``.
For each: the process's CPU while idle (``/proc``, cores), then one load step as ``bench_fleet``'s
(CPU from the load's start until idle again, per sample sent, idle work included). The ratio of the
two per-sample figures is what two shard monitors pay over one whole-fleet monitor for the same
samples; ``bench_fleet.py`` measures the aggregate rate itself.

Usage: ``python bench/bench_fleet_cost.py [--assets 100] [--shard 50] [--shard-rate 2500]
[--fleet-rate 15000] [--idle 6] [--duration 4]``
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_fleet import Monitors, cpu_s, make_plant, run_step  # noqa: E402
from bench_monitor import pct  # noqa: E402


def one(plant, shard: list[str] | None, rate: int, idle_s: float, duration_s: float, tmp: Path) -> dict:
    """Idle cores and one load step of a monitor serving ``shard`` (None: every asset)."""
    monitors = Monitors([shard], plant.map_paths, tmp)
    try:
        monitors.wait_ready()
        pid = monitors.procs[0].pid
        c0, t0 = cpu_s(pid), time.monotonic()
        time.sleep(idle_s)
        idle = (cpu_s(pid) - c0) / (time.monotonic() - t0)
        assets = shard or plant.assets
        r = run_step(monitors, assets, plant.amplitudes, [assets[0]], rate, duration_s)
    finally:
        monitors.close()
    m = r["monitors"][0]
    return {"idle_cores": idle, "us_per_sample": m["cpu_s"] / r["sent"] * 1e6, "sent": r["sent"],
            "taken": m["taken"], "sustained": r["sustained"], "latency_ms": r["latency_ms"]}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--assets", type=int, default=100)
    p.add_argument("--shard", type=int, default=50)
    p.add_argument("--shard-rate", type=int, default=2500)
    p.add_argument("--fleet-rate", type=int, default=15000)
    p.add_argument("--idle", type=float, default=6.0)
    p.add_argument("--duration", type=float, default=4.0)
    args = p.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp_s:
        tmp = Path(tmp_s)
        plant = make_plant(args.assets, tmp)
        out = {}
        for label, shard, rate in (("shard", plant.assets[:args.shard], args.shard_rate),
                                   ("fleet", None, args.fleet_rate)):
            r = out[label] = one(plant, shard, rate, args.idle, args.duration, tmp / label)
            lat = r["latency_ms"]
            print(f"{label} monitor ({len(shard) if shard else args.assets} assets"
                  f"{' by name' if shard else ', no --assets'}): idle {r['idle_cores']:.3f} cores; {rate}/s: "
                  f"{r['us_per_sample']:.0f} us/sample, {r['taken']} of {r['sent']} taken, "
                  f"{'sustained' if r['sustained'] else 'not sustained'}, latency median "
                  f"{statistics.median(lat) if lat else float('nan'):.1f} ms, p99 {pct(lat, 99):.1f} ms; "
                  f"load {os.getloadavg()[0]:.1f}", flush=True)
    print(f"RESULT CPU per sample, shard at {args.shard_rate}/s / whole fleet at {args.fleet_rate}/s: "
          f"{out['shard']['us_per_sample'] / out['fleet']['us_per_sample']:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
