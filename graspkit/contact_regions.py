r"""Contact regions :math:`R_i = S \cap \bar B(r_{0i}, \rho)` (paper 003, eq. 11) and their bound :math:`\rho^U`.

A contact planned at :math:`r_{0i}` may land anywhere on the object surface within Euclidean distance
:math:`\rho` of it.  Two kinds of region are provided:

* :class:`PlanarRegion` -- the contact lies on a planar face (a polyhedron face, or an unbounded plane
  through :math:`r_{0i}` with normal :math:`n_i` when no geometry is given).  The region is the disc
  :math:`\{r_{0i} + x_1 o_i + x_2 t_i : \|x\| \le \rho\}` in the contact frame ``(n, o, t)``; the
  normal and the frame are constant on it.
* :class:`SurfaceRegion` -- the contact lies on a primitive surface (cylinder, torus section, plane
  patch of :mod:`graspkit.geometry.surfaces`), with surface parameters; the normal varies on it.
* :class:`EdgeRegion` -- a planar grasp: the contact lies on a straight edge of a polygon (or on the
  unbounded line through it); the region is the segment of half-length :math:`\rho` along the edge,
  and :math:`\rho^U_i` is the distance to the nearer vertex (see :mod:`graspkit._robust_polygon`).

The bound :math:`\rho^U` (edge policy)
---------------------------------------
The paper bounds :math:`\rho` so that every point of every region is *regular* (normal and frame
defined, eqs. 3-5): at a face edge the normal jumps.  graspkit follows the paper: :math:`\rho^U_i` is the
distance from :math:`r_{0i}` to the boundary of its face (polygon edges) or surface patch (the curves
where a non-periodic parameter reaches the end of its range), and :math:`\rho^U = \min_i \rho^U_i`.
For :math:`\rho \le \rho^U` every region is a full disc (or the full ball section of the surface) and
every point in it is regular.  Analyses refuse :math:`\rho > \rho^U` (a region would reach an edge,
where the contact model of the paper does not apply) and Algorithm 2 reports
:math:`\rho^s = \rho^U` with ``limited_by_rho_U = True`` when the grasp is still force-closure at
:math:`\rho^U` (Algorithm 2, step 2).  Patch boundaries where two surfaces join smoothly (the pipe's
cylinder-torus seams) are counted as boundaries too: conservative, and on the pipe irrelevant (its
open ends are nearer).

References
----------
Y. Zheng and W.-H. Qian, IJRR 24(4), 2005: eq. (11), section 3.1.2 (regular points), Algorithm 2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .errors import SpecError
from .grasp import Grasp

__all__ = ["PlanarRegion", "SurfaceRegion", "EdgeRegion", "contact_regions", "rho_upper", "region_outline"]


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    ab = b - a
    L2 = float(ab @ ab)
    t = 0.0 if L2 == 0 else min(1.0, max(0.0, float((p - a) @ ab) / L2))
    return float(np.linalg.norm(p - (a + t * ab)))


@dataclass(frozen=True, eq=False)
class PlanarRegion:
    """A contact region on a planar face: the disc of radius rho about ``center`` in the face.

    Attributes
    ----------
    center : ndarray (3,)
        Nominal contact point :math:`r_{0i}`.
    frame : ndarray (3, 3)
        Columns ``(n, o, t)`` of the contact (constant on the face); region points are
        ``center + x[0] * o + x[1] * t``.
    rho_U : float
        Distance from ``center`` to the face boundary (``inf`` for an unbounded plane; on a triangle
        mesh the boundary of the planar face the contact's triangle lies in, coplanar neighbours
        merged: :attr:`graspkit.geometry.mesh.TriangleMesh.flat_faces`).
    face : int or None
        Face index on the polyhedron (the triangle on a mesh), None for an unbounded plane.
    polygon : ndarray (k, 3) or None
        The face's vertices (for plots; the triangle on a mesh).
    """

    center: np.ndarray
    frame: np.ndarray
    rho_U: float
    face: int | None = None
    polygon: np.ndarray | None = field(default=None, repr=False)

    kind = "planar"

    def point(self, x: Any) -> np.ndarray:
        """Points ``center + x1 o + x2 t`` for in-plane coordinates ``x`` of shape (..., 2)."""
        x = np.asarray(x, dtype=float)
        return self.center + x[..., 0:1] * self.frame[:, 1] + x[..., 1:2] * self.frame[:, 2]

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "planar", "center": self.center.tolist(), "normal": self.frame[:, 0].tolist(),
                "rho_U": float(self.rho_U), "face": self.face}


@dataclass(frozen=True, eq=False)
class SurfaceRegion:
    """A contact region on a primitive surface: ``{surface.point(p) : ||point(p) - center|| <= rho}``.

    Attributes
    ----------
    surface : Cylinder, TorusSection or PlanePatch
    params0 : ndarray (2,)
        Surface parameters of the nominal contact.
    center : ndarray (3,)
    rho_U : float
        Distance from ``center`` to the patch boundary (see the module docstring).
    index : int
        Surface index in the grasp file.
    """

    surface: Any
    params0: np.ndarray
    center: np.ndarray
    rho_U: float
    index: int = 0

    kind = "surface"

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "surface", "center": self.center.tolist(), "params0": self.params0.tolist(),
                "rho_U": float(self.rho_U), "surface": self.index}


@dataclass(frozen=True, eq=False)
class EdgeRegion:
    """A contact region on a straight edge of a polygon (planar grasps): the points
    ``center + s * tangent`` with ``|s| <= rho``.

    Attributes
    ----------
    center : ndarray (2,)
        Nominal contact point.
    normal : ndarray (2,)
        Inward normal (constant on the edge).
    tangent : ndarray (2,)
        Unit direction of the edge (from its start vertex to its end; the contact's frame tangent on an
        unbounded line).
    rho_U : float
        Distance from ``center`` to the nearer end of the edge (its vertices are not regular points),
        ``inf`` on an unbounded line.
    edge : int or None
        Edge index (0-based) on the polygon, None for an unbounded line.
    """

    center: np.ndarray
    normal: np.ndarray
    tangent: np.ndarray
    rho_U: float
    edge: int | None = None

    kind = "edge"

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "edge", "center": self.center.tolist(), "normal": self.normal.tolist(),
                "tangent": self.tangent.tolist(), "rho_U": float(self.rho_U), "edge": self.edge}


def _edge_regions(grasp: Grasp, obj: Any, locs: Any) -> tuple[EdgeRegion, ...]:
    """The regions of a planar grasp: on its polygon's edges, or on the unbounded lines of its contacts."""
    out = []
    for i, con in enumerate(grasp.contacts):
        loc = locs[i] if i < len(locs) else None
        if obj is None or loc is None:
            out.append(EdgeRegion(con.position.copy(), con.normal.copy(), con.frame()[:, 1].copy(), math.inf))
            continue
        if loc.kind != "edge":  # pragma: no cover - a planar grasp file's object is a polygon
            raise SpecError(f"contacts[{i}]: a planar grasp needs its contacts on polygon edges, got a {loc.kind}")
        V = np.asarray(obj.vertices, dtype=float)
        a, b = V[loc.index], V[(loc.index + 1) % len(V)]
        t = (b - a) / np.linalg.norm(b - a)
        rU = min(float(np.linalg.norm(con.position - a)), float(np.linalg.norm(con.position - b)))
        out.append(EdgeRegion(con.position.copy(), con.normal.copy(), t, rU, int(loc.index)))
    return tuple(out)


def _surface_rho_U(surface: Any, p0: np.ndarray, samples: int = 2000) -> float:
    """Distance from ``surface.point(p0)`` to the curves where a non-periodic parameter (or an angle
    range narrower than 2 pi) ends; sampled densely, then refined by a local 1-D search."""
    r0 = surface.point(p0)
    ranges = surface.param_ranges
    best = math.inf
    for k in range(2):
        lo, hi = ranges[k]
        other = 1 - k
        olo, ohi = ranges[other]
        if _is_angle(surface, k) and hi - lo >= 2 * math.pi - 1e-12:
            continue  # a full circle has no boundary
        for end in (lo, hi):
            ts = np.linspace(olo, ohi, samples)
            pars = np.empty((samples, 2))
            pars[:, k] = end
            pars[:, other] = ts
            d = np.linalg.norm(surface.point(pars) - r0, axis=1)
            j = int(np.argmin(d))
            # golden-section refinement around the best sample
            a, b = ts[max(j - 1, 0)], ts[min(j + 1, samples - 1)]
            g = (math.sqrt(5) - 1) / 2

            def dist(t: float) -> float:
                q = np.empty(2)
                q[k], q[other] = end, t
                return float(np.linalg.norm(surface.point(q) - r0))

            c, e = b - g * (b - a), a + g * (b - a)
            fc, fe = dist(c), dist(e)
            for _ in range(60):
                if fc < fe:
                    b, e, fe = e, c, fc
                    c = b - g * (b - a)
                    fc = dist(c)
                else:
                    a, c, fc = c, e, fe
                    e = a + g * (b - a)
                    fe = dist(e)
            best = min(best, float(d[j]), fc, fe)
    return best


def _is_angle(surface: Any, k: int) -> bool:
    name = type(surface).__name__
    if name == "Cylinder":
        return k == 0
    if name == "TorusSection":
        return True
    return False


def contact_regions(source: Any) -> tuple[PlanarRegion | SurfaceRegion | EdgeRegion, ...]:
    """The contact regions of a grasp file (or of a bare grasp).

    Parameters
    ----------
    source : GraspFile or Grasp
        A :class:`~graspkit.spec.GraspFile` with a polyhedron (planar regions clipped to their faces
        through ``rho_U``) or a list of surfaces (surface regions); or a :class:`~graspkit.grasp.Grasp`
        (or a file without an object): every contact on the unbounded plane through its position
        with its normal (``rho_U = inf``).

    Returns
    -------
    tuple of PlanarRegion or SurfaceRegion, one per contact; for a planar grasp (a polygon, or 2-D
    contacts without an object) a tuple of EdgeRegion.
    """
    from .spec import GraspFile

    if isinstance(source, Grasp):
        grasp, obj, locs = source, None, ()
    elif isinstance(source, GraspFile):
        grasp, obj, locs = source.require_grasp("robustness"), source.object, source.locations
    else:
        raise SpecError(f"source: must be a GraspFile or a Grasp, got {type(source).__name__}")
    if grasp.dim == 2:
        return _edge_regions(grasp, obj, locs)
    out: list[PlanarRegion | SurfaceRegion] = []
    for i, con in enumerate(grasp.contacts):
        loc = locs[i] if i < len(locs) else None
        if obj is None or loc is None:
            out.append(PlanarRegion(con.position.copy(), con.frame(), math.inf))
        elif loc.kind == "face":
            # the face's boundary: a polygon's edges; on a mesh, the boundary of the planar face the
            # triangle lies in (coplanar neighbours merged, TriangleMesh.flat_faces)
            segs = obj.face_boundary(loc.index)
            rU = min(_segment_distance(con.position, a, b) for a, b in segs)
            out.append(PlanarRegion(con.position.copy(), con.frame(), rU, loc.index, np.array(obj.face_polygons[loc.index])))
        elif loc.kind == "surface":
            surf = obj[loc.index]
            p0 = np.array(loc.params, dtype=float)
            if type(surf).__name__ == "PlanePatch":
                poly = np.array([surf.point(v) for v in surf.polygon.vertices])
                k = len(poly)
                rU = min(_segment_distance(con.position, poly[j], poly[(j + 1) % k]) for j in range(k))
                out.append(PlanarRegion(con.position.copy(), con.frame(), rU, loc.index, poly))
            else:
                out.append(SurfaceRegion(surf, p0, con.position.copy(), _surface_rho_U(surf, p0), loc.index))
        else:
            raise SpecError(f"contacts[{i}]: robustness needs a 3-D object (faces or surfaces), got a {loc.kind}")
    return tuple(out)


def rho_upper(regions: Any) -> float:
    r""":math:`\rho^U = \min_i \rho^U_i`: the largest radius for which every region point is regular."""
    return float(min(r.rho_U for r in regions))


def region_outline(region: PlanarRegion | SurfaceRegion, rho: float, n: int = 90) -> np.ndarray:
    """Points on the boundary curve of the region of radius ``rho`` (for plots), shape (n, 3)."""
    th = np.linspace(0, 2 * np.pi, n)
    if isinstance(region, PlanarRegion):
        return region.point(rho * np.column_stack([np.cos(th), np.sin(th)]))
    # curved surface: along each parameter-space direction (scaled by the metric at params0), the
    # point at Euclidean distance rho from the centre, by bisection on the step length
    surf, p0, r0 = region.surface, region.params0, region.center
    h = 1e-6
    du = np.linalg.norm(surf.point(p0 + [h, 0.0]) - surf.point(p0 - [h, 0.0])) / (2 * h)
    dv = np.linalg.norm(surf.point(p0 + [0.0, h]) - surf.point(p0 - [0.0, h])) / (2 * h)
    dirs = np.column_stack([np.cos(th) / du, np.sin(th) / dv])
    lo, hi = np.zeros(n), np.full(n, 2.0 * rho)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        far = np.linalg.norm(surf.point(p0 + mid[:, None] * dirs) - r0, axis=1) > rho
        hi = np.where(far, mid, hi)
        lo = np.where(far, lo, mid)
    return surf.point(p0 + lo[:, None] * dirs)
