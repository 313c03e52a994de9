"""A Zenoh router for a plant without ``zenohd``: ``python -m monitor.router --listen tcp/0.0.0.0:7447``.

``zenohd`` is zenoh's own router and the better choice where it can be installed; it is not in the
package registries this project uses, and a zenoh-python session in router mode routes the same
way (``shared/design/ecosystem-notes.md``, "Zenoh"). Every other process connects to it with
``--connect tcp/ROUTER:7447`` and no other flag: a process that only connects is a client, and a
router routes between clients (README, "Deployment with a Zenoh router").

It logs every session that comes and goes (zenoh's transport events, those of its own ``--connect``
links to other routers included), so a gateway or monitor that never arrives shows in the router's
log too, and a chain of routers shows who is linked to whom. Exits 0 on SIGINT/SIGTERM, 2 on a bad flag.
"""

from __future__ import annotations

import argparse
import logging
import signal
import sys
import threading
from collections.abc import Sequence

import zenoh

from model.clikit import Parser, UsageError, add_logging_args, run_cli, setup_logging

from .zenoh_session import DEFAULT_ENDPOINT, add_session_args, open_session, settings_from_args

#: The name errors and ``--help`` show: the router is run as a module, it has no console script.
PROG = "python -m monitor.router"

log = logging.getLogger("monitor.router")


def build_parser() -> argparse.ArgumentParser:
    p = Parser(prog=PROG,
               description=f"A Zenoh router (a router-mode zenoh session) for the monitor's plant network: the "
                           f"model server, monitors and gateways connect to it with --connect only. Listens on "
                           f"{DEFAULT_ENDPOINT} unless --listen is given. Exits 0 on Ctrl-C (SIGINT) or SIGTERM.")
    add_logging_args(p, default="info")
    add_session_args(p, mode_help="always router (this process is the router); --mode router is accepted, "
                                  "any other mode is refused")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Command line of the router, run inside ``run_cli``: a bad flag is one line and exit 2, an endpoint
    that cannot be opened (a ``ZenohConnectError``, a RuntimeError) one line and exit 1."""
    args = build_parser().parse_args(argv)
    setup_logging(args.log_level)
    if args.mode not in (None, "router"):
        raise UsageError(f"--mode {args.mode}: a router runs in router mode; leave --mode out")
    args.mode = "router"
    settings = settings_from_args(args, role="listen")
    stop = threading.Event()
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, lambda *_: stop.set())
    with open_session(settings, stop=stop, connect_wait_s=None) as session:
        def on_transport(event):   # zenoh thread: log only
            t = event.transport
            what = "opened" if event.kind == zenoh.SampleKind.PUT else "closed"
            log.info("%s %s: session %s", str(t.whatami).lower(), t.zid, what)

        # history: the sessions opened while this one opened are logged too (the routers this one
        # connects to, in a chain of routers), not only those that arrive later
        listener = session.info.declare_transport_events_listener(on_transport, history=True)
        log.info("zenoh router %s listening on %s", session.zid(), ", ".join(settings.listen or (DEFAULT_ENDPOINT,)))
        print("router ready", flush=True)   # for scripts and tests: the listener is up
        while not stop.wait(0.5):
            pass
        listener.undeclare()
    return 0


if __name__ == "__main__":
    sys.exit(run_cli(PROG, main))
