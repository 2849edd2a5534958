r"""The exact force-closure test by consistent infinitesimal motions (paper 003, Theorem 3).

A grasp is force-closure iff no non-zero motion ``u = [epsilon; phi]`` is consistent with every contact,
i.e. iff

.. math:: \zeta^* = \max_{\|u\| = 1} \min_i \zeta_i(G_i^T u) < 0

(Algorithm 1 at rho = 0; :math:`\zeta_i` from :func:`graspkit.contacts.zeta`).  The problem is not
convex (a maximum over the unit sphere) and has local maxima.  graspkit solves it globally and
certifies the answer with a bracket, using a fact that turns it into geometry: with
:math:`W_i = \{G_i f : f\in F_i, f_n = 1\}` and :math:`K = \mathrm{conv}\bigcup_i W_i` (the grasp wrench
space of unit total normal force),

.. math:: \min_i \zeta_i(G_i^T u) = \min_{w\in K} w^T u, \qquad \zeta^* = -\min_{\|v\|=1}\sigma_K(v),

so :math:`-\zeta^*` is the distance from the origin to the boundary of *K* when the origin is inside
(force closure), and :math:`\zeta^*` is the distance from the origin to *K* when it is outside.

Method
------
1. *Inner polytope.*  Points on the boundary of every :math:`W_i` (exact vertices for frictionless and
   planar contacts, ``circle_points`` per friction circle, ``sphere_points`` per soft-elliptic
   ellipsoid) span a polytope :math:`K_{in}\subseteq K`; its facets (qhull) give a certified upper
   bound :math:`\zeta^* \le -\min_f b_f` and the candidate directions where the global maximum can lie.
2. *Polish.*  From the facet normals whose exact value can still beat the best one found (and from
   ``random_starts`` seeded random directions), a log-barrier Newton method on the sphere
   (:mod:`graspkit._barrier`, following its path with a predictor, ``follow="predict"``) converges to
   the local maximum; the best is ``zeta_star`` (a value it attains, so a certified lower bound;
   maxima within ``POLISH_TIE`` of the scale count as equal and the first start's is kept).  When
   every :math:`W_i` is a polytope the facets are exact and no polishing is needed.
3. *Outside.*  When the origin is not inside :math:`K_{in}`, the convex problem
   :math:`\max_{\|u\|\le 1} \min_i\zeta_i` gives :math:`\zeta^*` exactly whenever it is > 0.  It is
   asked first, before any polytope, when one of ``PROBE_DIRECTIONS`` fixed unit motions already has
   :math:`\min_i\zeta_i` above the tolerance (then zeta* is too and the polytope could not decide
   "inside"): the same result, without the hulls.

The result carries the bracket ``[lo, hi]`` that contains :math:`\zeta^*`.  A grasp whose bracket meets
``[-tol, tol]`` (``tol = marginal_tol * scale``, ``scale = max_i ||c_i||``) is reported ``marginal``: the
origin lies on the boundary of the wrench space to within rounding, and it is *not* called
force-closure.  A grasp matrix of deficient rank is certified not force-closure (a null motion has
zeta = 0) and is not marginal.

Frames and units
----------------
:math:`\zeta^*` and ``u*`` depend on the origin of the frame (torques are about it) and on the length
unit (``u`` mixes a translation with a rotation); the *verdict* depends on neither.  Compare values of
``zeta_star`` only between grasps given in the same frame and unit.

References
----------
Y. Zheng and W.-H. Qian, IJRR 24(4), 2005: Theorem 3, Algorithm 1, eq. (40); section 6 reports
:math:`\zeta^* = -6.1697\times10^{-2}` (Example 1, wedge) and :math:`-1.4525\times10^{-1}` (Example 2,
pipe) at rho = 0.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from ._barrier import maximize_in_ball, maximize_on_sphere
from ._checks import check_positive
from ._wrench_sets import WrenchTerms, inner_polytope_points, wrench_terms_and_blocks
from .errors import SpecError
from .grasp import Grasp

__all__ = ["ClosureResult", "force_closure"]

JOGGLE_SLACK = 1e-9  # relative widening of the polytope bound when qhull joggled its input
POLISH_TIE = 1e-13  # relative: polished maxima closer than this are equal (the first start's is kept)
PROBE_DIRECTIONS = 256  # fixed motions tried for h > tol before the inner polytope (see force_closure)


@dataclass(frozen=True, eq=False)
class ClosureResult:
    """Result of :func:`force_closure`.

    Attributes
    ----------
    force_closure : bool
        True iff ``zeta_star < 0`` with certainty (``bracket[1] < -tol``).
    zeta_star : float
        :math:`\\zeta^* = \\max_{\\|u\\|=1}\\min_i \\zeta_i` (paper 003 eq. 40 at rho = 0): the smaller the
        better; frame- and unit-dependent (see the module docstring).
    motion : ndarray, shape (6,) or (3,)
        A unit motion ``u* = [epsilon; phi]`` attaining ``zeta_star``; consistent with every contact when
        the grasp is not force-closure.
    bracket : tuple of float
        ``(lo, hi)`` with ``lo <= zeta* <= hi``: ``lo`` is attained by ``motion``, ``hi`` comes from the
        inner polytope (or the convex relaxation).
    marginal : bool
        The bracket meets ``[-tol, tol]``: the origin is on the boundary of the wrench space within
        rounding, the verdict is not decidable in floating point, and ``force_closure`` is False.
    rank : int
        Rank of the grasp matrix.
    kappa : float
        Friction reduction rate the test used (eq. 10).
    method : str
        ``"polytope"`` (exact facets), ``"polytope+polish"``, ``"convex"`` (origin outside the wrench
        space), or ``"rank"`` (grasp matrix rank deficient).
    """

    force_closure: bool
    zeta_star: float
    motion: np.ndarray
    bracket: tuple[float, float]
    marginal: bool
    rank: int
    kappa: float
    method: str
    tolerance: float
    contact_margins: np.ndarray = field(repr=False)

    def to_dict(self) -> dict[str, Any]:
        return {
            "force_closure": bool(self.force_closure),
            "zeta_star": float(self.zeta_star),
            "motion": [float(x) for x in self.motion],
            "bracket": [float(self.bracket[0]), float(self.bracket[1])],
            "marginal": bool(self.marginal),
            "rank": int(self.rank),
            "kappa": float(self.kappa),
            "method": self.method,
            "tolerance": float(self.tolerance),
            "contact_margins": [float(x) for x in self.contact_margins],
        }


def _distinct_directions(vectors: np.ndarray, order: np.ndarray, limit: int, min_angle: float) -> list[int]:
    chosen: list[int] = []
    cos_max = np.cos(min_angle)
    for f in order:
        v = vectors[f]
        if all(float(v @ vectors[g]) < cos_max for g in chosen):
            chosen.append(int(f))
            if len(chosen) >= limit:
                break
    return chosen


_PROBES: dict[int, np.ndarray] = {}


def _probe_directions(w: int) -> np.ndarray:
    """``PROBE_DIRECTIONS`` fixed unit motions of dimension ``w`` (seeded, the same on every call):
    where the maximum of h over them exceeds the tolerance, zeta* does too (cached)."""
    hit = _PROBES.get(w)
    if hit is None:
        hit = _PROBES[w] = _random_units(np.random.default_rng(20051), PROBE_DIRECTIONS, w)
    return hit


def _random_units(rng: np.random.Generator, n: int, w: int) -> np.ndarray:
    x = rng.normal(size=(n, w))
    return x / np.linalg.norm(x, axis=1, keepdims=True)


def _hull(points: np.ndarray) -> tuple[ConvexHull | None, bool]:
    """qhull's hull of ``points``, and whether it had to joggle them.

    The points lie on low-dimensional discs, a nearly degenerate input on which qhull's exact merging
    can fail; the retry joggles the input ('QJ', a perturbation of about 1e-11 of the coordinate
    range), which always gives a simplicial hull.

    The first attempt runs scipy's default options (``Qx`` from 5-D on, ``Qt``) plus ``Q5``: qhull
    then skips correcting its outer planes at the end, which only its own checks and the coplanar
    points use; the facet equations are the same bit for bit (checked on 1126 hulls of this module's
    refinement rounds, 51 of them failing alike) and it saves about 6% of the hull's time.

    (Extending the previous round's hull incrementally instead, scipy's ``add_points``, is about 40%
    faster but not safe: its triangulation runs outside qhull's error handler, and on some of these
    inputs qhull's topology error then exits the process.)
    """
    try:
        return ConvexHull(points, qhull_options=("Qx Q5" if points.shape[1] >= 5 else "Q5")), False
    except (QhullError, ValueError):
        pass
    try:
        return ConvexHull(points, qhull_options="QJ Pp"), True
    except (QhullError, ValueError):  # pragma: no cover - flat input, excluded by the rank test
        return None, False


def _adapted_inner_polytope(terms: WrenchTerms, pts: np.ndarray, tol: float, rtol: float, max_rounds: int):
    """Refine an inner polytope of K around its facet nearest the origin.

    Each round takes the nearest facet (normal ``a``, offset ``b``), and adds the exact support
    points of every wrench set in direction ``a``.  The true inradius ``r`` of K about the origin
    satisfies ``b <= r <= sigma_K(a)``, so the round stops when ``sigma_K(a) - b <= rtol * b`` with
    ``b > tol`` ("inside": force closure is certified) or when ``sigma_K(a) <= tol`` ("outside":
    the plane through the origin with normal ``a`` supports K within tolerance).
    Returns ``(hull, joggled, normals, offsets, inner, status)``.
    """
    status = "undecided"
    hull = normals = offsets = None
    joggled = False
    inner = -np.inf
    for _ in range(max_rounds):
        hull, joggled = _hull(pts)
        if hull is None:
            break
        normals = hull.equations[:, :-1]
        offsets = -hull.equations[:, -1]
        f = int(np.argmin(offsets))
        inner = float(offsets[f])
        a = normals[f]
        sup = terms.support_points(a)
        heights = sup @ a
        sigma = float(heights.max())
        if inner > tol and sigma - inner <= rtol * inner:
            status = "inside"
            break
        if sigma <= tol:
            status = "outside"
            break
        new = sup[heights > inner + 1e-12 * terms.scale]
        if len(new) == 0:  # pragma: no cover - sigma > inner always yields a point
            break
        pts = np.vstack([pts, new])
    if status == "undecided" and inner > tol:
        status = "inside"
    return hull, joggled, normals, offsets, inner, status


def _polish(terms: WrenchTerms, starts: list[np.ndarray], follow: str = "predict") -> tuple[np.ndarray, float]:
    """The best local maximum from ``starts``; a later start replaces an earlier one only when it is
    higher by more than ``POLISH_TIE * scale`` (symmetric grasps have distinct maxima of equal value,
    and which of them wins must not depend on rounding).  ``follow="none"``: no local search, the best
    start itself (a lower bound of zeta*: the verdict alone is wanted)."""
    best_u, best = None, -np.inf
    if follow == "none":
        vals = terms.h(np.array(starts))
        k = int(np.argmax(vals))
        return np.asarray(starts[k], dtype=float), float(vals[k])
    for u0 in starts:
        u, val = maximize_on_sphere(terms, u0, follow=follow)
        if best_u is None or val > best + POLISH_TIE * terms.scale:
            best_u, best = u, val
    assert best_u is not None
    return best_u, best


def force_closure(
    grasp: Grasp,
    kappa: float = 1.0,
    *,
    seed: int | None = 0,
    random_starts: int = 1,
    max_polish: int = 2,
    circle_points: int = 8,
    sphere_points: int = 16,
    bracket_rtol: float = 0.05,
    max_refinements: int = 60,
    marginal_tol: float = 1e-9,
    _follow: str = "predict",  # the polish's barrier path (graspkit._barrier.maximize_on_sphere), "none": no polish; private
) -> ClosureResult:
    """Exact force-closure test and its quality :math:`\\zeta^*` (paper 003, Theorem 3, Algorithm 1).

    Parameters
    ----------
    grasp : Grasp
        Spatial (6-D wrenches) or planar (3-D wrenches) grasp, any mix of contact models.
    kappa : float, default 1
        Friction reduction rate >= 1: every friction coefficient is divided by it (eq. 10).
    seed : int or None, default 0
        Seed of the ``random_starts`` extra local searches (the deterministic polytope starts alone
        already find the global maximum on every case tested; the result does not depend on the seed).
    random_starts : int, default 1
        Extra seeded random starting directions for the local search.
    max_polish : int, default 2
        At most this many distinct candidate facets are polished.
    circle_points, sphere_points : int
        Resolution of the starting inner polytope: points per friction circle and per soft-elliptic
        ellipsoid.  The polytope is then refined where it matters (see ``bracket_rtol``); neither
        changes ``zeta_star``, only speed and the width of ``bracket``.
    bracket_rtol : float, default 0.05
        The inner polytope is refined, by adding the exact support points of every contact's wrench
        set in the direction of its nearest facet, until that facet is within this relative
        distance of a true supporting plane of K (so ``bracket`` is at most about this wide,
        relative to ``|zeta_star|``), or until the origin is shown not to be inside K.
    max_refinements : int, default 60
        At most this many refinement rounds.
    marginal_tol : float, default 1e-9
        Relative tolerance (times ``scale = max_i ||[n_i; r_i x n_i]||``) for calling a grasp marginal.

    Returns
    -------
    ClosureResult

    Examples
    --------
    Two opposed hard fingers hold a planar square with mu = 0.5:

    >>> from graspkit import Grasp
    >>> g = Grasp.from_arrays([[1, 0], [-1, 0]], [[-1, 0], [1, 0]], "hard", mu=0.5)
    >>> res = force_closure(g)
    >>> bool(res.force_closure), round(res.zeta_star, 6)
    (True, -0.333333)
    """
    if not isinstance(grasp, Grasp):
        raise SpecError(f"grasp: must be a graspkit.Grasp, got {type(grasp).__name__}")
    kappa = check_positive(kappa, "kappa")
    if kappa < 1.0:
        raise SpecError(f"kappa: must be >= 1, got {kappa!r}")
    terms, blocks = wrench_terms_and_blocks(grasp.reduced(kappa))
    w = terms.c.shape[1]
    tol = marginal_tol * terms.scale
    rng = np.random.default_rng(seed)
    extra = list(_random_units(rng, random_starts, w)) if random_starts > 0 else []

    G = np.hstack(blocks)  # grasp.grasp_matrix(): the blocks do not depend on friction
    sv = np.linalg.svd(G, compute_uv=False)
    rank = int(np.sum(sv > 1e-12 * terms.scale * max(G.shape)))

    def result(u: np.ndarray, lo: float, hi: float, method: str, certified_open: bool = False) -> ClosureResult:
        zeta_star = float(terms.h(u))
        marginal = (not certified_open) and lo <= tol and hi >= -tol
        fc = (not certified_open) and hi < -tol
        return ClosureResult(
            force_closure=bool(fc),
            zeta_star=zeta_star,
            motion=u,
            bracket=(float(min(lo, zeta_star)), float(max(hi, zeta_star))),
            marginal=bool(marginal),
            rank=rank,
            kappa=kappa,
            method=method,
            tolerance=tol,
            contact_margins=terms.margins(u),
        )

    # A convex relaxation decides every grasp whose zeta* is positive (origin outside K).
    def outside() -> ClosureResult | None:
        u, val = maximize_in_ball(terms, cholesky=True)
        nu = float(np.linalg.norm(u))
        if val > tol and nu > 0:
            u = u / nu
            return result(u, float(terms.h(u)), float(terms.h(u)) + 1e-12 * terms.scale, "convex")
        return None

    if rank < w:
        res = outside()
        if res is not None:
            return dataclass_replace(res, method="rank")
        u = np.linalg.svd(G)[0][:, -1]  # G^T u = 0: every contact sees zero movement
        return result(u, float(terms.h(u)), max(0.0, float(terms.h(u))), "rank", certified_open=True)

    # zeta* >= h(u) for every unit u: a probe direction with h(u) > tol shows the origin outside K by
    # more than tol, where the inner polytope cannot report "inside" (its offsets are then < 0) and the
    # convex relaxation decides alone; asking it first skips the polytope (the same result)
    tried_outside = False
    if float(terms.h(_probe_directions(w)).max()) > tol:
        res, tried_outside = outside(), True
        if res is not None:
            return res
    pts = inner_polytope_points(terms, circle_points, sphere_points)
    hull, joggled, normals, offsets, inner, status = _adapted_inner_polytope(terms, pts, tol, bracket_rtol, max_refinements)
    if status != "inside" and not tried_outside:  # (tried: it found nothing, and would again)
        res = outside()
        if res is not None:
            return res
    if hull is None:  # pragma: no cover - full rank grasps always have a full-dimensional K
        u, val = _polish(terms, extra or list(_random_units(rng, 4, w)), _follow)
        return result(u, val, max(val, 0.0), "polish")

    # a joggled hull is inner only up to the joggle: widen the bound by far more than it
    hi = -inner + (JOGGLE_SLACK * terms.scale if joggled else 0.0)
    exact_vals = terms.h(-normals)  # value of the true problem at each facet direction
    if terms.exact_polytope and not joggled:
        f = int(np.argmin(offsets))
        u = -normals[f]
        val = float(terms.h(u))
        return result(u, val, val, "polytope")
    best_seen = float(exact_vals.max())
    hopeful = np.flatnonzero(-offsets >= best_seen - tol)  # facets whose bound can beat the best value
    order = hopeful[np.argsort(-exact_vals[hopeful])]
    chosen = _distinct_directions(normals, order, max_polish, min_angle=0.05)
    starts = [-normals[f] for f in chosen] + extra
    u, val = _polish(terms, starts, _follow)
    if best_seen > val:  # pragma: no cover - polishing never loses, kept as a safeguard
        f = int(np.argmax(exact_vals))
        u, val = -normals[f], best_seen
    return result(u, val, hi, "polytope+polish")


def dataclass_replace(res: ClosureResult, **changes: Any) -> ClosureResult:
    from dataclasses import replace

    return replace(res, **changes)
