"""The exception hierarchy of graspkit.

Every error graspkit raises on purpose derives from :class:`GraspkitError`, which is a
``ValueError``, so ``except ValueError`` keeps working for callers who do not care which.
Messages are one line and name the offending field and value, e.g.
``contacts[2].mu: must be > 0, got -0.1``.
"""

from __future__ import annotations

__all__ = ["GraspkitError", "SpecError", "DegenerateGeometryError", "MissingExtraError"]


class GraspkitError(ValueError):
    """Base class of every error graspkit raises for bad input."""


class SpecError(GraspkitError):
    """A grasp file or an input argument is malformed; the message names the field path."""


class DegenerateGeometryError(GraspkitError):
    """Geometry that cannot be used: self-intersecting polygon, zero-length edge, open surface..."""


class MissingExtraError(ImportError):
    """An optional dependency is not installed; the message names the extra to install."""
