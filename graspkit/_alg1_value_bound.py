r"""A certified upper bound of a positive :math:`\zeta^*(\rho, \kappa)` on planar faces (paper 003, eq. 40):
branch and bound over the rotation directions (:func:`graspkit.robustness.zeta_star` with ``certify``).

Algorithm 1's value is attained (a lower bound of the maximum); this module bounds the maximum from above
where it is positive, so that ``zeta*`` is bracketed to a relative tolerance.

The structure (fixed rotation direction)
    Write a unit motion :math:`u = (\varepsilon, \varphi)` with :math:`\varphi = s\hat\varphi`, ``s >= 0``,
    and a contact point :math:`r_i = r_{0i} + X_i`, :math:`X_i = x_{i1}o_i + x_{i2}t_i`,
    :math:`\|x_i\| \le \rho` (the region for :math:`\rho \le \rho^U`).  The velocity
    :math:`\varepsilon + s\hat\varphi\times r_{0i} + \hat\varphi\times(sX_i)` is linear in
    :math:`(\varepsilon, s, x'_i = s x_i)`, the disc is the cone :math:`\|x'_i\| \le s\rho`, and each
    :math:`\zeta_i` (eq. 14; hard and soft contacts as second-order cones) is concave and positively
    homogeneous in them.  So for a fixed :math:`\hat\varphi` eq. (40) over the ball
    :math:`\|\varepsilon\|^2 + s^2 \le 1` is a second-order-cone program, exact where its value is positive
    (the maximum is then on the sphere), and :math:`\zeta^* = \max_{\hat\varphi\in S^2}` of it
    (``graspkit.testing.reference_fixed_rotation_zeta`` solves it with clarabel).

Upper bound over a cap (the shared relaxation of :mod:`graspkit._rho_s_bound`, for eq. 40)
    A cap ``C`` (centre ``c``, angular radius :math:`\alpha < \pi/2`) is written in its gnomonic chart: a
    rotation with direction in ``C`` is :math:`\varphi = s c + BW` with ``B`` an orthonormal basis of
    :math:`c^\perp` and :math:`\|W\| \le s\tan\alpha`, and :math:`\|\varphi\|^2 = s^2 + \|W\|^2`.  Then

    .. math:: \delta_i = \varepsilon + s\,c\times r_{0i} + (BW)\times r_{0i} + c\times X'_i + p_i,\qquad
              p_i = (BW)\times X_i,\quad \|p_i\| \le \tan\alpha\, s\,\rho,

    and the spin :math:`\varphi^Tn_i = s\,c^Tn_i + (B^Tn_i)^TW`.  Replacing the bilinear :math:`p_i` by free
    vectors in their balls gives one second-order-cone program per cap in
    :math:`z = (\varepsilon, s, W, x'_1..x'_m, p_1..p_m, q)`:

    .. math:: \min\ q\ \ \text{s.t.}\ \ \zeta_i(\delta_i, d_{s,i}) + q \ge 0,\ \|x'_i\| \le s\rho,\
              \|p_i\| \le \tan\alpha\,s\rho,\ \|W\| \le s\tan\alpha,\ \|(\varepsilon, s, W)\| \le 1,

    and :math:`-q^*` bounds :math:`\max(0, \zeta^*)` over every motion whose rotation direction lies in ``C``
    (every such unit motion and its worst placement map to a feasible point with :math:`q = -\min_i\zeta_i`;
    pure translations, ``s = 0``, belong to every cap).  The bound is certified by the dual point of the
    barrier's Newton equations (:func:`graspkit._rho_s_bound._barrier_solve`: rigorous up to its stated
    rounding allowance).  Its primal point is a motion :math:`(\varepsilon, sc + BW)` whose exact value
    (the inner maxima of :func:`graspkit.robustness._margins`) is attained: a lower bound.

The search (:func:`value_bracket`)
    Best first in batches over the icosahedron's spherical triangles split 4 ways (their circumscribed caps,
    :func:`graspkit._rho_s_bound.triangle_caps`): a cap is pruned once its bound is at most
    ``lower + rtol * lower``; it stops when every cap is pruned (``converged``) or after ``max_solves``
    programs.  ``upper`` is the largest bound of the caps left and pruned (and at least ``lower``).  Nothing
    is random.  Measured (``bench/bench_alg1_value_bound.py``): the wedge of Example 1 at rho = 4 to
    ``rtol = 1e-6`` in about 1,500 programs.  Where the value is small against the relaxation's loss
    (:math:`\tan\alpha\, s\rho` per contact) near a plateau of value 0 (seeded grasp 104 at 1.5: 1.36e-3)
    the bound needs tiny caps over the whole plateau and the budget ends first: ``converged = False``.

Negative and zero values are not bounded here: the relaxation's value is never below 0 (``u = 0``), and the
verdict there is proven by a lower bound of :math:`\rho^s` instead (:mod:`graspkit._alg1_certificate`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _rho_s_bound as bd
from . import _rho_s_structural as st

__all__ = ["ValueBracket", "cap_problem", "cap_upper_bounds", "value_bracket"]


def cap_problem(r0, n, o, t, code, mu, mu_s, rho: float, c: np.ndarray, alpha: np.ndarray):
    """The relaxation of the caps (centres ``c`` (N, 3), angular radii ``alpha`` (N,)) as ``A z + b`` in K
    (module docstring), in the grasp's own frame and units (contact data as in ``graspkit.robustness._Problem``:
    ``code`` 0 frictionless, 1 hard, 2 soft elliptic, 3 soft linear).  Returns A (N, M, nz), b (N, M), the
    cones, the index of ``q``, a strictly feasible start and the starting weight."""
    N, m = len(c), len(r0)
    nz = 6 + 5 * m + 1
    iq = nz - 1
    ix = 6 + 2 * np.arange(m)
    ip = 6 + 2 * m + 3 * np.arange(m)
    ta = np.tan(alpha)
    B = st.tangent_basis(c)  # (N, 3, 2)
    mu_c = np.where(code == 0, 0.0, mu)
    ms_soc = np.where(code == 2, mu_s, 0.0)
    # delta_i = dcoef_i z (N, m, 3, nz)
    dcoef = np.zeros((N, m, 3, nz))
    dcoef[..., 0:3] = np.eye(3)
    dcoef[..., 3] = st._cross(c[:, None, :], r0[None])
    dcoef[..., 4:6] = -bd._skew(r0)[None] @ B[:, None]  # (BW) x r0 = -r0 x (BW)
    co, ct = st._cross(c[:, None, :], o[None]), st._cross(c[:, None, :], t[None])
    for i in range(m):
        dcoef[:, i, :, ix[i]] = co[:, i]
        dcoef[:, i, :, ix[i] + 1] = ct[:, i]
        dcoef[:, i, :, ip[i]:ip[i] + 3] = np.eye(3)
    An = np.einsum("nmkj,mk->nmj", dcoef, n)
    Ao = np.einsum("nmkj,mk->nmj", dcoef, o)
    At = np.einsum("nmkj,mk->nmj", dcoef, t)
    As = np.zeros((N, m, nz))  # the spin s c.n_i + (B^T n_i).W
    As[..., 3] = c @ n.T
    As[..., 4:6] = np.einsum("nkj,mk->nmj", B, n)
    head = An.copy()
    head[..., iq] += 1.0  # zeta_i + q >= 0: d_n + q >= |(mu d_o, mu d_t, mu_s d_s)|
    cone = np.stack([head, mu_c[None, :, None] * Ao, mu_c[None, :, None] * At, ms_soc[None, :, None] * As], axis=2)
    pA = np.zeros((N, m, 4, nz))
    xA = np.zeros((N, m, 3, nz))
    for i in range(m):
        pA[:, i, 0, 3] = ta * rho
        pA[:, i, 1:, ip[i]:ip[i] + 3] = np.eye(3)
        xA[:, i, 0, 3] = rho
        xA[:, i, 1:, ix[i]:ix[i] + 2] = np.eye(2)
    wA = np.zeros((N, 1, 3, nz))
    wA[:, 0, 0, 3] = ta
    wA[:, 0, 1:, 4:6] = np.eye(2)
    ball = np.zeros((N, 1, 7, nz))
    ball[:, 0, 1:, 0:6] = np.eye(6)
    sl = np.flatnonzero(code == 3)
    lin = np.concatenate([head[:, sl] - mu_s[sl][None, :, None] * As[:, sl],
                          head[:, sl] + mu_s[sl][None, :, None] * As[:, sl]], axis=1)
    A = np.concatenate([cone.reshape(N, -1, nz), pA.reshape(N, -1, nz), xA.reshape(N, -1, nz),
                        wA.reshape(N, -1, nz), ball.reshape(N, -1, nz), lin], axis=1)
    b = np.zeros(A.shape[:2])
    b[:, 11 * m + 3] = 1.0  # the ball's head
    cones = bd._Cones(soc=((0, 2 * m, 4), (8 * m, m + 1, 3), (11 * m + 3, 1, 7)), lin=(11 * m + 10, 2 * len(sl)))
    # start: eps = 0, s = 1/2, W = 0, x' = 0, p = 0, and q one above what makes every contact row interior
    z0 = np.zeros((N, nz))
    z0[:, 3] = 0.5
    s0 = np.einsum("nmj,nj->nm", A, z0) + b
    blk = s0[:, :4 * m].reshape(N, m, 4)
    need = np.sqrt((blk[..., 1:] ** 2).sum(-1)) - blk[..., 0]
    if len(sl):
        ls = s0[:, 11 * m + 10:]
        need = np.concatenate([need, -ls], axis=1)
    z0[:, iq] = need.max(1) + 1.0
    tau0 = np.maximum(np.abs(z0[:, iq]), 1e-3) / cones.nu
    return A, b, cones, iq, z0, tau0


def cap_upper_bounds(r0, n, o, t, code, mu, mu_s, rho: float, c: np.ndarray, alpha: np.ndarray, *,
                     gap: np.ndarray | float = 1e-9, prune_at: np.ndarray | float = -np.inf,
                     split_at: np.ndarray | float = np.inf):
    """Certified upper bounds (N,) of :math:`\\max(0, \\zeta^*)` over the caps, and the motions (N, 6) of the
    relaxed solutions (``(epsilon, s c + B W)``, not normalised).  A problem stops once its bound is within
    ``gap`` of its attained relaxed value, at most ``prune_at`` (it can be pruned), or once the relaxed value
    it attains exceeds ``split_at`` (it cannot)."""
    N = len(c)
    A, b, cones, iq, z0, tau0 = cap_problem(r0, n, o, t, code, mu, mu_s, rho, c, alpha)
    full = lambda v: np.broadcast_to(np.asarray(v, dtype=float), (N,)).copy()  # noqa: E731
    out = bd._barrier_solve(A, b, cones, iq, z0, tau0, full(gap), -full(prune_at), -full(split_at))
    z = out.z
    B = st.tangent_basis(c)
    U = np.hstack([z[:, 0:3], z[:, 3:4] * c + np.einsum("nkj,nj->nk", B, z[:, 4:6])])
    return -out.lower, U, out


@dataclass(frozen=True, eq=False)
class ValueBracket:
    """Result of :func:`value_bracket`: ``lower <= zeta* <= upper`` (``upper`` certified, ``lower`` attained by
    ``motion``), the programs solved, and whether every cap was pruned (``upper <= (1 + rtol) lower``)."""

    lower: float
    upper: float
    motion: np.ndarray
    solves: int
    converged: bool


def value_bracket(P, rho: float, lower: float, motion: np.ndarray, *, rtol: float = 1e-3, max_solves: int = 50_000,
                  batch: int = 64) -> ValueBracket:
    """Branch and bound over the rotation directions (module docstring) for the problem ``P`` of
    :mod:`graspkit.robustness` at ``rho``, from the attained ``lower`` (> 0) of ``motion``."""
    from . import robustness as rb

    data = (P.r0, P.n, P.o, P.t, P.code, P.mu, P.mu_s)
    best = (float(lower), np.asarray(motion, dtype=float))
    solves = 0
    pruned_max = -np.inf
    T = bd.icosahedron()
    parent = np.full(len(T), np.inf)
    open_T, open_ub = np.zeros((0, 3, 3)), np.zeros(0)
    while True:
        c, al = bd.triangle_caps(T)
        thr = best[0] * (1.0 + rtol)
        ub, U, _ = cap_upper_bounds(*data, rho, c, al, gap=0.1 * rtol * best[0], prune_at=thr, split_at=thr)
        solves += len(T)
        ub = np.minimum(ub, parent)  # a child lies in its parent
        nrm = np.linalg.norm(U, axis=1)
        ok = nrm > 1e-12
        if ok.any():  # the relaxed points' motions, attained exactly
            W = U[ok] / nrm[ok, None]
            val = rb._margins(P, W, rho)[0].min(axis=1)
            k = int(np.argmax(val))
            if val[k] > best[0]:
                best = (float(val[k]), W[k])
        open_T = np.concatenate([open_T, T])
        open_ub = np.concatenate([open_ub, ub])
        thr = best[0] * (1.0 + rtol)
        gone = open_ub <= thr
        pruned_max = max(pruned_max, float(open_ub[gone].max(initial=-np.inf)))
        open_T, open_ub = open_T[~gone], open_ub[~gone]
        if len(open_T) == 0 or solves >= max_solves:
            break
        take = np.argsort(-open_ub, kind="stable")[:batch]
        rest = np.ones(len(open_T), dtype=bool)
        rest[take] = False
        T = bd.split_triangles(open_T[take])
        parent = np.repeat(open_ub[take], 4)
        open_T, open_ub = open_T[rest], open_ub[rest]
    upper = max(best[0], pruned_max, float(open_ub.max(initial=-np.inf)))
    return ValueBracket(best[0], upper, best[1], solves, len(open_T) == 0)
