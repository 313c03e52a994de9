"""Aggregate throughput of a fleet (issue 12): one ``blower-monitor run`` process holding every asset
vs two, each ``--assets`` half, beside raw Zenoh in the same run (a benchmark, not a test).

Measured in one run, on this machine:
1. raw Zenoh: the load generator's puts to a subscriber that only counts (``bench_monitor.raw_ceiling``);
2. for each configuration (1 monitor; 2 monitors, ``--assets`` b000 ... b049 and b050 ... b099 of
   the default 100 assets), monitor processes started once with the same 100 map files, MCAP and
   Rerun logging as shipped, ``excess_response.delay_s = 0``, each listening on its own port; the
   generator (``bench_monitor.GENERATOR``, a peer linked to every monitor) puts speed + 2
   accelerometers per asset at a paced rate R for D seconds, R stepped up;
3. publish-to-alert latency: trigger streams on b000 and b050 (one in each half) toggled between 1x
   and 2x the prediction every 10 ms, their excess-response alerts received by the generator;
4. per step and monitor: from the ``PREFIX/_monitor/status`` counters once it is idle, the samples
   it took (``received`` + ``other_shard``; each monitor subscribes only its own assets' keys, so
   Zenoh sends it only its shard and ``other_shard`` stays 0) and ``queue_overflow`` 0; from its
   trigger asset, every trigger's alert, the last one within 0.2 s (its backlog at the end of the
   load: "kept up"); "sustained" = every monitor kept up and the monitors together took every
   sample sent, each exactly once;
5. per step, the CPU time (user + system, ``/proc``) the monitor processes used from the start of the
   load until idle again, per sample sent, their idle work in that window included (statuses of
   100 assets every 0.5 s, ticks; subtracting an idle rate measured before gave negative values
   at load 13-15: the shared cores' noise is larger than it).
The monitors start and load their maps before the first step (each writes 100 map attachments,
~0.1 s of zlib each: the bench waits until their CPU use settles). The machine's cores are shared
by the generator and the monitors: on two cores, two monitors cannot have a core each.

Usage: ``python bench/bench_fleet.py [--assets 100] [--duration 3] [--rates 5000,10000,...]``
"""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_monitor import (REPO, asset_maps, free_port, generate, latencies_ms, load_parser, pct,  # noqa: E402
                           raw_ceiling)

from monitor.config import MonitorConfig  # noqa: E402
from monitor.rules.excess_response import balance_grade_scale  # noqa: E402
from monitor.zenoh_session import SessionSettings, open_session  # noqa: E402

SENSORS = ["NDE-accel", "DE-accel"]
#: Status period of the monitors [s]: the counters are read from it; 100 asset statuses per period
#: cost CPU of their own, so not much shorter.
STATUS_PERIOD_S = 0.5
#: The monitor of a trigger asset must publish the alert of the load's last trigger this soon after
#: that trigger (its backlog at the end of the load) [s], as bench_monitor's 0.2 s.
DRAIN_LIMIT_S = 0.2
START_TIMEOUT_S = 180.0


def halves(assets: list[str]) -> list[list[str]]:
    """The two shards' asset names, as ``--assets`` globs select them (b000-b049, b050-b099)."""
    mid = len(assets) // 2
    return [assets[:mid], assets[mid:]]


def cpu_s(pid: int) -> float:
    """User + system CPU time of a process [s] (``/proc/PID/stat``)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


class Monitors:
    """Monitor processes of one configuration and their statuses, seen by a session of this process."""

    def __init__(self, shards: list[list[str] | None], map_paths: list[str], tmp: Path):
        self.endpoints, self.procs, self.stderr_paths = [], [], []
        self.statuses: dict[int, list[tuple[float, dict]]] = {}
        self.lock = threading.Lock()
        bin_dir = Path(sys.executable).parent
        for i, shard in enumerate(shards):
            endpoint = f"tcp/127.0.0.1:{free_port()}"
            (tmp / f"m{i}").mkdir(parents=True)
            argv = [str(bin_dir / "blower-monitor"), "run", "--listen", endpoint, "--log-dir", str(tmp / f"m{i}"),
                    "--status-period", str(STATUS_PERIOD_S), "--set", "rules.excess_response.delay_s=0",
                    "--log-level", "warning", "--json", *[a for p in map_paths for a in ("--map", p)],
                    # one exact name per --assets (a glob without wildcards): any asset count splits right
                    *[a for name in shard or [] for a in ("--assets", name)]]
            self.stderr_paths.append(tmp / f"m{i}" / "stderr.log")
            with open(self.stderr_paths[-1], "w") as err:
                self.procs.append(subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=err, text=True, cwd=REPO,
                                                   stdin=subprocess.DEVNULL))
            self.endpoints.append(endpoint)
        self._session_cm = open_session(SessionSettings(mode="peer", connect=tuple(self.endpoints)), check_links=False)
        self.session = self._session_cm.__enter__()
        self.session.declare_subscriber("blower/_monitor/status", self._on_status)

    def _on_status(self, sample) -> None:
        status = json.loads(sample.payload.to_bytes())
        with self.lock:
            self.statuses.setdefault(status["pid"], []).append((time.time(), status["monitor"]))

    def last(self) -> dict[int, dict]:
        with self.lock:
            return {pid: seen[-1][1] for pid, seen in self.statuses.items()}

    def wait_ready(self) -> None:
        """Every monitor publishes status and its CPU use has settled (its map attachments written)."""
        deadline = time.monotonic() + START_TIMEOUT_S
        pids = [p.pid for p in self.procs]
        while time.monotonic() < deadline and set(self.last()) != set(pids):
            assert all(p.poll() is None for p in self.procs), "a monitor exited: " + self.stderr_tail()
            time.sleep(0.2)
        assert set(self.last()) == set(pids), "a monitor published no status"
        before = {pid: cpu_s(pid) for pid in pids}
        while time.monotonic() < deadline:
            time.sleep(1.0)
            now = {pid: cpu_s(pid) for pid in pids}
            if all(now[p] - before[p] < 0.3 for p in pids):    # under a third of a core: idle
                return
            before = now
        print(f"  warning: the monitors still use CPU after {START_TIMEOUT_S:.0f} s; measuring anyway", flush=True)

    def wait_idle(self, since: float, timeout_s: float = 60.0) -> dict[int, dict]:
        """The counters once every monitor's queue is empty and its last two statuses, both received
        after ``since`` (wall time), agree: a status from before is no evidence (a saturated monitor
        publishes late)."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            with self.lock:
                recent = {p.pid: [m for t, m in self.statuses.get(p.pid, []) if t > since][-2:] for p in self.procs}
            if all(len(two) == 2 and two[0]["queue_depth"] == two[1]["queue_depth"] == 0
                   and (two[0]["received"], two[0]["other_shard"]) == (two[1]["received"], two[1]["other_shard"])
                   for two in recent.values()):
                return {pid: two[-1] for pid, two in recent.items()}
            assert all(p.poll() is None for p in self.procs), "a monitor exited: " + self.stderr_tail()
            time.sleep(STATUS_PERIOD_S / 2)
        raise AssertionError(f"the monitors did not become idle within {timeout_s} s")

    def stderr_tail(self) -> str:
        return " | ".join(path.read_text()[-1500:] for path in self.stderr_paths)

    def close(self) -> list[dict]:
        """Stop the monitors (SIGINT) and return their final statistics (``--json``)."""
        finals = []
        try:
            for p in self.procs:
                p.send_signal(signal.SIGINT)
            for p in self.procs:
                try:
                    out, _ = p.communicate(timeout=60)
                except subprocess.TimeoutExpired:
                    p.kill()
                    out, _ = p.communicate()
                assert p.returncode == 0, self.stderr_tail()
                finals.append(last_json(out))
        finally:   # after the monitors: a session closed while their statuses arrive logs zenoh errors
            self._session_cm.__exit__(None, None, None)
        return finals


def end_lag_s(generated: dict, asset: str) -> float | None:
    """Last trigger put -> its alert [s], None when an alert is missing (one clock: the generator's)."""
    put, got = generated["triggers"][asset], generated["alerts"][asset]
    return (got[-1] - put[-1]) / 1e9 if put and len(got) == len(put) else None


def last_json(out: str) -> dict:
    """The last JSON object line of a process's stdout (zenoh may log lines of its own there)."""
    return json.loads(next(line for line in reversed(out.splitlines()) if line.startswith("{")))


def run_step(monitors: Monitors, assets, amplitudes, triggers, rate: int, duration_s: float) -> dict:
    base = monitors.wait_idle(time.time())
    cpu0 = {p.pid: cpu_s(p.pid) for p in monitors.procs}
    proc = generate({"endpoints": monitors.endpoints, "assets": assets, "sensors": SENSORS, "rate": rate,
                     "duration": duration_s, "amplitude": amplitudes, "trigger_period_s": 0.01, "mode": "monitor",
                     "trigger_assets": triggers})
    out, _ = proc.communicate(timeout=duration_s + 120)
    res = last_json(out)
    assert "error" not in res, res
    end = monitors.wait_idle(res["t_end_wall"])
    cpu1 = {p.pid: cpu_s(p.pid) for p in monitors.procs}
    per_monitor = []
    for pid in [p.pid for p in monitors.procs]:      # in shard order
        b, e = base[pid], end[pid]
        taken = (e["received"] - b["received"]) + (e["other_shard"] - b["other_shard"])
        overflow = e["queue_overflow"] - b["queue_overflow"]
        per_monitor.append({"pid": pid, "processed": e["received"] - b["received"], "taken": taken,
                            "overflow": overflow,
                            "cpu_s": cpu1[pid] - cpu0[pid]})
    # the trigger assets each monitor evaluates: both for one monitor, one each for two (halves)
    lags = [end_lag_s(res, a) for a in triggers]
    mine = [lags] if len(per_monitor) == 1 else [[lag] for lag in lags]
    for m, own in zip(per_monitor, mine):
        lag = None if None in own else max(own)
        m["drain_s"] = lag
        m["kept_up"] = m["overflow"] == 0 and lag is not None and lag <= DRAIN_LIMIT_S
    every_sample_once = sum(m["taken"] for m in per_monitor) == res["sent"]
    latency = [x for a in triggers for x in latencies_ms(res, a)]
    return {"rate_target": rate, "sent": res["sent"], "put_rate": res["sent"] / res["elapsed_s"],
            "monitors": per_monitor, "sustained": every_sample_once and all(m["kept_up"] for m in per_monitor),
            "alerts": {a: len(res["alerts"][a]) for a in triggers}, "triggers": {a: len(res["triggers"][a]) for a in triggers},
            "latency_ms": latency, "cpu_s": sum(m["cpu_s"] for m in per_monitor)}


@dataclasses.dataclass
class Plant:
    """The bench's assets, their map files and the generator's amplitudes and trigger assets."""

    assets: list[str]
    map_paths: list[str]
    amplitudes: dict
    triggers: list[str]


def make_plant(n_assets: int, tmp: Path) -> Plant:
    """``n_assets`` copies of the reference rotor's map (``b000``, ...) saved as map files, the 1X
    amplitudes at 6000 rpm at the balance grade, and one trigger asset in each half."""
    maps = asset_maps(n_assets, tmp)
    map_paths = [str(rmap.save(tmp / f"{asset}.npz")) for asset, (rmap, _src) in maps.items()]
    base = next(iter(maps.values()))[0]
    scale = balance_grade_scale(MonitorConfig().rules.excess_response.balance_grade_mm_s, base)
    amplitudes = {n: base.predict_acceleration_m_s2(n, 6000.0, scale) for n in SENSORS}
    assets = list(maps)
    return Plant(assets, map_paths, amplitudes, [half[0] for half in halves(assets)])


def measure(plant: Plant, shards: list[list[str] | None], rates, duration_s: float, tmp: Path,
            on_step=lambda r: None) -> tuple[list[dict], list[dict]]:
    """Steps of one configuration (one monitor process per shard; None: every asset), up the rates
    until one loses samples; (steps, the monitors' final statistics)."""
    monitors = Monitors(shards, plant.map_paths, tmp)
    steps = []
    try:
        monitors.wait_ready()
        for rate in rates:
            r = run_step(monitors, plant.assets, plant.amplitudes, plant.triggers, rate, duration_s)
            steps.append(r)
            on_step(r)
            if not r["sustained"] and (any(m["overflow"] for m in r["monitors"])
                                       or sum(m["taken"] for m in r["monitors"]) < r["sent"]):
                break
    finally:
        finals = monitors.close()
    return steps, finals


def main(argv=None) -> int:
    args = load_parser(__doc__.splitlines()[0], "5000,10000,15000,20000,25000,30000,40000").parse_args(argv)
    rates = [int(r) for r in args.rates.split(",")]
    with tempfile.TemporaryDirectory() as tmp_s:
        tmp = Path(tmp_s)
        plant = make_plant(args.assets, tmp)
        print(f"fleet bench: {args.assets} assets x (speed + {len(SENSORS)} accel), {args.duration} s per step, "
              f"load {os.getloadavg()[0]:.1f}")
        ceiling = raw_ceiling(args.assets, SENSORS, plant.amplitudes, args.duration)
        print(f"  raw zenoh: {ceiling:,.0f} msg/s")
        best = {}
        for label, shards in (("1 monitor", [None]), ("2 monitors", halves(plant.assets))):
            def show(r, label=label):
                lat = r["latency_ms"]
                shown = ", ".join(f"{m['processed']} processed, overflow {m['overflow']}, last alert "
                                  f"{'missing' if m['drain_s'] is None else round(m['drain_s'], 2)} s after its trigger, "
                                  f"CPU {m['cpu_s']:.2f} s" for m in r["monitors"])
                print(f"  {label}, target {r['rate_target']:>6}/s: put {r['put_rate']:>8,.0f}/s, sent {r['sent']}; "
                      f"{shown}; {'SUSTAINED' if r['sustained'] else 'not sustained'}; alerts "
                      f"{sum(r['alerts'].values())}/{sum(r['triggers'].values())}, latency median "
                      f"{statistics.median(lat) if lat else float('nan'):.1f} ms, p99 {pct(lat, 99):.1f} ms, "
                      f"monitors' CPU {r['cpu_s'] / r['sent'] * 1e6:.0f} us/sample, load {os.getloadavg()[0]:.1f}",
                      flush=True)

            steps, _finals = measure(plant, shards, rates, args.duration, tmp / label.replace(" ", "-"), show)
            sustained = [r for r in steps if r["sustained"]]
            if sustained:
                best[label] = sustained[-1]
    for label in ("1 monitor", "2 monitors"):
        r = best.get(label)
        if r is None:
            print(f"RESULT {label}: no rate sustained")
            continue
        lat = r["latency_ms"]
        print(f"RESULT {label}: sustained {r['put_rate']:,.0f} samples/s with zero drops "
              f"({r['put_rate'] / ceiling:.0%} of raw zenoh {ceiling:,.0f} msg/s), publish-to-alert median "
              f"{statistics.median(lat):.1f} ms, p99 {pct(lat, 99):.1f} ms")
    if len(best) == 2:
        print(f"RESULT 2 monitors / 1 monitor: {best['2 monitors']['put_rate'] / best['1 monitor']['put_rate']:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
