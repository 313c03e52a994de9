"""Processes of a plant on loopback for the router tests (``test_router_chain.py``):
console scripts and ``python -m monitor.router`` as subprocesses, each with its output in a file,
stopped with SIGINT as an operator would (bounded, then killed)."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

from conftest import REPO

BIN = Path(sys.executable).parent


def script(name: str) -> str:
    """The console script ``name`` of this environment."""
    path = BIN / name
    assert path.exists(), f"console script {path} missing: pip install -e . in this environment"
    return str(path)


def spawn(argv, log_path: Path) -> subprocess.Popen:
    """``argv`` in the repository, stdout and stderr to ``log_path``."""
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    with open(log_path, "w") as f:
        return subprocess.Popen(argv, stdout=f, stderr=subprocess.STDOUT, cwd=REPO, env=env,
                                stdin=subprocess.DEVNULL)


def stop(proc: subprocess.Popen, timeout_s: float = 20.0) -> int:
    """SIGINT, then its exit code (killed after ``timeout_s``)."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)
    return proc.returncode


def wait_listening(port: int, proc: subprocess.Popen, timeout_s: float) -> None:
    """Until something accepts TCP connections on 127.0.0.1:``port`` (bounded); fails if ``proc`` exits."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        assert proc.poll() is None, f"router exited with {proc.returncode}"
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.05)
    raise AssertionError(f"router not listening on {port} within {timeout_s} s")


def start_router(port: int, log_path: Path, connect: tuple[str, ...] = ()) -> subprocess.Popen:
    """``python -m monitor.router --listen tcp/127.0.0.1:PORT [--connect E]...`` (not waited for)."""
    argv = [sys.executable, "-m", "monitor.router", "--listen", f"tcp/127.0.0.1:{port}"]
    for e in connect:
        argv += ["--connect", e]
    return spawn(argv, log_path)
