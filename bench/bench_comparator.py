"""Per-sample cost of validation (``monitor.payloads``) and of the comparator (``monitor.comparator``).

Not a test: prints microseconds per sample and ratios against baselines measured in the same
process (``json.loads`` of the same payload; a bare ``np.interp`` scalar call), so that numbers from
different machines compare. The monitor's aim is 20 000 samples/s on 2 cores through validation,
comparator, MCAP and Rerun: 50 us per sample for everything.

Run: ``python bench/bench_comparator.py [--samples N]``. Uses the reference rotor's map when the
model can compute it, else a synthetic two-resonance map.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from monitor.comparator import Comparator
from monitor.config import MonitorConfig
from monitor.payloads import SampleValidator, asset_infos, parse_sample


def reference_map():
    import model

    rotor = model.load_rotor(model.__path__[0] + "/rotors/air_blower.toml")
    return model.compute_response_map(rotor)


def per_call_us(fn, items, repeat=3) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        for item in items:
            fn(*item)
        best = min(best, (time.perf_counter() - t0) / len(items))
    return best * 1e6


def main(n_samples: int) -> None:
    rmap = reference_map()
    asset = rmap.asset
    sensors = [s for s, q in zip(rmap.sensor_names, rmap.sensor_quantities) if q == "acceleration"]
    infos = asset_infos({asset: rmap})
    config = MonitorConfig()
    t0 = 1_700_000_000_000_000_000
    dt = 100_000_000 // (1 + len(sensors))
    # a run-up 0 -> working speed then steady running, 10 Hz per stream, samples interleaved
    raw = []
    n_steps = n_samples // (1 + len(sensors))
    for i in range(n_steps):
        speed = min(rmap.working_speed_rpm, 10.0 * i)
        now = t0 + i * 100_000_000
        raw.append((f"blower/{asset}/speed", json.dumps({"timestamp_ns": now, "speed_rpm": speed}).encode(), now))
        amp = rmap.predict_acceleration_m_s2(sensors[0], speed, 2.0)
        for k, sensor in enumerate(sensors):
            raw.append((f"blower/{asset}/accel/{sensor}",
                        json.dumps({"timestamp_ns": now, "amplitude_m_s2": amp, "kind": "1x-peak",
                                    "phase_deg": 12.5}).encode(), now + (k + 1) * dt))
    payloads = [(p,) for _, p, _ in raw]
    json_us = per_call_us(json.loads, payloads)
    parse_us = per_call_us(lambda k, p, t: parse_sample(k, p, t, infos), raw)
    validator = SampleValidator(infos)
    validate_us = per_call_us(validator.parse, raw, repeat=1)
    events = [(SampleValidator(infos).parse(k, p, t), t) for k, p, t in raw]

    def fresh_comparator_run(_):
        comparator = Comparator(config, {asset: rmap})
        ev = comparator.evaluate
        t_start = time.perf_counter()
        for event, now in events:
            ev(event, now)
        return (time.perf_counter() - t_start) / len(events) * 1e6

    eval_us = min(fresh_comparator_run(None) for _ in range(3))

    only_events = [event for event, _now in events]
    only_now = [now for _event, now in events]

    def fresh_batch_run(size):
        comparator = Comparator(config, {asset: rmap})
        batch = comparator.evaluate_batch
        t_start = time.perf_counter()
        for start in range(0, len(events), size):
            batch(only_events[start:start + size], only_now[start:start + size])
        return (time.perf_counter() - t_start) / len(events) * 1e6

    batch_us = {size: min(fresh_batch_run(size) for _ in range(3)) for size in (64, 1024, 4096)}
    grid = rmap.speed_rpm
    amp = np.abs(rmap.acceleration_m_s2[0])
    speeds = [(float(s),) for s in np.linspace(grid[0], grid[-1], 20000)]
    interp_us = per_call_us(lambda s: np.interp(s, grid, amp), speeds)
    print(f"samples: {len(raw)} (map {rmap.content_hash}, {grid.size} grid speeds)")
    print(f"json.loads baseline           {json_us:6.2f} us/sample")
    print(f"parse_sample                  {parse_us:6.2f} us/sample  ({parse_us / json_us:.2f} x json.loads)")
    print(f"SampleValidator.parse         {validate_us:6.2f} us/sample  ({validate_us / json_us:.2f} x json.loads)")
    print(f"np.interp scalar baseline     {interp_us:6.2f} us/call")
    print(f"Comparator.evaluate (1 event) {eval_us:6.2f} us/sample  ({eval_us / interp_us:.2f} x np.interp, "
          f"{eval_us / json_us:.2f} x json.loads)")
    for size, us in batch_us.items():
        print(f"Comparator.evaluate_batch({size:4d}) {us:6.2f} us/sample  ({us / interp_us:.2f} x np.interp, "
              f"{us / json_us:.2f} x json.loads, {eval_us / us:.2f} x faster than one at a time)")
    fleet_us = fleet_batch_us(rmap, sensors, config, n_samples)
    for shape, us in fleet_us.items():
        print(f"100 assets, {shape:<22} {us:6.2f} us/sample  ({us / batch_us[1024]:.2f} x one asset's batch of 1024)")
    total = validate_us + batch_us[1024]
    print(f"validation + batch of 1024    {total:6.2f} us/sample = {1e6 / total:,.0f} samples/s on one core")


def fleet_batch_us(rmap, sensors, config, n_samples: int) -> dict:
    """``evaluate_batch`` per sample [us] for 100 assets (copies of the map) at a steady speed, in
    the live worker's shape (a batch of 300: ~3 samples of each asset, whose per-asset set-up
    is not amortised) and in offline's (batches of 4096 of all assets)."""
    import dataclasses

    maps = {f"b{i:03d}": dataclasses.replace(rmap, asset=f"b{i:03d}", content_hash="") for i in range(100)}
    infos = asset_infos(maps)
    validator = SampleValidator(infos)
    t0 = 1_700_000_000_000_000_000
    amp = rmap.predict_acceleration_m_s2(sensors[0], 6000.0, 2.0)
    events, nows = [], []
    for i in range(max(n_samples // (100 * (1 + len(sensors))), 10)):
        now = t0 + i * 100_000_000
        for asset in maps:
            events.append(validator.parse(f"blower/{asset}/speed", json.dumps(
                {"timestamp_ns": now, "speed_rpm": 6000.0}).encode(), now))
            nows.append(now)
            for k, sensor in enumerate(sensors):
                events.append(validator.parse(f"blower/{asset}/accel/{sensor}", json.dumps(
                    {"timestamp_ns": now, "amplitude_m_s2": amp, "kind": "1x-peak"}).encode(), now + k + 1))
                nows.append(now + k + 1)

    def run(size):
        comparator = Comparator(config, maps)
        t_start = time.perf_counter()
        for start in range(0, len(events), size):
            comparator.evaluate_batch(events[start:start + size], nows[start:start + size])
        return (time.perf_counter() - t_start) / len(events) * 1e6

    return {"live batches of 300": min(run(300) for _ in range(3)), "batches of 4096": min(run(4096) for _ in range(3))}


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=60000)
    main(parser.parse_args().samples)
