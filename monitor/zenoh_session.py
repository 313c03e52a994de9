"""One place for Zenoh session settings: the shared command-line flags, their validation, the
``zenoh.Config`` and opening a session (with what to say when nobody answers).

Used by the monitor (``blower-monitor run``), the model process (``blower-model serve``), replay and
the router helper (``python -m monitor.router``). Choices and why (``shared/design/ecosystem-notes.md``,
section "Zenoh"):

- multicast scouting off and explicit endpoints by default: the default configuration listens on
  every interface and scouts by multicast, which a plant network and a test machine both forbid;
- mode: ``--mode`` when given; otherwise a process that only connects (``--connect`` and no
  ``--listen``) is a **client**, every other one a peer. Behind a router, peers that do not listen
  get nothing from each other (measured with eclipse-zenoh 1.10.2: a peer to peer put through a
  router delivered 0 of 50, client to client, client to peer and peer to client 50 of 50), and a
  client also works against a listening peer, so one rule serves both topologies: the demo's star
  (the monitor listens on :data:`DEFAULT_ENDPOINT`, the others connect) and a plant with a router;
- a ``--zenoh-config`` file is respected as given: the flags override only what they name, and the
  built-in defaults (scouting off, explicit endpoints) apply only without a file;
- plant samples and alerts are put with congestion control BLOCK (DROP lost 13-48 % at full rate);
  alerts are ``express`` (not batched) because their latency matters and their rate is low; bulk
  samples keep batching for throughput; periodic status may be dropped under congestion.
"""

from __future__ import annotations

import argparse
import ipaddress
import json
import logging
import os
import re
import threading
import time
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Literal

import zenoh

from .keys import DEFAULT_PREFIX, prefix_problem

log = logging.getLogger(__name__)

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"
Mode = Literal["peer", "client", "router"]
MODES = ("peer", "client", "router")
#: Protocols a locator may name (zenoh's transports); ``unixsock-stream`` takes a path, the rest HOST:PORT.
PROTOCOLS = ("tcp", "udp", "tls", "quic", "ws", "unixsock-stream")
#: How long a BLOCKed ``put`` may wait for a congested link before zenoh closes it [us].
BLOCK_WAIT_BEFORE_CLOSE_US = 5_000_000
#: Pause between client connection attempts [s]. Each attempt is zenoh's default one (``connect/
#: timeout_ms`` unset): with a timeout set, a client given two endpoints whose first was silent
#: never tried the second (measured, zenoh 1.10.2).
CLIENT_RETRY_S = 1.0
#: A process that cannot reach its ``--connect`` endpoint says so again at most this often [s].
UNREACHED_WARN_PERIOD_S = 30.0
#: How long a peer waits after opening for its ``--connect`` endpoints before it warns [s].
PEER_LINK_WAIT_S = 2.0
#: How long a command that does not serve (replay, the demo's listener) waits for its endpoint [s].
DEFAULT_CONNECT_WAIT_S = 10.0


class ZenohSettingsError(ValueError):
    """A bad ``--connect``/``--listen`` locator, ``--mode`` or ``--zenoh-config`` file (exit 2).
    The message is ``f"{flag} {detail}"``: the flag, the value, what is wrong and an example."""

    def __init__(self, flag: str, detail: str):
        super().__init__(f"{flag} {detail}")
        self.flag, self.detail = flag, detail


class ZenohConnectError(RuntimeError):
    """The session could not be opened: nothing answered at the endpoints, or a listen endpoint is
    taken (exit 1). The message names the endpoints."""


class StoppedBeforeConnect(ZenohConnectError):
    """The process was told to stop (SIGINT, SIGTERM) while its client still waited for a router:
    the user's stop, not a failure; nothing was opened, so there is nothing to finish (exit 0)."""


# -- validation ----------------------------------------------------------------------------------
def key_prefix(text: str) -> str:
    """An argparse ``type`` for ``--prefix``: the first chunks of every key (``PREFIX/ASSET/...``)."""
    problem = prefix_problem(text)
    if problem is not None:
        raise argparse.ArgumentTypeError(f"{text!r} is not a key prefix: {problem}; e.g. {DEFAULT_PREFIX}")
    return text


def locator_problem(value, *, listen: bool = False) -> str | None:
    """Why ``value`` is not a zenoh locator ``PROTO/HOST:PORT`` (``unixsock-stream/PATH``), or None.

    A port is 1..65535; a listen locator may also give 0 (any free port). Zenoh's own
    ``?metadata`` and ``#config`` suffixes are allowed.
    """
    if not isinstance(value, str) or not value.strip():
        return "empty or not a string"
    proto, sep, address = value.partition("/")
    if not sep:
        return "no protocol"
    if proto not in PROTOCOLS:
        return f"unknown protocol {proto!r} (one of {', '.join(PROTOCOLS)})"
    address = address.split("?", 1)[0].split("#", 1)[0]
    if proto == "unixsock-stream":
        return None if address else "no socket path"
    host, colon, port = address.rpartition(":")
    if not colon:
        return "no port"
    if not host:
        return "no host"
    if host.startswith("["):
        if not host.endswith("]"):
            return f"unclosed IPv6 address {host!r}"
        try:
            ipaddress.IPv6Address(host[1:-1])
        except ValueError:
            return f"bad IPv6 address {host!r}"
    elif ":" in host:
        return "an IPv6 address needs brackets, e.g. tcp/[::1]:7447"
    if not port.isdigit() or not (0 if listen else 1) <= int(port) <= 65535:
        return f"port {port!r} is not {'0..' if listen else '1..'}65535"
    return None


def check_locator(flag: str, value, *, listen: bool = False) -> str:
    """``value`` if it is a locator, else :class:`ZenohSettingsError` naming ``flag`` and the value."""
    problem = locator_problem(value, listen=listen)
    if problem is not None:
        raise ZenohSettingsError(flag, f"{value!r}: not a zenoh locator PROTO/HOST:PORT ({problem}); "
                                       f"e.g. {flag} {DEFAULT_ENDPOINT}")
    return value


_RUST_LOCATION = re.compile(r"\s+at\s+\S+\.rs:\d+\.?")


def _zenoh_message(exc: BaseException) -> str:
    """A zenoh error on one line without its Rust source locations (" at /.../tcp.rs:61.", nested)."""
    return _RUST_LOCATION.sub("", " ".join(str(exc).split())).rstrip(" .!")


def load_zenoh_config(path: str, flag: str = "--zenoh-config") -> zenoh.Config:
    """The ``zenoh.Config`` of a JSON5 file, or :class:`ZenohSettingsError` naming the file and why."""
    if not os.path.isfile(path):
        why = "is a directory" if os.path.isdir(path) else "no such file"
        raise ZenohSettingsError(flag, f"{path}: {why}; give a zenoh JSON5 configuration file")
    try:
        return zenoh.Config.from_file(path)
    except zenoh.ZError as exc:
        raise ZenohSettingsError(flag, f"{path}: not a valid zenoh configuration: {_zenoh_message(exc)}") from None


def _argparse_type(check):
    """An argparse ``type=`` from a checker: the error is argparse's one usage error (exit 2), which
    names the flag itself."""
    def convert(text: str):
        try:
            return check(text)
        except ZenohSettingsError as exc:
            raise argparse.ArgumentTypeError(exc.detail) from None
    convert.__name__ = check.__name__
    return convert


def _zenoh_config_arg(path: str) -> str:
    load_zenoh_config(path)     # read now: a bad file is a usage error before any work
    return path


@dataclass(frozen=True)
class SessionSettings:
    """What a process needs to open its Zenoh session.

    ``mode`` None: decided by :meth:`effective_mode` (client when it only connects, else peer).
    ``role`` decides the default endpoint when neither ``connect`` nor ``listen`` is given:
    ``"listen"`` for the hub (the monitor), ``"connect"`` for everything that talks to it.
    Locators are checked here, so every way of building settings refuses a bad one.
    """

    mode: Mode | None = None
    connect: tuple[str, ...] = ()
    listen: tuple[str, ...] = ()
    role: Literal["listen", "connect"] = "connect"
    zenoh_config_file: str | None = None
    extra_json5: dict = field(default_factory=dict)

    def __post_init__(self):
        if self.mode is not None and self.mode not in MODES:
            raise ZenohSettingsError("--mode", f"{self.mode!r}: not one of {', '.join(MODES)}")
        for e in self.connect:
            check_locator("--connect", e)
        for e in self.listen:
            check_locator("--listen", e, listen=True)

    def endpoints(self) -> tuple[tuple[str, ...], tuple[str, ...]]:
        """(connect, listen) endpoints after applying the role's default."""
        if self.connect or self.listen or self.zenoh_config_file:
            return self.connect, self.listen
        if self.role == "listen" or self.mode == "router":
            return (), (DEFAULT_ENDPOINT,)
        return (DEFAULT_ENDPOINT,), ()

    def effective_mode(self) -> Mode | None:
        """The mode to set: the given one; None with a config file (the file decides); otherwise
        client for a process that only connects, peer for one that listens."""
        if self.mode is not None:
            return self.mode
        if self.zenoh_config_file:
            return None
        connect, listen = self.endpoints()
        return "client" if connect and not listen else "peer"


def add_session_args(parser: argparse.ArgumentParser, *, config_help: str | None = None,
                     mode_help: str = "zenoh session mode (default: client when only --connect is given, "
                                      "else peer)") -> None:
    """Add the shared flags ``--mode``, ``--connect``, ``--listen`` (repeatable), ``--zenoh-config``
    and, when ``config_help`` is given, ``--config FILE`` (the process's own TOML file).
    Locators and the zenoh configuration file are checked while parsing. ``mode_help``: for a process
    whose mode is fixed (the router)."""
    g = parser.add_argument_group("zenoh")
    g.add_argument("--mode", choices=MODES, default=None, help=mode_help)
    g.add_argument("--connect", "-e", action="append", default=None, metavar="ENDPOINT",
                   type=_argparse_type(lambda text: check_locator("--connect", text)),
                   help=f"zenoh locator PROTO/HOST:PORT to connect to (a router or a listening monitor), "
                        f"may repeat (e.g. {DEFAULT_ENDPOINT})")
    g.add_argument("--listen", "-l", action="append", default=None, metavar="ENDPOINT",
                   type=_argparse_type(lambda text: check_locator("--listen", text, listen=True)),
                   help="zenoh locator PROTO/HOST:PORT to listen on, may repeat")
    g.add_argument("--zenoh-config", default=None, metavar="FILE",
                   type=_argparse_type(_zenoh_config_arg),
                   help="a zenoh JSON5 configuration file, used as given; the flags above override only "
                        "what they name")
    if config_help is not None:
        parser.add_argument("--config", "-c", default=None, metavar="FILE", help=config_help)


def settings_from_args(args: argparse.Namespace, *, role: Literal["listen", "connect"],
                       file_table: dict | None = None) -> SessionSettings:
    """Flags override the ``[zenoh]`` table of a config file (keys ``mode``, ``connect``, ``listen``,
    ``zenoh_config``). Raises :class:`ZenohSettingsError` (a ``ValueError``) naming the bad value."""
    table = dict(file_table or {})
    unknown = set(table) - {"mode", "connect", "listen", "zenoh_config"}
    if unknown:
        raise ZenohSettingsError("[zenoh]", f"unknown key(s) {sorted(unknown)}; allowed: mode, connect, listen, "
                                            f"zenoh_config")
    mode = getattr(args, "mode", None) or table.get("mode")
    if mode is not None and mode not in MODES:
        raise ZenohSettingsError("[zenoh] mode:", f"{mode!r} is not one of {', '.join(MODES)}")
    connect = getattr(args, "connect", None) or table.get("connect", [])
    listen = getattr(args, "listen", None) or table.get("listen", [])
    config_file = getattr(args, "zenoh_config", None) or table.get("zenoh_config")
    if config_file:
        load_zenoh_config(config_file)
    return SessionSettings(mode=mode, connect=tuple(_as_list(connect)), listen=tuple(_as_list(listen)),
                           role=role, zenoh_config_file=config_file)


def _as_list(endpoints) -> list:
    return [endpoints] if isinstance(endpoints, str) else list(endpoints)


def build_config(settings: SessionSettings) -> zenoh.Config:
    """The ``zenoh.Config`` of ``settings``.

    Without a file: explicit endpoints, multicast scouting off, the effective mode. With a file: the
    file as given, and only what the settings name on top of it (mode, connect, listen).
    """
    own = settings.zenoh_config_file is None
    conf = zenoh.Config() if own else load_zenoh_config(settings.zenoh_config_file)
    connect, listen = settings.endpoints()
    mode = settings.effective_mode()
    if mode is not None:
        conf.insert_json5("mode", json.dumps(mode))
    if connect or own:
        conf.insert_json5("connect/endpoints", json.dumps(list(connect)))
    if listen or own:
        conf.insert_json5("listen/endpoints", json.dumps(list(listen)))
    if own:
        conf.insert_json5("scouting/multicast/enabled", "false")
        conf.insert_json5("transport/link/tx/queue/congestion_control/block/wait_before_close",
                          str(BLOCK_WAIT_BEFORE_CLOSE_US))
    for key, value in settings.extra_json5.items():
        conf.insert_json5(key, json.dumps(value))
    return conf


def _endpoints_of(conf: zenoh.Config) -> tuple[str, list[str], list[str]]:
    """(mode, connect, listen) of a config; zenoh keeps some values per mode (``{"peer": [...]}``)."""
    mode = json.loads(conf.get_json("mode")) or "peer"

    def value(key):
        v = json.loads(conf.get_json(key))
        return list((v.get(mode) if isinstance(v, dict) else v) or [])

    return mode, value("connect/endpoints"), value("listen/endpoints")


def configured_endpoints(settings: SessionSettings) -> tuple[str, list[str], list[str]]:
    """(mode, connect, listen) that :func:`open_session` uses, a config file included."""
    return _endpoints_of(build_config(settings))


# -- opening a session and watching its links ---------------------------------------------------------
def open_session(settings: SessionSettings, *, stop: threading.Event | None = None,
                 connect_wait_s: float | None = DEFAULT_CONNECT_WAIT_S, check_links: bool = True) -> zenoh.Session:
    """Open a session; use it as ``with open_session(s) as session:`` so it is always closed
    (a process with a live callback subscriber that never closes its session hangs at exit).

    A client never opens unconnected (zenoh refuses): it retries every :data:`CLIENT_RETRY_S`, warns
    naming the endpoints, until connected, ``stop`` is set or ``connect_wait_s`` has passed (None:
    no limit, for the services, so that they start in any order); then it raises
    :class:`ZenohConnectError`. A peer opens at once and keeps trying in the background: it warns
    when its ``connect`` endpoints are not reached within :data:`PEER_LINK_WAIT_S` (unless
    ``check_links`` is False: the caller keeps its own :class:`LinkWatch`, as the monitor does).
    """
    zenoh.init_log_from_env_or("error")   # Rust-side errors are silent otherwise
    conf = build_config(settings)
    mode, connect, listen = _endpoints_of(conf)
    log.info("zenoh %s session, connect=%s listen=%s%s", mode, connect, listen,
             f" (config {settings.zenoh_config_file})" if settings.zenoh_config_file else "")
    session = (_open_client(conf, connect, stop, connect_wait_s) if mode == "client"
               else _open(conf, mode, connect, listen))
    if check_links:
        LinkWatch(session, connect, mode).settle()    # returns at once for a client or without --connect
    return session


def _open(conf: zenoh.Config, mode: str, connect, listen) -> zenoh.Session:
    try:
        return zenoh.open(conf)
    except zenoh.ZError as exc:     # e.g. a listen endpoint taken by another process
        raise ZenohConnectError(f"cannot open the zenoh {mode} session (connect={connect}, listen={listen}): "
                                f"{_zenoh_message(exc)}") from None


def _open_client(conf: zenoh.Config, connect: list[str], stop: threading.Event | None,
                 connect_wait_s: float | None) -> zenoh.Session:
    """Attempts every :data:`CLIENT_RETRY_S` until one connects; bounded by ``connect_wait_s`` or ``stop``."""
    deadline = None if connect_wait_s is None else time.monotonic() + connect_wait_s
    where = ", ".join(connect) or "the routers zenoh scouts for"
    warned_at = None
    attempts = 0
    while True:
        attempts += 1
        try:
            session = zenoh.open(conf)
            break
        except zenoh.ZError as exc:
            why = _zenoh_message(exc)
            if "connect" not in why.lower():
                raise ZenohConnectError(f"cannot open the zenoh client session (connect={connect}): {why}") from None
        now = time.monotonic()
        if stop is not None and stop.is_set():
            raise StoppedBeforeConnect(f"zenoh client: stopped before anything answered at {where}")
        if deadline is not None and now >= deadline:
            raise ZenohConnectError(f"zenoh client: nothing answered at {where} after {attempts} attempt(s); "
                                    f"start the router (or the listening monitor) there, or fix --connect")
        # from the second attempt on: a wait shorter than one retry ends in the error alone
        if attempts >= 2 and (warned_at is None or now - warned_at >= UNREACHED_WARN_PERIOD_S):
            log.warning("zenoh client: nothing answers at %s; is the router (or the listening monitor) running "
                        "there? retrying every %g s", where, CLIENT_RETRY_S)
            warned_at = now
        if stop is not None:
            stop.wait(CLIENT_RETRY_S)
        else:
            time.sleep(CLIENT_RETRY_S)
    if warned_at is not None:
        log.info("zenoh client: connected to %s after %d attempts", where, attempts)
    return session


def _link_matches(endpoint: str, dst: str) -> bool:
    """Whether a link's remote locator ``dst`` is ``endpoint`` (a host name matches its resolved
    address only by protocol and port)."""
    endpoint = endpoint.split("?", 1)[0].split("#", 1)[0]
    if endpoint == dst:
        return True
    proto, _, address = endpoint.partition("/")
    host, _, port = address.rpartition(":")
    dproto, _, daddress = dst.partition("/")
    try:
        ipaddress.ip_address(host.strip("[]"))
        return False                      # an address literal must match exactly
    except ValueError:
        return proto == dproto and daddress.rpartition(":")[2] == port


class LinkWatch:
    """Which ``connect`` endpoints a session has a link to; warns when one is not reached (once,
    then at most every :data:`UNREACHED_WARN_PERIOD_S`) and says when it is reached again.

    A peer links to every endpoint it is given; a client to one of them (they are alternatives),
    so for a client only "none reached" is a problem.
    """

    def __init__(self, session: zenoh.Session, connect: Iterable[str], mode: str = "peer"):
        self.session = session
        self.connect = list(connect)
        self.mode = mode
        self._warned_at: dict[str, float] = {}

    def reached(self) -> dict[str, bool]:
        dsts = [str(link.dst) for link in self.session.info.links()]
        return {e: any(_link_matches(e, d) for d in dsts) for e in self.connect}

    def unreached(self, reached: dict[str, bool] | None = None) -> list[str]:
        """The endpoints that are a problem: every unreached one of a peer; all of a client's, if none is reached."""
        reached = self.reached() if reached is None else reached
        missing = [e for e, ok in reached.items() if not ok]
        return [] if self.mode == "client" and len(missing) < len(reached) else missing

    def settle(self, timeout_s: float = PEER_LINK_WAIT_S) -> dict:
        """Wait (bounded) until every endpoint is reached, then :meth:`check` (which warns)."""
        end = time.monotonic() + timeout_s
        while self.unreached() and time.monotonic() < end:
            time.sleep(0.05)
        return self.check()

    def check(self) -> dict:
        """The session's links for a status message: ``connect`` endpoints reached or not, and the
        number of routers and peers it talks to; logs the changes."""
        reached = self.reached()
        unreached = self.unreached(reached)
        now = time.monotonic()
        for e in unreached:
            last = self._warned_at.get(e)
            if last is None or now - last >= UNREACHED_WARN_PERIOD_S:
                log.warning("zenoh: not connected to %s (nothing answers there yet; zenoh keeps trying): "
                            "is the router or the listening monitor running, and is --connect right?", e)
                self._warned_at[e] = now
        for e in list(self._warned_at):
            if e not in unreached:
                log.info("zenoh: connected to %s", e)
                del self._warned_at[e]
        info = self.session.info
        return {"mode": self.mode, "connect": reached, "connected": not unreached if self.connect else None,
                "routers": sum(1 for _ in info.routers_zid()), "peers": sum(1 for _ in info.peers_zid())}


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
