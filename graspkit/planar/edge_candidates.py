r"""Graspable edge candidates of a polygon (Yu, Li & Tsuji, section 2).

For ``n`` point fingers with Coulomb friction on ``n`` distinct edges, finger ``i`` pushes with
:math:`f_i = k_{i1} e_{i1} + k_{i2} e_{i2}`, :math:`k \ge 0` (eq. 1), where the friction-cone
edges are

.. math:: e_{i1} = \frac{n_i + \mu_i t_i}{\sqrt{1 + \mu_i^2}}, \qquad
          e_{i2} = \frac{n_i - \mu_i t_i}{\sqrt{1 + \mu_i^2}}

(:math:`n_i` the inward normal, :math:`t_i` the edge direction; the order matches the paper's
section 5: :math:`e_{11} = (0.894, -0.447)` on the edge with :math:`t_1 = (0, -1)`).  Force
equilibrium is :math:`E_1 k = 0`, :math:`k \ge 0` (eqs. 4-6); its solutions form the pointed
polyhedral cone :math:`\{H_1 \alpha : \alpha \ge 0\}` (eq. 7).  A combination of edges is a
candidate exactly when this cone is not ``{0}``.

The span vectors are computed as the *extreme rays* of the cone: a nonzero :math:`k \ge 0` with
:math:`E_1 k = 0` is an extreme ray exactly when the columns of :math:`E_1` on its support have a
one-dimensional null space (a standard fact for cones :math:`\{x \ge 0 : Mx = 0\}`).  Since
:math:`E_1` has two rows, supports have two columns (antiparallel cone edges) or three; every
support is tried, so the list is complete, and distinct supports give distinct rays, so it has no
duplicates and no redundant (non-extreme) rays.  Rays are scaled to unit Euclidean norm, as the
paper's eq. (57) is.

References
----------
Y. Yu, Y. Li and S. Tsuji, "A Novel Analytical Method for Finger Position Regions on Grasped
Object", sections 2 and 5.1, eqs. (1)-(8), (57).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from itertools import combinations
from typing import Any, Sequence

import numpy as np

from .._checks import check_positive
from ..errors import SpecError
from ..geometry import Polygon

__all__ = ["EdgeCandidate", "edge_candidate", "edge_candidates", "cone_edges", "extreme_rays", "RAY_TOL"]

#: Default relative tolerance of :func:`extreme_rays`: singular values below ``RAY_TOL`` times the
#: largest column norm count as zero, and ray entries below ``RAY_TOL`` (unit rays) as zero.
RAY_TOL = 1e-10

#: Largest number of fingers :func:`edge_candidates` enumerates (the number of combinations and
#: of supports grows combinatorially).
MAX_FINGERS = 8


def cone_edges(normals: np.ndarray, tangents: np.ndarray, mu: np.ndarray) -> np.ndarray:
    r"""Friction-cone edge vectors :math:`e_{i1}, e_{i2}` (section 2.1), shape ``(n, 2, 2)``.

    ``out[i, 0] = e_i1 = (n_i + mu_i t_i)/sqrt(1 + mu_i^2)``, ``out[i, 1] = e_i2`` (with ``-mu_i``).
    """
    c = np.sqrt(1.0 + mu**2)[:, None]
    return np.stack([(normals + mu[:, None] * tangents) / c, (normals - mu[:, None] * tangents) / c], axis=1)


def extreme_rays(M: np.ndarray, *, tol: float = RAY_TOL) -> np.ndarray:
    r"""Extreme rays of the pointed cone :math:`\{x \ge 0 : M x = 0\}`, unit norm, shape ``(m, N)``.

    Enumerates every support ``S`` of size 2 to ``rank(M) + 1`` (and single zero columns): ``S``
    carries an extreme ray exactly when ``M[:, S]`` has nullity one and its null vector is strictly
    of one sign.  Rays are ordered by support size, then lexicographically by support.

    Parameters
    ----------
    M : ndarray, shape (r, N)
    tol : float
        Relative tolerance (see :data:`RAY_TOL`).
    """
    r, N = M.shape
    scale = max(float(np.abs(M).max(initial=0.0)), 1e-300)
    if r == 2 and N >= 2 and np.all(np.linalg.norm(M, axis=0) > tol * scale):
        return _extreme_rays_2(M, tol * scale, tol)
    zero_cols = np.flatnonzero(np.linalg.norm(M, axis=0) <= tol * scale)
    rays = []
    for j in zero_cols:
        x = np.zeros(N)
        x[j] = 1.0
        rays.append(x)
    nonzero = np.setdiff1d(np.arange(N), zero_cols)
    rank = int(np.linalg.matrix_rank(M, tol=tol * scale)) if N else 0
    for s in range(2, min(rank + 1, len(nonzero)) + 1):
        supports = np.array(list(combinations(nonzero.tolist(), s)), dtype=int)
        if supports.size == 0:
            continue
        sub = np.transpose(M[:, supports], (1, 0, 2))  # (count, r, s)
        _, sv, vt = np.linalg.svd(sub, full_matrices=True)
        # number of singular values above the tolerance (min(r, s) of them)
        rk = np.count_nonzero(sv > tol * scale, axis=1)
        ok = (s - rk) == 1
        v = vt[:, -1, :]  # (count, s): the null vector when the nullity is one
        v = v * np.sign(v.sum(axis=1, keepdims=True) + 0.0)
        ok &= np.all(v > tol, axis=1)
        for idx in np.flatnonzero(ok):
            x = np.zeros(N)
            x[supports[idx]] = v[idx] / np.linalg.norm(v[idx])
            rays.append(x)
    if not rays:
        return np.zeros((0, N))
    return np.array(rays)


def _extreme_rays_2(M: np.ndarray, atol: float, tol: float) -> np.ndarray:
    """:func:`extreme_rays` for two rows and no zero column, in closed form: a pair ``(a, b)`` is a
    ray when the columns are antiparallel; a triple when its null vector (the cross product of the
    two rows restricted to it, which is nonzero exactly when the triple has rank 2) is strictly of
    one sign."""
    N = M.shape[1]
    rays = []
    pairs = _combos(N, 2)
    a, b = M[:, pairs[:, 0]], M[:, pairs[:, 1]]
    cr = a[0] * b[1] - a[1] * b[0]
    dot = np.einsum("ij,ij->j", a, b)
    na, nb = np.linalg.norm(a, axis=0), np.linalg.norm(b, axis=0)
    anti = (np.abs(cr) <= atol * np.maximum(na, nb)) & (dot < 0)
    for (i, j), u, v in zip(pairs[anti], na[anti], nb[anti]):
        x = np.zeros(N)
        x[i], x[j] = 1.0 / u, 1.0 / v  # k_i e_i + k_j e_j = 0 with e_j = -(v/u) e_i direction
        rays.append(x / np.linalg.norm(x))
    if N >= 3:
        tri = _combos(N, 3)
        S = M[:, tri]  # (2, c, 3)
        p, q = S[0], S[1]
        v = np.stack([p[:, 1] * q[:, 2] - p[:, 2] * q[:, 1], p[:, 2] * q[:, 0] - p[:, 0] * q[:, 2],
                      p[:, 0] * q[:, 1] - p[:, 1] * q[:, 0]], axis=1)
        nv = np.linalg.norm(v, axis=1)
        ok = nv > atol * atol
        v = v / np.where(ok, nv, 1.0)[:, None]
        v = v * np.sign(v.sum(axis=1, keepdims=True) + 0.0)
        ok &= np.all(v > tol, axis=1)
        for idx in np.flatnonzero(ok):
            x = np.zeros(N)
            x[tri[idx]] = v[idx]
            rays.append(x)
    return np.array(rays) if rays else np.zeros((0, N))


@lru_cache(maxsize=256)
def _combos(N: int, s: int) -> np.ndarray:
    return np.array(list(combinations(range(N), s)), dtype=int).reshape(-1, s)


@dataclass(frozen=True, eq=False)
class EdgeCandidate:
    r"""One combination of ``n`` distinct polygon edges and its force-equilibrium cone (section 2).

    Attributes
    ----------
    edges : tuple of int
        The edges, 0-based indices of the (counter-clockwise) :class:`~graspkit.geometry.Polygon`,
        finger ``i`` on ``edges[i]`` (ascending from :func:`edge_candidates`, as given to
        :func:`edge_candidate`).  The paper and the CLI number edges from 1.
    mu : ndarray, shape (n,)
        Friction coefficient of each finger.
    cone_edges : ndarray, shape (n, 2, 2)
        ``cone_edges[i, 0] = e_i1``, ``cone_edges[i, 1] = e_i2`` (section 2.1).
    span_vectors : ndarray, shape (m, 2n)
        The columns :math:`h_{1j}` of :math:`H_1` (eq. 7) as rows, unit norm, entries ordered
        ``k_11, k_12, k_21, ...`` (eq. 6).  Empty (``m = 0``) when the cone is ``{0}``.
    reason : str or None
        Why the combination is excluded, or None for a candidate.
    """

    edges: tuple[int, ...]
    mu: np.ndarray
    cone_edges: np.ndarray
    span_vectors: np.ndarray
    reason: str | None = None

    @property
    def is_candidate(self) -> bool:
        """True when some nonzero force set is in equilibrium (eq. 4 has a solution ``k != 0``)."""
        return self.reason is None

    @property
    def n_fingers(self) -> int:
        return len(self.edges)

    @property
    def E1(self) -> np.ndarray:
        """:math:`E_1 = [e_{11}\\ e_{12} \\cdots e_{n2}]`, shape (2, 2n) (eq. 5)."""
        return self.cone_edges.reshape(-1, 2).T

    @property
    def E2(self) -> np.ndarray:
        """Block-diagonal :math:`E_2`, shape (2n, 2n) (eq. 15): ``f = E2 k``."""
        n = self.n_fingers
        out = np.zeros((2 * n, 2 * n))
        for i in range(n):
            out[2 * i : 2 * i + 2, 2 * i : 2 * i + 2] = self.cone_edges[i].T
        return out

    @property
    def used_components(self) -> np.ndarray:
        """Bool (2n,): which ``k_ij`` some equilibrium force set makes nonzero."""
        return np.any(self.span_vectors > 0, axis=0) if len(self.span_vectors) else np.zeros(2 * self.n_fingers, bool)

    @property
    def full_support(self) -> bool:
        """True when an equilibrium force set exists with every ``k_ij > 0`` (every finger strictly
        inside its friction cone); force closure is possible only then."""
        return bool(np.all(self.used_components))

    def to_dict(self) -> dict[str, Any]:
        return {
            "edges": [e + 1 for e in self.edges],
            "candidate": self.is_candidate,
            "reason": self.reason,
            "mu": self.mu.tolist(),
            "cone_edges": self.cone_edges.tolist(),
            "span_vectors": self.span_vectors.tolist(),
            "full_support": self.full_support,
        }


def _check_mu(mu: Any, n: int) -> np.ndarray:
    arr = np.asarray(mu, dtype=float) if not isinstance(mu, (int, float, np.floating, np.integer)) else None
    if arr is None or arr.ndim == 0:
        v = check_positive(mu if arr is None else float(arr), "mu")
        return np.full(n, v)
    if arr.shape != (n,):
        raise SpecError(f"mu: must be a number or one per finger ({n}), got shape {arr.shape}")
    for i, v in enumerate(arr):
        check_positive(float(v), f"mu[{i}]")
    return arr.copy()


def _check_edges(polygon: Polygon, edges: Sequence[int]) -> tuple[int, ...]:
    if not isinstance(polygon, Polygon):
        raise SpecError(f"polygon: must be a graspkit.geometry.Polygon, got {type(polygon).__name__}")
    try:
        out = [int(e) for e in edges]
    except (TypeError, ValueError):
        raise SpecError(f"edges: must be integers, got {edges!r}") from None
    if any(isinstance(e, bool) for e in edges) or not out:
        raise SpecError(f"edges: must be a non-empty list of integers, got {edges!r}")
    for e in out:
        if not 0 <= e < polygon.n_edges:
            raise SpecError(f"edges: must be in [0, {polygon.n_edges}) (0-based), got {e}")
    if len(set(out)) != len(out):
        raise SpecError(f"edges: must be distinct (one finger per edge), got {out}")
    return tuple(out)


def _candidate(polygon: Polygon, edges: tuple[int, ...], mu: np.ndarray, tol: float) -> EdgeCandidate:
    idx = np.asarray(edges, dtype=int)
    ce = cone_edges(polygon.inward_normals[idx], polygon.edge_directions[idx], mu)
    rays = extreme_rays(ce.reshape(-1, 2).T, tol=tol)
    reason = None
    if len(rays) == 0:
        reason = "force equilibrium impossible: the cone {k >= 0 : E1 k = 0} (eq. 4) is {0}"
    return EdgeCandidate(edges=edges, mu=mu, cone_edges=ce, span_vectors=rays, reason=reason)


def edge_candidate(polygon: Polygon, edges: Sequence[int], mu: Any, *, tol: float = RAY_TOL) -> EdgeCandidate:
    """The equilibrium cone of one combination of edges (section 2.2, eqs. 4-7).

    Parameters
    ----------
    polygon : Polygon
    edges : sequence of int
        Distinct 0-based edge indices, finger ``i`` on ``edges[i]`` (kept in the order given).
    mu : float or array_like, shape (n,)
        Friction coefficient(s), > 0.
    tol : float, default :data:`RAY_TOL`

    Returns
    -------
    EdgeCandidate
        Excluded (``reason`` set) when only ``k = 0`` balances.
    """
    e = _check_edges(polygon, edges)
    return _candidate(polygon, e, _check_mu(mu, len(e)), check_positive(tol, "tol"))


def edge_candidates(polygon: Polygon, n_fingers: int, mu: Any, *, tol: float = RAY_TOL) -> tuple[EdgeCandidate, ...]:
    """Every combination of ``n_fingers`` distinct edges, candidates and excluded ones (section 2.2).

    Parameters
    ----------
    polygon : Polygon
    n_fingers : int
        ``1 <= n_fingers <= min(n_edges, 8)``.
    mu : float
        Friction coefficient, the same for every finger (> 0).

    Returns
    -------
    tuple of EdgeCandidate
        In lexicographic order of the (0-based) edge tuples.
    """
    if not isinstance(polygon, Polygon):
        raise SpecError(f"polygon: must be a graspkit.geometry.Polygon, got {type(polygon).__name__}")
    if isinstance(n_fingers, bool) or not isinstance(n_fingers, (int, np.integer)):
        raise SpecError(f"n_fingers: must be an integer, got {n_fingers!r}")
    n = int(n_fingers)
    if not 1 <= n <= min(polygon.n_edges, MAX_FINGERS):
        raise SpecError(f"n_fingers: must be in [1, {min(polygon.n_edges, MAX_FINGERS)}] for this polygon, got {n}")
    mus = _check_mu(mu, n)
    t = check_positive(tol, "tol")
    return tuple(_candidate(polygon, c, mus, t) for c in combinations(range(polygon.n_edges), n))
