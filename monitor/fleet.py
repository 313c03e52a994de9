"""Who publishes an asset's alerts when several monitors serve it: ownership by Zenoh liveliness
tokens, hot standby, failover without a lost or doubled alert (issue 12).

Every monitor has an id (``--monitor-id``). Per asset it holds one liveliness token:
``PREFIX/ASSET/monitor/owner/ID/EPOCH`` while it claims or publishes the asset's alerts (``EPOCH``:
when the claim began, ns since the Unix epoch, see :func:`claim_epoch_ns`),
``PREFIX/ASSET/monitor/standby/ID`` while it only evaluates them. Zenoh removes a token when its
session ends, a SIGKILL included (the router sees the connection close), so the token *is* the
owner's liveliness.

Roles of one asset in one monitor (decided by the worker thread alone, in :meth:`Fleet.poll`):

- ``standby``: evaluates every sample through the same comparator (the rules run on measurement time,
  so its rule state is the owner's) and publishes nothing. It keeps the transitions it computed that
  it has not seen any owner publish (``pending``) and the ones published that it has not computed yet
  (``seen``), matched by :func:`transition_key`. When no owner token of the asset is alive it claims.
- ``claiming``: it has declared its owner token and waits :data:`CLAIM_SETTLE_S` for an older claim
  to show; an owner token of an older claim makes it yield (back to standby). Then it is ``owner``:
  it publishes its pending transitions (those no owner ever published: none lost, none twice) and
  from then on every transition it computes, except one already seen published.
- ``owner``: publishes. An owner token of an older claim (two owners: started together, or a healed
  network partition) makes it yield to standby, so exactly one publishes.

Older claim: the lower ``(EPOCH, ID)`` (:func:`precedes`). The incumbent wins: a claim's epoch is
later than every owner epoch of the asset this monitor has seen, so a claim made while an owner's
token only *seemed* gone (a link flap, a start-up snapshot that timed out on a loaded router) loses
to that owner when its token shows again, whatever the ids; the id decides only between claims of
the same epoch. Between monitors that never saw each other's tokens (two sides of a partition) the
wall clocks decide: the one that claimed first keeps the asset.

Start and hand-back rule: a monitor that starts (or gets a map) and finds an asset owned joins as its
standby, whatever its id and flags; nothing is ever handed back. A restarted owner so becomes the
standby of the monitor that took its assets over: that one has the rule state of every sample, the
restarted one has only what came after its start, and a hand-back would be a second failover (a
second window for a race) bought for placement only. ``--standby`` monitors never claim an asset an
owner may still come for: they claim when its owner token vanished, or when no owner appeared for
:data:`UNOWNED_TAKEOVER_S` after they got the asset's map.

Pruning. A pending transition the owner never publishes while its timeline passes it (the standby
joined late and its rule state differs) is dropped once the owner's status reports a rule clock
(``timeline_ns``) past it, one status period late to leave room for the alert's delivery; at a
takeover, what the owner's last status passed (its alerts left before that status). The owner's
status counts the alerts it published (``alerts_published``): a standby that did not receive them
reports the gap (:meth:`Fleet.unseen_count`). ``seen`` entries the standby never computes are
dropped after :data:`SEEN_KEEP_S` (:data:`WALL_CLOCK_SEEN_KEEP_S` for stale-data).
"""

from __future__ import annotations

import json
import logging
import os
import queue
import secrets
import socket
import time
from collections import deque
from dataclasses import dataclass, field

from model.clikit import UsageError

log = logging.getLogger(__name__)

OWNER, STANDBY, CLAIMING = "owner", "standby", "claiming"
#: Owner statuses whose gap (alerts_published - alerts received) sets a standby's baseline for the
#: unseen count (``Fleet._on_status``); an alert in flight at one of them can hide one lost alert.
BASELINE_STATUSES = 2
#: How long a claim waits for an older claim before it publishes [s]. Liveliness
#: declarations reach the peers of a loopback router in milliseconds; 0.5 s covers a loaded site
#: network under load and keeps the takeover well inside the issue's 2 s. It is also the bound
#: on how late the old owner's last alerts may reach this monitor after its token's loss: token
#: undeclarations (control priority) can overtake queued alerts between chained routers, and an
#: alert arriving after the settle is published twice (README, "The claim settle bounds ...").
CLAIM_SETTLE_S = 0.5
#: A ``--standby`` monitor takes an asset no owner has claimed for this long [s].
UNOWNED_TAKEOVER_S = 10.0
#: Published transitions the standby has not computed are kept this long [s]; a standby further
#: behind the owner than this has lost the samples anyway (its queue holds at most seconds).
SEEN_KEEP_S = 60.0
#: Rules judged on each monitor's own clock: their transitions are matched without the timestamp.
WALL_CLOCK_RULES = frozenset({"stale-data"})
#: A published transition of a :data:`WALL_CLOCK_RULES` rule the standby has not computed is kept
#: this long [s]: two monitors judge the same silence within a tick (0.2 s) plus the difference of
#: their queue delays; a later raise of the same sensor needs a new silence of the rule's timeout
#: (5 s by default), which a longer keep would wrongly match (and suppress).
WALL_CLOCK_SEEN_KEEP_S = 2.0
#: Fields a monitor adds to an alert it publishes or logs (who, and whether it went on Zenoh): not
#: part of the transition (``replay.offline.alert_record`` leaves them out of comparisons).
ALERT_FLEET_FIELDS = ("monitor_id", "published", "trigger_stream", "trigger_timestamp_ns")
#: Liveliness snapshot at start: bounded wait for the replies [s].
SNAPSHOT_TIMEOUT_S = 2.0


def default_monitor_id() -> str:
    """``HOST-PID-XXXX``: which machine, which process, 4 random hex digits against a reused pid."""
    host = "".join(c if c.isalnum() or c in "-_." else "-" for c in socket.gethostname()) or "host"
    return f"{host}-{os.getpid()}-{secrets.token_hex(2)}"


def monitor_id_problem(monitor_id: str) -> str | None:
    """Why ``monitor_id`` cannot be one key chunk of a liveliness token, or None."""
    if not monitor_id or monitor_id != monitor_id.strip():
        return "it is empty or has spaces at its ends"
    bad = sorted(set(monitor_id) & set("/*$#?"))
    if bad:
        return f"{''.join(bad)!r} cannot be in a key chunk"
    if monitor_id.startswith("@"):
        # Zenoh matches a chunk starting with '@' only verbatim: no '*' of a subscriber would see
        # the token, and an owner nobody sees is a second owner
        return "a key chunk starting with '@' is matched by no wildcard"
    return None


class DuplicateMonitorId(UsageError):
    """Another live session holds a token with this monitor's id (exit 2: ids must be unique)."""


def token_key(prefix: str, asset: str, role: str, monitor_id: str, epoch_ns: int | None = None) -> str:
    """An owner token carries its claim's epoch (``.../owner/ID/EPOCH``), a standby token none."""
    tail = "" if role != OWNER else f"/{int(epoch_ns)}"
    return f"{prefix}/{asset}/monitor/{role}/{monitor_id}{tail}"


def parse_token_key(key: str, prefix: str) -> tuple[str, str, str, int | None] | None:
    """``(asset, role, monitor_id, epoch_ns)`` of a token key (``epoch_ns`` None for a standby), or None."""
    head = prefix + "/"
    if not key.startswith(head):
        return None
    parts = key[len(head):].split("/")
    if len(parts) < 4 or parts[1] != "monitor":
        return None
    if parts[2] == STANDBY and len(parts) == 4:
        return parts[0], STANDBY, parts[3], None
    if parts[2] == OWNER and len(parts) == 5 and parts[4].isdigit():
        return parts[0], OWNER, parts[3], int(parts[4])
    return None


def precedes(a: tuple[int, str], b: tuple[int, str]) -> bool:
    """Whether claim ``a = (epoch_ns, monitor_id)`` is older than claim ``b``: the earlier epoch, the
    lower id between equal epochs (a total order: every monitor decides a pair the same way)."""
    return a < b


def claim_epoch_ns(now_ns: int, seen_epochs) -> int:
    """A new claim's epoch: this machine's wall clock, but later than every owner epoch of the asset
    seen so far (a Lamport clock), so an incumbent this monitor has seen stays older than its claim
    even when the two machines' clocks differ."""
    return max([int(now_ns), *(e + 1 for e in seen_epochs)])


def transition_key(alert) -> tuple:
    """What identifies one alert transition across monitors: ``(asset, rule, sensor, state, at)``
    (an :class:`monitor.events.Alert` or its payload dict). ``at`` is the sample that computed it,
    ``(trigger_stream, trigger_timestamp_ns)`` as its gateway stamped it: the alert's
    ``timestamp_ns`` is on the asset's timeline, the sample's time plus its stream's shift, which
    each monitor learns from its own receive times (``monitor.clock``), so two monitors' values
    differ where gateways' clocks do. Without a trigger (a map change's clear) ``at`` is the
    ``timestamp_ns``; rules on the monitor's own clock (:data:`WALL_CLOCK_RULES`) have None (two
    monitors' clocks differ)."""
    get = alert.get if isinstance(alert, dict) else lambda name: getattr(alert, name)
    rule = get("rule")
    if rule in WALL_CLOCK_RULES:
        at = None
    else:
        trigger = get("trigger_timestamp_ns")
        at = int(get("timestamp_ns")) if trigger is None else (get("trigger_stream"), int(trigger))
    return get("asset"), rule, get("sensor"), get("state"), at


@dataclass
class _AssetRole:
    role: str
    token: object = None
    epoch_ns: int = 0                    # of this monitor's owner token (claiming, owner)
    since: float = 0.0                  # monotonic time of the last role change
    claim_deadline: float = 0.0
    had_owner: bool = False              # an owner token was seen alive (a standby takes over on its loss)
    # transition key -> [(sequence, Alert, held since)]: a multiset (stale-data keys repeat), the
    # sequence keeps the computed order across keys
    pending: dict = field(default_factory=dict)
    seen: dict = field(default_factory=dict)         # transition key -> [monotonic times] (a multiset)
    watermarks: deque = field(default_factory=lambda: deque(maxlen=2))   # the owner's last timeline_ns
    seen_from: dict = field(default_factory=dict)    # monitor id -> alerts of it received
    count_base: dict = field(default_factory=dict)   # monitor id -> its alerts_published not seen at its first statuses
    statuses_from: dict = field(default_factory=dict)   # monitor id -> owner statuses received
    unseen: int = 0                                  # the owner's published alerts not received (at its last status)
    unseen_reported: int = 0                         # the gap last logged


@dataclass
class FleetCounters:
    takeovers: int = 0        # claims that became ownership
    yielded: int = 0          # ownerships or claims given up to an older claim
    published_at_takeover: int = 0
    matched: int = 0          # computed transitions found published by another monitor
    diverged: int = 0         # pending transitions dropped: the owner's timeline passed them unpublished

    def as_dict(self) -> dict:
        return dict(vars(self))


class Fleet:
    """The ownership of one monitor's assets. Zenoh callbacks only enqueue; the worker thread calls
    :meth:`add_asset`, :meth:`route` and :meth:`poll` and publishes what they return."""

    def __init__(self, session, prefix: str, monitor_id: str, *, standby: bool = False,
                 claim_settle_s: float = CLAIM_SETTLE_S, unowned_takeover_s: float = UNOWNED_TAKEOVER_S,
                 clock=time.monotonic):
        self.session, self.prefix, self.monitor_id = session, prefix, monitor_id
        self.standby = standby
        self.claim_settle_s, self.unowned_takeover_s = claim_settle_s, unowned_takeover_s
        self.clock = clock
        self.counters = FleetCounters()
        self._assets: dict[str, _AssetRole] = {}
        self._owners: dict[str, dict] = {}        # asset -> {id: claim epoch} of the live owner tokens (others')
        self._epochs: dict[str, int] = {}         # asset -> newest owner epoch seen (alive or gone)
        self._events: queue.SimpleQueue = queue.SimpleQueue()
        self._subs: list = []
        self.takeover_log: list[dict] = []       # (asset, claimed, promoted) times for status/tests
        self._resolved: list = []                # held transitions whose fate is known: not ours to publish
        self._seq = 0                            # of held transitions, in computed order
        self._declared: set[str] = set()          # every token key this monitor declared (its own id's)

    # -- Zenoh side (callbacks enqueue only) ---------------------------------------------------
    def start(self) -> None:
        """Subscribe to tokens (with the ones alive now), to alerts and statuses; then take a
        snapshot of the tokens alive (bounded), so the first decisions know them.

        Raises :class:`DuplicateMonitorId` when the snapshot holds a token with this monitor's id:
        this monitor has declared none yet, so another process uses the id (or a killed one's
        session is not yet gone); each would ignore the other's tokens and both would publish.
        Such a token seen later raises it from :meth:`poll` or :meth:`add_asset` (:meth:`_check_own`).
        The service calls this once its ``--connect`` links are up or
        :data:`monitor.zenoh_session.PEER_LINK_WAIT_S` has passed (``LinkWatch.settle``)."""
        import zenoh

        p = self.prefix
        events = self._events
        liveliness = self.session.liveliness()
        self._subs.append(liveliness.declare_subscriber(
            f"{p}/*/monitor/**", lambda s: events.put(("token", str(s.key_expr), s.kind == zenoh.SampleKind.PUT)),
            history=True))
        self._subs.append(self.session.declare_subscriber(
            f"{p}/*/alert", lambda s: events.put(("alert", s.payload.to_bytes())),
            allowed_origin=zenoh.Locality.REMOTE))
        self._subs.append(self.session.declare_subscriber(
            f"{p}/*/status", lambda s: events.put(("status", s.payload.to_bytes())),
            allowed_origin=zenoh.Locality.REMOTE))
        for reply in liveliness.get(f"{p}/*/monitor/**", timeout=SNAPSHOT_TIMEOUT_S):
            if reply.ok is not None:
                events.put(("token", str(reply.ok.key_expr), True))
        try:
            self._drain()
        except DuplicateMonitorId:
            self.close()
            raise

    def _check_own(self, key: str) -> None:
        """A live token with this monitor's id that it did not declare: another process has the id.
        Checked on every token event, not only in the start-up snapshot: a snapshot taken before the
        session's link is up (a peer whose ``--connect`` endpoint answers later, a reply slower than
        :data:`SNAPSHOT_TIMEOUT_S`) misses the token, which the subscriber (``history=True``) then
        delivers; the two would ignore each other's tokens and both publish."""
        if key not in self._declared:
            raise DuplicateMonitorId(
                f"--monitor-id {self.monitor_id}: a live monitor has this id (token {key}); give each "
                "monitor its own id, or wait until the old session's token is gone")

    def close(self) -> None:
        for sub in self._subs:
            sub.undeclare()
        self._subs.clear()
        for st in self._assets.values():
            if st.token is not None:
                st.token.undeclare()
                st.token = None

    def _declare(self, asset: str, st: _AssetRole, role: str) -> None:
        if st.token is not None:
            st.token.undeclare()
        kind = OWNER if role in (OWNER, CLAIMING) else STANDBY
        key = token_key(self.prefix, asset, kind, self.monitor_id, st.epoch_ns)
        self._declared.add(key)      # before the declaration: its own event must find it
        st.token = self.session.liveliness().declare_token(key)

    # -- worker side ------------------------------------------------------------------------------
    def add_asset(self, asset: str) -> None:
        """A newly monitored asset: join as standby if it is owned, else claim (or, ``--standby``,
        wait as standby for an owner)."""
        if asset in self._assets:
            return
        self._drain()
        now = self.clock()
        owned = bool(self._owners.get(asset))
        st = self._assets[asset] = _AssetRole(role=STANDBY, since=now, had_owner=owned)
        if owned or self.standby:
            self._declare(asset, st, STANDBY)
            log.info("asset %r: standby (%s)", asset,
                     f"owned by {', '.join(sorted(self._owners[asset]))}" if owned else "--standby")
        else:
            self._claim(asset, st, now)

    def role(self, asset: str) -> str | None:
        st = self._assets.get(asset)
        return None if st is None else st.role

    def roles(self) -> dict[str, str]:
        return {a: st.role for a, st in self._assets.items()}

    def owner_of(self, asset: str) -> str | None:
        """The id publishing the asset's alerts as this monitor sees it (itself once owner, not while
        it claims). Another monitor's claim has an owner token like an owner's: of several, the
        oldest claim is reported, the one that keeps the asset (it may still be settling)."""
        st = self._assets.get(asset)
        if st is not None and st.role == OWNER:
            return self.monitor_id
        others = self._owners.get(asset)
        return min((e, m) for m, e in others.items())[1] if others else None

    def unseen_count(self) -> int:
        """Alerts the owners' statuses say they published that this monitor has not received (per
        asset, since its first status of that owner): a standby blind to the owner's alerts (a
        misrouted or filtered ``PREFIX/*/alert``) would republish them at a takeover."""
        return sum(st.unseen for st in self._assets.values())

    def pending_count(self) -> int:
        return sum(len(held) for st in self._assets.values() for held in st.pending.values())

    def _hold(self, st: _AssetRole, key: tuple, alert) -> None:
        self._seq += 1
        st.pending.setdefault(key, []).append((self._seq, alert, self.clock()))

    def _release(self, st: _AssetRole, keys) -> list:
        """The held transitions of ``keys`` (all of each), removed from ``pending``, in computed order."""
        out = [item for k in keys for item in st.pending.pop(k, ())]
        return [alert for _, alert, _ in sorted(out, key=lambda item: item[0])]

    def route(self, alert) -> bool:
        """A transition the comparator computed: True to publish it now. Not when another monitor
        already published it (then it is matched and forgotten), nor while not the owner (then it
        waits in ``pending`` for a takeover)."""
        st = self._assets.get(alert.asset)
        if st is None:
            return True
        key = transition_key(alert)
        times = st.seen.get(key)
        if times:
            times.pop(0)
            if not times:
                del st.seen[key]
            self.counters.matched += 1
            self._resolved.append(alert)
            return False
        if st.role == OWNER:
            return True
        if key[4] is not None and len(st.watermarks) == 2 and alert.timestamp_ns <= st.watermarks[0]:
            self.counters.diverged += 1     # the owner passed this time without publishing it
            self._resolved.append(alert)
            return False
        self._hold(st, key, alert)
        return False

    def take_resolved(self) -> list:
        """The computed transitions found not to be this monitor's to publish since the last call
        (another monitor published them, or the owner's timeline passed them): to log as evaluated."""
        out, self._resolved = self._resolved, []
        return out

    def take_all_held(self) -> list:
        """At stop: every transition still held, with the resolved ones (all to log as evaluated)."""
        out = self.take_resolved()
        for st in self._assets.values():
            out += self._release(st, list(st.pending))
        return out

    def poll(self) -> list:
        """Apply what Zenoh reported and the clock: claims, yields, promotions. Returns the pending
        transitions a promotion publishes (in the order they were computed)."""
        self._drain()
        now = self.clock()
        out = []
        for asset, st in self._assets.items():
            if st.role in (OWNER, CLAIMING):
                mine = (st.epoch_ns, self.monitor_id)
                older = [(e, m) for m, e in self._owners.get(asset, {}).items() if precedes((e, m), mine)]
                if older:
                    self._yield(asset, st, now, min(older)[1])
                elif st.role == CLAIMING and now >= st.claim_deadline:
                    out += self._promote(asset, st, now)
            elif not self._owners.get(asset) and (
                    st.had_owner or not self.standby or now - st.since >= self.unowned_takeover_s):
                self._claim(asset, st, now)
            for key, times in list(st.seen.items()):
                keep = SEEN_KEEP_S if key[4] is not None else WALL_CLOCK_SEEN_KEEP_S
                while times and now - times[0] > keep:
                    times.pop(0)
                if not times:
                    del st.seen[key]
            if st.pending and st.role != OWNER:
                # bounded: a held transition no owner published for this long will not be (its
                # owner lives: the owner's state differs from ours)
                for key, held in list(st.pending.items()):
                    old = [item for item in held if now - item[2] > SEEN_KEEP_S]
                    if old:
                        self._resolved += [alert for _, alert, _ in old]
                        self.counters.diverged += len(old)
                        held[:] = held[len(old):]     # held in order: the old ones are first
                        if not held:
                            del st.pending[key]
        return out

    def _claim(self, asset: str, st: _AssetRole, now: float) -> None:
        st.role, st.since, st.claim_deadline = CLAIMING, now, now + self.claim_settle_s
        others = self._owners.get(asset, {}).values()
        st.epoch_ns = claim_epoch_ns(time.time_ns(), [*others, self._epochs.get(asset, -1)])
        self._declare(asset, st, CLAIMING)
        self.takeover_log.append({"asset": asset, "claimed": time.time_ns(), "promoted": None})
        log.info("asset %r: claiming ownership (no owner alive)", asset)

    def _promote(self, asset: str, st: _AssetRole, now: float) -> list:
        st.role, st.since = OWNER, now
        if st.watermarks:
            # what the owner's timeline passed it had every chance to publish: the alerts of a sample
            # leave before the status after it (one worker; alerts at a higher priority), so one we
            # did not see was lost to us, not to the subscribers (none twice); the prune in
            # _on_status waits a status period for delivery, a takeover cannot
            mark = st.watermarks[-1]
            passed = self._release(st, [k for k, held in st.pending.items()
                                        if k[4] is not None and held[0][1].timestamp_ns <= mark])
            self._resolved += passed
            self.counters.diverged += len(passed)
        out = self._release(st, list(st.pending))
        self.counters.takeovers += 1
        self.counters.published_at_takeover += len(out)
        for rec in reversed(self.takeover_log):
            if rec["asset"] == asset and rec["promoted"] is None:
                rec["promoted"] = time.time_ns()
                break
        log.info("asset %r: owner (monitor %s); publishing %d transition(s) no owner published", asset,
                 self.monitor_id, len(out))
        return out

    def _yield(self, asset: str, st: _AssetRole, now: float, winner: str) -> None:
        was = st.role
        st.role, st.since, st.had_owner = STANDBY, now, True
        self._declare(asset, st, STANDBY)
        self.counters.yielded += 1
        log.warning("asset %r: %s %s is older: this monitor (%s) %s and is its standby", asset,
                    "owner" if was == OWNER else "claim of", winner, self.monitor_id,
                    "stops publishing" if was == OWNER else "withdraws its claim")

    def _drain(self) -> None:
        get = self._events.get_nowait
        while True:
            try:
                event = get()
            except queue.Empty:
                return
            kind = event[0]
            if kind == "token":
                self._on_token(event[1], event[2])
            elif kind == "alert":
                self._on_alert(event[1])
            else:
                self._on_status(event[1])

    def _on_token(self, key: str, alive: bool) -> None:
        parsed = parse_token_key(key, self.prefix)
        if parsed is None:
            return
        asset, role, monitor_id, epoch_ns = parsed
        if monitor_id == self.monitor_id:
            if alive:
                self._check_own(key)
            return
        if role != OWNER:
            return
        owners = self._owners.setdefault(asset, {})
        if alive:
            owners[monitor_id] = epoch_ns
            self._epochs[asset] = max(epoch_ns, self._epochs.get(asset, epoch_ns))
            st = self._assets.get(asset)
            if st is not None:
                st.had_owner = True
        else:
            if owners.get(monitor_id) == epoch_ns:     # not a newer claim of the same monitor
                del owners[monitor_id]
            if asset in self._assets:
                log.info("asset %r: owner %s is gone", asset, monitor_id)

    def _on_alert(self, payload: bytes) -> None:
        try:
            d = json.loads(payload)
            st = self._assets.get(d["asset"])
            key = transition_key(d)
        except (ValueError, KeyError, TypeError):
            return       # not an alert of this project's form: nothing to match
        if st is None:
            return
        sender = d.get("monitor_id")
        st.seen_from[sender] = st.seen_from.get(sender, 0) + 1
        held = st.pending.get(key)
        if held:
            self._resolved.append(held.pop(0)[1])       # the first computed of its kind
            if not held:
                del st.pending[key]
            self.counters.matched += 1
        else:
            st.seen.setdefault(key, []).append(self.clock())

    def _on_status(self, payload: bytes) -> None:
        try:
            d = json.loads(payload)
            st = self._assets.get(d["asset"])
            timeline = d.get("timeline_ns")
            owner = d.get("role") == OWNER
        except (ValueError, KeyError, TypeError, AttributeError):
            return
        if st is None or not owner or st.role == OWNER or not isinstance(timeline, int):
            return
        published, sender = d.get("alerts_published"), d.get("monitor_id")
        if isinstance(published, int) and isinstance(sender, str):
            seen = st.seen_from.get(sender, 0)
            # the baseline is the larger of the first two statuses' gaps: an alert and a status are two
            # key expressions, not ordered against each other, and an alert that overtook the first
            # status made that one alone one too low: a gap of 1 for ever (seen in CI)
            n = st.statuses_from[sender] = st.statuses_from.get(sender, 0) + 1
            if n <= BASELINE_STATUSES:
                st.count_base[sender] = max(st.count_base.get(sender, published - seen), published - seen)
            base = st.count_base[sender]
            before, st.unseen = st.unseen, max(0, published - seen - base)
            # one status may overtake an alert in flight: a gap is reported when it lasts, once a size
            if st.unseen and before and st.unseen != st.unseen_reported:
                st.unseen_reported = st.unseen
                log.warning("asset %r: owner %s published %d alert(s) this monitor did not receive; a takeover "
                            "publishes only what the owner's timeline has not passed", d["asset"], sender, st.unseen)
        st.watermarks.append(timeline)
        if len(st.watermarks) == 2:
            mark = st.watermarks[0]
            # the timeline is the owner's: its shifts and ours differ by ms, one status period is the margin
            stale = self._release(st, [k for k, held in st.pending.items()
                                       if k[4] is not None and held[0][1].timestamp_ns <= mark])
            self._resolved += stale
            self.counters.diverged += len(stale)
