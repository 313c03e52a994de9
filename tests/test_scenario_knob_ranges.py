"""Issue 8 review findings 3, 5 (simulate --seed), 15, 16, 17: every scenario knob has a range, checked
before any sample is computed; an error names the knob the user wrote, its value and its range (exit 2
on the command line, one line, no traceback). Before: ``run_up_s=1e9`` asked numpy for 74.5 GiB,
``run_up_s=inf`` was an OverflowError, ``sensor=nope`` simulated a sensor the rotor does not have,
``excess_ratio=-1`` and ``idle_rpm=1e9`` ran, and ``run_up_s=-5`` blamed ``speed_knots``.
"""

from __future__ import annotations

import math
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from replay.simulate import (MAX_SIMULATED_S, SCENARIOS, Scenario, build_scenario, knob_range, scenario_knobs,
                             simulate)
from replay_helpers import SENSORS, SYNTHETIC_CRITICALS_RPM, synthetic_map

REPO = Path(__file__).resolve().parents[1]
ROTOR = str(REPO / "model" / "rotors" / "air_blower.toml")
TIMEOUT_S = 60


@pytest.fixture(scope="module")
def rmap():
    return synthetic_map()


NUMERIC_KNOBS = [(name, knob) for name in SCENARIOS for knob, default in scenario_knobs(name).items()
                 if knob != "sensor"]


@pytest.mark.parametrize("name,knob", NUMERIC_KNOBS, ids=[f"{n}:{k}" for n, k in NUMERIC_KNOBS])
def test_every_numeric_knob_has_a_range_that_holds_its_default(rmap, name, knob):
    bounds = knob_range(knob, rmap)          # a knob with a new unit suffix has no rule: LookupError
    assert bounds.contains(float(scenario_knobs(name)[knob]))


@pytest.mark.parametrize("name,knob", NUMERIC_KNOBS, ids=[f"{n}:{k}" for n, k in NUMERIC_KNOBS])
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, -1e3, 1e9])
def test_a_value_outside_the_range_is_refused_naming_the_knob_and_its_range(rmap, name, knob, value):
    with pytest.raises(ValueError) as err:
        build_scenario(name, rmap, **{knob: value})
    message = str(err.value)
    assert message.startswith(f"{knob} = {value:g} ")
    assert "must be" in message and "_knots" not in message


@pytest.mark.parametrize("name,knobs,named", [
    ("run-up", {"run_up_s": 1e9}, ["run_up_s = 1e+09 s", "86400"]),
    ("run-up", {"run_up_s": -5.0}, ["run_up_s = -5 s", ">= 0"]),
    ("run-up", {"idle_rpm": 1e9}, ["idle_rpm = 1e+09 rpm", "6000"]),
    ("run-up", {"run_up_s": 50_000.0, "steady_s": 50_000.0}, ["run_up_s + steady_s = 100000 s", "24 h"]),
    ("unbalance-growth", {"excess_ratio": -1.0}, ["excess_ratio = -1", "> 0"]),
    ("dwell", {"offset_pct": -200.0}, ["offset_pct = -200 %", "-50", "50"]),
    # in its own range, but the dwell would sit below the idle speed it runs up from
    ("dwell", {"offset_pct": -50.0, "idle_rpm": 1500.0}, ["offset_pct = -50 %", "idle_rpm = 1500 rpm"]),
    ("coast-down", {"stop_rpm": 0.0}, ["stop_rpm = 0 rpm", "> 0"]),
    ("demo", {"duration_s": 0.0}, ["duration_s = 0 s", "> 0"]),
    ("sensor-dropout", {"sensor": "nope"}, ["sensor = 'nope'", ", ".join(SENSORS)]),
])
def test_the_reviewers_values_are_refused_with_the_knob_and_its_range(rmap, name, knobs, named):
    with pytest.raises(ValueError) as err:
        build_scenario(name, rmap, **knobs)
    for text in named:
        assert text in str(err.value)


@pytest.mark.parametrize("name,knobs", [
    ("run-up", {"steady_s": 0.0, "idle_rpm": 0.0}),             # a zero-length phase, a start from rest
    ("run-up", {"run_up_s": MAX_SIMULATED_S / 2, "steady_s": MAX_SIMULATED_S / 2}),  # exactly 24 h
    ("dwell", {"offset_pct": 5.0}),
    ("sensor-dropout", {"sensor": SENSORS[1]}),
    ("unbalance-growth", {"excess_ratio": 2.0}),
])
def test_values_inside_the_ranges_build(rmap, name, knobs):
    assert build_scenario(name, rmap, **knobs).duration_s <= MAX_SIMULATED_S


def test_the_dwell_limit_is_the_first_critical_speed_between_idle_and_working(rmap):
    nc1 = SYNTHETIC_CRITICALS_RPM[0]
    sc = build_scenario("dwell", rmap, offset_pct=-50.0, idle_rpm=0.4 * nc1)
    assert max(v for _, v in sc.speed_knots[:3]) == pytest.approx(0.5 * nc1)


def test_a_scenario_longer_than_a_day_or_a_negative_seed_is_refused_before_any_sample(rmap):
    with pytest.raises(ValueError, match="at most 86400 s"):
        Scenario(name="x", description="", duration_s=2 * MAX_SIMULATED_S, speed_knots=((0.0, 100.0),),
                 unbalance_knots=((0.0, 1.0),))
    with pytest.raises(ValueError, match="seed = -1"):
        simulate(build_scenario("run-up", rmap, run_up_s=1.0, steady_s=1.0), rmap, unbalance_scale=1.0,
                 start_ns=0, seed=-1)


# -- the command line: one line, exit 2, no traceback, nothing written --------------------------------
# (a few cases: each run computes the rotor's map first, ~2 s; the rest is covered above)
CLI_CASES = {
    "run-up-1e9": (["--set", "run_up_s=1e9"], ["run_up_s = 1e+09 s", "86400"]),
    "run-up-inf": (["--set", "run_up_s=inf"], ["run_up_s = inf s"]),
    "idle-1e9": (["--set", "idle_rpm=1e9"], ["idle_rpm = 1e+09 rpm", "6000 rpm"]),
    "sensor-nope": (["--scenario", "sensor-dropout", "--set", "sensor=nope"],
                    ["sensor = 'nope'", "NDE-accel", "DE-accel"]),
    "seed-negative": (["--seed", "-1"], ["--seed", "-1", "0 or more"]),
}


def _simulate(args, out: Path) -> subprocess.CompletedProcess:
    script = Path(sys.executable).with_name("blower-replay")
    argv = [str(script)] if script.exists() else [sys.executable, "-m", "replay.cli"]
    return subprocess.run(argv + ["simulate", ROTOR, *args, "-o", str(out)], capture_output=True, text=True,
                          timeout=TIMEOUT_S, stdin=subprocess.DEVNULL, cwd=REPO)


@pytest.fixture(scope="module")
def cli_results(tmp_path_factory):
    folder = tmp_path_factory.mktemp("knobs")
    with ThreadPoolExecutor(max_workers=2) as pool:
        futures = {case: pool.submit(_simulate, args, folder / f"{case}.mcap")
                   for case, (args, _) in CLI_CASES.items()}
        return {case: f.result() for case, f in futures.items()}, folder


@pytest.mark.parametrize("case", sorted(CLI_CASES))
def test_simulate_refuses_a_bad_knob_or_seed_in_one_line_with_exit_2(cli_results, case):
    results, folder = cli_results
    r = results[case]
    lines = r.stderr.splitlines()
    assert r.returncode == 2, r.stderr
    assert len(lines) == 1, r.stderr
    assert "Traceback" not in r.stderr and "unexpected" not in r.stderr
    assert lines[0].startswith("blower-replay simulate: error: ")
    for text in CLI_CASES[case][1]:
        assert text in lines[0]
    assert not (folder / f"{case}.mcap").exists()
