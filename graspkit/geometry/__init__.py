"""Objects the fingers touch: planar polygons, polyhedra with planar faces, primitive surfaces.

Every object gives points and unit **inward** normals (pointing into the solid); the surfaces also
give contact frames ``(n, o, t)`` with ``n = o x t``. All are immutable; ``from_vertices`` /
``from_faces`` / ``create`` validate at the public boundary, ``moved`` applies
``x -> scale * (R x) + p`` and ``to_dict`` gives a JSON-ready description.

- :class:`Polygon` -- simple planar polygon, counter-clockwise, edge ``i`` from vertex ``i`` to ``i + 1``.
- :class:`Polyhedron` -- closed surface of planar faces, counter-clockwise seen from outside.
- :class:`PlanePatch`, :class:`Cylinder`, :class:`TorusSection` -- parametric primitive surfaces;
  :class:`Surface` is their common protocol and ``AnySurface`` their union.
"""

from .polygon import Polygon
from .polyhedron import Polyhedron
from .surfaces import AnySurface, Cylinder, PlanePatch, Surface, TorusSection

__all__ = ["Polygon", "Polyhedron", "PlanePatch", "Cylinder", "TorusSection", "Surface", "AnySurface"]
