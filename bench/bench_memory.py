"""Peak memory of offline replay, backtest and ``simulate -o`` against the length of the log.

Not a test (minutes): prints a table of peak RSS and samples/s per command and log, and the figure
of issue 9, item 4: the peak of a 20 M-sample log over that of a 2 M-sample log (1.0 when memory
does not grow with the log; the aim is the same peak, under 300 MB).

Logs (written once into ``--dir``, reused when present):

- ``small``: ``blower-replay simulate ROTOR --scenario run-up --set steady_s=...`` for the hours
  that give ``--small`` samples (10 Hz, a speed and two 1X samples per tick: the issue's 20-hour
  log of 2.16 M samples); this run is also the ``simulate -o`` row of the table;
- ``large``: ``--large`` samples, written in this process with the same writer and layout as
  ``simulate -o`` (``replay.mcap_out``, map attachment and record, config metadata): 24-hour
  run-up scenarios (``replay.simulate.simulate_blocks``) one after the other, since one simulated
  run is at most 24 h.

Each measured command runs in its own subprocess; its peak RSS is that child's ``ru_maxrss``
(resident pages, including the pages of the memory-mapped log that were touched and not released),
taken by a small stdlib-only launcher (a forked child counts its parent's pages until it execs). Commands: ``blower-replay LOG --offline`` (alerts only), ``... --offline -o OUT``,
``blower-replay backtest LOG --workers 1``, and ``simulate -o`` for 2 h and 20 h.

Run: ``python bench/bench_memory.py [--small N] [--large N] [--dir DIR]``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

ROTOR = ROOT / "model" / "rotors" / "air_blower.toml"
#: samples per second of simulated time: a speed and two accelerometer samples at 10 Hz
SAMPLES_PER_S = 30
#: the issue's aim for the peak of every streamed command [MB]
TARGET_PEAK_MB = 300.0


def _blower_replay() -> list[str]:
    return [sys.executable, "-m", "replay.cli"]


#: Runs one command and prints its peak RSS [kB]: a fork copies the parent's page tables, and a
#: child's ``ru_maxrss`` counts them until it execs, so the command is started from this small
#: process (stdlib only), never from the bench that may have written a large log in-process.
_LAUNCHER = ("import resource, subprocess, sys; code = subprocess.call(sys.argv[1:]); "
             "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss, file=sys.stderr); sys.exit(code)")


def run_measured(argv: list[str]) -> tuple[float, float, str]:
    """``(peak RSS [MB], wall time [s], stdout)`` of one command in a subprocess (its own
    ``ru_maxrss``, through :data:`_LAUNCHER`)."""
    started = time.perf_counter()
    done = subprocess.run([sys.executable, "-c", _LAUNCHER, *map(str, argv)], cwd=ROOT, capture_output=True,
                          text=True)
    wall = time.perf_counter() - started
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(map(str, argv))}: exit {done.returncode}\n{done.stderr[-2000:]}")
    peak_kb = int(done.stderr.strip().splitlines()[-1])
    return peak_kb / 1024.0, wall, done.stdout


def simulate_argv(hours: float, out: Path) -> list[str]:
    steady_s = hours * 3600.0 - 30.0     # the run-up scenario: 30 s run-up, then steady running
    return _blower_replay() + ["simulate", str(ROTOR), "--scenario", "run-up", "--set", f"steady_s={steady_s:g}",
                               "--no-progress", "-o", str(out)]


def write_large_log(path: Path, n_samples: int) -> int:
    """``n_samples`` (or a few more) in ``simulate -o``'s layout, 24-hour runs one after another."""
    import model
    from monitor.config import load_config, default_config_path
    from monitor.rules.excess_response import balance_grade_scale
    from replay.mcap_out import mcap_output
    from replay.simulate import MAX_SIMULATED_S, build_scenario, simulate_blocks

    config = load_config(default_config_path())
    rmap = model.compute_response_map(model.load_rotor(ROTOR))
    scale = balance_grade_scale(config.rules.excess_response.balance_grade_mm_s, rmap)
    scenario = build_scenario("run-up", rmap, steady_s=MAX_SIMULATED_S - 60.0)
    start_ns = 1_700_000_000_000_000_000
    written = 0
    with mcap_output(path, prefix=config.prefix) as out:
        out.add_run_metadata(config, argv=["bench/bench_memory.py"])
        out.add_rotor_file(ROTOR, rmap.asset)
        out.write_map(rmap.asset, rmap, f"computed from rotor file {ROTOR}", start_ns)
        run_index = 0
        while written < n_samples:
            run_start = start_ns + run_index * int(MAX_SIMULATED_S * 1e9)
            for block in simulate_blocks(scenario, rmap, unbalance_scale=scale, start_ns=run_start, seed=run_index):
                for s in block:
                    out.write_sample(s)
                written += len(block)
                if written >= n_samples:
                    break
            run_index += 1
    return written


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--small", type=int, default=2_160_000, help="samples of the small log (default: 20 h)")
    ap.add_argument("--large", type=int, default=20_000_000, help="samples of the large log")
    ap.add_argument("--dir", type=Path, default=Path(tempfile.gettempdir()) / "bench_memory",
                    help="where the logs are written (and reused)")
    ap.add_argument("--write-large", type=Path, metavar="PATH", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.write_large:
        partial = args.write_large.with_suffix(".writing.mcap")
        write_large_log(partial, args.large)
        os.replace(partial, args.write_large)
        return 0
    args.dir.mkdir(parents=True, exist_ok=True)

    rows = []   # (command, log, samples, peak MB, wall s, samples/s)
    small_hours = args.small / SAMPLES_PER_S / 3600.0
    small = args.dir / f"small-{args.small}.mcap"
    for hours, path in ((small_hours / 10.0, args.dir / "sim-short.mcap"), (small_hours, small)):
        peak, wall, _ = run_measured(simulate_argv(hours, path))
        n = round(hours * 3600.0 * SAMPLES_PER_S)
        rows.append((f"simulate -o ({hours:g} h)", path.name, n, peak, wall, n / wall))
        print(f"simulate -o {hours:g} h: peak {peak:.0f} MB, {wall:.1f} s", flush=True)
    large = args.dir / f"large-{args.large}.mcap"
    if not large.exists():      # in a subprocess of its own, so that this process stays small
        started = time.perf_counter()
        subprocess.run([sys.executable, __file__, "--write-large", str(large), "--large", str(args.large)],
                       check=True)
        print(f"wrote {large} ({large.stat().st_size / 1e6:.0f} MB) in {time.perf_counter() - started:.0f} s",
              flush=True)

    for path in (small, large):
        out = args.dir / "offline-out.mcap"
        for label, extra in (("offline (alerts only)", []), ("offline -o OUT", ["-o", str(out)])):
            peak, wall, text = run_measured(_blower_replay() + [str(path), "--offline", "--json", "--no-progress",
                                                                *extra])
            n = json.loads(text.strip().splitlines()[-1])["samples"]
            rows.append((label, path.name, n, peak, wall, n / wall))
            print(f"{label} {path.name}: peak {peak:.0f} MB, {wall:.1f} s", flush=True)
        out.unlink(missing_ok=True)
        peak, wall, text = run_measured(_blower_replay() + ["backtest", str(path), "--workers", "1", "--json"])
        n = json.loads(text)["results"][0]["logs"][0]["samples"]
        rows.append(("backtest (1 combination)", path.name, n, peak, wall, n / wall))
        print(f"backtest {path.name}: peak {peak:.0f} MB, {wall:.1f} s", flush=True)

    print()
    print(f"{'command':<28} {'log':<24} {'samples':>11} {'peak RSS MB':>12} {'wall s':>8} {'samples/s':>10}")
    for command, log, n, peak, wall, rate in rows:
        print(f"{command:<28} {log:<24} {n:>11,} {peak:>12.0f} {wall:>8.1f} {rate:>10,.0f}")
    print()
    peaks = {(c, lg): p for c, lg, _n, p, _w, _r in rows}
    for command in ("offline (alerts only)", "offline -o OUT", "backtest (1 combination)"):
        ratio = peaks[(command, large.name)] / peaks[(command, small.name)]
        print(f"RESULT {command}: peak {args.large:,} / {args.small:,} samples = {ratio:.2f} "
              f"(peak {peaks[(command, large.name)]:.0f} MB, aim: 1.0 and < {TARGET_PEAK_MB:.0f} MB)")
    sims = [(c, p) for c, _lg, _n, p, _w, _r in rows if c.startswith("simulate")]
    if len(sims) == 2:
        print(f"RESULT simulate -o: peak {sims[1][0]} / {sims[0][0]} = {sims[1][1] / sims[0][1]:.2f} "
              f"(the signal's numpy columns grow with the simulated time, at most 24 h)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
