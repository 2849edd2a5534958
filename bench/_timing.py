"""Timing helper shared by the bench scripts (run as ``python bench/<script>.py``, so importable)."""

from __future__ import annotations

import time


def best_cpu(f, repeat: int):
    """``(result of the last call, best CPU time in seconds)`` of ``repeat`` calls of ``f()``."""
    out, best = None, float("inf")
    for _ in range(repeat):
        t = time.process_time()
        out = f()
        best = min(best, time.process_time() - t)
    return out, best
