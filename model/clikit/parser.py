"""``argparse`` as the console scripts use it: a usage error is one line naming the argument, exit 2."""

from __future__ import annotations

import argparse
import difflib
import sys
from collections.abc import Iterable

from .errors import EXIT_USAGE, one_line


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
