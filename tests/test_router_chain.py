"""Issue 12, topology: a plant of several sites, a router per site and routers between them
(README, "Deployment with a Zenoh router"), on loopback.

Three ``python -m monitor.router`` processes in a chain A - B - C (B connects to A, C to B; explicit
endpoints on free ports, multicast scouting off), every other process a client of one of them:

- ``blower-model serve`` and a gateway (``blower-replay simulate`` live) on A,
- ``blower-monitor run`` on C, with no map of its own: it queries the model's map queryable on A,
- this test's client sessions on B and on C (beside the monitor): they see the monitor's alerts
  and status, and query the map from B.

Every process gets only ``--connect`` (a client) and ``--prefix``. It is also the single-router
plant of issue 8 (model, monitor and gateway behind a router with only ``--connect``, every sample
logged, the map from the model process), whose test this one replaced: each router here has
clients of its own, and the subscriber on C takes the monitor's alerts through C alone.

All keys under a two-chunk prefix (``plant-7/hall-2``): the routers need no per-prefix setting. The
routers' logs show the chain itself: A and C have one router session each (B), B has two, so every
sample and query between A and C crossed B.
"""

from __future__ import annotations

import json
import re
import subprocess
import time
from contextlib import ExitStack

import model
from monitor.mcap_log import TOPIC_ACCEL, TOPIC_ALERT, TOPIC_REJECTED, TOPIC_SPEED, TOPIC_STATUS, read_log
from monitor.service import fetch_maps
from monitor.zenoh_session import SessionSettings, open_session
from replay.simulate import build_scenario, simulate

from conftest import REPO, free_port, synthetic_map, wait_until
from router_helpers import script, spawn, start_router, stop, wait_listening

ROTOR = REPO / "model" / "rotors" / "air_blower.toml"
PREFIX = "plant-7/hall-2"
#: The gateway's scenario: a short run-up through both critical speeds (passage alerts), in s.
KNOBS = {"run_up_s": 2.0, "steady_s": 1.0}
STARTUP_S = 30.0
ROUTER_OPENED = re.compile(r"router (\w+): session opened")
ROUTER_ID = re.compile(r"zenoh router (\w+) listening on")


def test_a_chain_of_routers_carries_samples_alerts_and_the_map_query(tmp_path):
    ports = {name: free_port() for name in "ABC"}
    endpoint = {name: f"tcp/127.0.0.1:{port}" for name, port in ports.items()}
    upstream = {"A": (), "B": (endpoint["A"],), "C": (endpoint["B"],)}
    routers = {name: start_router(ports[name], tmp_path / f"router-{name}.log", upstream[name]) for name in "ABC"}
    logs = tmp_path / "monitor-logs"
    serve = monitor = plant = None
    with ExitStack() as sessions:
        try:
            for name, proc in routers.items():
                wait_listening(ports[name], proc, STARTUP_S)
            serve = spawn([script("blower-model"), "serve", str(ROTOR), "--prefix", PREFIX,
                           "--connect", endpoint["A"]], tmp_path / "serve.log")
            monitor = spawn([script("blower-monitor"), "run", "--prefix", PREFIX, "--connect", endpoint["C"],
                             "--log-dir", str(logs), "--no-rerun", "--status-period", "0.3"], tmp_path / "monitor.log")
            seen, statuses = {"B": [], "C": []}, []
            for name in "BC":
                session = sessions.enter_context(open_session(SessionSettings(connect=(endpoint[name],))))
                session.declare_subscriber(f"{PREFIX}/*/alert",
                                           lambda s, out=seen[name]: out.append(json.loads(s.payload.to_bytes())))
                if name == "B":
                    session.declare_subscriber(f"{PREFIX}/_monitor/status",
                                               lambda s: statuses.append(json.loads(s.payload.to_bytes())))
                    on_b = session
            # the monitor on C got its map from A and its status reaches B: the chain routes both ways
            assert wait_until(lambda: any(s["state"] == "monitoring" for s in statuses), STARTUP_S), \
                (statuses[-1:], (tmp_path / "monitor.log").read_text()[-3000:])
            maps = fetch_maps(on_b, PREFIX)          # the map queryable on A, queried from B
            plant = subprocess.run([script("blower-replay"), "simulate", str(ROTOR), "--scenario", "run-up",
                                    *[f"--set={k}={v}" for k, v in KNOBS.items()], "--rate", "3", "--prefix", PREFIX,
                                    "--connect", endpoint["A"], "--wait-for-monitor", "--wait", str(STARTUP_S),
                                    "--no-progress"], capture_output=True, text=True, cwd=REPO, timeout=2 * STARTUP_S)
            time.sleep(0.5)      # the last samples and alerts cross the chain before the monitor stops
        finally:
            codes = {"monitor": stop(monitor) if monitor else None, "serve": stop(serve) if serve else None}
            sessions.close()     # this test's clients before their routers
            codes.update({f"router {name}": stop(proc) for name, proc in routers.items()})
    monitor_out = (tmp_path / "monitor.log").read_text()
    assert plant.returncode == 0, plant.stderr[-3000:] + "\n--- monitor:\n" + monitor_out[-3000:]
    assert set(codes.values()) == {0}, (codes, monitor_out[-3000:])
    assert "Traceback" not in monitor_out + plant.stderr

    # the chain: A and C each linked to B alone, B to both (each router logs the ids of the routers
    # it has a session with, its own --connect links included)
    router_logs = {name: (tmp_path / f"router-{name}.log").read_text() for name in "ABC"}
    zid = {name: ROUTER_ID.search(text).group(1) for name, text in router_logs.items()}
    linked = {name: set(ROUTER_OPENED.findall(text)) for name, text in router_logs.items()}
    assert linked == {"A": {zid["B"]}, "B": {zid["A"], zid["C"]}, "C": {zid["B"]}}, (zid, linked)

    mcap, = logs.glob("*.mcap")
    log = read_log(mcap)
    assert log.complete and not log.skipped
    rotor = model.load_rotor(ROTOR)
    asset = rotor.name
    assert log.metadata[f"map/{asset}"]["source"] == "model process"          # from A, through B
    assert maps[asset].content_hash == log.metadata[f"map/{asset}"]["content_hash"]
    last = [m.data for m in log.topic(TOPIC_STATUS) if m.data["asset"] == asset][-1]
    assert last["map_hash"] == maps[asset].content_hash
    assert last["monitor"]["zenoh"]["mode"] == "client" and last["monitor"]["zenoh"]["connected"] is True
    # every sample the gateway on A sent reached the monitor on C (the count depends on the
    # scenario's timing and the rotor's sensors only: a stand-in map with those sensors gives it)
    stand_in = synthetic_map(asset=asset, sensors=tuple(s.name for s in rotor.sensors))
    sent = simulate(build_scenario("run-up", stand_in, **KNOBS), stand_in, unbalance_scale=1.0, start_ns=0)
    counts = log.counts()
    assert counts.get(TOPIC_SPEED, 0) + counts.get(TOPIC_ACCEL, 0) == len(sent)
    assert counts.get(TOPIC_REJECTED, 0) == 0
    # the subscribers on B and C saw the alerts the monitor logged, each once, in its order
    # (the log marks each alert "published": this monitor published it, as no standby does)
    logged = [m.data for m in log.topic(TOPIC_ALERT)]
    assert all(a.pop("published") is True for a in logged)
    assert any(a["rule"] == "critical-speed-passage" for a in logged), logged
    assert seen["B"] == logged and seen["C"] == logged
