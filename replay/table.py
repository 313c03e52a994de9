"""Tables of alert transitions (offline replay output, demo summary) and of backtest counts, laid out by rich.

rich fits the table to a terminal's width and wraps a long message inside its column (the former
hand-made table cut messages at 90 characters); into a file or a pipe it draws plain text, no
colours, wide enough that no row is wrapped, so the lines stay greppable.
"""

from __future__ import annotations

import io
import shutil
import sys
from datetime import datetime, timezone

from monitor.events import Alert

#: Line width when the output is not a terminal: wide enough for any message on one line.
FILE_WIDTH = 400


def _plain_box():
    from rich.box import Box

    # rich's SIMPLE_HEAD with an ASCII rule: a log file or a pipe in any encoding can take it
    return Box("    \n    \n -- \n    \n    \n    \n    \n    \n", ascii=True)


def _get(a, name):
    return getattr(a, name) if isinstance(a, Alert) else a.get(name)


def alert_table(alerts, *, t0_ns: int | None = None, width: int | None = None) -> str:
    """One row per transition: time (s after ``t0_ns``, or UTC), rule, sensor, state, severity,
    message. Accepts :class:`Alert` objects or their logged dicts. ``width``: the line width
    (default: the terminal's when stdout is one, else :data:`FILE_WIDTH`)."""
    if not alerts:
        return "(no alerts)"
    rows = []
    for a in alerts:
        ts = int(_get(a, "timestamp_ns"))
        when = f"{(ts - t0_ns) / 1e9:.2f} s" if t0_ns is not None else \
            datetime.fromtimestamp(ts / 1e9, timezone.utc).strftime("%H:%M:%S.%f")[:-3]
        rows.append([when, str(_get(a, "rule")), str(_get(a, "sensor") or "-"), str(_get(a, "state")),
                     str(_get(a, "severity")), str(_get(a, "message"))])
    return rows_table(["time", "rule", "sensor", "state", "severity", "message"], rows, right={"time"},
                      wrap={"message"}, width=width)


def rows_table(columns, rows, *, right=(), wrap=(), width: int | None = None) -> str:
    """A table of text cells: columns named in ``right`` right-aligned, those in ``wrap`` folded to
    fit the width (the others never wrap). ``width`` as :func:`alert_table`."""
    from rich.console import Console
    from rich.table import Table

    if width is None:
        width = shutil.get_terminal_size().columns if sys.stdout.isatty() else FILE_WIDTH
    table = Table(box=_plain_box(), pad_edge=False, show_edge=False)
    for name in columns:
        if name in wrap:
            table.add_column(name, overflow="fold", justify="right" if name in right else "left")
        else:
            table.add_column(name, no_wrap=True, justify="right" if name in right else "left")
    for row in rows:
        table.add_row(*row)
    buf = io.StringIO()
    Console(file=buf, width=width, color_system=None, force_terminal=False, highlight=False).print(table)
    return "\n".join(line.rstrip() for line in buf.getvalue().rstrip("\n").splitlines())
