"""Degraded states are said, not hidden (issue 8, section 5), on two real monitor processes started
together on one ``--log-dir``:

- A: no map source and a ``--connect`` endpoint where nothing listens (it also listens, so it is a
  peer and the test can reach it): it warns about both and publishes ``PREFIX/_monitor/status``
  "waiting for a map" with the endpoint not connected;
- A and B: their files never share a name (before: the same second gave the same names and a
  corrupted MCAP).
"""

from __future__ import annotations

import json
import os
import queue
import signal
import subprocess
import sys
import time

import pytest

from monitor.mcap_log import TOPIC_STATUS, McapLog, read_log
from monitor.service import MONITOR_STATUS_ASSET

from conftest import REPO, free_port, wait_until

WAIT_S = 30.0


def _monitor(log_dir, log_path, *flags) -> subprocess.Popen:
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    with open(log_path, "w") as f:
        return subprocess.Popen([sys.executable, "-m", "monitor.cli", "run", "--log-dir", str(log_dir),
                                 "--status-period", "0.3", *flags],
                                stdout=f, stderr=subprocess.STDOUT, cwd=REPO, env=env)


def _stop(proc) -> int:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)
    return proc.returncode


@pytest.fixture(scope="module")
def two_monitors(tmp_path_factory):
    """Run A and B until A has said both things (bounded), collect A's monitor statuses, stop both."""
    from monitor.zenoh_session import SessionSettings, open_session

    base = tmp_path_factory.mktemp("degraded")
    log_dir = base / "logs"
    a_listen, b_listen = f"tcp/127.0.0.1:{free_port()}", f"tcp/127.0.0.1:{free_port()}"
    silent = f"tcp/127.0.0.1:{free_port()}"
    a = _monitor(log_dir, base / "a.log", "--listen", a_listen, "--connect", silent, "--no-rerun")
    b = _monitor(log_dir, base / "b.log", "--listen", b_listen)
    statuses: queue.SimpleQueue = queue.SimpleQueue()
    try:
        def said_both():
            text = (base / "a.log").read_text()
            return "no response map for any asset" in text and f"not connected to {silent}" in text

        assert wait_until(lambda: a.poll() is not None or said_both(), WAIT_S, 0.1), (base / "a.log").read_text()
        with open_session(SessionSettings(connect=(a_listen,)), connect_wait_s=WAIT_S) as s:
            sub = s.declare_subscriber(f"blower/{MONITOR_STATUS_ASSET}/status",
                                       lambda sample: statuses.put(json.loads(sample.payload.to_bytes())))
            first = statuses.get(timeout=WAIT_S)
            sub.undeclare()
    finally:
        rcs = (_stop(a), _stop(b))
    yield {"a_log": (base / "a.log").read_text(), "b_log": (base / "b.log").read_text(), "rcs": rcs,
           "status": first, "silent": silent, "log_dir": log_dir, "pids": (a.pid, b.pid)}


def test_no_map_source_is_a_warning_saying_what_to_do(two_monitors):
    warnings = [line for line in two_monitors["a_log"].splitlines() if "no response map for any asset" in line]
    assert warnings and all("WARNING" in line for line in warnings)
    assert "blower-model serve" in warnings[0] and "--rotor/--map" in warnings[0]
    assert len(warnings) == 1          # rate-limited: once, then at most every MAP_WAIT_REPEAT_S
    assert "Traceback" not in two_monitors["a_log"] and two_monitors["rcs"] == (0, 0)


def test_waiting_for_a_map_and_an_unreached_endpoint_are_in_the_monitor_status(two_monitors):
    status, silent = two_monitors["status"], two_monitors["silent"]
    assert status["state"] == "waiting for a map" and "blower-model serve" in status["message"]
    assert status["assets"] == {}
    assert status["zenoh"]["connect"] == {silent: False} and status["zenoh"]["connected"] is False
    assert status["pid"] == two_monitors["pids"][0]


def test_an_unreached_connect_endpoint_is_a_warning_naming_it(two_monitors):
    line = next(line for line in two_monitors["a_log"].splitlines() if "not connected to" in line)
    assert "WARNING" in line and two_monitors["silent"] in line


def test_two_monitors_on_one_log_dir_write_their_own_intact_files(two_monitors):
    mcaps = sorted(two_monitors["log_dir"].glob("*.mcap"))
    assert len(mcaps) == 2, mcaps
    assert len(list(two_monitors["log_dir"].glob("*.rrd"))) == 1          # B only
    pids = set()
    for path in mcaps:
        log = read_log(path)
        assert log.complete and not log.skipped and not log.undecodable_messages, log.summary()
        own = {m.data["pid"] for m in log.topic(TOPIC_STATUS) if m.data["asset"] == MONITOR_STATUS_ASSET}
        assert len(own) == 1 and str(next(iter(own))) in path.name        # one writer per file, named by it
        pids |= own
    assert pids == set(two_monitors["pids"])


def test_mcap_files_of_two_writers_in_one_second_do_not_collide(tmp_path):
    with McapLog(tmp_path) as first, McapLog(tmp_path) as second:
        assert first.path != second.path
        first.write_status({"asset": "x"}, time.time_ns())
        second.write_status({"asset": "y"}, time.time_ns())
    assert [len(read_log(p).messages) for p in (first.path, second.path)] == [1, 1]
    for _ in range(3):       # the names carry the second: retry (bounded) if the two opens straddled one
        with McapLog(tmp_path / "same", run_id="r1") as taken:
            try:
                McapLog(tmp_path / "same", run_id="r1").finish()
            except FileExistsError:       # a name already taken is never overwritten
                break
        taken.path.unlink()
    else:
        pytest.fail("a second writer with the same name opened the file")
