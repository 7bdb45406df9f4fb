"""The timer the benchmarks share: the best of ``repeat`` runs, each long enough to time."""

from __future__ import annotations

import time
from collections.abc import Callable


def best_of(fn: Callable[[], object], repeat: int = 5, min_time: float = 0.2) -> float:
    """Seconds per call of ``fn``: after one warm-up call, the calls per run double until a run
    takes ``min_time / repeat``; the fastest of ``repeat`` such runs, per call (the minimum is
    the least disturbed by other load, as in ``timeit``)."""
    fn()
    number = 1
    while True:
        start = time.perf_counter()
        for _ in range(number):
            fn()
        if time.perf_counter() - start > min_time / repeat:
            break
        number *= 2
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - start) / number)
    return best
