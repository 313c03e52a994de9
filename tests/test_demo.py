"""``blower-monitor demo``: a short run of the whole system (three child processes on loopback)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

from conftest import read_rrd

from monitor.mcap_log import TOPIC_ACCEL, TOPIC_ALERT, TOPIC_PREDICTION, TOPIC_SPEED, read_log

REPO = Path(__file__).resolve().parents[1]


def test_short_demo_runs_the_system_and_reports_its_alerts_and_files(tmp_path):
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    r = subprocess.run([sys.executable, "-m", "monitor.cli", "demo", "--duration", "6", "--log-dir", str(tmp_path)],
                       cwd=tmp_path, env=env, capture_output=True, text=True, timeout=180)
    assert r.returncode == 0, r.stdout + r.stderr
    out = r.stdout
    assert "every alert the scenario was designed to raise was raised, and no other" in out
    table = out[out.index("alerts raised and cleared"):]
    assert table.count("critical-speed-passage") == 4            # two criticals, raised + cleared
    assert re.search(r"excess-response\s+NDE-accel\s+raised\s+alarm", table)
    assert re.search(r"excess-response\s+DE-accel\s+raised\s+alarm", table)

    (mcap,) = re.findall(r"MCAP log:\s+(\S+)", out)
    (rrd,) = re.findall(r"Rerun:\s+(\S+)", out)
    pngs = re.findall(r"PNG report:\s+(.+)", out)[0].split(", ")
    log = read_log(mcap)                                          # the monitor closed it cleanly
    assert log.complete
    counts = log.counts()
    assert counts[TOPIC_SPEED] == 61 and counts[TOPIC_ACCEL] == 122 and counts[TOPIC_PREDICTION] > 0
    assert len(log.topic(TOPIC_ALERT)) == 6
    assert read_rrd(rrd)                                           # Rerun's own reader loads it
    assert pngs and all(Path(p).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in pngs)
    # the demo's report is blower-model report's (one function writes both); the reference report is
    # written once per test process (tests/test_report.py reads the same)
    from replay.demo import reference_rotor
    from report_helpers import REFERENCE_ROTOR, reference_report

    demo_md = (Path(pngs[0]).parent / "report.md").read_text()
    assert "with gyroscopic moments" in demo_md and "speed-dependent bearing coefficients" in demo_md
    assert reference_rotor() == REFERENCE_ROTOR
    assert demo_md == reference_report()[-1].read_text()

    pids = [int(p) for p in re.findall(r"pid (\d+) exit 0", out)]
    assert len(pids) == 4                                          # plant, monitor, model, report
    for pid in pids:                                               # every child is gone
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            continue
        raise AssertionError(f"child process {pid} is still running")


def test_demo_refuses_a_non_positive_duration(tmp_path):
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    r = subprocess.run([sys.executable, "-m", "monitor.cli", "demo", "--duration", "0", "--log-dir", str(tmp_path)],
                       cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "--duration must be > 0 and at most 3600 s, got 0" in r.stderr
    assert not list(tmp_path.glob("*.mcap"))
