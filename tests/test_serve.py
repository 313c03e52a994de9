"""The model process: maps served on a queryable, info published, clean exit, bad input."""

from __future__ import annotations

import json
import math
import queue
import signal
import subprocess
import sys
import threading

import numpy as np
import pytest

import model
from model.api684 import required_separation_margin_pct
from model.response_map import ResponseMap
from model.serve import model_info, serve_maps
from monitor.service import fetch_maps

from conftest import REPO, synthetic_map, wait_until

ROTOR = REPO / "model" / "rotors" / "air_blower.toml"


def test_import_model_does_not_import_zenoh():
    code = ("import sys, model, model.serve; [getattr(model, name) for name in model.__all__]; "
            "bad = {'zenoh', 'rerun', 'mcap', 'matplotlib'} & set(sys.modules); print(sorted(bad))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def test_model_info_margins_follow_api684():
    rmap = synthetic_map(criticals_rpm=(2167.0, 7500.0), working_speed_rpm=6000.0)
    info = model_info(rmap)
    assert info["map_hash"] == rmap.content_hash
    assert info["critical_below_operating"] == [True, False]
    expected = [required_separation_margin_pct(a, b) for a, b in zip(rmap.amplification_factors, (True, False))]
    assert info["required_separation_margins_pct"] == pytest.approx(expected)
    json.dumps(info, allow_nan=False)   # strict JSON: NaN AF of a peak beyond the grid becomes null
    assert info["amplification_factors"][1] is None or math.isfinite(info["amplification_factors"][1])


def test_serve_maps_answers_wildcard_and_single_asset_queries(zenoh_session_factory, endpoint):
    maps = {"blower-a": synthetic_map(asset="blower-a"), "blower-b": synthetic_map(asset="blower-b", zeta=(0.1, 0.1))}
    server = zenoh_session_factory(listen=[endpoint])
    client = zenoh_session_factory(connect=[endpoint])
    stop, ready = threading.Event(), threading.Event()
    t = threading.Thread(target=serve_maps, args=(server, maps, "plant"), kwargs={"stop": stop, "ready": ready})
    t.start()
    try:
        assert ready.wait(10)
        got = {}
        assert wait_until(lambda: got.update(fetch_maps(client, "plant")) or len(got) == 2, 10.0, 0.1)
        assert {a: m.content_hash for a, m in got.items()} == {a: m.content_hash for a, m in maps.items()}
        one = fetch_maps(client, "plant", "blower-b")
        assert list(one) == ["blower-b"]
        np.testing.assert_array_equal(one["blower-b"].displacement_m, maps["blower-b"].displacement_m)
        assert fetch_maps(client, "plant", "no-such-asset", timeout_s=0.5) == {}
    finally:
        stop.set()
        t.join(10)


def test_serve_process_serves_the_reference_rotor_and_exits_0_on_sigterm(zenoh_session_factory, endpoint):
    proc = subprocess.Popen([sys.executable, "-m", "model.serve", str(ROTOR), "--listen", endpoint,
                             "--info-period", "0.2", "--prefix", "test"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO)
    try:
        session = zenoh_session_factory(connect=[endpoint])
        infos = queue.SimpleQueue()
        session.declare_subscriber("test/*/model/info", lambda s: infos.put(s.payload.to_bytes()))
        got = {}
        assert wait_until(lambda: got.update(fetch_maps(session, "test")) or bool(got), 30.0, 0.2), \
            "no map served"
        expected = model.compute_response_map(model.load_rotor(ROTOR))
        served = got["air-blower"]
        assert isinstance(served, ResponseMap) and served.content_hash == expected.content_hash
        info = json.loads(infos.get(timeout=10))
        assert info["asset"] == "air-blower" and info["map_hash"] == expected.content_hash
        assert info["critical_speeds_rpm"] == pytest.approx(list(expected.critical_speeds_rpm))
        assert info["sensors"] == list(expected.sensor_names)
        replies = list(session.get("test/air-blower/model/info", timeout=5.0))
        assert json.loads(replies[0].ok.payload.to_bytes())["map_hash"] == expected.content_hash
    finally:
        proc.send_signal(signal.SIGTERM)
        try:
            out, err = proc.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            raise
    assert proc.returncode == 0, err[-2000:]


def test_serve_refuses_a_bad_rotor_file_naming_it(tmp_path):
    bad = tmp_path / "broken.toml"
    bad.write_text("[rotor]\nname = 3\n")
    out = subprocess.run([sys.executable, "-m", "model.serve", str(bad), "--listen", "tcp/127.0.0.1:1"],
                         capture_output=True, text=True, cwd=REPO, timeout=60)
    assert out.returncode == 2
    assert "broken.toml" in out.stderr
