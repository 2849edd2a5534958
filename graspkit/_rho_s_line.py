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
crawled, 0.7255515-0.7256136 in 0.6-4 s.  All in the search's centred, scaled frame.
"""

from __future__ import annotations

import numpy as np

from . import _rho_s_structural as st

__all__ = ["polish_line"]


def polish_line(D: st.StructuralData, S: np.ndarray, phi: np.ndarray, eps: np.ndarray, x: np.ndarray, *,
                max_iter: int = 200) -> tuple[np.ndarray, bool]:
    r"""A local solve (scipy SLSQP) of min ``t`` over the rotations about a line that meets the faces of the
    contacts ``S`` (bool (m,), at least two hard contacts) where they are moved to, from the point
    ``(eps, phi, x)`` (centroid translation, unit rotation, offsets (m, 2); scaled frame).

    The line is :math:`\{p + s\hatarphi\}` with :math:`\hatarphi = (arphi_0 + B w)/\|\cdot\|` and
    :math:`p = p_0 + B c` (``B`` a basis of the plane orthogonal to :math:`arphi_0`, :math:`p_0` the
    start's axis point), so :math:`arepsilon = -\hatarphi	imes p`; contact ``i`` in ``S`` sits where
    the line pierces its face plane (:math:`s_i = n_i^T(R_{0i} - p)/n_i^T\hatarphi`), which makes
    :math:`\delta_i = 0`; the other contacts keep their offsets as variables and the smooth cone
    constraints of :func:`graspkit._rho_s_structural._smooth_cones`; :math:`t^2 \ge \|x_i\|^2` for all.
    A smooth problem in ``(w, c, t, x_F)``, unlike the value over the directions alone (a max of the
    held contacts' distances, with a curved valley where a pattern search crawls).  Returns the unit
    direction of the end point and whether SLSQP converged; the caller re-solves the value there."""
    from scipy.optimize import minimize

    S = np.asarray(S, dtype=bool)
    F = np.flatnonzero(~S)
    Si = np.flatnonzero(S)
    sp = D.spin_lin[F]
    phi0 = np.asarray(phi, dtype=float) / np.linalg.norm(phi)
    B = st.tangent_basis(phi0[None])[0]
    p0 = np.cross(phi0, eps)  # eps = -phi x p for p orthogonal to phi: p = phi x eps

    def unpack(z):
        ph = phi0 + B @ z[0:2]
        ph = ph / np.linalg.norm(ph)
        pnt = p0 + B @ z[2:4]
        return ph, pnt, z[4], z[5:].reshape(len(F), 2)

    def held_offsets(ph, pnt):
        n, R0 = D.n[Si], D.R0[Si]
        s_ = ((R0 - pnt) * n).sum(1) / (n @ ph)
        d = pnt + s_[:, None] * ph - R0
        return np.stack([(d * D.o[Si]).sum(1), (d * D.t[Si]).sum(1)], axis=1)

    def cons(z):
        ph, pnt, t, xf = unpack(z)
        xs = held_offsets(ph, pnt)
        r = D.R0[F] + xf[:, 0:1] * D.o[F] + xf[:, 1:2] * D.t[F]
        delta = -np.cross(ph, pnt) + st._cross(ph[None], r)
        n, o, tt = D.n[F], D.o[F], D.t[F]
        dn, do, dt, ds = (delta * n).sum(1), (delta * o).sum(1), (delta * tt).sum(1), n @ ph
        zeta = dn - np.sqrt(D.mu[F] ** 2 * (do * do + dt * dt) + (D.soc_mu_s[F] * ds) ** 2 + 1e-300)
        out = [zeta, t * t - (xf * xf).sum(1), t * t - (xs * xs).sum(1)]
        if sp.any():
            out += [dn[sp] - D.lin_mu_s[F][sp] * ds[sp], dn[sp] + D.lin_mu_s[F][sp] * ds[sp]]
        return np.concatenate(out)

    x = np.asarray(x, dtype=float)
    z0 = np.concatenate([np.zeros(4), [float(np.sqrt((x * x).sum(1)).max())], x[F].ravel()])
    c = np.zeros_like(z0)
    c[4] = 1.0
    res = minimize(lambda z: z[4], z0, jac=lambda z: c, method="SLSQP", constraints=[{"type": "ineq", "fun": cons}],
                   options={"maxiter": max_iter, "ftol": 1e-15})
    return unpack(res.x)[0], bool(res.success)
