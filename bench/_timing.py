"""Timing helper shared by the benchmarks (run them as ``python bench/NAME.py``)."""

import time


def best(fn, repeat):
    """Best-of-``repeat`` wall time [s] of ``fn()``: the least disturbed run on a noisy machine."""
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)
