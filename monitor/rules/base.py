"""What every rule shares: the delayed-condition timer and the alert-transition helper.

Time semantics (the same for every rule, so that an offline replay reproduces live alerts):
all times are the ``now_ns`` arguments the comparator gives, never the clock: the asset's timeline
(measurement time, ``monitor.comparator``) for every rule but ``stale-data``, which gets the
monitor's clock (receive time live, MCAP log time offline). A sample's condition holds from that
sample until the next sample of its stream (zero-order hold), but for at most ``hold_ns`` (the
stream's stale timeout): a silent sensor cannot keep a condition alive. A condition that held continuously for ``delay_ns`` is
raised *at its deadline* ``since + delay``, whether that deadline is reached by a later sample or
by a ``tick`` (stale-data only). Hence the alerts of one asset depend only on its events, not on
when ticks happen.
"""

from __future__ import annotations

from ..events import Alert

NS_PER_S = 1_000_000_000
#: "No deadline pending" for the rules' ``next_due_ns`` (an int, so comparisons stay int-int).
NEVER_NS = 2**63


def earliest(conditions) -> int:
    """Earliest pending deadline [ns] of some :class:`DelayedCondition` objects, or NEVER_NS.

    Rules keep ``next_due_ns``, a lower bound of their next deadline, so that the comparator's
    per-event ``advance`` costs one comparison while nothing is due."""
    best = NEVER_NS
    for cond in conditions:
        d = cond.pending_deadline()
        if d is not None and d < best:
            best = d
    return best


def s_to_ns(seconds: float) -> int:
    """Duration [s] -> [ns], rounded to the nearest ns."""
    return int(round(seconds * NS_PER_S))


class DelayedCondition:
    """A condition that must hold continuously for ``delay_ns`` before it becomes active.

    ``observe`` records each sample's truth value; ``due`` says at which deadline the condition
    became active by ``now_ns`` (or None); the owner then calls ``activate``/``deactivate`` as it
    emits the raised/cleared transitions. Clearing (and its hysteresis) is the owner's decision.
    """

    __slots__ = ("delay_ns", "hold_ns", "since_ns", "last_true_ns", "active")

    def __init__(self, delay_ns: int, hold_ns: int):
        self.delay_ns = delay_ns
        self.hold_ns = hold_ns
        self.since_ns: int | None = None
        self.last_true_ns = 0
        self.active = False

    def observe(self, condition: bool, now_ns: int) -> None:
        if condition:
            # a gap longer than the hold breaks the continuity: the condition restarts
            if self.since_ns is None or now_ns - self.last_true_ns > self.hold_ns:
                self.since_ns = now_ns
            self.last_true_ns = now_ns
        else:
            self.since_ns = None

    def due(self, now_ns: int) -> int | None:
        """The deadline [ns] at which the condition became active, if that is <= now_ns."""
        if self.active or self.since_ns is None:
            return None
        deadline = self.since_ns + self.delay_ns
        if deadline <= now_ns and deadline <= self.last_true_ns + self.hold_ns:
            return deadline
        return None

    def pending_deadline(self) -> int | None:
        """The deadline [ns] at which the condition would fire if nothing changes, else None."""
        if self.active or self.since_ns is None:
            return None
        deadline = self.since_ns + self.delay_ns
        return deadline if deadline <= self.last_true_ns + self.hold_ns else None

    def activate(self) -> None:
        self.active = True

    def deactivate(self) -> None:
        self.active = False
        self.since_ns = None


def transition(timestamp_ns, asset, rule, state, severity, message, sensor=None, values=None) -> Alert:
    """One alert transition; ``values`` must be JSON-serialisable (no NaN: use None)."""
    return Alert(
        timestamp_ns=int(timestamp_ns), asset=asset, rule=rule, state=state, severity=severity,
        message=message, sensor=sensor, values=values or {},
    )
