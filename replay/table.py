"""Plain-text table of alert transitions (offline replay output, demo summary)."""

from __future__ import annotations

from datetime import datetime, timezone

from monitor.events import Alert


def _get(a, name):
    return getattr(a, name) if isinstance(a, Alert) else a.get(name)


def alert_table(alerts, *, t0_ns: int | None = None, message_width: int = 90) -> str:
    """One line per transition: time (s after ``t0_ns``, or UTC), rule, sensor, state, severity,
    message. Accepts :class:`Alert` objects or their logged dicts."""
    if not alerts:
        return "(no alerts)"
    rows = [("time", "rule", "sensor", "state", "severity", "message")]
    for a in alerts:
        ts = int(_get(a, "timestamp_ns"))
        when = f"{(ts - t0_ns) / 1e9:8.2f} s" if t0_ns is not None else \
            datetime.fromtimestamp(ts / 1e9, timezone.utc).strftime("%H:%M:%S.%f")[:-3]
        msg = str(_get(a, "message"))
        if len(msg) > message_width:
            msg = msg[: message_width - 3] + "..."
        rows.append((when, str(_get(a, "rule")), str(_get(a, "sensor") or "-"), str(_get(a, "state")),
                     str(_get(a, "severity")), msg))
    widths = [max(len(r[i]) for r in rows) for i in range(5)]
    lines = []
    for k, r in enumerate(rows):
        lines.append("  ".join(c.ljust(w) for c, w in zip(r[:5], widths)) + "  " + r[5])
        if k == 0:
            lines.append("  ".join("-" * w for w in widths) + "  " + "-" * 7)
    return "\n".join(lines)
