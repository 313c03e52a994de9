"""Offline replay speed through the CLI (``blower-replay LOG --offline [-o OUT]``) beside its parts
and two machine-speed baselines, all measured in this run.

Not a test: prints samples/s and ratios. Issue 9's aims: >= 500 000 samples/s with ``-o`` and
>= 1 000 000 samples/s without, on a long log. Measured, best of ``--repeat``:

- ``json.loads`` and ``orjson.loads`` of the log's own payloads (the bytes of every speed and
  accelerometer record): what decoding alone costs, the floor of any reader of a JSON log;
- reading the log (``monitor.mcap_read.recover_log``: chunks, decompression, orjson);
- the comparator alone (``Comparator.evaluate_batch`` over the decoded events in batches of
  ``replay.offline.BATCH_EVENTS``), and one event at a time (``Comparator.evaluate``, a batch
  of one: what the live worker costs when its queue holds one sample);
- offline replay in process (``recover_log`` + ``replay_log``), without and with ``-o``;
- the CLI in a subprocess (interpreter start, imports and the map's attachment included: what a
  user waits for): ``--offline`` needs ``-o``, so "without -o" is ``blower-replay backtest LOG
  --workers 1`` (the same replay of the log, alerts counted, nothing written); and
  ``blower-replay --help`` for the start alone.

The log: a long steady run with slow unbalance growth of the reference rotor (every 1X sample
gets a prediction), 10 Hz per stream, written as ``--offline -o`` and ``simulate -o`` write logs
(64 KiB chunks), with the map attached, so the CLI replays it with no other flag.

Run: ``python bench/bench_replay.py [--samples N] [--repeat K]`` (the issue's 20-hour log is
``--samples 2160000``). For that log, whose in-process rows would hold millions of decoded
messages at once: ``--write-log PATH --samples 2160000`` writes it once, then ``--log PATH
--cli-only`` measures the CLI rows and the stage breakdown on it, and ``--against DIR`` (a source
tree, e.g. ``git archive`` of main unpacked in DIR) runs the same rows and breakdown with DIR's code
on ``PYTHONPATH`` in the same run, so before and after share the machine's load.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# this checkout first, unless a tree is on PYTHONPATH (--against runs the breakdown with its code)
sys.path.insert(len(sys.path) if os.environ.get("PYTHONPATH") else 0, str(Path(__file__).resolve().parents[1]))

from _timing import best  # noqa: E402

import orjson  # noqa: E402

import model  # noqa: E402
from monitor.comparator import Comparator  # noqa: E402
from monitor.config import MonitorConfig  # noqa: E402
from monitor.events import AccelSample, SpeedSample  # noqa: E402
from monitor.mcap_log import TOPIC_ACCEL, TOPIC_SPEED  # noqa: E402
from monitor.mcap_read import recover_log  # noqa: E402
from monitor.rules.excess_response import balance_grade_scale  # noqa: E402
from replay.mcap_out import mcap_output  # noqa: E402
from replay.offline import BATCH_EVENTS, items_from_log, replay_log, settings_for_log  # noqa: E402
from replay.simulate import build_scenario, simulate  # noqa: E402

WITH_OUTPUT_TARGET = 500_000
WITHOUT_OUTPUT_TARGET = 1_000_000


class _StageClock:
    """CPU time of this thread [s] spent in named functions, by wrapping them for one run (the
    breakdown of "where each microsecond per sample goes"; thread time, so that other processes
    on a shared machine do not count). Nested stages count in both; the table says which nest."""

    def __init__(self):
        self.spent: dict[str, float] = {}
        self._undo: list = []

    def wrap(self, owner, name: str, stage: str) -> None:
        fn = getattr(owner, name)
        spent, clock = self.spent, time.thread_time

        def timed(*args, **kwargs):
            t = clock()
            try:
                return fn(*args, **kwargs)
            finally:
                spent[stage] = spent.get(stage, 0.0) + clock() - t

        setattr(owner, name, timed)
        self._undo.append((owner, name, fn))

    def restore(self) -> None:
        for owner, name, fn in reversed(self._undo):
            setattr(owner, name, fn)
        self._undo.clear()


def breakdown(log_path: Path, out_path: Path) -> tuple[int, list[tuple[str, float]]]:
    """Samples replayed and ``(stage, us/sample)`` of one in-process offline replay with ``-o``, by stage."""
    import monitor.comparator as cmp
    import monitor.mcap_read as rd
    import replay.offline as off
    from monitor.mcap_log import McapLog

    clock = _StageClock()
    stages = [
        (rd, "_chunk_data", "read: decompress + CRC (zstd)"),
        (rd, "_indexed_chunk_messages", "read: split a chunk, decode its payloads (msgspec, orjson)"),
        (rd, "_check_records", "read: field checks (records the decode did not check)"),
        (cmp._AssetBatch, "_timeline", "comparator 1: stream clocks, rule clock, as-of join"),
        (cmp, "_columns", "comparator 2: numpy columns (+ hot entries)"),
        (cmp._AssetBatch, "rules", "comparator 3: rules on the hot entries"),
        (cmp._AssetBatch, "unbalance", "comparator: live unbalance estimate"),
        (cmp.Comparator, "evaluate_batch", "comparator total (evaluate_batch)"),
        (cmp.BatchResult, "predictions", "-o: Prediction objects of the batch"),
        (McapLog, "write_sample", "-o: sample records (dict, orjson.dumps, MCAP record, chunk zstd)"),
        (McapLog, "write_prediction", "-o: prediction records (the same)"),
        (off, "replay_items", "after reading: events built, batches, comparator, -o (replay_items)"),
        (rd, "recover_log", "reading total (recover_log)"),
    ]
    for owner, name, stage in stages:
        clock.wrap(owner, name, stage)
    t = time.thread_time()
    try:
        recovered = rd.recover_log(log_path)
        settings = off.settings_for_log(recovered)
        comparator = cmp.Comparator(settings.config, settings.maps)
        with mcap_output(out_path) as out:
            result = off.replay_log(recovered.messages, comparator, out, maps_by_hash=settings.maps_by_hash)
    finally:
        clock.restore()
    total = time.thread_time() - t
    n = result.samples + result.rejected
    rows = [(stage, 1e6 * clock.spent.get(stage, 0.0) / n) for _o, _n, stage in stages]
    return n, rows + [("in process total, -o (thread time)", 1e6 * total / n)]


#: The CLI commands timed: ``--help`` (the start alone), the replay without output (``--offline``
#: needs ``-o``, so ``backtest LOG --workers 1``: the same replay, alerts counted, nothing written)
#: and with ``-o``.
CLI_COMMANDS = ("help", "without -o", "with -o")


def cli_run(command: str, log_path: Path, tmp: Path, pythonpath: str | None = None) -> tuple[float, float]:
    """``(wall s, CPU s)`` of one CLI run of ``command`` (:data:`CLI_COMMANDS`) in a subprocess, with
    ``pythonpath``'s code if given. CPU time is the child's user + system time (``getrusage``): on a
    machine shared with other work it moves far less than the wall time, which waits for a core."""
    scripts = Path(sys.executable).parent
    env = dict(os.environ, PATH=f"{scripts}{os.pathsep}{os.environ.get('PATH', '')}")
    if pythonpath:
        env["PYTHONPATH"] = pythonpath
    args = {"help": ["--help"], "without -o": ["backtest", str(log_path), "--workers", "1", "--json"],
            "with -o": [str(log_path), "--offline", "--no-progress", "-o", str(tmp / "cli.mcap")]}[command]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    # python -m: the console script's own entry point, importable from PYTHONPATH's tree as well (run in
    # tmp: -m puts the working directory first on sys.path, before PYTHONPATH)
    subprocess.run([sys.executable, "-m", "replay.cli", *args], check=True, env=env, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL, cwd=tmp)
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime


def cli_rows(log_path: Path, tmp: Path, repeat: int, trees=(None,)) -> list[dict]:
    """Per tree (None: this one), ``{command: (best wall s, best CPU s)}`` over ``repeat`` runs,
    the trees taking turns within each repeat so that they meet the same load."""
    runs = [{c: [] for c in CLI_COMMANDS} for _ in trees]
    for _ in range(repeat):
        for command in CLI_COMMANDS:
            for k, tree in enumerate(trees):
                runs[k][command].append(cli_run(command, log_path, tmp, tree))
    return [{c: (min(w for w, _c in r[c]), min(cpu for _w, cpu in r[c])) for c in CLI_COMMANDS} for r in runs]


def stages_elsewhere(log_path: Path, out_path: Path, tree: str) -> tuple[int, list[tuple[str, float]]]:
    """:func:`breakdown` run in a subprocess with ``tree``'s code on ``PYTHONPATH``."""
    done = subprocess.run([sys.executable, __file__, "--log", str(log_path), "--stages-json", str(out_path)],
                          check=True, env=dict(os.environ, PYTHONPATH=tree), capture_output=True, text=True)
    n, rows = json.loads(done.stdout.strip().splitlines()[-1])
    return n, [tuple(r) for r in rows]


def write_log(path: Path, samples: int):
    """The benchmark log (module docstring) at ``path``; returns the response map and the events."""
    rmap = model.compute_response_map(model.load_rotor(Path(model.__file__).parent / "rotors" / "air_blower.toml"))
    scale = balance_grade_scale(MonitorConfig().rules.excess_response.balance_grade_mm_s, rmap)
    n_ticks = max(samples // (1 + len(rmap.sensor_names)), 100)
    scenario = build_scenario("unbalance-growth", rmap, growth_s=0.8 * n_ticks / 10.0, hold_s=0.2 * n_ticks / 10.0)
    events = simulate(scenario, rmap, unbalance_scale=scale, start_ns=1_700_000_000_000_000_000, seed=1)
    with mcap_output(path) as out:
        out.write_map(rmap.asset, rmap, "bench", events[0].receive_ns)
        for e in events:
            out.write_sample(e)
    return rmap, events


def long_log_main(args) -> int:
    """``--log PATH --cli-only [--against DIR]``: the CLI rows and the stage breakdown on an existing log."""
    log_path = Path(args.log)
    names = ["this tree"] + ([f"--against {args.against}"] if args.against else [])
    trees = [None] + ([args.against] if args.against else [])
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        load_before = os.getloadavg()
        timings = cli_rows(log_path, tmp, args.repeat, trees)
        load_cli = os.getloadavg()
        stages = [breakdown(log_path, tmp / "breakdown.mcap") if tree is None
                  else stages_elsewhere(log_path, tmp / "breakdown.mcap", tree) for tree in trees]
        load_after = os.getloadavg()
    n = stages[0][0]
    print(f"{log_path}: {n} samples, {log_path.stat().st_size / 1e6:.1f} MB; CLI best of {args.repeat}, trees taking "
          f"turns; load average (1 min) {load_before[0]:.1f} before, {load_cli[0]:.1f} after the CLI runs, "
          f"{load_after[0]:.1f} after the breakdowns")
    for name, timing in zip(names, timings):
        print(f"{name}: CLI start (--help) {timing['help'][0]:.2f} s wall, {timing['help'][1]:.2f} s CPU")
        for command in CLI_COMMANDS[1:]:
            wall, cpu = timing[command]
            print(f"  CLI {command:<11} {n / wall:>11,.0f} samples/s wall ({1e6 * wall / n:6.2f} us/sample), "
                  f"{n / cpu:>11,.0f} samples/CPU-s ({1e6 * cpu / n:6.2f} us)")
    header = "".join(f"{name[:24]:>26}" for name in names)
    print(f"where the time goes (one in-process replay with -o, thread CPU time, us/sample):\n  {'stage':<62}{header}"
          + ("  before/after" if len(trees) > 1 else ""))
    for k, (stage, us) in enumerate(stages[0][1]):
        values = [st[1][k][1] for st in stages]
        ratio = f"  x{values[-1] / us:.2f}" if len(trees) > 1 and us > 0 else ""
        print(f"  {stage:<62}" + "".join(f"{v:26.2f}" for v in values) + ratio)
    for name, timing in zip(names, timings):
        without, with_o = n / timing["without -o"][0], n / timing["with -o"][0]
        print(f"RESULT {name}: CLI {without:,.0f} samples/s without -o (aim {WITHOUT_OUTPUT_TARGET:,}, "
              f"x{without / WITHOUT_OUTPUT_TARGET:.3f}), {with_o:,.0f} samples/s with -o "
              f"(aim {WITH_OUTPUT_TARGET:,}, x{with_o / WITH_OUTPUT_TARGET:.3f}) (wall)")
    if len(trees) > 1:
        ratios = ", ".join(f"x{timings[1][c][m] / timings[0][c][m]:.2f} {c} ({what})" for c in CLI_COMMANDS[1:]
                           for m, what in ((0, "wall"), (1, "CPU")))
        print(f"RESULT this tree against {args.against}: {ratios}")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--samples", type=int, default=300_000, help="samples in the benchmark log")
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--write-log", metavar="PATH", help="only write the benchmark log of --samples to PATH")
    ap.add_argument("--log", metavar="PATH", help="an existing benchmark log (with --cli-only)")
    ap.add_argument("--cli-only", action="store_true", help="only the CLI rows and the stage breakdown, on --log")
    ap.add_argument("--against", metavar="DIR", help="with --cli-only: the same with the source tree DIR, in this run")
    ap.add_argument("--stages-json", metavar="OUT", help=argparse.SUPPRESS)   # stages_elsewhere's subprocess
    args = ap.parse_args(argv)
    if args.write_log:
        write_log(Path(args.write_log), args.samples)
        return 0
    if args.stages_json:
        print(json.dumps(breakdown(Path(args.log), Path(args.stages_json))))
        return 0
    if args.cli_only:
        if not args.log:
            ap.error("--cli-only needs --log PATH (write one with --write-log)")
        return long_log_main(args)

    config = MonitorConfig()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        log_path = tmp / "bench.mcap"
        rmap, events = write_log(log_path, args.samples)
        n = len(events)
        messages = recover_log(log_path).messages
        payloads = [orjson.dumps(d) for topic, d in zip(messages.topics, messages.data)
                    if topic in (TOPIC_SPEED, TOPIC_ACCEL)]
        decoded = [i for i in items_from_log(messages) if type(i) in (SpeedSample, AccelSample)]
        size_mb = log_path.stat().st_size / 1e6

        def json_decode():
            loads = json.loads
            for p in payloads:
                loads(p)

        def orjson_decode():
            loads = orjson.loads
            for p in payloads:
                loads(p)

        def comparator_batches():
            comparator = Comparator(config, {rmap.asset: rmap})
            for start in range(0, len(decoded), BATCH_EVENTS):
                comparator.evaluate_batch(decoded[start:start + BATCH_EVENTS])

        def comparator_one_at_a_time():
            evaluate = Comparator(config, {rmap.asset: rmap}).evaluate
            for e in decoded[:20_000]:
                evaluate(e, e.receive_ns)

        def read_only():
            recover_log(log_path)

        def in_process(with_output: bool):
            def run():
                recovered = recover_log(log_path)
                settings = settings_for_log(recovered)
                comparator = Comparator(settings.config, settings.maps)
                if with_output:
                    with mcap_output(tmp / "out.mcap") as out:
                        replay_log(recovered.messages, comparator, out, maps_by_hash=settings.maps_by_hash)
                else:
                    replay_log(recovered.messages, comparator, maps_by_hash=settings.maps_by_hash)
            return run

        (start_s, _cpu), (without_s, _cpu), (with_s, _cpu) = cli_rows(log_path, tmp, args.repeat)[0].values()
        rows = [
            ("json.loads of the log's payloads (baseline)", best(json_decode, args.repeat), n),
            ("orjson.loads of the log's payloads (baseline)", best(orjson_decode, args.repeat), n),
            ("reading the log (recover_log)", best(read_only, args.repeat), n),
            ("Comparator.evaluate_batch alone", best(comparator_batches, args.repeat), n),
            ("Comparator.evaluate, one event at a time", best(comparator_one_at_a_time, args.repeat), 20_000),
            ("offline replay in process", best(in_process(False), args.repeat), n),
            ("offline replay in process, -o OUT.mcap", best(in_process(True), args.repeat), n),
            ("CLI: blower-replay backtest LOG --workers 1", without_s, n),
            ("CLI: blower-replay LOG --offline -o OUT.mcap", with_s, n),
        ]
        _n, stages = breakdown(log_path, tmp / "breakdown.mcap")

    n_speed = sum(1 for e in events if type(e) is SpeedSample)
    print(f"replay bench: {n} samples ({n_speed} speed, {n - n_speed} 1X accel), log {size_mb:.1f} MB, "
          f"best of {args.repeat}; CLI start (--help) {start_s:.2f} s")
    orjson_rate = n / rows[1][1]
    for name, seconds, count in rows:
        rate = count / seconds
        print(f"  {name:<48} {rate:>11,.0f} samples/s  {1e6 * seconds / count:6.2f} us/sample  "
              f"x{rate / orjson_rate:5.2f} orjson.loads")
    print("where the time goes (one in-process replay with -o, this thread's CPU time, us/sample; "
          "the totals include the stages above them):")
    for stage, us in stages:
        print(f"  {stage:<62} {us:6.2f}")
    without, with_o = n / rows[7][1], n / rows[8][1]
    print(f"RESULT CLI offline replay: {without:,.0f} samples/s without -o (aim {WITHOUT_OUTPUT_TARGET:,}, "
          f"x{without / WITHOUT_OUTPUT_TARGET:.2f}), {with_o:,.0f} samples/s with -o (aim {WITH_OUTPUT_TARGET:,}, "
          f"x{with_o / WITH_OUTPUT_TARGET:.2f}); the comparator alone {n / rows[3][1]:,.0f} samples/s, "
          f"orjson.loads alone {orjson_rate:,.0f} samples/s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
