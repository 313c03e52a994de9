"""One check for every path a command writes: refused before any work, with the path and what to do.

A file: its suffix is one the command writes (``map -o out.csv`` would otherwise get an ``.npz``
under a ``.csv`` name), it is not a directory, and its folder exists and is writable. A directory
(log and report folders): not an existing file; it is created with its parents when missing.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from .errors import UsageError


def check_output_file(path, suffixes: tuple[str, ...], what: str) -> Path:
    """``path`` as a Path if a file of kind ``what`` (e.g. "MCAP log") can be written there; else UsageError."""
    p = Path(path)
    if p.is_dir():
        raise UsageError(f"{path} is a directory; give a file name in it, e.g. {p / ('out' + suffixes[0])}")
    if suffixes and p.suffix.lower() not in suffixes:
        raise UsageError(f"{path}: a {what} is written as {' or '.join(suffixes)}; give a name ending in "
                         f"{suffixes[0]}")
    folder = p.parent
    if not folder.is_dir():
        raise UsageError(f"{path}: folder {folder} does not exist; create it first or choose another")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise UsageError(f"{path}: folder {folder} is not writable; choose another")
    return p


def check_output_dir(path, what: str) -> Path:
    """``path`` as a Path once it is an existing, writable directory for ``what`` (created if missing)."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise UsageError(f"{path} is a file, not a directory; give a directory for {what}")
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"{path}: cannot create the directory for {what} ({exc.strerror}); choose another") from None
    if not os.access(p, os.W_OK | os.X_OK):
        raise UsageError(f"{path}: directory for {what} is not writable; choose another")
    return p


def output_file_arg(suffixes: tuple[str, ...], what: str):
    """:func:`check_output_file` as an argparse ``type`` (the error names the option)."""
    def parse(text: str) -> Path:
        try:
            return check_output_file(text, suffixes, what)
        except UsageError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
    parse.__name__ = what    # argparse names the type in some messages
    return parse
