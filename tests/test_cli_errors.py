"""Issue 8 sections 2 and 6: every command-line error is one stderr line (named thing, what to do, exit 2
for usage or a bad input file, 1 for a runtime failure, never a traceback); progress only on a
terminal; ISO 8601 log times; final statistics readable or JSON.

The console scripts run as subprocesses, all error cases at once in a thread pool (each is a fresh
interpreter; together ~10 s on two cores). Zenoh sessions and MCAP files are real.
"""

from __future__ import annotations

import json
import os
import pty
import re
import select
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from conftest import free_port

REPO = Path(__file__).resolve().parents[1]
ROTOR = str(REPO / "model" / "rotors" / "air_blower.toml")
README = str(REPO / "README.md")
TOOLS = {"blower-model": "model.cli", "blower-monitor": "monitor.cli", "blower-replay": "replay.cli"}
TIMEOUT_S = 120


def _argv(tool: str) -> list[str]:
    """The installed console script next to this interpreter, else the module it runs."""
    script = Path(sys.executable).with_name(tool)
    return [str(script)] if script.exists() else [sys.executable, "-m", TOOLS[tool]]


def _env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    env["RERUN_ANALYTICS"] = "0"
    env.setdefault("RUST_LOG", "error")
    return env


def _run(tool: str, args, cwd, **kw) -> subprocess.CompletedProcess:
    return subprocess.run(_argv(tool) + [str(a) for a in args], cwd=cwd, env=_env(), capture_output=True,
                          text=True, timeout=TIMEOUT_S, stdin=subprocess.DEVNULL, **kw)


# id: (tool, args, exit code, what the one line must name). {tmp}, {log} and {port} are filled in.
CASES = {
    "model-count-zero": ("blower-model", ["critical-speeds", ROTOR, "-n", "0"], 2, ["-n/--count", "0", "1 or more"]),
    "model-count-negative": ("blower-model", ["critical-speeds", ROTOR, "-n", "-1"], 2, ["-n/--count", "-1"]),
    "model-log-level-typo": ("blower-model", ["map", ROTOR, "--log-level", "debugg"], 2,
                             ["--log-level", "'debugg'", "'warning'"]),
    "model-map-missing-folder": ("blower-model", ["map", ROTOR, "-o", "/nonexistent/dir/x.npz"], 2,
                                 ["/nonexistent/dir", "does not exist"]),
    "model-map-not-npz": ("blower-model", ["map", ROTOR, "-o", "{tmp}/out.csv"], 2, ["out.csv", ".npz"]),
    "model-map-no-output": ("blower-model", ["map", ROTOR], 2, ["-o MAP.npz", "--json"]),
    "model-missing-rotor": ("blower-model", ["critical-speeds", "{tmp}/nothere.toml"], 2, ["nothere.toml"]),
    "model-rotor-not-toml": ("blower-model", ["bearings", README], 2, ["README.md", "TOML"]),
    "replay-simulate-output-is-dir": ("blower-replay", ["simulate", ROTOR, "-o", "{tmp}/outdir"], 2,
                                      ["outdir", "is a directory"]),
    "replay-unknown-knob": ("blower-replay", ["simulate", ROTOR, "--set", "dwel_s=3", "-o", "{tmp}/k.mcap"], 2,
                            ["dwel_s", "run-up", "run_up_s=30", "steady_s=30", "idle_rpm=300"]),
    "replay-knob-suggestion": ("blower-replay", ["simulate", ROTOR, "--scenario", "dwell", "--set", "dwel_s=3"], 2,
                               ["did you mean dwell_s?"]),
    "replay-knob-not-a-number": ("blower-replay", ["simulate", ROTOR, "--set", "run_up_s=fast"], 2,
                                 ["run_up_s=fast", "not a number"]),
    "replay-command-typo": ("blower-replay", ["simulat", "R"], 2, ["unknown command 'simulat'", "did you mean simulate?"]),
    "replay-missing-log": ("blower-replay", ["{tmp}/nothere.mcap"], 2, ["nothere.mcap", "no such file"]),
    "replay-not-mcap": ("blower-replay", [ROTOR], 2, ["air_blower.toml", "not an MCAP file", "MCAP magic"]),
    "replay-log-level-typo": ("blower-replay", ["simulate", ROTOR, "--log-level", "debugg"], 2, ["--log-level", "debugg"]),
    "replay-offline-not-mcap-output": ("blower-replay", ["{log}", "--offline", "--rotor", ROTOR, "-o", "{tmp}/o.txt"], 2,
                                       ["o.txt", ".mcap"]),
    "replay-offline-map-is-rotor": ("blower-replay", ["{log}", "--offline", "--map", ROTOR, "-o", "{tmp}/o.mcap"], 2,
                                    ["air_blower.toml is not a response map", "blower-model map"]),
    "replay-nothing-answers": ("blower-replay", ["{log}", "--max", "--wait", "0.3", "--connect", "tcp/127.0.0.1:{port}"],
                             1, ["nothing answered at tcp/127.0.0.1:", "start the router (or the listening monitor)"]),
    "monitor-map-is-rotor": ("blower-monitor", ["run", "--map", ROTOR, "--no-mcap", "--no-rerun"], 2,
                             ["air_blower.toml is not a response map (.npz written by blower-model map)"]),
    "monitor-log-level-typo": ("blower-monitor", ["run", "--log-level", "debugg"], 2, ["--log-level", "debugg"]),
    "monitor-bad-set": ("blower-monitor", ["run", "--set", "delay_s", "--no-mcap", "--no-rerun"], 2,
                        ["--set", "delay_s", "KEY=VALUE"]),
    "monitor-missing-config": ("blower-monitor", ["run", "--config", "{tmp}/nothere.toml"], 2, ["nothere.toml"]),
    "monitor-log-dir-is-file": ("blower-monitor", ["run", "--log-dir", ROTOR, "--rotor", ROTOR], 2,
                                ["air_blower.toml is a file, not a directory"]),
    "demo-log-level-typo": ("blower-monitor", ["demo", "--log-level", "debugg"], 2, ["--log-level", "debugg"]),
    # found by the review of issue 8 (notes: h8-review.md)
    "demo-duration-inf": ("blower-monitor", ["demo", "--duration", "inf"], 2, ["--duration", "at most 3600 s"]),
    "replay-wait-nan": ("blower-replay", ["simulate", ROTOR, "--wait", "nan", "-o", "{tmp}/w.mcap"], 2,
                        ["--wait", "not a finite number"]),
    "replay-wait-huge": ("blower-replay", ["{log}", "--wait", "1e308"], 2, ["--wait", "from 0 to 86400 s"]),
    "serve-info-period-zero": ("blower-model", ["serve", ROTOR, "--info-period", "0"], 2, ["--info-period", "above 0"]),
    "replay-output-is-input": ("blower-replay", ["{log}", "--offline", "--rotor", ROTOR, "-o", "{log}"], 2,
                               ["is the input log"]),
    "replay-live-with-rotor": ("blower-replay", ["{log}", "--rotor", ROTOR], 2, ["--rotor", "only with --offline"]),
    "map-speeds-named-as-speeds": ("blower-model", ["map", ROTOR, "--json", "--speeds", "0:1e6:100"], 2,
                                   ["speeds 0 to 1e+06 rpm", "narrow the range"]),
    "monitor-prefix-wildcard": ("blower-monitor", ["run", "--prefix", "a/*/b"], 2, ["--prefix", "'a/*/b'", "wildcards"]),
    "serve-prefix-empty-chunk": ("blower-model", ["serve", ROTOR, "--prefix", "site//b"], 2, ["--prefix", "empty chunk"]),
    "simulate-rate-negative": ("blower-replay", ["simulate", ROTOR, "--rate", "-1"], 2, ["--rate", "above 0"]),
    "monitor-config-is-a-rotor-file": ("blower-monitor", ["run", "--config", ROTOR], 2, ["unknown key 'rotor'"]),
    "monitor-assets-slash": ("blower-monitor", ["run", "--assets", "site/fan-*"], 2,
                             ["--assets", "'site/fan-*'", "no '/'"]),
    "monitor-assets-match-no-map": ("blower-monitor", ["run", "--rotor", ROTOR, "--assets", "pump-*", "--no-mcap",
                                                       "--no-rerun"], 2, ["--assets pump-*", "air-blower"]),
    "monitor-id-slash": ("blower-monitor", ["run", "--monitor-id", "hall/1"], 2, ["--monitor-id", "'hall/1'", "key chunk"]),
    "monitor-id-at": ("blower-monitor", ["run", "--monitor-id", "@hall"], 2, ["--monitor-id", "'@hall'", "'@'"]),
    "monitor-rerun-url": ("blower-monitor", ["run", "--rerun-connect", "notaurl", "--log-dir", "{tmp}/rr"], 2,
                          ["notaurl", "rerun+http://127.0.0.1:9876/proxy"]),
    # issue 12: backtests on a Dask cluster (the others: tests/test_backtest_cluster.py)
    "backtest-scheduler-no-port": ("blower-replay", ["backtest", "{log}", "--scheduler", "scheduler-host"], 2,
                                   ["--scheduler scheduler-host", "missing port number", "tcp://HOST:8786"]),
    "backtest-scheduler-and-workers": ("blower-replay", ["backtest", "{log}", "--scheduler", "tcp://127.0.0.1:{port}",
                                                         "--workers", "2"], 2, ["--workers", "--scheduler"]),
}


@pytest.fixture(scope="module")
def sim_log(tmp_path_factory) -> Path:
    """A small simulated MCAP log (333 samples) written by the console script."""
    folder = tmp_path_factory.mktemp("sim")
    log = folder / "sim.mcap"
    r = _run("blower-replay", ["simulate", ROTOR, "--scenario", "coast-down", "--set", "steady_s=1",
                               "--set", "coast_s=10", "-o", log], folder)
    assert r.returncode == 0, r.stderr
    return log


@pytest.fixture(scope="module")
def results(tmp_path_factory, sim_log) -> dict:
    tmp = tmp_path_factory.mktemp("cli")
    (tmp / "outdir").mkdir()
    fill = {"tmp": str(tmp), "log": str(sim_log), "port": str(free_port())}

    def one(case):
        tool, args, _code, _names = CASES[case]
        return _run(tool, [a.format(**fill) for a in args], tmp)

    with ThreadPoolExecutor(max_workers=4) as pool:
        out = dict(zip(CASES, pool.map(one, CASES)))
    out["_tmp"] = tmp
    return out


@pytest.mark.parametrize("case", list(CASES))
def test_error_is_one_named_line_with_its_exit_code(results, case):
    _tool, _args, code, names = CASES[case]
    r = results[case]
    lines = r.stderr.splitlines()
    assert r.returncode == code, r.stderr
    assert len(lines) == 1, r.stderr
    assert "Traceback" not in r.stderr and "error:" in lines[0]
    assert len(lines[0]) < 1000, lines[0]     # a line people read: no dict dumps of a whole file
    for name in names:
        assert name in lines[0], lines[0]


def test_bad_outputs_leave_nothing_behind(results):
    tmp = results["_tmp"]
    assert not (tmp / "out.csv").exists() and not (tmp / "o.txt").exists()
    assert not (tmp / "rr").exists()     # a bad --rerun-connect fails before any log file is opened
    assert list((tmp / "outdir").iterdir()) == []          # no .partial file in the directory given as -o
    assert not list(tmp.glob(".*partial*")) and not (tmp / "k.mcap").exists()


def test_leaked_internals_are_gone(results):
    assert "unexpected keyword argument" not in results["replay-unknown-knob"].stderr
    assert "unrecognized arguments" not in results["replay-command-typo"].stderr
    assert "no footer" not in results["replay-not-mcap"].stderr
    assert "allow_pickle" not in results["monitor-map-is-rotor"].stderr + results["replay-offline-map-is-rotor"].stderr


def test_unexpected_exception_is_one_line_and_the_traceback_only_with_debug(capsys):
    import logging

    from model.clikit import run_cli, setup_logging

    def body(argv):
        setup_logging(argv[0])
        return {}["no such key"]      # a defect, not an input error

    assert run_cli("blower-x", body, ["warning"]) == 1
    err = capsys.readouterr().err.splitlines()
    assert err == ["blower-x: error: unexpected KeyError: 'no such key'; run with --log-level debug for the traceback"]
    try:
        assert run_cli("blower-x", body, ["debug"]) == 1
        err = capsys.readouterr().err
        assert "Traceback" in err and err.splitlines()[-1].startswith("blower-x: error: unexpected KeyError")
    finally:
        setup_logging("warning")
        logging.getLogger().handlers.clear()


def test_a_closed_stdout_pipe_ends_quietly(tmp_path):
    """``blower-model map --json | head -c 400``: no BrokenPipeError, exit 141 (SIGPIPE's) or 0."""
    proc = subprocess.Popen(_argv("blower-model") + ["map", ROTOR, "--json", "--speeds", "0:8000:1"], cwd=tmp_path,
                            env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    head = proc.stdout.read(400)
    proc.stdout.close()                                     # what head does after 400 bytes
    _out, err = proc.communicate(timeout=TIMEOUT_S)
    assert head.startswith(b'{"asset":"air-blower"')
    assert proc.returncode in (0, 141) and err == b"", err.decode()


def _leaf_parsers():
    from model.cli import build_parser as model_parser
    from monitor.cli import build_parser as monitor_parser
    from replay.cli import _replay_parser, _simulate_parser
    from replay.demo import build_parser as demo_parser

    def subparsers(p):
        for action in p._actions:
            if action.__class__.__name__ == "_SubParsersAction":
                yield from action.choices.items()

    out = {f"blower-model {n}": sp for n, sp in subparsers(model_parser()) if n != "serve"}
    out["blower-monitor run"] = dict(subparsers(monitor_parser()))["run"]
    out.update({"blower-monitor demo": demo_parser(), "blower-replay": _replay_parser(),
                "blower-replay simulate": _simulate_parser()})
    return out


def test_the_argument_layer_of_the_console_scripts_loads_no_numerics():
    """``--help`` and a refused flag cost the interpreter's start-up only (about 0.1 s of CPU instead of
    0.9 s): building the parsers of blower-model, blower-monitor run and blower-replay (live, offline,
    backtest) imports none of the numerics or the heavy I/O libraries; each command imports its own.
    (``blower-replay simulate``'s parser lists the scenarios' knobs, so it loads the simulator.)"""
    heavy = ("numpy", "scipy", "pydantic", "matplotlib", "rerun", "mcap", "dask", "rich")
    code = ("import sys; import model.cli, monitor.cli, replay.cli; model.cli.build_parser(); monitor.cli.build_parser(); "
            "replay.cli._replay_parser(); replay.cli._backtest_parser(); "
            f"print(sorted(set({heavy!r}) & set(sys.modules)))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, env=_env(),
                         timeout=TIMEOUT_S)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]", out.stdout


def test_every_option_and_positional_has_help_and_one_log_flag_style():
    import argparse

    parsers = _leaf_parsers()
    assert len(parsers) == 13  # blower-model: critical-speeds, map, modes, campbell, stability, bearings, report, balance, calibrate
    for name, p in parsers.items():
        for action in p._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            assert action.help and action.help is not argparse.SUPPRESS, f"{name}: {action.option_strings or action.dest}"
        flags = {o: a for a in p._actions for o in a.option_strings}
        assert flags["--log-level"].choices == ("debug", "info", "warning", "error"), name
        assert flags["-v"] is flags["--verbose"] and flags["-v"].const == "debug", name
        assert p.parse_args(_minimal_args(name) + ["--log-level", "INFO"]).log_level == "info"


def _minimal_args(name: str) -> list[str]:
    return {"blower-replay": ["x.mcap"], "blower-model report": [ROTOR, "-o", "r"], "blower-model balance": [ROTOR, "x.mcap"],
            "blower-model calibrate": [ROTOR, "x.mcap", "-o", "c.toml"]}.get(
        name, [ROTOR] if name.startswith(("blower-model", "blower-replay simulate")) else [])


def test_simulate_help_lists_the_knobs_of_every_scenario(tmp_path):
    from replay.simulate import SCENARIOS, scenario_knobs

    r = _run("blower-replay", ["simulate", "--help"], tmp_path)
    assert r.returncode == 0
    text = " ".join(r.stdout.split())
    for name in SCENARIOS:
        knobs = scenario_knobs(name)
        assert knobs, name
        for knob in knobs:
            assert f"{knob}=" in text, (name, knob)
    assert "dwell: dwell_s=40, offset_pct=-3, ramp_s=10, idle_rpm=300" in text


def test_progress_is_not_drawn_into_a_pipe(sim_log, tmp_path, zenoh_session_factory):
    """Live replay to a subscriber with stderr a pipe: no carriage-return frames (the former bar drew
    them into any stderr), just the summary line."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    session = zenoh_session_factory(listen=[endpoint])
    sub = session.declare_subscriber("blower/**", lambda _sample: None)
    try:
        r = _run("blower-replay", [sim_log, "--max", "--connect", endpoint, "--wait", "20"], tmp_path)
    finally:
        sub.undeclare()
    assert r.returncode == 0, r.stderr
    assert "\r" not in r.stderr and "\x1b[" not in r.stderr
    assert r.stderr.splitlines() == ["blower-replay: published 333 samples in " + r.stderr.split(" in ")[1].strip()]


def test_offline_replay_shows_progress_on_a_terminal(sim_log, tmp_path):
    """The same offline replay with stderr a terminal (a pty) draws rich's bar, to 100 %."""
    master, slave = pty.openpty()
    proc = subprocess.Popen(_argv("blower-replay") + [str(sim_log), "--offline", "--rotor", ROTOR, "-o",
                                                      str(tmp_path / "o.mcap")],
                            cwd=tmp_path, env=dict(_env(), TERM="xterm", COLUMNS="120"), stdout=subprocess.PIPE,
                            stderr=slave, stdin=subprocess.DEVNULL)
    os.close(slave)
    chunks = []
    deadline = time.monotonic() + TIMEOUT_S
    while time.monotonic() < deadline:
        ready, _, _ = select.select([master], [], [], 0.2)
        if ready:
            try:
                data = os.read(master, 65536)
            except OSError:          # EIO: the child closed the terminal
                break
            if not data:
                break
            chunks.append(data)
        elif proc.poll() is not None:
            break
    os.close(master)
    proc.communicate(timeout=TIMEOUT_S)
    shown = b"".join(chunks).decode(errors="replace")
    assert proc.returncode == 0, shown
    # the bar counts the log's messages: 333 samples and the record of the map they were simulated with
    assert "offline sim.mcap" in shown and "100%" in shown and "334/334" in shown


def test_log_lines_carry_an_iso_timestamp_with_time_zone_and_the_summary_is_json(sim_log, tmp_path):
    r = _run("blower-replay", [sim_log, "--offline", "--rotor", ROTOR, "-o", tmp_path / "o.mcap", "--json",
                               "--log-level", "info"], tmp_path)
    assert r.returncode == 0, r.stderr
    log_lines = r.stderr.splitlines()
    assert log_lines
    iso = re.compile(r"^\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\.\d{3}[+-]\d\d:\d\d (DEBUG|INFO|WARNING|ERROR) \S+: ")
    for line in log_lines:
        assert iso.match(line), line
    summary = json.loads(r.stdout)           # stdout is exactly one JSON object
    assert summary["samples"] == 333 and summary["rejected"] == 0 and summary["output"].endswith("o.mcap")
    assert all(a["rule"] == "critical-speed-passage" for a in summary["alerts"])


def test_monitor_final_statistics_are_a_sentence_not_a_dict():
    from collections import Counter

    from monitor.cli import stats_sentence
    from monitor.service import MonitorStats

    stats = MonitorStats(received=12, accepted=9, rejected=Counter({"unknown-asset": 2, "non-finite": 1}),
                         alerts=1, predictions=6, mcap_paths=["logs/monitor-1.mcap"], rrd_path="logs/monitor-1.rrd")
    line = stats_sentence(stats)
    assert "{" not in line and "Counter" not in line
    assert line.startswith("received 12, accepted 9, rejected 3 (unknown-asset 2, non-finite 1)")
    assert line.endswith("files: logs/monitor-1.mcap, logs/monitor-1.rrd")


def test_a_log_without_magic_says_so_before_its_footer(sim_log, tmp_path):
    from monitor.mcap_read import recover_log

    data = sim_log.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[3:-40])          # magic and footer gone, the chunks intact
    summary = recover_log(cut).summary()
    assert "messages recovered" in summary
    assert summary.index("no MCAP magic") < summary.index("no footer")
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"[rotor]\nname = 'x'\n")
    assert recover_log(junk).summary() == f"{junk}: not an MCAP file (no MCAP magic at the start)"


def test_response_map_load_says_what_the_file_is_not(tmp_path):
    import zipfile

    from model.errors import ResponseMapError
    from model.response_map import ResponseMap

    with pytest.raises(ResponseMapError, match=r"air_blower.toml is not a response map \(.npz written by blower-model"):
        ResponseMap.load(ROTOR)
    other = tmp_path / "other.npz"
    with zipfile.ZipFile(other, "w") as z:
        z.writestr("x.npy", b"")
    with pytest.raises(ResponseMapError, match="other.npz is not a response map .* lacks the map's arrays"):
        ResponseMap.load(other)


def test_hot_records_from_orjson_are_valid_for_their_schemas(tmp_path):
    import jsonschema
    import numpy as np

    from monitor.events import AccelSample, Prediction, SpeedSample
    from monitor.mcap_log import SCHEMAS, McapLog
    from monitor.mcap_read import recover_log

    t0 = 1_765_000_000_000_000_000
    with McapLog(tmp_path) as log:
        log.write_speed(SpeedSample("air-blower", t0, np.float64(5999.5), t0 + 1), "blower/air-blower/speed")
        log.write_accel(AccelSample("air-blower", "DE-accel", t0, 1e-5, "1x-peak", t0 + 2, np.float64(-12.5)))
        log.write_accel(AccelSample("air-blower", "NDE-accel", t0, np.float32(0.25), "overall-rms", t0 + 3, None))
        log.write_prediction(Prediction("air-blower", "DE-accel", t0, 6000.0, float("nan"), 0.5, float("nan"), "h"),
                             t0 + 4)
    got = recover_log(log.path)
    assert got.complete and len(got.messages) == 4 and got.undecodable_messages == 0
    for m in got.messages:
        jsonschema.validate(m.data, SCHEMAS[m.topic])
    speed, accel, rms, pred = (m.data for m in got.messages)
    assert speed["speed_rpm"] == 5999.5 and accel["amplitude_m_s2"] == 1e-5 and accel["phase_deg"] == -12.5
    assert rms["amplitude_m_s2"] == 0.25 and pred["predicted_amplitude_m_s2"] is None and pred["ratio"] is None


def _started(proc: subprocess.Popen, marker: str, timeout_s: float) -> str:
    """stderr read until ``marker`` appears (bounded); what was read."""
    seen, deadline = "", time.monotonic() + timeout_s
    while marker not in seen and time.monotonic() < deadline and proc.poll() is None:
        ready, _, _ = select.select([proc.stderr], [], [], 0.2)
        if ready:
            seen += os.read(proc.stderr.fileno(), 4096).decode(errors="replace")
    return seen


@pytest.mark.parametrize("tool,args", [
    ("blower-monitor", ["run", "--no-mcap", "--no-rerun", "--log-level", "info"]),
    ("blower-model", ["serve", ROTOR]),
], ids=["monitor-run", "model-serve"])
def test_ctrl_c_while_waiting_for_the_router_is_a_clean_stop(tmp_path, tool, args):
    """Processes of a plant start in any order; stopping one that still waits for its router is the
    user's stop (exit 0), not a runtime failure."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"    # nothing listens there
    proc = subprocess.Popen(_argv(tool) + args + ["--connect", endpoint], cwd=tmp_path, env=_env(),
                            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        seen = _started(proc, "zenoh client session", 30.0)
        assert "zenoh client session" in seen, seen
        time.sleep(0.5)
        proc.send_signal(2)
        _out, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 0, seen + err.decode()
    assert "error:" not in err.decode() and "Traceback" not in err.decode()


def test_ctrl_c_of_the_demo_in_a_terminal_stops_it_with_its_files(tmp_path):
    """A terminal's Ctrl-C is SIGINT to the whole foreground process group: the demo's children
    run in sessions of their own, so the demo alone gets it and stops them in order."""
    proc = subprocess.Popen(_argv("blower-monitor") + ["demo", "--duration", "20", "--log-dir", str(tmp_path / "d")],
                            cwd=tmp_path, env=_env(), stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not list((tmp_path / "d").glob("monitor-*.mcap")):
            time.sleep(0.2)
        time.sleep(2.0)
        os.killpg(proc.pid, 2)
        _out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, 9)
    lines = err.decode().splitlines()
    assert proc.returncode == 130, err.decode()
    assert len(lines) == 1 and "interrupted" in lines[0] and str(tmp_path / "d") in lines[0], lines
    from monitor.mcap_read import recover_log
    (mcap,) = list((tmp_path / "d").glob("monitor-*.mcap"))
    assert recover_log(mcap).complete       # the monitor finished its file
