"""Issue 12: a fleet of monitors over real Zenoh on loopback: ``--assets`` sharding, ownership by
liveliness tokens, hot standby and failover.

A router (``python -m monitor.router``), monitors as ``blower-monitor run`` subprocesses (explicit
``--connect``, free ports), a gateway subprocess; the test's own session watches the tokens and the
alerts. Maps are the hand-built modal maps of ``tests/synthetic_maps.py`` (cheap for 100 assets).
Every wait is bounded.
"""

from __future__ import annotations

import json
import os
import queue
import signal
import subprocess
import sys
import textwrap
import time
from collections import Counter
from contextlib import ExitStack, contextmanager

import numpy as np

from monitor.config import MonitorConfig
from monitor.fleet import transition_key
from monitor.mcap_log import TOPIC_ACCEL, TOPIC_ALERT, TOPIC_REJECTED, TOPIC_SPEED, TOPIC_STATUS, read_log
from monitor.shard import AssetSelection, asset_of_key
from monitor.testing import alerts_for, predicted_1x_m_s2
from monitor.zenoh_session import sample_publisher_options, wait_for_matching
from tests.synthetic_maps import graded_gains_m, modal_map
from router_helpers import script, spawn, start_router
from router_helpers import stop as _stop  # SIGINT (files finished), then SIGKILL after a bound
from test_service_e2e import running_monitor

from conftest import REPO, free_port, wait_until

SENSORS = ("NDE-accel", "DE-accel")


def fleet_map(asset: str):
    """A small map (81 speeds, 0-8000 rpm) of the synthetic two-resonance rotor, named ``asset``."""
    return modal_map(np.linspace(0.0, 8000.0, 81), graded_gains_m(len(SENSORS)), asset=asset, sensors=SENSORS)


def test_asset_selection_is_a_union_of_case_sensitive_globs():
    sel = AssetSelection(["hall-1-*", "fan-?"])
    assert sel.select(["hall-1-a", "hall-2-a", "fan-7", "fan-17", "Fan-7", "hall-1-"]) == ["hall-1-a", "fan-7", "hall-1-"]
    assert AssetSelection().select(["x", "y"]) == ["x", "y"]
    assert asset_of_key("site/a/fan-7/accel/DE", "site/a") == "fan-7"
    assert asset_of_key("site/a/fan-7", "site/a") is None and asset_of_key("other/fan-7/speed", "site/a") is None


def test_a_transition_is_the_same_from_any_monitor_and_tokens_name_asset_role_and_id():
    from monitor.events import Alert
    from monitor.fleet import monitor_id_problem, parse_token_key, token_key

    a = Alert(5, "fan-1", "excess-response", "raised", "alarm", "x", "DE", {"ratio": 2.0})
    # the payload another monitor published (its own id and message wording) is the same transition
    assert transition_key(dict(a.to_dict(), monitor_id="m-b", message="y")) == transition_key(a)
    assert transition_key(Alert(6, "fan-1", "excess-response", "raised", "alarm", "x", "DE")) != transition_key(a)
    # stale-data runs on each monitor's own clock: matched without the timestamp
    assert transition_key(Alert(5, "fan-1", "stale-data", "raised", "warning", "x")) == \
        transition_key(Alert(9, "fan-1", "stale-data", "raised", "warning", "x"))
    key = token_key("site/a", "fan-1", "owner", "m-1", 17)
    assert key == "site/a/fan-1/monitor/owner/m-1/17" and parse_token_key(key, "site/a") == ("fan-1", "owner", "m-1", 17)
    assert parse_token_key(token_key("site/a", "fan-1", "standby", "m-1", 17), "site/a") == ("fan-1", "standby", "m-1", None)
    assert parse_token_key("site/a/fan-1/monitor/boss/m-1", "site/a") is None
    assert parse_token_key("site/a/fan-1/monitor/owner/m-1", "site/a") is None     # an owner token has its epoch
    assert monitor_id_problem("m/1") and monitor_id_problem("") and monitor_id_problem("hall-1.mon_2") is None
    assert monitor_id_problem("@m1") and monitor_id_problem("m@1") is None   # '@' chunks match no wildcard


def test_a_monitor_subscribes_only_its_shard_also_for_maps_that_come_later(tmp_path, endpoint, zenoh_session_factory):
    """Aggregate throughput needs each monitor to *receive* only its assets: a glob Zenoh can say is
    one key expression (``hall-1-*``), a glob it cannot (``fan-0?``) one key per asset with a map,
    also for a map the model process serves later. The gateway's publishers of other assets have
    no matching subscriber at all, and nothing of them reaches the monitor (``other_shard`` 0)."""
    import threading

    from model.serve import serve_maps

    config = MonitorConfig().with_overrides(log_dir=str(tmp_path), assets=["hall-1-*", "fan-0?"],
                                            zenoh={"listen": [endpoint]}, rerun={"enabled": False})
    stop = threading.Event()
    served = []

    def serve(assets):      # on the model process's session (the monitor's start-up fetch retries each 1 s)
        model = zenoh_session_factory(connect=[endpoint], mode="client")
        t = threading.Thread(target=serve_maps, args=(model, {a: fleet_map(a) for a in assets}),
                             kwargs={"stop": stop, "info_period_s": 0.2}, daemon=True)
        t.start()
        served.append(t)

    t0 = time.time_ns() - 1_000_000_000
    mine, others = ("hall-1-a", "hall-1-b", "fan-01", "fan-02"), ("hall-2-a", "hall-3-x", "fan-11", "fan-1")
    msgs = []
    for i in range(5):
        for asset in mine + others:
            msgs.append((f"blower/{asset}/speed", {"timestamp_ns": t0 + i * 1000, "speed_rpm": 3000.0}))
            msgs.append((f"blower/{asset}/accel/DE-accel",
                         {"timestamp_ns": t0 + i * 1000, "amplitude_m_s2": 0.01, "kind": "overall-rms"}))
    try:
        with running_monitor(config, {}) as service:
            serve(["hall-1-a", "hall-1-b", "hall-2-a", "fan-01", "fan-11"])
            assert wait_until(lambda: len(service.stats.map_hashes) == 3, 15.0), service.stats.map_hashes
            serve(["fan-02"])          # a new map, announced by model/info after the start-up fetch
            assert wait_until(lambda: "fan-02" in service.stats.map_hashes, 15.0), service.stats.map_hashes
            assert sorted(service.stats.map_hashes) == ["fan-01", "fan-02", "hall-1-a", "hall-1-b"]
            gateway = zenoh_session_factory(connect=[endpoint], mode="client")
            pubs = {k: gateway.declare_publisher(k, **sample_publisher_options()) for k in dict.fromkeys(k for k, _ in msgs)}
            assert wait_for_matching([p for k, p in pubs.items() if k.split("/")[1] in mine], 10.0)
            # the others' keys match no subscription: zenoh does not send them to this monitor
            assert not any(p.matching_status.matching for k, p in pubs.items() if k.split("/")[1] in others)
            for key, payload in msgs:
                pubs[key].put(json.dumps(payload).encode())
            assert wait_until(lambda: service.stats.received >= 40, 15.0)
            time.sleep(0.2)     # a sample delivered twice (overlapping subscriptions) would show by now
    finally:
        stop.set()
        for t in served:
            t.join(5)
    stats = service.stats
    assert (stats.received, stats.accepted, stats.other_shard) == (40, 40, 0)
    read = read_log(stats.mcap_paths[0])
    logged = Counter(m.data["asset"] for t in (TOPIC_SPEED, TOPIC_ACCEL) for m in read.topic(t))
    assert logged == {a: 10 for a in mine} and read.topic(TOPIC_REJECTED) == []


def test_a_glob_is_one_key_expression_where_zenoh_can_say_it_and_subscriptions_never_overlap():
    sel = AssetSelection(["hall-1-*", "hall-*", "fan-0[0-4]?", "b000", "*x"])
    # hall-* intersects hall-1-$*; *x intersects hall-1-$* (hall-1-x): both left to per-asset keys
    assert sel.subscription_keys("p") == ["p/hall-1-$*/**", "p/b000/**"]
    assert [sel.covers(a) for a in ("hall-1-", "hall-2", "fan-001", "b000", "ax")] == [True, False, False, True, False]
    assert AssetSelection().subscription_keys("p") == ["p/*/**"] == AssetSelection(["*"]).subscription_keys("p")


def _poll_until(fleets, predicate, timeout_s: float) -> bool:
    """Poll every fleet (the worker's job) until ``predicate()`` (bounded)."""
    def step():
        for f in fleets:
            f.poll()
        return predicate()
    return wait_until(step, timeout_s, 0.02)


def test_the_incumbent_owner_keeps_its_asset_against_a_later_claim_of_a_lower_id(endpoint, zenoh_session_factory):
    """Review defect 1: a standby whose link flapped (its owner's token seemed gone) claims; when the
    owner's token shows again the claim yields, however the ids compare, and the owner never stops
    publishing. ``m-a`` < ``m-s``: an id order would hand the asset to the late claimant."""
    from monitor.fleet import CLAIMING, OWNER, STANDBY, Fleet

    s_session = zenoh_session_factory(listen=[endpoint])
    a_session = zenoh_session_factory(connect=[endpoint])
    s = Fleet(s_session, "site", "m-s", claim_settle_s=0.2)
    s.start()
    s.add_asset("fan-1")
    assert _poll_until([s], lambda: s.role("fan-1") == OWNER, 5.0)
    a = Fleet(a_session, "site", "m-a", claim_settle_s=0.2)
    a.start()
    a.add_asset("fan-1")               # the owner's token is in the start-up snapshot: standby
    assert a.role("fan-1") == STANDBY and a.owner_of("fan-1") == "m-s"
    # the flap: a's view of the owner's token was lost, it claims; the token is (still) alive
    a._owners["fan-1"].clear()
    assert _poll_until([a], lambda: a.role("fan-1") == CLAIMING, 1.0)
    a._drain()
    a._owners["fan-1"]["m-s"] = s._assets["fan-1"].epoch_ns    # ... and shows again at once
    roles = []
    assert not _poll_until([s, a], lambda: roles.append((s.role("fan-1"), a.role("fan-1"))) or
                           s.role("fan-1") != OWNER, 1.0), "the incumbent yielded to a later claim"
    assert roles[-1] == (OWNER, STANDBY) and s.counters.yielded == 0 and a.counters.takeovers == 0
    s.close()
    a.close()


def test_a_second_monitor_with_a_live_monitors_id_exits_2_naming_it(tmp_path, endpoint, zenoh_session_factory):
    """Review defect 4: two monitors with one id ignore each other's tokens and would both publish;
    the second one's start-up snapshot sees the live token with its id: one line, exit 2."""
    session = zenoh_session_factory(listen=[endpoint])
    token = session.liveliness().declare_token("blower/fan-1/monitor/standby/m-x")   # the live one's
    argv = _monitor_argv(endpoint, fleet_maps(tmp_path, ["fan-1"])[1].values(), tmp_path / "logs", "m-x")
    env = dict(os.environ, RERUN_ANALYTICS="0")
    r = subprocess.run(argv, capture_output=True, text=True, timeout=STARTUP_S + 30, cwd=REPO, env=env)
    token.undeclare()
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1, r.stderr[-2000:]
    assert "--monitor-id m-x" in lines[0] and "blower/fan-1/monitor/standby/m-x" in lines[0]


def test_a_monitor_whose_link_comes_up_after_its_snapshot_still_exits_2_on_a_live_monitors_id(tmp_path, endpoint,
                                                                                             zenoh_session_factory):
    """The late-link path of the duplicate-id check (CI once hung here 70 s): a peer monitor whose
    ``--connect`` endpoint answers only after its start-up snapshot (taken with no link: empty)
    sees the live token with its id later, from the liveliness subscriber, and exits 2 naming it,
    instead of running on beside the other monitor with its id."""
    import threading

    import zenoh

    argv = _monitor_argv(endpoint, fleet_maps(tmp_path, ["fan-1"])[1].values(), tmp_path / "logs", "m-x",
                         "--mode", "peer")
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=REPO,
                            env=dict(os.environ, RERUN_ANALYTICS="0"))
    lines: queue.SimpleQueue = queue.SimpleQueue()
    reader = threading.Thread(target=lambda: [lines.put(line) for line in proc.stderr], daemon=True)
    reader.start()
    try:
        # the warning that its link wait (LinkWatch.settle) ended unlinked: the snapshot comes next
        deadline, seen = time.monotonic() + STARTUP_S, []
        while not any("not connected to" in line for line in seen) and time.monotonic() < deadline:
            try:
                seen.append(lines.get(timeout=0.5))
            except queue.Empty:
                assert proc.poll() is None, "".join(seen)
        assert any("not connected to" in line for line in seen), "".join(seen)
        session = zenoh_session_factory(listen=[endpoint])
        own = []
        sub = session.liveliness().declare_subscriber(
            "blower/*/monitor/**", lambda s: own.append(str(s.key_expr)) if s.kind == zenoh.SampleKind.PUT else None,
            history=True)
        token = session.liveliness().declare_token("blower/fan-1/monitor/standby/m-x")     # the live one's
        rc = proc.wait(timeout=30)      # zenoh's peer retries its connect within ~4 s (measured 3 s)
        token.undeclare()
        sub.undeclare()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    reader.join(timeout=5)
    while not lines.empty():
        seen.append(lines.get())
    assert rc == 2, "".join(seen)[-2000:]
    assert "--monitor-id m-x" in seen[-1] and "blower/fan-1/monitor/standby/m-x" in seen[-1], seen[-3:]
    # it had started (declared its own token for fan-1) before it learnt of the other: the late path
    assert any(k.startswith("blower/fan-1/monitor/owner/m-x/") for k in own), own


def test_stale_data_transitions_without_timestamp_are_held_in_order_and_seen_briefly(endpoint, zenoh_session_factory):
    """Review defect 7: transitions matched without a timestamp (stale-data) are a multiset held in
    computed order: raised, cleared, raised is published at a takeover as such (a dict kept the
    first raise's place and lost the second: raised, cleared). A published one this monitor has
    not computed matches only its own judgment of the same silence, not a raise seconds later."""
    from monitor.events import Alert
    from monitor.fleet import OWNER, WALL_CLOCK_SEEN_KEEP_S, Fleet

    now = [100.0]                               # the fleet's monotonic clock, stepped by the test
    fleet = Fleet(zenoh_session_factory(listen=[endpoint]), "site", "m-s", standby=True, claim_settle_s=0.1,
                  clock=lambda: now[0])
    fleet.start()
    fleet.add_asset("fan-1")
    fleet.add_asset("fan-2")
    stale = [Alert(i, "fan-1", "stale-data", state, "warning", "x", "DE")
             for i, state in enumerate(("raised", "cleared", "raised"))]
    excess = Alert(7, "fan-1", "excess-response", "raised", "alarm", "x", "DE")
    for alert in (stale[0], excess, stale[1], stale[2]):
        assert not fleet.route(alert)           # a standby holds
    assert fleet.pending_count() == 4
    fleet._assets["fan-1"].had_owner = True      # as if its owner's token went: it claims
    assert fleet.poll() == [] and fleet.role("fan-1") != OWNER
    now[0] += 0.2
    assert fleet.poll() == [stale[0], excess, stale[1], stale[2]] and fleet.role("fan-1") == OWNER
    # fan-2: another monitor published a stale-data raise this one has not judged yet ...
    raised = Alert(1, "fan-2", "stale-data", "raised", "warning", "x", "DE")
    fleet._events.put(("alert", json.dumps(dict(raised.to_dict(), monitor_id="m-b")).encode()))
    fleet.poll()
    now[0] += WALL_CLOCK_SEEN_KEEP_S + 0.1
    fleet.poll()
    # ... a raise of its own later than the same silence's judgment is another transition: held
    assert not fleet.route(raised) and fleet.pending_count() == 1 and fleet.counters.matched == 0
    fleet.close()


def test_a_transition_has_one_identity_on_monitors_that_learned_different_clock_shifts():
    """Review defect 2: speed and vibration from gateways whose clocks differ by 5 s; two monitors
    receive the vibration 10 ms and 60 ms after its measurement, so they learn shifts 50 ms apart
    and stamp the same excess-response transitions 50 ms apart on the timeline. The identity is
    the triggering sample's own stream and timestamp: the same on both."""
    config = MonitorConfig().with_overrides(rules=RULES)
    rmap = fleet_map("fan-1")
    predicted = predicted_1x_m_s2(config, rmap, "DE-accel", SPEED_RPM)
    t0, period = 1_700_000_000_000_000_000, 100_000_000
    samples, rx = [], {10: [], 60: []}
    for c in range(100):    # 10 s: the shift is learned in 1 s; the rule clock, pushed ahead meanwhile, passed at 5.3 s
        t = t0 + c * period
        high = (c // 3) % 2 == 1
        samples += [("blower/fan-1/speed", {"timestamp_ns": t, "speed_rpm": SPEED_RPM}),
                    ("blower/fan-1/accel/DE-accel", {"timestamp_ns": t + 5_000_000_000, "kind": "1x-peak",
                                                     "amplitude_m_s2": predicted * (1.6 if high else 1.0)})]
        for latency_ms, times in rx.items():
            times += [t + 10_000_000, t + latency_ms * 1_000_000]
    runs = [[a for a in alerts_for(config, {"fan-1": rmap}, samples, receive_ns=times) if a.rule == "excess-response"]
            for times in rx.values()]
    late = [(a.timestamp_ns, b.timestamp_ns) for a, b in zip(*runs) if a.timestamp_ns != b.timestamp_ns]
    assert len(runs[0]) == len(runs[1]) >= 10 and late     # the timeline stamps differ ...
    assert {b - a for a, b in late} == {50_000_000}
    assert [transition_key(a) for a in runs[0]] == [transition_key(b) for b in runs[1]]    # ... the identity not
    assert runs[0][-1].trigger_stream == "accel/DE-accel/1x-peak"


def test_an_alert_that_overtakes_the_first_owner_status_is_no_gap(endpoint, zenoh_session_factory):
    """An alert and a status are two key expressions, not ordered against each other: the owner's
    alert can reach the standby before the status that does not count it yet. The restarted owner
    of the kill -9 test reported one unseen alert for ever from that (CI, once)."""
    from monitor.events import Alert
    from monitor.fleet import Fleet

    fleet = Fleet(zenoh_session_factory(listen=[endpoint]), "site", "m-s", standby=True, claim_settle_s=0.1)
    fleet.start()
    fleet.add_asset("fan-1")

    def put(kind, obj):
        fleet._events.put((kind, json.dumps(obj).encode()))
        fleet.poll()
    put("alert", dict(Alert(3, "fan-1", "excess-response", "raised", "alarm", "x", "DE").to_dict(), monitor_id="m-b"))
    for timeline_ns, published in ((100, 5), (110, 6), (120, 6)):   # the first does not count it yet
        put("status", {"asset": "fan-1", "role": "owner", "monitor_id": "m-b", "timeline_ns": timeline_ns,
                       "alerts_published": published})
    assert fleet.unseen_count() == 0


def test_a_blind_standby_reports_the_gap_and_drops_at_takeover_what_the_owner_passed(endpoint, zenoh_session_factory):
    """Review defect 6: a standby that receives the owner's statuses but not its alerts holds every
    transition. The owner's status counts what it published: the standby reports the gap
    (``unseen``); at a takeover it drops what the owner's last timeline passed (the owner had
    published it: a republication would be a duplicate), not only what the one before passed."""
    from monitor.events import Alert
    from monitor.fleet import OWNER, Fleet

    now = [100.0]
    fleet = Fleet(zenoh_session_factory(listen=[endpoint]), "site", "m-s", standby=True, claim_settle_s=0.1,
                  clock=lambda: now[0])
    fleet.start()
    fleet.add_asset("fan-1")

    def status(timeline_ns, published):
        fleet._events.put(("status", json.dumps({"asset": "fan-1", "role": "owner", "monitor_id": "m-b",
                                                 "timeline_ns": timeline_ns, "alerts_published": published}).encode()))
        fleet.poll()
    held = [Alert(t, "fan-1", "excess-response", "raised", "alarm", "x", "DE") for t in (50, 125, 150)]
    status(100, 5)                       # its first status: 5 published before this standby listened
    status(100, 5)                       # the second (the baseline is the larger gap of the first two)
    for alert in held:
        assert not fleet.route(alert)
    fleet._events.put(("alert", json.dumps(dict(Alert(3, "fan-1", "excess-response", "cleared", "info", "x",
                                                      "NDE").to_dict(), monitor_id="m-b")).encode()))
    status(120, 8)                       # 3 more published, 1 received; the timeline before (100) passed 50
    status(130, 8)
    assert fleet.unseen_count() == 2 and fleet.pending_count() == 2
    fleet._assets["fan-1"].had_owner = True      # as if its owner's token went: it claims
    fleet.poll()
    now[0] += 0.2
    assert fleet.poll() == [held[2]] and fleet.role("fan-1") == OWNER    # 125 <= 130: the owner passed it
    fleet.close()


def test_ownership_and_matching_work_across_a_chain_of_routers(zenoh_session_factory):
    """Review defect 3 (the topology part): the owner behind one router, its standby behind a
    second router chained to the first. The standby sees the owner's token in its start-up snapshot
    and the owner's alert (matched, not held); when the owner's session ends it takes over within
    2 s and publishes only what the owner never did."""
    from monitor.events import Alert
    from monitor.fleet import OWNER, STANDBY, Fleet
    from monitor.zenoh_session import alert_publisher_options

    near, far = (f"tcp/127.0.0.1:{free_port()}" for _ in range(2))
    zenoh_session_factory(mode="router", listen=[near])
    zenoh_session_factory(mode="router", listen=[far], connect=[near])
    owner_session = zenoh_session_factory(mode="client", connect=[near])
    owner = Fleet(owner_session, "site", "m-b", claim_settle_s=0.2)
    owner.start()
    owner.add_asset("fan-1")
    assert _poll_until([owner], lambda: owner.role("fan-1") == OWNER, 5.0)
    far_session = zenoh_session_factory(mode="client", connect=[far])
    # the routers are linked once the far side's query sees the owner's token (bounded)
    assert wait_until(lambda: any(r.ok is not None for r in far_session.liveliness().get(
        "site/*/monitor/owner/**", timeout=1.0)), 10.0, 0.1)
    standby = Fleet(far_session, "site", "m-s", standby=True, claim_settle_s=0.2)
    standby.start()
    standby.add_asset("fan-1")
    assert standby.role("fan-1") == STANDBY and standby.owner_of("fan-1") == "m-b"
    first, second = (Alert(t, "fan-1", "excess-response", "raised", "alarm", "x", "DE") for t in (5, 9))
    assert not standby.route(first)
    pub = owner_session.declare_publisher("site/fan-1/alert", **alert_publisher_options())
    assert wait_for_matching([pub], 10.0)
    pub.put(json.dumps(first.to_dict()).encode())
    assert _poll_until([standby], lambda: standby.pending_count() == 0 and standby.counters.matched == 1, 5.0)
    assert not standby.route(second)
    pub.undeclare()
    gone_ns = time.monotonic_ns()
    owner.close()
    owner_session.close()
    published = []
    assert _poll_until([], lambda: published.extend(standby.poll()) or standby.role("fan-1") == OWNER, 5.0)
    assert (time.monotonic_ns() - gone_ns) < 2e9 and published == [second]
    standby.close()


# -- the fleet scenario ------------------------------------------------------------------------------
N_ASSETS = 100
ASSETS = [f"fan-{i:03d}" for i in range(N_ASSETS)]
SPEED_RPM = 3000.0
#: excess-response without delay (every excursion is one raised/cleared pair); stale-data far beyond
#: the run (it is judged on each monitor's own clock, which an offline replay does not have)
RULES = {"excess_response": {"delay_s": 0.0}, "stale_data": {"speed_timeout_s": 120.0, "vibration_timeout_s": 120.0}}
SETS = ["--set", "rules.excess_response.delay_s=0", "--set", "rules.stale_data.speed_timeout_s=120",
        "--set", "rules.stale_data.vibration_timeout_s=120"]
CYCLE_S = 0.2          # the gateway's cycle: one speed and one 1X sample per asset (1 000 samples/s)
TAIL_CYCLES = 5        # cycles the gateway sends after the test says stop
MAX_CYCLES = 300       # bound of the stream (60 s)
CONTESTED = "fan-099"  # the asset of B a second owner token (of an older claim) contests
STARTUP_S = 40.0       # bound of a process start on a loaded machine

GATEWAY = textwrap.dedent(r"""
    import json, os, sys, time
    from monitor.zenoh_session import SessionSettings, open_session, sample_publisher_options, wait_for_matching
    spec = json.loads(sys.stdin.read())
    with open_session(SessionSettings(connect=tuple(spec["connect"])), connect_wait_s=120.0) as session:
        pubs = {}
        for a in spec["assets"]:
            for key in (f"blower/{a}/speed", f"blower/{a}/accel/DE-accel"):
                pubs[key] = session.declare_publisher(key, **sample_publisher_options())
        deadline = time.monotonic() + 120.0
        while not os.path.exists(spec["go_file"]) and time.monotonic() < deadline:
            time.sleep(0.02)
        if not wait_for_matching(pubs.values(), 10.0):
            sys.exit(3)
        print("started", flush=True)
        sent, start = [], time.monotonic()
        tail = None
        for c in range(spec["max_cycles"]):
            if tail is None and os.path.exists(spec["stop_file"]):
                tail = c + spec["tail_cycles"]
            if c == tail:
                break
            t = time.time_ns()             # a gateway stamps its samples when it measures them
            for i, a in enumerate(spec["assets"]):
                high = ((c + i) // 3) % 2 == 1
                for key, payload in ((f"blower/{a}/speed", {"timestamp_ns": t, "speed_rpm": spec["speed_rpm"]}),
                                     (f"blower/{a}/accel/DE-accel",
                                      {"timestamp_ns": t, "kind": "1x-peak",
                                       "amplitude_m_s2": spec["predicted"] * (1.6 if high else 1.0)})):
                    pubs[key].put(json.dumps(payload).encode())
                    sent.append((key, payload))
            time.sleep(max(0.0, start + (c + 1) * spec["cycle_s"] - time.monotonic()))
        time.sleep(0.3)
    with open(spec["out"], "w") as f:
        json.dump(sent, f)
    print("done", len(sent), flush=True)
""")


def fleet_maps(tmp_path, assets=ASSETS) -> tuple[dict, dict]:
    """``({asset: ResponseMap}, {asset: its .npz file})``."""
    maps = {a: fleet_map(a) for a in assets}
    return maps, {a: m.save(tmp_path / f"{a}.npz") for a, m in maps.items()}


def _monitor_argv(endpoint, map_paths, log_dir, monitor_id, *extra):
    maps = [x for p in map_paths for x in ("--map", str(p))]
    return [script("blower-monitor"), "run", "--connect", endpoint, *maps, "--log-dir", str(log_dir), "--no-rerun",
            "--status-period", "0.5", "--monitor-id", monitor_id, "--log-level", "warning", *SETS, *extra]


class Watch:
    """The test's own Zenoh session: liveliness tokens (with history) and alerts, time-stamped."""

    def __init__(self, session):
        import zenoh

        self.tokens: dict[str, bool] = {}
        self.token_events: list[tuple[int, str, bool]] = []
        self.alerts: queue.SimpleQueue = queue.SimpleQueue()

        def on_token(s):
            alive = s.kind == zenoh.SampleKind.PUT
            self.token_events.append((time.time_ns(), str(s.key_expr), alive))
            self.tokens[str(s.key_expr)] = alive

        self.session = session
        self._subs = [session.liveliness().declare_subscriber("blower/*/monitor/**", on_token, history=True),
                      session.declare_subscriber("blower/*/alert", lambda s: self.alerts.put(
                          (time.time_ns(), json.loads(s.payload.to_bytes()))))]

    def holders(self, role: str, monitor_id: str) -> set:
        """Assets whose ``role`` token of ``monitor_id`` is alive."""
        out = set()
        for key, alive in list(self.tokens.items()):
            parts = key.split("/")
            if alive and parts[3] == role and parts[4] == monitor_id:
                out.add(parts[1])
        return out

    def drained_alerts(self) -> list:
        return [self.alerts.get_nowait() for _ in range(self.alerts.qsize())]


@contextmanager
def running_router(tmp_path):
    """``python -m monitor.router`` on a free port: ``(endpoint, ready)``, ``ready()`` waits (bounded)
    until it listens."""
    port = free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    log_path = tmp_path / "router.log"
    proc = start_router(port, log_path)

    def ready():
        assert wait_until(lambda: "router ready" in log_path.read_text() or proc.poll() is not None, STARTUP_S, 0.05)
        assert proc.poll() is None, log_path.read_text()[-2000:]
    try:
        yield endpoint, ready
    finally:
        _stop(proc)


def _logged(log_dir) -> tuple[list[dict], list[dict]]:
    """A monitor's MCAP files, read once: ``(alert records, monitor status records)``; an alert
    record's ``published`` says whether it went on Zenoh."""
    alerts, status = [], []
    for path in sorted(log_dir.glob("*.mcap")):
        read = read_log(path)
        alerts += [m.data for m in read.topic(TOPIC_ALERT)]
        status += [m.data for m in read.topic(TOPIC_STATUS) if m.data.get("asset") == "_monitor"]
    return alerts, status


def test_kill_9_of_an_owner_fails_over_to_the_standby_without_a_lost_or_doubled_alert(tmp_path, zenoh_session_factory):
    """Two owners split 100 assets, one standby evaluates all of them. Mid-stream (1) owner A is
    killed with SIGKILL and restarted; (2) while it restarts, a second owner token of an older
    claim (the test's session declares it) contests one of B's assets: B yields to standby and holds what
    it computes; when that token goes, one monitor reclaims it and publishes what it held. Within
    2 s of A's token loss the standby owns A's assets; the alerts the whole run put on Zenoh equal
    an offline replay of the samples the gateway sent, none twice, none missing (the logs agree); the restarted A rejoins as standby and publishes nothing."""
    config = MonitorConfig().with_overrides(rules=RULES)
    maps, map_paths = fleet_maps(tmp_path)
    predicted = predicted_1x_m_s2(config, maps[ASSETS[0]], "DE-accel", SPEED_RPM)
    assert predicted > config.rules.excess_response.min_predicted_m_s2   # the ratio is judged
    half_a, half_b = ASSETS[:50], ASSETS[50:]
    maps_a, maps_b = [map_paths[a] for a in half_a], [map_paths[a] for a in half_b]
    logs = {name: tmp_path / name for name in ("a", "b", "s", "a2")}
    procs = {}
    out_path, go_file, stop_file = tmp_path / "sent.json", tmp_path / "go", tmp_path / "stop"
    # everything starts at once (a client retries until the router is up): the imports overlap
    with running_router(tmp_path) as (endpoint, router_ready), ExitStack() as stack:
        procs["a"] = spawn(_monitor_argv(endpoint, maps_a, logs["a"], "m-a", "--assets", "fan-0[0-4]?"),
                            tmp_path / "a.log")
        procs["b"] = spawn(_monitor_argv(endpoint, maps_b, logs["b"], "m-b", "--assets", "fan-0[5-9]?"),
                            tmp_path / "b.log")
        procs["s"] = spawn(_monitor_argv(endpoint, map_paths.values(), logs["s"], "m-s", "--standby"),
                            tmp_path / "s.log")
        for name in ("a", "b", "s"):
            stack.callback(_stop, procs[name])
        # its stderr to a file: a pipe nobody reads during the run could fill (zenoh logging) and block it
        gateway_err = stack.enter_context(open(tmp_path / "gateway.err", "w"))
        gateway = subprocess.Popen([sys.executable, "-c", GATEWAY], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                   stderr=gateway_err, text=True, cwd=REPO)
        gateway.stdin.write(json.dumps({"connect": [endpoint], "assets": ASSETS, "max_cycles": MAX_CYCLES,
                                        "tail_cycles": TAIL_CYCLES, "go_file": str(go_file),
                                        "stop_file": str(stop_file), "cycle_s": CYCLE_S, "speed_rpm": SPEED_RPM,
                                        "predicted": predicted, "out": str(out_path)}))
        gateway.stdin.close()
        stack.callback(lambda: gateway.poll() is None and gateway.kill())
        router_ready()
        watch = Watch(zenoh_session_factory(connect=[endpoint], mode="client"))
        assert wait_until(lambda: watch.holders("owner", "m-a") == set(half_a) and watch.holders("owner", "m-b")
                          == set(half_b) and watch.holders("standby", "m-s") == set(ASSETS), STARTUP_S, 0.05), \
            (tmp_path / "s.log").read_text()[-2000:]
        # the owners may still be claiming (0.5 s): what they compute meanwhile they publish at the end of it
        go_file.touch()
        assert gateway.stdout.readline().strip() == "started", (tmp_path / "gateway.err").read_text()[-2000:]
        time.sleep(1.0)
        # (1) kill -9 of owner A, and its restart
        killed_ns = time.time_ns()
        procs["a"].send_signal(signal.SIGKILL)
        procs["a"].wait(timeout=10)
        assert wait_until(lambda: set(half_a) <= watch.holders("owner", "m-s"), 5.0, 0.02)
        # restarted with its id once its tokens are gone (a live token with its id: exit 2)
        assert not watch.holders("owner", "m-a")
        procs["a2"] = spawn(_monitor_argv(endpoint, maps_a, logs["a2"], "m-a", "--assets", "fan-0[0-4]?"),
                             tmp_path / "a2.log")
        stack.callback(_stop, procs["a2"])
        # (2) while A restarts: two owners of CONTESTED, the older claim keeps it
        # an owner token of an older claim (epoch 1 ns: the other side of a healed partition)
        intruder = watch.session.liveliness().declare_token(f"blower/{CONTESTED}/monitor/owner/m-0/1")
        assert wait_until(lambda: CONTESTED in watch.holders("standby", "m-b"), 2.0, 0.01)
        yielded_ns = time.time_ns()
        time.sleep(1.0)          # transitions of CONTESTED that B computes and holds (one every 0.6 s)
        intruder.undeclare()
        undeclared_ns = time.time_ns()

        # B (standby now) and S may both claim: whoever claims first owns it (the other finds it
        # owned and stays standby, or yields to the older claim); exactly one owner
        def one_owner():
            owners = [m for m in ("m-b", "m-s") if CONTESTED in watch.holders("owner", m)]
            return owners if len(owners) == 1 and CONTESTED in watch.holders(
                "standby", {"m-b": "m-s", "m-s": "m-b"}[owners[0]]) else None
        assert wait_until(one_owner, 10.0, 0.01)    # (correctness, not speed: the 2 s is A's takeover's)
        time.sleep(0.6)          # the claim settles (0.5 s) before anyone may publish
        reclaimer, = one_owner()
        reclaimed_ns = time.time_ns()
        assert wait_until(lambda: watch.holders("standby", "m-a") == set(half_a), STARTUP_S, 0.05), \
            (tmp_path / "a2.log").read_text()[-2000:]
        rejoined_ns = time.time_ns()
        stop_file.touch()        # the gateway sends TAIL_CYCLES more cycles: A2 evaluates them as standby
        gateway.wait(timeout=60)
        out, err = gateway.stdout.read(), (tmp_path / "gateway.err").read_text()
        assert gateway.returncode == 0 and out.startswith("done"), err[-2000:]
        time.sleep(0.5)    # the last alerts reach the watch
        # A2 first: its last status is the standby's (when S stops, A2 would take its assets over)
        assert _stop(procs["a2"]) == 0, (tmp_path / "a2.log").read_text()[-2000:]
        for name in ("b", "s"):
            procs[name].send_signal(signal.SIGTERM)
        for name in ("b", "s"):
            assert procs[name].wait(timeout=30) == 0, (tmp_path / f"{name}.log").read_text()[-2000:]
        live = watch.drained_alerts()
        token_events = list(watch.token_events)

    # -- takeover: A's tokens vanish, the standby's owner tokens for A's assets follow within 2 s
    def owner_of(key):      # blower/ASSET/monitor/owner/ID/EPOCH -> ID
        parts = key.split("/")
        return parts[4] if parts[3] == "owner" else None
    lost_ns = min(t for t, key, alive in token_events if not alive and owner_of(key) == "m-a" and t >= killed_ns)
    owned_ns = max(t for t, key, alive in token_events if alive and owner_of(key) == "m-s"
                   and key.split("/")[1] in half_a)
    first_ns = min(t for t, a in live if a["monitor_id"] == "m-s" and a["asset"] in half_a)
    print(f"\nfailover: SIGKILL -> token loss {(lost_ns - killed_ns) / 1e6:.0f} ms; token loss -> standby owns all 50 "
          f"{(owned_ns - lost_ns) / 1e6:.0f} ms; token loss -> its first alert on them {(first_ns - lost_ns) / 1e6:.0f} ms")
    assert owned_ns - lost_ns < 2e9 and first_ns - lost_ns < 2e9

    # -- the alerts of the run: every one published once, together exactly the offline replay's
    sent = [tuple(m) for m in json.load(open(out_path))]
    expected = Counter(transition_key(a) for a in alerts_for(config, maps, sent))
    assert len(expected) > 500 and set(expected.values()) == {1}
    live_keys = Counter(transition_key(a) for _, a in live)
    records = {name: _logged(logs[name]) for name in logs}
    evaluated = {name: alerts for name, (alerts, _) in records.items()}
    logged = {name: [a for a in alerts if a["published"]] for name, alerts in evaluated.items()}
    assert max(live_keys.values()) == 1, "an alert was published twice"
    # what went on Zenoh alone is the fleet's output: a record the killed A logged as published may
    # have died in its send queue, so the logs cannot stand in for a live alert the standby owed
    live_set = set(live_keys)
    if live_set != set(expected):      # what, and around which event, for the one reading the failure
        (tmp_path / "diff.json").write_text(json.dumps({
            "missing": sorted(map(str, set(expected) - live_set)), "extra": sorted(map(str, live_set - set(expected))),
            "killed_ns": killed_ns, "yielded_ns": yielded_ns, "undeclared_ns": undeclared_ns,
            "reclaimed_ns": reclaimed_ns, "rejoined_ns": rejoined_ns}, indent=1))
    assert live_set == set(expected), (f"missing {len(set(expected) - live_set)}, extra {len(live_set - set(expected))}: "
                                       f"{sorted(map(str, set(expected) ^ live_set))[:3]}; all in {tmp_path / 'diff.json'}")
    # the logs, a separate check: what each monitor logged as published is of the run, and the
    # monitors that stopped cleanly logged exactly what they put on Zenoh
    assert {transition_key(a) for recs in logged.values() for a in recs} <= set(expected)
    for name, mid in (("b", "m-b"), ("s", "m-s")):
        assert Counter(transition_key(a) for a in logged[name]) == Counter(
            transition_key(a) for _, a in live if a["monitor_id"] == mid), f"{name}'s log is not what it published"
    # who published what: A its half until the kill, B its half, S A's half after it; A restarted: nothing
    by_monitor = Counter(a["monitor_id"] for _, a in live)
    assert {a["asset"] for _, a in live if a["monitor_id"] == "m-b"} <= set(half_b)
    assert {a["asset"] for _, a in live if a["monitor_id"] == "m-s"} <= {*half_a, CONTESTED}
    assert all(t < rejoined_ns for t, a in live if a["monitor_id"] == "m-a")
    # the contested asset: nobody published it while the older claim owned it (the intruder published
    # nothing); what was computed meanwhile came at the reclaim, from the reclaimer only
    contested = [(t, a) for t, a in live if a["asset"] == CONTESTED]
    held = [(t, a) for t, a in contested if yielded_ns < a["timestamp_ns"] < undeclared_ns]
    assert held and all(t > undeclared_ns + 0.4e9 and a["monitor_id"] == reclaimer for t, a in held)
    assert {a["monitor_id"] for t, a in contested if t > reclaimed_ns} <= {reclaimer}
    print(f"contested {CONTESTED}: {len(held)} transitions held while m-0 owned it, published by {reclaimer}")
    assert logged["a2"] == [] and len(evaluated["a2"]) > 0    # it evaluated, as standby
    # the standby's log holds everything it evaluated, once: all of the run's transitions
    assert Counter(transition_key(a) for a in evaluated["s"]) == expected
    status = records["a2"][1][-1]      # the restarted A's last monitor status
    assert status["monitor_id"] == "m-a" and set(status["roles"].values()) == {"standby"}
    assert set(status["owners"].values()) == {"m-s"}
    assert status["fleet"]["unseen"] == 0       # it received every alert S's statuses counted
    print(f"failover: {sum(expected.values())} transitions in the run; published by m-a {by_monitor['m-a']}, "
          f"m-b {by_monitor['m-b']}, m-s {by_monitor['m-s']}; the killed A's log kept {len(logged['a'])}")
