r"""Exact graspable finger position regions on polygons (Yu, Li & Tsuji, section 3).

For a candidate combination of ``n`` edges (see :mod:`graspkit.planar.edge_candidates`) finger
``i`` sits at :math:`r_i = r_{0i} + l_i t_i`, :math:`0 \le l_i \le L_i` (eqs. 9-12).  Moment
equilibrium of the force set :math:`k = H_1 \alpha` is :math:`(l^T A + b) H_1 \alpha = 0`,
:math:`\alpha \ge 0` (eqs. 13-18).  Writing

.. math:: g_j(l) = (l^T A + b)\, h_{1j} = c_j^T l + d_j, \qquad j = 1, \dots, m,

each :math:`P_j = \{l : g_j(l) = 0\}` is a boundary hyperplane (eq. 19).  A nonzero
:math:`\alpha \ge 0` with :math:`\sum_j \alpha_j g_j(l) = 0` exists exactly when zero lies in the
convex hull of the numbers :math:`g_j(l)`, i.e. when they are *not all strictly of one sign*.  So
the graspable finger position region (GFPR, eq. 49) is

.. math:: V_l = B \setminus (C^+ \cup C^-), \qquad
          C^\pm = \{l : \pm g_j(l) > 0 \ \forall j\},\quad B = \{0 \le l \le L\},

the box minus two disjoint open convex polytopes.  graspkit computes :math:`V_l` this way (exact,
two polytopes per candidate) and its volume as ``vol(B) - vol(cl C+ ∩ B) - vol(cl C- ∩ B)``.
This also covers what Proposition 2 leaves out: with a single span vector the union of pairs
(eq. 37) is empty although :math:`V_l = P_1 \cap B` (a lower-dimensional set) is not; and
:math:`\alpha = 0` (no force at all) is never counted as a grasp.  The paper's convex polytopes
:math:`V^1_{qr} = \{g_q \ge 0, g_r \le 0\} \cap B` and :math:`V^2_{qr}` (eqs. 33-35) are available
too (:attr:`FingerRegion.paper_polytopes`); their union is :math:`V_l` for ``m >= 2``.

Force closure.  At ``l`` in :math:`V_l` the grasp is force-closure exactly when an equilibrium
force set exists with every finger strictly inside its friction cone (every :math:`k_{ij} > 0`)
and the contacts do not all coincide (the grasp matrix then has rank 3).  The relative interior of
the equilibrium cone is :math:`\{H_1\alpha : \alpha > 0\}`, so this holds exactly when

* some equilibrium force set uses every cone edge (:attr:`EdgeCandidate.full_support`), and
* the :math:`g_j(l)` take *both* strict signs (or all vanish).

The force-closure part therefore differs from :math:`V_l` only on the boundary pieces where some
:math:`g_j = 0` and all others have one sign (a set of measure zero), unless the candidate lacks full
support, in which case no position is force-closure.  ``force_closure_volume`` is either ``volume``
or 0 accordingly; :meth:`FingerRegion.classify` tells the cases apart at any ``l``.

Non-convex polygons: the paper's model is a point finger that can touch any boundary point; graspkit
uses the polygon's inward normals (correct at reflex vertices, see
:class:`~graspkit.geometry.Polygon`) and does **not** check whether a real finger can reach an edge
inside a pocket.  Results for such polygons carry ``reachability_checked = False`` and list the
``pocket_edges`` (edges not on the convex hull, which a finger may be unable to reach).

References
----------
Y. Yu, Y. Li and S. Tsuji, "A Novel Analytical Method for Finger Position Regions on Grasped
Object", sections 3 and 5.2, eqs. (9)-(49), (59)-(67).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property, lru_cache
from itertools import combinations
from typing import Any, Sequence

import numpy as np

from .._checks import check_finite_array, check_positive
from ..errors import SpecError
from ..geometry import Polygon
from .edge_candidates import RAY_TOL, EdgeCandidate, _candidate, _check_edges, _check_mu, edge_candidates

__all__ = [
    "ConvexPolytope",
    "FingerRegion",
    "finger_position_region",
    "finger_position_regions",
    "pocket_edges",
    "MEMBER_RTOL",
]

#: Default relative tolerance of membership tests: a signed distance to a hyperplane ``P_j`` (or to
#: the box) within ``MEMBER_RTOL`` times the box diagonal counts as on it.
MEMBER_RTOL = 1e-9

#: A region volume below ``VOLUME_RTOL`` times the box volume is rounding of ``vol(B) - vol(C+) -
#: vol(C-)`` and is reported as 0.
VOLUME_RTOL = 1e-12

#: Classes returned by :meth:`FingerRegion.classify`.
OUTSIDE_BOX, NOT_GRASPABLE, EQUILIBRIUM, FORCE_CLOSURE = 0, 1, 2, 3
CLASS_NAMES = ("outside_box", "not_graspable", "equilibrium_only", "force_closure")


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def pocket_edges(polygon: Polygon) -> tuple[int, ...]:
    """Edges (0-based) that do not lie on the polygon's convex hull boundary, ascending.

    A finger may be unable to reach (part of) such an edge; graspkit's regions assume it can.
    Empty for a convex polygon.
    """
    if polygon.is_convex:
        return ()
    from scipy.spatial import ConvexHull

    hull = ConvexHull(polygon.vertices)
    eq = hull.equations  # a.x + c <= 0 inside
    out = []
    tol = 1e-9 * polygon.bbox_diagonal
    for i in range(polygon.n_edges):
        a, b = polygon.vertices[i], polygon.edge_ends[i]
        on = np.any((np.abs(eq[:, :2] @ a + eq[:, 2]) <= tol) & (np.abs(eq[:, :2] @ b + eq[:, 2]) <= tol))
        if not on:
            out.append(i)
    return tuple(out)


# ----------------------------------------------------------------------------- convex polytopes


@lru_cache(maxsize=64)
def _subsets(k: int, n: int) -> np.ndarray:
    return np.array(list(combinations(range(k), n)), dtype=int).reshape(-1, n)


def _vertices(A: np.ndarray, b: np.ndarray, tol: float) -> np.ndarray:
    """Vertices of ``{x : A x <= b}`` (bounded), by trying every ``n``-subset of the rows."""
    k, n = A.shape
    subsets = _subsets(k, n)
    As = A[subsets]  # (c, n, n)
    bs = b[subsets]
    det = np.linalg.det(As)
    rowscale = np.prod(np.linalg.norm(As, axis=2), axis=1)
    good = np.abs(det) > 1e-12 * rowscale
    if not np.any(good):
        return np.zeros((0, n))
    x = np.linalg.solve(As[good], bs[good][..., None])[..., 0]
    x = x[np.all(x @ A.T <= b + tol, axis=1)]
    if len(x) == 0:
        return np.zeros((0, n))
    return _dedupe(x, tol)


def _dedupe(x: np.ndarray, tol: float) -> np.ndarray:
    """Sorted points without those within 10 tol of an earlier one (the same vertex twice)."""
    x = x[np.lexsort(x.T[::-1])]
    close = np.abs(x[:, None, :] - x[None, :, :]).max(axis=2) <= 10 * tol
    dup = np.any(np.tril(close, -1), axis=1)
    return x[~dup]


def _volume(vertices: np.ndarray, n: int, tol: float) -> tuple[float, int]:
    """n-dimensional volume and affine dimension of the convex hull of ``vertices``."""
    if len(vertices) == 0:
        return 0.0, -1
    centred = vertices - vertices.mean(axis=0)
    sv = np.linalg.svd(centred, compute_uv=False) if len(vertices) > 1 else np.zeros(0)
    dim = int(np.count_nonzero(sv > tol))
    if dim < n:
        return 0.0, dim
    if n == 1:
        return float(vertices.max() - vertices.min()), 1
    from scipy.spatial import ConvexHull

    return float(ConvexHull(vertices).volume), n


@dataclass(frozen=True, eq=False)
class ConvexPolytope:
    r"""A bounded convex polytope ``{l : A l <= b}`` with its vertices.

    Attributes
    ----------
    label : str
        What it is, e.g. ``"V_34^1"`` (paper numbering, 1-based span vectors) or ``"C+"``.
    A : ndarray, shape (k, n)
    b : ndarray, shape (k,)
    vertices : ndarray, shape (v, n)
        Empty (``v = 0``) for an empty polytope.
    volume : float
        n-dimensional measure (0 when lower-dimensional or empty).
    dimension : int
        Affine dimension of the vertex set, -1 when empty.
    """

    label: str
    A: np.ndarray
    b: np.ndarray
    vertices: np.ndarray
    volume: float
    dimension: int

    @property
    def is_empty(self) -> bool:
        return self.dimension < 0

    def contains(self, l: Any, *, tol: float = 0.0) -> np.ndarray:
        """``A l <= b + tol`` for points ``l`` of shape (n,) or (N, n)."""
        pts = np.atleast_2d(np.asarray(l, dtype=float))
        res = np.all(pts @ self.A.T <= self.b + tol, axis=1)
        return bool(res[0]) if np.ndim(l) == 1 else res

    def to_dict(self) -> dict[str, Any]:
        return {
            "label": self.label,
            "A": self.A.tolist(),
            "b": self.b.tolist(),
            "vertices": self.vertices.tolist(),
            "volume": self.volume,
            "dimension": self.dimension,
        }


#: Largest number of row subsets :func:`_vertices` tries by brute force; bigger full-dimensional
#: polytopes go through qhull's halfspace intersection instead.
MAX_SUBSETS = 20000


def _chebyshev(A: np.ndarray, b: np.ndarray) -> tuple[np.ndarray | None, float]:
    """Centre and radius of the largest ball in ``{A x <= b}`` (None, -1 when empty)."""
    from scipy.optimize import linprog

    norms = np.linalg.norm(A, axis=1)
    n = A.shape[1]
    res = linprog(np.r_[np.zeros(n), -1.0], A_ub=np.c_[A, norms], b_ub=b,
                  bounds=[(None, None)] * n + [(0, None)], method="highs")
    if res.status != 0:
        return None, -1.0
    return res.x[:n], float(res.x[-1])


def _polytope(label: str, A: np.ndarray, b: np.ndarray, tol: float) -> ConvexPolytope:
    k, n = A.shape
    if math.comb(k, n) > MAX_SUBSETS:
        centre, radius = _chebyshev(A, b)
        if centre is None:
            return ConvexPolytope(label, A, b, np.zeros((0, n)), 0.0, -1)
        if radius > 10 * tol:
            from scipy.spatial import ConvexHull, HalfspaceIntersection

            hs = HalfspaceIntersection(np.c_[A, -b], centre)
            verts = _dedupe(hs.intersections, tol)
            return ConvexPolytope(label, A, b, verts, float(ConvexHull(verts).volume), n)
        raise SpecError(
            f"{label}: lower-dimensional polytope in {n} dimensions with {k} inequalities: too many for vertex "
            "enumeration (use fewer fingers)"
        )
    verts = _vertices(A, b, tol)
    vol, dim = _volume(verts, n, tol)
    return ConvexPolytope(label=label, A=A, b=b, vertices=verts, volume=vol, dimension=dim)


# ----------------------------------------------------------------------------- the region


@dataclass(frozen=True, eq=False)
class FingerRegion:
    r"""The exact graspable finger position region :math:`V_l` of one combination of edges.

    Attributes
    ----------
    candidate : EdgeCandidate
        Edges, friction cones and span vectors :math:`H_1` (eq. 7).
    lengths : ndarray, shape (n,)
        Edge lengths :math:`L` (eq. 12): the box is ``0 <= l <= L``.
    starts : ndarray, shape (n, 2)
        Edge start vertices :math:`r_{0i}`.
    directions : ndarray, shape (n, 2)
        Edge directions :math:`t_i`.
    A : ndarray, shape (n, 2n)
        Eq. (14).
    b : ndarray, shape (2n,)
        Eq. (16).
    coefficients : ndarray, shape (m, n)
        :math:`c_j = A h_{1j}`: ``g_j(l) = coefficients[j] @ l + offsets[j]`` (eq. 19).
    offsets : ndarray, shape (m,)
        :math:`d_j = b\, h_{1j}`.
    positive, negative : ConvexPolytope or None
        ``cl C+ ∩ B`` and ``cl C- ∩ B``: the positions *excluded* from the box (None when the
        combination is not a candidate).
    box_volume, volume, force_closure_volume : float
        Volume of the box, of :math:`V_l`, of its force-closure part (see the module docstring).
    pocket_edges : tuple of int
        Edges of the polygon not on its convex hull (see :func:`pocket_edges`).
    tol : float
        Absolute tolerance (length units) of the membership tests.
    polygon : Polygon
        The polygon the region was computed on.
    """

    candidate: EdgeCandidate
    lengths: np.ndarray
    starts: np.ndarray
    directions: np.ndarray
    A: np.ndarray
    b: np.ndarray
    coefficients: np.ndarray
    offsets: np.ndarray
    positive: ConvexPolytope | None
    negative: ConvexPolytope | None
    box_volume: float
    volume: float
    force_closure_volume: float
    pocket_edges: tuple[int, ...] = ()
    tol: float = 0.0
    polygon: Polygon | None = field(default=None, repr=False)

    @property
    def edges(self) -> tuple[int, ...]:
        return self.candidate.edges

    @property
    def n_fingers(self) -> int:
        return self.candidate.n_fingers

    @property
    def is_candidate(self) -> bool:
        return self.candidate.is_candidate

    @property
    def reachability_checked(self) -> bool:
        """False: graspkit never checks whether a finger can reach an edge (see module docstring)."""
        return False

    @property
    def force_closure_description(self) -> str:
        """In words, which part of :math:`V_l` is force-closure (see the module docstring)."""
        if not self.is_candidate:
            return "empty: no equilibrium"
        if not self.candidate.full_support:
            unused = [f"k_{i // 2 + 1}{i % 2 + 1}" for i in np.flatnonzero(~self.candidate.used_components)]
            return ("empty: every equilibrium force set has " + ", ".join(unused) + " = 0 (a finger without force "
                    "or on the edge of its friction cone)")
        return ("V_l without its boundary pieces where some g_j(l) = 0 and all the others share one sign "
                "(and without positions where all fingers coincide); same volume as V_l")

    @property
    def equilibrium_only_volume(self) -> float:
        """``volume - force_closure_volume``."""
        return self.volume - self.force_closure_volume

    # -- evaluation ------------------------------------------------------------------------

    def moments(self, l: Any) -> np.ndarray:
        """:math:`g_j(l)`, shape (..., m), for finger positions ``l`` of shape (..., n)."""
        lv = np.asarray(l, dtype=float)
        return lv @ self.coefficients.T + self.offsets

    def points(self, l: Any) -> np.ndarray:
        """Contact points :math:`r_i = r_{0i} + l_i t_i` (eq. 9), shape (..., n, 2)."""
        lv = np.asarray(l, dtype=float)
        return self.starts + lv[..., None] * self.directions

    def classify(self, l: Any, *, tol: float | None = None) -> np.ndarray:
        """Class of each finger position vector: 0 outside the box, 1 in the box but not graspable,
        2 graspable with equilibrium only (no force-closure), 3 force-closure.

        Parameters
        ----------
        l : array_like, shape (n,) or (N, n)
        tol : float, optional
            Length units; a position within ``tol`` of a hyperplane ``P_j`` counts as on it, within
            ``tol`` outside the box as inside. Default :attr:`tol`.

        Returns
        -------
        int or ndarray of int, shape (N,)
        """
        lv = check_finite_array(l, "l")
        single = lv.ndim == 1
        pts = np.atleast_2d(lv)
        if pts.ndim != 2 or pts.shape[1] != self.n_fingers:
            raise SpecError(f"l: must have {self.n_fingers} entries (one per finger), got shape {lv.shape}")
        t = self.tol if tol is None else check_positive(tol, "tol", allow_zero=True)
        out = np.full(len(pts), NOT_GRASPABLE, dtype=int)
        inbox = np.all((pts >= -t) & (pts <= self.lengths + t), axis=1)
        if self.is_candidate:
            d = self.moments(pts) / np.linalg.norm(self.coefficients, axis=1)
            pos = np.any(d > t, axis=1)
            neg = np.any(d < -t, axis=1)
            zero = ~pos & ~neg
            grasp = ~np.all(d > t, axis=1) & ~np.all(d < -t, axis=1)
            out[grasp] = EQUILIBRIUM
            if self.candidate.full_support:
                r = self.points(pts)
                spread = np.max(np.linalg.norm(r - r[:, :1], axis=2), axis=1) > t
                fc = grasp & ((pos & neg) | zero) & spread
                out[fc] = FORCE_CLOSURE
        out[~inbox] = OUTSIDE_BOX
        return int(out[0]) if single else out

    def contains(self, l: Any, *, tol: float | None = None) -> np.ndarray:
        """True where ``l`` is in :math:`V_l` (graspable: classes 2 and 3 of :meth:`classify`)."""
        c = self.classify(l, tol=tol)
        return c >= EQUILIBRIUM

    # -- the paper's polytopes -------------------------------------------------------------

    @cached_property
    def box(self) -> tuple[np.ndarray, np.ndarray]:
        """``(A, b)`` of the box ``0 <= l <= L``: rows ``-l_i <= 0`` then ``l_i <= L_i``."""
        n = self.n_fingers
        return np.vstack([-np.eye(n), np.eye(n)]), np.concatenate([np.zeros(n), self.lengths])

    @cached_property
    def paper_polytopes(self) -> tuple[ConvexPolytope, ...]:
        r"""The paper's :math:`V^1_{qr}` and :math:`V^2_{qr}` (eqs. 33-34) for ``q < r``, 1-based labels.

        (:math:`V^2_{qr} = V^1_{rq}`, so the ``q > r`` half of the paper's list repeats these.)
        With a single span vector, the one polytope ``P_1 ∩ B`` (label ``"P_1"``), lower-dimensional.
        Empty polytopes are included (``is_empty``).  Their union is :math:`V_l` (eq. 49).
        """
        if not self.is_candidate:
            return ()
        Ab, bb = self.box
        c, d = self.coefficients, self.offsets
        m = len(c)
        if m == 1:
            A = np.vstack([Ab, c, -c])
            return (_polytope("P_1", A, np.concatenate([bb, -d, d]), self.tol),)
        out = []
        for q, r in combinations(range(m), 2):
            for sup, (sq, sr) in ((1, (1.0, -1.0)), (2, (-1.0, 1.0))):
                # sq * g_q >= 0, sr * g_r >= 0  <=>  -sq c_q l <= sq d_q, ...
                A = np.vstack([Ab, -sq * c[q], -sr * c[r]])
                bvec = np.concatenate([bb, [sq * d[q], sr * d[r]]])
                out.append(_polytope(f"V_{q + 1}{r + 1}^{sup}", A, bvec, self.tol))
        return tuple(out)

    def paper_polytope(self, q: int, r: int, sup: int) -> ConvexPolytope:
        """:math:`V^{sup}_{qr}` with 1-based ``q != r`` (eqs. 33-34)."""
        if q > r:
            q, r, sup = r, q, 3 - sup
        label = f"V_{q}{r}^{sup}"
        for p in self.paper_polytopes:
            if p.label == label:
                return p
        raise SpecError(f"q, r: no polytope {label} (span vectors 1..{len(self.offsets)})")

    def hyperplanes(self) -> list[dict[str, Any]]:
        """``[{"coefficients": c_j, "offset": d_j}, ...]``: :math:`P_j = \\{c_j^T l + d_j = 0\\}`."""
        return [{"coefficients": c.tolist(), "offset": float(d)} for c, d in zip(self.coefficients, self.offsets)]

    def to_dict(self, *, polytopes: bool = True) -> dict[str, Any]:
        doc: dict[str, Any] = {
            "edges": [e + 1 for e in self.edges],
            "candidate": self.is_candidate,
            "reason": self.candidate.reason,
            "mu": self.candidate.mu.tolist(),
            "lengths": self.lengths.tolist(),
            "span_vectors": self.candidate.span_vectors.tolist(),
            "full_support": self.candidate.full_support,
            "hyperplanes": self.hyperplanes(),
            "box_volume": self.box_volume,
            "volume": self.volume,
            "force_closure_volume": self.force_closure_volume,
            "equilibrium_only_volume": self.equilibrium_only_volume,
            "force_closure_region": self.force_closure_description,
            "excluded_positive": None if self.positive is None else self.positive.to_dict(),
            "excluded_negative": None if self.negative is None else self.negative.to_dict(),
            "reachability_checked": False,
            "pocket_edges": [e + 1 for e in self.pocket_edges],
        }
        if polytopes:
            doc["polytopes"] = [
                {"label": p.label, "vertices": p.vertices.tolist(), "volume": p.volume, "dimension": p.dimension}
                for p in self.paper_polytopes
            ]
        return doc


def _region(polygon: Polygon, cand: EdgeCandidate, rtol: float, pockets: tuple[int, ...]) -> FingerRegion:
    idx = np.asarray(cand.edges, dtype=int)
    n = len(idx)
    L = np.asarray(polygon.edge_lengths[idx], dtype=float)
    r0 = np.asarray(polygon.vertices[idx], dtype=float)
    t = np.asarray(polygon.edge_directions[idx], dtype=float)
    ce = cand.cone_edges  # (n, 2, 2)
    A = np.zeros((n, 2 * n))
    for i in range(n):
        A[i, 2 * i : 2 * i + 2] = _cross(t[i], ce[i])
    b = _cross(r0[:, None, :], ce).reshape(-1)
    H = cand.span_vectors  # (m, 2n)
    coef = H @ A.T
    off = H @ b
    tol = rtol * float(np.linalg.norm(L))
    box_vol = float(np.prod(L))
    pos = neg = None
    if cand.is_candidate:
        Ab = np.vstack([-np.eye(n), np.eye(n)])
        bb = np.concatenate([np.zeros(n), L])
        pos = _polytope("C+", np.vstack([Ab, -coef]), np.concatenate([bb, off]), tol)
        neg = _polytope("C-", np.vstack([Ab, coef]), np.concatenate([bb, -off]), tol)
        vol = box_vol - pos.volume - neg.volume
        if len(H) == 1 or vol <= VOLUME_RTOL * box_vol:
            vol = 0.0  # one span vector: V_l = P_1 ∩ B, lower-dimensional; else rounding of the difference
        fc_vol = vol if cand.full_support else 0.0
    else:
        vol = fc_vol = 0.0
    return FingerRegion(
        candidate=cand, lengths=L, starts=r0, directions=t, A=A, b=b, coefficients=coef, offsets=off,
        positive=pos, negative=neg, box_volume=box_vol, volume=vol, force_closure_volume=fc_vol,
        pocket_edges=pockets, tol=tol, polygon=polygon,
    )


def finger_position_region(
    polygon: Polygon, edges: Sequence[int], mu: Any, *, ray_tol: float = RAY_TOL, rtol: float = MEMBER_RTOL
) -> FingerRegion:
    r"""The exact GFPR :math:`V_l` (eq. 49) of one combination of edges.

    Parameters
    ----------
    polygon : Polygon
        Counter-clockwise, simple, convex or not.
    edges : sequence of int
        ``n`` distinct 0-based edges, finger ``i`` on ``edges[i]``; ``l[i]`` is measured from the
        start vertex of that edge.
    mu : float or array_like, shape (n,)
        Friction coefficient(s), > 0.
    ray_tol : float, default :data:`~graspkit.planar.edge_candidates.RAY_TOL`
        Relative tolerance of the span-vector computation.
    rtol : float, default :data:`MEMBER_RTOL`
        Membership and vertex tolerance, relative to the box diagonal ``|L|``.

    Returns
    -------
    FingerRegion
        For an excluded combination: ``volume = 0`` and ``candidate.reason`` set.

    Examples
    --------
    Paper 000, section 5: edges 1, 2, 4 of the quadrilateral (0-based 0, 1, 3), mu = 0.5.

    >>> from graspkit.geometry import Polygon
    >>> poly = Polygon.from_vertices([(2, 7), (2, 2), (13, 2), (8, 7)])
    >>> reg = finger_position_region(poly, [0, 1, 3], 0.5)
    >>> len(reg.candidate.span_vectors)
    4
    >>> reg.classify([2.016, 6.191, 1.300])
    3
    """
    e = _check_edges(polygon, edges)
    cand = _candidate(polygon, e, _check_mu(mu, len(e)), check_positive(ray_tol, "ray_tol"))
    return _region(polygon, cand, check_positive(rtol, "rtol", allow_zero=True), pocket_edges(polygon))


def finger_position_regions(
    polygon: Polygon, n_fingers: int, mu: Any, *, ray_tol: float = RAY_TOL, rtol: float = MEMBER_RTOL
) -> tuple[FingerRegion, ...]:
    """:func:`finger_position_region` for every combination of ``n_fingers`` edges (lexicographic
    order); excluded combinations are included with ``candidate.reason`` set."""
    cands = edge_candidates(polygon, n_fingers, mu, tol=ray_tol)
    rt = check_positive(rtol, "rtol", allow_zero=True)
    pockets = pocket_edges(polygon)
    return tuple(_region(polygon, c, rt, pockets) for c in cands)
