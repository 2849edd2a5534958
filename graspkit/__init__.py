"""graspkit: exact analytic robotic grasp analysis.

See README.md for conventions (units, inward normals, frames) and the grasp file format.
"""

from ._version import __version__
from .contacts import Contact, ContactModel, make_contact, zeta
from .errors import DegenerateGeometryError, GraspkitError, MissingExtraError, SpecError
from .grasp import Grasp, grasp_matrix

__all__ = [
    "__version__",
    "Contact",
    "ContactModel",
    "make_contact",
    "zeta",
    "Grasp",
    "grasp_matrix",
    "GraspkitError",
    "SpecError",
    "DegenerateGeometryError",
    "MissingExtraError",
    "force_closure",
    "ClosureResult",
]


def __getattr__(name: str):  # lazy: keep `import graspkit` cheap
    if name in ("force_closure", "ClosureResult"):
        from . import closure

        return getattr(closure, name)
    raise AttributeError(f"module 'graspkit' has no attribute {name!r}")
