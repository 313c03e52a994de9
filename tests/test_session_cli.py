"""The Zenoh flags of every console script (issue 8, section 2): a bad locator or ``--zenoh-config``
is one named line and exit 2, before any work; nothing answering within ``--wait`` is exit 1.
Before: a Rust Json5Err or a ValueError traceback, a locator without port accepted silently.
The commands run concurrently (bounded) to keep the suite short."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from conftest import REPO, free_port

ROTOR = str(REPO / "model" / "rotors" / "air_blower.toml")
BIN = Path(sys.executable).parent


def _subprocess_cases(tmp_path):
    """One per command, each through its console script: (argv, exit code, what the error line names)."""
    missing = str(tmp_path / "nothere.json5")
    return [
        (["blower-monitor", "run", "--connect", "127.0.0.1:7447"], 2,
         ["--connect", "'127.0.0.1:7447'", "no protocol", "e.g. --connect tcp/127.0.0.1:7447"]),
        (["blower-replay", "simulate", ROTOR, "--connect", "tcp/127.0.0.1"], 2, ["--connect", "'tcp/127.0.0.1'",
                                                                                "no port"]),
        (["blower-replay", str(tmp_path / "log.mcap"), "--listen", "tcp/127.0.0.1:99999"], 2,
         ["--listen", "'tcp/127.0.0.1:99999'", "not 0..65535"]),
        (["blower-model", "serve", ROTOR, "--zenoh-config", missing], 2, ["--zenoh-config", missing, "no such file"]),
    ]


def _in_process_cases(tmp_path):
    """The other classes, through the same ``main`` functions in this process (no start-up cost)."""
    from model.cli import main as model_main
    from monitor.cli import main as monitor_main
    from replay.cli import main as replay_main

    bad = tmp_path / "bad.json5"
    bad.write_text("{ mode: 'peer', connect: [")
    toml = tmp_path / "monitor.toml"
    toml.write_text('[zenoh]\nconnect = ["127.0.0.1:7447"]\n')
    return [
        (monitor_main, ["run", "--zenoh-config", str(tmp_path / "nothere.json5")], 2, ["--zenoh-config", "no such file"]),
        (monitor_main, ["run", "--config", str(toml)], 2, ["connect", "'127.0.0.1:7447'", "no protocol"]),
        (replay_main, ["simulate", ROTOR, "--zenoh-config", str(bad)], 2, ["--zenoh-config", str(bad), "not a valid"]),
        (model_main, ["serve", ROTOR, "--connect", "udpp/127.0.0.1:7447"], 2, ["--connect", "unknown protocol 'udpp'"]),
        # a well-formed endpoint where nothing listens: a replay gives up after --wait, exit 1
        (replay_main, ["simulate", ROTOR, "--set", "run_up_s=1", "--set", "steady_s=1", "--connect",
                       f"tcp/127.0.0.1:{free_port()}", "--wait", "1", "--no-progress"], 1, ["nothing answered at"]),
    ]


def _error_lines(stderr: str) -> list[str]:
    # argparse puts a usage block (its first line "usage:", continuation lines indented) before the error
    return [line for line in stderr.splitlines()
            if line.strip() and not line.startswith(("usage:", " ", "blower-replay simulate: scenario"))
            and " INFO " not in line and " WARNING " not in line]


def _problem(argv, code, names, returncode, err) -> str | None:
    lines = _error_lines(err)
    if returncode != code or "Traceback" in err or len(lines) != 1 or not all(n in lines[0] for n in names):
        return f"{' '.join(map(str, argv))}: exit {returncode} (want {code}), stderr:\n{err[-1500:]}"
    return None


def test_bad_zenoh_flags_of_each_console_script_are_one_named_line_exit_2(tmp_path):
    cases = _subprocess_cases(tmp_path)
    procs = [subprocess.Popen([str(BIN / argv[0]), *argv[1:]], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True, cwd=REPO) for argv, _, _ in cases]
    failures = []
    for (argv, code, names), proc in zip(cases, procs):
        try:
            _, err = proc.communicate(timeout=90)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()
            failures.append(f"{argv}: no exit within 90 s")
            continue
        failures.append(_problem(argv, code, names, proc.returncode, err))
    assert not [f for f in failures if f], "\n\n".join(f for f in failures if f)


def test_zenoh_config_files_config_tables_and_a_silent_endpoint_are_named(tmp_path, capsys):
    failures = []
    for main, argv, code, names in _in_process_cases(tmp_path):
        try:
            returncode = main(argv)
        except SystemExit as exc:          # argparse's usage error
            returncode = exc.code
        failures.append(_problem(argv, code, names, returncode, capsys.readouterr().err))
    assert not [f for f in failures if f], "\n\n".join(f for f in failures if f)
