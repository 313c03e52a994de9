"""``blower-monitor``: ``run`` the live monitor, or ``demo`` (the replay package's self-contained demo).

Command-line contract (``shared/design/interfaces.md``)::

    blower-monitor run [--config FILE] [--prefix P] [--connect E]... [--listen E]...
                       [--rotor ROTOR]... [--map MAP]... [--log-dir DIR] [--assets PATTERN]...
                       [--monitor-id ID] [--standby]
    blower-monitor demo [--duration S] [--log-dir DIR]

Every configuration value is also a flag: the common ones by name, any other with
``--set SECTION.KEY=VALUE`` (a TOML value, e.g. ``--set rules.excess_response.delay_s=3``).
Precedence: flags > ``--config`` file > built-in defaults (``monitor/monitor.toml``).
"""

from __future__ import annotations

import argparse
import json
import logging
import signal
import sys
import threading
import tomllib
from collections.abc import Sequence

from model.clikit import Parser, UsageError, add_logging_args, check_output_dir, run_cli, setup_logging

from .shard import asset_pattern
from .zenoh_session import SessionSettings, StoppedBeforeConnect, add_session_args, key_prefix

log = logging.getLogger("monitor")

#: GIL switch interval for the monitor process [s]. Python's default (5 ms) is added to a zenoh
#: callback's delivery while the worker thread is busy (ecosystem-notes.md, "Zenoh"); 1 ms keeps
#: the publish-to-alert latency well under 10 ms at a small cost in throughput.
SWITCH_INTERVAL_S = 0.001


def _set_item(data: dict, dotted: str, value) -> None:
    keys = dotted.split(".")
    node = data
    for k in keys[:-1]:
        node = node.setdefault(k, {})
        if not isinstance(node, dict):
            raise UsageError(f"--set {dotted}: {k!r} is not a section")
    node[keys[-1]] = value


def _toml_value(text: str):
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text   # a bare word is a string


def monitor_id_arg(text: str) -> str:
    """An argparse ``type`` for ``--monitor-id`` (one key chunk)."""
    from .fleet import monitor_id_problem

    problem = monitor_id_problem(text)
    if problem is not None:
        raise argparse.ArgumentTypeError(f"{text!r} is not a monitor id: {problem}; e.g. site-a-mon-1")
    return text


def build_parser() -> argparse.ArgumentParser:
    p = Parser(prog="blower-monitor", description="Live vibration monitor for air blowers.")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    run = sub.add_parser("run", help="run the live monitor",
                         description="Subscribe to PREFIX/*/speed and PREFIX/*/accel/*, compare with the "
                                     "rotor model, publish alerts, log to MCAP and Rerun.")
    add_session_args(run, config_help="monitor configuration (TOML; default: the built-in monitor.toml)")
    run.add_argument("--prefix", type=key_prefix, help="key prefix of every Zenoh key (default: blower)")
    run.add_argument("--rotor", action="append", metavar="ROTOR", help="rotor file to compute a map from; may repeat")
    run.add_argument("--map", action="append", metavar="MAP", help="response-map file; may repeat")
    run.add_argument("--assets", action="append", metavar="PATTERN", type=asset_pattern,
                     help="monitor only the assets whose names match this shell glob (e.g. 'hall-2-*'); may "
                          "repeat (a union); default: every asset it has a map for")
    run.add_argument("--monitor-id", type=monitor_id_arg, metavar="ID",
                     help="this monitor's id in its liveliness tokens, alerts and status (default: HOST-PID-XXXX); "
                          "of two owners of one asset the lower id keeps it")
    run.add_argument("--standby", action="store_true",
                     help="hot standby: evaluate every asset, publish nothing, take an asset over when its "
                          "owner's liveliness token disappears")
    run.add_argument("--log-dir", metavar="DIR", help="where .mcap and .rrd files go (default: .)")
    run.add_argument("--status-period", type=float, metavar="S", help="status every S seconds")
    run.add_argument("--queue-size", type=int, metavar="N", help="bounded ingest queue length")
    run.add_argument("--mcap-rotate-bytes", type=int, metavar="N",
                     help="start a new MCAP file once the current one holds N bytes")
    run.add_argument("--mcap-rotate-s", type=float, metavar="S",
                     help="start a new MCAP file every S seconds")
    run.add_argument("--mcap-flush-interval", type=float, metavar="S",
                     help="close the MCAP chunk this often: bounds the loss after a SIGKILL")
    run.add_argument("--no-mcap", action="store_true", help="do not write MCAP")
    run.add_argument("--no-rerun", action="store_true", help="do not write the Rerun recording")
    run.add_argument("--viewer", action="store_true", help="also spawn a live Rerun viewer")
    run.add_argument("--rerun-connect", metavar="URL",
                     help="also stream to a running Rerun viewer (start it with: rerun --bind 127.0.0.1)")
    run.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                     help="any configuration value, dotted TOML path, e.g. rules.excess_response.delay_s=3")
    run.add_argument("--json", action="store_true",
                     help="print the final statistics as one JSON object on stdout instead of a sentence")
    add_logging_args(run, default="info")
    demo = sub.add_parser("demo", help="self-contained demo: model, simulated plant and monitor "
                                       "(see blower-monitor demo --help)", add_help=False)
    demo.add_argument("demo_args", nargs=argparse.REMAINDER)
    return p


def config_from_args(args: argparse.Namespace):
    """The validated :class:`MonitorConfig` of a ``run`` command line (file, then flags)."""
    from .config import MonitorConfig, load_config

    base = load_config(args.config) if args.config else MonitorConfig()
    data = base.model_dump()
    flags = {
        "prefix": args.prefix, "log_dir": args.log_dir, "rotors": args.rotor, "maps": args.map,
        "assets": args.assets,
        "status_period_s": args.status_period, "zenoh.mode": args.mode, "zenoh.connect": args.connect,
        "zenoh.listen": args.listen, "ingest.queue_size": args.queue_size,
        "mcap.rotate_bytes": args.mcap_rotate_bytes, "mcap.rotate_s": args.mcap_rotate_s,
        "mcap.flush_interval_s": args.mcap_flush_interval, "rerun.connect_url": args.rerun_connect,
        "fleet.monitor_id": args.monitor_id,
    }
    for dotted, value in flags.items():
        if value is not None:
            _set_item(data, dotted, value)
    if args.no_mcap:
        _set_item(data, "mcap.enabled", False)
    if args.no_rerun:
        _set_item(data, "rerun.enabled", False)
    if args.standby:
        _set_item(data, "fleet.standby", True)
    if args.viewer:
        _set_item(data, "rerun.spawn_viewer", True)
    _set_items(data, args.set)
    return base.with_overrides(**data)


def _set_items(data: dict, items) -> None:
    for item in items:
        dotted, sep, text = item.partition("=")
        if not sep or not dotted:
            raise UsageError(f"--set {item!r}: expected KEY=VALUE, e.g. rules.excess_response.delay_s=3")
        _set_item(data, dotted.strip(), _toml_value(text.strip()))


def apply_sets(config, items):
    """``config`` (a MonitorConfig) with ``--set SECTION.KEY=VALUE`` items applied, validated
    (``blower-replay --offline --set`` over a log's configuration uses this too)."""
    data = config.model_dump()
    _set_items(data, items)
    return config.with_overrides(**data)


def run_main(args: argparse.Namespace) -> int:
    """``blower-monitor run``; a bad flag, config or map file raises (one line, exit 2, by ``clikit``)."""
    config = config_from_args(args)
    if config.mcap.enabled or config.rerun.enabled:
        check_output_dir(config.log_dir, "the MCAP and .rrd logs")
    from .service import MonitorService, load_maps   # after the checks of the command line and configuration

    maps = load_maps(config.rotors, config.maps)
    if maps and config.assets:
        from .shard import AssetSelection

        selection = AssetSelection(config.assets)
        if not selection.select(maps):
            raise UsageError(f"--assets {' '.join(config.assets)}: matches none of the assets of the maps given "
                             f"({', '.join(sorted(maps))})")
    settings = SessionSettings(mode=config.zenoh.mode, connect=tuple(config.zenoh.connect),
                               listen=tuple(config.zenoh.listen), role="listen",
                               zenoh_config_file=args.zenoh_config)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, _frame: (log.info("signal %d: stopping", signum), stop.set()))
    sys.setswitchinterval(SWITCH_INTERVAL_S)
    service = MonitorService(config, maps=maps, session_settings=settings)
    try:
        stats = service.run(stop)
    except StoppedBeforeConnect as exc:
        print(f"blower-monitor: {exc}; nothing was monitored", file=sys.stderr, flush=True)
        return 0
    if args.json:
        print(json.dumps(dict(stats.as_dict(), mcap_paths=list(map(str, stats.mcap_paths)), rrd_path=stats.rrd_path)),
              flush=True)
    else:
        print(f"blower-monitor: {stats_sentence(stats)}", flush=True)
    return 0


def stats_sentence(stats) -> str:
    """The final statistics of a run as one readable line (rejections by reason, files written)."""
    rejected = sum(stats.rejected.values())
    reasons = ", ".join(f"{reason} {n}" for reason, n in stats.rejected.most_common())
    files = [*map(str, stats.mcap_paths), *([stats.rrd_path] if stats.rrd_path else [])]
    return (f"received {stats.received}, accepted {stats.accepted}, rejected {rejected}"
            + (f" ({reasons})" if reasons else "")
            + f", queue overflow {stats.queue_overflow}, log overflow {stats.log_overflow}, "
            + (f"other shards' samples {stats.other_shard}, " if stats.other_shard else "")
            + f"{stats.predictions} predictions, {stats.alerts} alert transitions"
            + (f" ({stats.alerts_published} published)" if stats.alerts_published != stats.alerts else "")
            + f"; files: {', '.join(files) or 'none'}")


def _main(argv: list[str]) -> int:
    if argv[:1] == ["demo"]:
        from replay.demo import run as demo_run   # lazy: the demo pulls in the simulator
        return demo_run(argv[1:])
    args = build_parser().parse_args(argv)
    setup_logging(args.log_level)
    return run_main(args)


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    return run_cli(" ".join(["blower-monitor", *argv[:1]]) if argv[:1] in (["run"], ["demo"]) else "blower-monitor",
                   _main, argv)


__all__ = ["main", "build_parser", "config_from_args"]

if __name__ == "__main__":
    sys.exit(main())
