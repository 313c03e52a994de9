"""The one error path of the console scripts: every failure becomes one line on stderr and an exit code.

- 2: bad usage or a bad input file: :class:`UsageError`, argparse errors (``model.clikit.parser``), a
  ``ValueError`` (the project's input errors subclass it: ``RotorFileError``, ``ResponseMapError``,
  ``ConfigError``, ...) and an ``OSError`` on a named path (missing file, directory given for a file);
- 1: a runtime failure: :class:`RuntimeFailure`, ``RuntimeError``, an ``OSError`` without a path, and
  any unexpected exception (one line too, with how to get the traceback);
- 130: interrupted (Ctrl-C); 141: stdout closed by the reader (``| head``), quietly, as ``yes | head``.

With ``--log-level debug`` (the root logger enabled for DEBUG) the traceback is printed as well.
"""

from __future__ import annotations

import logging
import os
import sys
import traceback
from collections.abc import Callable, Sequence

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2
EXIT_INTERRUPTED = 130
#: 128 + SIGPIPE: what a shell reports for a writer whose reader went away.
EXIT_BROKEN_PIPE = 141


class UsageError(ValueError):
    """Bad usage or bad input (exit 2). The message names the argument or file and what to do."""


class RuntimeFailure(RuntimeError):
    """The command was well formed but could not be carried out (exit 1); the message says why."""


_OS_HINTS = {
    FileNotFoundError: "check the path",
    IsADirectoryError: "give a file, not a directory",
    NotADirectoryError: "a part of the path is not a directory",
    PermissionError: "check the file's permissions",
    FileExistsError: "remove it or choose another name",
}


def one_line(text: str) -> str:
    """A message on one line: its lines joined with '; ' (pydantic and numpy messages span several)."""
    return "; ".join(part.strip() for part in str(text).splitlines() if part.strip()) or "(no message)"


def describe(exc: BaseException) -> tuple[str, int]:
    """(one-line message, exit code) for an exception raised by a command."""
    if isinstance(exc, UsageError):
        return one_line(exc), EXIT_USAGE
    if isinstance(exc, RuntimeFailure):
        return one_line(exc), EXIT_FAILED
    if isinstance(exc, OSError) and exc.filename is not None:
        hint = next((h for cls, h in _OS_HINTS.items() if isinstance(exc, cls)), "check the path")
        return f"{exc.filename}: {exc.strerror or one_line(exc)}; {hint}", EXIT_USAGE
    if isinstance(exc, ValueError):
        return one_line(exc), EXIT_USAGE
    if isinstance(exc, (OSError, RuntimeError)):
        return one_line(exc), EXIT_FAILED
    return (f"unexpected {type(exc).__name__}: {one_line(exc)}; run with --log-level debug for the traceback",
            EXIT_FAILED)


def _silence_stdout() -> None:
    # the interpreter flushes stdout again at exit; point it at /dev/null so that flush cannot fail
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass


def run_cli(prog: str, body: Callable[[list[str]], int | None], argv: Sequence[str] | None = None) -> int:
    """Run ``body(argv)`` and turn whatever it raises into one stderr line and an exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        code = body(argv)
        sys.stdout.flush()          # a closed pipe shows here, inside the handler, not at exit
        return EXIT_OK if code is None else int(code)
    except SystemExit:
        raise                       # argparse: --help (0) or a usage error already printed (2)
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        _silence_stdout()
        return EXIT_BROKEN_PIPE
    except Exception as exc:  # noqa: BLE001 - this is the top-level handler
        if logging.getLogger().isEnabledFor(logging.DEBUG):
            traceback.print_exc(file=sys.stderr)
        message, code = describe(exc)
        print(f"{prog}: error: {message}", file=sys.stderr, flush=True)
        return code
