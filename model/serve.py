"""``blower-model serve``: the model process that hands each rotor's response map to the monitor.

For every rotor file it precomputes the response map once (``model.compute_response_map``), then
- answers ``get`` on ``PREFIX/ASSET/model/map`` with ``ResponseMap.to_bytes()`` (``.npz``, no pickles);
- publishes ``PREFIX/ASSET/model/info`` (JSON) at start and every ``info_period_s``: critical speeds,
  amplification factors, the API 684 required separation margins (``model.api684``,
  ``standards.md`` "Critical speeds") and the map's content hash, so a monitor can tell when the map
  it holds is out of date. The info is also answered on ``get``.

Zenoh is imported here only (``import model`` must not import it). Query callbacks only enqueue;
the serving loop replies (``shared/design/style.md``: no Zenoh calls inside callbacks).
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import queue
import signal
import sys
import threading
import time
from collections.abc import Sequence
from pathlib import Path

from .api684 import required_separation_margin_pct

log = logging.getLogger(__name__)

DEFAULT_PREFIX = "blower"
#: How often the info is re-published for monitors that start later [s].
DEFAULT_INFO_PERIOD_S = 5.0


def map_key(prefix: str, asset: str) -> str:
    return f"{prefix}/{asset}/model/map"


def info_key(prefix: str, asset: str) -> str:
    return f"{prefix}/{asset}/model/info"


def _finite(x: float):
    x = float(x)
    return x if math.isfinite(x) else None


def model_info(response_map) -> dict:
    """The JSON-able ``model/info`` payload of one map (speeds [rpm], margins [%])."""
    working = float(response_map.working_speed_rpm)
    criticals = [float(n) for n in response_map.critical_speeds_rpm]
    afs = [float(a) for a in response_map.amplification_factors]
    below = [n < working for n in criticals]
    return {
        "asset": response_map.asset,
        "map_hash": response_map.content_hash,
        "working_speed_rpm": working,
        "sensors": list(response_map.sensor_names),
        "critical_speeds_rpm": criticals,
        "amplification_factors": [_finite(a) for a in afs],
        "half_power_speeds_rpm": [[_finite(n1), _finite(n2)] for n1, n2 in response_map.half_power_speeds_rpm],
        "critical_below_operating": below,
        "required_separation_margins_pct": [required_separation_margin_pct(a, b) for a, b in zip(afs, below)],
        "timestamp_ns": time.time_ns(),
    }


def precompute_maps(rotor_paths: Sequence[str | Path]) -> dict:
    """``{asset: ResponseMap}`` for the given rotor files. Raises ``RotorFileError`` naming the file,
    ``ValueError`` when two files describe the same asset."""
    from . import compute_response_map, load_rotor

    maps = {}
    for path in rotor_paths:
        t0 = time.perf_counter()
        rmap = compute_response_map(load_rotor(path, two_plane=True))  # anisotropic: the two-plane map
        if rmap.asset in maps:
            raise ValueError(f"{path}: asset {rmap.asset!r} is already served from another rotor file")
        maps[rmap.asset] = rmap
        log.info("%s: asset %r, map %s, criticals %s rpm (%.2f s)", path, rmap.asset, rmap.content_hash,
                 ", ".join(f"{n:.0f}" for n in rmap.critical_speeds_rpm), time.perf_counter() - t0)
    return maps


def serve_maps(session, maps: dict, prefix: str = DEFAULT_PREFIX, *, stop: threading.Event,
               info_period_s: float = DEFAULT_INFO_PERIOD_S, ready: threading.Event | None = None) -> int:
    """Serve ``maps`` on an open session until ``stop`` is set. Returns the number of queries answered."""
    from monitor.zenoh_session import status_publisher_options

    pending: queue.Queue = queue.Queue(maxsize=1024)
    payload_of: dict[str, bytes] = {}
    handles = []
    infos = {asset: model_info(m) for asset, m in maps.items()}

    def enqueuer(asset: str, what: str):
        # a get on "P/*/model/map" reaches every asset's queryable with that wildcard key, so the
        # queryable (not the query) says which asset to answer for
        def enqueue(query):
            try:
                pending.put_nowait((asset, what, query))
            except queue.Full:
                pass   # the querier times out and retries; never block a zenoh thread
        return enqueue

    for asset, rmap in maps.items():
        payload_of[asset] = rmap.to_bytes()
        handles.append(session.declare_queryable(map_key(prefix, asset), enqueuer(asset, "map"), complete=True))
        handles.append(session.declare_queryable(info_key(prefix, asset), enqueuer(asset, "info"), complete=True))
    publishers = {asset: session.declare_publisher(info_key(prefix, asset), **status_publisher_options())
                  for asset in maps}
    if ready is not None:
        ready.set()
    answered = 0
    next_info = 0.0
    try:
        while not stop.is_set():
            now = time.monotonic()
            if now >= next_info:
                for asset, pub in publishers.items():
                    infos[asset]["timestamp_ns"] = time.time_ns()
                    pub.put(json.dumps(infos[asset]).encode())
                next_info = now + info_period_s
            try:
                item = pending.get(timeout=0.1)
            except queue.Empty:
                continue
            asset, what, query = item
            try:
                if what == "map":
                    query.reply(map_key(prefix, asset), payload_of[asset], encoding="application/octet-stream")
                else:
                    infos[asset]["timestamp_ns"] = time.time_ns()
                    query.reply(info_key(prefix, asset), json.dumps(infos[asset]).encode(),
                                encoding="application/json")
                answered += 1
            except Exception as exc:   # noqa: BLE001 - a querier that went away must not stop the server
                log.warning("could not answer %s query for %s: %s", what, asset, exc)
            finally:
                query.drop()   # ends the reply stream: the querier's get completes now, not at its timeout
    finally:
        for h in handles:
            h.undeclare()
        for p in publishers.values():
            p.undeclare()
    return answered


def serve(rotor_paths: Sequence[str | Path], prefix: str = DEFAULT_PREFIX, connect: Sequence[str] = (),
          listen: Sequence[str] = (), *, mode: str | None = None, stop: threading.Event | None = None,
          info_period_s: float = DEFAULT_INFO_PERIOD_S, ready: threading.Event | None = None,
          zenoh_config: str | None = None) -> int:
    """Precompute the maps of ``rotor_paths`` and serve them until ``stop`` is set (forever if None).

    ``connect``/``listen``: Zenoh locators; with neither, the process connects to the monitor's
    default endpoint (``monitor.zenoh_session.DEFAULT_ENDPOINT``). ``mode`` None: a client when it
    only connects (to a router or a listening monitor), a peer when it listens. It waits for its
    endpoint as long as it runs (warning while nothing answers), so it may start before the router.
    """
    from monitor.zenoh_session import SessionSettings, open_session

    maps = precompute_maps(rotor_paths)
    settings = SessionSettings(mode=mode, connect=tuple(connect), listen=tuple(listen), role="connect",
                               zenoh_config_file=zenoh_config)
    stop = stop if stop is not None else threading.Event()
    with open_session(settings, stop=stop, connect_wait_s=None) as session:
        log.info("serving %d map(s) under %s/*/model/map", len(maps), prefix)
        return serve_maps(session, maps, prefix, stop=stop, info_period_s=info_period_s, ready=ready)


def build_parser() -> argparse.ArgumentParser:
    from monitor.zenoh_session import add_session_args, key_prefix

    from .clikit import Parser, add_logging_args, positive_seconds

    p = Parser(prog="blower-model serve", description="Serve the response maps of rotor files over Zenoh.")
    p.add_argument("rotors", nargs="+", metavar="ROTOR", help="rotor file(s) (TOML) whose maps to serve")
    p.add_argument("--prefix", type=key_prefix, default=DEFAULT_PREFIX, help="key prefix (default: %(default)s)")
    p.add_argument("--info-period", type=positive_seconds, default=DEFAULT_INFO_PERIOD_S, metavar="S",
                   help="re-publish model/info every S seconds (default: %(default)s)")
    add_logging_args(p, default="info")
    add_session_args(p)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Command line of ``blower-model serve`` (``argv`` without the ``serve`` word), run inside
    ``blower-model``'s ``run_cli``: exits 0 on SIGINT/SIGTERM; a bad rotor file or flag raises a
    ValueError (one line, exit 2), a Zenoh endpoint that cannot be opened a ZenohConnectError (exit 1)."""
    from monitor.zenoh_session import StoppedBeforeConnect, settings_from_args

    from .clikit import setup_logging

    args = build_parser().parse_args(argv)
    setup_logging(args.log_level)
    settings = settings_from_args(args, role="connect")
    stop = threading.Event()
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, lambda *_: stop.set())
    try:
        serve(args.rotors, args.prefix, settings.connect, settings.listen, mode=settings.mode, stop=stop,
              info_period_s=args.info_period, zenoh_config=settings.zenoh_config_file)
    except StoppedBeforeConnect as exc:
        print(f"blower-model serve: {exc}; nothing was served", file=sys.stderr, flush=True)
    return 0


if __name__ == "__main__":
    from .clikit import run_cli

    sys.exit(run_cli("blower-model serve", main))
