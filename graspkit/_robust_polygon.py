r"""Robustness of planar grasps on polygon edges (paper 003, eqs. 10-14 and 40, Algorithms 1-3, in the
plane): :math:`\zeta^*(\rho, \kappa)`, :math:`\rho^s` and its kappa curve, exactly and without search.

Paper 003 treats spatial grasps; for a planar grasp (point contacts on the straight edges of a polygon,
frictionless or hard with friction) the problem collapses to two fixed-contact problems.

A planar motion is :math:`u = [\varepsilon; \omega]` (translation at the origin and rotation rate, the
twist paired with the wrench :math:`[f_x, f_y, \tau]`).  Contact *i* slides on its edge,
:math:`r_i(s) = r_{0i} + s\,t_i` with :math:`|s| \le \rho` (the region, eq. 11, on a straight edge), and
its normal :math:`n_i` stays the same.  The point's velocity :math:`\varepsilon + \omega J r_i(s)`
(:math:`J` the rotation by +90 degrees) has

.. math::

    d_n(s) = d_n(0) + s\,\omega\,a_i,\qquad d_t(s) = d_t(0),\qquad a_i = n_i^T J t_i = \pm 1,

since :math:`t_i^T J t_i = 0`: sliding along the edge changes only the normal component, linearly.  So
every margin (frictionless :math:`d_n`, hard :math:`d_n - \mu|d_t|`) is affine in ``s`` and its maximum
over the region is attained at an end,

.. math::

    g_i(u) = \max_{|s|\le\rho}\zeta_i(u, s) = \zeta_i(u, 0) + \rho\,|\omega|,

the *same* term for every contact.  Hence, with :math:`\rho|\omega| = \max_{\sigma=\pm1}\sigma\rho\omega`,

.. math::

    \zeta^*(\rho,\kappa) = \max_{\|u\|=1}\min_i g_i(u)
    = \max_{\sigma = \pm 1}\ \zeta^*_{\text{fixed}}\big(\text{every contact slid to } s_i = \sigma\rho a_i\big):

the worst case is every finger at the end of its region in one rotational sense (each slid contact's
wrench set is the nominal one shifted by the pure torque :math:`\sigma\rho` per unit normal force).
Each side is the certified fixed-contact optimum of :func:`graspkit.closure.force_closure` (planar
contacts are polyhedral, so its polytope method is exact): no local optimum, no sample.

Algorithm 2 becomes a ray in a polytope.  Let :math:`K` be the convex hull of the unit-normal-force
wrenches of the cone edges (the nominal grasp is force-closure iff the origin is inside :math:`K`).
The slid grasp of sense :math:`\sigma` at radius :math:`\rho` is force-closure iff
:math:`-\sigma\rho e_\tau \in \operatorname{int} K`, so

.. math::

    \rho^s = \min_{\sigma=\pm1}\max\{t \ge 0 : -\sigma t\,e_\tau \in K\},

the pure torques, per unit normal force, that the grasp resists in each sense: read off the facets of
``K`` (``scipy.spatial.ConvexHull``).  The limit :math:`\kappa\to\infty` is the same with frictionless
contacts.

References
----------
Y. Zheng and W.-H. Qian, "Coping with the grasping uncertainties in force-closure analysis", IJRR
24(4), 2005: eqs. (10)-(14), (40), Algorithms 1-3 (stated there for spatial grasps).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Sequence

import numpy as np
from scipy.spatial import ConvexHull

from ._wrench_sets import wrench_terms
from .closure import force_closure
from .contact_regions import rho_upper
from .contacts import ContactModel
from .grasp import Grasp

__all__ = ["slide_factors", "slid_grasp", "zeta_star_polygon", "torque_reach", "rho_s_polygon"]


def slide_factors(regions: Sequence[Any]) -> np.ndarray:
    r""":math:`a_i = n_i^T J t_i = \pm 1` of every edge region: the torque, per unit normal force, of
    sliding contact *i* a unit length along its edge direction ``t_i``."""
    n = np.array([r.normal for r in regions])
    t = np.array([r.tangent for r in regions])
    return t[:, 0] * n[:, 1] - t[:, 1] * n[:, 0]


def slid_grasp(grasp: Grasp, regions: Sequence[Any], offsets: np.ndarray) -> Grasp:
    """``grasp`` with contact *i* moved to ``center_i + offsets[i] * tangent_i`` on its edge."""
    cons = [dataclasses.replace(c, position=r.center + float(s) * r.tangent)
            for c, r, s in zip(grasp.contacts, regions, offsets)]
    return Grasp(cons)


def _sense_offsets(regions: Sequence[Any], rho: float, sigma: float) -> np.ndarray:
    """The offsets ``s_i = sigma rho a_i`` that shift every wrench set by the pure torque ``sigma rho``."""
    return sigma * rho * slide_factors(regions)


def zeta_star_polygon(grasp: Grasp, regions: Sequence[Any], rho: float, kappa: float, marginal_tol: float):
    r""":math:`\zeta^*(\rho, \kappa)` of a planar grasp on polygon edges (module docstring): a
    :class:`graspkit.robustness.RobustnessResult` with a 3-vector ``motion`` ``[eps_x, eps_y, omega]``,
    2-D ``worst_contacts`` and ``worst_normals``, ``offsets`` of shape (m, 1) (along each edge's
    ``tangent``), the verdict proven (``verdict_certified``) by the two fixed-contact brackets."""
    from .robustness import RobustnessResult  # the shared result type (robustness imports this module)

    sides = []
    for sigma in (1.0, -1.0):
        g = slid_grasp(grasp, regions, _sense_offsets(regions, rho, sigma))
        sides.append((force_closure(g, kappa, random_starts=0, marginal_tol=marginal_tol), sigma))
        if rho == 0.0:
            break
    fc, sigma = max(sides, key=lambda p: p[0].zeta_star)
    u = np.asarray(fc.motion, dtype=float)
    # each contact's worst point for u: the end of its region where s * omega * a_i >= 0
    a = slide_factors(regions)
    sgn = np.sign(u[2] * a) if abs(u[2]) > 1e-15 else sigma * a
    s = rho * sgn
    worst = slid_grasp(grasp, regions, s)
    g_i = wrench_terms(worst.reduced(kappa)).margins(u)
    tol = fc.tolerance
    val = float(g_i.min())
    # force-closure for every placement iff both slid grasps are (each verdict from a certified bracket)
    fc_all = all(p[0].force_closure for p in sides)
    lo = max(p[0].bracket[0] for p in sides)
    hi = max(p[0].bracket[1] for p in sides)
    return RobustnessResult(
        zeta_star=val,
        force_closure=bool(fc_all and val < -tol),
        marginal=bool(not fc_all and abs(val) <= tol),
        motion=u,
        worst_contacts=np.array([c.position for c in worst.contacts]),
        offsets=s[:, None],
        contact_margins=g_i,
        binding=tuple(int(i) for i in np.flatnonzero(g_i <= val + max(tol, 1e-7 * abs(val)))),
        rho=float(rho),
        kappa=float(kappa),
        rho_U=rho_upper(regions),
        tolerance=tol,
        method="polygon-exact",
        worst_normals=np.array([c.normal for c in worst.contacts]),
        verdict_certified=True,
        certificate=(f"exact: the two fixed-contact optima of the contacts slid to the ends of their regions "
                     f"(certified brackets, zeta* in [{lo:.6e}, {hi:.6e}])"),
    )


def _edge_wrenches(grasp: Grasp) -> np.ndarray:
    """Unit-normal-force wrenches of every contact's cone edges, shape (k, 3): ``G_i (1, +-mu)``."""
    out = []
    for c in grasp.contacts:
        B = c.wrench_basis()
        if c.model is ContactModel.FRICTIONLESS or c.mu == 0.0:
            out.append(B[:, 0])
        else:
            out += [B[:, 0] + c.mu * B[:, 1], B[:, 0] - c.mu * B[:, 1]]
    return np.array(out)


def torque_reach(grasp: Grasp) -> tuple[float, float]:
    r"""``(t_+, t_-)``: the largest pure torques :math:`+t e_\tau` and :math:`-t e_\tau` in the hull
    ``K`` of the unit-normal-force cone-edge wrenches of a force-closure planar ``grasp`` (its friction
    already reduced), from the facets :math:`h^T w \le b` of ``K``: :math:`t_\pm = \min\{b / (\pm h_\tau)
    : \pm h_\tau > 0\}`."""
    hull = ConvexHull(_edge_wrenches(grasp))
    h, b = hull.equations[:, :3], -hull.equations[:, 3]
    out = []
    for sense in (1.0, -1.0):
        hz = sense * h[:, 2]
        pos = hz > 1e-15
        out.append(float(np.min(b[pos] / hz[pos])) if pos.any() else math.inf)
    return out[0], out[1]


def rho_s_polygon(grasp: Grasp, regions: Sequence[Any], kappa: float, upper: float | None, marginal_tol: float):
    r""":math:`\rho^s` of a planar grasp on polygon edges (module docstring), a
    :class:`graspkit.robustness.RhoSResult` (method ``"direct"``, exact: ``bracket = (rho_s, rho_s)``,
    ``lower_bound = rho_s``, ``certified``), with the motion and contact placement at which the grasp
    stops being force-closure."""
    from .robustness import RhoSResult

    rho_U = rho_upper(regions)
    up = rho_U if upper is None else float(upper)
    red = grasp.reduced(kappa)
    fc0 = force_closure(red, 1.0, random_starts=0, marginal_tol=marginal_tol)
    if not fc0.force_closure:
        return RhoSResult(0.0, kappa, "direct", up, False, (), 1, (0.0, 0.0), rho_U, lower_bound=0.0, certified=True,
                          note="the nominal grasp is not force-closure")
    t_plus, t_minus = torque_reach(red)
    # -sigma t e_tau in K: sense sigma = -1 reaches +t e_tau, sigma = +1 reaches -t e_tau
    value, sigma = (t_plus, -1.0) if t_plus <= t_minus else (t_minus, 1.0)
    if value >= up:
        return RhoSResult(up, kappa, "direct", up, True, (), 1, (up, up), rho_U, lower_bound=up, certified=True)
    s = _sense_offsets(regions, value, sigma)
    at = slid_grasp(grasp, regions, s)
    fc = force_closure(at, kappa, random_starts=0, marginal_tol=marginal_tol)
    terms = wrench_terms(at.reduced(kappa))
    z = terms.margins(fc.motion)
    return RhoSResult(value, kappa, "direct", up, False, (), 1, (value, value), rho_U,
                      motion=np.asarray(fc.motion, dtype=float), worst_contacts=np.array([c.position for c in at.contacts]),
                      offsets=s[:, None], certificate=float(z.min() / terms.scale), gap=0.0, solves=1,
                      lower_bound=value, certified=True)
