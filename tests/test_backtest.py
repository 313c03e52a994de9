"""``blower-replay backtest``: alerts per combination of settings over real MCAP logs.

Logs are simulated scenarios written in the monitor's format; the console script runs in a
subprocess. Each (combination, log) is checked against ``monitor.testing.alerts_for`` on the same
samples with the same settings (the comparator path, independently driven), and the result must
not depend on the number of worker processes.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from monitor.testing import alerts_for

ROTOR = Path(__file__).resolve().parents[1] / "model" / "rotors" / "air_blower.toml"
T0_NS = 1_765_000_000 * 10**9
DWELL = "rules.critical_speed_proximity.dwell_s"
RATIO = "rules.excess_response.threshold_ratio"


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    """Two logs as ``blower-replay simulate -o`` writes them: a 40 s dwell near Nc2 and an
    unbalance growth to 1.25 x the grade; ``{path: samples}``."""
    import model
    from monitor.config import default_config_path, load_config
    from monitor.rules.excess_response import balance_grade_scale
    from replay.mcap_out import mcap_output
    from replay.simulate import build_scenario, simulate

    rmap = model.compute_response_map(model.load_rotor(ROTOR))
    config = load_config(default_config_path())
    scale = balance_grade_scale(config.rules.excess_response.balance_grade_mm_s, rmap)
    folder = tmp_path_factory.mktemp("backtest")
    out = {}
    for name, knobs in (("dwell", {}), ("unbalance-growth", {"excess_ratio": 1.25})):
        samples = simulate(build_scenario(name, rmap, **knobs), rmap, unbalance_scale=scale, start_ns=T0_NS, seed=1)
        path = folder / f"{name}.mcap"
        metadata = {f"map/{rmap.asset}": {"content_hash": rmap.content_hash,
                                          "source": f"computed from rotor file {ROTOR}"}}
        with mcap_output(path, metadata=metadata) as log:
            for s in samples:
                log.write_sample(s)
        out[str(path)] = samples
    return out


def run(*args, timeout=120):
    return subprocess.run([sys.executable, "-m", "replay.cli", "backtest", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout)


def backtest_json(*args) -> dict:
    proc = run(*args, "--json")
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def test_every_combination_gives_the_alerts_of_its_settings(logs):
    paths = list(logs)
    sets = [f"--set={DWELL}=10,60", f"--set={RATIO}=1.25,5"]
    result = backtest_json(*paths, *sets, "--workers", "2")
    assert result["logs"] == paths
    assert result["settings"] == {DWELL: [10, 60], RATIO: [1.25, 5]}
    combos = [r["settings"] for r in result["results"]]
    assert combos == [{DWELL: d, RATIO: r} for d in (10, 60) for r in (1.25, 5)]

    def counts(combo, log):
        row = result["results"][combos.index(combo)]
        entry = next(e for e in row["logs"] if e["log"] == log)
        return {rule: c["raised"] for rule, c in entry["counts"].items()}

    dwell_log, growth_log = paths
    # the 40 s dwell: proximity with a 10 s dwell threshold, none with 60 s
    assert counts({DWELL: 10, RATIO: 1.25}, dwell_log).get("critical-speed-proximity") == 1
    assert counts({DWELL: 60, RATIO: 1.25}, dwell_log).get("critical-speed-proximity") is None
    # the growth to 1.25 x: excess-response on both sensors at ratio 1.25, none at 5
    assert counts({DWELL: 10, RATIO: 1.25}, growth_log).get("excess-response") == 2
    assert counts({DWELL: 10, RATIO: 5}, growth_log).get("excess-response") is None

    from replay.offline import alert_record
    for row in result["results"]:
        total = 0
        for entry in row["logs"]:
            expected = [alert_record(a) for a in alerts_for(row["settings"], ROTOR, logs[entry["log"]])]
            assert entry["alerts"] == expected, (row["settings"], entry["log"])
            assert entry["alert_transitions"] == len(expected)
            assert entry["samples"] == len(logs[entry["log"]])
            assert entry["damage"] is None
            total += len(expected)
        assert row["alert_transitions"] == total


def test_the_result_does_not_depend_on_the_worker_count(logs):
    args = [*logs, f"--set={DWELL}=10,60", f"--set={RATIO}=1.25,2", "--rotor", ROTOR]
    one = backtest_json(*args, "--workers", "1")
    assert sum(r["alert_transitions"] for r in one["results"]) > 0
    assert backtest_json(*args, "--workers", "2") == one     # 4 jobs of 2 combinations
    assert backtest_json(*args, "--workers", "5") == one     # 8 jobs of 1


def test_without_json_a_table_with_one_row_per_combination_and_log(logs):
    proc = run(*logs, f"--set={RATIO}=1.25,5")
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0].split()[:4] == ["settings", "log", "samples", "transitions"]
    assert "excess-response" in lines[0]
    rows = [line for line in lines[2:] if line.strip()]
    assert len(rows) == 2 * 2
    assert sum(r.startswith("threshold_ratio=5 ") for r in rows) == 2     # keys by their last part
    assert "2 combinations x 2 logs" in proc.stderr


@pytest.mark.parametrize("args, message", [
    (["--set", "dwell"], "expected KEY=V1,V2"),
    (["--set", f"{DWELL}=10,,20"], "empty value"),
    (["--set", f"{DWELL}=10", "--set", f"{DWELL}=20"], "given twice"),
    (["--set", "rules.critical_speed_proximity.dwel_s=10"], "unknown key 'rules.critical_speed_proximity.dwel_s'"),
    (["--set", f"{DWELL}=10,-1"], f"{DWELL}=-1"),
    (["--set", f"{RATIO}=fast"], f"{RATIO}=fast"),
    (["--workers", "0"], "--workers"),
])
def test_bad_settings_are_one_line_exit_2(logs, args, message):
    proc = run(next(iter(logs)), *args)
    assert proc.returncode == 2, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert message in proc.stderr and "Traceback" not in proc.stderr


def test_missing_or_unusable_logs_are_one_line_exit_2(logs, tmp_path):
    from replay.mcap_out import mcap_output

    no_map = tmp_path / "no-map.mcap"
    with mcap_output(no_map) as log:       # no metadata naming a rotor: no map to replay with
        for s in next(iter(logs.values()))[:30]:
            log.write_sample(s)
    for args, message in (([tmp_path / "missing.mcap"], "missing.mcap: no such file"),
                          ([ROTOR], "not an MCAP file"),
                          ([*logs, no_map, "--workers", "2"], "no response map")):
        proc = run(*args)
        assert proc.returncode == 2, proc.stderr
        assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
        assert message in proc.stderr and "Traceback" not in proc.stderr


def test_a_truncated_log_is_backtested_as_far_as_it_is_intact(logs, tmp_path):
    path = next(iter(logs))
    data = Path(path).read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])         # a monitor killed mid-run
    proc = run(cut, "--rotor", ROTOR, "--json")
    assert proc.returncode == 0, proc.stderr
    entry = json.loads(proc.stdout)["results"][0]["logs"][0]
    assert 0 < entry["samples"] < len(logs[path])
    assert entry["damage"] and "warning:" in proc.stderr     # an intact log: damage None (above)
