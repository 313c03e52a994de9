"""The shared Zenoh session helper: flags, config, and real loopback delivery."""

from __future__ import annotations

import argparse
import json
import queue

import pytest

from monitor.zenoh_session import (DEFAULT_ENDPOINT, SessionSettings, add_session_args, build_config,
                                   sample_publisher_options, settings_from_args, wait_for_matching)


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


def test_bad_settings_are_refused_with_the_value():
    with pytest.raises(ValueError, match="'127.0.0.1:7447' is not a locator"):
        _parse(["--connect", "127.0.0.1:7447"])
    with pytest.raises(ValueError, match=r"unknown key\(s\) \['modes'\]"):
        _parse([], file_table={"modes": "peer"})
    with pytest.raises(ValueError, match="'bridge' is not one of"):
        _parse([], file_table={"mode": "bridge"})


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
