"""Timing helper shared by the benchmarks (run them as ``python bench/NAME.py``)."""

import time


def best(fn, repeat, clock=time.perf_counter):
    """Best-of-``repeat`` time [s] of ``fn()`` on ``clock`` (wall by default; ``time.process_time``,
    the process's CPU time over all its threads, where other work on the machine would swamp wall
    times): the least disturbed run on a noisy machine."""
    times = []
    for _ in range(repeat):
        t = clock()
        fn()
        times.append(clock() - t)
    return min(times)
