r"""A certified bracket of :math:`\rho^s = \min_{\hat\varphi\in S^2} v(\hat\varphi)` on planar faces (paper 003,
Algorithm 2): branch and bound over spherical caps.

:mod:`graspkit._rho_s_structural` writes, for a unit rotation direction :math:`\hat\varphi`, the smallest
radius admitting a consistent motion with that rotation as a second-order-cone program ``v(phi)`` and
searches the sphere by a sample and local refinement, which is not certified.  Here the sphere is covered
by the 20 spherical triangles of an icosahedron, split 4 ways (edge midpoints, normalised) as deep as
needed; each triangle lies in its circumscribed cap ``C`` (centre ``c``, angular radius ``alpha < pi/2``: a
cap of radius below ``pi/2`` is spherically convex and contains the vertices).

Upper bounds (attained)
    ``v(c)`` at cap centres (and at optional seed directions) by :func:`_rho_s_structural.solve_v`; a value
    is kept only when its point ``(epsilon, x)`` is re-checked to have every :math:`\zeta_i \ge 0` in
    floating point, and the upper bound is then :math:`\max_i\|x_i\|`.

    Degenerate directions.  A consistent motion may keep some hard contacts exactly on the rotation axis
    (:math:`\delta_i = 0`, the apex of the cone, :math:`\zeta_i = 0`).  Where the minimum needs that, the
    feasible set of ``v(phi)`` has an empty interior, the barrier of :mod:`_rho_s_structural` finds no
    strictly feasible point (phase 1 reports ``inf`` or a relaxed value) or only a larger non-degenerate
    local solution.  This happens on the seeded random grasp 17 of
    :func:`graspkit.testing.seeded_planar_face_grasp`: the default search returns 1.598, a 10 times
    denser one 1.3885, and the minimum is 0.748, a rotation about an axis through moved hard contacts
    (Clarabel agrees at the returned direction).  So, where a cap's relaxed solution (below) has hard contacts with
    :math:`\|\delta_i\| <` ``apex_tol`` (the set ``S``), :func:`axis_v` solves v at the cap centre
    restricted to motions with :math:`\delta_i = 0` for ``i`` in ``S`` -- a pure rotation
    :math:`\varepsilon = Bq` about an axis parallel to ``phi``, the offsets of ``S`` affine in ``q`` -- an SOCP
    in ``(q, t, x_j)`` that has an interior; its point is kept when every :math:`\zeta_i \ge -`
    ``axis_ztol`` (``1e-12``; the axis contacts have :math:`\zeta_i = 0` up to rounding).

Lower bounds over a cap (all in the centred, scaled frame of :mod:`_rho_s_structural`)
    Let :math:`X_i = x_{i1}o_i + x_{i2}t_i` and :math:`r_i = R_{0i} + X_i`.  Since ``zeta_i >= 0`` is invariant
    under positive scaling of ``u = (epsilon, phi)``, a direction of ``C`` may be represented by the
    non-unit ``phi = c + B w`` (gnomonic chart: ``B`` an orthonormal basis of the plane orthogonal to ``c``,
    :math:`\|w\| \le \tan\alpha` covers exactly the cap).  Then

    .. math::

        \delta_i = \varepsilon + c\times R_{0i} + (Bw)\times R_{0i} + c\times X_i + p_i,\qquad
        p_i = (Bw)\times X_i,\quad \|p_i\| \le \tan\alpha\,\|x_i\| \le \tan\alpha\; t,

    and the spin component :math:`\hat\varphi^Tn_i = c^Tn_i + (B^Tn_i)^Tw` is affine in ``w``.  The
    *shared relaxation* replaces the bilinear :math:`p_i` by free vectors with
    :math:`\|p_i\| \le \tan\alpha\; t`: the problem

    .. math::

        \underline v(C) = \min\ t\ \ \text{s.t.}\ \ \|w\|\le\tan\alpha,\ \|x_i\|\le t,\ \|p_i\|\le\tan\alpha\,t,\
        \zeta_i(\delta_i, s_i) \ge 0

    is again a second-order-cone program (every :math:`\zeta_i` is concave in the affine
    :math:`(\delta_i, s_i)`), and **it lower-bounds v on the whole cap**: for any unit
    :math:`\hat\varphi\in C` and any point :math:`(\varepsilon, x, t)` feasible for :math:`v(\hat\varphi)`,
    write :math:`\hat\varphi = \lambda(c + Bw)` with :math:`\lambda = c^T\hat\varphi \ge \cos\alpha > 0` and
    :math:`\|w\| \le \tan\alpha`; then :math:`(\varepsilon/\lambda, w, t, x, p_i = (Bw)\times X_i)` is
    feasible for the relaxation with the same ``t`` (positive homogeneity of :math:`\zeta_i`), so
    :math:`\underline v(C) \le v(\hat\varphi)`.  The rotation ``w`` is one variable shared by all contacts;
    only the in-face part :math:`(Bw)\times X_i` (of size :math:`\tan\alpha\,t`, and ``t`` is small in the
    scaled frame) is decoupled.

    The *Lipschitz relaxation* (``relaxation="lipschitz"``, coarser, kept for comparison) writes
    :math:`\hat\varphi = c + \Delta`, :math:`\|\Delta\| \le \beta = 2\sin(\alpha/2)`, bounds
    :math:`\|\Delta\times r_i\| \le \beta(\|R_{0i}\| + t)` and :math:`|\Delta^Tn_i| \le \beta`, and uses the
    Lipschitz constants of each model in :math:`(\delta, d_s)`: frictionless :math:`\zeta = d_n` (``K = 1``),
    hard :math:`d_n - \mu\|(d_o, d_t)\|` (:math:`K = \sqrt{1+\mu^2}`), soft elliptic
    :math:`d_n - \|(\mu d_o, \mu d_t, \mu_s d_s)\|` (:math:`K = \sqrt{1+\mu^2}`, :math:`K^s = \mu_s`), soft
    linear: the friction part with :math:`K = \sqrt{1+\mu^2}`, the torsion part
    :math:`d_n \mp \mu_s d_s` with ``K = 1``, :math:`K^s = \mu_s`.  So :math:`\zeta_i(\varepsilon,\hat\varphi,x_i)
    \ge 0` implies :math:`\zeta_i(\varepsilon, c, x_i) + K_i\beta(\|R_{0i}\| + t) + K_i^s\beta \ge 0`, a cone
    constraint of the same shape (the term is added to :math:`d_n`), and its ``min t`` lower-bounds v on ``C``.
    Its perturbation set contains the shared one's, so it is never sharper.

    Both relaxations are strictly feasible for every ``alpha > 0`` (a large ``t`` lets :math:`p_i` push every
    contact inside its cone), so no phase 1 is needed and there is no infeasibility to detect: caps whose
    bound exceeds the cap ``T`` of the search (``v > T`` on the cap) are pruned like the others.

Rigour of a cap bound (dual certificate)
    Write a relaxation as :math:`\min e_t^Tz` s.t. :math:`s = Az + b \in K` (a product of second-order and
    non-negative cones, self-dual).  Any :math:`\lambda\in K` with :math:`A^T\lambda = e_t` gives
    :math:`e_t^Tz = \lambda^T(s - b) \ge -b^T\lambda` for every feasible ``z``.  The barrier Newton method
    (:func:`_barrier_solve`) produces, at every iterate with Newton step ``dz`` (``ds = A dz``),
    :math:`\lambda = \tau(-\nabla\phi(s) - \nabla^2\phi(s)\,ds)` with :math:`A^T\lambda = e_t` exactly by
    the Newton equations; it lies in ``K`` whenever the Newton decrement is below 1 (Dikin ellipsoid of the
    dual barrier), and membership is checked block by block anyway.  The bound kept is
    :math:`-b^T\lambda` less a floating-point margin :math:`\|e_t - A^T\lambda\|_1 (10\|z\|_\infty + 1)`
    (the computed residual of the dual equation, a few ulps, against a generous size of the optimal ``z``)
    and ``1e-12`` absolute.  Up to that rounding allowance the bound is rigorous; it is the best one met
    along the path (each is valid).

Cheap first prune (closed form, valid over a cap)
    The frictionless relaxation of :func:`_rho_s_structural.relaxed_lower_bound` is
    :math:`\max_y(-\sum y_ic_i)/\sum y_i\|a_i\|` over the generators ``y`` of
    :math:`\{y \ge 0: \sum y_in_i = 0\}` with :math:`c_i = n_i^T(\hat\varphi\times R_{0i})` and
    :math:`\|a_i\| = \|(\hat\varphi^Tt_i, \hat\varphi^To_i)\|`.  Over a cap (unit :math:`\hat\varphi = c+\Delta`,
    :math:`\|\Delta\|\le\beta`): :math:`c_i \le c_i(c) + \beta\|R_{0i}\times n_i\|` and
    :math:`\|a_i\| \le \min(1, \|a_i(c)\| + \beta)`, so where the numerator bound is positive the ratio of the
    bounds is a lower bound of v over the whole cap (:func:`cap_screen`).

The search (:func:`certify`)
    Best first, in batches: the ``batch`` active caps of smallest bound are split; children inherit their
    parent's bound (a child is a subset), are screened, get ``v`` at their centre (upper bounds; its point
    also warm-starts the relaxation) and then the relaxed bound, solved to a duality gap of
    ``0.1 rtol U`` or stopped as soon as it exceeds the prune threshold; then the axis points.  A cap is
    pruned once its bound is at least ``(1 - rtol/2) U`` (``U`` the best upper bound; the cap ``T`` while none
    is known); the lower end of the bracket is the smallest bound of the active and pruned caps.  It stops
    when ``U - lower <= rtol U`` or when ``max_solves`` SOCPs have been solved; then the lowest open caps are
    re-solved to their gap (``tighten_rounds``) and the bracket is reported as it stands,
    ``converged = False``.  Nothing is random.

    Cost.  The cap bound is first order: its loss is about ``kappa alpha`` with ``kappa`` a fraction of
    ``v`` (0.1 on the wedge, 0.9 scaled on random grasps), so caps of radius ``~ rtol`` are needed where
    ``v`` is within ``rtol`` of its minimum; on the wedge v is constant along a whole curve (an arc of
    minimisers), so the number of SOCPs grows like ``1 / rtol`` (see bench/bench_rho_s_bound.py).

Pure translations (``phi = 0``) are excluded as in :mod:`_rho_s_structural`: the caller has checked that the
nominal grasp is force-closure, which on planar faces rules out a consistent pure translation at any radius.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _rho_s_structural as st

__all__ = ["BoundResult", "certify", "cap_lower_bound", "cap_screen", "icosahedron", "split_triangles",
           "triangle_caps", "axis_v", "exact_v", "zeta_scaled"]


# ----------------------------------------------------------------------------- caps


def icosahedron() -> np.ndarray:
    """The 20 faces of the unit icosahedron as spherical triangles, shape (20, 3, 3) (vertices outward,
    counter-clockwise seen from outside)."""
    g = (1 + 5**0.5) / 2
    V = np.array([[-1, g, 0], [1, g, 0], [-1, -g, 0], [1, -g, 0], [0, -1, g], [0, 1, g], [0, -1, -g], [0, 1, -g],
                  [g, 0, -1], [g, 0, 1], [-g, 0, -1], [-g, 0, 1]], dtype=float)
    V /= np.linalg.norm(V, axis=1, keepdims=True)
    F = np.array([[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4], [11, 10, 2],
                  [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9], [4, 9, 5],
                  [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]])
    return V[F]


def split_triangles(T: np.ndarray) -> np.ndarray:
    """Each spherical triangle (K, 3, 3) split in 4 at its normalised edge midpoints, shape (4K, 3, 3);
    the children cover the parent."""
    a, b, c = T[:, 0], T[:, 1], T[:, 2]

    def mid(p, q):
        m = p + q
        return m / np.linalg.norm(m, axis=1, keepdims=True)

    ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
    kids = np.stack([np.stack([a, ab, ca], 1), np.stack([ab, b, bc], 1), np.stack([ca, bc, c], 1),
                     np.stack([ab, bc, ca], 1)], axis=1)
    return kids.reshape(-1, 3, 3)


def triangle_caps(T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Circumscribed caps of spherical triangles (K, 3, 3): centres (K, 3) (normalised vertex sums) and
    angular radii (K,) (largest angle to a vertex, rounded up by 1e-12), each below pi/2."""
    c = T.sum(1)
    c /= np.linalg.norm(c, axis=1, keepdims=True)
    cosang = np.clip(np.einsum("kj,kvj->kv", c, T).min(1), -1.0, 1.0)
    return c, np.arccos(cosang) * (1 + 1e-12) + 1e-15


# ----------------------------------------------------------------------------- closed-form screen


def cap_screen(D: st.StructuralData, c: np.ndarray, beta: np.ndarray) -> np.ndarray:
    r"""A closed-form lower bound (scaled) of v over the caps of unit centres ``c`` (K, 3) and chord radii
    ``beta`` (K,) (the frictionless relaxation, see the module docstring); ``-inf`` where it gives none."""
    if D.rays is None or len(D.rays) == 0:
        return np.full(len(c), -np.inf)
    c0 = np.einsum("nmk,mk->nm", st._cross(c[:, None, :], D.R0[None]), D.n)
    lever = np.linalg.norm(st._cross(D.R0, D.n), axis=1)
    num = -(c0 @ D.rays.T) - beta[:, None] * (D.rays @ lever)[None]
    na = np.minimum(1.0, np.hypot(c @ D.t.T, c @ D.o.T) + beta[:, None])
    den = na @ D.rays.T
    pos = den > 1e-12
    with np.errstate(divide="ignore", invalid="ignore"):
        lb = np.where(num > 0, np.where(pos, num / np.where(pos, den, 1.0), np.inf), -np.inf)
    return lb.max(1)


# ----------------------------------------------------------------------------- generic batched SOCP barrier


@dataclass(frozen=True)
class _Cones:
    """Row layout of ``s = A z + b``: contiguous groups ``(start, count, dim)`` of second-order cones
    (head first) and ``lin = (start, count)`` non-negative rows."""

    soc: tuple
    lin: tuple

    @property
    def nu(self) -> float:
        return float(2 * sum(k for _, k, _ in self.soc) + self.lin[1])


def _cone_terms(s: np.ndarray, ds: np.ndarray | None, cones: _Cones):
    r"""Barrier pieces at ``s`` (N, M): gradient (N, M), diagonal Hessian weights (N, M), low-rank vectors
    of the Hessian in s-space (list of (rows, vectors)), the value, feasibility, and -- given ``ds`` -- the
    dual point :math:`-\nabla\phi - \nabla^2\phi\,ds` (N, M) with its cone membership (the last two from
    :func:`_cone_duals` on the pieces of :func:`_cone_primal`)."""
    grad, wdiag, lowrank, val, ok, pieces = _cone_primal(s, cones)
    if ds is None:
        return grad, wdiag, lowrank, val, ok, None, np.ones(len(s), dtype=bool)
    return (grad, wdiag, lowrank, val, ok) + _cone_duals(ds, cones, pieces)


def _cone_primal(s: np.ndarray, cones: _Cones):
    """The first five outputs of :func:`_cone_terms` and the pieces its dual point is made of (per cone
    group its gradient blocks, diagonal weights and low-rank vectors; the safe linear rows)."""
    N, M = s.shape
    grad = np.zeros((N, M))
    wdiag = np.zeros((N, M))
    lowrank = []
    pieces = []
    val = np.zeros(N)
    ok = np.ones(N, dtype=bool)
    for start, k, d in cones.soc:
        blk = s[:, start:start + k * d].reshape(N, k, d)
        h, tl = blk[..., 0], blk[..., 1:]
        ntl = np.sqrt((tl * tl).sum(-1))
        q = (h - ntl) * (h + ntl)
        good = (h > ntl).all(1)
        ok &= good
        qs = np.where(q > 0, q, 1.0)
        Js = blk.copy()
        Js[..., 1:] *= -1.0
        g = -2.0 * Js / qs[..., None]
        grad[:, start:start + k * d] = g.reshape(N, -1)
        w = np.empty((N, k, d))
        w[..., 0] = -2.0 / qs
        w[..., 1:] = (2.0 / qs)[..., None]
        wdiag[:, start:start + k * d] = w.reshape(N, -1)
        u = 2.0 * Js / qs[..., None]
        lowrank.append((start, k, d, u))  # H = diag(w) + sum_k u_k u_k^T, u = 2 J s / q
        pieces.append((g, w, u))
        val -= np.log(qs).sum(1)
    ls, lk = cones.lin
    vs = None
    if lk:
        v = s[:, ls:ls + lk]
        ok &= (v > 0).all(1)
        vs = np.where(v > 0, v, 1.0)
        grad[:, ls:ls + lk] = -1.0 / vs
        wdiag[:, ls:ls + lk] = 1.0 / (vs * vs)
        val -= np.log(vs).sum(1)
    pieces.append(vs)
    return grad, wdiag, lowrank, np.where(ok, val, np.inf), ok, pieces


def _cone_duals(ds: np.ndarray, cones: _Cones, pieces: list):
    r"""The dual point :math:`-\nabla\phi - \nabla^2\phi\,ds` (N, M) and its cone membership (N,), from the
    ``pieces`` of :func:`_cone_primal` at the same ``s``."""
    N, M = ds.shape
    lam = np.zeros((N, M))
    lam_ok = np.ones(N, dtype=bool)
    for (start, k, d), (g, w, u) in zip(cones.soc, pieces):
        dblk = ds[:, start:start + k * d].reshape(N, k, d)
        with np.errstate(over="ignore", invalid="ignore"):  # a lost step (see _max_step): no certificate
            Hd = w * dblk + u * (u * dblk).sum(-1, keepdims=True)
            lb = -g - Hd
            nt = np.sqrt((lb[..., 1:] ** 2).sum(-1))
        lam_ok &= (lb[..., 0] > nt).all(1)
        lam[:, start:start + k * d] = lb.reshape(N, -1)
    ls, lk = cones.lin
    if lk:
        vs = pieces[-1]
        lb = 1.0 / vs - ds[:, ls:ls + lk] / (vs * vs)
        lam_ok &= (lb > 0).all(1)
        lam[:, ls:ls + lk] = lb
    return lam, lam_ok


def _barrier_value(s: np.ndarray, cones: _Cones) -> np.ndarray:
    """The barrier at ``s`` (..., M) (leading axes: problems, or trial points of each), ``inf`` outside."""
    lead = s.shape[:-1]
    val = np.zeros(lead)
    ok = np.ones(lead, dtype=bool)
    for start, k, d in cones.soc:
        blk = s[..., start:start + k * d].reshape(lead + (k, d))
        h = blk[..., 0]
        ntl = np.sqrt((blk[..., 1:] ** 2).sum(-1))
        q = (h - ntl) * (h + ntl)
        ok &= (h > ntl).all(-1)
        val -= np.log(np.where(q > 0, q, 1.0)).sum(-1)
    ls, lk = cones.lin
    if lk:
        v = s[..., ls:ls + lk]
        ok &= (v > 0).all(-1)
        val -= np.log(np.where(v > 0, v, 1.0)).sum(-1)
    return np.where(ok, val, np.inf)


def _padded_cones(s: np.ndarray, ds: np.ndarray, cones: _Cones):
    """The cone blocks of ``s`` and ``ds`` as ``[(blk, dblk)]`` (N, k, d): one pair per group, or, with several
    groups, one pair of every cone with its tail padded by zeros to the largest dimension (a zero tail term
    adds exactly 0 to the sums of :func:`_max_step`, which is then one pass instead of one per group)."""
    N = len(s)
    if len(cones.soc) <= 1:
        return [(s[:, a:a + k * d].reshape(N, k, d), ds[:, a:a + k * d].reshape(N, k, d)) for a, k, d in cones.soc]
    dm = max(d for _, _, d in cones.soc)
    K = sum(k for _, k, _ in cones.soc)
    blk, dbl = np.zeros((N, K, dm)), np.zeros((N, K, dm))
    i = 0
    for a, k, d in cones.soc:
        blk[:, i:i + k, :d] = s[:, a:a + k * d].reshape(N, k, d)
        dbl[:, i:i + k, :d] = ds[:, a:a + k * d].reshape(N, k, d)
        i += k
    return [(blk, dbl)]


def _max_step(s: np.ndarray, ds: np.ndarray, cones: _Cones) -> np.ndarray:
    """Largest ``a`` (N,) with ``s + a ds`` in the closed cone (``inf`` when unbounded), for interior ``s``."""
    N = len(s)
    amax = np.full(N, np.inf)
    # a Newton step that has lost a problem numerically (|ds| near the overflow limit) gives inf/nan here:
    # the caller stops such problems with the certificate they have, so the overflow is not an error
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for blk, dbl in _padded_cones(s, ds, cones):
            h, dh = blk[..., 0], dbl[..., 0]
            q0 = h * h - (blk[..., 1:] ** 2).sum(-1)
            q1 = 2 * (h * dh - (blk[..., 1:] * dbl[..., 1:]).sum(-1))
            q2 = dh * dh - (dbl[..., 1:] ** 2).sum(-1)
            # smallest positive root of q0 + q1 a + q2 a^2 (q0 > 0), and of h + a dh
            disc = q1 * q1 - 4 * q0 * q2
            sq = np.sqrt(np.maximum(disc, 0.0))
            r1 = np.where(q2 != 0, (-q1 - sq) / (2 * q2), -q0 / q1)
            r2 = np.where(q2 != 0, (-q1 + sq) / (2 * q2), np.inf)
            r = np.where(disc >= 0, np.minimum(np.where(r1 > 0, r1, np.inf), np.where(r2 > 0, r2, np.inf)), np.inf)
            rh = np.where(dh < 0, -h / dh, np.inf)
            amax = np.minimum(amax, np.minimum(r, rh).min(1))
        ls, lk = cones.lin
        if lk:
            v, dv = s[:, ls:ls + lk], ds[:, ls:ls + lk]
            amax = np.minimum(amax, np.where(dv < 0, -v / dv, np.inf).min(1))
    return amax


@dataclass
class _SocpOut:
    lower: np.ndarray  # (N,) certified lower bounds of the relaxed optimum (-inf: none)
    primal: np.ndarray  # (N,) attained objective of the last iterate (an upper bound of the relaxed optimum)
    z: np.ndarray
    iterations: int
    work: int = 0  # problem-iterations (sum over the Newton steps of the problems still running)
    s: np.ndarray | None = None  # (N, M) constraint values A z + b at the last iterate


def _barrier_solve(A: np.ndarray, b: np.ndarray, cones: _Cones, it: int, z0: np.ndarray, tau0: np.ndarray,
                   gap_tol: np.ndarray, stop_at: np.ndarray, split_below: np.ndarray, *, tau_factor: float = 20.0, center_tol: float = 0.2,
                   max_iter: int = 300) -> _SocpOut:
    r"""min z[it] s.t. A z + b in K for N problems at once (A (N, M, n), b (N, M)), from the strictly
    feasible ``z0``: damped Newton steps on :math:`z_{it}/\tau + \phi(Az + b)`, ``tau`` divided by
    ``tau_factor`` whenever the squared Newton decrement is below ``center_tol``.  At every iterate the
    dual point of the Newton equations is tested (module docstring); the best certified bound is kept.  A
    problem stops when ``primal - lower <= gap_tol``, when ``lower >= stop_at`` or when its attained
    ``primal < split_below`` (the relaxed optimum is then certainly below it)."""
    N, M, n = A.shape
    z = z0.copy()
    tau = tau0.copy()
    lower = np.full(N, -np.inf)
    done = np.zeros(N, dtype=bool)
    At = np.swapaxes(A, 1, 2)
    k_it = 0
    work = 0
    for k_it in range(1, max_iter + 1):
        act = np.flatnonzero(~done)
        if act.size == 0:
            break
        work += act.size
        Aa, Ata, ba, za, ta = A[act], At[act], b[act], z[act], tau[act]
        s = np.einsum("nmj,nj->nm", Aa, za) + ba
        grad, wdiag, lowrank, val, _, pieces = _cone_primal(s, cones)
        g = np.einsum("njm,nm->nj", Ata, grad)
        g[:, it] += 1.0 / ta
        H = Ata @ (wdiag[..., None] * Aa)
        for start, k, d, u in lowrank:
            Ak = Aa[:, start:start + k * d].reshape(len(act), k, d, n)
            U = np.einsum("nkd,nkdj->nkj", u, Ak)
            H += np.swapaxes(U, 1, 2) @ U
        bad = ~(np.isfinite(H).all((1, 2)) & np.isfinite(g).all(1))
        if bad.any():  # lost (numerically): stop these problems with the certificate they have
            H[bad], g[bad] = np.eye(n), 0.0
            done[act[bad]] = True
        try:
            dz = -np.linalg.solve(H, g[..., None])[..., 0]
        except np.linalg.LinAlgError:  # singular: a regularised step (the certificate's residual is measured)
            reg = 1e-13 * np.abs(np.einsum("nii->n", H))[:, None, None] * np.eye(n) + 1e-300 * np.eye(n)
            dz = -np.linalg.solve(H + reg, g[..., None])[..., 0]
        with np.errstate(over="ignore", invalid="ignore"):  # a lost step (see _max_step): stopped below
            dec = -(g * dz).sum(1)
        ds = np.einsum("nmj,nj->nm", Aa, dz)
        # the dual certificate of this Newton system: A^T lam = e_it
        lam, lam_ok = _cone_duals(ds, cones, pieces)
        lam *= ta[:, None]
        res = np.einsum("njm,nm->nj", Ata, lam)
        res[:, it] -= 1.0
        margin = np.abs(res).sum(1) * (10.0 * np.abs(za).max(1) + 1.0) + 1e-12
        cert = np.where(lam_ok & np.isfinite(lam).all(1), -(lam * ba).sum(1) - margin, -np.inf)
        lower[act] = np.maximum(lower[act], cert)
        # damped step (Armijo on the barrier objective; infeasible trials are +inf)
        a0 = np.minimum(1.0, 0.99 * _max_step(s, ds, cones))

        def fun(al, idx=None, s=s, ds=ds, za=za, dz=dz, ta=ta, a0=a0):  # al (K, 1): trials at al * a0
            if idx is not None:
                s, ds, za, dz, ta, a0 = s[idx], ds[idx], za[idx], dz[idx], ta[idx], a0[idx]
            al = al * a0
            with np.errstate(over="ignore", invalid="ignore"):  # trials far outside overflow: +inf, rejected
                return (za[:, it] + al * dz[:, it]) / ta + _barrier_value(s + al[..., None] * ds, cones)

        # the steps of st._backtrack (one trial per call), several trials per call; fun(0) is the value at s
        alpha = a0 * st._backtrack_trials(fun, a0 * np.maximum(dec, 0.0), np.ones(len(act), dtype=bool),
                                          f0=za[:, it] / ta + val, subset=0.5)
        z[act] = za + alpha[:, None] * dz
        cen = dec <= center_tol
        tau[act] = np.where(cen, ta / tau_factor, ta)
        primal = z[act, it]
        fin = (primal - lower[act] <= gap_tol[act]) | (lower[act] >= stop_at[act]) | (primal < split_below[act])
        fin |= alpha == 0  # stalled (no descent within rounding): keep the certificate found so far
        done[act[fin]] = True
    return _SocpOut(lower=lower, primal=z[:, it].copy(), z=z, iterations=k_it, work=work,
                    s=np.einsum("nmj,nj->nm", A, z) + b)


# ----------------------------------------------------------------------------- the two relaxations


def _contact_rows(D: st.StructuralData, dcoef: np.ndarray, d0: np.ndarray, scoef: np.ndarray, s0: np.ndarray,
                  head_coef: np.ndarray | None = None, head0: np.ndarray | None = None,
                  lin_coef: np.ndarray | None = None, lin0: np.ndarray | None = None):
    """Rows of the contact cones from the affine delta_i = dcoef z + d0 ((N, m, 3, n), (N, m, 3)) and spin
    s_i = scoef z + s0: one 4-cone (d_n [+ head], mu d_o, mu d_t, mu_s d_s) per contact and the pair
    d_n -+ mu_s d_s [+ lin] of the soft linear contacts."""
    mu = D.mu[None, :, None]
    An = np.einsum("nmkj,mk->nmj", dcoef, D.n)
    Ao = np.einsum("nmkj,mk->nmj", dcoef, D.o)
    At_ = np.einsum("nmkj,mk->nmj", dcoef, D.t)
    bn = np.einsum("nmk,mk->nm", d0, D.n)
    bo = np.einsum("nmk,mk->nm", d0, D.o)
    bt = np.einsum("nmk,mk->nm", d0, D.t)
    hA, hb = An.copy(), bn.copy()
    if head_coef is not None:
        hA += head_coef
        hb += head0
    ms = D.soc_mu_s[None, :, None]
    cone_A = np.stack([hA, mu * Ao, mu * At_, ms * scoef], axis=2)  # (N, m, 4, n)
    cone_b = np.stack([hb, mu[..., 0] * bo, mu[..., 0] * bt, ms[..., 0] * s0], axis=2)
    sl = np.flatnonzero(D.spin_lin)
    ls = D.lin_mu_s[sl][None, :, None]
    lA, lb = An[:, sl], bn[:, sl]
    if lin_coef is not None:
        lA = lA + lin_coef[:, sl]
        lb = lb + lin0[:, sl]
    lin_A = np.concatenate([lA - ls * scoef[:, sl], lA + ls * scoef[:, sl]], axis=1)
    lin_b = np.concatenate([lb - ls[..., 0] * s0[:, sl], lb + ls[..., 0] * s0[:, sl]], axis=1)
    return cone_A, cone_b, lin_A, lin_b


def _skew(v: np.ndarray) -> np.ndarray:
    """[v]_x with [v]_x w = v x w, shape (..., 3, 3)."""
    S = np.zeros(v.shape + (3,))
    S[..., 0, 1], S[..., 0, 2] = -v[..., 2], v[..., 1]
    S[..., 1, 0], S[..., 1, 2] = v[..., 2], -v[..., 0]
    S[..., 2, 0], S[..., 2, 1] = -v[..., 1], v[..., 0]
    return S


def _shared_problem(D: st.StructuralData, c: np.ndarray, alpha: np.ndarray, warm=None):
    """The shared relaxation of caps (centres c (N, 3), radii alpha (N,)) as A z + b in K.

    z = (eps (3), w (2), t, x_1..x_m (2 each), p_1..p_m (3 each)); rows: contact 4-cones (m), the
    4-cones (tan(alpha) t, p_i) (m), the 3-cones (t, x_i) (m), the 3-cone (tan(alpha), w), the soft
    linear pairs.  Returns A, b, cones, index of t, and a strictly feasible start."""
    N, m = len(c), D.m
    n = 6 + 5 * m
    ix = lambda i: 6 + 2 * i  # noqa: E731
    ip = lambda i: 6 + 2 * m + 3 * i  # noqa: E731
    ra = np.tan(alpha)
    B = st.tangent_basis(c)  # (N, 3, 2)
    dcoef = np.zeros((N, m, 3, n))
    dcoef[..., 0:3] = np.eye(3)
    dcoef[..., 3:5] = -_skew(D.R0)[None] @ B[:, None]  # (Bw) x R0 = -R0 x (Bw)
    co, ct = st._cross(c[:, None, :], D.o[None]), st._cross(c[:, None, :], D.t[None])
    for i in range(m):
        dcoef[:, i, :, ix(i)] = co[:, i]
        dcoef[:, i, :, ix(i) + 1] = ct[:, i]
        dcoef[:, i, :, ip(i):ip(i) + 3] = np.eye(3)
    d0 = st._cross(c[:, None, :], D.R0[None])
    scoef = np.zeros((N, m, n))
    scoef[..., 3:5] = np.einsum("nkj,mk->nmj", B, D.n)
    s0 = c @ D.n.T
    cA, cb, lA, lb = _contact_rows(D, dcoef, d0, scoef, s0)
    pA = np.zeros((N, m, 4, n))
    xA = np.zeros((N, m, 3, n))
    for i in range(m):
        pA[:, i, 0, 5] = ra
        pA[:, i, 1:, ip(i):ip(i) + 3] = np.eye(3)
        xA[:, i, 0, 5] = 1.0
        xA[:, i, 1:, ix(i):ix(i) + 2] = np.eye(2)
    wA = np.zeros((N, 1, 3, n))
    wA[:, 0, 1:, 3:5] = np.eye(2)
    wb = np.zeros((N, 1, 3))
    wb[:, 0, 0] = ra
    nl = lA.shape[1]
    A = np.concatenate([cA.reshape(N, -1, n), pA.reshape(N, -1, n), xA.reshape(N, -1, n), wA.reshape(N, -1, n), lA], 1)
    b = np.concatenate([cb.reshape(N, -1), np.zeros((N, 4 * m)), np.zeros((N, 3 * m)), wb.reshape(N, -1), lb], 1)
    cones = _Cones(soc=((0, 2 * m, 4), (8 * m, m + 1, 3)), lin=(11 * m + 3, nl))
    # start: eps = 0, w = 0, x = 0, p_i = pi_i n_i lifts contact i inside its cone, t = 2 max pi / tan(alpha)
    need = np.sqrt((cb[..., 1:] ** 2).sum(-1)) - cb[..., 0]
    if nl:  # p_i = pi n_i also lifts d_n -+ mu_s d_s
        sl = np.flatnonzero(D.spin_lin)
        k = len(sl)
        need[:, sl] = np.maximum(need[:, sl], np.maximum(-lb[:, :k], -lb[:, k:]))
    pi_ = np.maximum(need, 0.0) + 0.5
    z0 = np.zeros((N, n))
    for i in range(m):
        z0[:, ip(i):ip(i) + 3] = pi_[:, i, None] * D.n[i]
    z0[:, 5] = 2.0 * pi_.max(1) / ra + 1e-3
    tau0 = np.maximum(z0[:, 5], 1e-3) / cones.nu
    if warm is not None:  # a point of v(c) with every zeta_i >= 0: w = 0 and p_i = pi n_i, pi = tan(alpha) t / 2
        e_w, x_w, ok = warm
        t_w = 1.1 * np.hypot(x_w[..., 0], x_w[..., 1]).max(1) + 1e-9
        lift = 0.5 * ra * t_w
        z0[ok] = 0.0
        z0[ok, 0:3] = e_w[ok]
        z0[ok, 5] = t_w[ok]
        for i in range(m):
            z0[ok, ix(i):ix(i) + 2] = x_w[ok, i]
            z0[ok, ip(i):ip(i) + 3] = lift[ok, None] * D.n[i]
        tau0[ok] = warm_tau * lift[ok]
    return A, b, cones, 5, z0, tau0


def _rotation_rows(D: st.StructuralData, c: np.ndarray, n: int):
    """The sliding velocity and spin at every contact for the rotation directions ``c`` (N, 3), affine in
    z = (eps (3), theta, x_1..x_m): delta_i = eps + c x (R0_i + X_i x_i) = dcoef_i z + d0_i and
    d_s = c.n_i = scoef_i z + s0_i (no z term)."""
    N, m = len(c), D.m
    dcoef = np.zeros((N, m, 3, n))
    dcoef[..., 0:3] = np.eye(3)
    co, ct = st._cross(c[:, None, :], D.o[None]), st._cross(c[:, None, :], D.t[None])
    for i in range(m):
        dcoef[:, i, :, 4 + 2 * i] = co[:, i]
        dcoef[:, i, :, 5 + 2 * i] = ct[:, i]
    return dcoef, st._cross(c[:, None, :], D.R0[None]), np.zeros((N, m, n)), c @ D.n.T


def _lipschitz_problem(D: st.StructuralData, c: np.ndarray, alpha: np.ndarray, warm=None):
    """The Lipschitz relaxation (module docstring): z = (eps (3), t, x_1..x_m); rows: contact 4-cones
    with d_n raised by K beta (|R0_i| + t) + K^s beta, the 3-cones (t, x_i), the soft linear pairs raised
    by beta (|R0_i| + t) + mu_s beta."""
    N, m = len(c), D.m
    n = 4 + 2 * m
    beta = 2 * np.sin(alpha / 2)
    dcoef, d0, scoef, s0 = _rotation_rows(D, c, n)
    R = np.linalg.norm(D.R0, axis=1)
    K = np.sqrt(1 + D.mu**2)
    head_coef = np.zeros((N, m, n))
    head_coef[..., 3] = beta[:, None] * K[None]
    head0 = beta[:, None] * (K * R + D.soc_mu_s)[None]
    lin_coef = np.zeros((N, m, n))
    lin_coef[..., 3] = beta[:, None]
    lin0 = beta[:, None] * (R + D.lin_mu_s)[None]
    cA, cb, lA, lb = _contact_rows(D, dcoef, d0, scoef, s0, head_coef, head0, lin_coef, lin0)
    xA = np.zeros((N, m, 3, n))
    for i in range(m):
        xA[:, i, 0, 3] = 1.0
        xA[:, i, 1:, 4 + 2 * i:6 + 2 * i] = np.eye(2)
    nl = lA.shape[1]
    A = np.concatenate([cA.reshape(N, -1, n), xA.reshape(N, -1, n), lA], 1)
    b = np.concatenate([cb.reshape(N, -1), np.zeros((N, 3 * m)), lb], 1)
    cones = _Cones(soc=((0, m, 4), (4 * m, m, 3)), lin=(7 * m, nl))
    # start: eps = 0, x = 0 and t large enough for every raised cone and linear row
    slope = beta[:, None] * K[None]
    need = np.sqrt((cb[..., 1:] ** 2).sum(-1)) - cb[..., 0]
    t_c = np.maximum(need, 0.0) / slope
    t0 = t_c.max(1)
    if nl:
        k = nl // 2
        t_l = np.maximum(-lb[:, :k], -lb[:, k:]) / beta[:, None]
        t0 = np.maximum(t0, t_l.max(1))
    z0 = np.zeros((N, n))
    z0[:, 3] = 2.0 * t0 + 1.0
    tau0 = np.maximum(z0[:, 3], 1e-3) / cones.nu
    if warm is not None:  # a point of v(c) with every zeta_i >= 0 (the raised cones are then strictly met)
        e_w, x_w, ok = warm
        t_w = 1.1 * np.hypot(x_w[..., 0], x_w[..., 1]).max(1) + 1e-9
        z0[ok, 0:3] = e_w[ok]
        z0[ok, 3] = t_w[ok]
        z0[ok, 4:] = x_w[ok].reshape(ok.sum(), -1)
        tau0[ok] = warm_tau * beta[ok] * t_w[ok]
    return A, b, cones, 3, z0, tau0


def _exact_rows(D: st.StructuralData, c: np.ndarray, phase1: bool, T: float):
    """v(c) itself (unit c (N, 3)) as A z + b in K, z = (eps (3), theta, x_1..x_m).  Phase 2: theta = t, the
    objective; rows: contact 4-cones, (t, x_i), soft linear pairs.  Phase 1: theta = sigma raises every
    d_n (min sigma: sigma < 0 is a strictly feasible point) and the 3-cones are (T, x_i)."""
    N, m = len(c), D.m
    n = 4 + 2 * m
    dcoef, d0, scoef, s0 = _rotation_rows(D, c, n)
    hc = np.zeros((N, m, n))
    hc[..., 3] = 1.0 if phase1 else 0.0
    h0 = np.zeros((N, m))
    cA, cb, lA, lb = _contact_rows(D, dcoef, d0, scoef, s0, hc, h0, hc, h0)
    xA = np.zeros((N, m, 3, n))
    xb = np.zeros((N, m, 3))
    for i in range(m):
        if phase1:
            xb[:, i, 0] = T
        else:
            xA[:, i, 0, 3] = 1.0
        xA[:, i, 1:, 4 + 2 * i:6 + 2 * i] = np.eye(2)
    nl = lA.shape[1]
    A = np.concatenate([cA.reshape(N, -1, n), xA.reshape(N, -1, n), lA], 1)
    b = np.concatenate([cb.reshape(N, -1), xb.reshape(N, -1), lb], 1)
    return A, b, _Cones(soc=((0, m, 4), (4 * m, m, 3)), lin=(7 * m, nl)), cb, lb


def exact_v(D: st.StructuralData, c: np.ndarray, cap: float, *, gap_tol: float | np.ndarray = 1e-9,
            max_iter: int = 300):
    """v at unit directions ``c`` (N, 3) below the scaled ``cap``, by the barrier of this module (phase 1
    from eps = 0, x = 0, then phase 2 from its strictly feasible point).  Returns ``(t, lower, eps, x)``:
    ``t`` the attained value of a strictly feasible point ``(eps, x)`` (``inf`` where phase 1 found none),
    ``lower`` a certified lower bound of v (``cap`` where phase 1 certified that no point with
    ``|x_i| <= cap`` has every zeta_i > 0)."""
    N, m = len(c), D.m
    A, b, cones, cb, lb = _exact_rows(D, c, True, cap)
    need = np.sqrt((cb[..., 1:] ** 2).sum(-1)) - cb[..., 0]
    if lb.shape[1]:
        k = lb.shape[1] // 2
        need = np.concatenate([need, np.maximum(-lb[:, :k], -lb[:, k:])], axis=1)
    z0 = np.zeros((N, 4 + 2 * m))
    z0[:, 3] = need.max(1) + 1.0
    tau0 = np.full(N, 1.0 / cones.nu)
    # stop as soon as sigma < 0 (strictly feasible) or certified sigma* >= 0 (no interior point)
    p1 = _barrier_solve(A, b, cones, 3, z0, tau0, np.full(N, -np.inf), np.zeros(N), np.full(N, -1e-9), max_iter=max_iter)
    ok = p1.primal < 0
    t_out, lo_out = np.full(N, np.inf), np.where(ok, -np.inf, np.where(p1.lower >= 0, cap, -np.inf))
    e_out, x_out = np.zeros((N, 3)), np.zeros((N, m, 2))
    idx = np.flatnonzero(ok)
    if idx.size:
        A2, b2, cones2, _, _ = _exact_rows(D, c[idx], False, cap)
        z = p1.z[idx].copy()
        xs = z[:, 4:].reshape(len(idx), m, 2)
        z[:, 3] = np.hypot(xs[..., 0], xs[..., 1]).max(1) - p1.primal[idx] + 1e-12
        tau2 = np.maximum(-p1.primal[idx], 1e-12) / cones2.nu
        g = np.broadcast_to(np.asarray(gap_tol, dtype=float), (N,))[idx].copy()
        p2 = _barrier_solve(A2, b2, cones2, 3, z, tau2, g, np.full(len(idx), np.inf), np.full(len(idx), -np.inf),
                            max_iter=max_iter)
        e_out[idx] = p2.z[:, 0:3]
        x_out[idx] = p2.z[:, 4:].reshape(len(idx), m, 2)
        t_out[idx] = np.hypot(x_out[idx, :, 0], x_out[idx, :, 1]).max(1)
        lo_out[idx] = p2.lower
    return t_out, lo_out, e_out, x_out


warm_tau = 0.05
_RELAXATIONS = {"shared": _shared_problem, "lipschitz": _lipschitz_problem}


def cap_lower_bound(D: st.StructuralData, c: np.ndarray, alpha: np.ndarray, *, relaxation: str = "shared",
                    gap_tol: float | np.ndarray = 1e-7, stop_at: float | np.ndarray = np.inf,
                    split_below: float | np.ndarray = -np.inf, max_iter: int = 300, warm=None) -> _SocpOut:
    """Certified lower bounds (scaled units) of v over the caps of unit centres ``c`` (N, 3) and angular
    radii ``alpha`` (N,) (``0 < alpha < pi/2``), one relaxed SOCP each (module docstring), solved until
    its own duality gap is below ``gap_tol`` (absolute, scaled), its bound reaches ``stop_at`` or its
    attained relaxed value falls below ``split_below``.  ``warm = (eps (N, 3), x (N, m, 2), ok (N,))``:
    points of v(c) (scaled, at the unit centres) with every zeta_i >= 0 where ``ok``, to start from.
    ``lower`` is ``-inf`` where no certificate was found within ``max_iter`` Newton steps."""
    c = np.asarray(c, dtype=float)
    c = c / np.linalg.norm(c, axis=1, keepdims=True)
    alpha = np.broadcast_to(np.asarray(alpha, dtype=float), (len(c),))
    N = len(c)
    if N == 0:
        return _SocpOut(np.zeros(0), np.zeros(0), np.zeros((0, 0)), 0)
    A, b, cones, it, z0, tau0 = _RELAXATIONS[relaxation](D, c, alpha, warm)
    gap = np.broadcast_to(np.asarray(gap_tol, dtype=float), (N,)).copy()
    stop = np.broadcast_to(np.asarray(stop_at, dtype=float), (N,)).copy()
    split = np.broadcast_to(np.asarray(split_below, dtype=float), (N,)).copy()
    return _barrier_solve(A, b, cones, it, z0, tau0, gap, stop, split, max_iter=max_iter)


# ----------------------------------------------------------------------------- upper bounds


def zeta_scaled(D: st.StructuralData, eps: np.ndarray, phi: np.ndarray, x: np.ndarray) -> np.ndarray:
    """zeta_i (N, m) of the four models at motions (eps (N, 3) at the centroid, phi (N, 3)) and in-face
    offsets x (N, m, 2), all in the scaled frame of :mod:`_rho_s_structural`."""
    r = D.R0[None] + x[..., 0:1] * D.o[None] + x[..., 1:2] * D.t[None]
    delta = eps[:, None, :] + st._cross(phi[:, None, :], r)
    dn = np.einsum("nmk,mk->nm", delta, D.n)
    do = np.einsum("nmk,mk->nm", delta, D.o)
    dt = np.einsum("nmk,mk->nm", delta, D.t)
    ds = phi @ D.n.T
    z = dn - np.sqrt(D.mu**2 * (do * do + dt * dt) + (D.soc_mu_s * ds) ** 2)
    return np.where(D.spin_lin, np.minimum(z, dn - D.lin_mu_s * np.abs(ds)), z)


def axis_v(D: st.StructuralData, phi: np.ndarray, S: np.ndarray, cap: float, *, gap_tol: float = 1e-9,
           max_iter: int = 300, stop_at: float = np.inf):
    r"""v at unit directions ``phi`` (N, 3) restricted to motions that keep the contacts ``S`` (bool (m,),
    hard contacts) exactly on the rotation axis, :math:`\delta_i = 0` (so :math:`\zeta_i = 0`).

    Such a motion is a pure rotation about an axis parallel to ``phi``: :math:`\varepsilon = Bq` (``B`` a
    basis of the plane orthogonal to ``phi``), and for :math:`i\in S` the offset solving
    :math:`\varepsilon + \varphi\times(R_{0i} + X_i) = 0` is :math:`x_i = -M_i^{-1}(q + B^T(\varphi\times R_{0i}))`,
    :math:`M_i = B^T[\varphi\times o_i, \varphi\times t_i]` (``det = phi.n_i``): affine in ``q``.  What is
    left is an SOCP in ``(q, t, x_j)``, ``j`` not in ``S``, which has an interior where the full problem
    has none (the degenerate directions of :mod:`_rho_s_structural`); solved by phase 1 and 2 as in
    :func:`exact_v`.  Phase 2 stops early where its lower bound reaches ``stop_at`` (scaled).  Returns
    ``(t, eps, x)``: attained values (``inf`` where phase 1 found no point)."""
    import dataclasses

    N, m = len(phi), D.m
    S = np.asarray(S, dtype=bool)
    F = np.flatnonzero(~S)
    Si = np.flatnonzero(S)
    f = len(F)
    n = 3 + 2 * f
    B = st.tangent_basis(phi)
    po, pt = st._cross(phi[:, None, :], D.o[None]), st._cross(phi[:, None, :], D.t[None])
    M = np.stack([np.einsum("nkj,nmk->nmj", B, po), np.einsum("nkj,nmk->nmj", B, pt)], axis=-1)[:, Si]  # (N, s, 2, 2)
    det = M[..., 0, 0] * M[..., 1, 1] - M[..., 0, 1] * M[..., 1, 0]
    good = (np.abs(det) > 1e-6).all(1) if len(Si) else np.ones(N, dtype=bool)
    M = np.where(good[:, None, None, None], M, np.eye(2))
    G = -np.linalg.inv(M)  # x_i = G (q + B^T (phi x R0_i))
    h = np.einsum("nsij,nsj->nsi", G, np.einsum("nkj,nsk->nsj", B, st._cross(phi[:, None, :], D.R0[Si][None])))
    Dsub = dataclasses.replace(D, n=D.n[F], o=D.o[F], t=D.t[F], R0=D.R0[F], mu=D.mu[F], soc_mu_s=D.soc_mu_s[F],
                               lin_mu_s=D.lin_mu_s[F], spin_lin=D.spin_lin[F], rays=None)

    def rows(phase1):
        dcoef = np.zeros((N, f, 3, n))
        dcoef[..., 0:2] = B[:, None]
        for k in range(f):
            dcoef[:, k, :, 3 + 2 * k] = po[:, F[k]]
            dcoef[:, k, :, 4 + 2 * k] = pt[:, F[k]]
        d0 = st._cross(phi[:, None, :], D.R0[F][None])
        scoef = np.zeros((N, f, n))
        s0 = phi @ D.n[F].T
        hc = np.zeros((N, f, n))
        hc[..., 2] = 1.0 if phase1 else 0.0
        cA, cb, lA, lb = _contact_rows(Dsub, dcoef, d0, scoef, s0, hc, np.zeros((N, f)), hc, np.zeros((N, f)))
        xA = np.zeros((N, f + len(Si), 3, n))
        xb = np.zeros((N, f + len(Si), 3))
        for k in range(f):
            xA[:, k, 1:, 3 + 2 * k:5 + 2 * k] = np.eye(2)
        for k in range(len(Si)):
            xA[:, f + k, 1:, 0:2] = G[:, k]
            xb[:, f + k, 1:] = h[:, k]
        if phase1:
            xb[:, :, 0] = cap
            xA[:, f:, 0, 2] = 1.0  # the axis contacts' radius T + sigma
        else:
            xA[:, :, 0, 2] = 1.0
        A = np.concatenate([cA.reshape(N, -1, n), xA.reshape(N, -1, n), lA], 1)
        b = np.concatenate([cb.reshape(N, -1), xb.reshape(N, -1), lb], 1)
        return A, b, _Cones(soc=((0, f, 4), (4 * f, f + len(Si), 3)), lin=(7 * f + 3 * len(Si), lA.shape[1])), cb, lb

    A, b, cones, cb, lb = rows(True)
    need = np.sqrt((cb[..., 1:] ** 2).sum(-1)) - cb[..., 0]
    need = np.concatenate([need, np.linalg.norm(h, axis=-1) - cap], axis=1)
    if lb.shape[1]:
        k = lb.shape[1] // 2
        need = np.concatenate([need, np.maximum(-lb[:, :k], -lb[:, k:])], axis=1)
    z0 = np.zeros((N, n))
    z0[:, 2] = need.max(1) + 1.0
    p1 = _barrier_solve(A, b, cones, 2, z0, np.full(N, 1.0 / cones.nu), np.full(N, -np.inf), np.zeros(N),
                        np.full(N, -1e-9), max_iter=max_iter)
    ok = good & (p1.primal < 0)
    t_out, e_out, x_out = np.full(N, np.inf), np.zeros((N, 3)), np.zeros((N, m, 2))
    idx = np.flatnonzero(ok)
    if idx.size == 0:
        return t_out, e_out, x_out
    A2, b2, cones2, _, _ = rows(False)
    z = p1.z[idx].copy()
    xf = z[:, 3:].reshape(len(idx), f, 2)
    xs = np.einsum("nsij,nj->nsi", G[idx], z[:, 0:2]) + h[idx]
    rad = np.concatenate([np.hypot(xf[..., 0], xf[..., 1]), np.hypot(xs[..., 0], xs[..., 1])], axis=1).max(1)
    z[:, 2] = rad - p1.primal[idx] + 1e-12
    p2 = _barrier_solve(A2[idx], b2[idx], cones2, 2, z, np.maximum(-p1.primal[idx], 1e-12) / cones2.nu,
                        np.full(len(idx), gap_tol), np.full(len(idx), stop_at), np.full(len(idx), -np.inf),
                        max_iter=max_iter)
    q = p2.z[:, 0:2]
    e_out[idx] = np.einsum("nkj,nj->nk", B[idx], q)
    x_out[idx[:, None], F[None, :]] = p2.z[:, 3:].reshape(len(idx), f, 2)
    x_out[idx[:, None], Si[None, :]] = np.einsum("nsij,nj->nsi", G[idx], q) + h[idx]
    t_out[idx] = np.hypot(x_out[idx, :, 0], x_out[idx, :, 1]).max(1)
    return t_out, e_out, x_out


def _attained(D: st.StructuralData, phi: np.ndarray, cap: float, tau_min: float):
    """v at the unit directions phi (K, 3) by the structural solver, kept where its point has every
    zeta_i >= 0 (the value is then max_i |x_i|, attained); inf elsewhere.  Returns (value, sol)."""
    sol = st.solve_v(D, phi, cap, tau_min=tau_min)
    fin = np.isfinite(sol.v)
    val = np.full(len(phi), np.inf)
    if fin.any():
        z = zeta_scaled(D, sol.eps[fin], sol.phi[fin], sol.x[fin])
        ok = (z >= 0).all(1)
        t = np.hypot(sol.x[fin, :, 0], sol.x[fin, :, 1]).max(1)
        val[np.flatnonzero(fin)[ok]] = t[ok]
    return val, sol


# ----------------------------------------------------------------------------- branch and bound


@dataclass(frozen=True, eq=False)
class BoundResult:
    """Certified bracket ``lower <= min_{S^2} v <= upper`` (original units) of :func:`certify`.

    ``phi, eps, x`` attain ``upper`` (unit rotation direction; translation at the original frame origin;
    in-face offsets (m, 2)); ``upper`` is ``inf`` (and ``phi`` None) when no direction was found feasible
    below the cap, and then ``lower >= cap`` when converged.  ``solves``: SOCPs solved (upper and lower);
    ``levels``: deepest subdivision level reached (0 = the icosahedron); ``batches``: B&B iterations;
    ``active``: caps still open at the end."""

    lower: float
    upper: float
    phi: np.ndarray | None
    eps: np.ndarray | None
    x: np.ndarray | None
    solves: int
    levels: int
    converged: bool
    batches: int = 0
    active: int = 0
    newton_iterations: int = 0

    @property
    def gap(self) -> float:
        return self.upper - self.lower


def certify(D: st.StructuralData, cap: float, *, rtol: float = 1e-3, max_solves: int = 200_000, batch: int = 64,
            seeds: np.ndarray | None = None, relaxation: str = "shared", max_level: int = 30,
            early_stop: bool = False, use_warm: bool = True, tighten_rounds: int = 4, axis_points: bool = True,
            apex_tol: float = 1e-3, axis_ztol: float = 1e-12, stop_when_attained: bool = False) -> BoundResult:
    """A certified bracket of min over unit ``phi`` of v(phi) below the scaled cap ``cap`` (module docstring).

    ``seeds`` (K, 3): extra directions whose ``v`` starts the upper bound (e.g. the structural search's
    answer).  Stops when ``upper - lower <= rtol * upper`` or after ``max_solves`` SOCPs (cap bounds, v at
    centres and axis solves all count).  ``relaxation``: ``"shared"`` or ``"lipschitz"`` (module
    docstring); ``early_stop``: stop a cap's bound once its attained relaxed value is below
    ``(1 - rtol) U`` (it must be split anyway; faster, but such caps keep their parent's bound and give no
    axis points -- off by default, it left grasp 17 open); ``use_warm``: start the cap bound from the
    point of v(c); ``axis_points``, ``apex_tol``, ``axis_ztol``: the degenerate upper bounds;
    ``tighten_rounds``: re-solves of the lowest open caps when the budget runs out;
    ``stop_when_attained``: stop at the first attained value below the cap (``converged`` is then
    False): the question is only whether ``v < cap`` somewhere (a consistent motion within the radius
    ``cap``, see :func:`graspkit.robustness.zeta_star`'s ``certify``), and every cap pruned (``lower >=
    cap``) answers no."""
    tris = icosahedron()
    c, al = triangle_caps(tris)
    lb = np.full(len(c), -np.inf)
    depth = np.zeros(len(c), dtype=int)
    U = np.inf
    best = None  # (phi, eps, x) attaining U (scaled, centroid frame)
    solves = 0
    newton = 0
    floor = np.inf
    batches = 0
    max_depth = 0
    tau_up = lambda u: max(1e-13, 1e-3 * rtol * (u if np.isfinite(u) else cap) / D.nu)  # noqa: E731

    last = [None]

    def take_upper(phi):
        nonlocal U, best, solves, newton
        if len(phi) == 0:
            return
        val, sol = _attained(D, phi, cap, tau_up(U))
        last[0] = (sol.eps, sol.x, np.isfinite(val))
        solves += len(phi)
        newton += sol.iterations
        j = int(np.argmin(val))
        if val[j] < U:
            U = float(val[j])
            best = (sol.phi[j].copy(), sol.eps[j].copy(), sol.x[j].copy())

    hard = (D.mu > 0) & (D.soc_mu_s == 0) & ~D.spin_lin

    def take_axis(cc, rows):
        """Upper bounds from motions keeping contacts exactly on the rotation axis (degenerate directions
        where v(c) has no strictly feasible point): the hard contacts whose relaxed delta_i vanishes."""
        nonlocal U, best, solves
        mu = np.where(D.mu > 0, D.mu, 1.0)
        dnorm = np.sqrt(rows[..., 0] ** 2 + (rows[..., 1] ** 2 + rows[..., 2] ** 2) / mu**2)
        S = (dnorm < apex_tol) & hard
        has = S.any(1)
        if not has.any():
            return
        pats, inv = np.unique(S[has], axis=0, return_inverse=True)
        sel = np.flatnonzero(has)
        for k, pat in enumerate(pats):
            j = sel[inv.ravel() == k]
            t, e, x = axis_v(D, cc[j], pat, cap)
            solves += len(j)
            fin = np.isfinite(t)
            if not fin.any():
                continue
            z = zeta_scaled(D, e[fin], cc[j][fin], x[fin])
            ok = z.min(1) >= -axis_ztol
            if ok.any():
                jj = np.flatnonzero(fin)[ok]
                b = jj[np.argmin(t[jj])]
                if t[b] < U:
                    U = float(t[b])
                    best = (cc[j][b].copy(), e[b].copy(), x[b].copy())

    if seeds is not None and len(seeds):
        take_upper(np.asarray(seeds, dtype=float).reshape(-1, 3))

    def evaluate(tr, c, al, lb_parent, dep):
        """Screen, upper bounds and relaxed lower bounds of new caps; returns the survivors."""
        nonlocal solves, newton, floor
        lbs = np.maximum(lb_parent, cap_screen(D, c, 2 * np.sin(al / 2)))
        keep = _prune(lbs)
        ik = np.flatnonzero(keep)
        take_upper(c[ik])
        w_e, w_x, w_ok = np.zeros((len(c), 3)), np.zeros((len(c), D.m, 2)), np.zeros(len(c), dtype=bool)
        if ik.size:
            w_e[ik], w_x[ik], w_ok[ik] = last[0]
        keep &= lbs < thr()
        idx = np.flatnonzero(keep)
        if idx.size:
            out = cap_lower_bound(D, c[idx], al[idx], relaxation=relaxation,
                                  gap_tol=0.1 * rtol * (U if np.isfinite(U) else cap), stop_at=thr(),
                                  split_below=np.where(w_ok[idx] | ~axis_points, U * (1 - rtol), -np.inf)
                                  if early_stop else -np.inf,
                                  warm=(w_e[idx], w_x[idx], w_ok[idx] & use_warm))
            solves += idx.size
            newton += out.iterations
            lbs[idx] = np.maximum(lbs[idx], out.lower)
            if axis_points:
                take_axis(c[idx], out.s[:, : 4 * D.m].reshape(len(idx), D.m, 4))
        keep = lbs < thr()
        floor = min(floor, float(lbs[~keep].min()) if (~keep).any() else np.inf)
        return tr[keep], c[keep], al[keep], lbs[keep], dep[keep]

    def thr():
        return U * (1 - 0.5 * rtol) if np.isfinite(U) else cap

    def _prune(lbs):
        return lbs < thr()

    tris, c, al, lb, depth = evaluate(tris, c, al, lb, depth)
    converged = False
    while True:
        # caps pruned earlier against a larger U stay pruned (their bound is >= that threshold >= now)
        lower = min(float(lb.min()) if len(lb) else np.inf, floor)
        if stop_when_attained and np.isfinite(U):
            break
        if np.isfinite(U) and U - lower <= rtol * U:
            converged = True
            break
        if len(lb) == 0:
            converged = True  # every cap pruned: v > cap everywhere (U = inf) or the bracket closed
            break
        if solves >= max_solves or depth.min() >= max_level:
            break
        batches += 1
        order = np.argsort(lb, kind="stable")
        pick, rest = order[:batch], order[batch:]
        kids = split_triangles(tris[pick])
        kc, ka = triangle_caps(kids)
        klb = np.repeat(lb[pick], 4)
        kdep = np.repeat(depth[pick] + 1, 4)
        max_depth = max(max_depth, int(kdep.max()))
        # survivors among the old caps (U may have dropped)
        tris, c, al, lb, depth = tris[rest], c[rest], al[rest], lb[rest], depth[rest]
        keep = lb < thr()
        if (~keep).any():
            floor = min(floor, float(lb[~keep].min()))
        tris, c, al, lb, depth = tris[keep], c[keep], al[keep], lb[keep], depth[keep]
        nt, nc, na, nl, nd = evaluate(kids, kc, ka, klb, kdep)
        tris, c, al = np.concatenate([tris, nt]), np.concatenate([c, nc]), np.concatenate([al, na])
        lb, depth = np.concatenate([lb, nl]), np.concatenate([depth, nd])
    if not converged and len(lb) and not (stop_when_attained and np.isfinite(U)):
        # the budget ran out: the smallest bounds may be inherited or from solves stopped early (they
        # were to be split); solve the relaxations of the lowest caps to their gap for an honest bracket
        for _ in range(tighten_rounds):
            o = np.argsort(lb, kind="stable")[: 2 * batch]
            out = cap_lower_bound(D, c[o], al[o], relaxation=relaxation, gap_tol=0.1 * rtol * (U if np.isfinite(U) else cap))
            solves += len(o)
            new = np.maximum(lb[o], out.lower)
            if not (new > lb[o]).any():
                break
            lb[o] = new
    lower = min(float(lb.min()) if len(lb) else np.inf, floor)
    L = D.L
    if best is None:
        return BoundResult(lower * L, np.inf, None, None, None, solves, max_depth, converged, batches, len(lb), newton)
    phi, eps, x = best
    eps = eps * L - st._cross(phi, D.c)
    return BoundResult(min(lower, np.inf) * L, U * L, phi, eps, x * L, solves, max_depth, converged, batches,
                       len(lb), newton)
