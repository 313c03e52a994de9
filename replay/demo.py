"""``blower-monitor demo``: the whole system on one machine, one command, no router, no configuration.

Processes (each a real child process, Zenoh peers on loopback, multicast scouting off):

- the monitor (``blower-monitor run``) listens on a free port of 127.0.0.1 and takes its map from
- the model process (``blower-model serve`` on the reference rotor ``model/rotors/air_blower.toml``),
  which connects to the monitor, and
- the simulated plant (``blower-replay simulate ... --scenario demo``), which connects to the monitor,
  waits until the monitor publishes the asset's status (it then holds the map) and plays the script.

Peers do not forward for each other (``ecosystem-notes.md``), so every pair that talks is wired
directly: the monitor is the hub, model and plant each have their own link to it. This process
also connects to the monitor to show the alerts as they are published on ``PREFIX/ASSET/alert``.
A fourth child (``blower-model report``) writes the rotor's PNG report meanwhile (the report takes
longer than a short scenario: written in the demo's own loop, it let the monitor raise stale-data
alerts after the plant had finished). When the plant has finished, the demo stops every child with
SIGINT (escalating to SIGTERM and SIGKILL after timeouts), waits for the report, reads the monitor's
MCAP log and prints the alerts raised and cleared with the paths of the MCAP log, the ``.rrd``
recording and the PNG report.

The script (``replay.simulate.demo``): run-up through both critical speeds, steady running, then an
unbalance that grows past the excess-response threshold. So that the alert fits into a short
demo, the monitor's excess-response delay is shortened to 35 % of the duration when that is below
its configured 10 s (``--set rules.excess_response.delay_s``; not at the default 30 s); every other
threshold is the shipped ``monitor.toml``.
"""

from __future__ import annotations

import argparse
import logging
import os
import queue
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

log = logging.getLogger("demo")

REPO_ROOT = Path(__file__).resolve().parents[1]
DEFAULT_DURATION_S = 30.0
DEFAULT_LOG_DIR = Path("demo-output")
#: Bound on each start-up step (a process listening, the map reaching the monitor) [s].
STARTUP_TIMEOUT_S = 60.0
#: Longest scenario the demo runs [s]: it is a demonstration that prints its alerts at the end;
#: a longer run is blower-replay simulate into blower-monitor run.
MAX_DURATION_S = 3600.0
#: How long a child may take to exit after SIGINT, then after SIGTERM [s].
STOP_TIMEOUT_S = 15.0
#: Let the last alerts reach us before the monitor is stopped [s].
GRACE_S = 0.5
#: The report (``blower-model report``) is bounded by its figures; this only catches a hung child [s].
REPORT_TIMEOUT_S = 120.0


def reference_rotor() -> Path:
    import model

    return Path(model.__file__).resolve().parent / "rotors" / "air_blower.toml"


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@dataclass(frozen=True)
class DemoConfig:
    duration_s: float = DEFAULT_DURATION_S
    log_dir: Path = DEFAULT_LOG_DIR
    rotor: Path | None = None          # default: the reference rotor
    prefix: str = "blower"
    seed: int = 0


@dataclass
class DemoResult:
    alerts: list[dict] = field(default_factory=list)      # from the monitor's MCAP log
    mcap_paths: list[Path] = field(default_factory=list)
    rrd_paths: list[Path] = field(default_factory=list)
    report_paths: list[Path] = field(default_factory=list)
    child_logs: dict[str, Path] = field(default_factory=dict)
    exit_codes: dict[str, int | None] = field(default_factory=dict)
    pids: dict[str, int] = field(default_factory=dict)
    missing_alerts: list[tuple] = field(default_factory=list)
    unexpected_alerts: list[tuple] = field(default_factory=list)
    t0_ns: int | None = None
    ok: bool = False


class Child:
    """A child process with its output in a log file, stopped politely then firmly."""

    def __init__(self, name: str, argv: list[str], log_path: Path, env: dict):
        self.name = name
        self.log_path = log_path
        self._log = open(log_path, "w")
        # a session of its own: a terminal's Ctrl-C (SIGINT to the whole foreground group) reaches the
        # demo alone, which then stops its children in order (the monitor finishes its files)
        self.proc = subprocess.Popen(argv, stdout=self._log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                     env=env, cwd=os.getcwd(), start_new_session=True)
        log.info("started %s (pid %d): %s", name, self.proc.pid, " ".join(argv))

    @property
    def pid(self) -> int:
        return self.proc.pid

    def running(self) -> bool:
        return self.proc.poll() is None

    def wait(self, timeout_s: float) -> int | None:
        try:
            return self.proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            return None

    def stop(self) -> int:
        """SIGINT (the programs finish their files), then SIGTERM, then SIGKILL; returns the exit code."""
        for sig in (signal.SIGINT, signal.SIGTERM):
            if not self.running():
                break
            self.proc.send_signal(sig)
            if self.wait(STOP_TIMEOUT_S) is not None:
                break
        if self.running():
            log.warning("%s did not stop; killing it", self.name)
            self.proc.kill()
            self.proc.wait()
        self._log.close()
        return self.proc.returncode

    def tail(self, lines: int = 15) -> str:
        try:
            return "\n".join(self.log_path.read_text(errors="replace").splitlines()[-lines:])
        except OSError:
            return ""


def _child_env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO_ROOT) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env.setdefault("RUST_LOG", "error")
    return env


def _wait_listening(port: int, child: Child, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if not child.running():
            raise RuntimeError(f"{child.name} exited with {child.proc.returncode} before listening: "
                               f"{child.tail(1).strip()} (its log: {child.log_path})")
        with socket.socket() as s:
            s.settimeout(0.2)
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.05)
    raise RuntimeError(f"{child.name} did not listen on 127.0.0.1:{port} within {timeout_s:g} s")


def excess_delay_for(duration_s: float, configured_s: float) -> float:
    """The excess-response delay that lets the demo's alert fire: the script crosses the threshold
    at about 56-57 % of the duration (``replay.simulate.demo``), so 35 % leaves the alert inside the
    script; at the default 30 s the shipped 10 s delay fits unchanged."""
    return min(configured_s, round(0.35 * duration_s, 3))


def run_demo(cfg: DemoConfig, out=sys.stdout) -> DemoResult:
    import model
    from monitor.config import default_config_path, load_config
    from monitor.zenoh_session import SessionSettings, open_session

    from .simulate import build_scenario

    result = DemoResult()
    rotor_path = Path(cfg.rotor or reference_rotor()).resolve()
    log_dir = Path(cfg.log_dir).resolve()
    log_dir.mkdir(parents=True, exist_ok=True)
    monitor_config = load_config(default_config_path())
    delay_s = excess_delay_for(cfg.duration_s, monitor_config.rules.excess_response.delay_s)
    port = free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    env = _child_env()
    py = sys.executable
    started_wall_s = time.time()
    children: dict[str, Child] = {}
    scenario = None
    print(f"demo: {cfg.duration_s:g} s scenario on {rotor_path.name}; monitor on {endpoint} (peer, no scouting); "
          f"files in {log_dir}", file=out, flush=True)
    if delay_s != monitor_config.rules.excess_response.delay_s:
        print(f"demo: shipped monitor.toml, except the excess-response delay: {delay_s:g} s instead of "
              f"{monitor_config.rules.excess_response.delay_s:g} s, so that the alert fits the scenario", file=out,
              flush=True)
    try:
        children["monitor"] = Child("monitor", [
            py, "-m", "monitor.cli", "run", "--listen", endpoint, "--prefix", cfg.prefix, "--log-dir", str(log_dir),
            "--status-period", "0.5", "--set", f"rules.excess_response.delay_s={delay_s}",
        ], log_dir / "monitor.log", env)
        _wait_listening(port, children["monitor"], STARTUP_TIMEOUT_S)
        children["model"] = Child("model", [
            py, "-m", "model.cli", "serve", str(rotor_path), "--connect", endpoint, "--prefix", cfg.prefix,
        ], log_dir / "model.log", env)
        children["plant"] = Child("plant", [
            py, "-m", "replay.cli", "simulate", str(rotor_path), "--scenario", "demo",
            "--set", f"duration_s={cfg.duration_s}", "--seed", str(cfg.seed), "--connect", endpoint,
            "--prefix", cfg.prefix, "--wait-for-monitor", "--wait", str(STARTUP_TIMEOUT_S), "--no-progress",
        ], log_dir / "plant.log", env)
        # the report is a child too: written in this process it held up the loop below, and on a loaded
        # machine the monitor saw the plant stop more than the stale-data delay before it was stopped
        children["report"] = Child("report", [py, "-m", "model.cli", "report", str(rotor_path), "-o",
                                              str(log_dir / "report")], log_dir / "report.log", env)
        result.pids = {name: c.pid for name, c in children.items()}
        result.child_logs = {name: c.log_path for name, c in children.items()}

        alerts_seen: queue.SimpleQueue = queue.SimpleQueue()
        settings = SessionSettings(connect=(endpoint,), role="connect")
        with open_session(settings) as session:
            sub = session.declare_subscriber(f"{cfg.prefix}/*/alert",
                                             lambda sample: alerts_seen.put(sample.payload.to_bytes()))
            try:
                rotor = model.load_rotor(rotor_path)
                rmap = model.compute_response_map(rotor)
                scenario = build_scenario("demo", rmap, duration_s=cfg.duration_s,
                                          excess_ratio=monitor_config.rules.excess_response.threshold_ratio)
                deadline = time.monotonic() + STARTUP_TIMEOUT_S + cfg.duration_s + 30.0
                plant = children["plant"]
                while plant.running() and time.monotonic() < deadline:
                    _print_live_alerts(alerts_seen, out)
                    for name in ("monitor", "model"):
                        if not children[name].running():
                            raise RuntimeError(f"{name} exited early (exit code {children[name].proc.returncode}); "
                                               f"its log: {children[name].log_path}")
                    plant.wait(0.2)
                if plant.running():
                    raise RuntimeError(f"the plant did not finish within its time bound; its log: {plant.log_path}")
                time.sleep(GRACE_S)
                _print_live_alerts(alerts_seen, out)
            finally:
                sub.undeclare()
    finally:
        # the monitor first: it finishes its MCAP and .rrd files on SIGINT
        for name in ("plant", "monitor", "model"):
            if name in children:
                result.exit_codes[name] = children[name].stop()
        if "report" in children:
            # an interrupted demo (Ctrl-C, SIGTERM, a child that died) does not wait for its report
            interrupted = sys.exc_info()[0] is not None
            code = _finish_report(children["report"], result, 0.0 if interrupted else REPORT_TIMEOUT_S)
            result.exit_codes["report"] = code
            if code != 0 and not interrupted:
                log.warning("the report exited with %s; its log: %s", code, children["report"].log_path)
    _collect(result, log_dir, started_wall_s, scenario)
    plant_code = result.exit_codes.get("plant")
    result.ok = (plant_code == 0 and result.exit_codes.get("monitor") == 0 and bool(result.mcap_paths)
                 and result.exit_codes.get("report") == 0
                 and not result.missing_alerts and not result.unexpected_alerts)
    return result


def _finish_report(child: Child, result: DemoResult, wait_s: float) -> int:
    """Wait up to ``wait_s`` for the report child, stop it, then take the paths it printed, one per line."""
    child.wait(wait_s)
    code = child.stop()
    lines = child.log_path.read_text(errors="replace").splitlines() if child.log_path.exists() else []
    result.report_paths = [Path(line) for line in lines if line.endswith((".png", ".md")) and Path(line).is_file()]
    return code


def _print_live_alerts(alerts_seen: queue.SimpleQueue, out) -> None:
    import json

    while True:
        try:
            payload = alerts_seen.get_nowait()
        except queue.Empty:
            return
        try:
            a = json.loads(payload)
            print(f"  alert {a['state']:<7} {a['rule']:<24} {a.get('sensor') or '-':<9} {a['message']}",
                  file=out, flush=True)
        except (ValueError, KeyError, TypeError):
            print(f"  alert (unreadable payload {payload[:80]!r})", file=out, flush=True)


def _collect(result: DemoResult, log_dir: Path, since_wall_s: float, scenario) -> None:
    from collections import Counter

    from monitor.mcap_log import TOPIC_ACCEL, TOPIC_ALERT, TOPIC_SPEED

    from monitor.mcap_read import recover_log

    def fresh(pattern):
        return sorted(p for p in log_dir.glob(pattern) if p.stat().st_mtime >= since_wall_s - 1.0)

    result.mcap_paths = fresh("monitor-*.mcap")
    result.rrd_paths = fresh("monitor-*.rrd")
    first_ts = None
    for path in result.mcap_paths:
        rec = recover_log(path)
        for m in rec.messages:
            if m.topic == TOPIC_ALERT:
                result.alerts.append(m.data)
            elif first_ts is None and m.topic in (TOPIC_SPEED, TOPIC_ACCEL):
                first_ts = m.data["timestamp_ns"]
    result.t0_ns = first_ts
    if scenario is not None:
        got = Counter((a["rule"], a["state"], a["sensor"]) for a in result.alerts)
        want = Counter(a.key() for a in scenario.expected_alerts)
        result.missing_alerts = sorted((want - got).elements(), key=str)
        result.unexpected_alerts = sorted((got - want).elements(), key=str)


def format_result(result: DemoResult) -> str:
    from .table import alert_table

    lines = ["", "alerts raised and cleared (from the monitor's MCAP log; time after the first sample):",
             alert_table(result.alerts, t0_ns=result.t0_ns), ""]
    if result.missing_alerts or result.unexpected_alerts:
        lines.append(f"designed alerts missing: {result.missing_alerts or 'none'}; "
                     f"not designed: {result.unexpected_alerts or 'none'}")
    else:
        lines.append("every alert the scenario was designed to raise was raised, and no other")
    lines += [f"MCAP log:   {', '.join(map(str, result.mcap_paths)) or '(none)'}",
              f"Rerun:      {', '.join(map(str, result.rrd_paths)) or '(none)'}",
              f"PNG report: {', '.join(str(p) for p in result.report_paths if p.suffix == '.png') or '(none)'}",
              f"process logs: {', '.join(f'{k} {v}' for k, v in result.child_logs.items())}",
              "processes: " + ", ".join(f"{k} pid {result.pids.get(k)} exit {v}" for k, v in result.exit_codes.items())]
    return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
    from model.clikit import Parser, add_logging_args

    p = Parser(prog="blower-monitor demo",
               description="Run the model process, a simulated plant and the monitor on loopback "
                           "for a scripted scenario, then print the alerts and the files written.")
    p.add_argument("--duration", type=float, default=DEFAULT_DURATION_S, metavar="S",
                   help=f"scenario length in seconds (default {DEFAULT_DURATION_S:g})")
    p.add_argument("--log-dir", type=Path, default=DEFAULT_LOG_DIR, metavar="DIR",
                   help=f"where the .mcap, .rrd, report and process logs go (default ./{DEFAULT_LOG_DIR})")
    p.add_argument("--rotor", type=Path, default=None, metavar="ROTOR",
                   help="rotor file (TOML; default: the reference air blower)")
    p.add_argument("--seed", type=int, default=0, help="noise seed of the simulated plant (default 0)")
    add_logging_args(p)
    return p


def run(argv: Sequence[str]) -> int:
    """``blower-monitor demo`` without the error handling (``model.clikit.run_cli`` turns what it raises
    into one line): a bad flag raises UsageError (exit 2), a failed step RuntimeError (exit 1)."""
    from model.clikit import UsageError, check_output_dir, setup_logging
    from model.clikit.errors import EXIT_INTERRUPTED

    args = build_parser().parse_args(list(argv))
    setup_logging(args.log_level)
    if not 0 < args.duration <= MAX_DURATION_S:
        raise UsageError(f"--duration must be > 0 and at most {MAX_DURATION_S:g} s, got {args.duration:g}; "
                         f"for longer runs use blower-replay simulate and blower-monitor run")
    if args.rotor is not None and not args.rotor.is_file():
        raise UsageError(f"--rotor {args.rotor}: no such file; give a rotor file (TOML)")
    cfg = DemoConfig(duration_s=args.duration, log_dir=check_output_dir(args.log_dir, "the demo's files"),
                     rotor=args.rotor, seed=args.seed)

    def on_sigterm(signum, _frame):
        raise KeyboardInterrupt   # unwinds through run_demo's finally: every child is stopped

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, on_sigterm)
    try:
        result = run_demo(cfg)
    except KeyboardInterrupt:
        print(f"blower-monitor demo: interrupted; every child process was stopped, their files are in "
              f"{cfg.log_dir}", file=sys.stderr)
        return EXIT_INTERRUPTED
    print(format_result(result), flush=True)
    return 0 if result.ok else 1


def main(argv: Sequence[str] | None = None) -> int:
    from model.clikit import run_cli

    return run_cli("blower-monitor demo", run, argv)


if __name__ == "__main__":
    sys.exit(main())
