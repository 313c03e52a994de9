"""One place for Zenoh session settings: the shared command-line flags and the ``zenoh.Config``.

Used by the monitor (``blower-monitor run``), the model process (``blower-model serve``) and replay.
Choices and why (``shared/design/ecosystem-notes.md``, section "Zenoh"):

- peer mode by default, multicast scouting off, explicit endpoints: the default configuration listens
  on every interface and scouts by multicast, which a plant network and a test machine both forbid;
- peers do not forward for each other, so the topology is a star with the monitor in the middle: the
  monitor *listens* on :data:`DEFAULT_ENDPOINT` unless told otherwise, and every other process
  (gateways, model process, replay) *connects* to it; a router-mode session is possible with
  ``--mode router`` for larger plants;
- plant samples and alerts are put with congestion control BLOCK (DROP lost 13-48 % at full rate);
  alerts are ``express`` (not batched) because their latency matters and their rate is low; bulk
  samples keep batching for throughput; periodic status may be dropped under congestion.
"""

from __future__ import annotations

import argparse
import json
import logging
import time
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Literal

import zenoh

log = logging.getLogger(__name__)

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"
DEFAULT_PREFIX = "blower"
Mode = Literal["peer", "client", "router"]
#: How long a BLOCKed ``put`` may wait for a congested link before zenoh closes it [us].
BLOCK_WAIT_BEFORE_CLOSE_US = 5_000_000


@dataclass(frozen=True)
class SessionSettings:
    """What a process needs to open its Zenoh session.

    ``role`` decides the default endpoint when neither ``connect`` nor ``listen`` is given:
    ``"listen"`` for the hub (the monitor), ``"connect"`` for everything that talks to it.
    """

    mode: Mode = "peer"
    connect: tuple[str, ...] = ()
    listen: tuple[str, ...] = ()
    role: Literal["listen", "connect"] = "connect"
    zenoh_config_file: str | None = None
    extra_json5: dict = field(default_factory=dict)

    def endpoints(self) -> tuple[tuple[str, ...], tuple[str, ...]]:
        """(connect, listen) endpoints after applying the role's default."""
        if self.connect or self.listen or self.zenoh_config_file:
            return self.connect, self.listen
        if self.role == "listen" or self.mode == "router":
            return (), (DEFAULT_ENDPOINT,)
        return (DEFAULT_ENDPOINT,), ()


def add_session_args(parser: argparse.ArgumentParser, *, config_help: str | None = None) -> None:
    """Add the shared flags ``--mode``, ``--connect``, ``--listen`` (repeatable), ``--zenoh-config``
    and, when ``config_help`` is given, ``--config FILE`` (the process's own TOML file)."""
    g = parser.add_argument_group("zenoh")
    g.add_argument("--mode", choices=("peer", "client", "router"), default=None,
                   help="zenoh session mode (default: peer)")
    g.add_argument("--connect", "-e", action="append", default=None, metavar="ENDPOINT",
                   help=f"zenoh locator to connect to, may repeat (e.g. {DEFAULT_ENDPOINT})")
    g.add_argument("--listen", "-l", action="append", default=None, metavar="ENDPOINT",
                   help="zenoh locator to listen on, may repeat")
    g.add_argument("--zenoh-config", default=None, metavar="FILE",
                   help="a zenoh JSON5 configuration file; the flags above override it")
    if config_help is not None:
        parser.add_argument("--config", "-c", default=None, metavar="FILE", help=config_help)


def settings_from_args(args: argparse.Namespace, *, role: Literal["listen", "connect"],
                       file_table: dict | None = None) -> SessionSettings:
    """Flags override the ``[zenoh]`` table of a config file (keys ``mode``, ``connect``, ``listen``)."""
    table = dict(file_table or {})
    unknown = set(table) - {"mode", "connect", "listen", "zenoh_config"}
    if unknown:
        raise ValueError(f"[zenoh]: unknown key(s) {sorted(unknown)}; allowed: mode, connect, listen, zenoh_config")
    mode = getattr(args, "mode", None) or table.get("mode", "peer")
    if mode not in ("peer", "client", "router"):
        raise ValueError(f"[zenoh] mode: {mode!r} is not one of peer, client, router")
    connect = getattr(args, "connect", None) or table.get("connect", [])
    listen = getattr(args, "listen", None) or table.get("listen", [])
    return SessionSettings(
        mode=mode,
        connect=tuple(_check_endpoints("connect", connect)),
        listen=tuple(_check_endpoints("listen", listen)),
        role=role,
        zenoh_config_file=getattr(args, "zenoh_config", None) or table.get("zenoh_config"),
    )


def _check_endpoints(name: str, endpoints) -> list[str]:
    if isinstance(endpoints, str):
        endpoints = [endpoints]
    out = []
    for e in endpoints:
        if not isinstance(e, str) or "/" not in e:
            raise ValueError(f"zenoh {name} endpoint {e!r} is not a locator like {DEFAULT_ENDPOINT!r}")
        out.append(e)
    return out


def build_config(settings: SessionSettings) -> zenoh.Config:
    """A ``zenoh.Config`` with explicit endpoints and multicast scouting off."""
    conf = zenoh.Config.from_file(settings.zenoh_config_file) if settings.zenoh_config_file else zenoh.Config()
    connect, listen = settings.endpoints()
    conf.insert_json5("mode", json.dumps(settings.mode))
    conf.insert_json5("scouting/multicast/enabled", "false")
    if connect or not settings.zenoh_config_file:
        conf.insert_json5("connect/endpoints", json.dumps(list(connect)))
    if listen or not settings.zenoh_config_file:
        conf.insert_json5("listen/endpoints", json.dumps(list(listen)))
    conf.insert_json5("transport/link/tx/queue/congestion_control/block/wait_before_close",
                      str(BLOCK_WAIT_BEFORE_CLOSE_US))
    for key, value in settings.extra_json5.items():
        conf.insert_json5(key, json.dumps(value))
    return conf


def open_session(settings: SessionSettings) -> zenoh.Session:
    """Open a session; use it as ``with open_session(s) as session:`` so it is always closed
    (a process with a live callback subscriber that never closes its session hangs at exit)."""
    zenoh.init_log_from_env_or("error")   # Rust-side errors are silent otherwise
    connect, listen = settings.endpoints()
    log.info("zenoh %s session, connect=%s listen=%s", settings.mode, list(connect), list(listen))
    return zenoh.open(build_config(settings))


# -- publisher options -----------------------------------------------------------------------------
def sample_publisher_options() -> dict:
    """Options for plant samples (speed, accel): BLOCK so nothing is lost, batched for throughput."""
    return {"congestion_control": zenoh.CongestionControl.BLOCK, "express": False,
            "encoding": zenoh.Encoding.APPLICATION_JSON}


def alert_publisher_options() -> dict:
    """Options for alert transitions: BLOCK and express (latency matters, rate is low)."""
    return {"congestion_control": zenoh.CongestionControl.BLOCK, "express": True,
            "priority": zenoh.Priority.INTERACTIVE_HIGH, "encoding": zenoh.Encoding.APPLICATION_JSON}


def status_publisher_options() -> dict:
    """Options for periodic status and model info: losing one under congestion is harmless."""
    return {"congestion_control": zenoh.CongestionControl.DROP, "express": True,
            "encoding": zenoh.Encoding.APPLICATION_JSON}


def wait_for_matching(publishers: Iterable[zenoh.Publisher] | zenoh.Publisher, timeout_s: float) -> bool:
    """Wait (bounded) until every publisher has a matching subscriber; a ``put`` before that may be lost.

    Returns whether all matched within ``timeout_s``.
    """
    if isinstance(publishers, zenoh.Publisher):
        publishers = [publishers]
    pending = list(publishers)
    deadline = time.monotonic() + timeout_s
    while pending and time.monotonic() < deadline:
        pending = [p for p in pending if not p.matching_status.matching]
        if pending:
            time.sleep(0.01)
    return not pending
