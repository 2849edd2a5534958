"""A frozen copy of graspkit/_alg1_planar.py as of commit 75eecd1 (its docstring left out): the reference
forms for tests/test_alg1_planar_exact_forms.py, whose cheaper forms in the module must give these values bit
for bit.  Not a test module; not to be edited."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["FaceData", "face_data", "coefficients", "values", "margins", "margin_upper_bounds", "margin_derivatives", "sqp",
           "SQPResult"]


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
    """

    rows: np.ndarray
    flat: np.ndarray
    code: np.ndarray
    alpha: np.ndarray
    spin_e: np.ndarray
    spin_l: np.ndarray
    friction: np.ndarray  # indices of the contacts with friction (code != 0)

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
                   split: int | None = None):
    """Local maxima of zeta on the circle ||x|| = rho for the contacts with friction: the one near the
    best of ``grid`` equally spaced angles (safeguarded Newton), and the kinks of ``F`` (the circle point
    nearest to a hard contact's apex; the angles where SFCl's two branches meet): angles (N, mf, 4).
    The Newton iteration stops when its largest step is below ``tol``; with ``split``, for the rows
    before it and those from it apart (each group's angles those of a call on it alone)."""
    f = D.friction
    a0, a1, a2, b1, b2, s = C[:, :, f]
    al = D.alpha[f]
    beta = (D.spin_e[f] * s) ** 2
    gam = (D.spin_l[f] * s) ** 2
    P0 = b1 * b1 + b2 * b2 + (s * rho) ** 2
    Pc, Ps = 2.0 * rho * s * b2, -2.0 * rho * s * b1
    A1, A2 = rho * a1, rho * a2
    th, cg, sg = _grid(grid)
    V = a0[..., None] + A1[..., None] * cg + A2[..., None] * sg - np.sqrt(np.maximum(
        al[:, None] * (P0[..., None] + Pc[..., None] * cg + Ps[..., None] * sg) + beta[..., None], gam[..., None]))
    t0 = th[np.argmax(V, axis=-1)]
    h = 2.0 * np.pi / grid
    lo, hi, t = t0 - h, t0 + h, t0
    N = t.shape[0]
    cut = split if split is not None and 0 < split < N else N
    groups = [slice(0, cut)] + ([slice(cut, N)] if cut < N else [])
    act = np.ones(N, dtype=bool)  # the rows of the groups still iterating
    for _ in range(iters):
        c, sn = np.cos(t), np.sin(t)
        P = P0 + Pc * c + Ps * sn
        dP = Ps * c - Pc * sn
        W = al * P + beta
        smooth = W > gam
        F = np.sqrt(np.maximum(W, 1e-200))
        F2, aldP = 2.0 * F, al * dP
        dF = np.where(smooth, aldP / F2, 0.0)
        ddF = np.where(smooth, al * (P0 - P) / F2 - aldP ** 2 / (4.0 * F ** 3), 0.0)
        d1 = A2 * c - A1 * sn - dF
        d2 = -(A1 * c + A2 * sn) - ddF
        up = d1 > 0
        lo = np.where(up, t, lo)
        hi = np.where(up, hi, t)
        neg = d2 < 0
        newton = t - d1 / np.where(neg, d2, -1.0)
        tn = np.where(neg & (newton >= lo) & (newton <= hi), newton, 0.5 * (lo + hi))
        if len(groups) == 1:
            step = np.abs(tn - t).max()
            t = tn
            if step <= tol:
                break
            continue
        steps = np.abs(tn - t)
        t = np.where(act[:, None], tn, t)  # (a stopped group's brackets move on, unused)
        for g in groups:
            if act[g].any() and steps[g].max() <= tol:
                act[g] = False
        if not act.any():
            break
    # kinks: the apex x = J b / s of a hard contact projected on the circle; SFCl where
    # alpha P(theta) = gamma, P = P0 + R cos(theta - psi)
    t_apex = np.arctan2(b1, -b2) + np.where(s < 0, np.pi, 0.0)
    sfcl = D.code[f] == 3
    out = np.empty(t.shape + (4,))
    out[..., 0], out[..., 1] = t0, t
    if sfcl.any():
        R = np.hypot(Pc, Ps)
        psi = np.arctan2(Ps, Pc)
        cosk = np.clip((gam / np.where(al > 0, al, 1.0) - P0) / np.where(R > 0, R, 1.0), -1.0, 1.0)
        dk = np.arccos(cosk)
        out[..., 2] = np.where(sfcl, psi + dk, t_apex)
        out[..., 3] = np.where(sfcl, psi - dk, t_apex)
    else:
        out[..., 2] = out[..., 3] = t_apex
    return out


def margins(D: FaceData, U: np.ndarray, rho: float, grid: int = 48, iters: int = 16, split: int | None = None):
    """g_i(u) = max over the disc ||x|| <= rho of zeta_i(u, x) for motions ``U`` (N, 6): the values
    (N, m) and the maximisers x (N, m, 2) (in-face offsets along the nominal (o_i, t_i))."""
    C = coefficients(D, U, split)
    N, m = C.shape[1:]
    if rho == 0.0:
        z = np.zeros((N, m))
        return values(D, C, z, z), np.zeros((N, m, 2))
    a0, a1, a2 = C[0], C[1], C[2]
    # the maximiser of the linear part on the circle: exact for frictionless contacts
    na = np.hypot(a1, a2)
    pos = na > 0
    r_na = np.where(pos, rho / np.where(pos, na, 1.0), 0.0)
    X = np.empty((N, m, 2))
    X1, X2 = X[..., 0], X[..., 1]
    np.multiply(a1, r_na, out=X1)
    np.multiply(a2, r_na, out=X2)
    G = a0 + a1 * X1 + a2 * X2
    f = D.friction
    if len(f) == 0:
        return G, X
    a0, a1, a2, b1, b2, s = C[:, :, f]
    code, al, se, sl = D.code[f], D.alpha[f], D.spin_e[f], D.spin_l[f]
    beta, gam = (se * s) ** 2, (sl * s) ** 2

    tc = _circle_search(D, C, rho, grid, iters, split=split)  # the circle's local maximum and kinks (N, mf, 4)
    # the unconstrained maximiser: y = b + s J x maximises L.y - F(|y|), L = J a / s
    ok = np.abs(s) > 1e-300
    ss = np.where(ok, s, 1.0)
    L1, L2 = -a2 / ss, a1 / ss
    nL = np.hypot(L1, L2)
    mu = np.sqrt(al)
    below = nL < mu
    ams = np.abs(s)
    tq = np.where(code == 2, se * ams * nL / (mu * np.sqrt(np.maximum(mu * mu - nL * nL, 1e-300))), 0.0)
    tq = np.where(code == 3, sl * ams / mu, tq)
    tq = np.where(below, tq, 0.0)
    nLs = np.where(nL > 0, nL, 1.0)
    v1, v2 = tq * L1 / nLs - b1, tq * L2 / nLs - b2
    xs1, xs2 = v2 / ss, -v1 / ss  # x = J^T (y - b) / s
    inside = ok & below & (xs1 * xs1 + xs2 * xs2 <= rho * rho)
    # every candidate at once (N, mf, 7): the linear part's maximiser, the centre, the circle's
    # points, the unconstrained maximiser; the first best is kept
    K1 = np.empty(tc.shape[:-1] + (7,))
    K2 = np.empty_like(K1)
    K1[..., 0], K2[..., 0] = X1[:, f], X2[:, f]
    K1[..., 1] = K2[..., 1] = 0.0
    np.multiply(rho, np.cos(tc), out=K1[..., 2:6])
    np.multiply(rho, np.sin(tc), out=K2[..., 2:6])
    K1[..., 6], K2[..., 6] = np.where(inside, xs1, 0.0), np.where(inside, xs2, 0.0)
    e1, e2 = b1[..., None] - s[..., None] * K2, b2[..., None] + s[..., None] * K1
    V = a0[..., None] + a1[..., None] * K1 + a2[..., None] * K2 - np.sqrt(np.maximum(
        al[:, None] * (e1 * e1 + e2 * e2) + beta[..., None], gam[..., None]))
    j = np.argmax(V, axis=-1).ravel() + 7 * np.arange(V.size // 7)  # flat indices of the first best
    G[:, f] = V.reshape(-1)[j].reshape(s.shape)
    X[:, f, 0] = K1.reshape(-1)[j].reshape(s.shape)
    X[:, f, 1] = K2.reshape(-1)[j].reshape(s.shape)
    return G, X


def margin_upper_bounds(D: FaceData, U: np.ndarray, rho: float) -> np.ndarray:
    r"""Closed-form upper bounds (N, m) of :math:`g_i(u) = \max_{\|x\|\le\rho}\zeta_i` for motions ``U``
    (N, 6): each term maximised on its own, :math:`a_0 + \rho\|a\| - F(q_{min}, s)` with
    :math:`q_{min} = \max(0, \|b\| - |s|\rho) \le \|b + sJx\|` (``F`` is non-decreasing in ``q``).
    Exact for a frictionless contact; a few matrix operations for any number of motions."""
    a0, a1, a2, b1, b2, s = coefficients(D, U)
    qmin = np.maximum(np.hypot(b1, b2) - np.abs(s) * rho, 0.0)
    F = np.sqrt(np.maximum(D.alpha * qmin * qmin + (D.spin_e * s) ** 2, (D.spin_l * s) ** 2))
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
    R0, R1, R2, R3, R4, R5 = D.rows  # each (m, 6)
    a0, a1, a2, b1, b2, s = coefficients(D, U, split)  # each (N, m)
    x1, x2 = X[..., 0], X[..., 1]
    e1, e2 = b1 - s * x2, b2 + s * x1
    q2 = e1 * e1 + e2 * e2
    beta = (D.spin_e * s) ** 2
    gam = (D.spin_l * s) ** 2
    cone = D.alpha * q2 + beta >= gam  # the friction-cone branch (else SFCl's spin branch, F = mu_s |s|)
    sa = np.where(cone, np.sqrt(D.alpha), 0.0)
    se = np.where(cone, D.spin_e, D.spin_l)
    z0, z1, z2 = sa * e1, sa * e2, se * s  # z = K u
    F = np.sqrt(z0 * z0 + z1 * z1 + z2 * z2)
    hasF = F > 0
    invF = np.where(hasF, 1.0 / np.where(hasF, F, 1.0), 0.0)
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
    P00, P11, P22 = (1.0 - h0 * h0)[..., None], (1.0 - h1 * h1)[..., None], (1.0 - h2 * h2)[..., None]
    PK0 = (P00 * K0 + P01 * K1 + P02 * K2) * iF
    PK1 = (P01 * K0 + P11 * K1 + P12 * K2) * iF
    PK2 = (P02 * K0 + P12 * K1 + P22 * K2) * iF
    f_uu = -(K0[..., :, None] * PK0[..., None, :] + K1[..., :, None] * PK1[..., None, :] + K2[..., :, None] * PK2[..., None, :])
    scale_F = np.einsum("nmkj,nj->nm", np.abs(K), np.abs(U)) + 1e-300
    at_apex = (sa > 0) & (F <= kink_rtol * scale_F)
    tq, sp = np.sqrt(D.alpha * q2), D.spin_l * np.abs(s)
    at_kink = (D.code == 3) & (np.abs(tq - sp) <= kink_rtol * (tq + sp + 1e-300))  # SFCl: both branches equal
    if rho == 0.0:
        return grad, 0.5 * (f_uu + np.swapaxes(f_uu, -1, -2)), ~at_apex & ~at_kink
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
    on_circle = x1 * x1 + x2 * x2 >= rho * rho * (1 - 1e-10)
    # the circle: chart theta, x' = v = J x, x'' = -x
    v = np.empty((N, m, 2))
    np.negative(x2, out=v[..., 0])
    v[..., 1] = x1
    f_tt = np.einsum("nmc,nmcd,nmd->nm", v, f_xx, v) - (f_x[..., 0] * x1 + f_x[..., 1] * x2)
    f_ut = f_ux[..., 0] * v[..., 0, None] + f_ux[..., 1] * x1[..., None]
    sft = np.where(f_tt < 0, f_tt, -1.0)
    hess = f_uu - f_ut[..., :, None] * f_ut[..., None, :] / sft[..., None, None]
    # inside: the 2 x 2 chart
    det = h11 * h22 - h12 * h21
    nd = (h11 < 0) & (det > 0)
    inside = ~on_circle
    if inside.any():
        sdet = np.where(nd, det, 1.0)
        inv = np.empty((N, m, 2, 2))
        np.divide(h22, sdet, out=inv[..., 0, 0])
        np.divide(-h12, sdet, out=inv[..., 0, 1])
        np.divide(-h21, sdet, out=inv[..., 1, 0])
        np.divide(h11, sdet, out=inv[..., 1, 1])
        h_in = f_uu - np.einsum("nmjc,nmcd,nmkd->nmjk", f_ux, inv, f_ux)
        hess = np.where(on_circle[..., None, None], hess, h_in)
    # a hard contact at its apex inside: g = a0 + (a2 b1 - a1 b2) / s
    apex = at_apex & (D.code == 1) & inside
    # SFCl at its kink inside the disc: the maximiser is x_a + (mu_s / mu) a / |a| on the kink circle
    # |x - x_a| = mu_s / mu about the apex x_a (the spin branch is linear inside it, the cone
    # branch falls faster than a^T x outside it when |a| < mu |s|), so
    # g = a0 + (a2 b1 - a1 b2) / s + (mu_s / mu) |a| - mu_s |s|, smooth where |a| > 0
    na = np.hypot(a1, a2)
    kink_in = at_kink & inside & (na > 1e-12 * scale_F) & (np.abs(s) > 1e-12 * scale_F)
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
            ratio = np.where(D.alpha > 0, D.spin_l / np.sqrt(np.where(D.alpha > 0, D.alpha, 1.0)), 0.0)
            ina = 1.0 / np.where(kink_in, na, 1.0)
            ga = a1[..., None] * R1 + a2[..., None] * R2  # grad of |a|^2 / 2
            g_kink = g_apex + (ratio * ina)[..., None] * ga - (D.spin_l * np.sign(s))[..., None] * R5
            RA = R1[:, :, None] * R1[:, None, :] + R2[:, :, None] * R2[:, None, :]
            h_kink = h_apex + (ratio * ina)[..., None, None] * (RA - ga[..., :, None] * ga[..., None, :] * (ina * ina)[..., None, None])
            grad = np.where(kink_in[..., None], g_kink, grad)
            hess = np.where(kink_in[..., None, None], h_kink, hess)
    smooth = np.where(on_circle, (f_tt < 0) & ~at_apex, nd | apex)
    smooth &= ~(apex & (np.abs(s) <= 1e-12 * scale_F))
    # SFCl elsewhere at its kink (both branches of the max equal): not twice differentiable
    smooth = np.where(kink_in, True, smooth & ~at_kink)
    return grad, 0.5 * (hess + np.swapaxes(hess, -1, -2)), smooth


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


def _tangent_bases(U: np.ndarray) -> np.ndarray:
    """Orthonormal bases (N, 6, 5) of the complements of unit rows of ``U`` (N, 6) (Householder)."""
    N, w = U.shape
    k = np.argmax(np.abs(U), axis=1)
    rows = np.arange(N)
    V = U.copy()
    V[rows, k] += np.where(U[rows, k] >= 0, 1.0, -1.0)
    H = np.eye(w)[None] - V[:, :, None] * V[:, None, :] * (2.0 / (V * V).sum(axis=1))[:, None, None]
    keep = np.ones((N, w), dtype=bool)
    keep[rows, k] = False
    return H.transpose(0, 2, 1)[keep].reshape(N, w - 1, w).transpose(0, 2, 1)


def _solve(M: np.ndarray, R: np.ndarray, split: int | None = None) -> np.ndarray:
    """The solutions of the systems ``M`` (N, n, n) for ``R`` (N, n, r), by least squares (pinv) if one
    is singular; with ``split``, the rows before it and those from it apart when one is (each group's
    solutions those of a call on it alone)."""
    try:
        return np.linalg.solve(M, R)
    except np.linalg.LinAlgError:
        if split is None or not 0 < split < len(M):
            return np.linalg.pinv(M) @ R
        return np.concatenate([_solve(M[:split], R[:split]), _solve(M[split:], R[split:])])


def _support_kkt(ng: np.ndarray, Kb: np.ndarray, W: np.ndarray, split: int | None = None):
    """The KKT solutions of the simplex QP restricted to the supports ``W`` (N, k) (boolean), given
    ``ng`` = -g (N, k): lambda (N, k) (zero off the support) and tau (N,).  ``Kb`` (N, k + 1, k + 1)
    is the bordered matrix ``[[K, -1], [1, 0]]`` (:func:`_simplex_qp`): the system is its rows and
    columns on the support, the identity off it."""
    N, k = ng.shape
    We = np.ones((N, k + 1))
    Wk = We[:, :k]
    Wk[...] = W
    M = Kb * (We[:, :, None] * We[:, None, :])
    M.reshape(N, -1)[:, :(k + 1) * k:k + 2] += 1.0 - Wk  # the identity off the support
    rhs = np.ones((N, k + 1, 1))
    np.multiply(ng, Wk, out=rhs[:, :k, 0])
    sol = _solve(M, rhs, split)[..., 0]  # a singular support: least squares
    return sol[:, :k], sol[:, k]


def _simplex_qp(g: np.ndarray, Kq: np.ndarray, guess: np.ndarray, tol: float = 1e-12, split: int | None = None):
    r"""min over the simplex of :math:`g^T\lambda + \frac12\lambda^T K\lambda` for each row (``g``
    (N, k), ``K`` (N, k, k) PSD) by a primal active-set method, all rows at once, from the supports
    ``guess`` (N, k) (boolean; from the best vertex where its solution is not feasible).  Returns
    (lambda (N, k), tau (N,)), with :math:`\tau` the common value of :math:`g + K\lambda` on the support."""
    N, k = g.shape
    rows = np.arange(N)
    idx = np.arange(k)
    Kr = Kq.copy()
    Kr[:, idx, idx] += 1e-13 * np.maximum(np.max(np.diagonal(Kq, axis1=1, axis2=2), axis=1), 1e-300)[:, None]
    Kb = np.zeros((N, k + 1, k + 1))  # bordered: [[Kr, -1], [1, 0]]
    Kb[:, :k, :k] = Kr
    Kb[:, :k, k] = -1.0
    Kb[:, k, :k] = 1.0
    ng = -g
    thr = -tol * np.maximum(np.max(np.abs(g), axis=1), 1e-300)
    vmin = np.argmin(g, axis=1)
    W = guess & True
    empty = ~W.any(axis=1)
    W[rows[empty], vmin[empty]] = True
    # a feasible start: drop the most negative multiplier of the guess until its solution is
    # feasible (a single index always is); ``cand`` is always the solution on the current ``W``
    for _ in range(k):
        cand, tau = _support_kkt(ng, Kb, W, split)
        bad = np.where(W, cand, np.inf)
        jn = np.argmin(bad, axis=1)
        neg = bad[rows, jn] < -tol
        if not neg.any():
            break
        W[rows[neg], jn[neg]] = False
        empty = ~W.any(axis=1)
        W[rows[empty], vmin[empty]] = True
    else:
        cand, tau = _support_kkt(ng, Kb, W, split)
    lam = np.where(W, np.maximum(cand, 0.0), 0.0)
    live = np.ones(N, dtype=bool)  # not done
    tau_f = np.zeros(N)
    for step in range(4 * k + 4):
        if step:
            cand, tau = _support_kkt(ng, Kb, W, split)
        okW = (~W | (cand >= -tol)).all(axis=1) & live
        lam = np.where(okW[:, None], np.maximum(cand, 0.0), lam)
        mult = g + np.einsum("nij,nj->ni", Kr, lam) - tau[:, None]
        mult[W] = np.inf
        j = np.argmin(mult, axis=1)
        opt = okW & (mult[rows, j] >= thr)
        tau_f = np.where(opt, tau, tau_f)
        live &= ~opt
        W[rows, j] |= okW & ~opt  # add the most negative multiplier
        # not feasible on W: move towards its solution until a component reaches 0, drop it
        back = live & ~okW
        if back.any():
            dlt = cand - lam
            neg = W & (dlt < 0)
            steps = np.where(neg, lam / np.where(neg, -dlt, 1.0), np.inf)
            j2 = np.argmin(steps, axis=1)
            a = np.minimum(steps[rows, j2], 1.0)
            moved = np.maximum(lam + a[:, None] * dlt, 0.0)
            moved[rows, j2] = 0.0
            lam = np.where(back[:, None], moved, lam)
            W[rows[back], j2[back]] = False
        if not live.any():
            break
    tau_f = np.where(live, tau, tau_f)
    lam = np.where(W, lam, 0.0)
    return lam / np.maximum(lam.sum(axis=1), 1e-300)[:, None], tau_f


def _model_hessian(Wi: np.ndarray, p: np.ndarray, w: np.ndarray, on: np.ndarray, scale: float):
    """The positive definite matrix ``B`` (n, 5, 5) of the subproblem: minus the Lagrangian Hessian
    ``sum_i w_i W_i``, augmented on the span of the active gradients' differences (this does not change
    the step when the active set ``on`` is right: only the curvature along the active manifold matters),
    then shifted to be positive definite (the trust radius of :func:`sqp` limits the steps)."""
    Wl = np.einsum("nk,nkac->nac", w, Wi)
    Bm = -0.5 * (Wl + np.swapaxes(Wl, 1, 2))
    wt = np.where(on, w, 0.0)
    wt = wt / np.maximum(wt.sum(axis=1, keepdims=True), 1e-300)
    pbar = np.einsum("nk,nka->na", wt, p)
    Dv = (p - pbar[:, None]) * on[..., None]
    ev, evec = np.linalg.eigh(np.einsum("nka,nkb->nab", Dv, Dv))
    span = (ev > 1e-20 * np.maximum(ev[:, -1:], 1e-300)) & (ev > 0)
    YY = np.einsum("nai,ni,nbi->nab", evec, span.astype(float), evec)
    sig = 2.0 * np.sqrt((Bm * Bm).sum(axis=(1, 2))) + 1e-8 * scale  # >= twice the spectral norm
    Bm = Bm + sig[:, None, None] * YY
    emin = np.linalg.eigvalsh(Bm)[:, 0]
    shift = np.where(emin <= 0, 1e-10 * scale - emin, 0.0)
    return Bm + shift[:, None, None] * np.eye(Bm.shape[-1])


def sqp(D: FaceData, U0: np.ndarray, rho: float, scale: float, *, max_iter: int = 60, max_active: int = 8,
        tol: float = 1e-15, grid: int = 48, hopeless: float = 2.0, meet: float = 1e-4, spare_from: int | None = None,
        merge: float = 0.1) -> SQPResult:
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
    all of them (so that the spares cost little more than their share of the others' iterations)."""
    U = np.asarray(U0, dtype=float)
    U = U / np.linalg.norm(U, axis=1, keepdims=True)
    N, m = len(U), D.m
    first = N if spare_from is None else min(int(spare_from), N)  # the spares: from here on
    G, X = margins(D, U, rho, grid, split=first)
    val = G.min(axis=1)
    k = min(m, max_active)
    lam = np.zeros((N, m))
    lam[np.arange(N), np.argmin(G, axis=1)] = 1.0
    radius = np.full(N, np.inf)
    live = np.ones(N, dtype=bool)
    conv = np.zeros(N, dtype=bool)
    gave_up = np.zeros(N, dtype=bool)
    stalled = np.zeros(N, dtype=bool)
    iters = np.zeros(N, dtype=int)
    eye5 = np.eye(5)
    fails = np.zeros(N, dtype=int)
    spare = np.arange(N) >= first
    hist = np.empty((N, max_iter + 1))  # the value after each iteration
    hist[:, 0] = val
    for it in range(max_iter):
        if first < N and not live[:first].any():
            # the others done: a spare goes on only while above all of them (it runs in their calls)
            trail = live & spare & (val <= np.max(val[:first]))
            live[trail] = False
            gave_up[trail] = True
        idx = np.flatnonzero(live)
        if len(idx) == 0:
            break
        n = len(idx)
        rows = np.arange(n)[:, None]
        u, g, v0 = U[idx], G[idx], val[idx]
        ns = int(np.sum(idx < first))  # the non-spare rows of this iteration (they come first)
        grad, hess, smooth = margin_derivatives(D, u, X[idx], rho, split=ns)
        Q = _tangent_bases(u)
        sel = np.argsort(g, axis=1)[:, :k]
        gs, ls, sm = g[rows, sel], lam[idx][rows, sel], smooth[rows, sel]
        grs = grad[rows, sel]
        p = np.einsum("nkj,nja->nka", grs, Q)
        Wi = np.einsum("nja,nkjb,nbc->nkac", Q, hess[rows, sel], Q) - np.einsum("nkj,nj->nk", grs, u)[..., None, None] * eye5
        fin = np.isfinite(Wi).all(axis=(2, 3))
        Wi = np.where((sm & fin)[..., None, None], Wi, 0.0)
        bad = ~np.isfinite(p).all(axis=(1, 2)) | ~np.isfinite(gs).all(axis=1)
        if bad.any():  # non-finite derivatives (a degenerate point): handed to the fallback
            live[idx[bad]] = False
            p = np.where(bad[:, None, None], 0.0, p)
            gs = np.where(bad[:, None], 0.0, gs)
        # the subproblem with the Lagrangian Hessian at the current multipliers ls (those of the
        # last accepted step's subproblem, or of a failed one: see the update below)
        B = _model_hessian(Wi, p, ls * sm, ls > 1e-9, scale)
        # (a shift lost to rounding, a huge Hessian: least squares)
        BinvP = _solve(B, np.swapaxes(p, 1, 2), ns)  # (n, 5, k)
        Kq = p @ BinvP
        lq, tau = _simplex_qp(gs, 0.5 * (Kq + np.swapaxes(Kq, 1, 2)), ls > 1e-9, split=ns)
        d = np.einsum("nak,nk->na", BinvP, lq)
        pred = tau - 0.5 * np.einsum("na,nab,nb->n", d, B, d) - v0
        if bad.any():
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
        sane = pred >= -1e-9 * scale
        stop = sane & ((pred <= tol * scale) | (np.linalg.norm(d, axis=1) <= 1e-13) |
                       ((radius[idx] < 1e-12) & (pred <= 1e-12 * scale)))
        if stop.any():
            ok = np.all(sm | (lq <= 1e-12), axis=1) & ~bad
            conv[idx[stop]] = ok[stop]
            live[idx[stop]] = False
        if conv.any():
            # cannot catch up with the best converged start within the iteration budget, at the
            # predicted gain or at the recent rate of progress, with a margin of ``hopeless``
            left = max_iter - it
            rate = (v0 - hist[idx, max(it - 3, 0)]) / max(min(it, 3), 1) if it >= 3 else np.full(len(idx), np.inf)
            by_model = hopeless * max_iter * np.maximum(pred, 0.0)
            reach = np.minimum(by_model, hopeless * left * np.maximum(rate, 0.0))
            # (the others against the others' converged starts alone, the spares against all)
            cp = conv & ~spare
            behind = np.where(spare[idx], np.max(val[conv]), np.max(val[cp], initial=-np.inf)) - v0
            far = ~stop & (behind > reach)
            # dropped by its rate of progress alone, while its model predicts enough gain to catch up:
            # the model is wrong there (a non-smooth point), which says nothing of the basin
            stalled[idx[far & (behind <= by_model)]] = True
            gave_up[idx[far]] = True
            live[idx[far]] = False
            stop = stop | far
        go = ~stop
        if not go.any():
            break
        gi = idx[go]
        iters[gi] += 1
        # the step, shortened to the trust radius; its predicted gain on the model
        nd = np.linalg.norm(d[go], axis=1)
        alpha = np.minimum(1.0, radius[gi] / np.maximum(nd, 1e-300))
        ds = d[go] * alpha[:, None]
        pr = np.min(gs[go] + np.einsum("nka,na->nk", p[go], ds), axis=1) - 0.5 * np.einsum("na,nab,nb->n", ds, B[go], ds) - v0[go]
        un = u[go] + np.einsum("nab,nb->na", Q[go], ds)
        un /= np.linalg.norm(un, axis=1, keepdims=True)
        Gn, Xn = margins(D, un, rho, grid, split=int(np.sum(gi < first)))
        vn = Gn.min(axis=1)
        gain = vn - v0[go]
        take = gain > 0.0
        good = take & (gain >= 0.1 * pr)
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
        rd = np.where(good, np.where((gain >= 0.75 * pr) & (alpha < 1.0), 2.0 * radius[gi], radius[gi]), 0.25 * nd * alpha)
        radius[gi] = rd
        live[gi[rd < 1e-16]] = False
        hist[:, it + 1] = val
        # starts that met (each other, or a converged end point): keep the first
        li = np.flatnonzero(live & ~spare)
        if len(li) > 1:
            dd = np.linalg.norm(U[li][:, None] - U[li][None], axis=2)
            dup = np.triu(dd < 1e-9, 1).any(axis=0)
            live[li[dup]] = False
            gave_up[li[dup]] = True
        li = np.flatnonzero(live & ~spare)
        if len(li) and (conv & ~spare).any():
            near = np.any(np.linalg.norm(U[li][:, None] - U[conv & ~spare][None], axis=2) < meet, axis=1)
            live[li[near]] = False
            gave_up[li[near]] = True
        si = np.flatnonzero(live & spare)
        if len(si):  # a spare within merge of another start's point at least as high: a basin searched already
            d = np.linalg.norm(U[si][:, None] - U[None], axis=2)
            higher = (val[None, :] > val[si][:, None]) | ((val[None, :] == val[si][:, None]) &
                                                          (np.arange(N)[None, :] < si[:, None]))
            close = ((d < merge) & higher).any(axis=1)
            if conv.any():
                close |= np.any(np.linalg.norm(U[si][:, None] - U[conv][None], axis=2) < meet, axis=1)
            live[si[close]] = False
            gave_up[si[close]] = True
    return SQPResult(U, val, G, X, conv, iters, gave_up, stalled)
