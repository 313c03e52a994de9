"""``blower-replay backtest LOG... --scheduler ADDRESS`` (issue 12, backtests beyond one machine):
the logs x settings on a Dask cluster give the JSON of the in-process backtest, and every way it
cannot run is one line with its exit code.

The cluster is a real ``distributed.LocalCluster`` started here, its scheduler on a loopback TCP
port; the console script runs in a subprocess and reaches it as any client would. Its two workers
are threads of this process (``processes=False``): a worker process would add 2-7 s of start-up on
this machine and test nothing more, since each job crosses TCP from the command's process to the
scheduler and the worker either way (serialised, as on a real cluster).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor

import pytest

from conftest import REPO, free_port
from replay.backtest import Setting, backtest, result_json
from replay_helpers import write_run_up_log

distributed = pytest.importorskip("distributed")     # the [cluster] extra, part of [test]

T0_NS = 1_765_000_000 * 10**9
DWELL = "rules.critical_speed_proximity.dwell_s"
TIMEOUT_S = 120


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    """Two monitor logs (run-ups through both criticals of the synthetic map, with their map record)."""
    paths = []
    for i in range(2):
        folder = tmp_path_factory.mktemp(f"log{i}")
        paths.append(str(write_run_up_log(folder, T0_NS + i * 3600 * 10**9, with_map=True)))
    return paths


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, protocol="tcp",
                                  host="127.0.0.1", dashboard_address=None) as local, \
            distributed.Client(local.scheduler_address, set_as_default=False) as client:
        client.get_task_stream()        # installs the scheduler's task-stream plugin: who ran what
        yield local.scheduler_address, client


def _backtest_cli(*args, env=None, code=None):
    run = ["-m", "replay.cli"] if code is None else ["-c", f"{code}\nfrom replay.cli import main\nsys.exit(main())"]
    argv = [sys.executable, *run, "backtest", *map(str, args)]
    return subprocess.run(argv, capture_output=True, text=True, timeout=TIMEOUT_S, cwd=REPO,
                          env=dict(os.environ, **(env or {})), stdin=subprocess.DEVNULL)


def test_a_backtest_on_a_dask_cluster_equals_the_in_process_one(logs, cluster):
    address, client = cluster
    started = time.time()
    proc = _backtest_cli(*logs, f"--set={DWELL}=5,60", "--scheduler", address, "--json")
    assert proc.returncode == 0, proc.stderr
    on_cluster = json.loads(proc.stdout)
    in_process = json.loads(result_json(backtest(logs, [Setting(DWELL, (5, 60))], workers=1)))
    assert on_cluster == in_process
    # the settings matter (a 5 s dwell threshold raises proximity on the run-up, 60 s does not),
    # so equal results are not two empty ones
    counts = [r["counts"] for r in in_process["results"]]
    assert counts[0]["critical-speed-proximity"]["raised"] == 2 and "critical-speed-proximity" not in counts[1]
    # 2 logs x 2 combinations on 2 worker threads: 4 jobs, run by the cluster's workers (which
    # worker takes which is the scheduler's choice: under load one may take them all)
    ran = [t for t in client.get_task_stream(start=started) if t["key"].startswith("_run_job")]
    assert len(ran) == 4
    assert {t["worker"] for t in ran} <= set(client.nthreads())


def test_scheduler_errors_are_one_line(logs):
    """No extra installed (exit 2), nothing listening (1): one line each, before any log is
    replayed (an address without a port and ``--scheduler`` with ``--workers``: test_cli_errors.py)."""
    silent = f"tcp://127.0.0.1:{free_port()}"
    cases = {
        "no-extra": (dict(code="import sys\nsys.modules['distributed'] = None",   # import distributed: ImportError
                          args=(*logs, "--scheduler", silent)),
                     2, ["[cluster] extra", "pip install 'blower-vibration-monitor[cluster]'"]),
        # Dask's own connect timeout, shortened for the test (default 30 s)
        "nothing-listens": (dict(args=(*logs, "--scheduler", silent),
                                 env={"DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT": "1s"}),
                            1, [f"--scheduler {silent}", "no Dask scheduler answers", "dask scheduler"]),
    }

    def run(spec):
        return _backtest_cli(*spec["args"], env=spec.get("env"), code=spec.get("code"))

    with ThreadPoolExecutor(max_workers=2) as pool:
        results = dict(zip(cases, pool.map(run, (spec for spec, _code, _texts in cases.values()))))
    for case, (_spec, code, texts) in cases.items():
        r = results[case]
        lines = r.stderr.splitlines()
        assert r.returncode == code, (case, r.stderr)
        assert len(lines) == 1 and lines[0].startswith("blower-replay backtest: error: "), (case, r.stderr)
        for text in texts:
            assert text in lines[0], (case, lines[0])
