"""One logging setup for the three tools: ``--log-level`` (and ``-v``), ISO 8601 times with time zone."""

from __future__ import annotations

import argparse
import logging
import sys
from datetime import datetime

LEVELS = ("debug", "info", "warning", "error")


class IsoFormatter(logging.Formatter):
    """``2026-12-16T13:15:05.123+00:00 INFO monitor: ...``: local time with its UTC offset, so the lines
    of processes on different machines (or a log read in another time zone) can be ordered."""

    def formatTime(self, record: logging.LogRecord, datefmt: str | None = None) -> str:  # noqa: N802
        return datetime.fromtimestamp(record.created).astimezone().isoformat(timespec="milliseconds")


def add_logging_args(parser: argparse.ArgumentParser, *, default: str = "warning") -> None:
    """``--log-level {debug,info,warning,error}`` (case-insensitive) and ``-v/--verbose`` (= debug)."""
    parser.add_argument("--log-level", type=str.lower, choices=LEVELS, default=default, metavar="LEVEL",
                        help=f"log messages of this level and above on stderr: {', '.join(LEVELS)} "
                             f"(default {default}); debug also prints the traceback of an error")
    parser.add_argument("-v", "--verbose", action="store_const", const="debug", dest="log_level",
                        help="the same as --log-level debug")


def setup_logging(level: str, stream=None) -> None:
    """Configure the root logger once per process (replaces any earlier handler)."""
    handler = logging.StreamHandler(stream if stream is not None else sys.stderr)
    handler.setFormatter(IsoFormatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
    root = logging.getLogger()
    for h in list(root.handlers):
        root.removeHandler(h)
    root.addHandler(handler)
    root.setLevel(level.upper())
