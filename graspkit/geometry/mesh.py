r"""Triangle meshes: load (STL, OBJ, PLY), snap contacts to the surface, sample candidate grasps.

Loading needs the optional ``mesh`` extra (trimesh, imported when used); everything else is numpy:
closest points on triangles (Ericson, *Real-Time Collision Detection*, 2005, sec. 5.1.5) and
ray-triangle intersection (Moller & Trumbore, 1997), brute force over all faces in chunks -- O(P F)
work for P query points and F faces, fine for the meshes of benchmarks and small datasets.

Normals are the faces' unit **inward** normals (a watertight mesh with negative volume is turned
inside out first, so that inward is well defined).  Samplers take a seed and are reproducible:

* :func:`sample_contacts` -- N sets of m points, uniform on the surface (area weighted);
* :func:`sample_antipodal` -- N antipodal pairs: a surface point, a ray into the object inside its
  friction cone, the point where the ray leaves the object, kept when the line of the two points lies
  inside both friction cones (the two-finger candidates of Dex-Net-style datasets).

References
----------
C. Ericson, *Real-Time Collision Detection*, Morgan Kaufmann, 2005, sec. 5.1.5;
T. Moller and B. Trumbore, "Fast, minimum storage ray-triangle intersection", JGT 2(1), 1997.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from .._checks import check_finite_array, check_positive
from ..errors import DegenerateGeometryError, MissingExtraError, SpecError

__all__ = ["TriangleMesh", "load_mesh", "SnapResult", "sample_contacts", "sample_antipodal", "FLAT_ANGLE"]

#: Triangles sharing an edge belong to one planar face of the mesh when their normals are within this
#: angle (radians) of the normal of the face's first triangle (float32 STL coordinates of a unit-sized
#: mesh give normals accurate to ~1e-7; the facets of a tessellated curved surface differ by far more).
FLAT_ANGLE = 1e-6


def _trimesh():
    try:
        import trimesh
    except ImportError:  # pragma: no cover - trimesh is in the test extra
        raise MissingExtraError("triangle meshes need trimesh: pip install 'graspkit[mesh]'") from None
    return trimesh


@dataclass(frozen=True, eq=False)
class SnapResult:
    """Result of :meth:`TriangleMesh.snap`.

    Attributes
    ----------
    positions : ndarray, shape (..., 3)
        Closest points on the surface.
    normals : ndarray, shape (..., 3)
        Unit inward normals of the faces the points lie on.
    faces : ndarray of int, shape (...)
    distances : ndarray, shape (...)
        Distance from each query point to its surface point (length units).
    """

    positions: np.ndarray
    normals: np.ndarray
    faces: np.ndarray
    distances: np.ndarray

    def to_dict(self) -> dict[str, Any]:
        return {"positions": self.positions.tolist(), "normals": self.normals.tolist(),
                "faces": self.faces.tolist(), "distances": self.distances.tolist()}


@dataclass(frozen=True, eq=False)
class TriangleMesh:
    """An immutable triangle mesh with inward face normals.

    Build it with :func:`load_mesh` or :meth:`from_arrays` (both validate).

    Attributes
    ----------
    vertices : ndarray, shape (V, 3)
    faces : ndarray of int, shape (F, 3)
        Counter-clockwise seen from outside.
    normals : ndarray, shape (F, 3)
        Unit inward face normals.
    areas : ndarray, shape (F,)
    watertight : bool
        Every edge is shared by exactly two faces (consistently oriented).
    source : str
    """

    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray
    areas: np.ndarray
    watertight: bool
    source: str = "<arrays>"

    @classmethod
    def from_arrays(cls, vertices: Any, faces: Any, *, source: str = "<arrays>", area_tol: float = 1e-14) -> "TriangleMesh":
        """Validated mesh from vertex and face arrays (faces of zero area are dropped)."""
        V = check_finite_array(vertices, "vertices", (None, 3))
        try:
            F = np.asarray(faces, dtype=np.int64)
        except (TypeError, ValueError):
            raise SpecError(f"faces: must be integer vertex indices, got {faces!r}") from None
        if F.ndim != 2 or F.shape[1] != 3 or F.shape[0] == 0:
            raise SpecError(f"faces: must have shape (F, 3) with F >= 1, got shape {F.shape}")
        if F.min() < 0 or F.max() >= len(V):
            raise SpecError(f"faces: vertex indices must be in 0..{len(V) - 1}, got {int(F.min())}..{int(F.max())}")
        a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
        cr = np.cross(b - a, c - a)
        dbl = np.linalg.norm(cr, axis=1)
        size = float(np.ptp(V, axis=0).max()) if len(V) else 0.0
        keep = dbl > area_tol * max(size, 1e-300) ** 2
        if not keep.any():
            raise DegenerateGeometryError(f"{source}: every face has zero area")
        F, cr, dbl = F[keep], cr[keep], dbl[keep]
        edges = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
        _, counts = np.unique(edges, axis=0, return_counts=True)
        directed = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
        consistent = len(np.unique(directed, axis=0)) == len(directed)
        watertight = bool(np.all(counts == 2) and consistent)
        outward = cr / dbl[:, None]
        if watertight:
            # signed volume (divergence theorem): negative means the faces are clockwise from outside
            vol = float(np.einsum("ij,ij->i", V[F[:, 0]], np.cross(V[F[:, 1]], V[F[:, 2]])).sum() / 6.0)
            if vol < 0:
                F = F[:, ::-1].copy()
                outward = -outward
        return cls(vertices=V, faces=F, normals=-outward, areas=0.5 * dbl, watertight=watertight, source=source)

    @property
    def triangles(self) -> np.ndarray:
        """Corner coordinates, shape (F, 3, 3)."""
        return self.vertices[self.faces]

    @property
    def size(self) -> float:
        """Length of the bounding-box diagonal."""
        return float(np.linalg.norm(np.ptp(self.vertices, axis=0)))

    @property
    def face_polygons(self) -> list[np.ndarray]:
        """Each triangle's corners, a list of F arrays of shape (3, 3) (the interface of
        :attr:`graspkit.geometry.Polyhedron.face_polygons`, for plots; the planar face a triangle lies
        in is :attr:`flat_faces`, its boundary :meth:`face_boundary`)."""
        return list(self.triangles)

    @cached_property
    def flat_faces(self) -> np.ndarray:
        """The planar face of each triangle, labels ``0..K-1`` of shape (F,) (in order of first triangle).

        A face grows from its first triangle through shared edges (an edge of exactly two triangles,
        sharing vertex indices) to every triangle whose normal is within :data:`FLAT_ANGLE` of the
        first one's: the two triangles of a box side are one face; the facets of a tessellated
        cylinder stay apart, and so do coplanar triangles that touch only at a vertex or are joined
        only through other faces.  A mesh of unshared vertices (a triangle soup) has one face per
        triangle."""
        F = self.faces
        nF = len(F)
        edges = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
        owner = np.tile(np.arange(nF), 3)
        _, inv, counts = np.unique(edges, axis=0, return_inverse=True, return_counts=True)
        inv = inv.ravel()
        pairs = counts[inv] == 2
        order = np.argsort(inv[pairs], kind="stable")
        two = owner[pairs][order].reshape(-1, 2)  # the two triangles of each manifold edge
        nbrs: list[list[int]] = [[] for _ in range(nF)]
        for a, b in two:
            nbrs[a].append(int(b))
            nbrs[b].append(int(a))
        cos_tol = float(np.cos(FLAT_ANGLE))
        label = np.full(nF, -1, dtype=np.int64)
        k = 0
        for f0 in range(nF):
            if label[f0] >= 0:
                continue
            label[f0] = k
            n0 = self.normals[f0]
            stack = [f0]
            while stack:
                f = stack.pop()
                for g in nbrs[f]:
                    if label[g] < 0 and float(self.normals[g] @ n0) >= cos_tol:
                        label[g] = k
                        stack.append(g)
            k += 1
        label.setflags(write=False)
        return label

    def face_boundary(self, index: int) -> np.ndarray:
        """The boundary of the planar face of triangle ``index`` (:attr:`flat_faces`): its edges used
        by one of its triangles only, as segments of shape (k, 2, 3).  A contact region about a point
        of the face stays in the face up to the distance to these segments (``rho_U`` in
        :mod:`graspkit.contact_regions`)."""
        tri = np.flatnonzero(self.flat_faces == self.flat_faces[int(index)])
        F = self.faces[tri]
        edges = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
        uniq, counts = np.unique(edges, axis=0, return_counts=True)
        return self.vertices[uniq[counts == 1]]

    @property
    def volume(self) -> float:
        """Enclosed volume (divergence theorem; > 0 for a watertight mesh, which is oriented outward
        by :meth:`from_arrays`); meaningless for an open mesh."""
        T = self.triangles
        return float(np.einsum("ij,ij->i", T[:, 0], np.cross(T[:, 1], T[:, 2])).sum() / 6.0)

    def centroid(self) -> np.ndarray:
        """Centre of mass of the solid (uniform density) for a watertight mesh, else of the surface."""
        T = self.triangles
        if self.watertight:
            vol6 = np.einsum("ij,ij->i", T[:, 0], np.cross(T[:, 1], T[:, 2]))
            if abs(vol6.sum()) > 0:
                return (vol6[:, None] * T.sum(axis=1)).sum(axis=0) / (4.0 * vol6.sum())
        return (self.areas[:, None] * T.mean(axis=1)).sum(axis=0) / self.areas.sum()

    def moved(self, rotation: Any, translation: Any, scale: float = 1.0) -> "TriangleMesh":
        R = np.asarray(rotation, dtype=float)
        p = np.asarray(translation, dtype=float)
        return TriangleMesh.from_arrays(scale * self.vertices @ R.T + p, self.faces, source=self.source)

    def to_dict(self) -> dict[str, Any]:
        return {"mesh": {"source": self.source, "vertices": len(self.vertices), "faces": len(self.faces),
                         "watertight": self.watertight}}

    # -- queries ---------------------------------------------------------------------------
    def snap(self, points: Any, *, max_distance: float | None = None, chunk: int = 2048) -> SnapResult:
        """Closest surface points of ``points`` (shape (..., 3)) with their inward face normals.

        Raises :class:`SpecError` naming the first point farther than ``max_distance`` (length units).
        """
        P = check_finite_array(points, "points")
        if P.shape[-1:] != (3,):
            raise SpecError(f"points: must have shape (..., 3), got shape {P.shape}")
        flat = P.reshape(-1, 3)
        pos = np.empty_like(flat)
        fid = np.empty(len(flat), dtype=np.int64)
        dist = np.empty(len(flat))
        T = self.triangles
        step = max(1, chunk * 64 // max(len(T), 1))
        for s in range(0, len(flat), step):
            q = flat[s : s + step]
            cp = _closest_on_triangles(q, T)  # (n, F, 3)
            d2 = np.sum((cp - q[:, None, :]) ** 2, axis=2)
            j = np.argmin(d2, axis=1)
            pos[s : s + step] = cp[np.arange(len(q)), j]
            fid[s : s + step] = j
            dist[s : s + step] = np.sqrt(d2[np.arange(len(q)), j])
        if max_distance is not None:
            tol = check_positive(max_distance, "max_distance", allow_zero=True)
            far = np.flatnonzero(dist > tol)
            if far.size:
                k = int(far[0])
                raise SpecError(f"points[{k}]: {dist[k]:.6g} from the mesh surface (max_distance {tol:g}), got {flat[k].tolist()}")
        shape = P.shape[:-1]
        return SnapResult(pos.reshape(P.shape), self.normals[fid].reshape(P.shape), fid.reshape(shape), dist.reshape(shape))

    def faces_near(self, point: Any, tol: float) -> tuple[np.ndarray, np.ndarray]:
        """Every face within ``tol`` (length units) of one point ``(3,)``, in face order.

        Returns ``(faces, distances)``: int array ``(k,)`` ascending and their distances; empty when
        the point is farther than ``tol`` from every face.  A point on an edge or a vertex of the mesh
        lies on several faces; the caller chooses among their normals.
        """
        q = check_finite_array(point, "point", (3,))
        d = np.linalg.norm(_closest_on_triangles(q[None, :], self.triangles)[0] - q, axis=1)
        idx = np.flatnonzero(d <= tol)
        return idx, d[idx]

    def ray_exit(self, origins: np.ndarray, directions: np.ndarray, *, t_min: float = 1e-9) -> tuple[np.ndarray, np.ndarray]:
        """First intersection of each ray with the surface beyond ``t_min * size``: (t, face), t = inf if none."""
        T = self.triangles
        a, e1, e2 = T[:, 0], T[:, 1] - T[:, 0], T[:, 2] - T[:, 0]
        t_out = np.full(len(origins), np.inf)
        f_out = np.full(len(origins), -1, dtype=np.int64)
        step = max(1, 2048 * 64 // max(len(T), 1))
        eps = t_min * self.size
        for s in range(0, len(origins), step):
            o = origins[s : s + step, None, :]
            d = directions[s : s + step, None, :]
            pvec = np.cross(d, e2[None])
            det = np.sum(e1[None] * pvec, axis=2)
            ok = np.abs(det) > 1e-14 * self.size ** 2
            inv = np.divide(1.0, det, out=np.zeros_like(det), where=ok)
            tvec = o - a[None]
            u = np.sum(tvec * pvec, axis=2) * inv
            qvec = np.cross(tvec, e1[None])
            v = np.sum(d * qvec, axis=2) * inv
            t = np.sum(e2[None] * qvec, axis=2) * inv
            hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > eps)
            t = np.where(hit, t, np.inf)
            j = np.argmin(t, axis=1)
            t_out[s : s + step] = t[np.arange(len(j)), j]
            f_out[s : s + step] = np.where(np.isfinite(t_out[s : s + step]), j, -1)
        return t_out, f_out

    def sample_surface(self, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``n`` points uniform on the surface: (points (n, 3), inward normals (n, 3), faces (n,))."""
        f = rng.choice(len(self.faces), size=n, p=self.areas / self.areas.sum())
        r1, r2 = rng.random(n), rng.random(n)
        s = np.sqrt(r1)
        w = np.stack([1 - s, s * (1 - r2), s * r2], axis=1)
        pts = np.einsum("nk,nkj->nj", w, self.triangles[f])
        return pts, self.normals[f], f


def _closest_on_triangles(p: np.ndarray, T: np.ndarray) -> np.ndarray:
    """Closest point of every triangle to every point (Ericson 5.1.5): shape (n, F, 3)."""
    a, b, c = T[None, :, 0], T[None, :, 1], T[None, :, 2]
    p = p[:, None, :]
    ab, ac, ap = b - a, c - a, p - a
    d1, d2 = np.sum(ab * ap, -1), np.sum(ac * ap, -1)
    bp = p - b
    d3, d4 = np.sum(ab * bp, -1), np.sum(ac * bp, -1)
    cp = p - c
    d5, d6 = np.sum(ab * cp, -1), np.sum(ac * cp, -1)
    vc = d1 * d4 - d3 * d2
    vb = d5 * d2 - d1 * d6
    va = d3 * d6 - d5 * d4

    def div(x, y):
        return np.divide(x, y, out=np.zeros_like(x), where=y != 0)

    denom = va + vb + vc
    v_in, w_in = div(vb, denom), div(vc, denom)
    out = a + ab * v_in[..., None] + ac * w_in[..., None]  # interior
    w_bc = div(d4 - d3, (d4 - d3) + (d5 - d6))
    out = np.where(((va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0))[..., None], b + (c - b) * w_bc[..., None], out)
    w_ac = div(d2, d2 - d6)
    out = np.where(((vb <= 0) & (d2 >= 0) & (d6 <= 0))[..., None], a + ac * w_ac[..., None], out)
    out = np.where(((d6 >= 0) & (d5 <= d6))[..., None], np.broadcast_to(c, out.shape), out)
    v_ab = div(d1, d1 - d3)
    out = np.where(((vc <= 0) & (d1 >= 0) & (d3 <= 0))[..., None], a + ab * v_ab[..., None], out)
    out = np.where(((d3 >= 0) & (d4 <= d3))[..., None], np.broadcast_to(b, out.shape), out)
    out = np.where(((d1 <= 0) & (d2 <= 0))[..., None], np.broadcast_to(a, out.shape), out)
    return out


def load_mesh(path: str | Path) -> TriangleMesh:
    """Read an STL, OBJ or PLY file (trimesh, the ``mesh`` extra) as a :class:`TriangleMesh`."""
    trimesh = _trimesh()
    p = Path(path)
    if p.suffix.lower() not in (".stl", ".obj", ".ply"):
        raise SpecError(f"{path}: mesh must be .stl, .obj or .ply, got {p.suffix or 'no extension'!r}")
    if not p.is_file():
        raise SpecError(f"{path}: cannot read the file: no such file")
    try:
        tm = trimesh.load(str(p), force="mesh", process=True)
    except Exception as exc:  # noqa: BLE001 -- trimesh raises many types for bad files
        raise SpecError(f"{path}: cannot read the mesh: {type(exc).__name__}: {' '.join(str(exc).split())}") from None
    if len(getattr(tm, "faces", [])) == 0:
        raise DegenerateGeometryError(f"{path}: no triangles could be read (not a mesh file, or an empty mesh)")
    return TriangleMesh.from_arrays(np.asarray(tm.vertices), np.asarray(tm.faces), source=str(path))


def _check_count(value: Any, name: str, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        raise SpecError(f"{name}: must be an integer >= {low}, got {value!r}")
    return int(value)


def sample_contacts(mesh: TriangleMesh, n: int, m: int, *, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """``n`` random ``m``-contact sets on the surface: positions and inward normals, shape (n, m, 3)."""
    n = _check_count(n, "n", 1)
    m = _check_count(m, "m", 1)
    pts, nrm, _ = mesh.sample_surface(n * m, np.random.default_rng(seed))
    return pts.reshape(n, m, 3), nrm.reshape(n, m, 3)


def _cone_directions(n: np.ndarray, half_angle: float, rng: np.random.Generator) -> np.ndarray:
    """Unit directions uniform (in solid angle) inside the cone of ``half_angle`` about each ``n``."""
    k = len(n)
    cos_t = 1.0 - rng.random(k) * (1.0 - np.cos(half_angle))
    phi = 2 * np.pi * rng.random(k)
    axis = np.zeros_like(n)
    axis[np.arange(k), np.argmin(np.abs(n), axis=1)] = 1.0
    o = np.cross(axis, n)
    o /= np.linalg.norm(o, axis=1, keepdims=True)
    t = np.cross(n, o)
    sin_t = np.sqrt(1 - cos_t**2)
    return cos_t[:, None] * n + sin_t[:, None] * (np.cos(phi)[:, None] * o + np.sin(phi)[:, None] * t)


def sample_antipodal(
    mesh: TriangleMesh, n: int, *, mu: float, seed: int = 0, max_rounds: int = 50
) -> tuple[np.ndarray, np.ndarray]:
    """``n`` antipodal contact pairs: positions and inward normals, shape (n, 2, 3).

    A pair is kept when the segment between the points lies strictly inside both friction cones of
    half-angle ``arctan(mu)`` (so the two-finger squeeze along it is a strictly internal force).
    Raises :class:`DegenerateGeometryError` when ``max_rounds`` rounds of ``2 n`` tries find fewer.
    """
    n = _check_count(n, "n", 1)
    mu = check_positive(mu, "mu")
    rng = np.random.default_rng(seed)
    cos_a = 1.0 / np.sqrt(1.0 + mu * mu)
    P_out, N_out = [], []
    got = 0
    for _ in range(max_rounds):
        p1, n1, _ = mesh.sample_surface(2 * n, rng)
        d = _cone_directions(n1, np.arctan(mu), rng)
        t, f = mesh.ray_exit(p1, d)
        ok = np.isfinite(t)
        p2 = p1 + t[:, None] * d
        n2 = np.where(ok[:, None], mesh.normals[np.maximum(f, 0)], 0.0)
        u = np.divide(p2 - p1, t[:, None], out=np.zeros_like(p1), where=ok[:, None])
        ok &= (np.sum(u * n1, axis=1) > cos_a) & (np.sum(-u * n2, axis=1) > cos_a)
        idx = np.flatnonzero(ok)[: n - got]
        P_out.append(np.stack([p1[idx], p2[idx]], axis=1))
        N_out.append(np.stack([n1[idx], n2[idx]], axis=1))
        got += len(idx)
        if got >= n:
            return np.concatenate(P_out), np.concatenate(N_out)
    raise DegenerateGeometryError(f"mesh: found only {got} of {n} antipodal pairs at mu = {mu:g} in {max_rounds} rounds")
