"""The simulated plant of an anisotropic rotor (a pedestal softer in y than in x): ``blower-replay
simulate`` computes it from the two-plane map, each sensor in its own direction, and the monitor
evaluating its log raises the alerts the scenario was designed to raise (each split critical
passed), nothing else. The factor knobs of ``--truth``, which scale single-plane coefficients,
are refused for such a rotor rather than silently ignored."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

import model
from monitor.mcap_read import recover_log
from replay.simulate import build_scenario
from tests.rotor_helpers import write_rotor
from tests.test_two_plane_map import anisotropic_blower

BIN = Path(sys.executable).parent
ENV = dict(os.environ, PATH=f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}")


def _simulate(*args):
    return subprocess.run([str(BIN / "blower-replay"), "simulate", *map(str, args), "--no-progress"],
                          capture_output=True, text=True, timeout=120, env=ENV, stdin=subprocess.DEVNULL)


def test_an_anisotropic_plant_reads_each_sensor_in_its_direction_and_raises_the_designed_alerts(tmp_path):
    rotor_file = write_rotor(tmp_path, anisotropic_blower(), "aniso.toml")
    log = tmp_path / "plant.mcap"
    run = _simulate(rotor_file, "--scenario", "run-up", "--set", "run_up_s=20", "--set", "steady_s=5", "-o", log)
    assert run.returncode == 0, run.stderr
    rmap = model.compute_response_map(model.load_rotor(rotor_file, two_plane=True))
    assert rmap.critical_speeds_rpm.size == 4                      # two split pairs below 6000 rpm
    # the plant is the map: at the steady 6000 rpm the 90 deg accelerometer reads its own prediction,
    # 2.7 x the 0 deg one's (README "Two-plane reference model"), within the plant's 2 % noise
    messages = recover_log(log).messages
    steady = {}
    for topic, sample in zip(messages.topics, messages.data):
        if topic.endswith("/accel"):
            steady.setdefault(sample["sensor"], []).append(sample["amplitude_m_s2"])
    ratio_read = np.median(steady["DE-accel-y"][-40:]) / np.median(steady["DE-accel"][-40:])
    k = int(np.argmin(np.abs(rmap.speed_rpm - 6000.0)))
    ratio_map = abs(rmap.sensor_phasor("DE-accel-y")[k]) / abs(rmap.sensor_phasor("DE-accel")[k])
    assert ratio_map > 2.0 and abs(ratio_read / ratio_map - 1.0) < 0.02
    # the log replays with no flag (its map and rotor file attached) to the designed alerts
    replay = subprocess.run([str(BIN / "blower-replay"), str(log), "--offline", "--json"], capture_output=True,
                            text=True, timeout=120, env=ENV, stdin=subprocess.DEVNULL)
    assert replay.returncode == 0, replay.stderr
    alerts = json.loads(replay.stdout.splitlines()[-1])["alerts"]
    designed = build_scenario("run-up", rmap, run_up_s=20.0, steady_s=5.0).expected_alerts
    assert [(a["rule"], a["state"]) for a in alerts] == [(d.rule, d.state) for d in designed]
    passed = sorted({float(a["values"]["critical_speed_rpm"]) for a in alerts})
    np.testing.assert_allclose(passed, rmap.critical_speeds_rpm, rtol=1e-9)


def test_truth_factor_knobs_are_refused_for_an_anisotropic_rotor(tmp_path):
    rotor_file = write_rotor(tmp_path, anisotropic_blower(), "aniso.toml")
    run = _simulate(rotor_file, "--truth", "bearing_stiffness_factor=2", "-o", tmp_path / "x.mcap")
    assert run.returncode == 2 and run.stdout == ""
    line, = run.stderr.strip().splitlines()
    assert "bearing_stiffness_factor" in line and str(rotor_file) in line and "--true-rotor" in line
    assert not (tmp_path / "x.mcap").exists()
