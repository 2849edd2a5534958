r"""Algorithm 1 of paper 003 (eq. 40) on planar faces: exact inner maxima, their derivatives, a local SQP.

Structure (see :mod:`graspkit.robustness`, "Method").  On a planar face, with
:math:`r = r_0 + x_1 o + x_2 t` and :math:`\delta = \varepsilon + \varphi\times r` (eq. 12),

.. math:: \zeta_i(u, x) = a_0 + a^T x - F\bigl(\|b + s J x\|, s\bigr),

where the six coefficients :math:`a_0 = n^T\delta_0`, :math:`a = (-t^T\varphi, o^T\varphi)`,
:math:`b = (o^T\delta_0, t^T\delta_0)`, :math:`s = n^T\varphi` (:math:`\delta_0 = \varepsilon +
\varphi\times r_0`) are *linear* in :math:`u = [\varepsilon;\varphi]`: one matrix product gives them for
many motions (:func:`coefficients`).  Every model is :math:`F = \sqrt{\max(\alpha q^2 + \beta,\ \gamma)}`
with :math:`q = \|b + sJx\|`: frictionless :math:`\alpha=\beta=\gamma=0`; hard :math:`\alpha = \mu^2`;
soft elliptic (SFCe) :math:`\alpha=\mu^2`, :math:`\beta = \mu_s^2 s^2`; soft linear (SFCl)
:math:`\alpha=\mu^2`, :math:`\gamma = \mu_s^2 s^2` (:math:`\max(\mu q, \mu_s|s|)`).

Inner maximum :math:`g_i(u) = \max_{\|x\|\le\rho}\zeta_i` (:func:`margins`): the best of the circle's
local maximum near the best point of an equally spaced grid, found by a safeguarded Newton iteration
in the angle (analytic first and second derivatives: on the circle :math:`q^2 = P_0 + P_c\cos\theta +
P_s\sin\theta` is a sinusoid; bisection of the bracket when a Newton step leaves it, so a kink of
``F`` is found too), the maximiser of the linear part on the circle (exact for a frictionless contact),
the centre, and the closed-form unconstrained maximiser (the apex of a hard contact's cone, where
the tangential movement vanishes, or the soft contacts' stationary point) when it lies in the disc.

Derivatives (:func:`margin_derivatives`): :math:`\nabla_u g_i = \nabla_u\zeta_i(u, x^*)` (envelope
theorem) and :math:`\nabla^2_u g_i = \zeta_{uu} - \zeta_{uy}\zeta_{yy}^{-1}\zeta_{yu}` (implicit function
theorem) in the chart ``y`` of the maximiser: the angle on the circle, ``x`` inside; a hard contact at
its apex inside the disc has the closed form :math:`g_i = a_0 + (a_2 b_1 - a_1 b_2)/s`, a soft-linear one at
its kink inside the disc :math:`g_i = a_0 + (a_2 b_1 - a_1 b_2)/s + (\mu_s/\mu)\|a\| - \mu_s|s|`.  Points where
:math:`g_i` is not twice differentiable (a hard contact's apex on the circle, the kink of SFCl, a
degenerate chart) are flagged.

Outer problem (:func:`sqp`): :math:`\max t` s.t. :math:`g_i(u)\ge t`, :math:`\|u\| = 1`, by sequential
quadratic programming on the sphere, all starts at once: the quadratic model of each :math:`g_i` in
tangent coordinates (retraction :math:`u\leftarrow (u + Qd)/\|u + Qd\|`, which adds
:math:`-(u^T\nabla g_i) I` to the Hessian), the Lagrangian Hessian at the multipliers of the last
accepted step's subproblem (the textbook estimate; re-solving with the subproblem's own multipliers
when they changed the support, as this module did, cost a third of the time and changed no optimum on
96 test cases once the subproblem was solved exactly; after two failed steps in a row, the failed
subproblem's own multipliers, see :func:`sqp`), augmented on the span
of the active gradients' differences and shifted to be positive definite, and the subproblem solved in
its dual, a quadratic over the simplex of the multipliers of the lowest margins (a primal active-set
method, :func:`_simplex_qp`).  Steps are shortened to a trust radius and accepted on the exact
:math:`\min_i g_i`; a start stops when the subproblem predicts no further gain (converged: a KKT point
at which the active :math:`g_i` are smooth), when it cannot catch up with a converged start within the
iteration budget, or when it meets a converged end point.

Cost.  The SQP's arrays are tiny (a few starts by a few contacts), so its time is the overhead of many
small numpy calls, and its path turns on the last bits of every value (a change of 1e-13 moves some
starts to other maxima).  The forms here are therefore the cheaper ones that give the same values bit for
bit (tests/test_alg1_planar_exact_forms.py checks each against the module as of 75eecd1,
tests/_alg1_planar_reference.py): scalar operands as cached 0-d float64 arrays (:func:`_c`), the LAPACK
drivers of numpy.linalg called directly with the same error handling (:func:`_lapack`), norms by their
formula (:func:`_norms`), the contacts' model data of :class:`FaceData` derived once, the simplex QP's
systems formed in buffers (:class:`_SupportSystems`), the spin terms shared by the circle search and the
candidates; the matrix products and einsums keep their shapes, operand layouts and batch splits, whose
rounding depends on them.

References
----------
Y. Zheng and W.-H. Qian, IJRR 24(4), 2005: eqs. (12), (14), (40), Algorithm 1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["FaceData", "face_data", "coefficients", "values", "margins", "margin_upper_bounds", "margin_derivatives", "sqp",
           "SQPResult"]


_CONSTS: dict[float, np.ndarray] = {}


def _c(x: float) -> np.ndarray:
    """A read-only 0-d float64 array of ``x`` (formed once per value; a zero, whose sign a dictionary
    key would lose, each time).  As an operand of a ufunc with float64 arrays it gives the values of the
    Python float ``x`` bit for bit (both are float64 operands of the same loop), without the conversion
    of a Python scalar at every call (a third of the cost of an operation on the small arrays of the
    SQP)."""
    a = _CONSTS.get(x)
    if a is None:
        a = np.array(x, dtype=float)
        a.flags.writeable = False
        if x != 0.0:
            if len(_CONSTS) > 4096:
                _CONSTS.clear()
            _CONSTS[x] = a
    return a


_0, _1, _2, _4, _HALF, _M1, _INF, _3 = (_c(v) for v in (0.0, 1.0, 2.0, 4.0, 0.5, -1.0, np.inf, 3.0))
_TINY, _PI = _c(1e-300), _c(np.pi)
_any = np.logical_or.reduce  # ``a.any()`` of a 1-d boolean array, without the method's wrapper
_EYES: dict[int, np.ndarray] = {}


def _eye(n: int) -> np.ndarray:
    """A read-only identity matrix of order ``n`` (formed once per ``n``)."""
    e = _EYES.get(n)
    if e is None:
        e = _EYES[n] = np.eye(n)
        e.flags.writeable = False
    return e


@dataclass(frozen=True, eq=False)
class FaceData:
    """Constant data of the planar contacts of one problem.

    Attributes
    ----------
    rows : ndarray (6, m, 6)
        ``rows[k, i]`` is the gradient in ``u`` of coefficient ``k`` (a0, a1, a2, b1, b2, s) of contact
        ``i`` (the coefficients are linear in ``u``).
    flat : ndarray (6, 6 m)
        The same, arranged so that ``U @ flat`` holds every coefficient of motions ``U`` (N, 6).
    alpha, spin_e, spin_l : ndarray (m,)
        ``alpha = mu^2`` (0 for frictionless), ``spin_e = mu_s`` for SFCe, ``spin_l = mu_s`` for SFCl
        (0 otherwise): ``F = sqrt(max(alpha q^2 + spin_e^2 s^2, spin_l^2 s^2))``.
    fr, all_ : dict (derived, not arguments)
        The same data of the contacts with friction (``fr``: their code, alpha, spin_e, spin_l, ``mu =
        sqrt(alpha)``, the SFCe / SFCl masks) and of all (``all_``: sqrt(alpha), the hard and SFCl masks,
        ``mu_s / mu`` of SFCl, the six coefficient rows), formed once per problem instead of in every call.
    """

    rows: np.ndarray
    flat: np.ndarray
    code: np.ndarray
    alpha: np.ndarray
    spin_e: np.ndarray
    spin_l: np.ndarray
    friction: np.ndarray  # indices of the contacts with friction (code != 0)
    #: derived once (not arguments): the models of the contacts with friction (``fr``, indexed by
    #: ``friction``) and of all, so that the inner loops do not index or compare them again
    fr: dict = field(init=False, repr=False)
    all_: dict = field(init=False, repr=False)

    def __post_init__(self):
        f, code, alpha = self.friction, np.asarray(self.code), self.alpha
        fr = {"code": code[f], "alpha": alpha[f], "spin_e": self.spin_e[f], "spin_l": self.spin_l[f]}
        fr["mu"] = np.sqrt(fr["alpha"])
        fr["alpha_col"] = fr["alpha"][:, None]
        fr["sfce"], fr["sfcl"] = fr["code"] == 2, fr["code"] == 3
        fr["any_sfcl"] = bool(fr["sfcl"].any())
        pos = alpha > 0
        all_ = {"sqrt_alpha": np.sqrt(alpha), "hard": code == 1, "sfcl": code == 3,
                "rows": tuple(self.rows[i] for i in range(6)),
                "kink_ratio": np.where(pos, self.spin_l / np.sqrt(np.where(pos, alpha, 1.0)), 0.0)}
        object.__setattr__(self, "fr", fr)
        object.__setattr__(self, "all_", all_)

    @property
    def m(self) -> int:
        return self.rows.shape[1]


def _cross_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross products of (m, 3) arrays."""
    return np.column_stack([a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1], a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
                            a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]])


def face_data(r0, n, o, t, code, mu, ms) -> FaceData:
    """:class:`FaceData` of contacts at nominal points ``r0`` with frames ``(n, o, t)`` (each (m, 3))."""
    r0, n, o, t = (np.asarray(v, dtype=float) for v in (r0, n, o, t))
    code = np.asarray(code)
    m = len(r0)
    z = np.zeros((m, 3))
    rows = np.stack([
        np.hstack([n, _cross_rows(r0, n)]),  # a0 = n.eps + (r0 x n).phi
        np.hstack([z, -t]),  # a1 = -t.phi
        np.hstack([z, o]),  # a2 = o.phi
        np.hstack([o, _cross_rows(r0, o)]),  # b1
        np.hstack([t, _cross_rows(r0, t)]),  # b2
        np.hstack([z, n]),  # s = n.phi
    ])
    flat = np.ascontiguousarray(rows.transpose(2, 0, 1).reshape(6, 6 * m))
    mu, ms = np.asarray(mu, dtype=float), np.asarray(ms, dtype=float)
    alpha = np.where(code != 0, mu * mu, 0.0)
    return FaceData(rows, flat, code, alpha, np.where(code == 2, ms, 0.0), np.where(code == 3, ms, 0.0),
                    np.flatnonzero(code != 0))


def coefficients(D: FaceData, U: np.ndarray, split: int | None = None) -> np.ndarray:
    """The coefficients (a0, a1, a2, b1, b2, s) of motions ``U`` (N, 6): shape (6, N, m).  With
    ``split``, the rows before it and those from it in two matrix products: each group's coefficients
    are then those of a call on it alone, bit for bit (a matrix product rounds a row differently in
    batches of other sizes, and the SQP's path is sensitive to rounding: see :func:`sqp`)."""
    if split is not None and 0 < split < len(U):
        C = np.concatenate([U[:split] @ D.flat, U[split:] @ D.flat])
    else:
        C = U @ D.flat
    return C.reshape(len(U), 6, D.m).transpose(1, 0, 2)


def values(D: FaceData, C: np.ndarray, x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
    """zeta_i at in-face offsets (x1, x2) of shape (N, m) or (N, m, K)."""
    a0, a1, a2, b1, b2, s = C
    al, se, sl = D.alpha, D.spin_e, D.spin_l
    if x1.ndim == 3:
        a0, a1, a2, b1, b2, s = (c[..., None] for c in C)
        al, se, sl = al[:, None], se[:, None], sl[:, None]
    e1, e2 = b1 - s * x2, b2 + s * x1
    return a0 + a1 * x1 + a2 * x2 - np.sqrt(np.maximum(al * (e1 * e1 + e2 * e2) + (se * s) ** 2, (sl * s) ** 2))


# ----------------------------------------------------------------------------- inner maxima


_GRIDS: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}


def _grid(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``n`` equally spaced angles on [0, 2 pi) and their cosines and sines (computed once per ``n``)."""
    g = _GRIDS.get(n)
    if g is None:
        th = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
        g = _GRIDS[n] = (th, np.cos(th), np.sin(th))
    return g


def _circle_search(D: FaceData, C: np.ndarray, rho: float, grid: int, iters: int, tol: float = 1e-14,
                   split: int | None = None, parts: tuple | None = None):
    """Local maxima of zeta on the circle ||x|| = rho for the contacts with friction: the one near the
    best of ``grid`` equally spaced angles (safeguarded Newton), and the kinks of ``F`` (the circle point
    nearest to a hard contact's apex; the angles where SFCl's two branches meet): angles (N, mf, 4).
    The Newton iteration stops when its largest step is below ``tol``; with ``split``, for the rows
    before it and those from it apart (each group's angles those of a call on it alone).  ``parts``:
    the coefficients of the contacts with friction ``C[:, :, D.friction]`` and their ``beta``,
    ``gamma`` when the caller has them (:func:`margins`: the same arrays, formed once)."""
    fr = D.fr
    if parts is None:
        Cf = C[:, :, D.friction]
        s = Cf[5]
        parts = (Cf, (fr["spin_e"] * s) ** 2, (fr["spin_l"] * s) ** 2)
    Cf, beta, gam = parts
    a0, a1, a2, b1, b2, s = Cf[0], Cf[1], Cf[2], Cf[3], Cf[4], Cf[5]  # (indexing: cheaper than unpacking)
    al = fr["alpha"]
    rho_ = _c(rho)
    P0 = b1 * b1 + b2 * b2 + (s * rho_) ** 2
    Pc, Ps = _c(2.0 * rho) * s * b2, _c(-2.0 * rho) * s * b1
    A1, A2 = rho_ * a1, rho_ * a2
    th, cg, sg = _grid(grid)
    V = a0[..., None] + A1[..., None] * cg + A2[..., None] * sg - np.sqrt(np.maximum(
        fr["alpha_col"] * (P0[..., None] + Pc[..., None] * cg + Ps[..., None] * sg) + beta[..., None], gam[..., None]))
    t0 = th[V.argmax(axis=-1)]
    h = _c(2.0 * np.pi / grid)
    lo, hi, t = t0 - h, t0 + h, t0
    N = t.shape[0]
    cut = split if split is not None and 0 < split < N else N
    starts = [0] + ([cut] if cut < N else [])  # the groups' first rows
    going = [True] * len(starts)  # the groups still iterating
    act = None  # the same per row, once a group has stopped
    floor = _c(1e-200)
    for _ in range(iters):
        c, sn = np.cos(t), np.sin(t)
        P = P0 + Pc * c + Ps * sn
        dP = Ps * c - Pc * sn
        W = al * P + beta
        smooth = W > gam
        F = np.sqrt(np.maximum(W, floor))
        F2, aldP = _2 * F, al * dP
        dF = np.where(smooth, aldP / F2, _0)
        ddF = np.where(smooth, al * (P0 - P) / F2 - aldP ** 2 / (_4 * np.power(F, _3)), _0)
        d1 = A2 * c - A1 * sn - dF
        d2 = -(A1 * c + A2 * sn) - ddF
        up = d1 > _0
        lo = np.where(up, t, lo)
        hi = np.where(up, hi, t)
        neg = d2 < _0
        newton = t - d1 / np.where(neg, d2, _M1)
        tn = np.where(neg & (newton >= lo) & (newton <= hi), newton, _HALF * (lo + hi))
        if len(starts) == 1:
            step = np.abs(tn - t).max()
            t = tn
            if step <= tol:
                break
            continue
        # each group's largest step (the maximum of its rows' maxima: the same value as over its rows)
        steps = np.maximum.reduceat(np.abs(tn - t).max(axis=1), starts).tolist()
        t = tn if act is None else np.where(act[:, None], tn, t)  # (a stopped group's brackets move on, unused)
        for gi, st in enumerate(steps):
            if going[gi] and st <= tol:
                going[gi] = False
                if act is None:
                    act = np.ones(N, dtype=bool)
                act[starts[gi]:(starts[gi + 1] if gi + 1 < len(starts) else N)] = False
        if not any(going):
            break
    # kinks: the apex x = J b / s of a hard contact projected on the circle; SFCl where
    # alpha P(theta) = gamma, P = P0 + R cos(theta - psi)
    t_apex = np.arctan2(b1, -b2) + np.where(s < _0, _PI, _0)
    out = np.empty(t.shape + (4,))
    out[..., 0], out[..., 1] = t0, t
    if fr["any_sfcl"]:
        sfcl = fr["sfcl"]
        R = np.hypot(Pc, Ps)
        psi = np.arctan2(Ps, Pc)
        cosk = np.clip((gam / np.where(al > 0, al, 1.0) - P0) / np.where(R > 0, R, 1.0), -1.0, 1.0)
        dk = np.arccos(cosk)
        out[..., 2] = np.where(sfcl, psi + dk, t_apex)
        out[..., 3] = np.where(sfcl, psi - dk, t_apex)
    else:
        out[..., 2] = out[..., 3] = t_apex
    return out


_SEVENS: dict[int, np.ndarray] = {}


def _sevens(n: int) -> np.ndarray:
    """``7 * arange(n)`` (read-only, formed once per ``n``): the first flat indices of ``n`` rows of 7."""
    a = _SEVENS.get(n)
    if a is None:
        a = _SEVENS[n] = 7 * np.arange(n)
        a.flags.writeable = False
    return a


def margins(D: FaceData, U: np.ndarray, rho: float, grid: int = 48, iters: int = 16, split: int | None = None):
    """g_i(u) = max over the disc ||x|| <= rho of zeta_i(u, x) for motions ``U`` (N, 6): the values
    (N, m) and the maximisers x (N, m, 2) (in-face offsets along the nominal (o_i, t_i)).  The
    coefficients of the contacts with friction and their spin terms are formed once for the circle
    search and the candidates, the contacts' models read from :attr:`FaceData.fr` (the same values
    bit for bit as forming them in each)."""
    C = coefficients(D, U, split)
    N, m = C.shape[1:]
    if rho == 0.0:
        z = np.zeros((N, m))
        return values(D, C, z, z), np.zeros((N, m, 2))
    a0, a1, a2 = C[0], C[1], C[2]
    rho_ = _c(rho)
    # the maximiser of the linear part on the circle: exact for frictionless contacts
    na = np.hypot(a1, a2)
    pos = na > _0
    r_na = np.where(pos, rho_ / np.where(pos, na, _1), _0)
    X = np.empty((N, m, 2))
    X1, X2 = X[..., 0], X[..., 1]
    np.multiply(a1, r_na, out=X1)
    np.multiply(a2, r_na, out=X2)
    G = a0 + a1 * X1 + a2 * X2
    f = D.friction
    if len(f) == 0:
        return G, X
    fr = D.fr
    Cf = C[:, :, f]
    a0, a1, a2, b1, b2, s = Cf[0], Cf[1], Cf[2], Cf[3], Cf[4], Cf[5]
    se, sl, mu = fr["spin_e"], fr["spin_l"], fr["mu"]
    beta, gam = (se * s) ** 2, (sl * s) ** 2

    tc = _circle_search(D, C, rho, grid, iters, split=split, parts=(Cf, beta, gam))  # (N, mf, 4)
    # the unconstrained maximiser: y = b + s J x maximises L.y - F(|y|), L = J a / s
    ams = np.abs(s)
    ok = ams > _TINY
    ss = np.where(ok, s, _1)
    L1, L2 = -a2 / ss, a1 / ss
    nL = np.hypot(L1, L2)
    below = nL < mu
    tq = np.where(fr["sfce"], se * ams * nL / (mu * np.sqrt(np.maximum(mu * mu - nL * nL, _TINY))), _0)
    tq = np.where(fr["sfcl"], sl * ams / mu, tq)
    tq = np.where(below, tq, _0)
    nLs = np.where(nL > _0, nL, _1)
    v1, v2 = tq * L1 / nLs - b1, tq * L2 / nLs - b2
    xs1, xs2 = v2 / ss, -v1 / ss  # x = J^T (y - b) / s
    inside = ok & below & (xs1 * xs1 + xs2 * xs2 <= _c(rho * rho))
    # every candidate at once (N, mf, 7): the linear part's maximiser, the centre, the circle's
    # points, the unconstrained maximiser; the first best is kept
    K1 = np.empty(tc.shape[:-1] + (7,))
    K2 = np.empty_like(K1)
    Xf = X[:, f]
    K1[..., 0], K2[..., 0] = Xf[..., 0], Xf[..., 1]
    K1[..., 1] = K2[..., 1] = 0.0
    np.multiply(rho_, np.cos(tc), out=K1[..., 2:6])
    np.multiply(rho_, np.sin(tc), out=K2[..., 2:6])
    K1[..., 6], K2[..., 6] = np.where(inside, xs1, _0), np.where(inside, xs2, _0)
    e1, e2 = b1[..., None] - s[..., None] * K2, b2[..., None] + s[..., None] * K1
    V = a0[..., None] + a1[..., None] * K1 + a2[..., None] * K2 - np.sqrt(np.maximum(
        fr["alpha_col"] * (e1 * e1 + e2 * e2) + beta[..., None], gam[..., None]))
    j = V.argmax(axis=-1).ravel() + _sevens(V.size // 7)  # flat indices of the first best
    G[:, f] = V.reshape(-1)[j].reshape(s.shape)
    Xf[..., 0] = K1.reshape(-1)[j].reshape(s.shape)
    Xf[..., 1] = K2.reshape(-1)[j].reshape(s.shape)
    X[:, f] = Xf
    return G, X


def margin_upper_bounds(D: FaceData, U: np.ndarray, rho: float) -> np.ndarray:
    r"""Closed-form upper bounds (N, m) of :math:`g_i(u) = \max_{\|x\|\le\rho}\zeta_i` for motions ``U``
    (N, 6): each term maximised on its own, :math:`a_0 + \rho\|a\| - F(q_{min}, s)` with
    :math:`q_{min} = \max(0, \|b\| - |s|\rho) \le \|b + sJx\|` (``F`` is non-decreasing in ``q``).
    Exact for a frictionless contact; a few matrix operations for any number of motions."""
    C = coefficients(D, U)
    a0, a1, a2 = C[0], C[1], C[2]
    # F on the contacts with friction alone: on a frictionless one alpha = mu_s = 0 and F = +0 (sqrt(max(0 q^2
    # + (0 s)^2, (0 s)^2)) of finite q, s), so the bound is a0 + rho |a| there, bit for bit
    f = D.friction
    F = np.zeros(a0.shape)
    if len(f):
        b1, b2, s = C[3][:, f], C[4][:, f], C[5][:, f]
        fr = D.fr
        qmin = np.maximum(np.hypot(b1, b2) - np.abs(s) * rho, 0.0)
        F[:, f] = np.sqrt(np.maximum(fr["alpha"] * qmin * qmin + (fr["spin_e"] * s) ** 2, (fr["spin_l"] * s) ** 2))
    return a0 + rho * np.hypot(a1, a2) - F


# ----------------------------------------------------------------------------- derivatives


def margin_derivatives(D: FaceData, U: np.ndarray, X: np.ndarray, rho: float, kink_rtol: float = 1e-7,
                       split: int | None = None):
    r"""Gradients (N, m, 6) and Hessians (N, m, 6, 6) of :math:`g_i` at unit motions ``U`` (N, 6) whose
    maximisers are ``X`` (N, m, 2), and a flag (N, m) that :math:`g_i` is twice differentiable there.

    With :math:`\zeta = c(x)^Tu - \|K(x)u\|` (``K``: 3 x 6, rows :math:`\sqrt\alpha(\nabla b_1 - x_2\nabla s)`,
    :math:`\sqrt\alpha(\nabla b_2 + x_1\nabla s)`, :math:`\mu_s\nabla s`), affine in ``x``: the envelope
    gradient :math:`c - K^T\hat z` (:math:`z = Ku`), and the Hessian of the maximum by the implicit
    function theorem in the chart of the maximiser (the angle on the circle, ``x`` inside); a hard
    contact at its apex inside the disc by the closed form :math:`g = a_0 + (a_2 b_1 - a_1 b_2)/s`.
    The products with the projector :math:`P = I - \hat z\hat z^T` and with :math:`Z_x = d(Ku)/dx` (one
    non-zero entry per column) are written out term by term, in the order of the contractions they
    replace (the results are those of the einsum form bit for bit: the SQP's path is sensitive to
    rounding); the closed forms at an apex or kink are computed only where one occurs.
    """
    R0, R1, R2, R3, R4, R5 = D.all_["rows"]  # each (m, 6)
    C = coefficients(D, U, split)
    a1, a2, b1, b2, s = C[1], C[2], C[3], C[4], C[5]  # each (N, m) (a0 is not needed)
    x1, x2 = X[..., 0], X[..., 1]
    e1, e2 = b1 - s * x2, b2 + s * x1
    q2 = e1 * e1 + e2 * e2
    beta = (D.spin_e * s) ** 2
    gam = (D.spin_l * s) ** 2
    cone = D.alpha * q2 + beta >= gam  # the friction-cone branch (else SFCl's spin branch, F = mu_s |s|)
    sa = np.where(cone, D.all_["sqrt_alpha"], _0)
    se = np.where(cone, D.spin_e, D.spin_l)
    z0, z1, z2 = sa * e1, sa * e2, se * s  # z = K u
    F = np.sqrt(z0 * z0 + z1 * z1 + z2 * z2)
    hasF = F > _0
    invF = np.where(hasF, _1 / np.where(hasF, F, _1), _0)
    h0, h1, h2 = z0 * invF, z1 * invF, z2 * invF  # z / |z|
    N, m = sa.shape
    K = np.empty((N, m, 3, 6))  # (N, m, 3, 6)
    K0, K1, K2 = K[..., 0, :], K[..., 1, :], K[..., 2, :]
    np.multiply(sa[..., None], R3 - x2[..., None] * R5, out=K0)
    np.multiply(sa[..., None], R4 + x1[..., None] * R5, out=K1)
    np.multiply(se[..., None], R5, out=K2)
    H0, H1, H2 = h0[..., None], h1[..., None], h2[..., None]
    grad = R0 + x1[..., None] * R1 + x2[..., None] * R2 - (H0 * K0 + H1 * K1 + H2 * K2)
    # P z^ = 0: P K / |z| row by row, P = I - z^ z^T
    iF = invF[..., None]
    P01, P02, P12 = -(h0 * h1)[..., None], -(h0 * h2)[..., None], -(h1 * h2)[..., None]
    P00, P11, P22 = (_1 - h0 * h0)[..., None], (_1 - h1 * h1)[..., None], (_1 - h2 * h2)[..., None]
    PK0 = (P00 * K0 + P01 * K1 + P02 * K2) * iF
    PK1 = (P01 * K0 + P11 * K1 + P12 * K2) * iF
    PK2 = (P02 * K0 + P12 * K1 + P22 * K2) * iF
    f_uu = -(K0[..., :, None] * PK0[..., None, :] + K1[..., :, None] * PK1[..., None, :] + K2[..., :, None] * PK2[..., None, :])
    scale_F = np.einsum("nmkj,nj->nm", np.abs(K), np.abs(U)) + _TINY
    rtol = _c(kink_rtol)
    at_apex = (sa > _0) & (F <= rtol * scale_F)
    ams = np.abs(s)
    tq, sp = np.sqrt(D.alpha * q2), D.spin_l * ams
    at_kink = D.all_["sfcl"] & (np.abs(tq - sp) <= rtol * (tq + sp + _TINY))  # SFCl: both branches equal
    if rho == 0.0:
        return grad, _HALF * (f_uu + np.swapaxes(f_uu, -1, -2)), ~at_apex & ~at_kink
    # x-chart: Z_x = d(Ku)/dx = sa s [[0, -1], [1, 0], [0, 0]]; P Z_x / |z| by columns, f_xx = -Z_x^T P Z_x / |z|
    ssa = sa * s
    f_x = np.empty((N, m, 2))
    np.subtract(a1, h1 * ssa, out=f_x[..., 0])
    np.add(a2, h0 * ssa, out=f_x[..., 1])
    nssa = -ssa
    Q00, Q10, Q20 = P01[..., 0] * ssa * invF, P11[..., 0] * ssa * invF, P12[..., 0] * ssa * invF  # P Z_x[:, 0] / |z|
    Q01, Q11, Q21 = P00[..., 0] * nssa * invF, P01[..., 0] * nssa * invF, P02[..., 0] * nssa * invF  # P Z_x[:, 1] / |z|
    f_xx = np.empty((N, m, 2, 2))
    h11, h12, h21, h22 = f_xx[..., 0, 0], f_xx[..., 0, 1], f_xx[..., 1, 0], f_xx[..., 1, 1]
    np.negative(ssa * Q10, out=h11)
    np.negative(ssa * Q11, out=h12)
    np.negative(nssa * Q00, out=h21)
    np.negative(nssa * Q01, out=h22)
    f_ux = np.empty((N, m, 6, 2))
    np.subtract(R1 - (h1 * sa)[..., None] * R5, K0 * Q00[..., None] + K1 * Q10[..., None] + K2 * Q20[..., None],
                out=f_ux[..., 0])
    np.subtract(R2 - (-(h0 * sa))[..., None] * R5, K0 * Q01[..., None] + K1 * Q11[..., None] + K2 * Q21[..., None],
                out=f_ux[..., 1])
    on_circle = x1 * x1 + x2 * x2 >= _c(rho * rho * (1 - 1e-10))
    # the circle: chart theta, x' = v = J x, x'' = -x
    v = np.empty((N, m, 2))
    np.negative(x2, out=v[..., 0])
    v[..., 1] = x1
    f_tt = np.einsum("nmc,nmcd,nmd->nm", v, f_xx, v) - (f_x[..., 0] * x1 + f_x[..., 1] * x2)
    f_ut = f_ux[..., 0] * v[..., 0, None] + f_ux[..., 1] * x1[..., None]
    sft = np.where(f_tt < _0, f_tt, _M1)
    hess = f_uu - f_ut[..., :, None] * f_ut[..., None, :] / sft[..., None, None]
    # inside: the 2 x 2 chart
    det = h11 * h22 - h12 * h21
    nd = (h11 < _0) & (det > _0)
    inside = ~on_circle
    if inside.any():
        sdet = np.where(nd, det, _1)
        inv = np.empty((N, m, 2, 2))
        np.divide(h22, sdet, out=inv[..., 0, 0])
        np.divide(-h12, sdet, out=inv[..., 0, 1])
        np.divide(-h21, sdet, out=inv[..., 1, 0])
        np.divide(h11, sdet, out=inv[..., 1, 1])
        h_in = f_uu - np.einsum("nmjc,nmcd,nmkd->nmjk", f_ux, inv, f_ux)
        hess = np.where(on_circle[..., None, None], hess, h_in)
    # a hard contact at its apex inside: g = a0 + (a2 b1 - a1 b2) / s
    apex = at_apex & D.all_["hard"] & inside
    # SFCl at its kink inside the disc: the maximiser is x_a + (mu_s / mu) a / |a| on the kink circle
    # |x - x_a| = mu_s / mu about the apex x_a (the spin branch is linear inside it, the cone
    # branch falls faster than a^T x outside it when |a| < mu |s|), so
    # g = a0 + (a2 b1 - a1 b2) / s + (mu_s / mu) |a| - mu_s |s|, smooth where |a| > 0
    na = np.hypot(a1, a2)
    small = _c(1e-12) * scale_F
    kink_in = at_kink & inside & (na > small) & (ams > small)
    if apex.any() or kink_in.any():
        s_safe = np.where(np.abs(s) > 0, s, 1.0)
        Nq = a2 * b1 - a1 * b2
        dN = b1[..., None] * R2 + a2[..., None] * R3 - b2[..., None] * R1 - a1[..., None] * R4
        ddN = R2[:, :, None] * R3[:, None, :] - R1[:, :, None] * R4[:, None, :]
        ddN = ddN + ddN.transpose(0, 2, 1)
        i1, i2, i3 = 1.0 / s_safe, 1.0 / s_safe ** 2, 2.0 * Nq / s_safe ** 3
        g_apex = R0 + dN * i1[..., None] - (Nq * i2)[..., None] * R5
        RR = R5[:, :, None] * R5[:, None, :]
        h_apex = (ddN * i1[..., None, None] - (dN[..., :, None] * R5[:, None, :] + R5[:, :, None] * dN[..., None, :]) * i2[..., None, None]
                  + i3[..., None, None] * RR)
        grad = np.where(apex[..., None], g_apex, grad)
        hess = np.where(apex[..., None, None], h_apex, hess)
        if kink_in.any():
            ratio = D.all_["kink_ratio"]
            ina = 1.0 / np.where(kink_in, na, 1.0)
            ga = a1[..., None] * R1 + a2[..., None] * R2  # grad of |a|^2 / 2
            g_kink = g_apex + (ratio * ina)[..., None] * ga - (D.spin_l * np.sign(s))[..., None] * R5
            RA = R1[:, :, None] * R1[:, None, :] + R2[:, :, None] * R2[:, None, :]
            h_kink = h_apex + (ratio * ina)[..., None, None] * (RA - ga[..., :, None] * ga[..., None, :] * (ina * ina)[..., None, None])
            grad = np.where(kink_in[..., None], g_kink, grad)
            hess = np.where(kink_in[..., None, None], h_kink, hess)
    smooth = np.where(on_circle, (f_tt < _0) & ~at_apex, nd | apex)
    smooth &= ~(apex & (ams <= small))
    # SFCl elsewhere at its kink (both branches of the max equal): not twice differentiable
    smooth = np.where(kink_in, True, smooth & ~at_kink)
    return grad, _HALF * (hess + np.swapaxes(hess, -1, -2)), smooth


# ----------------------------------------------------------------------------- the outer problem


@dataclass(frozen=True)
class SQPResult:
    """Result of :func:`sqp` for N starts: the end points ``u`` (N, 6), their values (N,), margins g
    (N, m) and maximisers x (N, m, 2); ``converged`` (N,): the subproblem predicted no further gain at
    a point where every active g_i is twice differentiable; ``iterations`` (N,); ``abandoned`` (N,);
    ``stalled`` (N,): abandoned at its rate of progress alone (see :func:`sqp`)."""

    u: np.ndarray
    value: np.ndarray
    g: np.ndarray
    x: np.ndarray
    converged: np.ndarray
    iterations: np.ndarray
    abandoned: np.ndarray  # stopped far below a converged start with almost no predicted gain
    stalled: np.ndarray  # abandoned at its rate of progress though its predicted gain could catch up


def _keep_auditions(val: np.ndarray, U0: np.ndarray, live: np.ndarray, gave_up: np.ndarray, keep: int,
                    apart: float) -> None:
    """The auditions of :func:`sqp` after their first iteration: the best ``keep`` by ``val`` (ties: the first)
    whose starting points ``U0`` are more than ``apart`` rad from those kept before stay live; the others are
    abandoned (``live`` and ``gave_up``, views of the auditions' rows, are updated in place)."""
    near = math.cos(apart)
    kept: list[int] = []
    for j in np.lexsort((np.arange(len(val)), -val)):
        if len(kept) < keep and all(float(U0[j] @ U0[i]) < near for i in kept):
            kept.append(int(j))
        elif live[j]:
            live[j] = False
            gave_up[j] = True


_OTHERS: dict[int, np.ndarray] = {}


def _others(w: int) -> np.ndarray:
    """``_others(w)[k]``: the indices 0..w-1 other than k, for each k (formed once per ``w``)."""
    a = _OTHERS.get(w)
    if a is None:
        a = _OTHERS[w] = np.array([[c for c in range(w) if c != k] for k in range(w)], dtype=np.intp)
        a.flags.writeable = False
    return a


def _tangent_bases(U: np.ndarray) -> np.ndarray:
    """Orthonormal bases (N, 6, 5) of the complements of unit rows of ``U`` (N, 6) (Householder)."""
    N, w = U.shape
    k = np.abs(U).argmax(axis=1)
    rows = np.arange(N)
    V = U.copy()
    V[rows, k] += np.where(U[rows, k] >= _0, _1, _M1)
    H = _eye(w)[None] - V[:, :, None] * V[:, None, :] * (_2 / (V * V).sum(axis=1))[:, None, None]
    # the columns other than k, as the rows other than k (H is symmetric bit for bit: V_i V_j = V_j V_i)
    # gathered into a contiguous (N, 5, 6) array and transposed, the layout of the former boolean mask of
    # H^T (the einsums of sqp sum in an order that depends on the operands' strides)
    return H[rows[:, None], _others(w)[k]].transpose(0, 2, 1)


#: The LAPACK drivers behind numpy.linalg.solve / eigh / eigvalsh, called directly (the wrappers' argument
#: checks and error-state context cost more than the solves of these tiny systems): the same routines on the
#: same arrays, so the same results bit for bit; a singular system or a failed eigensolver raises the
#: floating-point "invalid" flag, which the wrappers turn into LinAlgError and :func:`_lapack` too.  The
#: error state "raise on invalid" is set through numpy's context variable with a state made once (the
#: drivers clear the other flags when they succeed, so only "invalid" matters); without these private
#: modules, through ``np.errstate``.
try:
    from numpy.linalg import _umath_linalg as _LAPACK
except ImportError:  # pragma: no cover - a numpy without the module: the public wrappers
    _LAPACK = None
try:
    from numpy._core._ufunc_config import _extobj_contextvar as _ERRSTATE
    from numpy._core.umath import _make_extobj

    _RAISE_INVALID = _make_extobj(invalid="raise", over="ignore", divide="ignore", under="ignore")
except (ImportError, TypeError):  # pragma: no cover - another numpy: np.errstate
    _ERRSTATE = None


def _lapack(name: str, *args):
    """``numpy.linalg._umath_linalg.<name>(*args)`` in float64, with the errors of the public wrapper
    (LinAlgError where it raises one)."""
    sig = "d->dd" if name == "eigh_lo" else ("d->d" if name == "eigvalsh_lo" else "dd->d")
    try:
        if _ERRSTATE is None:
            with np.errstate(invalid="raise", over="ignore", divide="ignore", under="ignore"):
                return getattr(_LAPACK, name)(*args, signature=sig)
        token = _ERRSTATE.set(_RAISE_INVALID)
        try:
            return getattr(_LAPACK, name)(*args, signature=sig)
        finally:
            _ERRSTATE.reset(token)
    except FloatingPointError:
        raise np.linalg.LinAlgError("Singular matrix" if name == "solve" else "Eigenvalues did not converge") from None


def _eigh(A: np.ndarray):
    """``numpy.linalg.eigh(A)`` (eigenvalues, eigenvectors) of stacked symmetric ``A``, bit for bit."""
    return np.linalg.eigh(A) if _LAPACK is None else _lapack("eigh_lo", A)


def _eigvalsh(A: np.ndarray) -> np.ndarray:
    """``numpy.linalg.eigvalsh(A)`` of stacked symmetric ``A``, bit for bit."""
    return np.linalg.eigvalsh(A) if _LAPACK is None else _lapack("eigvalsh_lo", A)


def _norms(V: np.ndarray, axis: int = -1, keepdims: bool = False) -> np.ndarray:
    """``numpy.linalg.norm(V, axis=axis, keepdims=keepdims)`` of a real array: the square root of the
    reduced squares, the wrapper's own formula without its argument handling (bit for bit)."""
    return np.sqrt(np.add.reduce(V * V, axis=axis, keepdims=keepdims))


def _solve(M: np.ndarray, R: np.ndarray, split: int | None = None) -> np.ndarray:
    """The solutions of the systems ``M`` (N, n, n) for ``R`` (N, n, r), by least squares (pinv) if one
    is singular; with ``split``, the rows before it and those from it apart when one is (each group's
    solutions those of a call on it alone).  LAPACK's ``gesv`` solves each system on its own, so a
    system's solution does not depend on the others in the call (as long as none is singular)."""
    try:
        return np.linalg.solve(M, R) if _LAPACK is None else _lapack("solve", M, R)
    except np.linalg.LinAlgError:
        if split is None or not 0 < split < len(M):
            return np.linalg.pinv(M) @ R
        return np.concatenate([_solve(M[:split], R[:split]), _solve(M[split:], R[split:])])


class _SupportSystems:
    """The KKT solutions of the simplex QP restricted to supports ``W`` (N, k) (boolean), given ``ng`` =
    -g (N, k): lambda (N, k) (zero off the support) and tau (N,).  ``Kb`` (N, k + 1, k + 1) is the
    bordered matrix ``[[K, -1], [1, 0]]`` (:func:`_simplex_qp`): the system is its rows and columns on
    the support, the identity off it.  One instance per QP: the masks, the matrices and the right-hand
    sides are formed in buffers allocated once (the same products and sums as forming them anew: the
    same systems bit for bit)."""

    def __init__(self, ng: np.ndarray, Kb: np.ndarray, split: int | None = None):
        N, k = ng.shape
        self.ng, self.Kb, self.split, self.k = ng, Kb, split, k
        self.We = np.ones((N, k + 1))  # the support and the border row (always on)
        self.Wk = self.We[:, :k]
        self.mask = np.empty((N, k + 1, k + 1))
        self.M = np.empty((N, k + 1, k + 1))
        self.diag = self.M.reshape(N, -1)[:, :(k + 1) * k:k + 2]  # the first k diagonal entries
        self.rhs = np.ones((N, k + 1, 1))
        self.rhs_k = self.rhs[:, :k, 0]

    def __call__(self, W: np.ndarray):
        We, Wk, M, k = self.We, self.Wk, self.M, self.k
        Wk[...] = W
        np.multiply(We[:, :, None], We[:, None, :], out=self.mask)
        np.multiply(self.Kb, self.mask, out=M)
        self.diag += _1 - Wk  # the identity off the support
        np.multiply(self.ng, Wk, out=self.rhs_k)
        sol = _solve(M, self.rhs, self.split)[..., 0]  # a singular support: least squares
        return sol[:, :k], sol[:, k]


def _simplex_qp(g: np.ndarray, Kq: np.ndarray, guess: np.ndarray, tol: float = 1e-12, split: int | None = None):
    r"""min over the simplex of :math:`g^T\lambda + \frac12\lambda^T K\lambda` for each row (``g``
    (N, k), ``K`` (N, k, k) PSD) by a primal active-set method, all rows at once, from the supports
    ``guess`` (N, k) (boolean; from the best vertex where its solution is not feasible).  Returns
    (lambda (N, k), tau (N,)), with :math:`\tau` the common value of :math:`g + K\lambda` on the support."""
    N, k = g.shape
    rows = np.arange(N)
    Kr = Kq.copy()
    # (the diagonal as a strided view: the same sums as through its indices)
    Kr.reshape(N, -1)[:, ::k + 1] += _c(1e-13) * np.maximum(np.diagonal(Kq, axis1=1, axis2=2).max(axis=1), _TINY)[:, None]
    Kb = np.zeros((N, k + 1, k + 1))  # bordered: [[Kr, -1], [1, 0]]
    Kb[:, :k, :k] = Kr
    Kb[:, :k, k] = -1.0
    Kb[:, k, :k] = 1.0
    ng = -g
    kkt = _SupportSystems(ng, Kb, split)
    ntol = _c(-tol)
    thr = ntol * np.maximum(np.abs(g).max(axis=1), _TINY)
    vmin = g.argmin(axis=1)
    W = guess & True
    empty = ~W.any(axis=1)
    W[rows[empty], vmin[empty]] = True
    # a feasible start: drop the most negative multiplier of the guess until its solution is
    # feasible (a single index always is); ``cand`` is always the solution on the current ``W``
    for _ in range(k):
        cand, tau = kkt(W)
        bad = np.where(W, cand, _INF)
        jn = bad.argmin(axis=1)
        neg = bad[rows, jn] < ntol
        if not np.logical_or.reduce(neg):
            break
        W[rows[neg], jn[neg]] = False
        empty = ~W.any(axis=1)
        W[rows[empty], vmin[empty]] = True
    else:
        cand, tau = kkt(W)
    lam = np.where(W, np.maximum(cand, _0), _0)
    live = np.ones(N, dtype=bool)  # not done
    tau_f = np.zeros(N)
    for step in range(4 * k + 4):
        if step:
            cand, tau = kkt(W)
        okW = (~W | (cand >= ntol)).all(axis=1) & live
        lam = np.where(okW[:, None], np.maximum(cand, _0), lam)
        mult = g + np.einsum("nij,nj->ni", Kr, lam) - tau[:, None]
        mult[W] = np.inf
        j = mult.argmin(axis=1)
        opt = okW & (mult[rows, j] >= thr)
        tau_f = np.where(opt, tau, tau_f)
        nopt = ~opt
        live &= nopt
        W[rows, j] |= okW & nopt  # add the most negative multiplier
        # not feasible on W: move towards its solution until a component reaches 0, drop it
        back = live & ~okW
        if np.logical_or.reduce(back):
            dlt = cand - lam
            neg = W & (dlt < _0)
            steps = np.where(neg, lam / np.where(neg, -dlt, _1), _INF)
            j2 = steps.argmin(axis=1)
            a = np.minimum(steps[rows, j2], _1)
            moved = np.maximum(lam + a[:, None] * dlt, _0)
            moved[rows, j2] = 0.0
            lam = np.where(back[:, None], moved, lam)
            W[rows[back], j2[back]] = False
        if not np.logical_or.reduce(live):
            break
    tau_f = np.where(live, tau, tau_f)
    lam = np.where(W, lam, _0)
    return lam / np.maximum(lam.sum(axis=1), _TINY)[:, None], tau_f


def _model_hessian(Wi: np.ndarray, p: np.ndarray, w: np.ndarray, on: np.ndarray, scale: float):
    """The positive definite matrix ``B`` (n, 5, 5) of the subproblem: minus the Lagrangian Hessian
    ``sum_i w_i W_i``, augmented on the span of the active gradients' differences (this does not change
    the step when the active set ``on`` is right: only the curvature along the active manifold matters),
    then shifted to be positive definite (the trust radius of :func:`sqp` limits the steps)."""
    Wl = np.einsum("nk,nkac->nac", w, Wi)
    Bm = _c(-0.5) * (Wl + np.swapaxes(Wl, 1, 2))
    wt = np.where(on, w, _0)
    wt = wt / np.maximum(wt.sum(axis=1, keepdims=True), _TINY)
    pbar = np.einsum("nk,nka->na", wt, p)
    Dv = (p - pbar[:, None]) * on[..., None]
    ev, evec = _eigh(np.einsum("nka,nkb->nab", Dv, Dv))
    span = (ev > _c(1e-20) * np.maximum(ev[:, -1:], _TINY)) & (ev > _0)
    YY = np.einsum("nai,ni,nbi->nab", evec, span.astype(float), evec)
    n = len(Bm)
    # (the sum over the two trailing axes of a contiguous array as over one: the same pairwise sum)
    sig = _2 * np.sqrt((Bm * Bm).reshape(n, -1).sum(axis=1)) + _c(1e-8 * scale)  # >= twice the spectral norm
    Bm = Bm + sig[:, None, None] * YY
    emin = _eigvalsh(Bm)[:, 0]
    shift = np.where(emin <= _0, _c(1e-10 * scale) - emin, _0)
    return Bm + shift[:, None, None] * _eye(Bm.shape[-1])


_UPPER: dict[int, np.ndarray] = {}


def _upper(n: int) -> np.ndarray:
    """The boolean (n, n) mask of the entries above the diagonal (``np.triu(ones, 1)``; formed once per ``n``)."""
    a = _UPPER.get(n)
    if a is None:
        a = _UPPER[n] = np.triu(np.ones((n, n), dtype=bool), 1)
        a.flags.writeable = False
    return a


def sqp(D: FaceData, U0: np.ndarray, rho: float, scale: float, *, max_iter: int = 60, max_active: int = 8,
        tol: float = 1e-15, grid: int = 48, hopeless: float = 2.0, meet: float = 1e-4, spare_from: int | None = None,
        merge: float = 0.1, audition_from: int | None = None, audition_keep: int = 0,
        audition_apart: float = 0.15) -> SQPResult:
    r"""Local maxima of :math:`\min_i g_i(u)` on the unit sphere from the rows of ``U0`` (N, 6), all
    starts iterated together (see the module docstring).

    A start is abandoned when it is below the best converged value by more than ``hopeless`` times
    what it could gain in the iterations left, at the gain its subproblem predicts or at its rate of
    progress over the last three iterations (it cannot catch up within the budget); when only the rate
    condemns it (its model predicts the gain to catch up, but the steps do not follow: the model fails
    at a non-smooth point) it is flagged ``stalled`` too, a start for a solver that handles the kink
    (graspkit.robustness._planar_polish: the joint solver).  A start that met
    another one, or came within ``meet`` of a converged end point (it is converging to it), is
    stopped as abandoned too.

    ``spare_from``: the starts from this index on are spares, iterated side by side with the others
    (in the same calls) but unseen by them: the others' tests compare them only with each other, so
    their paths are those without the spares (to rounding: a batch of another size rounds otherwise).
    A spare is abandoned against every converged start, and abandoned too once within ``merge`` of
    another start's point at least as high (ties: the first) or within ``meet`` of a converged end
    point: it is in a basin searched already; once the others are done, it stops unless it is above
    all of them (so that the spares cost little more than their share of the others' iterations).

    ``audition_from``: the starts from this index on (spares too, after the others) audition for
    ``audition_keep`` places: they take the first iteration with the others, then the best ``audition_keep`` of
    them by their value after it (ties: the first), each more than ``audition_apart`` rad from the others kept
    (at their starting points), go on as spares, and the rest are abandoned.  One SQP step says more of where
    a start's ascent ends than its value does (graspkit.robustness._LOOKAHEAD_SPARES), and taken in the
    others' calls it costs little more than their share of one iteration."""
    U = np.asarray(U0, dtype=float)
    U = U / _norms(U, axis=1, keepdims=True)
    N, m = len(U), D.m
    first = N if spare_from is None else min(int(spare_from), N)  # the spares: from here on
    aud = N if audition_from is None else max(min(int(audition_from), N), first)  # the auditions: from here on
    U_start = U[aud:].copy()
    G, X = margins(D, U, rho, grid, split=first)
    val = G.min(axis=1)
    k = min(m, max_active)
    lam = np.zeros((N, m))
    lam[np.arange(N), G.argmin(axis=1)] = 1.0
    radius = np.full(N, np.inf)
    live = np.ones(N, dtype=bool)
    conv = np.zeros(N, dtype=bool)
    gave_up = np.zeros(N, dtype=bool)
    stalled = np.zeros(N, dtype=bool)
    iters = np.zeros(N, dtype=int)
    eye5 = _eye(5)
    fails = np.zeros(N, dtype=int)
    spare = np.arange(N) >= first
    hist = np.empty((N, max_iter + 1))  # the value after each iteration
    hist[:, 0] = val
    for it in range(max_iter):
        if first < N and not _any(live[:first]):
            # the others done: a spare goes on only while above all of them (it runs in their calls)
            trail = live & spare & (val <= val[:first].max())
            live[trail] = False
            gave_up[trail] = True
        idx = live.nonzero()[0]
        if len(idx) == 0:
            break
        n = len(idx)
        rows = np.arange(n)[:, None]
        u, g, v0 = U[idx], G[idx], val[idx]
        ns = int((idx < first).sum())  # the non-spare rows of this iteration (they come first)
        grad, hess, smooth = margin_derivatives(D, u, X[idx], rho, split=ns)
        Q = _tangent_bases(u)
        sel = g.argsort(axis=1)[:, :k]
        gs, ls, sm = g[rows, sel], lam[idx][rows, sel], smooth[rows, sel]
        grs = grad[rows, sel]
        p = np.einsum("nkj,nja->nka", grs, Q)
        Wi = np.einsum("nja,nkjb,nbc->nkac", Q, hess[rows, sel], Q) - np.einsum("nkj,nj->nk", grs, u)[..., None, None] * eye5
        fin = np.isfinite(Wi).reshape(n, k, -1).all(axis=2)
        Wi = np.where((sm & fin)[..., None, None], Wi, _0)
        bad = ~np.isfinite(p).reshape(n, -1).all(axis=1) | ~np.isfinite(gs).all(axis=1)
        anybad = _any(bad)
        if anybad:  # non-finite derivatives (a degenerate point): handed to the fallback
            live[idx[bad]] = False
            p = np.where(bad[:, None, None], 0.0, p)
            gs = np.where(bad[:, None], 0.0, gs)
        # the subproblem with the Lagrangian Hessian at the current multipliers ls (those of the
        # last accepted step's subproblem, or of a failed one: see the update below)
        lon = ls > _c(1e-9)
        B = _model_hessian(Wi, p, ls * sm, lon, scale)
        # (a shift lost to rounding, a huge Hessian: least squares)
        BinvP = _solve(B, np.swapaxes(p, 1, 2), ns)  # (n, 5, k)
        Kq = p @ BinvP
        lq, tau = _simplex_qp(gs, _HALF * (Kq + np.swapaxes(Kq, 1, 2)), lon, split=ns)
        d = np.einsum("nak,nk->na", BinvP, lq)
        pred = tau - _HALF * np.einsum("na,nab,nb->n", d, B, d) - v0
        if anybad:
            pred = np.where(bad, 0.0, pred)
            d = np.where(bad[:, None], 0.0, d)
        # converged: no predicted gain; or the steps failed down to a tiny radius with a gain predicted
        # at the level of rounding.  A predicted gain below -1e-9 x scale is not a convergence: the
        # exact subproblem's gain is >= 0 (d = 0 is feasible), so it is the rounding of an
        # ill-conditioned one (a nearly linear model: B's smallest eigenvalue at its floor, a step of
        # ~1e9); the lane steps on, within its trust radius.  Flagged converged, such a point was not
        # stationary (seeded grasp 36 at rho 0.5: 2-4 of every 24 random starts, from whose ends the
        # joint solver rose by 0.3-0.85, KKT residuals ~1 x scale) and lowered the bar for abandoning
        # the other starts.
        sane = pred >= _c(-1e-9 * scale)
        stop = sane & ((pred <= _c(tol * scale)) | (_norms(d, axis=1) <= _c(1e-13)) |
                       ((radius[idx] < _c(1e-12)) & (pred <= _c(1e-12 * scale))))
        if _any(stop):
            ok = (sm | (lq <= _c(1e-12))).all(axis=1) & ~bad
            conv[idx[stop]] = ok[stop]
            live[idx[stop]] = False
        if _any(conv):
            # cannot catch up with the best converged start within the iteration budget, at the
            # predicted gain or at the recent rate of progress, with a margin of ``hopeless``
            left = max_iter - it
            rate = (v0 - hist[idx, max(it - 3, 0)]) / max(min(it, 3), 1) if it >= 3 else np.full(len(idx), np.inf)
            by_model = _c(hopeless * max_iter) * np.maximum(pred, _0)
            reach = np.minimum(by_model, _c(hopeless * left) * np.maximum(rate, _0))
            # (the others against the others' converged starts alone, the spares against all)
            cp = conv & ~spare
            behind = np.where(spare[idx], val[conv].max(), val[cp].max(initial=-np.inf)) - v0
            far = ~stop & (behind > reach)
            # dropped by its rate of progress alone, while its model predicts enough gain to catch up:
            # the model is wrong there (a non-smooth point), which says nothing of the basin
            stalled[idx[far & (behind <= by_model)]] = True
            gave_up[idx[far]] = True
            live[idx[far]] = False
            stop = stop | far
        go = ~stop
        if not _any(go):
            break
        gi = idx[go]
        iters[gi] += 1
        # the step, shortened to the trust radius; its predicted gain on the model
        nd = _norms(d[go], axis=1)
        alpha = np.minimum(_1, radius[gi] / np.maximum(nd, _TINY))
        ds = d[go] * alpha[:, None]
        pr = (gs[go] + np.einsum("nka,na->nk", p[go], ds)).min(axis=1) - _HALF * np.einsum("na,nab,nb->n", ds, B[go], ds) - v0[go]
        un = u[go] + np.einsum("nab,nb->na", Q[go], ds)
        un /= _norms(un, axis=1, keepdims=True)
        Gn, Xn = margins(D, un, rho, grid, split=int((gi < first).sum()))
        vn = Gn.min(axis=1)
        gain = vn - v0[go]
        take = gain > _0
        good = take & (gain >= _c(0.1) * pr)
        t = gi[take]
        U[t], G[t], X[t], val[t] = un[take], Gn[take], Xn[take], vn[take]
        # the multipliers of the model: those of the last good step's subproblem, or, after a second
        # failed step in a row, those of the failed subproblem.  Built from stale multipliers with a
        # wrong active set, the model can be nearly linear and its subproblem ill-conditioned (on the
        # wedge at rho 0.1 the dual matrix's condition number was ~1e19): its solution is lost to
        # rounding, and the same failed step came back at every radius down to the floor (23
        # iterations, then the joint solver; now 6 iterations to the same optimum, 2.9e-11 higher)
        fails[gi] = np.where(good, 0, fails[gi] + 1)
        upd = good | (fails[gi] >= 2)
        lg = gi[upd]
        lam[lg] = 0.0
        sg = sel[go][upd]
        lam[lg[:, None], sg] = lq[go][upd]
        # trust radius: a quarter of a failed step; doubled after a good step that it limited
        rad = radius[gi]
        rd = np.where(good, np.where((gain >= _c(0.75) * pr) & (alpha < _1), _2 * rad, rad), _c(0.25) * nd * alpha)
        radius[gi] = rd
        live[gi[rd < _c(1e-16)]] = False
        hist[:, it + 1] = val
        if it == 0 and aud < N:
            _keep_auditions(val[aud:], U_start, live[aud:], gave_up[aud:], audition_keep, audition_apart)
        # starts that met (each other, or a converged end point): keep the first
        li = (live & ~spare).nonzero()[0]
        if len(li) > 1:
            dd = _norms(U[li][:, None] - U[li][None], axis=2)
            dup = ((dd < _c(1e-9)) & _upper(len(li))).any(axis=0)  # (np.triu(., 1) as a mask)
            live[li[dup]] = False
            gave_up[li[dup]] = True
        li = (live & ~spare).nonzero()[0]
        if len(li) and (conv & ~spare).any():
            near = (_norms(U[li][:, None] - U[conv & ~spare][None], axis=2) < meet).any(axis=1)
            live[li[near]] = False
            gave_up[li[near]] = True
        si = (live & spare).nonzero()[0]
        if len(si):  # a spare within merge of another start's point at least as high: a basin searched already
            d = _norms(U[si][:, None] - U[None], axis=2)
            higher = (val[None, :] > val[si][:, None]) | ((val[None, :] == val[si][:, None]) &
                                                          (np.arange(N)[None, :] < si[:, None]))
            close = ((d < merge) & higher).any(axis=1)
            if conv.any():
                close |= (_norms(U[si][:, None] - U[conv][None], axis=2) < meet).any(axis=1)
            live[si[close]] = False
            gave_up[si[close]] = True
    return SQPResult(U, val, G, X, conv, iters, gave_up, stalled)
