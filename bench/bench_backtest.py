"""Backtest scaling (``replay.backtest``): 1 vs 2 worker processes of the default pool, and 1 vs 2
workers of a local Dask cluster (``--scheduler``, ``replay.cluster``), same run.

Not a test: prints wall times and the ratios against the 1-process pool. Generates ``--logs``
simulated logs (the ``demo`` scenario of the reference blower, ``--duration`` s each, 10 Hz,
written as ``simulate -o`` writes them) and backtests them with ``--combos`` combinations of
settings, through the library function the console script calls (no subprocess start-up in the
numbers), best of ``--repeat``. A pool run includes starting its processes (as every backtest
does); a Dask run does not include starting the cluster (a cluster outlives one backtest), which
is printed on its own. Dask workers are processes with one thread each (``dask worker --nthreads
1``: a replay holds the GIL). Also checks that every run gives the same result. The machine's
cores are shared: the ratios are what this machine gave, not what the code can do.

Run: ``python bench/bench_backtest.py [--logs N] [--duration S] [--combos K] [--repeat R]``.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from _timing import best  # noqa: E402
from distributed import LocalCluster  # noqa: E402   (the [cluster] extra, in [test])

import model  # noqa: E402
from monitor.config import default_config_path, load_config  # noqa: E402
from monitor.rules.excess_response import balance_grade_scale  # noqa: E402
from replay.backtest import Setting, backtest  # noqa: E402
from replay.mcap_out import mcap_output  # noqa: E402
from replay.simulate import build_scenario, simulate  # noqa: E402

ROTOR = Path(__file__).resolve().parents[1] / "model" / "rotors" / "air_blower.toml"


def write_logs(folder: Path, n_logs: int, duration_s: float) -> list[str]:
    rmap = model.compute_response_map(model.load_rotor(ROTOR))
    config = load_config(default_config_path())
    scale = balance_grade_scale(config.rules.excess_response.balance_grade_mm_s, rmap)
    scenario = build_scenario("demo", rmap, duration_s=duration_s,
                              excess_ratio=config.rules.excess_response.threshold_ratio)
    paths = []
    for i in range(n_logs):
        samples = simulate(scenario, rmap, unbalance_scale=scale, start_ns=1_765_000_000 * 10**9, seed=i)
        path = folder / f"demo-{i}.mcap"
        metadata = {f"map/{rmap.asset}": {"content_hash": rmap.content_hash, "source": f"computed from rotor file {ROTOR}"}}
        with mcap_output(path, metadata=metadata) as log:
            for s in samples:
                log.write_sample(s)
        paths.append(str(path))
    return paths


def main() -> None:   # under ``if __name__ == "__main__"``: Dask's worker processes re-import this file
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--logs", type=int, default=4)
    p.add_argument("--duration", type=float, default=600.0, help="seconds of plant time per log")
    p.add_argument("--combos", type=int, default=4, help="combinations of settings (excess threshold ratios)")
    p.add_argument("--repeat", type=int, default=2)
    args = p.parse_args()
    ratios = tuple(round(1.1 + 0.1 * k, 2) for k in range(args.combos))
    settings = [Setting("rules.excess_response.threshold_ratio", ratios)]
    with tempfile.TemporaryDirectory() as tmp:
        logs = write_logs(Path(tmp), args.logs, args.duration)
        samples = 3 * int(args.duration * 10 + 1) * args.logs     # speed + 2 sensors per tick
        results = {}

        def run(label, **where):
            results[label] = backtest(logs, settings, rotors=[str(ROTOR)], **where).to_dict()

        # --workers 1 runs in this process, --workers 2 in a pool of two
        times = {label: best(lambda: run(label, workers=n), args.repeat)
                 for n, label in ((1, "in-process (--workers 1)"), (2, "pool, 2 processes"))}
        starts = {}
        for n in (1, 2):
            started = time.perf_counter()
            with LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                              dashboard_address=None) as cluster:
                label = f"Dask LocalCluster, {n} worker{'s' * (n > 1)}"
                starts[label] = time.perf_counter() - started
                times[label] = best(lambda: run(label, scheduler=cluster.scheduler_address), args.repeat)
    first = next(iter(results.values()))
    assert all(r == first for r in results.values()), "the result depends on where the backtest ran"
    replayed = samples * args.combos
    print(f"{args.logs} logs x {args.combos} combinations, {samples} samples per combination "
          f"({replayed} replayed), cpu_count {os.cpu_count()}, load {os.getloadavg()[0]:.1f}")
    base = times["in-process (--workers 1)"]
    for label, t in times.items():
        start = f"  (cluster start {starts[label]:.2f} s)" if label in starts else ""
        print(f"{label:30s}: {t:7.2f} s  {replayed / t:10,.0f} samples/s  x{base / t:.2f} of in-process{start}")
    print(f"RESULT speed-up 2 vs 1: pool {base / times['pool, 2 processes']:.2f}x, Dask "
          f"{times['Dask LocalCluster, 1 worker'] / times['Dask LocalCluster, 2 workers']:.2f}x (identical results)")


if __name__ == "__main__":
    main()
