r"""Vectorised least-friction forces for many grasps of three planar contacts (paper 002, section 6).

:func:`batch_three_finger` runs the section-6 Procedure on ``N`` grasps at once: arrays of shape
``(N, 3, 2)``.  The eigenvalues of the four pencils :math:`M - \mu\bar M` (eq. 8) are the roots of the
cubic :math:`\det(M - \mu \bar M)` (:func:`graspkit.forces.pencil.det_coefficients`), found from batched
companion matrices and polished by Newton's method; the null vectors are cross products of the
pencil's rows; eqs. 10-11 are solved in closed form (:func:`graspkit.forces.three_finger.evaluate_directions`).
Grasps the fast path cannot decide safely -- a singular pencil (appendix A), or a cubic with both a
zero and an infinite root -- are passed to :func:`graspkit.forces.three_finger.three_finger_forces`
one by one; :attr:`BatchResult.fallback` says which.

References
----------
J. Demmel, G. Lafferriere, "Optimal Three Finger Grasps", NYU Robotics Report 170, 1989, section 6.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .._checks import check_finite_array
from ..errors import SpecError
from .pencil import SIGN_PATTERNS, SINGULAR_RTOL
from .three_finger import CASES, three_finger_forces

__all__ = ["BatchResult", "batch_three_finger"]



@dataclass(frozen=True)
class BatchResult:
    """Least-friction forces of N three-contact planar grasps.

    Attributes
    ----------
    mu_star : ndarray, shape (N,)
        Least friction coefficient (or least common factor with ``weights``); NaN where no grasp
        exists (see :attr:`exists`) -- never infinity.
    exists : ndarray of bool, shape (N,)
    forces : ndarray, shape (N, 3, 2)
        Optimal forces with ``sum_i ||f_i|| = 1`` (zeros where none exists).
    case : ndarray of int, shape (N,)
        Index into :data:`graspkit.forces.three_finger.CASES` (``"pair"``, ``"contact"``,
        ``"concurrent"``, ``"parallel"``, ``"none"``).
    fallback : ndarray of bool, shape (N,)
        Grasps solved by the single-grasp routine (singular or doubly degenerate pencils).
    """

    mu_star: np.ndarray
    exists: np.ndarray
    forces: np.ndarray
    case: np.ndarray
    fallback: np.ndarray

    @property
    def case_names(self) -> list[str]:
        return [CASES[int(k)] for k in self.case]

    def to_dict(self) -> dict[str, Any]:
        return {
            "mu_star": [None if not e else float(m) for m, e in zip(self.mu_star, self.exists)],
            "forces": self.forces.tolist(),
            "case": self.case_names,
            "fallback": self.fallback.tolist(),
        }


def _cubic_real_roots(c: np.ndarray, imag_tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Real finite roots of c0 + c1 x + c2 x^2 + c3 x^3, batched: (K, 4) -> (K, 3) with NaN, and a
    flag for cubics whose end coefficients are both negligible (left to the single-grasp routine).

    Closed form (Cardano / trigonometric) in x or in 1/x, whichever has the larger leading
    coefficient, then two Newton steps; a complex pair with ``|Im| <= imag_tol (1 + |Re|)`` (a
    double real root perturbed by rounding) counts as real.
    """
    cmax = np.max(np.abs(c), axis=1)
    c = c / np.where(cmax > 0, cmax, 1.0)[:, None]
    forward = np.abs(c[:, 3]) >= np.abs(c[:, 0])
    poly = np.where(forward[:, None], c, c[:, ::-1])
    lead = poly[:, 3]
    bad = np.abs(lead) < 1e-8
    lead = np.where(bad, 1.0, lead)
    Bc, Cc, Dc = poly[:, 2] / lead, poly[:, 1] / lead, poly[:, 0] / lead
    pp = Cc - Bc * Bc / 3.0
    qq = 2.0 * Bc**3 / 27.0 - Bc * Cc / 3.0 + Dc
    disc = (qq / 2.0) ** 2 + (pp / 3.0) ** 3
    shift = -Bc / 3.0
    K = c.shape[0]
    x = np.full((K, 3), np.nan)
    one = disc > 0
    sq = np.sqrt(np.where(one, disc, 0.0))
    u = np.cbrt(-qq / 2.0 + sq)
    v = np.cbrt(-qq / 2.0 - sq)
    re_pair = -(u + v) / 2.0 + shift
    im_pair = (np.sqrt(3.0) / 2.0) * np.abs(u - v)
    near = one & (im_pair <= imag_tol * (1.0 + np.abs(re_pair)))
    x[:, 0] = np.where(one, u + v + shift, np.nan)
    x[:, 1] = np.where(near, re_pair, np.nan)
    three = ~one
    m = 2.0 * np.sqrt(np.where(three, -pp / 3.0, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        arg = np.where(three & (m > 0), 3.0 * qq / (pp * np.where(m > 0, m, 1.0)), 0.0)
    th = np.arccos(np.clip(arg, -1.0, 1.0)) / 3.0
    for k in range(3):
        xk = m * np.cos(th - 2.0 * np.pi * k / 3.0) + shift
        x[:, k] = np.where(three, xk, x[:, k])
    # Vieta check of the closed form (it loses roots when their magnitudes spread over many orders);
    # rows that fail are recomputed from the balanced companion matrix (LAPACK).
    x1 = np.where(three, x[:, 0], u + v + shift)
    sp = np.where(three, x[:, 1] + x[:, 2], 2.0 * re_pair)  # sum of the other two
    pp2 = np.where(three, x[:, 1] * x[:, 2], re_pair**2 + im_pair**2)  # their product
    if True:
        e1 = np.abs(x1 + sp + Bc) <= 1e-9 * (np.abs(x1) + np.abs(sp) + np.abs(Bc))
        e2 = np.abs(x1 * sp + pp2 - Cc) <= 1e-9 * (np.abs(x1 * sp) + np.abs(pp2) + np.abs(Cc))
        e3 = np.abs(x1 * pp2 + Dc) <= 1e-9 * (np.abs(x1 * pp2) + np.abs(Dc))
        redo = ~(e1 & e2 & e3) & ~bad
        if np.any(redo):
            comp = np.zeros((int(redo.sum()), 3, 3))
            comp[:, 1, 0] = 1.0
            comp[:, 2, 1] = 1.0
            comp[:, 0, 2] = -Dc[redo]
            comp[:, 1, 2] = -Cc[redo]
            comp[:, 2, 2] = -Bc[redo]
            rr = np.linalg.eigvals(comp)
            isr = np.abs(rr.imag) <= imag_tol * (1.0 + np.abs(rr.real))
            x[redo] = np.where(isr, rr.real, np.nan)
    for _ in range(2):  # Newton on the (scaled) polynomial
        f = ((poly[:, 3:4] * x + poly[:, 2:3]) * x + poly[:, 1:2]) * x + poly[:, 0:1]
        df = (3 * poly[:, 3:4] * x + 2 * poly[:, 2:3]) * x + poly[:, 1:2]
        ok = np.abs(df) > 1e-10
        x = x - np.where(ok, f / np.where(ok, df, 1.0), 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        mu = np.where(forward[:, None], x, 1.0 / x)
    keep = np.isfinite(mu) & ~(~forward[:, None] & (np.abs(x) < 1e-13))
    return np.where(keep, mu, np.nan), bad


def _eval_soa(px, py, nx, ny, dx, dy, w, feas_tol):
    """evaluate_directions on component arrays: each (3, M) (contact, candidate); returns mu (M,)
    and forces fx, fy (3, M).  Same mathematics, written for speed."""
    nd = dx * nx + dy * ny
    sg = np.where(nd >= 0, 1.0, -1.0)
    dx = dx * sg
    dy = dy * sg
    ln = np.sqrt(dx * dx + dy * dy)
    inv = 1.0 / np.where(ln > 0, ln, 1.0)
    ux, uy = dx * inv, dy * inv
    tq = px * uy - py * ux
    # rows r0 = ux, r1 = uy, r2 = tq (over the 3 contacts); null vector candidates
    def cross(a, b):
        return a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]

    c01 = cross(ux, uy)
    c02 = cross(ux, tq)
    c12 = cross(uy, tq)
    n01 = c01[0] ** 2 + c01[1] ** 2 + c01[2] ** 2
    n02 = c02[0] ** 2 + c02[1] ** 2 + c02[2] ** 2
    n12 = c12[0] ** 2 + c12[1] ** 2 + c12[2] ** 2
    e = [np.where(n01 >= n02, c01[i], c02[i]) for i in range(3)]
    nb = np.maximum(n01, n02)
    e = [np.where(n12 > nb, c12[i], e[i]) for i in range(3)]
    nb = np.maximum(nb, n12)
    big = np.sqrt(nb)
    scale = 3.0 + np.sum(tq * tq, axis=0)
    ok = big > 1e-12 * scale
    ib = 1.0 / np.where(ok, big, 1.0)
    e0, e1, e2 = e[0] * ib, e[1] * ib, e[2] * ib
    a0, a1, a2 = np.abs(e0), np.abs(e1), np.abs(e2)
    s = np.where((a0 >= a1) & (a0 >= a2), np.sign(e0), np.where(a1 >= a2, np.sign(e1), np.sign(e2)))
    s = np.where(s == 0, 1.0, s)
    E = np.stack([e0 * s, e1 * s, e2 * s])
    ok &= np.all(E >= -feas_tol, axis=0)
    E = np.maximum(E, 0.0)
    carry = E > feas_tol
    ndu = ux * nx + uy * ny
    tdu = -ux * ny + uy * nx
    ok &= ~np.any(carry & (ln <= 0), axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(carry, np.abs(tdu) / (w * ndu), 0.0)
    ratio = np.where(carry & (ndu <= 1e-12), np.inf, ratio)
    fx, fy = E * ux, E * uy
    total = np.sum(E * (ln > 0), axis=0)
    ok &= total > 0
    resx = np.sum(fx, axis=0)
    resy = np.sum(fy, axis=0)
    rest = np.sum(E * tq, axis=0)
    ok &= np.sqrt(resx**2 + resy**2 + rest**2) <= 1e-7 * np.maximum(np.sum(E, axis=0), 1e-300) * np.sqrt(scale)
    mu = np.where(ok, np.max(ratio, axis=0), np.inf)
    mu = np.where(np.isnan(mu), np.inf, mu)
    it = np.where(ok, 1.0 / np.where(total > 0, total, 1.0), 0.0)
    return mu, fx * it, fy * it


def batch_three_finger(
    positions: Any,
    normals: Any,
    *,
    weights: Any = None,
    feas_tol: float = 1e-9,
    singular_rtol: float = SINGULAR_RTOL,
    imag_tol: float = 1e-7,
    near_singular_rtol: float = 1e-6,
    validate: bool = True,
    chunk: int = 4096,
) -> BatchResult:
    r"""The section-6 Procedure for N grasps of three planar contacts, vectorised.

    Parameters
    ----------
    positions, normals : array_like, shape (N, 3, 2)
        Contact points and inward normals (normalised here).
    weights : array_like, shape (N, 3) or (3,), optional
        Per-contact friction coefficients (section 7.2, eq. 15).
    feas_tol, singular_rtol, imag_tol : float
        As in :func:`graspkit.forces.three_finger.three_finger_forces`.
    near_singular_rtol : float
        Pencils whose determinant cubic is within this (relative, as in
        :func:`graspkit.forces.pencil.is_singular`) of zero have ill-conditioned eigenvalues; such
        grasps go to the single-grasp routine (QZ and SVD), like singular ones.
    chunk : int
        Grasps per vectorised block (memory and cache; the result does not depend on it).
    validate : bool
        Check shapes, finiteness, zero normals and coincident contacts (a ``SpecError`` naming the
        first bad grasp).  Internal callers may skip it.

    Returns
    -------
    BatchResult
        Same values as :func:`~graspkit.forces.three_finger.three_finger_forces` grasp by grasp
        (tested on random and degenerate grasps).
    """
    p0 = np.asarray(positions, dtype=float)
    n = np.asarray(normals, dtype=float)
    if validate:
        p0 = check_finite_array(p0, "positions", shape=(None, 3, 2))
        n = check_finite_array(n, "normals", shape=(None, 3, 2))
        if n.shape != p0.shape:
            raise SpecError(f"normals: must have the shape of positions {p0.shape}, got shape {n.shape}")
    ln = np.linalg.norm(n, axis=-1)
    if validate and np.any(ln <= 1e-12):
        g, i = np.argwhere(ln <= 1e-12)[0]
        raise SpecError(f"normals[{g}][{i}]: must be a non-zero vector, got {n[g, i].tolist()}")
    n = n / ln[..., None]
    N = p0.shape[0]
    w = None
    if weights is not None:
        w = np.broadcast_to(np.asarray(weights, dtype=float), (N, 3)).copy()
        if validate and (not np.all(np.isfinite(w)) or np.any(w <= 0)):
            g, i = np.argwhere(~(np.isfinite(w) & (w > 0)))[0]
            raise SpecError(f"weights[{g}][{i}]: must be > 0, got {w[g, i]!r}")
    ww = np.ones((N, 3)) if w is None else w
    c = p0.mean(axis=1, keepdims=True)
    L = np.max(np.linalg.norm(p0 - c, axis=-1), axis=1)
    if validate:
        for a, b in ((0, 1), (0, 2), (1, 2)):
            bad = np.linalg.norm(p0[:, a] - p0[:, b], axis=-1) <= 1e-12 * L
            if np.any(bad):
                g = int(np.argmax(bad))
                raise SpecError(f"positions[{g}][{b}]: coincides with positions[{g}][{a}], got {p0[g, b].tolist()}")
    p = (p0 - c) / np.where(L > 0, L, 1.0)[:, None, None]
    parts = [
        _solve(p[i : i + chunk], n[i : i + chunk], ww[i : i + chunk], feas_tol, max(near_singular_rtol, singular_rtol), imag_tol)
        for i in range(0, N, max(1, int(chunk)))
    ]
    if parts:
        mu_star, exists, out_f, out_c, fallback = (np.concatenate(x) for x in zip(*parts))
    else:
        mu_star, exists, out_f, out_c, fallback = (np.zeros((0,)), np.zeros(0, bool), np.zeros((0, 3, 2)), np.zeros(0, int), np.zeros(0, bool))
    for g in np.nonzero(fallback)[0]:
        r = three_finger_forces(p0[g], n[g], weights=None if w is None else w[g], feas_tol=feas_tol, singular_rtol=singular_rtol, imag_tol=imag_tol)
        exists[g] = r.exists
        mu_star[g] = np.nan if r.mu_star is None else r.mu_star
        out_f[g] = 0.0 if r.forces is None else r.forces
        out_c[g] = CASES.index(r.case)
    return BatchResult(mu_star, exists, out_f, out_c, fallback)


def _solve(p, n, ww, feas_tol, near_singular_rtol, imag_tol):
    N = p.shape[0]

    px, py = p[..., 0].T, p[..., 1].T  # (3, N)
    nx, ny = n[..., 0].T, n[..., 1].T
    wT = ww.T
    mus, fxs, fys, cases = [], [], [], []
    # -- case (a): pairs
    for a, b in ((0, 1), (0, 2), (1, 2)):
        ux, uy = px[b] - px[a], py[b] - py[a]
        ll = np.sqrt(ux * ux + uy * uy)
        ux, uy = ux / ll, uy / ll
        da = ux * nx[a] + uy * ny[a]
        db = -(ux * nx[b] + uy * ny[b])
        ok = (da * db > 0) & (np.minimum(np.abs(da), np.abs(db)) > 1e-12)
        sa = np.sign(da)
        ux, uy = ux * sa, uy * sa
        with np.errstate(divide="ignore", invalid="ignore"):
            mu = np.maximum(
                np.abs(-ux * ny[a] + uy * nx[a]) / (wT[a] * np.abs(da)),
                np.abs(-ux * ny[b] + uy * nx[b]) / (wT[b] * np.abs(db)),
            )
        fx = np.zeros((3, N))
        fy = np.zeros((3, N))
        fx[a], fy[a] = 0.5 * ux, 0.5 * uy
        fx[b], fy[b] = -0.5 * ux, -0.5 * uy
        mus.append(np.where(ok, mu, np.inf))
        fxs.append(np.where(ok, fx, 0.0))
        fys.append(np.where(ok, fy, 0.0))
        cases.append(np.zeros(N, dtype=int))
    # -- case (a): concurrency at a contact (3 candidates) -- dense
    DX, DY = [], []
    for k in range(3):
        dx, dy = px[k] - px, py[k] - py
        dx[k], dy[k] = nx[k], ny[k]
        DX.append(dx), DY.append(dy)
    mu, fx, fy = _eval_soa(np.tile(px, 3), np.tile(py, 3), np.tile(nx, 3), np.tile(ny, 3),
                           np.concatenate(DX, axis=1), np.concatenate(DY, axis=1), np.tile(wT, 3), feas_tol)
    for k in range(3):
        sl = slice(k * N, (k + 1) * N)
        mus.append(mu[sl]), fxs.append(fx[:, sl]), fys.append(fy[:, sl]), cases.append(np.ones(N, dtype=int))
    # -- case (b): the four pencils.  Rows of M: (t_i, eta_i); rows of -Mbar*beta: b_i.
    tx, ty = -ny, nx
    eta = -(px * tx + py * ty)
    Mr = (tx, ty, eta)  # each (3, N): [row i][grasp]
    Br = (nx * wT, ny * wT, -(px * nx + py * ny) * wT)  # -beta_i Mbar_i

    def trip(X, Y, Z, i, j, k):  # det of rows i of X, j of Y, k of Z (X etc. are component triples)
        u0, u1, u2 = X[0][i], X[1][i], X[2][i]
        v0, v1, v2 = Y[0][j], Y[1][j], Y[2][j]
        w0, w1, w2 = Z[0][k], Z[1][k], Z[2][k]
        return u0 * (v1 * w2 - v2 * w1) - u1 * (v0 * w2 - v2 * w0) + u2 * (v0 * w1 - v1 * w0)

    T = {}
    for a in "MB":
        for b in "MB":
            for cc in "MB":
                R = {"M": Mr, "B": Br}
                T[a + b + cc] = trip(R[a], R[b], R[cc], 0, 1, 2)
    rn = np.sqrt(tx**2 + ty**2 + eta**2 + Br[0] ** 2 + Br[1] ** 2 + Br[2] ** 2)
    scale = rn[0] * rn[1] * rn[2]
    fallback = np.zeros(N, dtype=bool)
    ROOTS = []
    for s in SIGN_PATTERNS:
        s1, s2, s3 = s
        coef = np.stack(
            [
                s1 * s2 * s3 * T["MMM"],
                s2 * s3 * T["BMM"] + s1 * s3 * T["MBM"] + s1 * s2 * T["MMB"],
                s1 * T["MBB"] + s2 * T["BMB"] + s3 * T["BBM"],
                T["BBB"],
            ],
            axis=1,
        )
        fallback |= np.max(np.abs(coef), axis=1) <= near_singular_rtol * scale
        roots, bad = _cubic_real_roots(coef, imag_tol)
        fallback |= bad
        ROOTS.append(roots)
    ROOTS = np.concatenate(ROOTS, axis=1)  # (N, 12): pattern = column // 3
    # An eigenvalue |mu| above the best case-(a) value cannot win: its candidate needs |mu| when all
    # three fingers carry force, and is a two-finger grasp (a case-(a) candidate) otherwise.
    ub = np.min(np.stack(mus, axis=1), axis=1)
    keep = np.isfinite(ROOTS) & (np.abs(ROOTS) <= (ub * (1 + 1e-9) + 1e-12)[:, None])
    gi, ki = np.nonzero(keep)
    mu_e = ROOTS[gi, ki]
    sg = SIGN_PATTERNS[ki // 3].T  # (3, m)
    # rows of A - mu B with A = S M, B = Mbar beta: s_i M_i + mu b_i
    R0 = [sg * Mr[c][:, gi] + mu_e * Br[c][:, gi] for c in range(3)]  # component c of rows i: (3, m)
    r = lambda i: (R0[0][i], R0[1][i], R0[2][i])  # noqa: E731

    def cross(u, v):
        return (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])

    crs = [cross(r(0), r(1)), cross(r(0), r(2)), cross(r(1), r(2))]
    nn = [c_[0] ** 2 + c_[1] ** 2 + c_[2] ** 2 for c_ in crs]
    first = nn[0] >= nn[1]
    P = [np.where(first, crs[0][c], crs[1][c]) for c in range(3)]
    nb = np.maximum(nn[0], nn[1])
    third = nn[2] > nb
    P = [np.where(third, crs[2][c], P[c]) for c in range(3)]
    nb = np.maximum(nb, nn[2])
    valid = nb > 1e-28
    inv = 1.0 / np.sqrt(np.where(nb > 0, nb, 1.0))
    x, y, z = P[0] * inv, P[1] * inv, P[2] * inv
    pxe, pye = px[:, gi], py[:, gi]
    dx, dy = x - z * pxe, y - z * pye
    lens = np.sqrt(dx * dx + dy * dy)
    valid &= np.all(lens > 1e-9 * np.maximum(1.0, lens.max(axis=0)), axis=0)
    mu, fx, fy = _eval_soa(pxe, pye, nx[:, gi], ny[:, gi], dx, dy, wT[:, gi], feas_tol)
    mu = np.where(valid, mu, np.inf)
    MUe = np.full((N, 12), np.inf)
    MUe[gi, ki] = mu
    FXe = np.zeros((3, N, 12))
    FYe = np.zeros((3, N, 12))
    FXe[:, gi, ki] = fx
    FYe[:, gi, ki] = fy
    KINDe = np.full((N, 12), 2)
    KINDe[gi, ki] = np.where(np.abs(z) > 1e-12, 2, 3)
    for k in range(12):
        mus.append(MUe[:, k]), fxs.append(FXe[:, :, k]), fys.append(FYe[:, :, k]), cases.append(KINDe[:, k])
    MU = np.stack(mus, axis=1)
    C = np.stack(cases, axis=1)
    mmin = np.min(MU, axis=1)
    tie = 1e-12 * np.maximum(1.0, np.where(np.isfinite(mmin), mmin, 1.0))
    key = np.where(MU <= (mmin + tie)[:, None], C, 99)
    pick = np.argmin(key, axis=1)
    idx = np.arange(N)
    exists = np.isfinite(mmin)
    mu_star = np.where(exists, mmin, np.nan)
    FX = np.stack(fxs)  # (K, 3, N)
    FY = np.stack(fys)
    out_f = np.stack([FX[pick, :, idx], FY[pick, :, idx]], axis=-1)  # (N, 3, 2)
    out_f[~exists] = 0.0
    out_c = np.where(exists, C[idx, pick], len(CASES) - 1)
    return mu_star, exists, out_f, out_c, fallback
