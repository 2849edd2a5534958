r"""Quality measures users expect beside the papers' own: Ferrari-Canny epsilon and least friction.

:func:`epsilon` -- the Ferrari-Canny measure on polyhedral cones of ``num_edges`` edges.
    Primitive wrenches :math:`w_{ij} = [f_{ij};\ \lambda_\tau (p_i - c)\times f_{ij}]` with edges
    :math:`f_{ij} = n_i + \mu_i(\cos\theta_j o_i + \sin\theta_j t_i)`, :math:`\theta_j = 2\pi j/k`
    (normal component 1: Dex-Net's convention, the L1 measure bounds the *sum of normal forces*);
    :math:`o_i` points from the contact towards the torque centre ``c`` in the tangent plane
    (:func:`edge_frame`), so the edges, and epsilon, do not depend on the frame.
    ``gws="L1"``: :math:`\mathcal{W} = \mathrm{conv}\bigcup_{ij} w_{ij}`; ``gws="Linf"``: the Minkowski
    sum over contacts of :math:`\mathrm{conv}(\{0\}\cup\{w_{ij}\}_j)` (every normal force <= 1).
    The result is **signed**: the radius of the largest ball about the origin inside
    :math:`\mathcal{W}` when the origin is interior, minus the distance from the origin to
    :math:`\mathcal{W}` when it is outside (computed exactly, a min-norm-point problem), and 0 only
    when the origin is on the boundary.  A flat (rank < wrench dimension) hull is reported with
    ``degenerate = True`` and epsilon = minus the distance to it (<= 0); nothing fails silently.

    *Torque scale*: torques are taken about ``center`` (default: the centroid of the contact points)
    and multiplied by ``torque_scale`` (default :math:`1/\max_i\|p_i - c\|`), so that by default
    epsilon is dimensionless and unchanged by rigid motions and changes of length unit (Dex-Net's
    default, one over the median of the bounding box's max corner, depends on where the mesh sits in
    its frame).

    *Computation* (exact; about 0.4 ms per 3-contact and 1.1 ms per 4-contact grasp with 8-edge
    cones, ``bench/bench_epsilon.py``): the wrenches of the whole batch are built at once; grasps
    whose origin a vectorised Gilbert iteration separates strictly from the hull skip the hull and
    get minus the exact min-norm distance; the others get qhull without pre-merging (``Q0``),
    accepted only if every wrench lies inside every facet within ``hull_tol``, else qhull with
    scipy's default merging (see :func:`_hull_offsets`).  ``gws="Linf"`` hulls the Minkowski sum
    of :math:`\prod_i (k_i + 1)` points (729 for three 8-edge contacts, ~55,000 facets) with merged
    qhull directly: about 0.5 s per 3-contact and 7 s per 4-contact grasp.

    *Linearisation error*: the k-edge cone is inscribed in the exact cone, and contains the exact cone
    of friction :math:`\mu\cos(\pi/k)`; hence
    :math:`\epsilon_{exact}(\mu\cos(\pi/k)) \le \epsilon_k(\mu) \le \epsilon_{exact}(\mu)`
    (the wrench space is monotone in mu); for k = 8, :math:`\cos(\pi/8) = 0.924`: the linearised
    measure is that of a friction coefficient between 92.4 % and 100 % of mu.

    *Soft contacts*: a soft-linear contact (eq. 8, :math:`\|f_t\|/\mu + |m_n|/\mu_s \le f_n`) adds
    the two spin tips :math:`[n_i;\ \lambda_\tau((p_i - c)\times n_i \pm \mu_{s,i} n_i)]` to its k
    edges: exact in the spin direction, the same k-edge error in the tangent plane.  A soft-elliptic
    contact (eq. 9, :math:`\sqrt{\|f_t\|^2/\mu^2 + m_n^2/\mu_s^2} \le f_n`) is linearised by
    ``k (2L - 1) + 2`` points of the ellipsoid :math:`f_n = 1` (rings of k points at L - 1 latitudes
    each side of the equator, :math:`L = \max(2, \lceil k/4 \rceil)`, and the two spin tips; 26 for
    k = 8, :func:`soft_elliptic_directions`).  The polytope is inscribed in the ellipsoid and contains
    it scaled by :math:`c_k` (:func:`soft_elliptic_inradius`; :math:`c_8 = 0.863`), so
    :math:`\epsilon_{exact}(c_k\mu, c_k\mu_s) \le \epsilon_k(\mu, \mu_s) \le \epsilon_{exact}(\mu, \mu_s)`.
    The spin moment is a torque, multiplied by the torque scale like the others.

:func:`mu_min` -- the least friction for force closure, continuous.
    With every friction coefficient (and torsional coefficient) multiplied by ``s``, force closure is
    monotone in ``s`` (cones grow).  :math:`s^* = \inf\{s : \text{force closure at } s\,\mu_i\}` is found
    by bisection on :math:`\log s` with the exact test of :func:`graspkit.batch.batch_force_closure`
    (vectorised over the batch: its "triangle" and "socp" routes), to a relative precision ``rtol``;
    grasps the batch test cannot take (soft-linear contacts) use :func:`graspkit.closure.force_closure` with the Illinois method on its margin, to
    ``certified_rtol``; ``mu_min = s* max_i mu_i`` (with a common mu, simply the least common friction
    coefficient). Equivalent to paper 003's friction reduction: force closure at ``kappa`` iff
    ``kappa < mu / mu_min``.  ``inf`` when the grasp is not force-closure even at ``mu_max``.

References
----------
C. Ferrari and J. Canny, "Planning optimal grasps", ICRA 1992 (the L1 and L-infinity measures);
Y. Zheng and W.-H. Qian, IJRR 24(4), 2005, eq. (10) (friction reduction).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np
from scipy.optimize import nnls
from scipy.spatial import ConvexHull, QhullError

from ._checks import check_positive
from .batch import MARGINAL_TOL, GraspBatch, _socp_margin, _socp_route, _triangle_route, as_batch, batch_force_closure
from .contacts import ContactModel, tangent_frame
from .errors import SpecError

__all__ = [
    "EpsilonResult", "epsilon", "HULL_TOL", "edge_frame", "primitive_wrenches", "soft_elliptic_directions",
    "soft_elliptic_inradius", "MuMinResult", "mu_min",
]


# ----------------------------------------------------------------------------- epsilon


@dataclass(frozen=True, eq=False)
class EpsilonResult:
    """Result of :func:`epsilon`, one entry per grasp.

    Attributes
    ----------
    epsilon : ndarray, shape (N,)
        Signed Ferrari-Canny measure (> 0 iff the origin is interior to the linearised wrench space).
    degenerate : ndarray of bool, shape (N,)
        The wrench space is flat (rank below the wrench dimension); epsilon <= 0 then.
    torque_scale : ndarray, shape (N,)
    center : ndarray, shape (N, d)
    gws : str
        ``"L1"`` or ``"Linf"``.
    num_edges : int
    """

    epsilon: np.ndarray
    degenerate: np.ndarray
    torque_scale: np.ndarray
    center: np.ndarray
    gws: str
    num_edges: int

    def to_dict(self) -> dict[str, Any]:
        return {
            "epsilon": [float(x) for x in self.epsilon],
            "degenerate": [bool(x) for x in self.degenerate],
            "torque_scale": [float(x) for x in self.torque_scale],
            "center": self.center.tolist(),
            "gws": self.gws,
            "num_edges": int(self.num_edges),
        }


def edge_frame(normal: np.ndarray, toward: np.ndarray, *, tol: float = 1e-9) -> tuple[np.ndarray, np.ndarray]:
    """Tangent directions ``(o, t)`` of the linearised cone at a spatial contact, ``t = n x o``.

    ``o`` is the direction of ``toward`` (the vector from the contact to the torque centre) projected
    on the tangent plane, so the edges turn with the grasp under a rigid motion (the linearised
    wrench space, hence epsilon, is then frame independent); when that projection is shorter than
    ``tol * |toward|`` the fixed :func:`graspkit.contacts.tangent_frame` is used.
    """
    v = toward - (toward @ normal) * normal
    nv = float(np.linalg.norm(v))
    if nv <= tol * max(float(np.linalg.norm(toward)), 1e-300):
        F = tangent_frame(normal)
        return F[:, 1], F[:, 2]
    o = v / nv
    return o, np.cross(normal, o)


def primitive_wrenches(
    positions: np.ndarray,
    normals: np.ndarray,
    models: Sequence[ContactModel],
    mu: np.ndarray,
    mu_spin: np.ndarray,
    num_edges: int,
    center: np.ndarray,
    torque_scale: float,
) -> list[np.ndarray]:
    """Per contact, the primitive wrenches of its linearised cone: list of (k_i, 6) or (k_i, 3).

    One grasp; :func:`epsilon` builds the same wrenches for a whole batch at once.  Hard contacts:
    the ``num_edges`` edges; soft-linear contacts add the two spin tips
    ``[n; tau (r x n +- mu_spin n)]`` (exact: eq. 8 is a polytope in the spin direction);
    soft-elliptic contacts: the images of :func:`soft_elliptic_directions` (inscribed in eq. 9's
    ellipsoidal cone, error bound :func:`soft_elliptic_inradius`).  ``normals`` must be unit vectors.
    """
    one = GraspBatch(np.asarray(positions, dtype=float)[None], np.asarray(normals, dtype=float)[None],
                     tuple(ContactModel(mo) for mo in models), np.asarray(mu, dtype=float)[None],
                     np.asarray(mu_spin, dtype=float)[None])
    blocks = _batched_wrenches(one, int(num_edges), np.asarray(center, dtype=float)[None], np.array([float(torque_scale)]))
    return [w[0] for w in blocks]


def _min_norm_point(W: np.ndarray) -> float:
    """Distance from the origin to conv(rows of W), exactly (NNLS for the support, then the KKT system)."""
    scale = max(1.0, float(np.abs(W).max()))
    rho = 1e4 * scale
    A = np.vstack([W.T, rho * np.ones(W.shape[0])])
    b = np.r_[np.zeros(W.shape[1]), rho]
    lam, _ = nnls(A, b, maxiter=50 * W.shape[0])
    best = lam / lam.sum() if lam.sum() > 0 else np.full(W.shape[0], 1.0 / W.shape[0])
    S = np.flatnonzero(lam > 0)
    if S.size:
        Ws = W[S]
        K = np.zeros((S.size + 1, S.size + 1))
        K[:-1, :-1] = Ws @ Ws.T
        K[:-1, -1] = 1.0
        K[-1, :-1] = 1.0
        rhs = np.r_[np.zeros(S.size), 1.0]
        try:
            sol = np.linalg.lstsq(K, rhs, rcond=None)[0][:-1]
            if np.all(sol >= -1e-12):
                cand = np.zeros(W.shape[0])
                cand[S] = np.clip(sol, 0, None)
                cand /= cand.sum()
                if np.linalg.norm(W.T @ cand) <= np.linalg.norm(W.T @ best) + 1e-15:
                    best = cand
        except np.linalg.LinAlgError:  # pragma: no cover
            pass
    return float(np.linalg.norm(W.T @ best))


def soft_elliptic_directions(num_edges: int) -> np.ndarray:
    r"""Unit-sphere points ``(x, y, z)`` whose images span the linearised soft-elliptic cone: (K, 3).

    ``L = max(2, ceil(k / 4))`` rings at latitudes :math:`\varphi_l = l\pi/(2L)`,
    :math:`|l| < L`, of ``k`` points each at longitudes :math:`2\pi j/k` (the equator is the hard
    cone's edge set), plus the two poles (the soft-linear spin tips): ``k (2L - 1) + 2`` points;
    26 for k = 8.  Contact ``i`` maps them to the wrenches
    :math:`[f;\ \lambda_\tau((p_i - c)\times f + \mu_{s,i} z\, n_i)]` with
    :math:`f = n_i + \mu_i (x o_i + y t_i)`, points of the cone's unit-normal-force section
    :math:`\|f_t\|^2/\mu^2 + m_n^2/\mu_s^2 \le 1` (eq. 9).
    """
    k = int(num_edges)
    L = max(2, -(-k // 4))
    lon = 2.0 * np.pi * np.arange(k) / k
    rows = []
    for l in range(-(L - 1), L):
        lat = l * np.pi / (2 * L)
        rows.append(np.column_stack([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.full(k, np.sin(lat))]))
    rows.append(np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]]))
    return np.vstack(rows)


_INRADIUS: dict[int, float] = {}


def soft_elliptic_inradius(num_edges: int) -> float:
    r"""Inradius :math:`c_k` of the hull of :func:`soft_elliptic_directions` (inside the unit sphere).

    The linearised soft-elliptic cone lies inside the exact one (its points are on the ellipsoid) and
    contains the exact cone with ``mu`` and ``mu_spin`` both multiplied by :math:`c_k` (a linear map
    takes the sphere to the ellipsoid and the inscribed ball of radius :math:`c_k` to the ellipsoid
    scaled by :math:`c_k`).  :math:`c_8 = 0.8629`, :math:`c_{12} = 0.9351`, :math:`c_{16} = 0.9626`
    (computed by qhull; cached).
    """
    k = int(num_edges)
    if k not in _INRADIUS:
        _INRADIUS[k] = float(-ConvexHull(soft_elliptic_directions(k)).equations[:, -1].max())
    return _INRADIUS[k]


def _rows(model: ContactModel, k: int, d: int) -> int:
    """Number of primitive wrenches of one contact (see :func:`primitive_wrenches`)."""
    if model is ContactModel.FRICTIONLESS:
        return 1
    if d == 2:
        return 2
    return {ContactModel.HARD: k, ContactModel.SOFT_LINEAR: k + 2}.get(model, k * (2 * max(2, -(-k // 4)) - 1) + 2)


def _batched_wrenches(
    batch: GraspBatch, k: int, cen: np.ndarray, ts: np.ndarray, *, tol: float = 1e-9
) -> list[np.ndarray]:
    """:func:`primitive_wrenches` for every grasp at once: per contact an array (N, k_i, D)."""
    P, Nrm = batch.positions, batch.normals
    n, m, d = P.shape
    th = 2.0 * np.pi * np.arange(k) / k
    cos_t, sin_t = np.cos(th), np.sin(th)
    out = []
    for i, mo in enumerate(batch.models):
        p, nv, a = P[:, i], Nrm[:, i], batch.mu[:, i]
        r = p - cen  # (N, d)
        if mo is ContactModel.FRICTIONLESS:
            f = nv[:, None, :]
        elif d == 2:
            t = np.stack([-nv[:, 1], nv[:, 0]], axis=1)
            f = np.stack([nv + a[:, None] * t, nv - a[:, None] * t], axis=1)
        else:
            toward = -r
            v = toward - np.sum(toward * nv, axis=1, keepdims=True) * nv
            vn = np.linalg.norm(v, axis=1)
            fixed = vn <= tol * np.maximum(np.linalg.norm(toward, axis=1), 1e-300)
            o = v / np.where(fixed, 1.0, vn)[:, None]
            for j in np.flatnonzero(fixed):  # contact at the centre's projection: the fixed frame
                o[j] = tangent_frame(nv[j])[:, 1]
            t = np.cross(nv, o)
            tang = cos_t[None, :, None] * o[:, None, :] + sin_t[None, :, None] * t[:, None, :]
            f = nv[:, None, :] + a[:, None, None] * tang
        if mo is ContactModel.SOFT_ELLIPTIC:
            q = soft_elliptic_directions(k)
            tang = q[None, :, 0, None] * o[:, None, :] + q[None, :, 1, None] * t[:, None, :]
            f = nv[:, None, :] + a[:, None, None] * tang
            spin = (batch.mu_spin[:, i, None, None] * q[None, :, 2, None]) * nv[:, None, :]
            w = np.concatenate([f, ts[:, None, None] * (np.cross(r[:, None, :], f) + spin)], axis=2)
        elif d == 3:
            w = np.concatenate([f, ts[:, None, None] * np.cross(r[:, None, :], f)], axis=2)
            if mo is ContactModel.SOFT_LINEAR:
                base = np.concatenate([nv, ts[:, None] * np.cross(r, nv)], axis=1)
                spin = np.concatenate([np.zeros_like(nv), (ts * batch.mu_spin[:, i])[:, None] * nv], axis=1)
                w = np.concatenate([w, (base + spin)[:, None], (base - spin)[:, None]], axis=1)
        else:
            tq = ts[:, None] * (r[:, None, 0] * f[:, :, 1] - r[:, None, 1] * f[:, :, 0])
            w = np.concatenate([f, tq[:, :, None]], axis=2)
        out.append(w)
    return out


_CHUNK_WRENCHES = 200_000  # wrenches built at once by epsilon (about 10 MB for 6-D wrenches)

#: Default tolerance of the check of qhull's unmerged ("Q0") hull: every wrench within this distance
#: (times max(1, largest |coordinate|)) of the inner side of every facet, else the hull is recomputed
#: with qhull's default merging.
HULL_TOL = 1e-11


def _hull_offsets(W: np.ndarray, hull_tol: float, fast: bool = True) -> np.ndarray:
    """Offsets ``b`` of the facets ``a.x + b <= 0`` (``|a| = 1``) of conv(rows of W).

    Fast route: qhull without pre-merging (``Q0``; scipy adds ``Qt``), several times faster than
    its default merging (``Qx``) on these inputs, whose cone edges are coplanar per contact.  Its
    output is accepted only when every point lies on the inner side of every facet within
    ``hull_tol`` (then each facet is a supporting hyperplane and the closed surface qhull built is
    the boundary, so the nearest facet is the same as with merging, to rounding); otherwise, or if
    qhull raises, the hull is recomputed with scipy's default options.  Raises QhullError when both fail.
    ``fast=False`` goes straight to the default options (L-infinity Minkowski sums: so degenerate
    that the unmerged hull fails on nearly every grasp, after ~15 % of the merged hull's time).
    """
    if not fast:
        return ConvexHull(W).equations[:, -1]
    try:
        eq = ConvexHull(W, qhull_options="Q0").equations
        viol = float(((eq[:, :-1] @ W.T).max(axis=1) + eq[:, -1]).max())
        if viol <= hull_tol * max(1.0, float(np.abs(W).max())):
            return eq[:, -1]
    except QhullError:
        pass
    return ConvexHull(W).equations[:, -1]


def _signed_epsilon(W: np.ndarray, boundary_tol: float, flat: bool, hull_tol: float = HULL_TOL,
                    outside: bool = False, fast: bool = True) -> tuple[float, bool]:
    """Signed epsilon of conv(rows of W) and whether it is flat (``flat``: rank known to be deficient;
    ``outside``: the origin is known to be outside, so no hull is needed)."""
    if flat or outside:
        return -_min_norm_point(W), flat
    try:
        b = _hull_offsets(W, hull_tol, fast)  # a.x + b <= 0 inside, |a| = 1
    except QhullError:
        return -_min_norm_point(W), True
    worst = float(b.max())
    if worst <= boundary_tol:  # inside (distance to the nearest facet plane) or on the boundary
        return float(-worst), False
    return -_min_norm_point(W), False


def _separated(W: np.ndarray, iterations: int = 40, rtol: float = 1e-9) -> np.ndarray:
    """Per grasp, a certificate that the origin lies outside conv(rows of W): W (N, P, D) -> (N,) bool.

    Gilbert's algorithm (Frank-Wolfe with exact line search towards the hull's min-norm point) run
    on the whole batch; grasp ``k`` is certified when an iterate ``x`` has
    ``w . x > rtol |x| max|w|`` for every wrench ``w`` (a strictly separating hyperplane, with a
    margin far above rounding, so a grasp with the origin on the boundary is never certified).
    Uncertified grasps are not claimed inside: they go on to the hull.  This only saves the hull of
    grasps that are clearly not force-closure; their epsilon is still the exact distance.
    """
    n = W.shape[0]
    x = W.mean(axis=1)
    done = np.zeros(n, dtype=bool)
    wmax = np.abs(W).max(axis=(1, 2))

    def clear(dmin: np.ndarray, x: np.ndarray) -> np.ndarray:
        return dmin > rtol * np.linalg.norm(x, axis=1) * wmax

    for _ in range(iterations):
        dots = np.einsum("npd,nd->np", W, x)
        j = dots.argmin(axis=1)
        done |= clear(dots[np.arange(n), j], x)
        s = W[np.arange(n), j]
        step = x - s
        den = np.einsum("nd,nd->n", step, step)
        gam = np.clip(np.einsum("nd,nd->n", x, step) / np.where(den > 0, den, 1.0), 0.0, 1.0)
        x = x - gam[:, None] * step
    return done | clear(np.einsum("npd,nd->np", W, x).min(axis=1), x)


def _is_flat(W: np.ndarray) -> np.ndarray:
    """Rank of the centred points below the dimension, per grasp: W (N, P, D) -> (N,) bool."""
    D = W.shape[2]
    if W.shape[1] <= D:
        return np.ones(W.shape[0], dtype=bool)
    sv = np.linalg.svd(W - W.mean(axis=1, keepdims=True), compute_uv=False)
    return sv[:, D - 1] <= 1e-12 * np.maximum(sv[:, 0], 1e-300)


def _linf_points_batched(blocks: list[np.ndarray]) -> np.ndarray:
    """Minkowski sum of conv({0} U block_i) point sets for every grasp: (N, prod(k_i + 1), D)."""
    sets = [np.concatenate([np.zeros_like(b[:, :1]), b], axis=1) for b in blocks]
    pts = sets[0]
    for s in sets[1:]:
        pts = (pts[:, :, None, :] + s[:, None, :, :]).reshape(pts.shape[0], -1, pts.shape[2])
    return pts


def epsilon(
    positions: Any,
    normals: Any,
    models: str | Sequence[str] = "hard",
    mu: Any = None,
    mu_spin: Any = None,
    *,
    num_edges: int = 8,
    gws: str = "L1",
    torque_scale: float | None = None,
    center: Any = None,
    boundary_tol: float = 1e-12,
    hull_tol: float = HULL_TOL,
) -> EpsilonResult:
    r"""Signed Ferrari-Canny epsilon of one grasp ``(m, d)`` or ``N`` grasps ``(N, m, d)``.

    Parameters
    ----------
    positions, normals, models, mu, mu_spin
        As :func:`graspkit.batch.as_batch` (models: frictionless, hard, soft_linear, soft_elliptic;
        see the module docstring for the linearisation of each).
    num_edges : int, default 8
        Edges ``k >= 3`` of every spatial friction cone (planar cones are exact, 2 edges).
    gws : {"L1", "Linf"}
        Sum of normal forces <= 1, or every normal force <= 1.
    torque_scale : float, optional
        Multiplies every torque (1 / length).  Default per grasp ``1 / max_i ||p_i - center||``.
    center : array_like (d,) or (N, d), optional
        Torque reference point (e.g. the object's centre of mass).  Default: contact centroid.
    boundary_tol : float
        The origin is on the boundary when its distance to the nearest facet plane is below this
        (absolute, in the scaled wrench space, which is dimensionless with the default scale).
    hull_tol : float, default :data:`HULL_TOL` (1e-11)
        Acceptance test of the fast hull (qhull without pre-merging): every wrench must lie within
        ``hull_tol * max(1, max |w|)`` of the inner side of every facet, otherwise the hull is
        recomputed with qhull's default merging.  Either way the result is that of a direct qhull
        computation on the same wrenches (checked to 1e-9 in the tests).

    Returns
    -------
    EpsilonResult
    """
    batch = as_batch(positions, normals, models, mu, mu_spin)
    hull_tol = check_positive(hull_tol, "hull_tol")
    if isinstance(num_edges, bool) or not isinstance(num_edges, (int, np.integer)) or num_edges < 3:
        raise SpecError(f"num_edges: must be an integer >= 3, got {num_edges!r}")
    if gws not in ("L1", "Linf"):
        raise SpecError(f"gws: must be 'L1' or 'Linf', got {gws!r}")
    n, m, d = batch.positions.shape
    if center is None:
        cen = batch.positions.mean(axis=1)
    else:
        cen = np.asarray(center, dtype=float)
        if cen.shape == (d,):
            cen = np.broadcast_to(cen, (n, d))
        if cen.shape != (n, d) or not np.all(np.isfinite(cen)):
            raise SpecError(f"center: must be {d} finite numbers or shape ({n}, {d}), got shape {cen.shape}")
    if torque_scale is None:
        radius = np.linalg.norm(batch.positions - cen[:, None, :], axis=2).max(axis=1)
        if np.any(radius <= 0):
            k = int(np.argmax(radius <= 0))
            raise SpecError(f"positions[{k}]: the default torque scale needs contacts away from the center, got radius 0")
        ts = 1.0 / radius
    else:
        ts = np.full(n, check_positive(torque_scale, "torque_scale"))
    eps = np.empty(n)
    deg = np.zeros(n, dtype=bool)
    # wrench sets of a chunk of grasps at a time (bounded memory: _CHUNK_WRENCHES wrenches per chunk)
    rows = [_rows(mo, int(num_edges), d) for mo in batch.models]
    per = sum(rows) if gws == "L1" else int(np.prod([r + 1 for r in rows]))
    step = max(1, _CHUNK_WRENCHES // per)
    for s0 in range(0, n, step):
        idx = np.arange(s0, min(n, s0 + step))
        blocks = _batched_wrenches(batch.subset(idx), int(num_edges), cen[idx], ts[idx])
        W_all = np.concatenate(blocks, axis=1) if gws == "L1" else _linf_points_batched(blocks)
        flat = _is_flat(W_all)
        outside = _separated(W_all)
        for j, k in enumerate(idx):
            eps[k], deg[k] = _signed_epsilon(W_all[j], boundary_tol, bool(flat[j]), hull_tol, bool(outside[j]),
                                             fast=gws == "L1")
    return EpsilonResult(eps, deg, ts, np.array(cen), gws, int(num_edges))


# ----------------------------------------------------------------------------- mu_min


@dataclass(frozen=True, eq=False)
class MuMinResult:
    """Result of :func:`mu_min`, one entry per grasp.

    Attributes
    ----------
    mu_min : ndarray, shape (N,)
        ``friction_scale * max_i mu_i``: the least (common) friction coefficient for force closure;
        ``inf`` if none up to ``mu_max``; 0 if force-closure without friction.
    friction_scale : ndarray, shape (N,)
        :math:`s^*`: force closure iff every coefficient is multiplied by more than ``s*``.
    bracket : ndarray, shape (N, 2)
        ``[lo, hi]`` of ``friction_scale`` (not force-closure at lo, force-closure at hi).
    method : ndarray of str
        The force-closure route used (see :mod:`graspkit.batch`).
    """

    mu_min: np.ndarray
    friction_scale: np.ndarray
    bracket: np.ndarray
    method: np.ndarray

    def to_dict(self) -> dict[str, Any]:
        return {
            "mu_min": [float(x) for x in self.mu_min],
            "friction_scale": [float(x) for x in self.friction_scale],
            "bracket": self.bracket.tolist(),
            "method": [str(x) for x in self.method],
        }


def _certified_scale(one: GraspBatch, s0: float, lo_lim: float, hi_lim: float, rtol: float,
                     max_iter: int = 100) -> tuple[float, float]:
    """Bracket ``[lo, hi]`` of the friction scale of one grasp (not FC at lo, FC at hi; 0 or inf at the
    limits): factor-4 steps from ``s0`` to a bracket, then the Illinois method on ``margin(log s)``
    (continuous and increasing), with a bisection step after three one-sided updates."""

    def margin(x: float) -> tuple[float, bool]:
        r = batch_force_closure(one.scaled(np.array([np.exp(x)])))
        return float(r.margin[0]), bool(r.force_closure[0])

    x0 = np.log(s0)
    f0, ok0 = margin(x0)
    step = np.log(4.0)
    if ok0:
        b, fb = x0, f0
        a = b - step
        while True:
            if a < np.log(lo_lim):
                fx, okx = margin(np.log(lo_lim))
                if okx:
                    return 0.0, lo_lim
                a, fa = np.log(lo_lim), fx
                break
            fa, oka = margin(a)
            if not oka:
                break
            b, fb, a = a, fa, a - step
    else:
        a, fa = x0, f0
        b = a + step
        while True:
            if b > np.log(hi_lim):
                fx, okx = margin(np.log(hi_lim))
                if not okx:
                    return hi_lim, np.inf
                b, fb = np.log(hi_lim), fx
                break
            fb, okb = margin(b)
            if okb:
                break
            a, fa, b = b, fb, b + step
    fa, fb = min(fa, -1e-300), max(fb, 1e-300)
    side = 0
    for _ in range(max_iter):
        if np.expm1(b - a) <= rtol:
            break
        x = (a * fb - b * fa) / (fb - fa)
        if not (a < x < b) or abs(side) >= 2:
            x, side = 0.5 * (a + b), 0
        fx, ok = margin(x)
        if ok:
            b, fb = x, max(fx, 1e-300)
            side = side + 1 if side > 0 else 1
            if side > 1:
                fa *= 0.5
        else:
            a, fa = x, min(fx, -1e-300)
            side = side - 1 if side < 0 else -1
            if side < -1:
                fb *= 0.5
    return float(np.exp(a)), float(np.exp(b))


def mu_min(
    positions: Any,
    normals: Any = None,
    models: str | Sequence[str] = "hard",
    mu: Any = 1.0,
    mu_spin: Any = None,
    *,
    rtol: float = 1e-10,
    certified_rtol: float = 1e-5,
    mu_max: float = 1e6,
    mu_floor: float = 1e-9,
    progress: Callable[[int, int], None] | None = None,
) -> MuMinResult:
    r"""Least friction for force closure of one grasp ``(m, d)`` or ``N`` grasps ``(N, m, d)``.

    Parameters
    ----------
    positions, normals, models, mu, mu_spin
        As :func:`graspkit.batch.as_batch` (or a :class:`~graspkit.batch.GraspBatch` as
        ``positions``); ``mu`` (default 1) only fixes the ratios between contacts, ``mu_spin`` the
        torsional coefficients at that friction (both are scaled together, eq. 10).
    rtol : float
        Relative width of the final bracket of ``friction_scale`` (three hard contacts: vectorised
        bisection).
    certified_rtol : float
        The same for the other grasps (each step is a call of
        :func:`graspkit.closure.force_closure`, 0.02-2 s near the boundary).
    mu_max, mu_floor : float
        The search covers ``max_i mu_i * s`` in ``[mu_floor, mu_max]``: force closure at
        ``mu_floor`` gives 0, no force closure at ``mu_max`` gives ``inf``.
    progress : callable(done, total), optional
        Called after every bisection step.
    """
    batch = positions if isinstance(positions, GraspBatch) else as_batch(positions, normals, models, mu, mu_spin)
    rtol = check_positive(rtol, "rtol")
    mu_max = check_positive(mu_max, "mu_max")
    mu_floor = check_positive(mu_floor, "mu_floor")
    n = batch.n
    top = batch.mu.max(axis=1)
    if np.any(top <= 0):
        # frictionless only: the answer does not depend on friction
        top = np.where(top > 0, top, 1.0)
    lo = np.full(n, mu_floor) / top
    hi = np.full(n, mu_max) / top
    if mu_floor >= mu_max:
        raise SpecError(f"mu_floor: must be < mu_max ({mu_max!r}), got {mu_floor!r}")

    tri = _triangle_route(batch)
    vec = tri or _socp_route(batch)
    method = np.full(n, "triangle" if tri else ("socp" if vec else "certified"), dtype=object)
    out = np.full(n, np.nan)
    lo_b, hi_b = lo.copy(), hi.copy()
    if not vec:
        for k in range(n):
            lo_b[k], hi_b[k] = _certified_scale(batch.subset(np.array([k])), 1.0 / top[k], lo[k], hi[k], certified_rtol)
            if progress is not None:
                progress(k + 1, n)
        out = np.where(lo_b == 0.0, 0.0, np.where(np.isinf(hi_b), np.inf, hi_b))
        return MuMinResult(out * top, out, np.column_stack([lo_b, hi_b]), method.astype(str))
    stopped = np.zeros(n, dtype=bool)

    def fcm(idx: np.ndarray, s: np.ndarray, stop: bool = True) -> tuple[np.ndarray, np.ndarray]:
        if tri:
            r = batch_force_closure(batch.subset(idx).scaled(s))
            return r.force_closure, r.margin
        # socp route directly: a verdict the bracket cannot settle means |s*| < gap + tol, i.e. the
        # friction scale is at the root to that precision: the grasp stops there (no certified call)
        s_hat, gap, ok = _socp_margin(batch.subset(idx).scaled(s), decide_tol=MARGINAL_TOL)
        fc_ = ok & (s_hat > MARGINAL_TOL)
        settled = ok & (fc_ | (s_hat + gap < -MARGINAL_TOL))
        margin = np.where(np.isfinite(s_hat), s_hat, -1.0)
        near = ~settled & ok & (np.abs(s_hat) <= 1e-6) if stop else np.zeros_like(settled)
        u = ~settled & ~near  # not converged (or at the search limits): the certified route decides
        if u.any():
            r = batch_force_closure(batch.subset(idx[u]).scaled(s[u]), exact_margin=True)
            fc_[u], margin[u] = r.force_closure, np.where(np.isfinite(r.margin), r.margin, -1.0)
        stopped[idx[near]] = True
        out[idx[near]] = s[near]
        return fc_, margin

    # bracket: from mu = 1 (max over contacts), steps of x10 outwards, within [mu_floor, mu_max]
    s0 = 1.0 / top
    ok0, f0 = fcm(np.arange(n), s0, stop=False)
    fa = np.full(n, -1.0)
    fb = np.full(n, 1.0)
    hi_b = np.where(ok0, s0, np.nan)
    lo_b = np.where(ok0, np.nan, s0)
    fb[ok0], fa[~ok0] = f0[ok0], f0[~ok0]
    down = np.flatnonzero(ok0)
    while down.size:
        s_try = np.maximum(hi_b[down] / 10.0, lo[down])
        okd, fd = fcm(down, s_try, stop=False)
        at_floor = s_try <= lo[down] * (1 + 1e-12)
        hi_b[down[okd]], fb[down[okd]] = s_try[okd], fd[okd]
        lo_b[down[~okd]], fa[down[~okd]] = s_try[~okd], fd[~okd]
        zero = down[okd & at_floor]
        out[zero], lo_b[zero] = 0.0, 0.0
        down = down[okd & ~at_floor]
    up = np.flatnonzero(~ok0)
    while up.size:
        s_try = np.minimum(lo_b[up] * 10.0, hi[up])
        oku, fu = fcm(up, s_try, stop=False)
        at_cap = s_try >= hi[up] * (1 - 1e-12)
        hi_b[up[oku]], fb[up[oku]] = s_try[oku], fu[oku]
        lo_b[up[~oku]], fa[up[~oku]] = s_try[~oku], fu[~oku]
        never = up[~oku & at_cap]
        out[never], hi_b[never] = np.inf, np.inf
        up = up[~oku & ~at_cap]
    active = np.flatnonzero(np.isnan(out))
    total = int(np.ceil(np.log2(np.log(mu_max / mu_floor) / np.log1p(rtol)))) + 1
    step = 0
    # "triangle": bisection on log s (cheap, the closed-form margin has a kink where a wedge opens);
    # "socp": regula falsi (Illinois) on the continuous, increasing margin s*(log s), with a
    # bisection step whenever one end has moved twice in a row.
    fa = np.minimum(fa, -1e-300)
    fb = np.maximum(fb, 1e-300)
    side = np.zeros(n, dtype=int)
    while active.size:
        la, lb = np.log(lo_b[active]), np.log(hi_b[active])
        if tri:
            x = 0.5 * (la + lb)
        else:
            with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
                x = (la * fb[active] - lb * fa[active]) / (fb[active] - fa[active])
            bis = ~np.isfinite(x) | (x <= la) | (x >= lb) | (np.abs(side[active]) >= 2)
            x = np.where(bis, 0.5 * (la + lb), x)
            side[active[bis]] = 0
        mid = np.exp(x)
        ok, fm = fcm(active, mid)
        up, dn = active[ok], active[~ok]
        hi_b[up], fb[up] = mid[ok], np.maximum(fm[ok], 1e-300)
        lo_b[dn], fa[dn] = mid[~ok], np.minimum(fm[~ok], -1e-300)
        if not tri:
            side[up] = np.where(side[up] > 0, side[up] + 1, 1)
            side[dn] = np.where(side[dn] < 0, side[dn] - 1, -1)
            fa[up[side[up] > 1]] *= 0.5
            fb[dn[side[dn] < -1]] *= 0.5
        active = active[(hi_b[active] / lo_b[active] - 1.0 > rtol) & ~stopped[active]]
        step += 1
        if progress is not None:
            progress(min(step, total), total)
    fin = np.isnan(out) & ~stopped
    out[fin] = hi_b[fin]
    return MuMinResult(out * top, out, np.column_stack([lo_b, hi_b]), method.astype(str))
