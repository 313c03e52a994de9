"""A Zenoh router for a plant without ``zenohd``: ``python -m monitor.router --listen tcp/0.0.0.0:7447``.

``zenohd`` is zenoh's own router and the better choice where it can be installed; it is not in the
package registries this project uses, and a zenoh-python session in router mode routes the same
way (``shared/design/ecosystem-notes.md``, "Zenoh"). Every other process connects to it with
``--connect tcp/ROUTER:7447`` and no other flag: a process that only connects is a client, and a
router routes between clients (README, "Deployment with a Zenoh router").

It logs every session that comes and goes (zenoh's transport events), so a gateway or monitor that
never arrives shows in the router's log too. Exits 0 on SIGINT/SIGTERM, 2 on a bad flag.
"""

from __future__ import annotations

import argparse
import logging
import signal
import sys
import threading
from collections.abc import Sequence

import zenoh

from .zenoh_session import DEFAULT_ENDPOINT, ZenohConnectError, add_session_args, open_session, settings_from_args

log = logging.getLogger("monitor.router")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m monitor.router",
                                description="A Zenoh router (router-mode session) for the monitor's plant network.")
    add_session_args(p)
    p.add_argument("--log-level", default="INFO", type=str.upper,
                   choices=("DEBUG", "INFO", "WARNING", "ERROR"), help="default INFO")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=args.log_level, format="%(asctime)s %(name)s %(levelname)s %(message)s")
    if args.mode not in (None, "router"):
        print(f"monitor.router: --mode {args.mode}: a router runs in router mode; leave --mode out", file=sys.stderr)
        return 2
    args.mode = "router"
    try:
        settings = settings_from_args(args, role="listen")
    except ValueError as exc:
        print(f"monitor.router: {exc}", file=sys.stderr)
        return 2
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    try:
        with open_session(settings, stop=stop, connect_wait_s=None) as session:
            def on_transport(event):   # zenoh thread: log only
                t = event.transport
                what = "opened" if event.kind == zenoh.SampleKind.PUT else "closed"
                log.info("%s %s: session %s", str(t.whatami).lower(), t.zid, what)

            listener = session.info.declare_transport_events_listener(on_transport)
            log.info("zenoh router %s listening on %s", session.zid(),
                     ", ".join(settings.listen or (DEFAULT_ENDPOINT,)))
            print("router ready", flush=True)   # for scripts and tests: the listener is up
            while not stop.wait(0.5):
                pass
            listener.undeclare()
    except ZenohConnectError as exc:
        print(f"monitor.router: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
