r"""A direct method for :math:`\rho^s` with curved contact regions (paper 003, Algorithm 2 without bisection).

:math:`\zeta^*(\rho) \ge 0` (not force-closure) exactly when some motion ``u = [epsilon; phi] != 0`` and
points :math:`r_i \in S_i` with :math:`\|r_i - r_{0i}\| \le \rho` have :math:`\zeta_i(u, r_i) \ge 0` for
every contact (:math:`\zeta_i` is positively homogeneous in ``u``).  Hence, without any root finding on
:math:`\zeta^*`,

.. math:: \rho^s = \min_{u \ne 0}\ \max_i d_i(u),\qquad
          d_i(u) = \min\{\|r - r_{0i}\| : r \in S_i,\ \zeta_i(u, r) \ge 0\},

equivalently the non-linear program :math:`\min t` over ``(u, p_1..p_m, t)`` subject to
:math:`\|S_i(p_i) - r_{0i}\|^2 \le t^2`, :math:`\zeta_i(u, S_i(p_i)) \ge 0`, :math:`\|u\| = 1`
(``p_i`` the surface parameters, or the in-face coordinates on a planar face).  It is not convex: a
deterministic global screening picks the starts of local solves.

Contacts at rest
----------------
A contact at rest (:math:`\delta_i = \varepsilon + \varphi\times r_i = 0`, the apex of its cone, where
:math:`\zeta_i` is not differentiable) lies on the zero-pitch screw axis of the motion.  Such
optima are the rule, not the exception: on the pipe of Example 2 the optimum at
:math:`\rho^s = 1.8879486` has C1 and C3 at rest, the motion being a rotation about the line through
them, and C2 slipping on the boundary of its region (Brent's method on Algorithm 1's :math:`\zeta^*`
returns 1.8879510: Algorithm 1 falls short of the maximum near :math:`\rho^s`).  They are not
always optimal: on the pipe at :math:`\kappa = 4` the rotation about the line through C1 and C3
reaches 0.4884333, while the optimum, 0.4865356, has every contact slipping.  The local problem is therefore solved in
*modes* by the set ``rest`` of contacts held at rest, with the motion parametrised so that they are:

* ``rest = ()``: ``u`` free with :math:`\|u\|^2 = 1`;
* ``rest = (j,)``: :math:`u = [r_j\times\varphi;\ \varphi]`, :math:`\|\varphi\|^2 = 1` (a rotation
  about an axis through :math:`r_j`);
* ``rest = (j, k)``: :math:`u = \pm[r_j \times r_k;\ r_k - r_j]` (the rotation about the line through
  :math:`r_j` and :math:`r_k`), no motion variables at all.

The contacts at rest carry only their distance constraint (their :math:`\zeta` is 0); the others
carry the smooth pieces of :math:`\zeta_i \ge 0` (hard: :math:`d_n - \mu\|n\times\delta\| \ge 0`; soft
elliptic: :math:`d_n - \sqrt{\mu^2 q^2 + \mu_s^2 d_s^2} \ge 0`; soft linear: three pieces, the
``max`` split; frictionless: :math:`d_n \ge 0`).  Each mode is solved by SLSQP with analytic
gradients in the variables ``tau = t^2``, ``q_i`` (the parameter offsets scaled to length),
motion variables, in a centred frame of unit size.  In the modes with fewer than two contacts at
rest a slipping contact may come near its apex, where SLSQP crawls: the slip
:math:`\|n\times\delta\|` is first replaced by :math:`\sqrt{\|n\times\delta\|^2 + \sigma^2}`
(:math:`\sigma` = 1e-5, then 1e-8, unit frame; smooth, and conservative -- a smoothed feasible point
is feasible), then a few exact iterations follow.

Screening and refinement
------------------------
Every contact gets a grid of points on concentric boundary curves (the exact distance levels of
:class:`graspkit._curved_margins.CurvedPatch`, or circles on a face) and the centre, with its
rows of the linear maps ``u -> (n^T delta, o^T delta, t^T delta, phi^T n)`` at those points, so
:math:`\zeta_i` on the grid for many motions is a few matrix products.  The screened value of a
motion is :math:`\max_i \hat d_i(u)`, :math:`\hat d_i` the smallest grid distance with
:math:`\zeta_i \ge 0` (an over-estimate of :math:`d_i`).  Candidates: a deterministic sample of the
unit sphere :math:`S^5` (mode ``()``) and the rotations about the lines through two grid points on
the same level (mode ``(j, k)``; both senses).  The best distinct candidates are solved locally;
from each local solution, contacts found near rest are put at rest and the mode re-solved, and the
best solution of a rest mode is polished again with its contacts released (mode ``()``,
smoothed) -- a local-optimality check across the kink, which also finds the lower all-slipping
optima -- until that no longer lowers it.

What the answer is
------------------
Every value returned is attained: an explicit unit motion and explicit contact positions on the
surfaces, at which :math:`\zeta_i` is recomputed exactly
(:func:`graspkit._curved_margins.zeta_values`), after a feasibility restoration step for the
slipping contacts (rounding); the value is :math:`\max_i\|r_i - r_{0i}\|` of those positions.  So it
is an upper bound of :math:`\rho^s` up to rounding.  That it is the minimum rests on the screening
(not certified): a local minimum (SLSQP's first-order conditions, and no descent when the rest
contacts are released, to the smoothing: on the pipe the released polish ends 5e-8 above) of the
best basin found.  Against a much denser search (12000 sphere motions of which 3000 on the full
grids, 24 x 40 grids, pairs of 20 points on every level, 10 local solves, single releases too) on
15 random force-closure grasps of 3-4 hard and soft contacts on cylinders and tori, the defaults
agreed on all 15 to 1e-8 (one of them: nothing consistent below the cap in both).  With a sample of
1000 motions screened on the full grids instead, two of them were missed (nothing found near the
cap; 3.634 against 3.465 on 4 contacts).  The caller falls back to Brent's method on
:math:`\zeta^*` when no candidate passes the checks.

References
----------
Y. Zheng and W.-H. Qian, "Coping with the grasping uncertainties in force-closure analysis", IJRR
24(4), 2005: eqs. (11)-(14), (40), Algorithm 2, section 6, Example 2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import SpecError

__all__ = ["Chart", "make_charts", "CurvedRhoS", "direct_rho_s"]


def _cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _skew(a: np.ndarray) -> np.ndarray:
    """The matrix of ``v -> a x v``."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


# ----------------------------------------------------------------------------- charts


@dataclass(frozen=True, eq=False)
class Chart:
    r"""One contact's surface in the centred unit frame ``r' = (r - c) / L``, in scaled offsets ``q``.

    ``q`` (2,) are the parameter offsets from the nominal ones scaled to (unit-frame) length:
    cylinder :math:`(\theta, s) = (\theta_0 + q_1 L/R,\ s_0 + q_2 L)`; torus :math:`(\phi, \psi) =
    (\phi_0 + q_1 L/r,\ \psi_0 + q_2 L/(R + r\cos\phi_0))`; planar face :math:`x = L q` (in-face
    coordinates along ``(o, t)``).  At ``q = 0`` the point is the nominal contact.

    Attributes
    ----------
    kind : {"plane", "cylinder", "torus"}
    center, axis, x_axis, y_axis : ndarray (3,)
        Unit-frame geometry (plane: ``center`` = nominal point, ``x_axis, y_axis`` = ``o, t``,
        ``axis`` = ``n``).
    big, small : float
        Cylinder radius / torus major radius, torus minor radius (unit frame).
    p0 : ndarray (2,)
        Nominal parameters (original units).
    pscale : ndarray (2,)
        ``dp / dq``: the original parameters are ``p0 + pscale * q``.
    r0 : ndarray (3,)
        Nominal point (unit frame).
    sheet : float
        Bound on ``|q_1|`` keeping the tube angle within pi of the nominal one (inf on a face).
    valid : float
        Radii (unit frame) below which the region is a single patch of the tube (``2 r``, on a
        torus also ``2 (R - r)``; inf on a face).
    """

    kind: str
    center: np.ndarray
    axis: np.ndarray
    x_axis: np.ndarray
    y_axis: np.ndarray
    big: float
    small: float
    p0: np.ndarray
    pscale: np.ndarray
    r0: np.ndarray
    sheet: float
    valid: float

    def _angles(self, q: np.ndarray):
        return self.p0[0] + q[..., 0] * self.pscale[0], self.p0[1] + q[..., 1] * self.pscale[1]

    def frames(self, q: np.ndarray):
        """Points, inward normals and first tangents at offsets ``q`` (..., 2), each (..., 3)."""
        q = np.asarray(q, dtype=float)
        if self.kind == "plane":
            r = self.center + q[..., 0:1] * self.x_axis + q[..., 1:2] * self.y_axis
            sh = r.shape
            return r, np.broadcast_to(self.axis, sh), np.broadcast_to(self.x_axis, sh)
        a, b = self._angles(q)
        a, b = a[..., None], b[..., None]
        ca, sa = np.cos(a), np.sin(a)
        if self.kind == "cylinder":
            e = ca * self.x_axis + sa * self.y_axis
            r = self.center + (b / self.pscale[1]) * self.axis + self.big * e
            return r, -e, -sa * self.x_axis + ca * self.y_axis
        w = np.cos(b) * self.x_axis + np.sin(b) * self.y_axis
        r = self.center + (self.big + self.small * ca) * w + (self.small * sa) * self.axis
        return r, -(ca * w + sa * self.axis), -sa * w + ca * self.axis

    def jet(self, q: np.ndarray):
        """Point, normal and their derivatives in ``q`` at one offset: r, n (3,), dr, dn (3, 2)."""
        dr = np.empty((3, 2))
        dn = np.zeros((3, 2))
        if self.kind == "plane":
            dr[:, 0], dr[:, 1] = self.x_axis, self.y_axis
            return self.center + q[0] * self.x_axis + q[1] * self.y_axis, self.axis, dr, dn
        a, b = self.p0[0] + q[0] * self.pscale[0], self.p0[1] + q[1] * self.pscale[1]
        ca, sa = math.cos(a), math.sin(a)
        if self.kind == "cylinder":
            e = ca * self.x_axis + sa * self.y_axis
            o = ca * self.y_axis - sa * self.x_axis
            dr[:, 0], dr[:, 1] = o, self.axis
            dn[:, 0] = o * (-1.0 / self.big)
            return self.center + (b / self.pscale[1]) * self.axis + self.big * e, -e, dr, dn
        cb, sb = math.cos(b), math.sin(b)
        w = cb * self.x_axis + sb * self.y_axis
        wp = cb * self.y_axis - sb * self.x_axis
        o = ca * self.axis - sa * w
        ring = self.big + self.small * ca
        k2 = self.pscale[1]  # d psi / d q2 = 1 / (R + r cos phi0)
        dr[:, 0], dr[:, 1] = o, (ring * k2) * wp
        dn[:, 0], dn[:, 1] = o * (-1.0 / self.small), (-ca * k2) * wp
        return self.center + ring * w + (self.small * sa) * self.axis, -(ca * w + sa * self.axis), dr, dn

    def jet_floats(self, q1: float, q2: float):
        """:meth:`jet` in plain floats (the SLSQP callbacks evaluate it a few thousand times per solve:
        small numpy arrays cost more than the arithmetic): ``r, n, dr_1, dr_2, dn_1, dn_2``, tuples (3,),
        ``dr_j, dn_j`` the derivatives in ``q_j``; the same operations in the same order as :meth:`jet`."""
        (x0, x1, x2), (y0, y1, y2), A, (c0, c1, c2) = self._floats
        a0, a1, a2 = A
        if self.kind == "plane":
            return ((c0 + q1 * x0 + q2 * y0, c1 + q1 * x1 + q2 * y1, c2 + q1 * x2 + q2 * y2), A,
                    (x0, x1, x2), (y0, y1, y2), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        p0, ps = self._p_floats
        a, b = p0[0] + q1 * ps[0], p0[1] + q2 * ps[1]
        ca, sa = math.cos(a), math.sin(a)
        if self.kind == "cylinder":
            e0, e1, e2 = ca * x0 + sa * y0, ca * x1 + sa * y1, ca * x2 + sa * y2
            o = (ca * y0 - sa * x0, ca * y1 - sa * x1, ca * y2 - sa * x2)
            h, big, ib = b / ps[1], self.big, -1.0 / self.big
            r = (c0 + h * a0 + big * e0, c1 + h * a1 + big * e1, c2 + h * a2 + big * e2)
            return r, (-e0, -e1, -e2), o, A, (o[0] * ib, o[1] * ib, o[2] * ib), (0.0, 0.0, 0.0)
        cb, sb = math.cos(b), math.sin(b)
        w0, w1, w2 = cb * x0 + sb * y0, cb * x1 + sb * y1, cb * x2 + sb * y2
        v0, v1, v2 = cb * y0 - sb * x0, cb * y1 - sb * x1, cb * y2 - sb * x2
        o0, o1, o2 = ca * a0 - sa * w0, ca * a1 - sa * w1, ca * a2 - sa * w2
        ring = self.big + self.small * ca
        k2 = ps[1]
        rk, dk, iS, ssa = ring * k2, -ca * k2, -1.0 / self.small, self.small * sa
        r = (c0 + ring * w0 + ssa * a0, c1 + ring * w1 + ssa * a1, c2 + ring * w2 + ssa * a2)
        n = (-(ca * w0 + sa * a0), -(ca * w1 + sa * a1), -(ca * w2 + sa * a2))
        return (r, n, (o0, o1, o2), (rk * v0, rk * v1, rk * v2), (o0 * iS, o1 * iS, o2 * iS),
                (dk * v0, dk * v1, dk * v2))

    @property
    def _floats(self):
        """``x_axis, y_axis, axis, center`` as tuples of floats (computed once)."""
        f = self.__dict__.get("_float_axes")
        if f is None:
            f = tuple(tuple(float(x) for x in v) for v in (self.x_axis, self.y_axis, self.axis, self.center))
            object.__setattr__(self, "_float_axes", f)
        return f

    @property
    def _p_floats(self):
        """``p0, pscale`` as tuples of floats (computed once)."""
        f = self.__dict__.get("_float_params")
        if f is None:
            f = (tuple(float(x) for x in self.p0), tuple(float(x) for x in self.pscale))
            object.__setattr__(self, "_float_params", f)
        return f

    def params(self, q: np.ndarray) -> np.ndarray:
        """Original parameters (surface parameters, or in-face coordinates) at offsets ``q`` (..., 2)."""
        return self.p0 + np.asarray(q, dtype=float) * self.pscale

    def level_curve(self, rho: float, k: int) -> np.ndarray:
        """``k`` offsets ``q`` (k, 2) on the curve at unit-frame distance ``rho`` from the nominal point
        (the boundary of the region of radius ``rho``; exact distance, as in
        :meth:`graspkit._curved_margins.CurvedPatch.boundary`)."""
        g = np.linspace(0.0, 2.0 * np.pi, k, endpoint=False)
        if self.kind == "plane":
            return rho * np.column_stack([np.cos(g), np.sin(g)])
        tube = self.big if self.kind == "cylinder" else self.small
        P = 2.0 * math.asin(min(rho / (2.0 * tube), 1.0))
        sh, ch = np.sin(0.5 * g) ** 2, np.cos(0.5 * g) ** 2
        rest = 4.0 * tube * tube * np.maximum(np.sin(P * sh) * np.sin(P * ch), 0.0)  # rho^2 - 4a^2 sin^2(dp1/2)
        da = P * np.cos(g)
        if self.kind == "cylinder":
            W = np.sqrt(rest)  # unit-frame axial half-width
            return np.column_stack([da * tube, np.sign(np.sin(g)) * W])
        c0 = math.cos(self.p0[0])
        B = 2.0 * (self.big + self.small * np.cos(self.p0[0] + da)) * (self.big + self.small * c0)
        W = 2.0 * np.arcsin(np.minimum(np.sqrt(rest / (2.0 * B)), 1.0))  # half-width in psi
        return np.column_stack([da * tube, np.sign(np.sin(g)) * W / self.pscale[1]])


def make_charts(regions, c: np.ndarray, L: float) -> list[Chart]:
    """The :class:`Chart` of every region (PlanarRegion or SurfaceRegion on a cylinder or a torus)
    in the frame centred at ``c`` with unit ``L``."""
    out = []
    for i, reg in enumerate(regions):
        if hasattr(reg, "surface"):
            s = reg.surface
            name = type(s).__name__
            p0 = np.asarray(reg.params0, dtype=float)
            C = (np.asarray(s.center, float) - c) / L
            A, X, Y = (np.asarray(v, float) for v in (s.axis, s.x_axis, s.y_axis))
            if name == "Cylinder":
                R = float(s.radius) / L
                ch = Chart("cylinder", C, A, X, Y, R, 0.0, p0, np.array([1.0 / R, L]), np.zeros(3), math.pi * R, 2.0 * R)
            elif name == "TorusSection":
                R, a = float(s.major_radius) / L, float(s.minor_radius) / L
                ch = Chart("torus", C, A, X, Y, R, a, p0, np.array([1.0 / a, 1.0 / (R + a * math.cos(p0[0]))]),
                           np.zeros(3), math.pi * a, min(2.0 * a, 2.0 * (R - a)))
            else:
                raise SpecError(f"contacts[{i}]: regions on {name} surfaces are not supported by the direct method")
        else:
            fr = np.asarray(reg.frame, float)
            ch = Chart("plane", (np.asarray(reg.center, float) - c) / L, fr[:, 0], fr[:, 1], fr[:, 2], 0.0, 0.0,
                       np.zeros(2), np.array([L, L]), np.zeros(3), math.inf, math.inf)
        r0 = ch.frames(np.zeros(2))[0]
        out.append(Chart(ch.kind, ch.center, ch.axis, ch.x_axis, ch.y_axis, ch.big, ch.small, ch.p0, ch.pscale, r0,
                         ch.sheet, ch.valid))
    return out


# ----------------------------------------------------------------------------- screening


@dataclass(frozen=True, eq=False)
class _Grid:
    """Screening grid of one contact: offsets ``q`` (K, 2), distances (K,) (non-decreasing, the
    nominal point first), and the rows (K, 6) of ``u -> n^T delta``, ``o^T delta``, ``t^T delta`` and
    ``phi^T n`` at the points (unit frame)."""

    q: np.ndarray
    dist: np.ndarray
    wn: np.ndarray
    wo: np.ndarray
    wt: np.ndarray
    ws: np.ndarray


def _grid(ch: Chart, levels: np.ndarray, k: int) -> _Grid:
    q = np.vstack([np.zeros((1, 2))] + [ch.level_curve(float(rho), k) for rho in levels])
    dist = np.concatenate([[0.0], np.repeat(levels, k)])
    r, n, o = ch.frames(q)
    t = np.cross(n, o)
    # v . delta = [v; r x v] . u; single precision: the screen only ranks the motions
    row = lambda v: np.hstack([v, np.cross(r, v)]).astype(np.float32)  # noqa: E731
    return _Grid(q, dist.astype(np.float32), row(n), row(o), row(t), np.hstack([np.zeros_like(n), n]).astype(np.float32))


def _zeta_grid(G: _Grid, U: np.ndarray, code: int, mu: float, ms: float) -> np.ndarray:
    """zeta_i at every grid point for motions U (N, 6) (unit frame): (N, K)."""
    dn = U @ G.wn.T
    if code == 0:
        return dn
    q = np.hypot(U @ G.wo.T, U @ G.wt.T)
    if code == 1:
        return dn - mu * q
    s = U @ G.ws.T
    if code == 2:
        return dn - np.hypot(mu * q, ms * s)
    return dn - np.maximum(mu * q, ms * np.abs(s))


def _screen_dist(G: _Grid, U: np.ndarray, code: int, mu: float, ms: float, chunk: int = 2048,
                 weight: float = 1.0, antipodes: bool = False) -> np.ndarray:
    r"""The grid estimate of d_i(u), (N,): :math:`\min_k (\text{dist}_k + w\max(0, -\zeta_i(u, r_k)))` for
    unit motions in the unit frame: the smallest grid distance where :math:`\zeta_i \ge 0` when that
    is the minimum, and a finite ranking value when no grid point is consistent.

    ``antipodes``: the estimates of the rows of ``[U; -U]`` (2N,), from the products of ``U`` alone
    (:math:`\zeta_i(-u, r) = -n^T\delta - F`, ``F`` the friction term, even in ``u``: the same float32
    values as the products of ``-U``)."""
    N = len(U)
    out = np.empty(2 * N if antipodes else N)
    Ut = np.ascontiguousarray(U.T, dtype=np.float32)
    dist = G.dist[:, None]
    for a in range(0, N, chunk):
        e = min(a + chunk, N)
        # the grid points along the first axis: the minimum over them is a reduction across rows (fast)
        dn, F = _zeta_grid_parts(G, Ut[:, a:e], code, np.float32(mu), np.float32(ms))
        Z = dn if F is None else dn - F
        out[a:e] = np.min(dist - weight * np.minimum(Z, 0.0), axis=0)
        if antipodes:
            Z = -dn if F is None else -dn - F
            out[N + a:N + e] = np.min(dist - weight * np.minimum(Z, 0.0), axis=0)
    return out


def _zeta_grid_parts(G: _Grid, Ut: np.ndarray, code: int, mu: float, ms: float):
    """:func:`_zeta_grid` transposed, in parts: motions as the columns of Ut (6, N) -> ``n^T delta``
    (K, N) and the friction term ``F`` (K, N; None without friction), ``zeta = n^T delta - F``."""
    dn = G.wn @ Ut
    if code == 0:
        return dn, None
    q = np.hypot(G.wo @ Ut, G.wt @ Ut)
    if code == 1:
        return dn, mu * q
    s = G.ws @ Ut
    if code == 2:
        return dn, np.hypot(mu * q, ms * s)
    return dn, np.maximum(mu * q, ms * np.abs(s))


def _sphere5(n: int) -> np.ndarray:
    """A deterministic sample of the unit sphere of R^6 (fixed seed), with its antipodes: (2n, 6)."""
    x = np.random.default_rng(20050404).normal(size=(n, 6))
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    return np.vstack([x, -x])


def _pair_seeds(ga: _Grid, gb: _Grid, ca: Chart, cb: Chart, lev_a: np.ndarray, lev_b: np.ndarray):
    """Rotations about the lines through a point of ``lev_a`` (indices into ga) and one of ``lev_b``,
    both senses: motions (N, 6) (unit frame) and the pairs of grid indices (N, 2)."""
    ra = ca.frames(ga.q[lev_a])[0]
    rb = cb.frames(gb.q[lev_b])[0]
    A = np.repeat(ra, len(rb), axis=0)
    B = np.tile(rb, (len(ra), 1))
    U = np.hstack([np.cross(A, B), B - A])
    idx = np.column_stack([np.repeat(lev_a, len(lev_b)), np.tile(lev_b, len(lev_a))])
    nrm = np.linalg.norm(U, axis=1, keepdims=True)
    keep = nrm[:, 0] > 1e-12
    U = U[keep] / nrm[keep]
    idx = idx[keep]
    return np.vstack([U, -U]), np.vstack([idx, idx])


# ----------------------------------------------------------------------------- the local problem


def _c(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _d(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _hard_piece(u, r, n, dr, dn, mu, sigma, plain=False):
    r""":math:`\zeta = n^T\delta - \mu\sqrt{\|n\times\delta\|^2 + \sigma^2}` (frictionless: ``mu = 0``) and its
    gradients in ``u`` (6,) and in ``q`` (2,) at a point ``r`` with normal ``n`` and derivatives ``dr``,
    ``dn`` (two columns each), all plain floats (see :meth:`_Local._zeta_pieces`; the products written
    out: this runs a few thousand times per local solve).  ``plain``: the gradients as lists."""
    e0, e1, e2, f0, f1, f2 = u
    r0, r1, r2 = r
    n0, n1, n2 = n
    (a0, a1, a2), (b0, b1, b2) = dr
    (p0, p1, p2), (q0, q1, q2) = dn
    d0, d1, d2 = e0 + (f1 * r2 - f2 * r1), e1 + (f2 * r0 - f0 * r2), e2 + (f0 * r1 - f1 * r0)
    # d delta / d q_j = phi x dr_j
    x0, x1, x2 = f1 * a2 - f2 * a1, f2 * a0 - f0 * a2, f0 * a1 - f1 * a0
    y0, y1, y2 = f1 * b2 - f2 * b1, f2 * b0 - f0 * b2, f0 * b1 - f1 * b0
    val = n0 * d0 + n1 * d1 + n2 * d2
    gu = [n0, n1, n2, r1 * n2 - r2 * n1, r2 * n0 - r0 * n2, r0 * n1 - r1 * n0]
    gq = [(p0 * d0 + p1 * d1 + p2 * d2) + (n0 * x0 + n1 * x1 + n2 * x2),
          (q0 * d0 + q1 * d1 + q2 * d2) + (n0 * y0 + n1 * y1 + n2 * y2)]
    if mu != 0.0:
        c0, c1, c2 = n1 * d2 - n2 * d1, n2 * d0 - n0 * d2, n0 * d1 - n1 * d0
        qv = math.sqrt((c0 * c0 + c1 * c1 + c2 * c2) + sigma * sigma)
        if qv > 0.0:
            k0, k1, k2 = c0 / qv, c1 / qv, c2 / qv
        else:
            k0 = k1 = k2 = 0.0
        m0, m1, m2 = k1 * n2 - k2 * n1, k2 * n0 - k0 * n2, k0 * n1 - k1 * n0  # a x n
        s0, s1, s2 = d1 * k2 - d2 * k1, d2 * k0 - d0 * k2, d0 * k1 - d1 * k0  # d x a
        gu = [gu[0] - mu * m0, gu[1] - mu * m1, gu[2] - mu * m2,
              gu[3] - mu * (r1 * m2 - r2 * m1), gu[4] - mu * (r2 * m0 - r0 * m2), gu[5] - mu * (r0 * m1 - r1 * m0)]
        gq = [gq[0] - mu * ((s0 * p0 + s1 * p1 + s2 * p2) + (m0 * x0 + m1 * x1 + m2 * x2)),
              gq[1] - mu * ((s0 * q0 + s1 * q1 + s2 * q2) + (m0 * y0 + m1 * y1 + m2 * y2))]
        val = val - mu * qv
    return (val, gu, gq) if plain else (val, np.array(gu), np.array(gq))


class _Local:
    r"""The non-linear program of one mode (``rest``: the contacts held at rest; ``sign`` the sense of
    the rotation of a two-contact rest mode), variables ``z = (tau, q_1..q_m, motion variables)``:
    minimise ``tau`` s.t. ``tau >= ||r_i - r0_i||^2``, the smooth pieces of ``zeta_i >= 0`` for the
    contacts not at rest, and the normalisation of the motion."""

    def __init__(self, charts, code, mu, ms, rest: tuple, sign: float = 1.0, smooth: float = 0.0):
        self.ch, self.code, self.mu, self.ms = charts, code, mu, ms
        self.smooth = float(smooth)
        self.m = len(charts)
        self.rest, self.sign = tuple(rest), float(sign)
        self.nm = {0: 6, 1: 3, 2: 0}[len(self.rest)]
        self.nz = 1 + 2 * self.m + self.nm
        self._key = None
        # hard and frictionless contacts only: the constraints in plain floats (_eval_floats)
        self._plain = all(int(cd) in (0, 1) for cd in code)
        self._r0 = [tuple(float(x) for x in ch.r0) for ch in charts]
        self._mu = [float(mu[i]) if int(code[i]) == 1 else 0.0 for i in range(self.m)]

    # motion u(z) and du/dz (6, nz)
    def _motion(self, z, jets):
        m = self.m
        du = np.zeros((6, self.nz))
        if not self.rest:
            u = z[1 + 2 * m:]
            du[:, 1 + 2 * m:] = np.eye(6)
            return u, du
        if len(self.rest) == 1:
            j = self.rest[0]
            rj, _, drj, _ = jets[j]
            phi = z[1 + 2 * m:]
            u = np.concatenate([_cross3(rj, phi), phi])
            du[:3, 1 + 2 * j:3 + 2 * j] = -_skew(phi) @ drj  # d(r x phi) = dr x phi = -phi x dr
            du[:3, 1 + 2 * m:] = _skew(rj)
            du[3:, 1 + 2 * m:] = np.eye(3)
            return u, du
        j, k = self.rest
        rj, _, drj, _ = jets[j]
        rk, _, drk, _ = jets[k]
        s = self.sign
        u = s * np.concatenate([_cross3(rj, rk), rk - rj])
        du[:3, 1 + 2 * j:3 + 2 * j] = -s * _skew(rk) @ drj
        du[:3, 1 + 2 * k:3 + 2 * k] = s * _skew(rj) @ drk
        du[3:, 1 + 2 * j:3 + 2 * j] = -s * drj
        du[3:, 1 + 2 * k:3 + 2 * k] = s * drk
        return u, du

    def _eval(self, z):
        key = z.tobytes()
        if key == self._key:
            return self._val
        if self._plain:
            self._key, self._val = key, self._eval_floats(z)
            return self._val
        m = self.m
        jets = [self.ch[i].jet(z[1 + 2 * i:3 + 2 * i]) for i in range(m)]
        u, du = self._motion(z, jets)
        eps, phi = u[:3], u[3:]
        ul = u.tolist()
        cons, grads = [], []
        for i in range(m):
            r, n, dr, dn = jets[i]
            g = np.zeros(self.nz)
            dv = r - self.ch[i].r0
            g[0] = 1.0
            g[1 + 2 * i:3 + 2 * i] = -2.0 * (dv @ dr)
            cons.append(z[0] - dv @ dv)
            grads.append(g)
            if i in self.rest:
                continue
            if self.code[i] in (0, 1):  # the common models in plain floats (small arrays are slow)
                pieces = [_hard_piece(ul, r.tolist(), n.tolist(), dr.T.tolist(), dn.T.tolist(),
                                      float(self.mu[i]) if self.code[i] == 1 else 0.0, self.smooth)]
            else:
                d = eps + _cross3(phi, r)
                pieces = self._zeta_pieces(i, u, d, r, n, dr, dn, _skew(phi) @ dr)
            for val, gu, gq in pieces:
                g = gu @ du
                g[1 + 2 * i:3 + 2 * i] += gq
                cons.append(val)
                grads.append(g)
        ineq = (np.array(cons), np.array(grads))
        if self.nm:
            v = z[1 + 2 * m:]
            ge = np.zeros(self.nz)
            ge[1 + 2 * m:] = 2.0 * v
            eq = (np.array([v @ v - 1.0]), ge[None])
        else:
            eq = None
        self._key, self._val = key, (ineq, eq)
        return self._val

    def _eval_floats(self, z):
        """:meth:`_eval` for hard and frictionless contacts, in plain floats: the jets
        (:meth:`Chart.jet_floats`), the motion of the mode and the chain rule ``d zeta / dz = gu du/dz``
        written out for its sparse ``du/dz`` (see :meth:`_motion`)."""
        m, nz, om = self.m, self.nz, 1 + 2 * self.m
        zl = z.tolist()
        jets = [self.ch[i].jet_floats(zl[1 + 2 * i], zl[2 + 2 * i]) for i in range(m)]
        rest = self.rest
        if not rest:
            u = zl[om:om + 6]
        elif len(rest) == 1:
            rj = jets[rest[0]][0]
            phi = zl[om:om + 3]
            u = list(_c(rj, phi)) + phi
        else:
            rj, rk, sg = jets[rest[0]][0], jets[rest[1]][0], self.sign
            rr = _c(rj, rk)
            u = [sg * rr[0], sg * rr[1], sg * rr[2], sg * (rk[0] - rj[0]), sg * (rk[1] - rj[1]), sg * (rk[2] - rj[2])]
        cons, grads = [], []
        for i in range(m):
            r, n, dr1, dr2, dn1, dn2 = jets[i]
            r0 = self._r0[i]
            dv = (r[0] - r0[0], r[1] - r0[1], r[2] - r0[2])
            g = [0.0] * nz
            g[0] = 1.0
            g[1 + 2 * i], g[2 + 2 * i] = -2.0 * _d(dv, dr1), -2.0 * _d(dv, dr2)
            cons.append(zl[0] - _d(dv, dv))
            grads.append(g)
            if i in rest:
                continue
            val, gu, gq = _hard_piece(u, r, n, (dr1, dr2), (dn1, dn2), self._mu[i], self.smooth, plain=True)
            g = [0.0] * nz
            ga, gb = gu[:3], gu[3:]
            if not rest:
                g[om:om + 6] = gu
            elif len(rest) == 1:  # u = [r_j x phi; phi]
                j = rest[0]
                rj, _, drj1, drj2 = jets[j][:4]
                g[om:om + 3] = [x + y for x, y in zip(_c(ga, rj), gb)]
                phi = u[3:]
                g[1 + 2 * j] = _d(ga, _c(drj1, phi))
                g[2 + 2 * j] = _d(ga, _c(drj2, phi))
            else:  # u = s [r_j x r_k; r_k - r_j]
                j, k = rest
                rj, _, drj1, drj2 = jets[j][:4]
                rk, _, drk1, drk2 = jets[k][:4]
                sg = self.sign
                g[1 + 2 * j] = -sg * (_d(ga, _c(rk, drj1)) + _d(gb, drj1))
                g[2 + 2 * j] = -sg * (_d(ga, _c(rk, drj2)) + _d(gb, drj2))
                g[1 + 2 * k] = sg * (_d(ga, _c(rj, drk1)) + _d(gb, drk1))
                g[2 + 2 * k] = sg * (_d(ga, _c(rj, drk2)) + _d(gb, drk2))
            g[1 + 2 * i] += gq[0]
            g[2 + 2 * i] += gq[1]
            cons.append(val)
            grads.append(g)
        ineq = (np.array(cons), np.array(grads))
        if not self.nm:
            return ineq, None
        v = zl[om:]
        ge = [0.0] * nz
        ge[om:] = [2.0 * x for x in v]
        return ineq, (np.array([sum(x * x for x in v) - 1.0]), np.array([ge]))

    def _zeta_pieces(self, i, u, d, r, n, dr, dn, dd_q):
        """The smooth pieces (value, d/du (6,), d/dq_i (2,)) of zeta_i >= 0 for a contact not at rest."""
        code, mu, ms = int(self.code[i]), float(self.mu[i]), float(self.ms[i])
        phi = u[3:]
        dn_val = n @ d
        g_dn_u = np.concatenate([n, _cross3(r, n)])
        g_dn_q = d @ dn + n @ dd_q
        if code == 0:
            return [(dn_val, g_dn_u, g_dn_q)]
        c = _cross3(n, d)
        qv = math.sqrt(c @ c + self.smooth * self.smooth)  # the slip, smoothed (conservatively) at the apex
        a = c / qv if qv > 0 else np.zeros(3)
        an = _cross3(a, n)
        g_q_u = np.concatenate([an, _cross3(r, an)])
        # d q / d q_i = a . (dn x d + n x dd_q) = (d x a) . dn + (a x n) . dd_q
        g_q_q = _cross3(d, a) @ dn + an @ dd_q
        if code == 1:
            return [(dn_val - mu * qv, g_dn_u - mu * g_q_u, g_dn_q - mu * g_q_q)]
        s = phi @ n
        g_s_u = np.concatenate([np.zeros(3), n])
        g_s_q = phi @ dn
        if code == 2:
            F = math.hypot(mu * qv, ms * s)
            if F > 0:
                return [(dn_val - F, g_dn_u - (mu * mu * qv * g_q_u + ms * ms * s * g_s_u) / F,
                         g_dn_q - (mu * mu * qv * g_q_q + ms * ms * s * g_s_q) / F)]
            return [(dn_val, g_dn_u, g_dn_q)]
        return [(dn_val - mu * qv, g_dn_u - mu * g_q_u, g_dn_q - mu * g_q_q),
                (dn_val - ms * s, g_dn_u - ms * g_s_u, g_dn_q - ms * g_s_q),
                (dn_val + ms * s, g_dn_u + ms * g_s_u, g_dn_q + ms * g_s_q)]

    def solve(self, z0, tau_max: float, maxiter: int = 100, ftol: float = 1e-15):
        from scipy.optimize import minimize

        bounds = [(0.0, tau_max)]
        for ch in self.ch:
            s = ch.sheet * (1.0 - 1e-9)
            bounds += [(-s, s), (None, None)]
        bounds += [(None, None)] * self.nm
        cons = [{"type": "ineq", "fun": lambda z: self._eval(z)[0][0], "jac": lambda z: self._eval(z)[0][1]}]
        if self.nm:
            cons.append({"type": "eq", "fun": lambda z: self._eval(z)[1][0], "jac": lambda z: self._eval(z)[1][1]})
        c = np.zeros(self.nz)
        c[0] = 1.0
        res = minimize(lambda z: z[0], z0, jac=lambda z: c, bounds=bounds, constraints=cons, method="SLSQP",
                       options={"maxiter": maxiter, "ftol": ftol})
        return res.x, res

    def start(self, u, q, tau=None):
        """Variables z from a motion (unit frame), offsets (m, 2)."""
        q = np.asarray(q, dtype=float)
        d2 = [float(np.sum((self.ch[i].frames(q[i])[0] - self.ch[i].r0) ** 2)) for i in range(self.m)]
        z = [max(d2) if tau is None else tau]
        z += list(q.ravel())
        if not self.rest:
            z += list(u / np.linalg.norm(u))
        elif len(self.rest) == 1:
            phi = u[3:]
            z += list(phi / max(np.linalg.norm(phi), 1e-300))
        return np.array(z, dtype=float)

    def motion(self, z) -> np.ndarray:
        jets = [self.ch[i].jet(z[1 + 2 * i:3 + 2 * i]) for i in range(self.m)]
        return self._motion(z, jets)[0]


# ----------------------------------------------------------------------------- the method


@dataclass(frozen=True, eq=False)
class CurvedRhoS:
    r"""Result of :func:`direct_rho_s`.

    Attributes
    ----------
    value : float
        The smallest attained radius found (original units), ``inf`` when no consistent motion was
        found below the cap.
    motion : ndarray (6,) or None
        Unit motion ``[epsilon; phi]`` in the frame of the grasp.
    positions, normals : ndarray (m, 3) or None
        Contact positions (on the surfaces / faces) and inward normals there.
    params : ndarray (m, 2) or None
        Their surface parameters (curved) or in-face coordinates along ``(o, t)`` (planar).
    zeta : ndarray (m,) or None
        :math:`\zeta_i(u, r_i)` recomputed by :func:`graspkit._curved_margins.zeta_values`.
    rest : tuple of int
        Contacts at rest (the mode of the local solve that gave the value).
    candidates : tuple of dict
        The local solves: ``mode``, ``rest``, ``start`` (screened value) and ``rho`` (attained).
    screened : int
        Motions screened.
    released : bool
        The final polish with the rest contacts released found no smaller value (a local check).
    """

    value: float
    motion: np.ndarray | None
    positions: np.ndarray | None
    normals: np.ndarray | None
    params: np.ndarray | None
    zeta: np.ndarray | None
    rest: tuple
    candidates: tuple
    screened: int
    released: bool


def _to_original(u: np.ndarray, c: np.ndarray, L: float) -> np.ndarray:
    """Unit-frame motion -> the grasp frame (delta scaled by L, the same cone conditions), unit norm."""
    uo = np.concatenate([L * u[:3] - np.cross(u[3:], c), u[3:]])
    return uo / np.linalg.norm(uo)


def _exact(regions, charts, code, mu, ms, u_orig, q):
    """Positions, normals, parameters, zeta (exact, grasp frame) and distances at offsets q (m, 2)."""
    from ._curved_margins import zeta_values

    m = len(charts)
    pos, nrm, par = np.empty((m, 3)), np.empty((m, 3)), np.empty((m, 2))
    for i, (reg, ch) in enumerate(zip(regions, charts)):
        p = ch.params(q[i])
        par[i] = p
        if ch.kind == "plane":
            pos[i] = reg.point(p)
            nrm[i] = np.asarray(reg.frame, float)[:, 0]
        else:
            pos[i] = reg.surface.point(p)
            nrm[i] = reg.surface.normal(p)
    z = np.array([zeta_values(u_orig[None, :3], u_orig[None, 3:], pos[i:i + 1], nrm[i:i + 1], int(code[i]),
                              float(mu[i]), float(ms[i]))[0, 0] for i in range(m)])
    dist = np.linalg.norm(pos - np.array([reg.center for reg in regions]), axis=1)
    return pos, nrm, par, z, dist


def _restore(loc: _Local, u: np.ndarray, q: np.ndarray, steps: int = 3) -> np.ndarray:
    """Feasibility restoration of the slipping contacts at a fixed motion (unit frame): Newton steps
    along the q-gradient of their most violated piece until every piece is >= 0 (SLSQP stops with
    violations at rounding level)."""
    q = q.copy()
    for i in range(loc.m):
        if i in loc.rest:
            continue
        for _ in range(steps):
            r, n, dr, dn = loc.ch[i].jet(q[i])
            d = u[:3] + _cross3(u[3:], r)
            pieces = loc._zeta_pieces(i, u, d, r, n, dr, dn, _skew(u[3:]) @ dr)
            val, _, gq = min(pieces, key=lambda p: p[0])
            if val >= 0.0:
                break
            gg = float(gq @ gq)
            if gg <= 0.0:
                break
            q[i] = q[i] + (-val * (1.0 + 1e-6) + 1e-15) / gg * gq
    return q


def direct_rho_s(regions, code, mu, ms, upper: float, *, scale: float = 1.0, levels: int = 12,
                 level_points: int = 20, pair_points: int = 10, pair_level_step: int = 2, sphere: int = 3000, sphere_keep: int = 400,
                 n_local: int = 4, family_ratio: float = 2.5, rest_rtol: float = 1e-3, release_iters: int = 25,
                 polish_iters: int = 200,
                 release_rounds: int = 3, improve_rtol: float = 1e-10, zeta_rtol: float = 1e-13,
                 smooth: tuple = (1e-5, 1e-8), exact_iters: int = 15, stage_ftol: float = 1e-12, distinct: float = 0.05,
                 basin_tol: float = 1e-3,
                 release_single: bool = False, sphere_local: int = 1, starts=None) -> CurvedRhoS:
    r""":math:`\rho^s` by the screening and the local solves of the module docstring.

    Parameters
    ----------
    regions : sequence of PlanarRegion or SurfaceRegion
    code, mu, ms : arrays (m,)
        Contact models (0 frictionless, 1 hard, 2 soft elliptic, 3 soft linear) and the (reduced)
        friction coefficients.
    upper : float
        Upper end of the search (original units): values above it are reported as ``inf``.
    scale : float
        Wrench scale of the zero test: a contact counts as consistent when
        :math:`\zeta_i \ge -\text{zeta\_rtol}\cdot\text{scale}`.
    levels, level_points : int
        Screening grid of each contact: ``levels`` distance levels equally spaced in ``(0, upper]``
        (below the validity radius of the tube), ``level_points`` points on each.
    pair_points, pair_level_step : int
        Points per level of each contact for the rotations about lines through two of them, on
        every ``pair_level_step``-th level.
    sphere, sphere_keep : int
        Size of the deterministic sample of the unit sphere of motions (with antipodes: ``2 sphere``),
        ranked on a coarse subgrid; the best ``sphere_keep`` are screened on the full grids.
    n_local, sphere_local : int
        Best distinct screened candidates solved locally; the best of each pair family is solved
        too when its screened value is within ``family_ratio`` times the best, and the best
        ``sphere_local`` distinct motions of the sphere sample always.
    rest_rtol : float
        A contact counts as near rest when :math:`\|\delta_i\| \le` ``rest_rtol`` :math:`\|u\|` (unit frame).
    release_iters, release_rounds, polish_iters : int
        SLSQP iterations of a release solve, rounds of release polishing of the best, and SLSQP
        iterations of the final polish of a best with no contact at rest.
    basin_tol : float
        A local solve from the screen whose first (coarse) stage ends within this (motion: 1 - cos,
        offsets: relative) of the best solution so far is stopped there (the same basin).
    improve_rtol : float
        A local solve replaces the best only when it is smaller by this relative amount (so that
        equal values from other modes do not change the reported mode).
    smooth, exact_iters : tuple of float, int
        The smoothing ladder of the slip :math:`\sqrt{\|n\times\delta\|^2 + \sigma^2}` (unit frame) of the
        modes with a slipping contact (conservative: a smoothed feasible point is feasible), and the
        iterations of the final exact solve.
    zeta_rtol : float
        The attained check: every :math:`\zeta_i \ge -` ``zeta_rtol * scale``.
    starts : array (K, 6), optional
        Extra motions ``[epsilon; phi]`` in the grasp frame (e.g. consistent motions that Algorithm 1
        found below the screened optimum), each solved locally in the mode with no contact at rest.
    """
    m = len(regions)
    code = np.asarray(code)
    mu = np.asarray(mu, float)
    ms = np.asarray(ms, float)
    r0 = np.array([np.asarray(reg.center, float) for reg in regions])
    c = r0.mean(axis=0)
    L = float(max(np.max(np.linalg.norm(r0 - c, axis=1)), 1e-300))
    charts = make_charts(regions, c, L)
    ms_u = ms / L
    cap = upper / L
    top = min(cap, 0.999 * min(ch.valid for ch in charts))
    lev = top * np.arange(1, levels + 1) / levels
    grids = [_grid(ch, lev, level_points) for ch in charts]
    ztol = zeta_rtol * scale

    def screened(U, skip=(), antipodes=False):
        """max_i of the grid estimates of d_i(u) over the contacts not in ``skip`` (N,; with
        ``antipodes`` those of ``[U; -U]``, 2N)."""
        D = np.zeros(2 * len(U) if antipodes else len(U))
        for i in range(m):
            if i not in skip:
                D = np.maximum(D, _screen_dist(grids[i], U, int(code[i]), float(mu[i]), float(ms_u[i]),
                                               antipodes=antipodes))
        return D

    # family 1: the sphere sample (mode: no contact at rest), ranked on a coarse subgrid first (every
    # third level, every other point), the best ``sphere_keep`` on the full grids
    U1 = _sphere5(sphere)
    sel = np.concatenate([[0]] + [1 + lv * level_points + np.arange(0, level_points, 2)
                                  for lv in range(2, levels, 3)])
    coarse = [_Grid(*(getattr(G, f)[sel] for f in ("q", "dist", "wn", "wo", "wt", "ws"))) for G in grids]
    Dc = np.zeros(len(U1))
    for i in range(m):  # U1 = [x; -x]: the products of x serve both halves
        Dc = np.maximum(Dc, _screen_dist(coarse[i], U1[:sphere], int(code[i]), float(mu[i]), float(ms_u[i]),
                                         antipodes=True))
    U1 = U1[np.argsort(Dc)[:sphere_keep]]
    D1 = screened(U1)
    cands = [(float(D1[k]), U1[k], (), 1.0) for k in np.argsort(D1)[: 4 * n_local] if np.isfinite(D1[k])]
    nscreen = len(U1)
    best_D = float(np.min(D1)) if len(D1) else math.inf
    # family 2: rotations about lines through two grid points of one level (mode: both at rest)
    sub = np.arange(0, level_points, max(1, level_points // pair_points))
    for lv in range(pair_level_step - 1, levels, pair_level_step):
        if lev[lv] > best_D:
            break
        ids = 1 + lv * level_points + sub
        for j in range(m):
            for k in range(j + 1, m):
                U2, idx = _pair_seeds(grids[j], grids[k], charts[j], charts[k], ids, ids)
                D2 = np.maximum(screened(U2[:len(U2) // 2], skip=(j, k), antipodes=True), lev[lv])  # U2 = [U; -U]
                nscreen += len(U2)
                order = np.argsort(D2)[:n_local]
                half = len(U2) // 2
                for kk in order:
                    if np.isfinite(D2[kk]):
                        cands.append((float(D2[kk]), U2[kk], (j, k), 1.0 if kk < half else -1.0, idx[kk]))
                if len(D2):
                    best_D = min(best_D, float(D2.min()))
    cands.sort(key=lambda t: t[0])
    chosen = []
    for cd in cands:
        if all(abs(float(cd[1] @ o[1])) < math.cos(distinct) or cd[2] != o[2] for o in chosen):
            chosen.append(cd)
        if len(chosen) >= n_local:
            break
    for fam in sorted({cd[2] for cd in cands}):  # the best of every family too, unless far behind
        # (the sphere sample's screened values are cruder than those of the rest seeds: its best
        # ``sphere_local`` distinct motions are always solved)
        picked = [o for o in chosen if o[2] == fam]
        want = sphere_local if fam == () else 1
        for cd in cands:
            if len(picked) >= want:
                break
            if cd[2] != fam or any(cd is o for o in chosen):
                continue
            if fam != () and cd[0] > family_ratio * cands[0][0]:
                break
            if all(abs(float(cd[1] @ o[1])) < math.cos(distinct) for o in picked):
                chosen.append(cd)
                picked.append(cd)

    tau_max = (1.05 * cap) ** 2
    best = None
    log = []

    def start_offsets(u, rest, idx=None):
        q = np.zeros((m, 2))
        for i in range(m):
            Z = _zeta_grid(grids[i], u[None].astype(np.float32), int(code[i]), np.float32(mu[i]), np.float32(ms_u[i]))[0]
            q[i] = grids[i].q[int(np.argmin(grids[i].dist - np.minimum(Z, 0.0)))]
        if idx is not None:
            q[rest[0]] = grids[rest[0]].q[idx[0]]
            q[rest[1]] = grids[rest[1]].q[idx[1]]
        return q

    def run(rest, sign, z0_u, q0, tag, screened_value, maxiter=100):
        nonlocal best
        z = None
        # the smoothed slip, from coarse to fine (see _Local), then the exact one: a few iterations
        # only (it crawls when a slipping contact is near its apex; follow() then puts it at rest)
        ladder = [(sm, maxiter) for sm in smooth] + [(0.0, min(maxiter, exact_iters))] if len(rest) < 2 else [(0.0, maxiter)]
        for k, (sm, it) in enumerate(ladder):
            loc = _Local(charts, code, mu, ms_u, rest, sign, smooth=sm)
            z, res = loc.solve(loc.start(z0_u, q0) if z is None else z, tau_max, maxiter=it,
                               ftol=1e-15 if k == len(ladder) - 1 else stage_ftol)
            if k < len(ladder) - 1 and tag == "screen" and best is not None:
                # a smoothed stage reached the basin of the best so far: the rest would retrace it (on
                # the pipe the sphere sample's start reaches it after the second stage)
                uu = loc.motion(z)
                uu = _to_original(uu, c, L)
                if float(uu @ best[1]) > 1.0 - basin_tol and \
                        np.max(np.abs(z[1:1 + 2 * m].reshape(m, 2) - best[8])) < basin_tol * max(cap, 1.0):
                    log.append({"mode": "same-basin", "rest": tuple(int(i) for i in rest),
                                "start": float(screened_value * L), "rho": float(best[0])})
                    return None
        q = z[1:1 + 2 * m].reshape(m, 2)
        u = loc.motion(z)
        if not np.all(np.isfinite(u)) or np.linalg.norm(u) == 0.0:
            return None
        q = _restore(loc, u, q)
        uo = _to_original(u, c, L)
        pos, nrm, par, zt, dist = _exact(regions, charts, code, mu, ms, uo, q)
        ok = bool(np.all(zt >= -ztol) and np.all(np.abs(q[:, 0]) <= np.array([ch.sheet for ch in charts])))
        val = float(dist.max())
        log.append({"mode": tag, "rest": tuple(int(i) for i in rest), "start": float(screened_value * L),
                    "rho": val if ok else math.inf})
        if ok and (best is None or val < best[0] * (1 - improve_rtol)):
            best = (val, uo, pos, nrm, par, zt, tuple(rest), u, q)
        return (val, u, q, ok)

    def follow(out, rest):
        """Put the contacts found near rest at rest, and re-solve."""
        if out is None or not out[3]:
            return
        val, u, q, _ = out
        slip = np.array([np.linalg.norm(u[:3] + np.cross(u[3:], charts[i].frames(q[i])[0])) for i in range(m)])
        near = [i for i in range(m) if i not in rest and slip[i] <= rest_rtol * np.linalg.norm(u)]
        new = tuple(sorted(set(rest) | set(near)))
        if len(new) > 2:  # more than two near rest: the two nearest
            new = tuple(sorted(sorted(new, key=lambda i: slip[i])[:2]))
        if near and new != tuple(sorted(rest)):
            sign = 1.0
            if len(new) == 2:
                rj = charts[new[0]].frames(q[new[0]])[0]
                rk = charts[new[1]].frames(q[new[1]])[0]
                sign = 1.0 if float(u[3:] @ (rk - rj)) >= 0 else -1.0
            run(new, sign, u, q, "rest", val / L)

    if starts is not None:  # to the centred unit frame (the inverse of _to_original), solved first
        for uo in np.atleast_2d(np.asarray(starts, float)):
            u0 = np.concatenate([(uo[:3] + np.cross(uo[3:], c)) / L, uo[3:]])
            u0 = u0 / np.linalg.norm(u0)
            chosen.insert(0, (float(screened(u0[None])[0]), u0, (), 1.0))
    for cd in chosen:
        D, u0, rest, sign = cd[:4]
        q0 = start_offsets(u0, rest, cd[4] if len(cd) > 4 else None)
        out = run(rest, sign, u0, q0, "screen", D)
        follow(out, rest)
    # polish the best: release its rest contacts (a local check across the kink of zeta at the apex),
    # put the contacts that come to rest at rest; repeat while that lowers the value
    released = True
    for _ in range(release_rounds):
        if best is None:
            break
        val0, u, q, rest = best[0], best[7], best[8], best[6]
        if not rest:  # a solution with every contact slipping: a full polish in its own mode
            run((), 1.0, u, q, "polish", val0 / L, maxiter=polish_iters)
            released = best[0] >= val0 * (1 - improve_rtol)
            if released:
                break
            continue
        for sub_rest in [()] + ([(i,) for i in rest] if len(rest) == 2 and release_single else []):
            out = run(sub_rest, 1.0, u, q, "release", val0 / L, maxiter=release_iters)
            follow(out, sub_rest)
        released = best[0] >= val0 * (1 - improve_rtol)
        if released:
            break
    if best is None or best[0] > upper:
        return CurvedRhoS(math.inf, None, None, None, None, None, (), tuple(log), nscreen, released)
    val, uo, pos, nrm, par, zt, rest = best[:7]
    return CurvedRhoS(val, uo, pos, nrm, par, zt, rest, tuple(log), nscreen, released)
