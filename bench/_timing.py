"""Timing helper shared by the bench scripts (run as ``python bench/<script>.py``, so importable)."""

from __future__ import annotations

import time


def best_cpu(f, repeat: int, clock=time.process_time):
    """``(result of the last call, best time in seconds)`` of ``repeat`` calls of ``f()``, on ``clock``
    (CPU time by default; ``time.perf_counter`` for wall time)."""
    out, best = None, float("inf")
    for _ in range(repeat):
        t = clock()
        out = f()
        best = min(best, clock() - t)
    return out, best
