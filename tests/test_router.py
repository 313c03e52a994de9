"""A plant deployment with a Zenoh router (issue 8, section 4): one router-mode session, the model
process, a monitor and a publisher, each its own process on loopback, every one given only
``--connect ROUTER``. Before: each process was a peer with ``listen=[]``, the router routed nothing
between them, the monitor got no map and the publisher found no monitor."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

import model
from monitor.mcap_log import TOPIC_ACCEL, TOPIC_REJECTED, TOPIC_SPEED, TOPIC_STATUS, read_log
from replay.simulate import build_scenario, simulate

from conftest import REPO, free_port, synthetic_map

ROTOR = REPO / "model" / "rotors" / "air_blower.toml"
BIN = Path(sys.executable).parent
#: The publisher's scenario: short, but through both critical speeds (run_up_s and steady_s in s).
KNOBS = {"run_up_s": 2.0, "steady_s": 1.0}
STARTUP_S = 30.0


def _script(name: str) -> str:
    path = BIN / name
    assert path.exists(), f"console script {path} missing: pip install -e . in this environment"
    return str(path)


def _stop(proc: subprocess.Popen, timeout_s: float = 20.0) -> int:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)
    return proc.returncode


def _wait_listening(port: int, proc: subprocess.Popen, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        assert proc.poll() is None, f"router exited with {proc.returncode}"
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.05)
    raise AssertionError(f"router not listening on {port} within {timeout_s} s")


@pytest.fixture(scope="module")
def router(tmp_path_factory):
    """``python -m monitor.router`` (a router-mode zenoh session) on a free loopback port."""
    port = free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    log_path = tmp_path_factory.mktemp("router") / "router.log"
    with open(log_path, "w") as log_file:
        proc = subprocess.Popen([sys.executable, "-m", "monitor.router", "--listen", endpoint],
                                stdout=log_file, stderr=subprocess.STDOUT, cwd=REPO)
    try:
        _wait_listening(port, proc, STARTUP_S)
        yield endpoint, log_path
    finally:
        assert _stop(proc) == 0, log_path.read_text()[-3000:]


def _spawn(argv, log_path: Path) -> subprocess.Popen:
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    with open(log_path, "w") as f:
        return subprocess.Popen(argv, stdout=f, stderr=subprocess.STDOUT, cwd=REPO, env=env)


def test_model_monitor_and_publisher_behind_a_router_with_only_connect(router, tmp_path):
    endpoint, router_log = router
    logs = tmp_path / "monitor-logs"
    serve = _spawn([_script("blower-model"), "serve", str(ROTOR), "--connect", endpoint], tmp_path / "serve.log")
    monitor = _spawn([_script("blower-monitor"), "run", "--connect", endpoint, "--log-dir", str(logs), "--no-rerun",
                      "--status-period", "0.3"], tmp_path / "monitor.log")
    try:
        # the publisher waits (bounded) for the monitor's status of the asset: it has the map then
        plant = subprocess.run([_script("blower-replay"), "simulate", str(ROTOR), "--scenario", "run-up",
                                *[f"--set={k}={v}" for k, v in KNOBS.items()], "--rate", "3",
                                "--connect", endpoint, "--wait-for-monitor", "--wait", str(STARTUP_S),
                                "--no-progress"],
                               capture_output=True, text=True, cwd=REPO, timeout=2 * STARTUP_S + 30)
        time.sleep(0.5)      # the last samples reach the monitor before it stops
    finally:
        monitor_rc, serve_rc = _stop(monitor), _stop(serve)
    monitor_out = (tmp_path / "monitor.log").read_text()
    assert plant.returncode == 0, plant.stderr[-3000:] + "\n--- monitor:\n" + monitor_out[-3000:]
    assert monitor_rc == 0 and serve_rc == 0, monitor_out[-3000:]
    assert "Traceback" not in monitor_out + plant.stderr

    # how many samples the publisher sent: the scenario's count depends on its timing and the
    # rotor's sensors only, so a stand-in map with the same sensors gives it without a solver run
    rotor = model.load_rotor(ROTOR)
    stand_in = synthetic_map(sensors=tuple(s.name for s in rotor.sensors))
    sent = simulate(build_scenario("run-up", stand_in, **KNOBS), stand_in, unbalance_scale=1.0, start_ns=0)
    mcap, = logs.glob("*.mcap")
    log = read_log(mcap)
    assert log.complete and not log.skipped
    asset = stand_in.asset
    assert log.metadata[f"map/{asset}"]["source"] == "model process"          # the map came from the model
    counts = log.counts()
    assert counts.get(TOPIC_SPEED, 0) + counts.get(TOPIC_ACCEL, 0) == len(sent)      # every sample accepted
    assert counts.get(TOPIC_REJECTED, 0) == 0
    last = [m.data for m in log.topic(TOPIC_STATUS) if m.data["asset"] == asset][-1]
    assert last["map_hash"] == log.metadata[f"map/{asset}"]["content_hash"]
    assert last["monitor"]["zenoh"]["mode"] == "client" and last["monitor"]["zenoh"]["connected"] is True
    assert "client" in router_log.read_text()          # the router saw its clients arrive
