"""Issue 8 review findings 9, 10, 11: ``python -m monitor.router`` follows the conventions of the three
tools (``model.clikit``): ISO 8601 log times with time zone, one-line usage errors (exit 2, no
traceback), ``--log-level debug|info|warning|error`` and ``-v``, a --help that says it is a router and
where it listens by default, exit 0 on SIGINT and SIGTERM. Before: ``2026-12-16 14:38:05,940`` times,
five-line argparse errors, upper-case level choices, no ``-v``, a --mode help about clients and peers.
Real router processes on free loopback ports."""

from __future__ import annotations

import os
import re
import select
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor

import pytest

from conftest import REPO, free_port
from monitor.zenoh_session import DEFAULT_ENDPOINT

PROG = "python -m monitor.router"
ROUTER = [sys.executable, "-m", "monitor.router"]
TIMEOUT_S = 30.0
ISO_LINE = re.compile(r"^\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\.\d{3}[+-]\d\d:\d\d (DEBUG|INFO|WARNING|ERROR) [\w.]+: ")


def _env() -> dict:
    return dict(os.environ, PYTHONUNBUFFERED="1", RUST_LOG="error")


def _run(args) -> subprocess.CompletedProcess:
    return subprocess.run(ROUTER + list(args), capture_output=True, text=True, timeout=TIMEOUT_S, cwd=REPO,
                          env=_env(), stdin=subprocess.DEVNULL)


USAGE_CASES = {
    "listen-without-protocol": (["--listen", "127.0.0.1:7447"], ["--listen", "127.0.0.1:7447", "tcp/"]),
    "upper-case-level-typo": (["--log-level", "DEBUGG"], ["--log-level", "debugg", "'debug'", "'error'"]),
    "peer-mode": (["--mode", "peer"], ["--mode peer", "router"]),
    "unknown-flag": (["--verbosity"], ["--verbosity"]),
}


@pytest.fixture(scope="module")
def usage_results():
    with ThreadPoolExecutor(max_workers=2) as pool:
        futures = {case: pool.submit(_run, args) for case, (args, _) in USAGE_CASES.items()}
        return {case: f.result() for case, f in futures.items()}


@pytest.mark.parametrize("case", sorted(USAGE_CASES))
def test_a_usage_error_is_one_line_with_exit_2(usage_results, case):
    r = usage_results[case]
    lines = r.stderr.splitlines()
    assert r.returncode == 2, r.stderr
    assert len(lines) == 1, r.stderr
    assert "Traceback" not in r.stderr
    assert lines[0].startswith(f"{PROG}: error: ")
    for text in USAGE_CASES[case][1]:
        assert text in lines[0]


def test_help_says_it_is_a_router_and_where_it_listens():
    r = _run(["--help"])
    assert r.returncode == 0, r.stderr
    text = " ".join(r.stdout.split())          # argparse wraps lines
    assert "router" in text.split("options:")[0]
    assert f"Listens on {DEFAULT_ENDPOINT} unless --listen is given" in text
    assert "client when only --connect" not in text
    assert "--log-level LEVEL" in text and "debug, info, warning, error" in text and "-v, --verbose" in text


def _wait_ready(proc: subprocess.Popen, deadline_s: float) -> None:
    """Until the router prints ``router ready`` on stdout (its listener is up)."""
    deadline = time.monotonic() + deadline_s
    seen = ""
    while time.monotonic() < deadline:
        assert proc.poll() is None, f"router exited with {proc.returncode}: {proc.stderr.read()}"
        ready, _, _ = select.select([proc.stdout], [], [], 0.2)
        if ready:
            seen += os.read(proc.stdout.fileno(), 4096).decode()
            if "router ready" in seen:
                return
    raise AssertionError(f"router not ready within {deadline_s} s: {seen!r}")


@pytest.mark.parametrize("sig,level_args", [(signal.SIGINT, ["--log-level", "INFO"]), (signal.SIGTERM, ["-v"])],
                         ids=["sigint-info", "sigterm-verbose"])
def test_router_logs_iso_times_with_zone_and_exits_0_on_a_signal(sig, level_args):
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    proc = subprocess.Popen(ROUTER + ["--listen", endpoint, *level_args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, cwd=REPO, env=_env(), stdin=subprocess.DEVNULL)
    try:
        _wait_ready(proc, TIMEOUT_S)
        proc.send_signal(sig)
        _, stderr = proc.communicate(timeout=TIMEOUT_S)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
    assert proc.returncode == 0, stderr
    lines = stderr.decode().splitlines()
    assert any(f"listening on {endpoint}" in line for line in lines), lines
    for line in lines:
        assert ISO_LINE.match(line), line
    assert "Traceback" not in stderr.decode()
