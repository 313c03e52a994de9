"""``argparse`` as the console scripts use it: a usage error is one line naming the argument, exit 2."""

from __future__ import annotations

import argparse
import difflib
import math
import sys
from collections.abc import Iterable

from .errors import EXIT_USAGE, one_line


#: Longest wait or period a flag takes [s]: a day. A wait on a plant network beyond that is a
#: mistake (nan, 1e308 would wait forever), not a setting.
MAX_SECONDS_ARG = 86_400.0


class Parser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose errors are one line (``PROG: error: ...; see PROG --help``) instead
    of the usage block and the message; subparsers made with ``add_subparsers`` are of this class too."""

    def error(self, message: str):
        print(f"{self.prog}: error: {one_line(message)}; see {self.prog} --help", file=sys.stderr, flush=True)
        raise SystemExit(EXIT_USAGE)


def _int_at_least(text: str, minimum: int, hint: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if n < minimum:
        raise argparse.ArgumentTypeError(f"{n} {hint}")
    return n


def positive_int(text: str) -> int:
    """An argparse ``type``: an integer >= 1."""
    return _int_at_least(text, 1, "is not a count: give 1 or more")


def non_negative_int(text: str) -> int:
    """An argparse ``type``: an integer >= 0 (a noise seed)."""
    return _int_at_least(text, 0, "is negative: give 0 or more")


def suggest_command(word: str, commands: Iterable[str]) -> str:
    """``" (did you mean simulate?)"`` when ``word`` is close to one of ``commands``, else ``""``."""
    close = difflib.get_close_matches(word, list(commands), n=1, cutoff=0.6)
    return f" (did you mean {close[0]}?)" if close else ""


def _finite_float(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(x):
        raise argparse.ArgumentTypeError(f"{text} is not a finite number")
    return x


def positive_number(text: str) -> float:
    """An argparse ``type``: a finite number > 0 (a factor such as a replay rate)."""
    x = _finite_float(text)
    if not x > 0:
        raise argparse.ArgumentTypeError(f"{x:g}: give a number above 0")
    return x


def positive_seconds(text: str) -> float:
    """An argparse ``type``: a duration [s] > 0 and at most :data:`MAX_SECONDS_ARG`."""
    x = _finite_float(text)
    if not 0 < x <= MAX_SECONDS_ARG:
        raise argparse.ArgumentTypeError(f"{x:g} s: give a time above 0 and at most {MAX_SECONDS_ARG:g} s")
    return x


def non_negative_seconds(text: str) -> float:
    """An argparse ``type``: a duration [s] >= 0 and at most :data:`MAX_SECONDS_ARG`."""
    x = _finite_float(text)
    if not 0 <= x <= MAX_SECONDS_ARG:
        raise argparse.ArgumentTypeError(f"{x:g} s: give a time from 0 to {MAX_SECONDS_ARG:g} s")
    return x
