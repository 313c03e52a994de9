"""Per-stream clock state: which timestamps to believe, and where a stream lies on its asset's timeline.

Pure and small: no logging, no wall clock; every time is an argument (``receive_ns`` is the
monitor's clock: receive time live, MCAP log time offline). ``monitor.comparator`` owns one
:class:`StreamClock` per stream (an asset's speed; each sensor's ``1x-peak`` and ``overall-rms``).

Offset
    ``o = min(receive_ns - timestamp_ns)`` over a window, as clock synchronisation does: the
    least-delayed sample bounds the offset, and a delayed or buffered sample only raises
    ``receive - timestamp``, so it never lowers the minimum. The window is two buckets; a bucket
    closes once *both* the receive time and the timestamps have moved ``WINDOW_NS`` past its start.
    Both: a burst (an hour of samples received in one second) must not close buckets as its
    timestamps advance, or the minimum would soon come from that burst's old, late samples alone;
    and a silence (nothing received for an hour) must not close both buckets, or the next burst's
    first, most delayed sample would become the offset. So the minimum always includes the
    freshest sample of the last burst, and follows a drifting clock or a transport floor that rose
    within ``2 x WINDOW_NS``.

Outliers
    A sample is a ``timestamp-outlier`` when it claims a time later than the stream's clock allows
    (``receive - ts < o - OUTLIER_TOLERANCE_NS``) or earlier than the stream's last accepted
    timestamp by more than ``REORDER_WINDOW_NS``. It is rejected and moves nothing: not the
    minimum, not the last timestamp. So one sample 9.5 s ahead cannot lock out the good samples
    after it. A lasting clock step (a gateway clock corrected by NTP or by hand) makes every later
    sample an outlier of the old state; ``STEP_SAMPLES`` consecutive outliers that agree with each
    other (each within ``OUTLIER_TOLERANCE_NS`` of the previous one in ``receive - ts``, and in
    timestamp order within ``REORDER_WINDOW_NS``) are a step: the stream's offset restarts from
    them and the sample that completes the chain is accepted. The ``STEP_SAMPLES - 1`` before it
    are lost. The step moves the stream's ``shift_ns`` by the step, so the stream's samples stay
    continuous on the asset's timeline; except when the old offset rested on no sample after its
    first (a wild *first* sample, all later ones outliers): then the chain replaces it.

The asset's timeline
    Mapping every sample to ``ts + o`` with ``o`` learned continuously collapses a buffered burst
    that arrives first: all of its samples have one receive time, so ``ts + min(receive - ts)`` is
    that receive time for each of them, and 14 s of dwell become 0 s. Hence rules run on the
    sample's own ``timestamp_ns`` plus the stream's ``shift_ns``, which is 0 unless the stream's
    clock disagrees with the asset's reference stream (its speed) by more than
    ``CLOCK_AGREEMENT_NS``: then the shift is the difference of the two offsets (a gateway 1 h
    behind gets ``+3600 s``, so its 1X samples meet the speed measured at the same moment).
    Streams of one gateway (a burst of both) keep their exact measured spacing. A change of that
    relative offset is treated as a clock step: it is taken after ``STEP_SAMPLES`` samples that
    agree on it and that were received over at least ``SHIFT_EVIDENCE_NS`` of the monitor's clock
    (one burst, received at once, cannot tell a clock that is behind from a buffer that is late).
    Until then the shift is 0: samples of a gateway 1 h behind lie 1 h in the past of the
    timeline for their first second and meet no speed (``monitor.comparator``).

    The offset cannot tell a clock that is behind from a delay that every sample has: a stream
    that never delivers a fresh sample (a constant pipeline delay of more than
    ``CLOCK_AGREEMENT_NS``) is shifted as if its clock were behind. Buffering gateways are not
    such a stream: each burst ends with a fresh sample, and that one sets the minimum.
"""

from __future__ import annotations

NS_PER_S = 1_000_000_000

#: Reason of a rejected sample whose timestamp the stream's clock does not allow.
OUTLIER_REASON = "timestamp-outlier"

#: How much earlier than the learned offset ``receive - ts`` may fall before the sample counts as
#: claiming a later time than its clock allows [ns]. What lowers the minimum legitimately: a
#: transport that got faster (ms on a LAN), an NTP slew (<= 0.5 ms/s), a gateway crystal drift
#: (100 ppm: 6 ms per minute), a burst that is read out oldest-first (one sample period per
#: sample, 10-100 ms). 1 s is far above all of them and far below a wild timestamp (9.5 s).
OUTLIER_TOLERANCE_NS = 1 * NS_PER_S
#: How far a stream's timestamps may run backwards and still be accepted [ns]: a gateway that
#: processes 1X and overall values in parallel chains, or averages over a 1 s window, stamps a few
#: samples out of order. At least ``OUTLIER_TOLERANCE_NS``, so that a sample ahead by less than
#: the outlier tolerance (accepted) cannot lock out the good samples behind it either. Also the
#: allowance of samples across an asset's streams (``monitor.comparator``: as-of join).
REORDER_WINDOW_NS = 2 * NS_PER_S
#: Consecutive, mutually consistent samples that make a clock step [samples]: one wild sample, or
#: a few, is an outlier; ten in a row that agree are a clock that changed. At 100 Hz a step costs
#: 0.09 s of data, at 1 Hz 9 s.
STEP_SAMPLES = 10
#: Bucket length of the windowed minimum [ns]: long enough that a burst read out at any rate
#: holds at least one fresh sample per window, short enough to follow a transport floor that rose
#: (the minimum over [WINDOW, 2 WINDOW]); clock drift over it (6 ms at 100 ppm) is negligible.
WINDOW_NS = 60 * NS_PER_S
#: Two streams whose offsets differ by at most this are one clock [ns]: NTP-synchronised gateways
#: agree to milliseconds, but the two minima are updated at each stream's own samples, so during
#: a burst or a fast replay (receive - ts falling by ~1 s per s) they lag by up to one sample
#: period of the slower stream (1 s for a 1 Hz PLC speed). Two clocks closer than this are not
#: told apart: their samples meet a speed up to 2 s off (200 rpm in a 100 rpm/s run-up).
CLOCK_AGREEMENT_NS = 2 * NS_PER_S
#: Receive-time span of the evidence for a change of a stream's shift [ns] (see the docstring).
SHIFT_EVIDENCE_NS = 1 * NS_PER_S

#: Beyond any timestamp difference: the limits of a stream before its first sample [ns].
_FAR_NS = 2**63

#: Results of :meth:`StreamClock.observe`.
ACCEPTED, OUTLIER, STEPPED, SHIFTED = 0, 1, 2, 3


class StreamClock:
    """One stream's offset, last accepted timestamp, shift onto the asset's timeline and counts.

    Its per-sample path (:meth:`observe` of a sample that changes nothing) is a handful of
    comparisons against values kept precomputed (``_ahead_ns``, ``_rotate_*``, ``_ref_seen``):
    every sample of the monitor goes through it."""

    __slots__ = ("offset_ns", "shift_ns", "line_ns", "last_ts_ns", "outliers", "steps", "shifts", "late",
                 "last_step_ns", "_start_ts", "_ahead_ns", "_prev_min", "_cur_min",
                 "_rotate_rx", "_rotate_ts", "_chain", "_chain_at", "_chain_d", "_chain_min", "_chain_ts",
                 "_ref_seen", "_rel_n", "_rel_target", "_rel_rx0")

    def __init__(self):
        self.offset_ns: int | None = None     # windowed minimum of receive - timestamp
        self.shift_ns = 0                     # timeline time = timestamp + shift
        self.line_ns: int | None = None       # offset - shift: receive - timeline time, least delayed
        self.last_ts_ns = -_FAR_NS
        self.outliers = self.steps = self.shifts = self.late = 0
        self.last_step_ns = 0                 # size of the last step or shift change [ns]
        self._start_ts = 0                    # first timestamp since the offset (re)started
        self._ahead_ns = _FAR_NS              # offset - OUTLIER_TOLERANCE_NS (far before the first sample)
        self._prev_min = self._cur_min = 0    # the window's two buckets
        self._rotate_rx = self._rotate_ts = 0   # when the current bucket closes
        self._chain = 0                       # consecutive consistent outliers ...
        self._chain_at = 0                    # ... while last_ts_ns stayed this (no sample accepted since)
        self._chain_d = self._chain_min = self._chain_ts = 0
        #: the reference line of the last alignment that agreed; None when it must be checked again
        #: (the offset changed, or another shift is pending)
        self._ref_seen: int | None = None
        self._rel_n = 0                       # samples agreeing on another shift
        self._rel_target = self._rel_rx0 = 0

    def observe(self, timestamp_ns: int, receive_ns: int, reference_ns: int | None = None) -> int:
        """Judge one sample; ACCEPTED, OUTLIER (rejected: nothing moved), STEPPED (accepted, the
        stream's clock stepped) or SHIFTED (accepted, the shift onto the timeline changed).

        ``reference_ns``: the reference stream's ``line_ns``, or None for the reference stream
        itself and while it has no sample."""
        d = receive_ns - timestamp_ns
        last = self.last_ts_ns
        if d < self._ahead_ns or timestamp_ns < last - REORDER_WINDOW_NS:
            if self.offset_ns is None:
                self._restart(d, receive_ns, timestamp_ns)
                return ACCEPTED if reference_ns is None else self._align(reference_ns, receive_ns)
            return self._outlier(timestamp_ns, receive_ns, d)
        if timestamp_ns > last:
            self.last_ts_ns = timestamp_ns
        if d < self._cur_min or (receive_ns >= self._rotate_rx and timestamp_ns >= self._rotate_ts):
            self._window(d, receive_ns, timestamp_ns)
        if reference_ns is None or reference_ns == self._ref_seen:
            return ACCEPTED
        return self._align(reference_ns, receive_ns)

    def _restart(self, d: int, receive_ns: int, timestamp_ns: int) -> None:
        """The offset (re)starts from ``d``: at the first sample and at a step."""
        self._prev_min = self._cur_min = d
        self._rotate_rx, self._rotate_ts = receive_ns + WINDOW_NS, timestamp_ns + WINDOW_NS
        self.last_ts_ns = self._start_ts = timestamp_ns
        self._set_offset(d)

    def _set_offset(self, offset_ns: int) -> None:
        self.offset_ns = offset_ns
        self.line_ns = offset_ns - self.shift_ns
        self._ahead_ns = offset_ns - OUTLIER_TOLERANCE_NS
        self._ref_seen = None

    def _window(self, d: int, receive_ns: int, timestamp_ns: int) -> None:
        """A new minimum in the current bucket, or the bucket closes (both clocks moved WINDOW_NS)."""
        if receive_ns >= self._rotate_rx and timestamp_ns >= self._rotate_ts:
            self._prev_min, self._cur_min = self._cur_min, d
            self._rotate_rx, self._rotate_ts = receive_ns + WINDOW_NS, timestamp_ns + WINDOW_NS
            self._set_offset(d if d < self._prev_min else self._prev_min)
        else:
            self._cur_min = d
            if d < self.offset_ns:
                self._set_offset(d)

    def _outlier(self, timestamp_ns: int, receive_ns: int, d: int) -> int:
        if (self._chain and self._chain_at == self.last_ts_ns and abs(d - self._chain_d) <= OUTLIER_TOLERANCE_NS
                and timestamp_ns >= self._chain_ts - REORDER_WINDOW_NS):
            self._chain += 1
            if d < self._chain_min:
                self._chain_min = d
            if timestamp_ns > self._chain_ts:
                self._chain_ts = timestamp_ns
        else:
            self._chain, self._chain_min, self._chain_ts = 1, d, timestamp_ns
        self._chain_d, self._chain_at = d, self.last_ts_ns
        if self._chain < STEP_SAMPLES:
            self.outliers += 1
            return OUTLIER
        # a lasting step: restart the offset from the chain; keep the timeline continuous, unless
        # the old offset had no lasting evidence itself (a wild first sample, nothing accepted after)
        new = self._chain_min
        self.last_step_ns = new - self.offset_ns
        if self.last_ts_ns > self._start_ts:
            self.shift_ns += self.last_step_ns
        last_ts = self._chain_ts
        self._restart(new, receive_ns, timestamp_ns)
        self.last_ts_ns = last_ts
        self.steps += 1
        self._chain = self._rel_n = 0
        return STEPPED

    def _align(self, reference_ns: int, receive_ns: int) -> int:
        """Compare the stream's clock with the reference's; change the shift on lasting evidence."""
        target = self.offset_ns - reference_ns
        if -CLOCK_AGREEMENT_NS <= target <= CLOCK_AGREEMENT_NS:
            target = 0
        if -CLOCK_AGREEMENT_NS <= target - self.shift_ns <= CLOCK_AGREEMENT_NS:
            self._rel_n = 0
            self._ref_seen = reference_ns     # nothing to check again until one of the two moves
            return ACCEPTED
        if self._rel_n and -CLOCK_AGREEMENT_NS <= target - self._rel_target <= CLOCK_AGREEMENT_NS:
            self._rel_n += 1
        else:
            self._rel_n, self._rel_target, self._rel_rx0 = 1, target, receive_ns
        if self._rel_n >= STEP_SAMPLES and receive_ns - self._rel_rx0 >= SHIFT_EVIDENCE_NS:
            self.last_step_ns = target - self.shift_ns
            self.shift_ns = target
            self.line_ns = self.offset_ns - target
            self.shifts += 1
            self._rel_n = 0
            return SHIFTED
        return ACCEPTED

    def describe(self) -> dict:
        """Status of the stream (JSON-serialisable, seconds)."""
        return {"offset_s": None if self.offset_ns is None else self.offset_ns / NS_PER_S,
                "shift_s": self.shift_ns / NS_PER_S, "outliers": self.outliers, "steps": self.steps,
                "shift_changes": self.shifts, "late": self.late}
