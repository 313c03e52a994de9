"""Offline replay speed (``replay.offline``) beside the live monitor's per-sample path, same process.

Not a test: prints samples/s and ratios. The issue's aim: offline replay at >= 200 000 samples/s,
running the same comparator code as the live monitor. Measured, best of ``--repeat``:

- ``json.loads`` of one logged accelerometer record: a machine-speed baseline;
- live worker path: ``SampleValidator.parse`` of the wire payload + ``Comparator.evaluate`` +
  MCAP writing of sample and prediction (what ``monitor.service`` does per sample, without Zenoh
  and Rerun; ``bench/bench_monitor.py`` measures the rate through Zenoh);
- ``Comparator.evaluate`` alone (the shared code, the floor of any replay);
- offline replay of decoded events (``replay_items``); of the log file (``recover_log`` +
  ``replay_log``, the RESULT line); and of the log file writing ``-o OUT.mcap``.
- the JSON of one hot record (accelerometer sample): the former hand-made f-string formatting
  against ``orjson.dumps`` of the record's dict, which ``monitor.mcap_log`` now uses (same bytes
  for ordinary values; printed with the share of identical records).
- offline replay of a log as the live monitor writes it at this plant's rate: every sample with
  its prediction, a chunk per 0.5 s flush (10 Hz per stream: 15 samples, 25 records per chunk).
  Such small chunks take the reader's per-message path (``monitor.mcap_read``), and the
  predictions are read too, so its samples/s is lower; it is printed so that nobody mistakes the
  RESULT (64 KiB chunks of samples, as ``--offline -o`` and ``simulate`` write them) for it.

Run: ``python bench/bench_replay.py [--samples N] [--repeat K]``.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from _timing import best  # noqa: E402

import model  # noqa: E402
from monitor.comparator import Comparator  # noqa: E402
from monitor.config import MonitorConfig  # noqa: E402
from monitor.events import SpeedSample  # noqa: E402
from monitor.mcap_log import McapLog  # noqa: E402
from monitor.payloads import SampleValidator, asset_infos  # noqa: E402
from monitor.rules.excess_response import balance_grade_scale  # noqa: E402
from replay.live import sample_key, sample_payload  # noqa: E402
from monitor.mcap_read import recover_log  # noqa: E402
from replay.mcap_out import mcap_output  # noqa: E402
from replay.offline import replay_items, replay_log  # noqa: E402
from replay.simulate import build_scenario, simulate  # noqa: E402

TARGET_SAMPLES_PER_S = 200_000


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--samples", type=int, default=200_000, help="samples in the benchmark log")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)

    rmap = model.compute_response_map(model.load_rotor(Path(model.__file__).parent / "rotors" / "air_blower.toml"))
    config = MonitorConfig()
    scale = balance_grade_scale(config.rules.excess_response.balance_grade_mm_s, rmap)
    n_ticks = max(args.samples // (1 + len(rmap.sensor_names)), 100)
    # a long steady run with slow unbalance growth: every sample gets a prediction and a ratio
    scenario = build_scenario("unbalance-growth", rmap, growth_s=0.8 * n_ticks / 10.0, hold_s=0.2 * n_ticks / 10.0)
    events = simulate(scenario, rmap, unbalance_scale=scale, start_ns=1_700_000_000_000_000_000, seed=1)
    n = len(events)
    wire = [(sample_key("blower", e), sample_payload(e, e.timestamp_ns), e.receive_ns) for e in events]

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        log_path = tmp / "bench.mcap"
        with mcap_output(log_path) as out:
            for e in events:
                out.write_sample(e)
        record = json.dumps({"key": None, "asset": rmap.asset, "sensor": "NDE-accel", "timestamp_ns": events[1].timestamp_ns,
                             "receive_ns": events[1].receive_ns, "amplitude_m_s2": 0.0123456789, "kind": "1x-peak",
                             "phase_deg": -12.3456789}, separators=(",", ":")).encode()

        def json_baseline():
            for _ in range(n):
                json.loads(record)

        def live_worker_path():
            validator = SampleValidator.from_config(config, asset_infos({rmap.asset: rmap}))
            comparator = Comparator(config, {rmap.asset: rmap})
            with McapLog(tmp / "live", flush_interval_s=0.5) as mcap:
                for key, payload, rx in wire:
                    event = validator.parse(key, payload, rx)
                    ev = comparator.evaluate(event, rx)
                    mcap.write_sample(event, key)
                    if ev.prediction is not None:
                        mcap.write_prediction(ev.prediction, rx)

        def comparator_only():
            comparator = Comparator(config, {rmap.asset: rmap})
            evaluate = comparator.evaluate
            for e in events:
                evaluate(e, e.receive_ns)

        def offline_events():
            replay_items(events, Comparator(config, {rmap.asset: rmap}))

        def offline_file():
            replay_log(recover_log(log_path).messages, Comparator(config, {rmap.asset: rmap}))

        def read_only():
            recover_log(log_path)

        live_like = McapLog(tmp / "livelike", flush_interval_s=1e9)   # flushed by hand below
        with live_like:
            comparator = Comparator(config, {rmap.asset: rmap})
            for i, e in enumerate(events):
                ev = comparator.evaluate(e, e.receive_ns)
                live_like.write_sample(e, sample_key("blower", e))
                if ev.prediction is not None:
                    live_like.write_prediction(ev.prediction, e.receive_ns)
                if i % 15 == 14:      # 0.5 s at 30 samples/s
                    live_like.flush()
        live_like_path = live_like.path

        def offline_live_like_file():
            replay_log(recover_log(live_like_path).messages, Comparator(config, {rmap.asset: rmap}))

        def offline_file_with_output():
            with mcap_output(tmp / "out.mcap") as out:
                replay_log(recover_log(log_path).messages, Comparator(config, {rmap.asset: rmap}), out)

        rows = [("json.loads of one logged record (baseline)", best(json_baseline, args.repeat)),
                ("live worker path: validate + compare + MCAP", best(live_worker_path, args.repeat)),
                ("Comparator.evaluate alone", best(comparator_only, args.repeat)),
                ("offline replay, decoded events", best(offline_events, args.repeat)),
                ("reading the log (recover_log)", best(read_only, args.repeat)),
                ("offline replay of the log file", best(offline_file, args.repeat)),
                ("offline replay of the log file, -o OUT.mcap", best(offline_file_with_output, args.repeat)),
                ("offline replay of a live-written log (0.5 s chunks)", best(offline_live_like_file, args.repeat))]

    n_speed = sum(1 for e in events if type(e) is SpeedSample)
    print(f"replay bench: {n} samples ({n_speed} speed, {n - n_speed} 1X accel) of the reference rotor, "
          f"best of {args.repeat}")
    live_rate = n / rows[1][1]
    for name, seconds in rows:
        rate = n / seconds
        print(f"  {name:<52} {rate:>11,.0f} samples/s  {1e6 * seconds / n:6.2f} us/sample  "
              f"x{rate / live_rate:5.2f} live path  x{rate / TARGET_SAMPLES_PER_S:5.2f} target")
    offline_rate = n / rows[5][1]
    print(f"RESULT offline replay of a log file: {offline_rate:,.0f} samples/s "
          f"({offline_rate / live_rate:.2f} x the live worker path in this process; "
          f"aim >= {TARGET_SAMPLES_PER_S:,} samples/s; the comparator alone runs {n / rows[2][1]:,.0f} samples/s)")
    _record_json_ratio([e for e in events if type(e) is not SpeedSample], args.repeat)
    return 0


def _record_json_ratio(accel, repeat: int) -> None:
    """Per-record cost of the accelerometer record's JSON, before (hand-formatted) and now (orjson)."""
    import orjson

    key = sample_key("blower", accel[0])
    head = (f'{{"key":{json.dumps(key)},"asset":{json.dumps(accel[0].asset)},"sensor":%s,"timestamp_ns":')
    heads = {a.sensor: head % json.dumps(a.sensor) for a in accel}
    kind = {k: json.dumps(k) for k in ("1x-peak", "overall-rms")}

    def hand_formatted(accel):     # the fast path monitor.mcap_log had before orjson (phase_deg None)
        return [f'{heads[a.sensor]}{a.timestamp_ns},"receive_ns":{a.receive_ns},"amplitude_m_s2":'
                f'{a.amplitude_m_s2!r},"kind":{kind[a.kind]},"phase_deg":null}}'.encode() for a in accel]

    def with_orjson(accel):        # what McapLog.write_accel does now
        dumps, opt = orjson.dumps, orjson.OPT_SERIALIZE_NUMPY
        return [dumps({"key": key, "asset": a.asset, "sensor": a.sensor, "timestamp_ns": a.timestamp_ns,
                       "receive_ns": a.receive_ns, "amplitude_m_s2": a.amplitude_m_s2, "kind": a.kind,
                       "phase_deg": None}, option=opt) for a in accel]

    same = sum(x == y for x, y in zip(hand_formatted(accel), with_orjson(accel)))
    n = len(accel)
    batch = accel[:2000]     # short runs, interleaved, best of many: the machine is shared and noisy
    before = now = float("inf")
    for _ in range(max(10 * repeat, 30)):
        before = min(before, best(lambda: hand_formatted(batch), 1))
        now = min(now, best(lambda: with_orjson(batch), 1))
    before, now = before * n / len(batch), now * n / len(batch)
    print(f"hot record JSON ({n} accelerometer records, {same} byte-identical): hand-formatted "
          f"{1e6 * before / n:.3f} us/record, orjson.dumps {1e6 * now / n:.3f} us/record (ratio {now / before:.2f})")


if __name__ == "__main__":
    sys.exit(main())
