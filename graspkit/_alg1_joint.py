r"""Algorithm 1 of paper 003 (eq. 40) on planar faces: one local solve in the motion and the positions together.

Where the optimum of :math:`\max_u \min_i g_i(u)` is not smooth -- a hard or soft-linear contact at the
apex of its cone (zero slip) on its region's boundary circle, the common case on random grasps -- the
SQP of :mod:`graspkit._alg1_planar` (a quadratic model of each :math:`g_i`) does not converge, and the
alternation of worst positions and fixed-contact solves crawls.  This module solves, near a start,

.. math:: \max\ t \quad\text{s.t.}\quad \zeta_i(u, x_i) \ge t,\ \ \|x_i\| \le \rho\ \ (i = 1..m),
          \qquad \|u\| = 1,

in all the variables :math:`(u, x_1, .., x_m, t)`, where :math:`x_i` is the in-face offset of contact
*i* (:math:`r_i = r_{0i} + x_{i1} o_i + x_{i2} t_i`, eq. 11; for :math:`\rho \le \rho^U` the region is
the full disc: :mod:`graspkit.contact_regions` refuses larger radii, so no face edge clips it).  On a
planar face every component of the functional movement (eq. 12) is bilinear in ``u`` and
:math:`\tilde x_i = (1, x_{i1}, x_{i2})`:

.. math:: d_e = (\varepsilon + \varphi\times r_i)^T e = u^T M_e \tilde x_i,\qquad
          M_e = \begin{pmatrix} e & 0 & 0\\ r_{0i}\times e & o_i\times e & t_i\times e\end{pmatrix},

for :math:`e = n, o, t`, and the spin :math:`d_s = \varphi^T n`.  Each contact model (eq. 14) is kept
exact as second-order cones in these components, so a contact at the apex of its cone needs no
special case: frictionless :math:`d_n - t \ge 0`; hard :math:`d_n - t \ge \mu\|(d_o, d_t)\|`; soft
elliptic :math:`d_n - t \ge \|(\mu d_o, \mu d_t, \mu_s d_s)\|`; soft linear the hard cone and
:math:`d_n - t \ge \pm\mu_s d_s`.

Method: the log barrier :math:`t + \tau\,(\sum_j \log s_j + \sum_i \log(\rho^2 - \|x_i\|^2))`
(:math:`s_j = w_j^2 - \|v_j\|^2` for a cone, :math:`w_j` for a half-space) is maximised by Riemannian
Newton steps (on the sphere in ``u``, retraction by normalisation, which adds
:math:`-(u^T\nabla_u)\,I` to the tangent Hessian) with backtracking, while ``tau`` falls from ``tau0``
to ``tau_min`` (relative to the scale) by ``tau_factor``; the intermediate stages stop at a Newton
decrement of ``stage_tol * tau``, the last at rounding.  The problem is not concave (the bilinear
terms; the sphere when :math:`t < 0`): where the Hessian has a non-negative eigenvalue it is shifted by
twice that eigenvalue plus a floor (a Levenberg step).  The floor is absolute (relative to the scale),
not relative to the largest eigenvalue: near an apex the barrier's curvature across the cone is
~1/tau^2, and a shift relative to it stalled the draft of this solver into gradient steps.  A large
starting weight (1e-3 of the scale) smooths the landscape: the path from it reached higher maxima than
from 1e-6 on the cases measured (seeded grasp 7 at rho = 1.5: -0.1893647 against -0.2011634) in a
quarter of the time.  Several starts run side by side, stage by stage (:func:`joint_maximize_many`):
a lane that meets another at the same weight is dropped, one that crawls stops.  The result is a local maximum, attained up to the barrier's gap; the caller
recomputes the exact inner maxima at the returned motion (its value is what counts).

References
----------
Y. Zheng and W.-H. Qian, IJRR 24(4), 2005: eqs. (11), (12), (14), (40), Algorithm 1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._alg1_planar import _0, _2, _HALF, _c, _eigh, _eye
from ._barrier import _tangent_basis

__all__ = ["JointData", "JointResult", "barrier_parameter", "joint_data", "joint_maximize", "joint_maximize_many"]


@dataclass(frozen=True, eq=False)
class JointData:
    """The constraint rows of the joint problem, one per cone or half-space.

    Attributes
    ----------
    contact : ndarray (J,)
        Contact of each row.
    normal : ndarray (J, 6, 3)
        ``w_j + t = u^T normal[j] x~`` (the normal movement, minus or plus the spin term on the two
        half-spaces of a soft-linear contact).
    cone : ndarray (J, 3, 6, 3)
        The cone's vector part ``v_jk = u^T cone[j, k] x~`` (zero rows for a half-space and for the
        padding of a 2-component cone).
    soc : ndarray (J,) of bool
        Cone (True) or half-space.
    owner : ndarray (m, J)
        ``owner[i, j] = 1`` when row ``j`` belongs to contact ``i``.
    """

    contact: np.ndarray
    normal: np.ndarray
    cone: np.ndarray
    soc: np.ndarray
    owner: np.ndarray

    @property
    def m(self) -> int:
        return self.owner.shape[0]

    @property
    def n_vars(self) -> int:
        """Ambient variables: u (6), x (2 m), t."""
        return 7 + 2 * self.m


@dataclass(frozen=True)
class JointResult:
    """A local maximum of the joint problem: motion ``u`` (unit), offsets ``x`` (m, 2) strictly inside
    the discs, ``t`` <= min_i zeta_i(u, x_i); Newton ``iterations`` over all stages; ``stalled``: the
    solve stopped at a stage's iteration limit (a crawl), at its current point."""

    u: np.ndarray
    x: np.ndarray
    t: float
    iterations: int
    stalled: bool = False


def _movement_matrices(r0, n, o, t, e):
    """M_e of every contact (m, 6, 3): d_e = u^T M_e (1, x1, x2)."""
    z = np.zeros_like(r0)
    c0 = np.concatenate([e, np.cross(r0, e)], axis=1)
    c1 = np.concatenate([z, np.cross(o, e)], axis=1)
    c2 = np.concatenate([z, np.cross(t, e)], axis=1)
    return np.stack([c0, c1, c2], axis=2)


def joint_data(r0, n, o, t, code, mu, mu_s) -> JointData:
    """:class:`JointData` of contacts at nominal points ``r0`` with frames ``(n, o, t)`` (each (m, 3)),
    models ``code`` (0 frictionless, 1 hard, 2 soft elliptic, 3 soft linear) and coefficients (m,)."""
    r0, n, o, t = (np.asarray(a, dtype=float) for a in (r0, n, o, t))
    m = len(r0)
    Mn, Mo, Mt = (_movement_matrices(r0, n, o, t, e) for e in (n, o, t))
    Ms = np.zeros((m, 6, 3))
    Ms[:, 3:, 0] = n  # d_s = phi^T n, the same at every point of the face
    zero = np.zeros((6, 3))
    contact, normal, cone, soc = [], [], [], []
    for i in range(m):
        c = int(code[i])
        if c == 0:
            contact.append(i), normal.append(Mn[i]), cone.append([zero, zero, zero]), soc.append(False)
            continue
        spin = mu_s[i] * Ms[i] if c == 2 else zero
        contact.append(i), normal.append(Mn[i]), cone.append([mu[i] * Mo[i], mu[i] * Mt[i], spin]), soc.append(True)
        if c == 3:
            for sign in (1.0, -1.0):
                contact.append(i), normal.append(Mn[i] - sign * mu_s[i] * Ms[i]), cone.append([zero, zero, zero])
                soc.append(False)
    contact = np.array(contact)
    owner = (np.arange(m)[:, None] == contact[None, :]).astype(float)
    return JointData(contact, np.array(normal), np.array(cone), np.array(soc), owner)


def _slacks(D: JointData, u, X, t):
    """Per row: x~ (J, 3), the normal row applied to x~ (J, 6), w = d_n - t, the cone row applied to x~
    (J, 3, 6), v (J, 3) and the barrier argument s = w^2 - |v|^2 (cone) or w."""
    xt1 = np.empty((D.m, 3))  # [1, x_i] per contact (the former concatenation, formed in place)
    xt1[:, 0] = 1.0
    xt1[:, 1:] = X
    xt = xt1[D.contact]
    nx = np.einsum("jab,jb->ja", D.normal, xt)
    w = nx @ u - t
    vx = np.einsum("jkab,jb->jka", D.cone, xt)
    v = vx @ u
    s = np.where(D.soc, w * w - (v * v).sum(axis=1), w)
    return xt, nx, w, vx, v, s


def _disc_slack(X, rho2):
    return rho2 - (X * X).sum(axis=1)


def _barrier_value(D: JointData, u, X, t, tau, rho2) -> float | None:
    """The barrier objective, or None outside its domain (a cone's w <= 0 included)."""
    return _valued_slacks(D, u, X, t, tau, rho2)[0]


def _valued_slacks(D: JointData, u, X, t, tau, rho2):
    """:func:`_barrier_value` and the :func:`_slacks` it was computed from (reused by the derivatives
    at an accepted point)."""
    sl = _slacks(D, u, X, t)
    w, s = sl[2], sl[5]
    q = _disc_slack(X, rho2)
    if w.min() <= 0 or s.min() <= 0 or q.min() <= 0:
        return None, sl
    return t + tau * (float(np.log(s).sum()) + float(np.log(q).sum())), sl


def _row_derivatives(D: JointData, u, X, t, slacks=None):
    """Per row, in the local variables z = (u (6), x_i (2), t): the barrier argument s, its gradient
    (J, 9) and Hessian (J, 9, 9); ``slacks``: those of (u, X, t) if already computed."""
    J = len(D.contact)
    xt, nx, w, vx, v, s = _slacks(D, u, X, t) if slacks is None else slacks
    gw = np.zeros((J, 9))
    gw[:, :6] = nx
    gw[:, 6:8] = np.einsum("jab,a->jb", D.normal[:, :, 1:], u)
    gw[:, 8] = -1.0
    gv = np.zeros((J, 3, 9))
    gv[:, :, :6] = vx
    gv[:, :, 6:8] = np.einsum("jkab,a->jkb", D.cone[:, :, :, 1:], u)
    soc = D.soc
    # (scalars as cached 0-d float64 arrays, graspkit._alg1_planar._c: the same values)
    gs = np.where(soc[:, None], _2 * w[:, None] * gw - _2 * np.einsum("jk,jkn->jn", v, gv), gw)
    # the bilinear (u, x) block: d2 w / du dx and sum_k v_k d2 v_k / du dx
    cross = np.where(soc[:, None, None], _2 * w[:, None, None] * D.normal[:, :, 1:]
                     - _2 * np.einsum("jk,jkab->jab", v, D.cone[:, :, :, 1:]), D.normal[:, :, 1:])
    Hs = np.zeros((J, 9, 9))
    Hs[:, :6, 6:8] = cross
    Hs[:, 6:8, :6] = np.transpose(cross, (0, 2, 1))
    outer = _2 * (gw[:, :, None] * gw[:, None, :]) - _2 * np.einsum("jkn,jkm->jnm", gv, gv)
    Hs += np.where(soc[:, None, None], outer, _0)
    return s, gs, Hs


_I2R = np.array([[0, 0], [1, 1]])  # row and column offsets within a 2 x 2 block
_I2C = _I2R.T
_BLOCKS: dict[int, tuple[np.ndarray, np.ndarray]] = {}


def _blocks(m: int) -> tuple[np.ndarray, np.ndarray]:
    """The row and column indices (m, 2, 2) of the offsets' 2 x 2 diagonal blocks in the ambient Hessian
    (formed once per ``m``)."""
    b = _BLOCKS.get(m)
    if b is None:
        blk = 6 + 2 * np.arange(m)[:, None, None]
        b = _BLOCKS[m] = (blk + _I2R, blk + _I2C)
    return b


def _barrier_derivatives(D: JointData, u, X, t, tau, rho2, slacks=None):
    """Ambient gradient and Hessian of the barrier objective in (u, x_1, .., x_m, t)."""
    s, gs, Hs = _row_derivatives(D, u, X, t, slacks)
    dlog = gs / s[:, None]
    tau_ = _c(tau)
    Hloc = tau_ * (Hs / s[:, None, None] - dlog[:, :, None] * dlog[:, None, :])
    gloc = tau_ * dlog
    m, E = D.m, D.owner
    xs = slice(6, 6 + 2 * m)
    grad = np.empty(D.n_vars)
    grad[:6] = gloc[:, :6].sum(axis=0)
    grad[xs] = (E @ gloc[:, 6:8]).ravel()
    grad[-1] = gloc[:, 8].sum() + 1.0
    hess = np.zeros((D.n_vars, D.n_vars))
    hess[:6, :6] = Hloc[:, :6, :6].sum(axis=0)
    hess[:6, -1] = hess[-1, :6] = Hloc[:, :6, 8].sum(axis=0)
    hess[-1, -1] = Hloc[:, 8, 8].sum()
    hux = np.einsum("ij,jab->aib", E, Hloc[:, :6, 6:8]).reshape(6, 2 * m)
    hess[:6, xs] = hux
    hess[xs, :6] = hux.T
    hess[xs, -1] = hess[-1, xs] = (E @ Hloc[:, 6:8, 8]).ravel()
    # the discs: tau log(rho^2 - |x_i|^2)
    q = _disc_slack(X, rho2)
    gq = _c(-2.0) * X / q[:, None]
    grad[xs] += tau_ * gq.ravel()
    hxx = np.einsum("ij,jab->iab", E, Hloc[:, 6:8, 6:8])
    hxx += tau_ * (_c(-2.0) * _eye(2)[None] / q[:, None, None] - gq[:, :, None] * gq[:, None, :])
    rb, cb = _blocks(m)  # the 2 x 2 diagonal blocks of the offsets
    hess[rb, cb] = hxx
    return grad, hess


def _newton_direction(grad, hess, u, floor):
    """The shifted Riemannian Newton direction in the ambient variables and its decrement g^T d."""
    nv = len(grad)
    Z = np.zeros((nv, nv - 1))
    Z[:6, :5] = _tangent_basis(u)
    Z[6:, 5:] = _eye(nv - 6)
    H = Z.T @ hess @ Z
    H[:5, :5] -= float(u @ grad[:6]) * _eye(5)  # the retraction's curvature on the sphere
    g = Z.T @ grad
    ev, vec = _eigh(_HALF * (H + H.T))  # (numpy.linalg.eigh's LAPACK driver called directly: bit for bit)
    shift = 0.0 if ev.max() < -floor else 2.0 * max(float(ev.max()), 0.0) + floor
    d = vec @ ((vec.T @ g) / (shift - ev))
    return Z @ d, float(g @ d)


def _newton_stage(D: JointData, u, X, t, tau, rho2, floor, tol, max_iter):
    """Newton steps on the barrier at weight ``tau`` until the decrement is below ``tol``; returns
    (u, X, t, iterations)."""
    f0, sl = _valued_slacks(D, u, X, t, tau, rho2)
    for it in range(max_iter):
        grad, hess = _barrier_derivatives(D, u, X, t, tau, rho2, sl)
        if not (np.isfinite(grad).all() and np.isfinite(hess).all()):  # a degenerate point: stop there
            return u, X, t, it
        dz, dec = _newton_direction(grad, hess, u, floor)
        if not dec > tol:
            return u, X, t, it
        step = 1.0
        while step > 1e-20:
            un = u + step * dz[:6]
            un = un / np.sqrt(un.dot(un))  # (numpy.linalg.norm's own formula for a vector)
            Xn = X + step * dz[6:-1].reshape(D.m, 2)
            tn = t + step * dz[-1]
            fn, sn = _valued_slacks(D, un, Xn, tn, tau, rho2)
            if fn is not None and (fn >= f0 + 0.25 * step * dec or (step < 1e-12 and fn >= f0)):
                break
            step *= 0.5
        else:
            return u, X, t, it
        u, X, t, f0, sl = un, Xn, tn, fn, sn
    return u, X, t, max_iter


def _start(D: JointData, u0, X0, rho: float, tau: float, shrink: float):
    """The starting point: ``u0`` normalised, ``X0`` pulled ``shrink`` (relative) inside the discs, ``t``
    strictly feasible ((J + 1) tau below the lowest slack)."""
    u = np.asarray(u0, dtype=float)
    u = u / np.linalg.norm(u)
    X = np.array(X0, dtype=float).reshape(D.m, 2)
    nr = np.linalg.norm(X, axis=1, keepdims=True)
    inner = rho * (1.0 - shrink)
    X = np.where(nr > inner, X * (inner / np.where(nr > 0, nr, 1.0)), X)
    _, _, w, _, v, _ = _slacks(D, u, X, 0.0)
    t = float(np.where(D.soc, w - np.linalg.norm(v, axis=1), w).min()) - (len(D.contact) + 1) * tau
    return u, X, t


def barrier_parameter(D: JointData) -> int:
    r"""The barrier parameter :math:`\vartheta` of the joint problem's log barrier: 2 per second-order
    cone (:math:`\log(w^2 - \|v\|^2)`), 1 per half-space and per disc (:math:`\log(\rho^2 - \|x_i\|^2)`,
    one quadratic inequality).  On the central path of a concave program :math:`\max t` the point at
    weight :math:`\tau` is within :math:`\vartheta\tau` of the optimal value."""
    return int(2 * np.count_nonzero(D.soc) + np.count_nonzero(~D.soc) + D.m)


def joint_maximize_many(D: JointData, U0, X0, rho: float, scale: float, *, tau0: float = 1e-4, tau_min: float = 1e-13,
                        tau_factor: float = 10.0, stage_tol: float = 1e-2, floor: float = 1e-6, max_iter: int = 60,
                        shrink: float = 1e-6, merge: float = 1e-5, known=(), meet: float = 1e-4,
                        bar: float | None = None) -> list[JointResult | None]:
    r""":func:`joint_maximize` from several starts (rows of ``U0`` (N, 6), ``X0`` (N, m, 2)), stage by
    stage: after each stage a lane within ``merge`` (in ``u``, and relative to ``rho`` in every offset)
    of an earlier lane at the same weight follows the same central path from there on, and is
    dropped (its entry in the returned list is None); a lane that reaches a stage's ``max_iter``
    crawls (shifted steps along a ridge) and stops where it is (``stalled``: on seeded grasps 0-59
    that changed no value, and cut seeded grasp 10 at rho = 1.5 from 1.9 s to 0.4 s); a lane within
    ``meet`` of a motion in ``known`` (the caller's converged end points, their values recorded) is
    dropped too.

    ``bar``: a value the caller has attained (None: no such cut).  After a stage at weight ``tau`` a
    lane whose ``t`` plus the barrier's gap :math:`\vartheta\tau` (:func:`barrier_parameter`) is below
    the bar, or below another lane's ``t`` (attained too: ``t <= min_i zeta_i(u, x_i)``), cannot end
    above it and is dropped.  The gap is the bound of a concave program, here one of the local problem along the
    central path, which the Newton stages follow from the first stage on: the gains in ``t`` from the
    end of the first stage to the end measured 7-10 tau (the wedge at rho 0.5-3, seeded grasps 103 at
    rho 0.5, 139 at 1.5, 155 at 0.5) against gaps of 16-21 tau.  On the wedge the lanes from the
    starts the SQP stalled at (2.9e-3 .. 5.2e-3 x scale below its best) are dropped after the first
    stage at rho 0.5 and 3 (zeta*(0.5) warm 60 -> 44 ms); the lanes on grasps 103, 139, 155 that
    reach the stronger search's value are never below the bar."""
    rho2 = rho * rho
    tau = tau0 * scale
    lanes = [list(_start(D, u0, x0, rho, tau, shrink)) + [0] for u0, x0 in zip(U0, X0)]
    live = list(range(len(lanes)))
    done: list[int] = []  # lanes stopped at a stage's iteration limit (a crawl): their current points
    theta = barrier_parameter(D)
    while True:
        last = tau <= tau_min * scale * (1.0 + 1e-9)
        tol = 1e-15 * scale if last else stage_tol * tau
        stalled = []
        for k in live:
            u, X, t, n = lanes[k]
            u, X, t, it = _newton_stage(D, u, X, t, tau, rho2, floor * scale, tol, max_iter)
            lanes[k] = [u, X, t, n + it]
            if it >= max_iter:
                stalled.append(k)
        if bar is not None:
            bar = max([bar] + [float(lanes[k][2]) for k in live])
        kept: list[int] = []
        for k in live:
            if k in stalled or any(np.abs(lanes[k][0] - e).max() <= meet for e in known):
                continue
            if bar is not None and not last and lanes[k][2] + theta * tau < bar:
                continue
            u, X = lanes[k][0], lanes[k][1]
            if not any(np.abs(u - lanes[j][0]).max() <= merge and np.abs(X - lanes[j][1]).max() <= merge * rho for j in kept):
                kept.append(k)
        live = kept
        done += stalled
        if last or not live:
            return [JointResult(lanes[k][0], lanes[k][1], float(lanes[k][2]), lanes[k][3], k in done)
                    if k in live or k in done else None for k in range(len(lanes))]
        tau = max(tau / tau_factor, tau_min * scale)


def joint_maximize(D: JointData, u0, X0, rho: float, scale: float, **kw) -> JointResult:
    """A local maximum of the joint problem (module docstring) from the motion ``u0`` and offsets ``X0``
    (m, 2), pulled ``shrink`` (relative) inside the discs of radius ``rho`` > 0; ``t`` starts strictly
    feasible.  Weights ``tau0``, ``tau_min`` and the shift's ``floor`` are relative to ``scale``
    (keywords of :func:`joint_maximize_many`)."""
    return joint_maximize_many(D, np.asarray(u0, dtype=float)[None], np.asarray(X0, dtype=float)[None], rho, scale, **kw)[0]
