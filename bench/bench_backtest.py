"""Backtest scaling with worker processes (``replay.backtest``): 1 vs 2 workers, same run.

Not a test: prints wall times and the ratio. Generates ``--logs`` simulated logs (the ``demo``
scenario of the reference blower, ``--duration`` s each, 10 Hz, written as ``simulate -o`` writes
them) and backtests them with ``--combos`` combinations of settings, through the library function
the console script calls (no subprocess start-up in the numbers), best of ``--repeat``. Also
checks that both runs give the same result. The machine's cores are shared: the ratio is what this
machine gave, not what the code can do.

Run: ``python bench/bench_backtest.py [--logs N] [--duration S] [--combos K] [--repeat R]``.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from _timing import best  # noqa: E402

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


def main() -> None:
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

        def run(workers):
            results[workers] = backtest(logs, settings, rotors=[str(ROTOR)], workers=workers).to_dict()

        t1 = best(lambda: run(1), args.repeat)
        t2 = best(lambda: run(2), args.repeat)
    assert results[1] == results[2], "the result depends on the worker count"
    replayed = samples * args.combos
    print(f"{args.logs} logs x {args.combos} combinations, {samples} samples per combination "
          f"({replayed} replayed), cpu_count {os.cpu_count()}")
    print(f"1 worker : {t1:7.2f} s  {replayed / t1:10,.0f} samples/s")
    print(f"2 workers: {t2:7.2f} s  {replayed / t2:10,.0f} samples/s")
    print(f"RESULT speed-up 2 vs 1 workers: {t1 / t2:.2f}x (identical results)")


if __name__ == "__main__":
    main()
