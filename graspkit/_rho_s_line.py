r"""Degenerate minima of the structural :math:`\rho^s` problem with two or more hard contacts on the rotation axis.

A motion that is a pure rotation about a line through a moved hard contact leaves it still
(:math:`\delta_i = 0`, so :math:`\zeta_i = 0`, the apex of its cone).  When the cheapest consistent
motion puts *k* >= 2 hard contacts on the axis, the line must meet all *k* of their discs; no strictly
feasible point attains such a minimum, so the barrier search of :mod:`graspkit._rho_s_structural`
does not see it (a needle in the space of rotation directions); its step 6 tries pairs
(:func:`graspkit._rho_s_structural.pair_axis_starts`) and, from sets of three or more whose nominal points
are nearly collinear, the best-fit line (:func:`graspkit._rho_s_structural.line_axis_starts`, polished
here).  Seeded grasp 234 at kappa = 1 (:func:`graspkit.testing.seeded_planar_face_grasp`, four hard
contacts) is one: three of them on the axis at the certified :math:`\rho^s \in [0.7255506, 0.7255513]`,
where the search without the set step returns 2.044 from 1000 samples and still 2.044 from 5000; with it,
0.7255513043 (tests/test_rho_s_axis_triples.py).

:func:`polish_line` is the local solve over those motions from a point near such a minimum (the branch
and bound of :func:`graspkit._rho_s_bound.certify` gives one, see
:func:`graspkit.robustness._rho_s_structural`), in variables where it is smooth: the line (a direction
and a point), the moved contacts of the set where it pierces their faces, the other contacts' offsets
and ``t``.  On grasp 234 it reaches 0.7255513043 (the branch and bound at rtol 1e-6 attains
0.725551306) from the branch and bound's points at rtol 1e-1, 3e-2 and 1e-3 (0.7458, 0.72565, 0.72557)
in 0.04-0.2 s.  Two formulations it replaced, measured from the same points: an SLSQP over the
offsets with the set kept collinear by equality constraints (as
:func:`graspkit._rho_s_structural.polish_axis` does for a pair) stopped at 0.7255777, and a pattern
search over the directions of the SOCP value at a fixed direction
(:func:`graspkit._rho_s_bound.axis_v`, a max of the held contacts' distances with a curved valley)
crawled, 0.7255515-0.7256136 in 0.6-4 s.  SLSQP gets the analytic Jacobian of the constraints
(:func:`_line_constraints`; before, forward differences).  All in the search's centred, scaled frame.
"""

from __future__ import annotations

import numpy as np

from . import _rho_s_structural as st

__all__ = ["polish_line"]


def _line_constraints(D: st.StructuralData, S: np.ndarray, phi0: np.ndarray, p0: np.ndarray):
    r"""The constraints of :func:`polish_line` over ``z = (w, c, t, x_F)`` (scaled frame), all ``>= 0``: the
    smooth cones (:class:`graspkit._rho_s_structural._SmoothCones`) of the contacts ``F`` not in ``S``,
    :math:`t^2 - \|x_k\|^2` for ``F`` then for ``S`` (the held offsets), the soft linear pairs of ``F``.

    Analytic Jacobian (rows, 5 + 2|F|), by the chain rule: :math:`u = \varphi_0 + Bw`,
    :math:`\hat\varphi = u/\|u\|`, :math:`d\hat\varphi = (I - \hat\varphi\hat\varphi^T)B\,dw/\|u\|`;
    :math:`p = p_0 + Bc`; for ``k`` in ``F`` :math:`\delta_k = \hat\varphi\times(r_k - p)`, so
    :math:`d\delta_k = [\hat\varphi]_\times(dr_k - dp) - [r_k - p]_\times d\hat\varphi`; for ``k`` in ``S``
    with :math:`a_k = n_k^T(R_{0k} - p)`, :math:`b_k = n_k^T\hat\varphi`, :math:`s_k = a_k/b_k` and
    :math:`d_k = p + s_k\hat\varphi - R_{0k}` (offsets :math:`(o_k^Td_k, t_k^Td_k)`):
    :math:`ds_k = (da_k - s_k\,db_k)/b_k`, :math:`dd_k = dp + \hat\varphi\,ds_k + s_k\,d\hat\varphi`.
    Returns ``(unpack, cons, jac)``, ``unpack(z) = (phi, p, t, x_F)``."""
    F = np.flatnonzero(~S)
    Si = np.flatnonzero(S)
    nF = len(F)
    n = 5 + 2 * nF
    C = st._SmoothCones(D, F)
    B = st.tangent_basis(phi0[None])[0]
    EF = np.stack([D.o[F], D.t[F]], axis=2)  # (|F|, 3, 2)
    nS, R0S, oS, tS = D.n[Si], D.R0[Si], D.o[Si], D.t[Si]
    Dp = np.zeros((3, n))
    Dp[:, 2:4] = B
    DW = st._offset_columns(EF, 5 + 2 * np.arange(nF), n) - Dp
    Da = -(nS @ Dp)  # (|S|, n)
    xcol = 5 + 2 * np.arange(nF)

    def unpack(z):
        ph = phi0 + B @ z[0:2]
        ph = ph / np.linalg.norm(ph)
        pnt = p0 + B @ z[2:4]
        return ph, pnt, z[4], z[5:].reshape(nF, 2)

    def parts(z):
        ph, pnt, t, xf = unpack(z)
        s_ = ((R0S - pnt) * nS).sum(1) / (nS @ ph)
        d = pnt + s_[:, None] * ph - R0S
        xs = np.stack([(d * oS).sum(1), (d * tS).sum(1)], axis=1)
        W = D.R0[F] + (EF @ xf[:, :, None])[:, :, 0] - pnt
        return ph, t, xf, s_, xs, W, C.project(W @ st._skew(ph).T), C.n @ ph

    def cons(z):
        ph, t, xf, s_, xs, W, g, ds = parts(z)
        zeta, lin = C.values(g, ds)
        return np.concatenate([zeta, t * t - (xf * xf).sum(1), t * t - (xs * xs).sum(1)] + lin)

    def jac(z):
        ph, t, xf, s_, xs, W, g, ds = parts(z)
        u = phi0 + B @ z[0:2]
        Dph = np.zeros((3, n))
        Dph[:, 0:2] = (B - np.outer(ph, ph @ B)) / np.linalg.norm(u)
        Ddelta = st._skew(ph) @ DW - st._skew(W) @ Dph
        Dz, lin = C.jacobians(g, C.G @ Ddelta, ds, C.n @ Dph)
        b = nS @ ph
        Ds = (Da - s_[:, None] * (nS @ Dph)) / b[:, None]  # (|S|, n)
        Dd = Dp + ph[None, :, None] * Ds[:, None, :] + s_[:, None, None] * Dph  # (|S|, 3, n)
        Dxs0 = (oS[:, None, :] @ Dd)[:, 0]
        Dxs1 = (tS[:, None, :] @ Dd)[:, 0]
        JS = -2.0 * (xs[:, 0:1] * Dxs0 + xs[:, 1:2] * Dxs1)
        JS[:, 4] += 2.0 * t
        return np.vstack([Dz, st._disc_jacobian(t, xf, 4, xcol, n), JS] + lin)

    return unpack, cons, jac


def polish_line(D: st.StructuralData, S: np.ndarray, phi: np.ndarray, eps: np.ndarray, x: np.ndarray, *,
                max_iter: int = 200) -> tuple[np.ndarray, bool]:
    r"""A local solve (scipy SLSQP) of min ``t`` over the rotations about a line that meets the faces of the
    contacts ``S`` (bool (m,), at least two hard contacts) where they are moved to, from the point
    ``(eps, phi, x)`` (centroid translation, unit rotation, offsets (m, 2); scaled frame).

    The line is :math:`\{p + s\hat\varphi\}` with :math:`\hat\varphi = (\varphi_0 + B w)/\|\cdot\|` and
    :math:`p = p_0 + B c` (``B`` a basis of the plane orthogonal to :math:`\varphi_0`, :math:`p_0` the
    start's axis point), so :math:`\varepsilon = -\hat\varphi\times p`; contact ``i`` in ``S`` sits where
    the line pierces its face plane (:math:`s_i = n_i^T(R_{0i} - p)/n_i^T\hat\varphi`), which makes
    :math:`\delta_i = 0`; the other contacts keep their offsets as variables and the smooth cone
    constraints; :math:`t^2 \ge \|x_i\|^2` for all (:func:`_line_constraints`, with their analytic Jacobian).
    A smooth problem in ``(w, c, t, x_F)``, unlike the value over the directions alone (a max of the
    held contacts' distances, with a curved valley where a pattern search crawls).  Returns the unit
    direction of the end point and whether SLSQP converged; the caller re-solves the value there."""
    from scipy.optimize import minimize

    S = np.asarray(S, dtype=bool)
    phi0 = np.asarray(phi, dtype=float) / np.linalg.norm(phi)
    p0 = np.cross(phi0, eps)  # eps = -phi x p for p orthogonal to phi: p = phi x eps
    unpack, cons, jac = _line_constraints(D, S, phi0, p0)
    x = np.asarray(x, dtype=float)
    z0 = np.concatenate([np.zeros(4), [float(np.sqrt((x * x).sum(1)).max())], x[~S].ravel()])
    c = np.zeros_like(z0)
    c[4] = 1.0
    res = minimize(lambda z: z[4], z0, jac=lambda z: c, method="SLSQP",
                   constraints=[{"type": "ineq", "fun": cons, "jac": jac}],
                   options={"maxiter": max_iter, "ftol": 1e-15})
    return unpack(res.x)[0], st._slsqp_converged(res, cons, jac, c)
