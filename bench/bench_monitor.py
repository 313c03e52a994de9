"""Benchmark of the live monitor over real Zenoh on loopback (a benchmark, not a test).

Measured in one run, on this machine:
1. ceiling: raw Zenoh publish -> subscriber throughput (a publisher process, BLOCK, a callback that
   only counts) with the same ~110 B JSON payloads;
2. the monitor (validation, comparator, MCAP and Rerun logging, alerts) in this process, fed by a
   load-generator process at a paced rate R for D seconds, R stepped up until samples are dropped
   or the monitor falls behind; "sustained" = every sample processed, none dropped, and the backlog
   gone within 0.2 s of the end of the load (the monitor kept up in real time);
3. publish-to-alert latency: during the load the generator toggles one sensor (whose only samples
   are these triggers) between 1x and 2x its prediction every 10 ms, first in its cycle of puts
   (excess-response with no delay raises / clears on each; a step ends on a clearing one, so the
   next step's first trigger raises again), and receives the alerts itself:
   latency = alert arrival - trigger put, one clock, k-th alert to k-th trigger; beside it the
   publish -> monitor receive part of it, read back from the step's MCAP log (log time - publish
   time of the trigger records).
The last RESULT line names the highest step that both kept up and had p99 < 10 ms: a noisy step
can fail between two that pass (the machine is shared), so read the whole table.

Usage: ``python bench/bench_monitor.py [--assets 100] [--duration 3] [--rates 10000,20000,30000,40000]``
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import socket
import statistics
import subprocess
import sys
import tempfile
import textwrap
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from monitor.cli import SWITCH_INTERVAL_S  # noqa: E402
from monitor.config import MonitorConfig  # noqa: E402
from monitor.mcap_log import TOPIC_ACCEL, read_log  # noqa: E402
from monitor.service import MonitorService, load_maps  # noqa: E402
from monitor.zenoh_session import SessionSettings, open_session  # noqa: E402

ROTOR = REPO / "model" / "rotors" / "air_blower.toml"

GENERATOR = textwrap.dedent(
    r'''
    import json, sys, time
    import zenoh
    from monitor.zenoh_session import (LinkWatch, SessionSettings, open_session, sample_publisher_options,
                                       wait_for_matching)
    spec = json.loads(sys.argv[1])
    assets, sensors, rate, duration = spec["assets"], spec["sensors"], spec["rate"], spec["duration"]
    amp, trigger_period = spec["amplitude"], spec["trigger_period_s"]
    monitoring = spec["mode"] == "monitor"
    # the trigger streams: one sensor of each trigger asset, whose only samples are the triggers
    trigger_assets = spec.get("trigger_assets") or assets[:1]
    endpoints = tuple(spec.get("endpoints") or [spec["endpoint"]])
    # several monitors: a peer linked to each (a client would use only one of its endpoints)
    with open_session(SessionSettings(connect=endpoints, mode="peer" if len(endpoints) > 1 else None)) as s:
        # linked to every monitor before the load (matching below is true once ANY subscriber is known)
        LinkWatch(s, endpoints, "peer" if len(endpoints) > 1 else "client").settle(20.0)
        pubs = {}
        for a in assets:
            pubs[(a, None)] = s.declare_publisher(f"blower/{a}/speed", **sample_publisher_options())
            for n in sensors:
                pubs[(a, n)] = s.declare_publisher(f"blower/{a}/accel/{n}", **sample_publisher_options())
        alerts = {a: [] for a in trigger_assets}
        if monitoring:
            # the trigger's alerts only (not stale-data of the start-up)
            for a in trigger_assets:
                s.declare_subscriber(f"blower/{a}/alert", lambda smp, out=alerts[a]: out.append(time.time_ns())
                                     if b'"excess-response"' in smp.payload.to_bytes() else None)
        if not wait_for_matching(pubs.values(), 20.0):
            print(json.dumps({"error": "no matching subscriber"})); sys.exit(3)
        time.sleep(0.5)
        per_cycle = len(assets) * (1 + len(sensors))
        cycle_s = per_cycle / rate if rate else 0.0
        sent = 0
        triggers = {a: [] for a in trigger_assets}
        high = False
        t_start = time.perf_counter()
        t_end = t_start + duration
        next_trigger = t_start + trigger_period
        cycle = 0
        skip = {(a, sensors[-1]) for a in trigger_assets} if monitoring else set()
        n0 = sensors[-1]
        while True:
            now = time.perf_counter()
            if now >= t_end:
                break
            if monitoring and now >= next_trigger:
                high = not high
                for a in trigger_assets:
                    triggers[a].append(time.time_ns())
                    pubs[(a, n0)].put(b'{"timestamp_ns": %d, "amplitude_m_s2": %.6f, "kind": "1x-peak"}'
                                      % (time.time_ns(), amp[n0] * (2.0 if high else 1.0)))
                    sent += 1
                next_trigger += trigger_period
            ts = time.time_ns()
            for a in assets:
                pubs[(a, None)].put(b'{"timestamp_ns": %d, "speed_rpm": 6000.0}' % ts)
                for n in sensors:
                    if (a, n) in skip:
                        continue
                    pubs[(a, n)].put(b'{"timestamp_ns": %d, "amplitude_m_s2": %.6f, "kind": "1x-peak"}' % (ts, amp[n]))
            sent += per_cycle - len(skip)
            cycle += 1
            if cycle_s:
                delay = t_start + cycle * cycle_s - time.perf_counter()
                if delay > 0:
                    time.sleep(delay)
        if monitoring and high:
            # end on a clearing trigger: the monitor's excess-response state outlives the step, and a
            # step left raised made the next step's first trigger (2x) raise nothing (one alert per
            # trigger asset missing from every step after an odd count)
            high = False
            for a in trigger_assets:
                triggers[a].append(time.time_ns())
                pubs[(a, n0)].put(b'{"timestamp_ns": %d, "amplitude_m_s2": %.6f, "kind": "1x-peak"}'
                                  % (time.time_ns(), amp[n0]))
                sent += 1
        elapsed = time.perf_counter() - t_start
        t_end_wall = time.time()
        time.sleep(1.5)   # let the last alerts arrive
        print(json.dumps({"sent": sent, "elapsed_s": elapsed, "t_end_wall": t_end_wall, "triggers": triggers,
                          "alerts": alerts}), flush=True)
    '''
)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def generate(spec: dict) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", GENERATOR, json.dumps(spec)], stdout=subprocess.PIPE,
                            text=True, cwd=REPO)


def raw_ceiling(n_assets: int, sensors, amplitudes, duration_s: float) -> float:
    """Messages/s from the generator process to a counting subscriber (no monitor)."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    times = []
    count = [0]

    def cb(_sample):
        count[0] += 1

    with open_session(SessionSettings(listen=(endpoint,))) as s:
        s.declare_subscriber("blower/*/**", cb)
        proc = generate({"endpoint": endpoint, "assets": [f"b{i:03d}" for i in range(n_assets)], "sensors": sensors,
                         "rate": 0, "duration": duration_s, "amplitude": amplitudes, "trigger_period_s": 1.0,
                         "mode": "raw"})
        out, _ = proc.communicate(timeout=duration_s + 60)
        res = json.loads(out.strip().splitlines()[-1])
        times.append(res["elapsed_s"])
    print(f"  raw zenoh: generator put {res['sent']} in {res['elapsed_s']:.2f} s, subscriber got {count[0]}")
    return count[0] / res["elapsed_s"]


def asset_maps(n_assets: int, tmp: Path) -> dict:
    """The reference rotor's map under ``n_assets`` asset names (same physics, one map each)."""
    (base, _src), = load_maps(rotor_paths=[ROTOR]).values()
    return {f"b{i:03d}": (dataclasses.replace(base, asset=f"b{i:03d}", content_hash=""), "bench copy")
            for i in range(n_assets)}


def run_monitor_step(maps, sensors, amplitudes, rate: int, duration_s: float, tmp: Path) -> dict:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    config = MonitorConfig().with_overrides(
        log_dir=str(tmp / f"rate-{rate}"), status_period_s=2.0, zenoh={"listen": [endpoint]},
        rules={"excess_response": {"delay_s": 0.0}})
    service = MonitorService(config, maps=maps)
    stop = threading.Event()
    th = threading.Thread(target=service.run, args=(stop,))
    th.start()
    service.ready.wait(30)
    # start-up is not the steady state measured here: the recorder first writes every asset's map
    # attachment (ResponseMap.to_bytes, ~0.1 s of zlib each: 100 maps kept a core busy for ~10 s,
    # measured with cProfile, through the first steps' loads)
    deadline = time.monotonic() + 120.0
    while service._recorder.items and time.monotonic() < deadline:
        time.sleep(0.05)
    proc = generate({"endpoint": endpoint, "assets": list(maps), "sensors": sensors, "rate": rate,
                     "duration": duration_s, "amplitude": amplitudes, "trigger_period_s": 0.01, "mode": "monitor"})
    samples = []   # (wall time, processed so far), to find when the backlog was gone
    sampling = threading.Event()

    def sampler():
        while not sampling.is_set():
            samples.append((time.time(), service.stats.received))
            time.sleep(0.005)

    st = threading.Thread(target=sampler)
    st.start()
    out, _ = proc.communicate(timeout=duration_s + 120)
    res = json.loads(out.strip().splitlines()[-1])
    deadline = time.monotonic() + 5.0
    while service.stats.received < res["sent"] and time.monotonic() < deadline:
        time.sleep(0.01)
    sampling.set()
    st.join()
    received = service.stats.received
    done_at = next((t for t, n in samples if n >= res["sent"]), None)
    drain_s = None if done_at is None else max(0.0, done_at - res["t_end_wall"])
    stop.set()
    th.join(120)
    first = next(iter(maps))
    lat_ms = latencies_ms(res, first)
    # where the time goes: publish -> monitor receive of each trigger, from the MCAP log
    # (log time = receive time, publish time = the payload's timestamp, one clock)
    trigger_key = f"blower/{next(iter(maps))}/accel/{sensors[-1]}"
    rx_ms = [(m.log_time_ns - m.publish_time_ns) / 1e6 for p in service.stats.mcap_paths
             for m in read_log(p).topic(TOPIC_ACCEL) if m.data.get("key") == trigger_key]
    return {
        "rate_target": rate, "sent": res["sent"], "achieved_put_rate": res["sent"] / res["elapsed_s"],
        "received": received, "overflow": service.stats.queue_overflow,
        "drain_s": drain_s,
        "sustained": (received == res["sent"] and service.stats.queue_overflow == 0
                      and drain_s is not None and drain_s < 0.2),
        "alerts": len(res["alerts"][first]), "triggers": len(res["triggers"][first]),
        "latency_ms": lat_ms, "receive_ms": rx_ms, "mcap_files": [str(p) for p in service.stats.mcap_paths],
    }


def latencies_ms(generated: dict, asset: str) -> list[float]:
    """Publish-to-alert latencies of one trigger asset: k-th alert to k-th trigger, one clock [ms]."""
    return [(a - t) / 1e6 for t, a in zip(generated["triggers"][asset], generated["alerts"][asset])]


def pct(values, q):
    s = sorted(values)
    return s[min(len(s) - 1, int(round(q / 100 * (len(s) - 1))))] if s else float("nan")


def load_parser(description: str, rates: str) -> argparse.ArgumentParser:
    """The load's options (assets, seconds per step, rates stepped through), shared with bench_fleet."""
    p = argparse.ArgumentParser(description=description)
    p.add_argument("--assets", type=int, default=100)
    p.add_argument("--duration", type=float, default=3.0, help="seconds per step")
    p.add_argument("--rates", default=rates, help="samples/s of the steps, comma-separated")
    return p


def main(argv=None) -> int:
    args = load_parser(__doc__.splitlines()[0], "5000,10000,15000,20000,25000,30000").parse_args(argv)
    logging.basicConfig(level=logging.ERROR)
    sys.setswitchinterval(SWITCH_INTERVAL_S)   # as blower-monitor run does
    sensors = ["NDE-accel", "DE-accel"]
    with tempfile.TemporaryDirectory() as tmp_s:
        tmp = Path(tmp_s)
        maps = asset_maps(args.assets, tmp)
        base = next(iter(maps.values()))[0]
        from monitor.rules.excess_response import balance_grade_scale
        scale = balance_grade_scale(MonitorConfig().rules.excess_response.balance_grade_mm_s, base)
        amplitudes = {n: base.predict_acceleration_m_s2(n, 6000.0, scale) for n in sensors}
        print(f"monitor bench: {args.assets} assets x (speed + {len(sensors)} accel), {args.duration} s per step")
        ceiling = raw_ceiling(args.assets, sensors, amplitudes, args.duration)
        print(f"  raw zenoh ceiling: {ceiling:,.0f} msg/s")
        best = met = None
        for rate in [int(r) for r in args.rates.split(",")]:
            r = run_monitor_step(maps, sensors, amplitudes, rate, args.duration, tmp)
            lat, rx = r["latency_ms"], r["receive_ms"]
            print(f"  target {rate:>6}/s: put {r['achieved_put_rate']:>8,.0f}/s, sent {r['sent']}, processed "
                  f"{r['received']}, overflow {r['overflow']}, backlog gone {r['drain_s'] if r['drain_s'] is None else round(r['drain_s'], 2)} s after the load, {'SUSTAINED' if r['sustained'] else 'not sustained'}; "
                  f"alerts {r['alerts']}/{r['triggers']} triggers, latency median {statistics.median(lat) if lat else float('nan'):.2f} ms, "
                  f"p99 {pct(lat, 99):.2f} ms, max {max(lat) if lat else float('nan'):.2f} ms; "
                  f"publish->monitor receive of the triggers median {statistics.median(rx) if rx else float('nan'):.2f} ms, "
                  f"p99 {pct(rx, 99):.2f} ms{'; MEETS THE AIM (p99 < 10 ms)' if r['sustained'] and pct(lat, 99) < 10 else ''}")
            if r["sustained"] and pct(lat, 99) < 10:
                met = r
            if r["sustained"]:
                best = r
            elif r["overflow"] or r["received"] < r["sent"]:
                break
        if best is None:
            print("  no rate sustained")
            return 1
        lat = best["latency_ms"]
        print(f"RESULT sustained {best['achieved_put_rate']:,.0f} samples/s with zero drops "
              f"({best['achieved_put_rate'] / ceiling:.0%} of the raw zenoh ceiling {ceiling:,.0f} msg/s); "
              f"publish-to-alert latency median {statistics.median(lat):.2f} ms, p99 {pct(lat, 99):.2f} ms "
              f"(aim: >= 20 000 samples/s, p99 < 10 ms)")
        if met is not None:
            lat = met["latency_ms"]
            print(f"RESULT highest step with zero drops AND p99 < 10 ms: {met['achieved_put_rate']:,.0f} samples/s "
                  f"(median {statistics.median(lat):.2f} ms, p99 {pct(lat, 99):.2f} ms)")
        else:
            print("RESULT no step had zero drops AND p99 < 10 ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
