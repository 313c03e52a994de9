"""Shared fixtures: loopback Zenoh endpoints on free ports, isolated XDG dirs for Rerun, a
publisher subprocess helper and a synthetic response map.

Zenoh here is real (no mocks): sessions on 127.0.0.1 with multicast scouting off and explicit
endpoints (``shared/design/ecosystem-notes.md``, "Zenoh").
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import settings

REPO = Path(__file__).resolve().parents[1]

# Property tests draw the same examples on every run (CI must not fail on a new draw); a search for
# new counterexamples is `HYPOTHESIS_PROFILE=explore python3 -m pytest ...`, and what it finds
# becomes a pinned test.
settings.register_profile("repeatable", derandomize=True)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "repeatable"))


def free_port() -> int:
    """A TCP port on 127.0.0.1 that was free a moment ago (the OS picks it)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def endpoint() -> str:
    return f"tcp/127.0.0.1:{free_port()}"


@pytest.fixture(autouse=True)
def _isolated_home(tmp_path_factory, monkeypatch):
    """Rerun writes analytics config under ~/.config and ~/.local/share: keep it in a temp folder, off."""
    home = tmp_path_factory.mktemp("xdg")
    for var in ("XDG_CONFIG_HOME", "XDG_DATA_HOME", "XDG_CACHE_HOME"):
        (home / var).mkdir(exist_ok=True)
        monkeypatch.setenv(var, str(home / var))
    (home / "XDG_CONFIG_HOME" / "rerun").mkdir(exist_ok=True)
    (home / "XDG_CONFIG_HOME" / "rerun" / "analytics.json").write_text(json.dumps({"analytics_enabled": False}))
    monkeypatch.setenv("RERUN_ANALYTICS", "0")
    monkeypatch.setenv("PYTHONPATH", str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))


def zenoh_settings(*, connect=(), listen=(), mode="peer"):
    from monitor.zenoh_session import SessionSettings
    return SessionSettings(mode=mode, connect=tuple(connect), listen=tuple(listen))


@pytest.fixture
def zenoh_session_factory():
    """Open real loopback sessions; all are closed at teardown (an unclosed session hangs the process)."""
    from monitor.zenoh_session import open_session
    opened = []

    def make(*, connect=(), listen=(), mode="peer"):
        s = open_session(zenoh_settings(connect=connect, listen=listen, mode=mode))
        opened.append(s)
        return s

    yield make
    for s in reversed(opened):
        s.close()


# -- publisher subprocess --------------------------------------------------------------------------
PUBLISHER_SCRIPT = textwrap.dedent(
    r'''
    import json, sys, time
    import zenoh
    from monitor.zenoh_session import (SessionSettings, open_session, sample_publisher_options,
                                       wait_for_matching)
    spec = json.loads(sys.stdin.read())
    settings = SessionSettings(connect=tuple(spec["connect"]), listen=tuple(spec.get("listen", ())))
    with open_session(settings) as session:
        pubs = {}
        for key in dict.fromkeys(m[0] for m in spec["messages"]):
            pubs[key] = session.declare_publisher(key, **sample_publisher_options())
        if not wait_for_matching(pubs.values(), spec.get("match_timeout_s", 10.0)):
            print("NOMATCH", flush=True)
            sys.exit(3)
        time.sleep(spec.get("settle_s", 0.0))
        interval = spec.get("interval_s", 0.0)
        for key, payload in spec["messages"]:
            data = payload.encode("latin-1") if isinstance(payload, str) else json.dumps(payload).encode()
            pubs[key].put(data)
            if interval:
                time.sleep(interval)
        print("SENT", len(spec["messages"]), flush=True)
        time.sleep(spec.get("linger_s", 0.3))   # let the last batch leave before the session closes
    '''
)


def run_publisher(messages, *, connect, interval_s=0.0, timeout_s=60.0, wait=True, **extra):
    """Publish ``messages`` [(key, payload)] from a separate process.

    ``payload``: a dict/list/number (sent as JSON) or a str (sent as raw latin-1 bytes, for malformed
    input). Returns the finished ``CompletedProcess`` or, with ``wait=False``, the running ``Popen``.
    """
    spec = dict(extra, connect=list(connect), messages=messages, interval_s=interval_s)
    proc = subprocess.Popen([sys.executable, "-c", PUBLISHER_SCRIPT], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO)
    if not wait:
        proc.stdin.write(json.dumps(spec))
        proc.stdin.close()
        return proc
    try:
        out, err = proc.communicate(json.dumps(spec), timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
        raise AssertionError(f"publisher timed out; stderr: {err[-2000:]}")
    assert proc.returncode == 0, f"publisher failed ({proc.returncode}): {out} {err[-2000:]}"
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


@pytest.fixture
def publisher():
    return run_publisher


def wait_until(predicate, timeout_s: float, interval_s: float = 0.02) -> bool:
    """Poll ``predicate`` until true or ``timeout_s`` passed (bounded)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(interval_s)
    return bool(predicate())


# -- a response map built by hand ------------------------------------------------------------------
def synthetic_map(asset="air-blower", sensors=("NDE-accel", "DE-accel"), criticals_rpm=(2167.0, 4819.0),
                  zeta=(0.05, 0.04), working_speed_rpm=6000.0):
    """Two SDOF resonances superposed (``tests.synthetic_maps.modal_map``) on a 100..7000 rpm grid."""
    from tests.synthetic_maps import graded_gains_m, modal_map

    return modal_map(np.linspace(100.0, 7000.0, 1381), graded_gains_m(len(sensors), len(criticals_rpm)), criticals_rpm,
                     zeta, asset=asset, sensors=sensors, working_speed_rpm=working_speed_rpm)


@pytest.fixture
def response_map():
    return synthetic_map()


# -- reading .rrd files back with Rerun's own reader ---------------------------------------------
def read_rrd(path) -> dict[str, dict[str, list]]:
    """``{entity: {"time": [ns...], "scalars": [...], "text": [...], "level": [...]}}`` of the
    temporal rows of the first recording in an ``.rrd`` (``rerun.chunk.RrdReader``)."""
    import pyarrow as pa
    from rerun.chunk import RrdReader

    out: dict[str, dict[str, list]] = {}
    for chunk in RrdReader(path).stream().to_chunks():
        if chunk.is_static or chunk.is_empty:
            continue
        batch = chunk.to_record_batch()
        if "time" not in batch.schema.names:
            continue
        rec = out.setdefault(chunk.entity_path, {"time": [], "scalars": [], "text": [], "level": []})
        rec["time"].extend(batch.column("time").cast(pa.int64()).to_pylist())
        for column, name in (("Scalars:scalars", "scalars"), ("TextLog:text", "text"), ("TextLog:level", "level")):
            if column in batch.schema.names:
                for cell in batch.column(column).to_pylist():
                    rec[name].extend(cell or [])
    return out
