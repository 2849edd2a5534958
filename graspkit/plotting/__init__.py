"""Figures from result objects (matplotlib, the ``plot`` extra); nothing here computes an analysis.

Each analysis has its own module (``graspkit.plotting.<analysis>``); import them directly.  Use
:func:`pyplot` to get matplotlib with a clear error when the extra is missing.
"""

from __future__ import annotations

from typing import Any

from ..errors import MissingExtraError

__all__ = ["pyplot"]


def pyplot() -> Any:
    """``matplotlib.pyplot`` with the non-interactive Agg backend unless one is already chosen.

    Raises :class:`graspkit.errors.MissingExtraError` naming the ``plot`` extra when matplotlib is
    not installed.
    """
    try:
        import matplotlib
    except ImportError:
        raise MissingExtraError("plotting needs matplotlib: pip install 'graspkit[plot]'") from None
    if matplotlib.get_backend().lower() not in ("agg", "pdf", "svg", "ps", "cairo") and not matplotlib.is_interactive():
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt
