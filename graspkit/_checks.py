"""``check_*`` helpers used at the public boundary (internal calls skip them)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .errors import SpecError

__all__ = ["check_vector", "check_unit_normal", "check_positive", "check_finite_array"]


def _fmt(value: Any) -> str:
    arr = np.asarray(value)
    if arr.ndim == 0:
        return repr(value.item() if hasattr(value, "item") else value)
    return np.array2string(arr, separator=", ", threshold=12, precision=6)


def check_finite_array(value: Any, name: str, shape: tuple[int | None, ...] | None = None) -> np.ndarray:
    """Return ``value`` as a float array, or raise :class:`SpecError` naming ``name``."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise SpecError(f"{name}: must be numbers, got {value!r}") from None
    if shape is not None:
        ok = arr.ndim == len(shape) and all(s is None or s == d for s, d in zip(shape, arr.shape))
        if not ok:
            want = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ")"
            raise SpecError(f"{name}: must have shape {want}, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise SpecError(f"{name}: must be finite, got {_fmt(arr)}")
    return arr


def check_vector(value: Any, name: str, dim: int | tuple[int, ...]) -> np.ndarray:
    """A finite vector of length ``dim`` (or one of the lengths in a tuple)."""
    dims = (dim,) if isinstance(dim, int) else tuple(dim)
    arr = check_finite_array(value, name)
    if arr.ndim != 1 or arr.shape[0] not in dims:
        want = " or ".join(str(d) for d in dims)
        raise SpecError(f"{name}: must be a list of {want} numbers, got {_fmt(value)}")
    return arr


def check_unit_normal(value: Any, name: str, dim: int | tuple[int, ...], *, zero_tol: float = 1e-12) -> np.ndarray:
    """A finite non-zero vector, returned normalised (a non-unit normal is accepted)."""
    arr = check_vector(value, name, dim)
    norm = float(np.linalg.norm(arr))
    if norm <= zero_tol:
        raise SpecError(f"{name}: must be a non-zero vector, got {_fmt(arr)}")
    return arr / norm


def check_positive(value: Any, name: str, *, allow_zero: bool = False) -> float:
    """A finite real number > 0 (or >= 0 with ``allow_zero``)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise SpecError(f"{name}: must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise SpecError(f"{name}: must be finite, got {v!r}")
    if allow_zero and v < 0:
        raise SpecError(f"{name}: must be >= 0, got {v!r}")
    if not allow_zero and v <= 0:
        raise SpecError(f"{name}: must be > 0, got {v!r}")
    return v
