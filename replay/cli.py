"""``blower-replay``: re-publish a monitor log, replay it offline, or run a simulated plant.

Command-line contract (``interfaces.md``):

- ``blower-replay LOG.mcap [--rate R | --max] [--prefix P] [--connect E]...``
- ``blower-replay LOG.mcap --offline [--rotor ROTOR | --map MAP] -o OUT.mcap``
- ``blower-replay simulate ROTOR [--scenario NAME] [--prefix P] [--connect E]... [-o OUT.mcap]``

Exit status: 0 when something was replayed (a damaged log is replayed as far as it is intact, and
what was skipped is reported on stderr); 1 when nothing is readable or the run failed (no
subscriber, no map, bad rotor file); 2 for a usage error.
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from collections.abc import Sequence
from pathlib import Path

log = logging.getLogger("replay")

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2


def _replay_parser() -> argparse.ArgumentParser:
    from monitor.zenoh_session import add_session_args

    p = argparse.ArgumentParser(
        prog="blower-replay",
        description="Re-publish the speed and accelerometer samples of a monitor MCAP log on Zenoh with their "
                    "recorded timing, or (--offline) run the monitor's comparator over it without Zenoh. "
                    "Also: 'blower-replay simulate ROTOR ...' (see 'blower-replay simulate --help').")
    p.add_argument("log", metavar="LOG.mcap", help="MCAP log written by blower-monitor (or by this tool)")
    speed = p.add_mutually_exclusive_group()
    speed.add_argument("--rate", type=float, default=1.0, metavar="R", help="replay speed factor (default 1.0)")
    speed.add_argument("--max", action="store_true", help="publish as fast as possible (re-based timestamps compress durations; "
                       "with --keep-timestamps the monitor's rules see the recorded ones)")
    p.add_argument("--prefix", default=None, help="key prefix (default: blower)")
    p.add_argument("--wait", type=float, default=10.0, metavar="S",
                   help="seconds to wait for the monitor's subscribers (default 10)")
    p.add_argument("--wait-for-monitor", action="store_true",
                   help="also wait until a monitor publishes the status of the log's assets (it has their maps)")
    p.add_argument("--keep-timestamps", action="store_true",
                   help="send the recorded timestamp_ns instead of re-basing them on the current time")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    off = p.add_argument_group("offline")
    off.add_argument("--offline", action="store_true", help="run the comparator over the log, no Zenoh")
    maps = off.add_mutually_exclusive_group()
    maps.add_argument("--rotor", action="append", default=[], metavar="ROTOR", help="rotor file (map computed)")
    maps.add_argument("--map", action="append", default=[], metavar="MAP", help="response-map file")
    off.add_argument("-o", "--output", metavar="OUT.mcap", help="write samples, predictions and alerts here")
    off.add_argument("--config", metavar="FILE", help="monitor configuration (default: the shipped monitor.toml)")
    p.add_argument("--log-level", default="WARNING")
    add_session_args(p)
    return p


def _simulate_parser() -> argparse.ArgumentParser:
    from monitor.zenoh_session import add_session_args

    from .simulate import SCENARIOS

    p = argparse.ArgumentParser(
        prog="blower-replay simulate",
        description="A simulated plant: physically consistent speed and 1X accelerometer samples computed from "
                    "the rotor's response map, published on Zenoh in real time or written to an MCAP file.")
    p.add_argument("rotor", metavar="ROTOR", help="rotor file (TOML)")
    p.add_argument("--scenario", default="run-up", choices=sorted(SCENARIOS), help="default: run-up")
    p.add_argument("--set", action="append", default=[], metavar="KNOB=VALUE",
                   help="scenario knob, e.g. duration_s=30 (demo) or dwell_s=40 (dwell); may repeat")
    p.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
    p.add_argument("--rate", type=float, default=1.0, metavar="R", help="publish speed factor (default 1.0)")
    p.add_argument("--prefix", default=None, help="key prefix (default: blower)")
    p.add_argument("--wait", type=float, default=10.0, metavar="S", help="seconds to wait for subscribers")
    p.add_argument("--wait-for-monitor", action="store_true",
                   help="also wait until a monitor publishes the asset's status (it has the asset's map)")
    p.add_argument("-o", "--output", metavar="OUT.mcap", help="write the samples to this MCAP file instead")
    p.add_argument("--config", metavar="FILE", help="monitor configuration (balance grade, excess threshold)")
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--log-level", default="WARNING")
    add_session_args(p)
    return p


def _monitor_config(path):
    from monitor.config import default_config_path, load_config

    return load_config(path or default_config_path())


def _knobs(pairs: list[str]) -> dict:
    out = {}
    for pair in pairs:
        name, sep, value = pair.partition("=")
        if not sep or not name:
            raise ValueError(f"--set {pair!r}: expected KNOB=VALUE")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            out[name.strip()] = value.strip()
    return out


def _session(args):
    from monitor.zenoh_session import open_session, settings_from_args

    return open_session(settings_from_args(args, role="connect"))


def _progress(args, total: int, label: str):
    from .live import ProgressBar

    # only worth drawing for a log of more than a few seconds
    return None if args.no_progress or total < 100 else ProgressBar(total, sys.stderr, label=label)


# -- blower-replay LOG.mcap ---------------------------------------------------------------------------
def replay_main(args) -> int:
    from monitor.mcap_read import log_samples, recover_log

    try:
        recovered = recover_log(args.log)
    except OSError as exc:
        print(f"blower-replay: cannot open {args.log}: {exc}", file=sys.stderr)
        return EXIT_FAILED
    damaged = not recovered.complete or recovered.skipped or recovered.undecodable_messages
    if damaged:
        print(f"blower-replay: {recovered.summary()}", file=sys.stderr)
    if args.offline:
        return _offline(args, recovered)
    samples = log_samples(recovered)
    if not samples:
        print(f"blower-replay: {args.log}: no readable sample to replay", file=sys.stderr)
        return EXIT_FAILED
    return _publish(args, samples, label=Path(args.log).name, rate=None if args.max else args.rate,
                    keep_timestamps=args.keep_timestamps)


def _publish(args, samples, *, label: str, rate, keep_timestamps: bool = False) -> int:
    from monitor.zenoh_session import DEFAULT_PREFIX

    from .live import NoSubscriberError, publish_samples, wait_for_monitor

    if rate is not None and not rate > 0:
        print(f"blower-replay: --rate must be positive, got {rate}", file=sys.stderr)
        return EXIT_USAGE
    prefix = args.prefix or DEFAULT_PREFIX
    with _session(args) as session:
        if args.wait_for_monitor:
            assets = sorted({s.asset for s in samples})
            if not wait_for_monitor(session, prefix, assets, args.wait):
                print(f"blower-replay: no monitor published the status of {', '.join(assets)} within "
                      f"{args.wait:g} s", file=sys.stderr)
                return EXIT_FAILED
        try:
            stats = publish_samples(session, samples, prefix=prefix, rate=rate, wait_s=args.wait,
                                    progress=_progress(args, len(samples), label), keep_timestamps=keep_timestamps)
        except NoSubscriberError as exc:
            print(f"blower-replay: {exc}; is a monitor running with prefix {prefix!r}?", file=sys.stderr)
            return EXIT_FAILED
    print(f"blower-replay: published {stats.samples_sent} samples in {stats.elapsed_s:.1f} s", file=sys.stderr)
    return EXIT_OK


def _offline(args, recovered) -> int:
    from monitor.comparator import Comparator

    from .mcap_out import mcap_output
    from .offline import OfflineError, maps_for_log, replay_log

    if not recovered.readable:
        print(f"blower-replay: {args.log}: nothing readable", file=sys.stderr)
        return EXIT_FAILED
    if not args.output:
        print("blower-replay: --offline needs -o OUT.mcap", file=sys.stderr)
        return EXIT_USAGE
    try:
        config = _monitor_config(args.config)
        maps = maps_for_log(args.rotor, args.map, recovered.metadata)
    except (OfflineError, ValueError) as exc:
        print(f"blower-replay: {exc}", file=sys.stderr)
        return EXIT_FAILED
    comparator = Comparator(config, maps)
    metadata = {f"map/{a}": {"content_hash": m.content_hash, "source": "offline replay"} for a, m in maps.items()}
    metadata["replay"] = {"source_log": str(args.log), "mode": "offline"}
    with mcap_output(args.output, metadata=metadata) as out:
        result = replay_log(recovered.messages, comparator, out)
    if result.samples + result.rejected == 0:
        print(f"blower-replay: {args.log}: no sample in the log", file=sys.stderr)
        return EXIT_FAILED
    print(_alert_table(result.alerts))
    print(f"blower-replay: {result.samples} samples, {result.rejected} rejected, {result.predictions} predictions, "
          f"{len(result.alerts)} alert transitions in {result.elapsed_s:.2f} s "
          f"({result.events_per_s:,.0f} samples/s); wrote {args.output}", file=sys.stderr)
    return EXIT_OK


def _alert_table(alerts) -> str:
    from .table import alert_table

    return alert_table(alerts)


# -- blower-replay simulate ---------------------------------------------------------------------------
def simulate_main(args) -> int:
    import model
    from monitor.rules.excess_response import balance_grade_scale

    from .mcap_out import mcap_output
    from .simulate import build_scenario, simulate

    try:
        config = _monitor_config(args.config)
        rotor = model.load_rotor(args.rotor)
        rmap = model.compute_response_map(rotor)
        knobs = _knobs(args.set)
        if args.scenario in ("unbalance-growth", "demo"):
            # the scenario grows the unbalance past the threshold the monitor is configured with
            knobs.setdefault("excess_ratio", config.rules.excess_response.threshold_ratio)
        scenario = build_scenario(args.scenario, rmap, **knobs)
    except (ValueError, TypeError) as exc:
        print(f"blower-replay simulate: {exc}", file=sys.stderr)
        return EXIT_FAILED
    scale = balance_grade_scale(config.rules.excess_response.balance_grade_mm_s, rmap)
    samples = simulate(scenario, rmap, unbalance_scale=scale, start_ns=time.time_ns(), seed=args.seed)
    expected = ", ".join(f"{a.rule} {a.state}{' ' + a.sensor if a.sensor else ''}" for a in scenario.expected_alerts)
    print(f"blower-replay simulate: scenario {scenario.name!r}: {scenario.description}; {len(samples)} samples; "
          f"designed alerts: {expected or 'none'}", file=sys.stderr)
    if args.output:
        metadata = {f"map/{rmap.asset}": {"content_hash": rmap.content_hash,
                                          "source": f"computed from rotor file {args.rotor}"},
                    "simulation": {"scenario": scenario.name, "seed": str(args.seed),
                                   "description": scenario.description}}
        with mcap_output(args.output, metadata=metadata) as out:
            for s in samples:
                out.write_sample(s)
        print(f"blower-replay simulate: wrote {args.output}", file=sys.stderr)
        return EXIT_OK
    return _publish(args, samples, label=scenario.name, rate=args.rate)


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    simulate_mode = argv[:1] == ["simulate"]
    parser = _simulate_parser() if simulate_mode else _replay_parser()
    args = parser.parse_args(argv[1:] if simulate_mode else argv)
    logging.basicConfig(level=args.log_level.upper(), format="%(asctime)s %(name)s %(levelname)s %(message)s")
    try:
        return simulate_main(args) if simulate_mode else replay_main(args)
    except KeyboardInterrupt:
        print("blower-replay: interrupted", file=sys.stderr)
        return EXIT_FAILED


if __name__ == "__main__":
    sys.exit(main())
