"""``blower-replay``: re-publish a monitor log, replay it offline, or run a simulated plant.

Command-line contract (``interfaces.md``):

- ``blower-replay LOG.mcap [--rate R | --max] [--prefix P] [--connect E]...``
- ``blower-replay LOG.mcap --offline [--rotor ROTOR | --map MAP] [-o OUT.mcap]``: without
  ``--rotor``/``--map``/``--config`` the maps and configuration the log holds
  (``replay.offline.settings_for_log``); ``--set KEY=VALUE`` on top of either configuration
- ``blower-replay simulate ROTOR [--scenario NAME] [--prefix P] [--connect E]... [-o OUT.mcap]``
- ``blower-replay backtest LOG.mcap... [--set KEY=V1,V2,...]... [--rotor R | --map M] [--config F]
  [--workers N | --scheduler ADDRESS] [--json]`` (``replay.backtest``, ``replay.cluster``)

Exit status (``clikit``): 0 when something was replayed (a damaged log is replayed as far as it is
intact, and what was skipped is reported on stderr); 2 for a usage error or an input file that is
not a readable log, rotor or map; 1 when the run failed (no subscriber, no monitor).
"""

from __future__ import annotations

import argparse
import json
import logging
import re
import sys
import time
from collections.abc import Sequence
from contextlib import nullcontext
from pathlib import Path

from model.clikit import (EXIT_OK, Parser, RuntimeFailure, UsageError, add_logging_args, non_negative_seconds,
                          output_file_arg, positive_int, positive_number, progress_bar, run_cli, setup_logging, suggest_command)

log = logging.getLogger("replay")

COMMANDS = ("simulate", "backtest")
#: Logs smaller than this are read in well under a second: no reading bar [bytes].
READ_PROGRESS_MIN_BYTES = 4 * 1024 * 1024
_MCAP_OUT = ((".mcap",), "MCAP log")
_LOG_HINT = "give an MCAP log written by blower-monitor run or blower-replay simulate -o"


def _replay_parser() -> argparse.ArgumentParser:
    from monitor.zenoh_session import add_session_args, key_prefix

    p = Parser(
        prog="blower-replay",
        description="Re-publish the speed and accelerometer samples of a monitor MCAP log on Zenoh with their "
                    "recorded timing, or (--offline) run the monitor's comparator over it without Zenoh. "
                    "Also: 'blower-replay simulate ROTOR ...' and 'blower-replay backtest LOG.mcap... --set KEY=V1,V2' "
                    "(see their --help).")
    p.add_argument("log", metavar="LOG.mcap", help="MCAP log written by blower-monitor (or by this tool)")
    speed = p.add_mutually_exclusive_group()
    speed.add_argument("--rate", type=positive_number, default=1.0, metavar="R", help="replay speed factor (default 1.0)")
    speed.add_argument("--max", action="store_true", help="publish as fast as possible (re-based timestamps compress durations; "
                       "with --keep-timestamps the monitor's rules see the recorded ones)")
    p.add_argument("--prefix", type=key_prefix, default=None, help="key prefix of every Zenoh key (default: blower)")
    p.add_argument("--wait", type=non_negative_seconds, default=10.0, metavar="S",
                   help="seconds to wait for the monitor's subscribers (default 10)")
    p.add_argument("--wait-for-monitor", action="store_true",
                   help="also wait until a monitor publishes the status of the log's assets (it has their maps)")
    p.add_argument("--keep-timestamps", action="store_true",
                   help="send the recorded timestamp_ns instead of re-basing them on the current time")
    p.add_argument("--no-progress", action="store_true",
                   help="no progress bar (one is drawn only when stderr is a terminal)")
    p.add_argument("--json", action="store_true",
                   help="print the final summary as one JSON object on stdout instead of a sentence on stderr")
    off = p.add_argument_group("offline")
    off.add_argument("--offline", action="store_true", help="run the comparator over the log, no Zenoh")
    maps = off.add_mutually_exclusive_group()
    maps.add_argument("--rotor", action="append", default=[], metavar="ROTOR",
                      help="rotor file (TOML) to compute the map from, instead of the maps the log holds; may repeat")
    maps.add_argument("--map", action="append", default=[], metavar="MAP",
                      help="response-map file (.npz from blower-model map), instead of the log's; may repeat")
    off.add_argument("-o", "--output", type=output_file_arg(*_MCAP_OUT), metavar="OUT.mcap",
                     help="write samples, predictions and alerts here (without it: the alerts only)")
    off.add_argument("--config", metavar="FILE",
                     help="monitor configuration instead of the one the log records (logs without one: the shipped "
                          "monitor.toml)")
    off.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="offline_set",
                     help="override one configuration value over the log's (or --config's), e.g. "
                          "rules.excess_response.delay_s=3; may repeat")
    add_logging_args(p)
    add_session_args(p)
    return p


def _simulate_parser() -> argparse.ArgumentParser:
    from model.clikit import non_negative_int
    from monitor.zenoh_session import add_session_args, key_prefix

    from .simulate import SCENARIOS, describe_knobs

    knobs = "; ".join(f"{name}: {describe_knobs(name)}" for name in SCENARIOS)
    p = Parser(
        prog="blower-replay simulate",
        description="A simulated plant: physically consistent speed and 1X accelerometer samples computed from "
                    "the rotor's response map, published on Zenoh in real time or written to an MCAP file.")
    p.add_argument("rotor", metavar="ROTOR", help="rotor file (TOML), e.g. model/rotors/air_blower.toml")
    p.add_argument("--scenario", default="run-up", choices=sorted(SCENARIOS), help="default: run-up")
    p.add_argument("--set", action="append", default=[], metavar="KNOB=VALUE",
                   help=f"a knob of the scenario (times [s], speeds [rpm]); may repeat. Knobs (default): {knobs}")
    p.add_argument("--seed", type=non_negative_int, default=0, help="noise seed, an integer >= 0 (default 0)")
    p.add_argument("--rate", type=positive_number, default=1.0, metavar="R", help="publish speed factor (default 1.0)")
    p.add_argument("--prefix", type=key_prefix, default=None, help="key prefix of every Zenoh key (default: blower)")
    p.add_argument("--wait", type=non_negative_seconds, default=10.0, metavar="S",
                   help="seconds to wait for subscribers (default 10)")
    p.add_argument("--wait-for-monitor", action="store_true",
                   help="also wait until a monitor publishes the asset's status (it has the asset's map)")
    p.add_argument("-o", "--output", type=output_file_arg(*_MCAP_OUT), metavar="OUT.mcap",
                   help="write the samples to this MCAP file instead of publishing them")
    p.add_argument("--config", metavar="FILE", help="monitor configuration (balance grade, excess threshold)")
    p.add_argument("--no-progress", action="store_true",
                   help="no progress bar (one is drawn only when stderr is a terminal)")
    truth = p.add_argument_group("the true machine (a plant that is not the model; replay.truth)")
    truth.add_argument("--true-rotor", metavar="FILE",
                       help="rotor file of the plant (its [[unbalance]] is the plant's); default: ROTOR")
    truth.add_argument("--truth", action="append", default=[], metavar="KEY=VALUE",
                       help="change the plant from its rotor file: bearing_stiffness_factor, bearing_damping_factor, "
                            "support_stiffness_factor, support_damping_factor, disk_damping_factor (x the file's), "
                            "unbalance_ratio.PLANE (x the plane's ISO 21940-11 permissible at the balance grade) and "
                            "unbalance_deg.PLANE (from the keyphasor notch, direction of rotation); may repeat")
    truth.add_argument("--amplitude-noise-pct", type=_non_negative_number, default=None, metavar="P",
                       help="1-sigma relative noise of each 1X amplitude [%%] (default 2)")
    truth.add_argument("--phase-noise-deg", type=_non_negative_number, default=None, metavar="D",
                       help="1-sigma noise of each 1X phase [deg] (default 1)")
    add_logging_args(p)
    add_session_args(p)
    return p


def _non_negative_number(text: str) -> float:
    from model.clikit.parser import _finite_float

    value = _finite_float(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"{text!r}: must be >= 0")
    return value


def _backtest_parser() -> argparse.ArgumentParser:
    p = Parser(
        prog="blower-replay backtest",
        description="The alert transitions each combination of settings would have raised over recorded logs: "
                    "every log replayed offline (the monitor's comparator, no Zenoh) once per combination of the "
                    "--set lists, in parallel worker processes.")
    p.add_argument("logs", nargs="+", metavar="LOG.mcap", help="MCAP logs written by blower-monitor or simulate -o")
    p.add_argument("--set", action="append", default=[], metavar="KEY=V1,V2,...",
                   help="a dotted key of the monitor configuration and the values to try, e.g. "
                        "rules.critical_speed_proximity.dwell_s=10,30; may repeat (every combination is run)")
    maps = p.add_mutually_exclusive_group()
    maps.add_argument("--rotor", action="append", default=[], metavar="ROTOR",
                      help="rotor file (TOML) to compute the map from; may repeat (default: what the log names)")
    maps.add_argument("--map", action="append", default=[], metavar="MAP",
                      help="response-map file (.npz from blower-model map); may repeat")
    p.add_argument("--config", metavar="FILE", help="base monitor configuration (default: the shipped monitor.toml)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=positive_int, default=None, metavar="N",
                       help="worker processes (default: the CPU count); 1 runs in this process")
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="run on the Dask cluster of this scheduler (tcp://HOST:8786) instead of local worker "
                            "processes; needs the [cluster] extra, and every worker must read the logs at these paths")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object on stdout")
    add_logging_args(p)
    return p


def backtest_main(args) -> int:
    from .backtest import backtest, backtest_table, parse_settings, result_json

    settings = parse_settings(args.set)      # before any log is read: a typo fails at once
    started = time.perf_counter()
    result = backtest(args.logs, settings, config=args.config, rotors=args.rotor, maps=args.map,
                      workers=args.workers, scheduler=args.scheduler)
    elapsed_s = time.perf_counter() - started
    for outcome in result.outcomes[0]:
        if outcome.damage:
            print(f"blower-replay backtest: warning: {outcome.damage}", file=sys.stderr)
    if args.json:
        print(result_json(result), flush=True)
    else:
        print(backtest_table(result))
        print(f"blower-replay backtest: {len(result.combos)} combinations x {len(result.logs)} logs in "
              f"{elapsed_s:.2f} s", file=sys.stderr, flush=True)
    return EXIT_OK


def _monitor_config(path):
    from monitor.config import default_config_path, load_config

    return load_config(path or default_config_path())


def _knobs(scenario: str, pairs: list[str]) -> dict:
    """``--set`` pairs as the scenario builder's keyword arguments, typed by the knob's default."""
    from .simulate import describe_knobs, scenario_knobs

    known = scenario_knobs(scenario)
    out = {}
    for pair in pairs:
        name, sep, value = (part.strip() for part in pair.partition("="))
        if not sep or not name:
            raise UsageError(f"--set {pair!r}: expected KNOB=VALUE; knobs of {scenario} (default): "
                             f"{describe_knobs(scenario)}")
        if name not in known:
            raise UsageError(f"--set {name}: scenario {scenario} has no knob {name!r}{suggest_command(name, known)}; "
                             f"its knobs (default): {describe_knobs(scenario)}")
        if isinstance(known[name], float):
            try:
                out[name] = float(value)
            except ValueError:
                raise UsageError(f"--set {name}={value}: not a number") from None
        else:
            out[name] = value
    return out


def _session(args):
    from monitor.zenoh_session import open_session, settings_from_args

    # nothing answering within --wait is a failure (exit 1), as no subscriber within --wait is
    return open_session(settings_from_args(args, role="connect"), connect_wait_s=args.wait)


def _progress(args, total: int, label: str):
    return progress_bar(total, label, enabled=not args.no_progress)


def _summary(args, text: str, **fields) -> None:
    """The final statistics: a sentence on stderr, or with ``--json`` one JSON object on stdout."""
    if getattr(args, "json", False):
        print(json.dumps(fields), flush=True)
    else:
        print(f"blower-replay: {text}", file=sys.stderr, flush=True)


# -- blower-replay LOG.mcap ---------------------------------------------------------------------------
def _check_log_arg(argv: list[str]) -> None:
    """``blower-replay simulat R``: a first word that is neither a command nor a file is a mistyped
    command, not a log with an extra argument."""
    first = argv[0] if argv else ""
    if first and not first.startswith("-") and not Path(first).exists() and re.fullmatch(r"[A-Za-z][\w-]*", first):
        raise UsageError(f"unknown command {first!r}{suggest_command(first, COMMANDS)}; the commands are "
                         f"{', '.join(COMMANDS)}, or give a LOG.mcap file")


def replay_main(args) -> int:
    path = Path(args.log)
    if not path.is_file():
        raise UsageError(f"{path}: {'is a directory' if path.is_dir() else 'no such file'}; {_LOG_HINT}")
    offline_only = [flag for flag, given in (("--rotor", args.rotor), ("--map", args.map), ("-o", args.output),
                                             ("--config", args.config), ("--set", args.offline_set)) if given]
    if offline_only and not args.offline:
        raise UsageError(f"{', '.join(offline_only)}: only with --offline (a live replay re-publishes the samples)")
    if args.output and Path(args.output).exists() and Path(args.output).samefile(path):
        raise UsageError(f"-o {args.output} is the input log; write the replay's output to another file")
    from monitor.mcap_read import log_sample_chunks, stream_log   # after the checks of the command line

    # scanning a large log takes seconds before the replay starts: a bar of its own (bytes)
    reading = progress_bar(path.stat().st_size, f"reading {path.name}", enabled=not args.no_progress,
                           min_total=READ_PROGRESS_MIN_BYTES, in_bytes=True)
    # the log is streamed: its damage, metadata, attachments and map records now, messages chunk by chunk
    recovered = stream_log(path, progress=reading)
    if not recovered.valid_magic and not recovered.readable:
        raise UsageError(f"{path}: not an MCAP file (no MCAP magic at the start); {_LOG_HINT}")
    if not recovered.readable:
        raise UsageError(f"{recovered.summary()}; nothing readable to replay")
    warned = _warn_damage(recovered)
    if args.offline:
        try:
            return _offline(args, recovered)
        finally:
            _warn_damage(recovered, warned)   # what decoding the messages found (malformed records)
    if not recovered.message_count:
        raise UsageError(f"{path}: no speed or accelerometer sample to replay")
    try:    # chunk by chunk: a log of any length is re-published in the memory of one chunk
        return _publish(args, log_sample_chunks(recovered), total=recovered.message_count, label=path.name,
                        rate=None if args.max else args.rate, keep_timestamps=args.keep_timestamps)
    finally:
        _warn_damage(recovered, warned)


def _warn_damage(recovered, already: str | None = None) -> str | None:
    """One warning line on stderr when the log is damaged or holds malformed records (and it says
    something that ``already`` did not); returns what was said."""
    if recovered.complete and not recovered.skipped and not recovered.undecodable_messages \
            and not recovered.bad_records:
        return already
    text = recovered.summary()
    if text != already:
        print(f"blower-replay: warning: {text}", file=sys.stderr)
    return text


def _publish(args, chunks, *, total: int, label: str, rate, keep_timestamps: bool = False) -> int:
    """Publish ``chunks`` (sequences of samples, ``total`` samples in all) to a live monitor."""
    from monitor.zenoh_session import DEFAULT_PREFIX

    from .live import MonitorNotReadyError, MonitorWatch, NoSubscriberError, publish_samples

    prefix = args.prefix or DEFAULT_PREFIX
    # nothing answering at --connect within --wait raises ZenohConnectError: one line, exit 1 (run_cli)
    with _session(args) as session:
        watch = MonitorWatch(session, prefix) if args.wait_for_monitor else None
        try:
            stats = publish_samples(session, chunks, prefix=prefix, rate=rate, wait_s=args.wait,
                                    progress=_progress(args, total, label), keep_timestamps=keep_timestamps,
                                    watch=watch)
        except NoSubscriberError as exc:
            raise RuntimeFailure(f"{exc}; is a monitor running with prefix {prefix!r}?") from None
        except MonitorNotReadyError as exc:
            raise RuntimeFailure(f"{exc}; start blower-monitor run with this prefix and its map") from None
        finally:
            if watch is not None:
                watch.close()
    if not stats.samples_sent:
        raise UsageError(f"{label}: no speed or accelerometer sample to replay")
    _summary(args, f"published {stats.samples_sent} samples in {stats.elapsed_s:.1f} s",
             samples_sent=stats.samples_sent, elapsed_s=round(stats.elapsed_s, 3))
    return EXIT_OK


def _offline(args, recovered) -> int:
    from monitor.comparator import Comparator

    from .mcap_out import mcap_output
    from .offline import replay_log, settings_for_log

    settings = settings_for_log(recovered, config_path=args.config, sets=args.offline_set,
                                rotor_paths=args.rotor, map_paths=args.map)
    config = settings.config
    log.info("offline replay of %s: configuration from %s, maps from %s", args.log, settings.config_source,
             settings.maps_source)
    comparator = Comparator(config, settings.maps)
    metadata = {"replay": {"source_log": str(args.log), "mode": "offline", "config_source": settings.config_source,
                           "maps_source": settings.maps_source}}
    progress = _progress(args, len(recovered.messages), f"offline {Path(args.log).name}")
    # without -o only the alerts are wanted (a threshold tried on history): nothing is written
    with mcap_output(args.output, metadata=metadata, prefix=config.prefix) if args.output else nullcontext() as out:
        if out is not None:
            out.add_run_metadata(config)
            now = time.time_ns()
            for asset, rmap in settings.maps.items():
                out.write_map(asset, rmap, settings.maps_source, now)
        result = replay_log(recovered.messages, comparator, out, progress=progress,
                            maps_by_hash=settings.maps_by_hash)
    if result.samples + result.rejected == 0:
        raise UsageError(f"{args.log}: no sample in the log")
    if not args.json:
        print(_alert_table(result.alerts))
    _summary(args, f"{result.samples} samples, {result.rejected} rejected, {result.predictions} predictions, "
                   f"{len(result.alerts)} alert transitions in {result.elapsed_s:.2f} s "
                   f"({result.events_per_s:,.0f} samples/s)" + (f"; wrote {args.output}" if args.output else ""),
             samples=result.samples, rejected=result.rejected, predictions=result.predictions,
             alert_transitions=len(result.alerts), elapsed_s=round(result.elapsed_s, 3),
             output=str(args.output) if args.output else None,
             alerts=[_alert_dict(a) for a in result.alerts])
    return EXIT_OK


def _alert_dict(alert) -> dict:
    from .offline import alert_record

    return alert_record(alert)


def _alert_table(alerts) -> str:
    from .table import alert_table

    return alert_table(alerts)


# -- blower-replay simulate ---------------------------------------------------------------------------
def simulate_main(args) -> int:
    import model
    from monitor.rules.excess_response import balance_grade_scale

    from .mcap_out import mcap_output
    from .simulate import build_scenario, simulate, simulate_blocks

    knobs = _knobs(args.scenario, args.set)     # before the map is computed: a typo fails at once
    config = _monitor_config(args.config)
    rotor = model.load_rotor(args.rotor, two_plane=True)   # anisotropic supports: the two-plane map
    grade = config.rules.excess_response.balance_grade_mm_s
    plant, truth = _plant(args, rotor, grade)   # before the maps too: a bad --truth fails at once
    rmap = model.compute_response_map(rotor)
    if args.scenario in ("unbalance-growth", "demo"):
        # the scenario grows the unbalance past the threshold the monitor is configured with
        knobs.setdefault("excess_ratio", config.rules.excess_response.threshold_ratio)
    try:
        scenario = build_scenario(args.scenario, rmap, **knobs)
    except (ValueError, TypeError) as exc:       # a knob value the scenario cannot use
        raise UsageError(f"--scenario {args.scenario} {' '.join(args.set)}: {exc}") from None
    scenario = _with_noise_flags(scenario, args)
    plant_map = rmap if plant is None else model.compute_response_map(plant)
    if truth is not None and (truth["unbalance"] or args.true_rotor):
        # the plant's own unbalance is the truth: it holds at the scenario's start, and the
        # scenario's unbalance profile scales it from there
        scale = 1.0 / float(scenario.unbalance_ratio_at(0.0))
    else:
        scale = balance_grade_scale(grade, rmap)
    start_ns = time.time_ns()
    plant_args = dict(unbalance_scale=scale, start_ns=start_ns, seed=args.seed, sensors=rmap.sensor_names)
    expected = ", ".join(f"{a.rule} {a.state}{' ' + a.sensor if a.sensor else ''}" for a in scenario.expected_alerts)
    about = f"blower-replay simulate: scenario {scenario.name!r}: {scenario.description}"
    if args.output:
        # a log like the monitor's (monitor.mcap_log): the configuration, the rotor file and the map
        # it gives, so that `blower-replay OUT --offline` needs no flag; written block by block. The
        # map is the monitor's (rmap); the plant (plant_map) is the truth, recorded as metadata.
        metadata = {"simulation": {"scenario": scenario.name, "seed": str(args.seed),
                                   "description": scenario.description}}
        if truth is not None:
            metadata["truth"] = {"format": "json", "data": json.dumps(truth)}
        written = 0
        with mcap_output(args.output, prefix=config.prefix, metadata=metadata) as out:
            out.add_run_metadata(config)
            out.add_rotor_file(args.rotor, rmap.asset)
            out.write_map(rmap.asset, rmap, f"computed from rotor file {args.rotor}", start_ns)
            for block in simulate_blocks(scenario, plant_map, **plant_args):
                for s in block:
                    out.write_sample(s)
                written += len(block)
        print(f"{about}; {written} samples; designed alerts: {expected or 'none'}", file=sys.stderr)
        print(f"blower-replay simulate: wrote {args.output}", file=sys.stderr)
        return EXIT_OK
    samples = simulate(scenario, plant_map, **plant_args)
    print(f"{about}; {len(samples)} samples; designed alerts: {expected or 'none'}", file=sys.stderr)
    return _publish(args, [samples], total=len(samples), label=scenario.name, rate=args.rate)


def _with_noise_flags(scenario, args):
    from dataclasses import replace

    from .simulate import with_noise

    noise = scenario.noise
    if args.amplitude_noise_pct is not None:
        noise = replace(noise, amplitude_sigma_rel=args.amplitude_noise_pct / 100.0)
    if args.phase_noise_deg is not None:
        noise = replace(noise, phase_sigma_deg=args.phase_noise_deg)
    return with_noise(scenario, noise)


def _plant(args, rotor, grade: float):
    """The plant's rotor (None when the plant is the model) and the truth's description
    (``replay.truth``; None likewise), from ``--true-rotor`` and ``--truth``."""
    from dataclasses import replace

    import model
    from model.rotor import needs_two_plane

    from .truth import describe_truth, parse_truth, true_rotor

    if not args.true_rotor and not args.truth:
        return None, None
    rf = model.load_rotor_file(args.true_rotor or args.rotor)
    base = model.build_rotor(rf, source=args.true_rotor, two_plane=True) if args.true_rotor else rotor
    missing = [s.name for s in rotor.sensors if s.name not in {t.name for t in base.sensors}]
    if missing:
        raise UsageError(f"--true-rotor {args.true_rotor}: has no sensor {missing[0]!r} of {args.rotor}; the plant "
                         f"needs every sensor the monitor's rotor names")
    try:
        spec = parse_truth(args.truth, [p.name for p in base.balancing_planes])
        if spec.factors and needs_two_plane(base):
            # the factor knobs scale the single-plane coefficients (model.parameters), which an
            # anisotropic rotor's two-plane map does not read: they would change nothing, silently
            knob = next(iter(spec.factors))
            raise ValueError(f"--truth {knob}: {args.true_rotor or args.rotor} has anisotropic supports (the two-plane "
                             "model), which the factor knobs do not scale; give the true machine as --true-rotor FILE")
        # the plant is the monitor's asset whatever its own file calls it
        plant = replace(true_rotor(base, spec, grade), name=rotor.name)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    return plant, describe_truth(spec, args.true_rotor)


def _main(argv: list[str]) -> int:
    command = argv[0] if argv[:1] and argv[0] in COMMANDS else None
    if command is None:
        _check_log_arg(argv)
    parser = {"simulate": _simulate_parser, "backtest": _backtest_parser}.get(command, _replay_parser)()
    args = parser.parse_args(argv if command is None else argv[1:])
    setup_logging(args.log_level)
    return {"simulate": simulate_main, "backtest": backtest_main}.get(command, replay_main)(args)


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    return run_cli(f"blower-replay {argv[0]}" if argv[:1] and argv[0] in COMMANDS else "blower-replay", _main, argv)


if __name__ == "__main__":
    sys.exit(main())
