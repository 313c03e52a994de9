"""Issue 12: a fleet of monitors over real Zenoh on loopback: ``--assets`` sharding.

Maps are the hand-built modal maps of ``tests/synthetic_maps.py`` (cheap to make for many assets);
Zenoh sessions are real, on 127.0.0.1 with explicit endpoints.
"""

from __future__ import annotations

import time

import numpy as np

from monitor.config import MonitorConfig
from monitor.mcap_log import TOPIC_ACCEL, TOPIC_REJECTED, TOPIC_SPEED, read_log
from monitor.shard import AssetSelection, asset_of_key
from tests.synthetic_maps import graded_gains_m, modal_map
from test_service_e2e import running_monitor

from conftest import run_publisher, wait_until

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


def test_assets_pattern_monitors_its_shard_and_drops_the_others_samples(tmp_path, endpoint):
    maps = {a: (fleet_map(a), "test") for a in ("hall-1-a", "hall-1-b", "hall-2-a")}
    config = MonitorConfig().with_overrides(log_dir=str(tmp_path), assets=["hall-1-*"], zenoh={"listen": [endpoint]},
                                            rerun={"enabled": False})
    t0 = time.time_ns() - 1_000_000_000
    msgs = []
    for i in range(5):
        for asset in ("hall-1-a", "hall-2-a", "hall-1-b", "hall-3-x"):
            msgs.append((f"blower/{asset}/speed", {"timestamp_ns": t0 + i * 1000, "speed_rpm": 3000.0}))
            msgs.append((f"blower/{asset}/accel/DE-accel",
                         {"timestamp_ns": t0 + i * 1000, "amplitude_m_s2": 0.01, "kind": "overall-rms"}))
    with running_monitor(config, maps) as service:
        assert sorted(service.stats.map_hashes) == ["hall-1-a", "hall-1-b"]
        run_publisher(msgs, connect=[endpoint])
        assert wait_until(lambda: service.stats.received >= 20, 15.0)
    stats = service.stats
    assert (stats.received, stats.accepted, stats.other_shard) == (20, 20, 20)
    read = read_log(stats.mcap_paths[0])
    logged = {m.data["asset"] for t in (TOPIC_SPEED, TOPIC_ACCEL) for m in read.topic(t)}
    assert logged == {"hall-1-a", "hall-1-b"} and read.topic(TOPIC_REJECTED) == []
