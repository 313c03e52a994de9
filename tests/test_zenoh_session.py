"""The shared Zenoh session helper: flags, config, and real loopback delivery."""

from __future__ import annotations

import argparse
import json
import logging
import queue
import threading
import time

import pytest

from monitor.zenoh_session import (DEFAULT_ENDPOINT, LinkWatch, SessionSettings, ZenohConnectError,
                                   ZenohSettingsError, add_session_args, build_config, check_locator, open_session,
                                   sample_publisher_options, settings_from_args, wait_for_matching)

from conftest import wait_until


def _parse(argv, file_table=None, role="listen"):
    p = argparse.ArgumentParser()
    add_session_args(p, config_help="config file")
    return settings_from_args(p.parse_args(argv), role=role, file_table=file_table)


def test_defaults_are_peer_with_scouting_off_and_role_endpoint():
    conf = build_config(SessionSettings(role="listen"))
    assert json.loads(conf.get_json("mode")) == "peer"
    assert json.loads(conf.get_json("scouting/multicast/enabled")) is False
    assert json.loads(conf.get_json("listen/endpoints")) == [DEFAULT_ENDPOINT]
    assert json.loads(conf.get_json("connect/endpoints")) == []
    conf = build_config(SessionSettings(role="connect"))
    assert json.loads(conf.get_json("connect/endpoints")) == [DEFAULT_ENDPOINT]
    assert json.loads(conf.get_json("listen/endpoints")) == []


def test_flags_repeat_and_override_the_file_table():
    s = _parse(["--connect", "tcp/127.0.0.1:1", "--connect", "tcp/127.0.0.1:2", "--mode", "client"],
               file_table={"mode": "peer", "connect": ["tcp/127.0.0.1:9"], "listen": ["tcp/127.0.0.1:8"]})
    assert s.mode == "client"
    assert s.connect == ("tcp/127.0.0.1:1", "tcp/127.0.0.1:2")
    assert s.listen == ("tcp/127.0.0.1:8",)          # not given as a flag: taken from the file
    conf = build_config(s)
    assert json.loads(conf.get_json("connect/endpoints")) == ["tcp/127.0.0.1:1", "tcp/127.0.0.1:2"]
    # explicit endpoints: the role's default endpoint is not added
    assert s.endpoints() == (("tcp/127.0.0.1:1", "tcp/127.0.0.1:2"), ("tcp/127.0.0.1:8",))


def test_bad_settings_are_refused_with_the_value(capsys):
    with pytest.raises(SystemExit) as exc:         # while parsing: argparse's usage error, exit 2
        _parse(["--connect", "127.0.0.1:7447"])
    assert exc.value.code == 2
    assert "--connect" in capsys.readouterr().err
    with pytest.raises(ValueError, match=r"unknown key\(s\) \['modes'\]"):
        _parse([], file_table={"modes": "peer"})
    with pytest.raises(ValueError, match="'bridge' is not one of"):
        _parse([], file_table={"mode": "bridge"})
    with pytest.raises(ZenohSettingsError, match="connect 'tcp/127.0.0.1': .*no port"):
        _parse([], file_table={"connect": ["tcp/127.0.0.1"]})


BAD_LOCATORS = [
    ("127.0.0.1:7447", "no protocol"), ("tcp/127.0.0.1", "no port"), ("tcp/127.0.0.1:0", "not 1..65535"),
    ("tcp/127.0.0.1:65536", "not 1..65535"), ("tcp/127.0.0.1:http", "not 1..65535"),
    ("tpc/127.0.0.1:7447", "unknown protocol 'tpc'"), ("tcp/:7447", "no host"), ("tcp/::1:7447", "brackets"),
    ("unixsock-stream/", "no socket path"), ("", "empty"),
]


@pytest.mark.parametrize("value, why", BAD_LOCATORS)
def test_every_bad_locator_is_refused_naming_flag_value_and_example(value, why):
    with pytest.raises(ZenohSettingsError) as exc:
        SessionSettings(connect=(value,))
    text = str(exc.value)
    assert text.startswith(f"--connect {value!r}:") and why in text and f"e.g. --connect {DEFAULT_ENDPOINT}" in text
    assert "\n" not in text


@pytest.mark.parametrize("value", ["tcp/127.0.0.1:7447", "udp/10.0.0.5:7447", "tls/router.plant:7447",
                                   "quic/[::1]:7447", "ws/localhost:8000", "unixsock-stream//tmp/zenoh.sock",
                                   "tcp/127.0.0.1:7447?iface=lo", "tcp/127.0.0.1:65535"])
def test_good_locators_pass(value):
    assert SessionSettings(connect=(value,)).connect == (value,)
    assert check_locator("--listen", "tcp/127.0.0.1:0", listen=True)      # listen: 0 is any free port


def _conf(settings):
    conf = build_config(settings)
    return {k: json.loads(conf.get_json(k)) for k in ("mode", "connect/endpoints", "listen/endpoints",
                                                         "scouting/multicast/enabled")}


def test_a_process_that_only_connects_is_a_client_one_that_listens_a_peer():
    """Behind a router, peers with listen=[] get nothing from each other: --connect alone makes a client."""
    assert _conf(SessionSettings(connect=("tcp/10.0.0.1:7447",)))["mode"] == "client"
    assert _conf(SessionSettings(role="connect"))["mode"] == "client"      # default endpoint, connect role
    assert _conf(SessionSettings(role="listen"))["mode"] == "peer"         # the demo's hub
    assert _conf(SessionSettings(connect=("tcp/10.0.0.1:7447",), listen=("tcp/127.0.0.1:7448",)))["mode"] == "peer"
    assert _conf(SessionSettings(mode="peer", connect=("tcp/10.0.0.1:7447",)))["mode"] == "peer"  # asked for
    assert _parse(["--connect", "tcp/10.0.0.1:7447"]).mode is None          # not given: decided later


def test_a_zenoh_config_file_is_used_as_given_and_flags_override_only_what_they_name(tmp_path):
    f = tmp_path / "plant.json5"
    f.write_text('{ mode: "peer", scouting: { multicast: { enabled: true } },\n'
                 '  connect: { endpoints: ["tcp/10.0.0.1:7447"] }, listen: { endpoints: ["tcp/127.0.0.1:17447"] } }')
    as_given = _conf(_parse(["--zenoh-config", str(f)]))
    assert as_given == {"mode": "peer", "connect/endpoints": ["tcp/10.0.0.1:7447"],
                        "listen/endpoints": ["tcp/127.0.0.1:17447"], "scouting/multicast/enabled": True}
    flagged = _conf(_parse(["--zenoh-config", str(f), "--connect", "tcp/10.0.0.2:7447"]))
    assert flagged == dict(as_given, **{"connect/endpoints": ["tcp/10.0.0.2:7447"]})
    assert _conf(_parse(["--zenoh-config", str(f), "--mode", "client"]))["mode"] == "client"


@pytest.mark.parametrize("content, why", [(None, "no such file"), ("{ mode: 'peer', connect: [", "not a valid"),
                                          ("{ mode: 'bogus' }", "not a valid")])
def test_a_missing_or_broken_zenoh_config_is_one_named_usage_error(tmp_path, capsys, content, why):
    f = tmp_path / "z.json5"
    if content is not None:
        f.write_text(content)
    with pytest.raises(SystemExit) as exc:
        _parse(["--zenoh-config", str(f)])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert "--zenoh-config" in err and str(f) in err and why in err and ".rs:" not in err
    with pytest.raises(ZenohSettingsError, match=why):
        _parse([], file_table={"zenoh_config": str(f)})


def test_a_client_with_nothing_to_connect_to_warns_and_gives_up_in_bounded_time(endpoint, caplog):
    t0 = time.monotonic()
    with caplog.at_level(logging.WARNING, logger="monitor.zenoh_session"):
        with pytest.raises(ZenohConnectError, match=f"nothing answered at {endpoint}"):
            open_session(SessionSettings(connect=(endpoint,)), connect_wait_s=1.5)   # > one retry: warned
    assert time.monotonic() - t0 < 7.0
    assert any(endpoint in r.getMessage() and r.levelno == logging.WARNING for r in caplog.records)


def test_a_client_started_before_its_router_connects_when_the_router_comes(endpoint, zenoh_session_factory):
    router = []
    timer = threading.Timer(1.5, lambda: router.append(zenoh_session_factory(mode="router", listen=[endpoint])))
    timer.start()
    try:
        with open_session(SessionSettings(connect=(endpoint,)), connect_wait_s=15.0) as client:
            assert list(client.info.routers_zid())
    finally:
        timer.join()


def test_a_peer_whose_connect_endpoint_is_silent_warns_and_reports_it(endpoint, zenoh_session_factory, caplog):
    with caplog.at_level(logging.WARNING, logger="monitor.zenoh_session"):
        with open_session(SessionSettings(mode="peer", connect=(endpoint,))) as peer:
            assert any(f"not connected to {endpoint}" in r.getMessage() for r in caplog.records)
            watch = LinkWatch(peer, [endpoint], "peer")
            assert watch.check()["connect"] == {endpoint: False}
            zenoh_session_factory(listen=[endpoint])            # now something listens there
            assert wait_until(lambda: watch.check()["connected"], 10.0, 0.1)


def test_wait_for_matching_is_bounded_without_subscriber(zenoh_session_factory, endpoint):
    s = zenoh_session_factory(listen=[endpoint])
    pub = s.declare_publisher("t/nobody", **sample_publisher_options())
    assert wait_for_matching(pub, 0.2) is False


def test_in_process_peers_deliver_after_matching(zenoh_session_factory, endpoint):
    sub_session = zenoh_session_factory(listen=[endpoint])
    pub_session = zenoh_session_factory(connect=[endpoint])
    got = queue.Queue()
    sub_session.declare_subscriber("t/**", lambda sample: got.put(sample.payload.to_bytes()))
    pub = pub_session.declare_publisher("t/x", **sample_publisher_options())
    assert wait_for_matching(pub, 10.0)
    for i in range(100):
        pub.put(str(i).encode())
    received = [got.get(timeout=5.0) for _ in range(100)]
    assert received == [str(i).encode() for i in range(100)]


def test_publisher_process_delivers_everything_with_block(zenoh_session_factory, endpoint, publisher):
    """A burst of 5000 puts from another process, no pacing: BLOCK loses nothing."""
    s = zenoh_session_factory(listen=[endpoint])
    got = queue.SimpleQueue()
    s.declare_subscriber("plant/**", lambda sample: got.put(sample.payload.to_bytes()))
    n = 5000
    publisher([("plant/a/speed", {"i": i}) for i in range(n)], connect=[endpoint])
    received = []
    while len(received) < n:
        received.append(json.loads(got.get(timeout=5.0))["i"])
    assert received == list(range(n))


def test_a_client_given_several_endpoints_uses_one_that_answers(zenoh_session_factory):
    from conftest import free_port

    silent, router = f"tcp/127.0.0.1:{free_port()}", f"tcp/127.0.0.1:{free_port()}"
    zenoh_session_factory(mode="router", listen=[router])
    with open_session(SessionSettings(connect=(silent, router)), connect_wait_s=5.0) as client:
        state = LinkWatch(client, [silent, router], "client").check()
    assert state["connect"] == {silent: False, router: True} and state["connected"] is True


def test_a_taken_listen_endpoint_is_one_named_runtime_error(endpoint, zenoh_session_factory):
    zenoh_session_factory(listen=[endpoint])
    with pytest.raises(ZenohConnectError) as exc:
        open_session(SessionSettings(listen=(endpoint,)))
    assert endpoint in str(exc.value) and "\n" not in str(exc.value) and ".rs:" not in str(exc.value)
