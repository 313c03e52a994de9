"""Progress bars (rich) on a terminal only: a redirected stderr (a plant log, CI) gets no frames.

rich redraws in place on a terminal and is widely kept; the hand-written bar it replaces wrote a
carriage-return frame ten times a second into whatever stderr was, hundreds of them in a log file.
"""

from __future__ import annotations

import sys
from typing import TextIO

#: Redraws per second at most (rich's own refresh thread).
REFRESH_PER_S = 8.0


class ProgressBar:
    """``update(done)`` cheaply at any rate (rich is told about one call in ``total / 1000``);
    ``close()`` leaves the final bar on the terminal."""

    def __init__(self, total: int, label: str, stream: TextIO, *, in_bytes: bool = False):
        from rich.console import Console
        from rich.progress import (BarColumn, DownloadColumn, MofNCompleteColumn, Progress, TaskProgressColumn,
                                   TextColumn, TimeElapsedColumn, TimeRemainingColumn)

        self.total = max(int(total), 1)
        self._step = max(1, self.total // 1000)
        self._next = self._step
        self._progress = Progress(TextColumn("{task.description}"), BarColumn(), TaskProgressColumn(),
                                  DownloadColumn() if in_bytes else MofNCompleteColumn(), TimeElapsedColumn(), TextColumn("eta"),
                                  TimeRemainingColumn(), console=Console(file=stream),
                                  refresh_per_second=REFRESH_PER_S)
        self._task = self._progress.add_task(label, total=self.total)
        self._progress.start()
        self.done = 0

    def update(self, done: int) -> None:
        self.done = done
        if done >= self._next or done >= self.total:
            self._next = done + self._step
            self._progress.update(self._task, completed=done)

    def close(self) -> None:
        self._progress.update(self._task, completed=self.done)
        self._progress.stop()


def progress_bar(total: int, label: str, *, enabled: bool = True, stream: TextIO | None = None,
                 min_total: int = 100, in_bytes: bool = False) -> ProgressBar | None:
    """A :class:`ProgressBar` on ``stream`` (stderr) when it is a terminal, progress is wanted and there
    is enough work (``total >= min_total``) to be worth a bar; otherwise None (callers skip updates).
    ``in_bytes``: the counts are bytes (shown as MB)."""
    stream = stream if stream is not None else sys.stderr
    if not enabled or total < min_total or not _is_terminal(stream):
        return None
    return ProgressBar(total, label, stream, in_bytes=in_bytes)


def _is_terminal(stream) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError):   # a closed or file-like stream
        return False
