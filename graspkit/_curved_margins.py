r"""Inner maximisation of paper 003, eq. (40), on curved contact regions (cylinders, torus sections).

For a fixed unit motion :math:`u = [\varepsilon; \varphi]` and one contact on a curved surface ``S``,

.. math:: g_i(u) = \max_{r \in R_i} \zeta_i(u, r),\qquad R_i = S \cap \bar B(r_{0i}, \rho)\ \text{(eq. 11)},

with :math:`\delta = \varepsilon + \varphi\times r` (eq. 12), the functional movement
:math:`d = [n^T\delta,\ o^T\delta,\ t^T\delta,\ \varphi^T n]` in the frame at ``r`` (eqs. 3-5, 14) and
:math:`\zeta_i` of Algorithm 1, step 2.  Only the normal ``n(r)`` enters: :math:`d_n = n^T\delta`,
:math:`\sqrt{d_o^2 + d_t^2} = \|n\times\delta\|` (any tangent frame), :math:`d_s = \varphi^T n`.  The
normal turns with ``r``, so :math:`\zeta_i` is no longer concave in ``r`` (on a planar face it is,
see :mod:`graspkit.robustness`).

Parametrisation of the region
-----------------------------
Both surfaces have the distance structure :math:`\|r(p) - r_0\|^2 = 4 a^2\sin^2(\Delta p_1/2) + w(p_1)
\cdot h(\Delta p_2)`, ``p_1`` the angle round the tube (radius ``a``: the cylinder's radius, the
torus's minor radius) and ``p_2`` the other parameter:

* cylinder ``(theta, s)``: :math:`\|r - r_0\|^2 = 4R^2\sin^2(\Delta\theta/2) + \Delta s^2`;
* torus ``(phi, psi)``: :math:`\|r - r_0\|^2 = 4r^2\sin^2(\Delta\phi/2) + 2B(\phi)\sin^2(\Delta\psi/2)`,
  :math:`B(\phi) = 2(R + r\cos\phi)(R + r\cos\phi_0)`.

So :math:`R_i = \{|\Delta p_1| \le P,\ |\Delta p_2| \le W(p_1)\}` exactly, with
:math:`P = 2\arcsin(\rho/2a)` and a closed-form half-width ``W`` (zero at :math:`\Delta p_1 = \pm P`).
With :math:`p_1 = p_{01} + P\alpha`, :math:`p_2 = p_{02} + W\beta` the unit square maps onto the
region; the boundary (where the ball constraint binds) is the closed curve
:math:`p_1 = p_{01} + P\cos\gamma`, :math:`p_2 = p_{02} + \operatorname{sgn}(\sin\gamma) W`, smooth in
:math:`\gamma` (``W`` is evaluated as :math:`2a\sqrt{\sin(P\sin^2\frac\gamma2)\sin(P\cos^2\frac\gamma2)}`
and its torus analogue, free of cancellation, so boundary points are on the sphere to rounding).
Requires :math:`\rho < 2a` (the region does not wrap round the tube) and, on a torus,
:math:`\rho < 2(R - r)`; larger radii raise :class:`~graspkit.errors.SpecError`.

Maximisation
------------
1. A deterministic grid: ``boundary`` points equally spaced in :math:`\gamma` and an interior
   ``interior x interior`` grid in :math:`(\alpha, \beta)`.
2. Polish (``accurate=True``): zooming grids in :math:`\gamma` about the best two local maxima of the
   boundary grid (no smoothness needed: the maximum may sit at a kink); from the best two interior grid points, a safeguarded Newton ascent on the smooth
   :math:`\zeta_i` (finite-difference gradient and Hessian in scaled parameters, steps kept only when
   they increase :math:`\zeta_i` inside the region), and a Newton solve of :math:`n\times\delta = 0`
   (the points where the tangential movement vanishes: the kink of :math:`-\mu\|n\times\delta\|`, the
   interior maximiser of a hard contact in the planar case).  Every candidate is a feasible point;
   the best is returned, so the value is always attained.  :func:`curved_margins_many` runs this for
   every contact of a grasp in one pass (:class:`PatchRows`: cylinders and tori in one batch, each
   iteration stopping per contact and motion as a call on that motion alone would), since on these
   small arrays the cost is per numpy call rather than per point.

Soft linear contacts (SFCl) have further kink curves (:math:`\mu q = \mu_s|d_s|`, :math:`d_s = 0`) that
the polish does not follow: an interior maximum on such a ridge is found to the accuracy of the
smooth Newton ascent (typically 1e-6 relative), not to rounding.

References
----------
Y. Zheng and W.-H. Qian, IJRR 24(4), 2005: eqs. (11), (12), (14), (40); section 6, Example 2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import SpecError

__all__ = ["CurvedPatch", "PatchRows", "make_patch", "zeta_values", "curved_margins", "curved_margins_many",
           "zeta_grad_u", "apex_flags", "kkt_newton", "kkt_newton_many"]



def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product over the last axis, broadcasting (written out: np.cross and np.stack are slow on
    the small arrays of this module)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    x = a1 * b2 - a2 * b1
    out = np.empty(x.shape + (3,))
    out[..., 0] = x
    out[..., 1] = a2 * b0 - a0 * b2
    out[..., 2] = a0 * b1 - a1 * b0
    return out


def _cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product of two (3,) vectors (np.cross is slow on small arrays)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


@dataclass(frozen=True, eq=False)
class CurvedPatch:
    """The region ``S ∩ ball(r0, rho)`` of one contact on a cylinder or a torus section.

    Attributes
    ----------
    kind : {"cylinder", "torus"}
    p0 : ndarray (2,)
        Surface parameters of the nominal contact.
    r0 : ndarray (3,)
        Nominal contact point ``surface.point(p0)``.
    rho : float
    P : float
        Half-range of the tube angle ``p_1`` in the region.
    scale : ndarray (2,)
        ``(P, W(p_01))``: the extents of the region in its parameters (the unit of the scaled
        parameters of the Newton polish).
    """

    kind: str
    center: np.ndarray
    axis: np.ndarray
    x_axis: np.ndarray
    y_axis: np.ndarray
    big: float  # cylinder radius / torus major radius
    small: float  # torus minor radius (0 for a cylinder)
    p0: np.ndarray
    r0: np.ndarray
    rho: float
    P: float
    scale: np.ndarray
    grid_p: np.ndarray  # (K, 2) parameters; the first n_boundary are on the boundary
    grid_pts: np.ndarray  # (K, 3)
    grid_nrm: np.ndarray  # (K, 3)
    grid_gamma: np.ndarray  # (n_boundary,)
    n_boundary: int

    # -- surface evaluation (no validation: internal) ------------------------------------------

    def frames(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Points, inward normals and first tangents ``o`` at parameters ``p`` (..., 2)."""
        a, b = p[..., 0:1], p[..., 1:2]
        if self.kind == "cylinder":
            ca, sa = np.cos(a), np.sin(a)
            e = ca * self.x_axis + sa * self.y_axis
            pts = self.center + b * self.axis + self.big * e
            o = -sa * self.x_axis + ca * self.y_axis
            return pts, -e, o
        ca, sa = np.cos(a), np.sin(a)
        w = np.cos(b) * self.x_axis + np.sin(b) * self.y_axis
        pts = self.center + (self.big + self.small * ca) * w + (self.small * sa) * self.axis
        n = -(ca * w + sa * self.axis)
        o = -sa * w + ca * self.axis
        return pts, n, o

    def _tube(self) -> float:
        return self.big if self.kind == "cylinder" else self.small

    def dist2(self, p: np.ndarray) -> np.ndarray:
        """``||r(p) - r0||^2`` without cancellation, shape (...)."""
        d1 = p[..., 0] - self.p0[0]
        d2 = p[..., 1] - self.p0[1]
        a = self._tube()
        first = (2.0 * a * np.sin(0.5 * d1)) ** 2
        if self.kind == "cylinder":
            return first + d2 * d2
        B = 2.0 * (self.big + self.small * np.cos(p[..., 0])) * (self.big + self.small * math.cos(self.p0[0]))
        return first + 2.0 * B * np.sin(0.5 * d2) ** 2

    def _halfwidth(self, sh: np.ndarray, ch: np.ndarray, p1: np.ndarray) -> np.ndarray:
        """W(p1) at p1 = p01 + P (ch - sh) (sh = (1 - alpha)/2, ch = (1 + alpha)/2)."""
        a = self._tube()
        rest = 4.0 * a * a * np.maximum(np.sin(self.P * sh) * np.sin(self.P * ch), 0.0)  # rho^2 - 4a^2 sin^2(dp1/2)
        if self.kind == "cylinder":
            return np.sqrt(rest)
        B = 2.0 * (self.big + self.small * np.cos(p1)) * (self.big + self.small * math.cos(self.p0[0]))
        return 2.0 * np.arcsin(np.minimum(np.sqrt(rest / (2.0 * B)), 1.0))

    def boundary(self, gamma: np.ndarray) -> np.ndarray:
        """Parameters of the boundary point at curve parameter ``gamma`` (...,) -> (..., 2)."""
        sh, ch = np.sin(0.5 * gamma) ** 2, np.cos(0.5 * gamma) ** 2
        p1 = self.p0[0] + self.P * np.cos(gamma)
        W = self._halfwidth(sh, ch, p1)
        return np.stack([p1, self.p0[1] + np.sign(np.sin(gamma)) * W], axis=-1)

    def box(self, alpha: np.ndarray, beta: np.ndarray) -> np.ndarray:
        """Parameters at square coordinates ``(alpha, beta)`` in [-1, 1]^2 -> (..., 2)."""
        p1 = self.p0[0] + self.P * alpha
        W = self._halfwidth(0.5 * (1.0 - alpha), 0.5 * (1.0 + alpha), p1)
        return np.stack([p1, self.p0[1] + beta * W], axis=-1)

    def contains(self, p: np.ndarray, rtol: float = 1e-12) -> np.ndarray:
        """Whether ``r(p)`` is in the closed ball (to ``rtol`` relative in the squared distance) and
        ``|p_1 - p_01| <= pi`` (the same sheet of the tube)."""
        return (self.dist2(p) <= self.rho**2 * (1.0 + rtol)) & (np.abs(p[..., 0] - self.p0[0]) <= math.pi)


def make_patch(region, rho: float, boundary: int = 48, interior: int = 7) -> CurvedPatch:
    """The :class:`CurvedPatch` of a :class:`~graspkit.contact_regions.SurfaceRegion` at radius ``rho``.

    Parameters
    ----------
    region : SurfaceRegion
        On a :class:`~graspkit.geometry.surfaces.Cylinder` or
        :class:`~graspkit.geometry.surfaces.TorusSection`.
    rho : float
        Radius, ``> 0``.
    boundary, interior : int
        Grid sizes: points on the boundary curve, and the interior grid per side.

    Raises
    ------
    SpecError
        Another surface type, or ``rho`` so large that the region wraps round the tube.
    """
    surf = region.surface
    name = type(surf).__name__
    p0 = np.array(region.params0, dtype=float)
    if name == "Cylinder":
        kind, big, small, tube = "cylinder", float(surf.radius), 0.0, float(surf.radius)
    elif name == "TorusSection":
        kind, big, small, tube = "torus", float(surf.major_radius), float(surf.minor_radius), float(surf.minor_radius)
        if rho >= 2.0 * (big - small):
            raise SpecError(
                f"rho: a region on a torus needs rho < 2 (R - r) = {2 * (big - small):.6g} (it would reach round "
                f"the bend), got {rho!r}"
            )
    else:
        raise SpecError(f"regions on {name} surfaces are not supported for rho > 0")
    if rho >= 2.0 * tube:
        raise SpecError(
            f"rho: a region on a {kind} of tube radius {tube:.6g} needs rho < {2 * tube:.6g} (it would wrap round "
            f"the tube), got {rho!r}"
        )
    P = 2.0 * math.asin(rho / (2.0 * tube))
    proto = CurvedPatch(kind, np.asarray(surf.center, float), np.asarray(surf.axis, float),
                        np.asarray(surf.x_axis, float), np.asarray(surf.y_axis, float), big, small, p0,
                        np.zeros(3), float(rho), P, np.ones(2), np.zeros((0, 2)), np.zeros((0, 3)),
                        np.zeros((0, 3)), np.zeros(0), 0)
    r0 = proto.frames(p0)[0]
    W0 = float(proto._halfwidth(np.array(0.5), np.array(0.5), np.array(p0[0])))
    gam = np.linspace(0.0, 2.0 * np.pi, boundary, endpoint=False)
    lv = np.linspace(-1.0, 1.0, interior + 2)[1:-1]
    A, Bm = np.meshgrid(lv, lv, indexing="ij")
    gp = np.vstack([proto.boundary(gam), proto.box(A.ravel(), Bm.ravel())])
    pts, nrm, _ = proto.frames(gp)
    return CurvedPatch(kind, proto.center, proto.axis, proto.x_axis, proto.y_axis, big, small, p0, r0, float(rho), P,
                       np.array([P, W0]), gp, pts, nrm, gam, boundary)


def zeta_values(eps: np.ndarray, phi: np.ndarray, pts: np.ndarray, nrm: np.ndarray, code: int, mu: float,
                ms: float) -> np.ndarray:
    r""":math:`\zeta_i` at points ``pts`` with inward normals ``nrm`` for motions ``[eps; phi]``.

    ``eps``, ``phi``: (M, 3); ``pts``, ``nrm``: (K, 3) (shared) or (M, K, 3); returns (M, K).
    ``code``: 0 frictionless, 1 hard, 2 soft elliptic, 3 soft linear (as in :mod:`graspkit.robustness`);
    or, with ``mu`` and ``ms``, arrays (M,): one contact model per motion (rows of :class:`PatchRows`).
    """
    if np.ndim(code):
        return _zeta_values_rows(eps, phi, pts, nrm, code, mu, ms)
    e, f = eps[:, None, :], phi[:, None, :]
    d = e + _cross(f, pts)
    dn = _dot(d, nrm)
    if code == 0:
        return dn
    c = _cross(nrm, d)
    q = np.sqrt(_dot(c, c))
    if code == 1:
        return dn - mu * q
    s = _dot(f, nrm)
    if code == 2:
        return dn - np.hypot(mu * q, ms * s)
    return dn - np.maximum(mu * q, ms * np.abs(s))


def _zeta_values_rows(eps, phi, pts, nrm, code, mu, ms) -> np.ndarray:
    """:func:`zeta_values` with one model per row: ``code``, ``mu``, ``ms`` arrays (M,); the same
    arithmetic per model."""
    soft = bool(np.max(code) >= 2)
    code, mu, ms = code[:, None], mu[:, None], ms[:, None]
    e, f = eps[:, None, :], phi[:, None, :]
    d = e + _cross(f, pts)
    dn = _dot(d, nrm)
    c = _cross(nrm, d)
    mq = mu * np.sqrt(_dot(c, c))
    F = np.where(code == 1, mq, 0.0)
    if not soft:  # hard and frictionless rows only (the pipe's): the soft models' terms are not needed
        return dn - F
    s = _dot(f, nrm)
    F = np.where(code == 2, np.hypot(mq, ms * s), F)
    F = np.where(code == 3, np.maximum(mq, ms * np.abs(s)), F)
    return dn - F


_GRID_MAPS: dict = {}


def _grid_maps(patch: CurvedPatch) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""The linear maps of ``u`` at the patch's grid points (cached per patch): :math:`d_n = n^T\delta`
    (6, K), :math:`n\times\delta` (6, 3K) and :math:`s = n^T\varphi` (6, K), with
    :math:`n\times\delta = [n]_\times\varepsilon + ((n^Tr) I - r n^T)\varphi`."""
    key = id(patch)
    hit = _GRID_MAPS.get(key)
    if hit is not None and hit[0] is patch:
        return hit[1]
    r, n = patch.grid_pts, patch.grid_nrm
    K = len(r)
    An = np.hstack([n, _cross(r, n)]).T
    Mc = np.zeros((K, 3, 6))
    Mc[:, 0, 1], Mc[:, 0, 2] = -n[:, 2], n[:, 1]
    Mc[:, 1, 0], Mc[:, 1, 2] = n[:, 2], -n[:, 0]
    Mc[:, 2, 0], Mc[:, 2, 1] = -n[:, 1], n[:, 0]
    Mc[:, :, 3:] = _dot(n, r)[:, None, None] * np.eye(3) - r[:, :, None] * n[:, None, :]
    As = np.vstack([np.zeros((3, K)), n.T])
    maps = (np.ascontiguousarray(An), np.ascontiguousarray(Mc.reshape(3 * K, 6).T), As)
    if len(_GRID_MAPS) > 256:
        _GRID_MAPS.clear()
    _GRID_MAPS[key] = (patch, maps)
    return maps


#: Rows of motions per block in :func:`_grid_values` (blocks small enough for the cache: the screening
#: of a few thousand motions is 4x faster in blocks than in one product).
_GRID_BLOCK = 256


def _grid_values(patch: CurvedPatch, u: np.ndarray, code: int, mu: float, ms: float) -> np.ndarray:
    """:func:`zeta_values` at the patch's grid points for motions ``u`` (N, 6), by matrix products
    (every term is linear in ``u`` at a fixed point): (N, K)."""
    if len(u) > _GRID_BLOCK:
        out = np.empty((len(u), len(patch.grid_p)))
        for a in range(0, len(u), _GRID_BLOCK):
            out[a:a + _GRID_BLOCK] = _grid_values(patch, u[a:a + _GRID_BLOCK], code, mu, ms)
        return out
    An, Mc, As = _grid_maps(patch)
    dn = u @ An
    if code == 0:
        return dn
    c = (u @ Mc).reshape(len(u), -1, 3)
    q = np.sqrt(_dot(c, c))
    if code == 1:
        return dn - mu * q
    s = u @ As
    if code == 2:
        return dn - np.hypot(mu * q, ms * s)
    return dn - np.maximum(mu * q, ms * np.abs(s))


def _values_at(patch: CurvedPatch, eps, phi, p, code, mu, ms) -> np.ndarray:
    """zeta at per-row parameters p (M, K, 2) -> (M, K)."""
    pts, nrm, _ = patch.frames(p)
    return zeta_values(eps, phi, pts, nrm, code, mu, ms)


def _polish_together(patch, eps, phi, code, mu, ms, loops: list) -> list:
    """Run polish loops (generators of :func:`_zoom_steps`, :func:`_newton_smooth_steps`,
    :func:`_newton_kink_steps` on the same rows) side by side: each round the parameters every loop asks
    about, ``("values", p)`` (zeta at p (M, K, 2)) or ``("frames", p)`` (points, normals, tangents), go to
    one surface evaluation (and one of zeta), each loop getting its own columns back -- the same
    arithmetic per point as separate calls, in fewer numpy calls.  Returns the loops' results."""
    out: list = [None] * len(loops)
    asks: dict = {}

    def send(k, value):
        try:
            asks[k] = loops[k].send(value)
        except StopIteration as stop:
            del asks[k]
            out[k] = stop.value

    for k in range(len(loops)):
        send(k, None)
    while asks:
        keys = sorted(asks, key=lambda k: asks[k][0] != "values")  # the zeta requests first
        ps = [asks[k][1] for k in keys]
        pts, nrm, o = patch.frames(ps[0] if len(ps) == 1 else np.concatenate(ps, axis=1))
        nv = sum(p.shape[1] for k, p in zip(keys, ps) if asks[k][0] == "values")
        V = zeta_values(eps, phi, pts[:, :nv], nrm[:, :nv], code, mu, ms) if nv else None
        at = 0
        for k, p in zip(keys, ps):
            K = p.shape[1]
            send(k, V[:, at:at + K] if asks[k][0] == "values" else (pts[:, at:at + K], nrm[:, at:at + K], o[:, at:at + K]))
            at += K
    return out


def _zoom(patch: CurvedPatch, eps, phi, lo, hi, code, mu, ms, rounds: int, points: int = 17):
    """Maximum of zeta on the boundary for gamma in [lo, hi] (M,) by zooming grids: each round
    evaluates ``points`` equally spaced values and keeps the two cells about the best one (for a
    unimodal function the maximiser stays inside); the bracket shrinks by (points - 1) / 2 a round.
    Unlike a Newton iteration it needs no smoothness (the maximum may sit at a kink of the friction
    cone, as C1's does on the pipe of paper 003)."""
    return _polish_together(patch, eps, phi, code, mu, ms, [_zoom_steps(patch, lo, hi, rounds, points)])[0]


def _zoom_steps(patch, lo, hi, rounds: int, points: int = 17):
    """:func:`_zoom` as a loop of :func:`_polish_together`."""
    t = np.linspace(0.0, 1.0, points)
    best_v = np.full(len(lo), -np.inf)
    best_g = lo.copy()
    for _ in range(rounds):
        g = lo[:, None] + (hi - lo)[:, None] * t[None, :]
        V = yield ("values", patch.boundary(g))
        j = np.argmax(V, axis=1)
        rows = np.arange(len(lo))
        v = V[rows, j]
        upd = v > best_v
        best_v = np.where(upd, v, best_v)
        best_g = np.where(upd, g[rows, j], best_g)
        step = (hi - lo) / (points - 1)
        lo, hi = best_g - step, best_g + step
    return best_v, patch.boundary(best_g)


_STENCIL = np.array([[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1], [1, 1], [-1, -1], [1, -1], [-1, 1]], dtype=float)


def _row_scale(patch) -> tuple[np.ndarray, np.ndarray]:
    """The patch's parameter scale as it multiplies (M, 2) and (M, K, 2) arrays (one scale, or one per
    row of a :class:`PatchRows`)."""
    S = np.asarray(patch.scale)
    return S, (S if S.ndim == 1 else S[:, None, :])


def _still_live(live: np.ndarray, done: np.ndarray, group: int | None) -> np.ndarray:
    """Rows still iterating: a group of ``group`` consecutive rows (all rows when None) stops when every
    row of it is done (as one call of the iteration on that group alone would)."""
    G = len(done) if group is None else group
    return live & ~np.repeat(np.all(done.reshape(-1, G), axis=1), G)


def _newton_smooth(patch: CurvedPatch, eps, phi, p, code, mu, ms, iters: int, h: float = 1e-5,
                   group: int | None = None):
    """Safeguarded Newton ascent of zeta from parameters p (M, 2), inside the region (``patch`` a
    :class:`CurvedPatch` or :class:`PatchRows`; ``group``: see :func:`_still_live`)."""
    return _polish_together(patch, eps, phi, code, mu, ms, [_newton_smooth_steps(patch, p, iters, h, group)])[0]


def _newton_smooth_steps(patch, p, iters: int, h: float = 1e-5, group: int | None = None):
    """:func:`_newton_smooth` as a loop of :func:`_polish_together`."""
    S, S3 = _row_scale(patch)
    M = len(p)
    f0 = (yield ("values", p[:, None, :]))[:, 0]
    radius = np.full(M, 0.25)
    fails = np.zeros(M, dtype=int)
    live = np.ones(M, dtype=bool)
    for _ in range(iters):
        st = p[:, None, :] + h * _STENCIL[None] * S3
        F = yield ("values", st)
        g = np.stack([F[:, 1] - F[:, 2], F[:, 3] - F[:, 4]], axis=-1) / (2 * h)
        H11 = (F[:, 1] - 2 * F[:, 0] + F[:, 2]) / h**2
        H22 = (F[:, 3] - 2 * F[:, 0] + F[:, 4]) / h**2
        H12 = (F[:, 5] + F[:, 6] - F[:, 7] - F[:, 8]) / (4 * h**2)
        det = H11 * H22 - H12**2
        nd = (H11 < 0) & (det > 0)
        sdet = np.where(nd, det, 1.0)
        z1 = np.where(nd, -(H22 * g[:, 0] - H12 * g[:, 1]) / sdet, g[:, 0])
        z2 = np.where(nd, -(-H12 * g[:, 0] + H11 * g[:, 1]) / sdet, g[:, 1])
        dz = np.stack([z1, z2], axis=-1)
        nz = np.linalg.norm(dz, axis=-1)
        cap = np.where(nd, np.minimum(1.0, radius / np.maximum(nz, 1e-300)), radius / np.maximum(nz, 1e-300))
        dz = dz * cap[:, None]
        trial = p[:, None, :] + (dz[:, None, :] * np.array([1.0, 0.25, 0.0625])[None, :, None]) * S3
        Ft = yield ("values", trial)
        Ft = np.where(patch.contains(trial), Ft, -np.inf)
        j = np.argmax(Ft, axis=1)
        fb = Ft[np.arange(M), j]
        better = (fb > f0) & live
        p = np.where(better[:, None], trial[np.arange(M), j], p)
        f0 = np.where(better, fb, f0)
        radius = np.where(better, np.minimum(2 * radius, 1.0), radius / 8)
        fails = np.where(better, 0, fails + 1)
        moved = np.where(better, np.linalg.norm(dz, axis=-1), 0.0)
        # a row is done when converged, or after three failed steps (pushed against the boundary,
        # where the boundary search has the maximum)
        live = _still_live(live, (fails >= 3) | (better & (moved < 1e-9)), group)
        if not live.any():
            break
    return f0, p


def _newton_kink(patch: CurvedPatch, eps, phi, p, iters: int, h: float = 1e-6, group: int | None = None):
    """Newton for n(p) x delta(p) = 0 (tangential movement zero), from p (M, 2) (``group``: see
    :func:`_still_live`)."""
    return _polish_together(patch, eps, phi, 0, 0.0, 0.0, [_newton_kink_steps(patch, eps, phi, p, iters, h, group)])[0]


def _newton_kink_steps(patch, eps, phi, p, iters: int, h: float = 1e-6, group: int | None = None):
    """:func:`_newton_kink` as a loop of :func:`_polish_together`."""
    S, S3 = _row_scale(patch)
    st = np.array([[0, 0], [1, 0], [0, 1]], dtype=float)
    e, f = eps[:, None, :], phi[:, None, :]
    live = np.ones(len(p), dtype=bool)
    for _ in range(iters):
        q = p[:, None, :] + h * st[None] * S3
        pts, nrm, o = yield ("frames", q)
        d = e + _cross(f, pts)
        t = _cross(nrm, o)
        T = np.stack([_dot(d, o), _dot(d, t)], axis=-1)  # (M, 3, 2)
        J = np.stack([(T[:, 1] - T[:, 0]) / h, (T[:, 2] - T[:, 0]) / h], axis=-1)  # (M, 2, 2): d T / d z
        det = J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0]
        ok = np.abs(det) > 1e-300
        sd = np.where(ok, det, 1.0)
        r0, r1 = T[:, 0, 0], T[:, 0, 1]
        z1 = -(J[:, 1, 1] * r0 - J[:, 0, 1] * r1) / sd
        z2 = -(-J[:, 1, 0] * r0 + J[:, 0, 0] * r1) / sd
        dz = np.where(ok[:, None], np.stack([z1, z2], axis=-1), 0.0)
        nz = np.linalg.norm(dz, axis=-1)
        dz = dz * np.minimum(1.0, 1.0 / np.maximum(nz, 1e-300))[:, None]
        p = np.where(live[:, None], p + dz * S, p)
        live = _still_live(live, nz < 1e-13, group)
        if not live.any():
            break
    return p


def _top2(V: np.ndarray) -> np.ndarray:
    """Indices (M, 2) of the two largest entries per row (the largest first)."""
    j = np.argpartition(-V, 1, axis=1)[:, :2]
    vj = np.take_along_axis(V, j, axis=1)
    swap = vj[:, 1] > vj[:, 0]
    return np.where(swap[:, None], j[:, ::-1], j)


def curved_margins(patch: CurvedPatch, code: int, mu: float, ms: float, u: np.ndarray, *, accurate: bool = True,
                   zoom_rounds: int = 10, newton_iters: int = 12, kink_iters: int = 8):
    r""":math:`g_i(u) = \max_{r\in R_i}\zeta_i(u, r)` on a curved region for motions ``u`` (N, 6).

    Returns ``(g, p)``: the values (N,) and the maximising surface parameters (N, 2) (each a point of
    the region, attaining ``g``).  ``accurate=False`` returns the best grid point only (a lower bound,
    used to screen many motions).
    """
    u = np.asarray(u, dtype=float)
    eps, phi = u[:, :3], u[:, 3:]
    N = len(u)
    V = _grid_values(patch, u, code, mu, ms)
    k = np.argmax(V, axis=1)
    best, bp = V[np.arange(N), k], patch.grid_p[k]
    if not accurate:
        return best, bp
    nb = patch.n_boundary
    rows = np.repeat(np.arange(N), 2)
    E2, F2 = eps[rows], phi[rows]
    # boundary: zooming grids about the two best local maxima of the boundary grid
    Vb = V[:, :nb]
    locmax = (Vb >= np.roll(Vb, 1, axis=1)) & (Vb >= np.roll(Vb, -1, axis=1))
    jb = _top2(np.where(locmax, Vb, -np.inf)).ravel()
    hstep = 2 * np.pi / nb
    gb = patch.grid_gamma[jb]
    vg, pg = _zoom(patch, E2, F2, gb - hstep, gb + hstep, code, mu, ms, zoom_rounds)
    cands_v, cands_p = [vg.reshape(N, 2)], [pg.reshape(N, 2, 2)]
    # interior: Newton ascent and the zero-slip points from the two best interior grid points
    ji = _top2(V[:, nb:]).ravel() + nb
    p_start = patch.grid_p[ji]
    vn, pn = _newton_smooth(patch, E2, F2, p_start, code, mu, ms, newton_iters)
    cands_v.append(vn.reshape(N, 2))
    cands_p.append(pn.reshape(N, 2, 2))
    if code != 0:
        pk = _newton_kink(patch, E2, F2, p_start, kink_iters)
        vk = _values_at(patch, E2, F2, pk[:, None, :], code, mu, ms)[:, 0]
        vk = np.where(patch.contains(pk) & np.isfinite(vk), vk, -np.inf)
        cands_v.append(vk.reshape(N, 2))
        cands_p.append(pk.reshape(N, 2, 2))
    cands_v.append(best[:, None])
    cands_p.append(bp[:, None, :])
    Vc = np.concatenate(cands_v, axis=1)
    Pc = np.concatenate(cands_p, axis=1)
    j = np.argmax(Vc, axis=1)
    return Vc[np.arange(N), j], Pc[np.arange(N), j]


# ----------------------------------------------------------------------------- many patches at once


class PatchRows:
    r"""Several :class:`CurvedPatch` es, one per row of a batch: the surface evaluations of
    :class:`CurvedPatch` with per-row constants, so that :func:`_zoom`, :func:`_newton_smooth` and
    :func:`_newton_kink` polish the maxima of every contact (cylinders and tori mixed) in one pass.

    Both surfaces are written in one form, in the tube angle ``a`` and the other parameter ``b``:

    .. math:: r = c + (R_t + r_t\cos a)\,w + r_t\sin a\,A + \ell\,b\,L,\quad
              n = -(\cos a\,w + \sin a\,A),\quad o = -\sin a\,w + \cos a\,A,\quad
              w = \cos(\tau b)\,X + \sin(\tau b)\,Y,

    a torus :math:`(R_t, r_t, A, \tau, \ell) = (R, r, \text{axis}, 1, 0)`, a cylinder
    :math:`(0, R, y, 0, 1)` with :math:`L` its axis (then :math:`w = X`): the formulas of
    :meth:`CurvedPatch.frames`.  Rows ``k`` use patch ``patches[which[k]]``.
    """

    def __init__(self, patches, which: np.ndarray) -> None:
        torus = np.array([pa.kind == "torus" for pa in patches])
        z3 = np.zeros(3)
        cols = {
            "c": [pa.center for pa in patches],
            "X": [pa.x_axis for pa in patches],
            "Y": [pa.y_axis if pa.kind == "torus" else z3 for pa in patches],
            "A": [pa.axis if pa.kind == "torus" else pa.y_axis for pa in patches],
            "L": [z3 if pa.kind == "torus" else pa.axis for pa in patches],
            "Rt": [pa.big if pa.kind == "torus" else 0.0 for pa in patches],
            "rt": [pa.small if pa.kind == "torus" else pa.big for pa in patches],
            "tau": [1.0 if pa.kind == "torus" else 0.0 for pa in patches],
            "ell": [0.0 if pa.kind == "torus" else 1.0 for pa in patches],
            "tube": [pa._tube() for pa in patches],
            "big": [pa.big for pa in patches],
            "small": [pa.small for pa in patches],
            "cos00": [math.cos(pa.p0[0]) for pa in patches],
            "p0": [pa.p0 for pa in patches],
            "P": [pa.P for pa in patches],
            "rho2": [pa.rho**2 for pa in patches],
            "scale": [pa.scale for pa in patches],
        }
        for k, v in cols.items():
            setattr(self, k, np.asarray(v, dtype=float)[which])
        self.torus = torus[which]
        self.p00, self.p01 = self.p0[:, 0].copy(), self.p0[:, 1].copy()
        self.rows = len(which)
        self._shaped: dict = {}

    @staticmethod
    def _b(v: np.ndarray, ndim: int) -> np.ndarray:
        """Per-row constant ``v`` (M, ...) shaped to broadcast against (M, ..., last) arrays of ``ndim``
        dimensions (the trailing axes of ``v`` kept at the end)."""
        extra = ndim - v.ndim
        return v.reshape(v.shape[:1] + (1,) * extra + v.shape[1:]) if extra > 0 else v

    def _s(self, name: str, ndim: int) -> np.ndarray:
        """``_b(self.<name>, ndim)``, kept per name and ``ndim`` (the polish loops call it with the same
        few shapes many times)."""
        key = (name, ndim)
        hit = self._shaped.get(key)
        if hit is None:
            hit = self._shaped[key] = self._b(getattr(self, name), ndim)
        return hit

    def frames(self, p: np.ndarray):
        """Points, inward normals and first tangents at parameters ``p`` (M, ..., 2)."""
        nd, s = p.ndim, self._s
        a, b = p[..., 0:1], p[..., 1:2]
        ca, sa = np.cos(a), np.sin(a)
        tb = s("tau", nd) * b
        w = np.cos(tb) * s("X", nd) + np.sin(tb) * s("Y", nd)
        A = s("A", nd)
        rt = s("rt", nd)
        pts = s("c", nd) + (s("Rt", nd) + rt * ca) * w + (rt * sa) * A + (s("ell", nd) * b) * s("L", nd)
        return pts, -(ca * w + sa * A), -sa * w + ca * A

    def _B(self, p1: np.ndarray) -> np.ndarray:
        nd, s = p1.ndim, self._s
        return 2.0 * (s("big", nd) + s("small", nd) * np.cos(p1)) * (s("big", nd) + s("small", nd) * s("cos00", nd))

    def dist2(self, p: np.ndarray) -> np.ndarray:
        nd, s = p.ndim - 1, self._s
        d1 = p[..., 0] - s("p00", nd)
        d2 = p[..., 1] - s("p01", nd)
        first = (2.0 * s("tube", nd) * np.sin(0.5 * d1)) ** 2
        cyl = first + d2 * d2
        tor = first + 2.0 * self._B(p[..., 0]) * np.sin(0.5 * d2) ** 2
        return np.where(s("torus", nd), tor, cyl)

    def _halfwidth(self, sh, ch, p1):
        nd, s = p1.ndim, self._s
        a = s("tube", nd)
        P = s("P", nd)
        rest = 4.0 * a * a * np.maximum(np.sin(P * sh) * np.sin(P * ch), 0.0)
        tor = 2.0 * np.arcsin(np.minimum(np.sqrt(rest / (2.0 * self._B(p1))), 1.0))
        return np.where(s("torus", nd), tor, np.sqrt(rest))

    def boundary(self, gamma: np.ndarray) -> np.ndarray:
        nd, s = gamma.ndim, self._s
        sh, ch = np.sin(0.5 * gamma) ** 2, np.cos(0.5 * gamma) ** 2
        p1 = s("p00", nd) + s("P", nd) * np.cos(gamma)
        W = self._halfwidth(sh, ch, p1)
        return np.stack([p1, s("p01", nd) + np.sign(np.sin(gamma)) * W], axis=-1)

    def contains(self, p: np.ndarray, rtol: float = 1e-12) -> np.ndarray:
        nd, s = p.ndim - 1, self._s
        return (self.dist2(p) <= s("rho2", nd) * (1.0 + rtol)) & (np.abs(p[..., 0] - s("p00", nd)) <= math.pi)


_ROWS: dict = {}


def _patch_rows(patches: tuple, which: np.ndarray) -> PatchRows:
    """:class:`PatchRows` of ``patches`` with rows ``which`` (cached on the patches and the row layout)."""
    key = (tuple(id(pa) for pa in patches), which.tobytes())
    hit = _ROWS.get(key)
    if hit is not None and all(a is b for a, b in zip(hit[0], patches)):
        return hit[1]
    rows = PatchRows(patches, which)
    if len(_ROWS) > 256:
        _ROWS.clear()
    _ROWS[key] = (tuple(patches), rows)
    return rows


def curved_margins_many(patches, codes, mus, mss, u: np.ndarray, *, zoom_rounds: int = 10,
                        newton_iters: int = 12, kink_iters: int = 8):
    r""":func:`curved_margins` of several contacts (``patches[c]``, models ``codes[c]``, ``mus[c]``,
    ``mss[c]``) for motions ``u`` (N, 6) in one pass: the same grid, zooms and Newton polishes, each
    iteration stopping per (contact, motion) as a call with that motion alone would.

    Returns ``(g, p)``: values (N, C) and maximising surface parameters (N, C, 2).
    """
    u = np.asarray(u, dtype=float)
    N, C = len(u), len(patches)
    eps, phi = u[:, :3], u[:, 3:]
    gb, hs, ps, best, bp = [], [], [], [], []
    for pa, code, mu, ms in zip(patches, codes, mus, mss):
        V = _grid_values(pa, u, int(code), float(mu), float(ms))
        k = np.argmax(V, axis=1)
        best.append(V[np.arange(N), k])
        bp.append(pa.grid_p[k])
        nb = pa.n_boundary
        Vb = V[:, :nb]
        locmax = (Vb >= np.roll(Vb, 1, axis=1)) & (Vb >= np.roll(Vb, -1, axis=1))
        gb.append(pa.grid_gamma[_top2(np.where(locmax, Vb, -np.inf)).ravel()])
        hs.append(np.full(2 * N, 2 * np.pi / nb))
        ps.append(pa.grid_p[_top2(V[:, nb:]).ravel() + nb])
    which = np.repeat(np.arange(C), 2 * N)  # rows (contact, motion, start)
    R = _patch_rows(tuple(patches), which)
    rows = np.tile(np.repeat(np.arange(N), 2), C)
    E2, F2 = eps[rows], phi[rows]
    code_r = np.asarray(codes)[which]
    mu_r = np.asarray(mus, dtype=float)[which]
    ms_r = np.asarray(mss, dtype=float)[which]
    gb, hs = np.concatenate(gb), np.concatenate(hs)
    p_start = np.concatenate(ps)
    # the boundary zoom, the smooth Newton ascent and the zero-slip Newton side by side
    (vg, pg), (vn, pn), pk = _polish_together(R, E2, F2, code_r, mu_r, ms_r, [
        _zoom_steps(R, gb - hs, gb + hs, zoom_rounds), _newton_smooth_steps(R, p_start, newton_iters, group=2),
        _newton_kink_steps(R, E2, F2, p_start, kink_iters, group=2)])
    vk = _values_at(R, E2, F2, pk[:, None, :], code_r, mu_r, ms_r)[:, 0]
    vk = np.where(R.contains(pk) & np.isfinite(vk) & (code_r != 0), vk, -np.inf)
    # candidates per (contact, motion), in the order of curved_margins (ties go to the first)
    Vc = np.concatenate([vg.reshape(C, N, 2), vn.reshape(C, N, 2), vk.reshape(C, N, 2),
                         np.array(best)[:, :, None]], axis=2)
    Pc = np.concatenate([pg.reshape(C, N, 2, 2), pn.reshape(C, N, 2, 2), pk.reshape(C, N, 2, 2),
                         np.array(bp)[:, :, None, :]], axis=2)
    j = np.argmax(Vc, axis=2)
    g = np.take_along_axis(Vc, j[:, :, None], axis=2)[:, :, 0]
    p = np.take_along_axis(Pc, j[:, :, None, None], axis=2)[:, :, 0]
    return g.T, p.transpose(1, 0, 2)


# ----------------------------------------------------------------------------- the joint local problem


def zeta_grad_u(u: np.ndarray, r: np.ndarray, n: np.ndarray, code: int, mu: float, ms: float) -> tuple[float, np.ndarray]:
    r""":math:`\zeta_i(u, r)` and its gradient in ``u`` (6,) at a fixed point ``r`` with normal ``n``
    (a subgradient at the kinks of the friction cone)."""
    eps, phi = u[:3], u[3:]
    d = eps + _cross3(phi, r)
    dn = float(n @ d)
    gd = np.concatenate([n, _cross3(r, n)])
    if code == 0:
        return dn, gd
    c = _cross3(n, d)
    q = math.sqrt(float(c @ c))
    kq = _cross3(c / q, n) if q > 0 else np.zeros(3)
    gq = np.concatenate([kq, _cross3(r, kq)])
    if code == 1:
        return dn - mu * q, gd - mu * gq
    s = float(phi @ n)
    gs = np.concatenate([np.zeros(3), n])
    if code == 2:
        F = math.hypot(mu * q, ms * s)
        gF = (mu * mu * q * gq + ms * ms * s * gs) / F if F > 0 else np.zeros(6)
        return dn - F, gd - gF
    if mu * q >= ms * abs(s):
        return dn - mu * q, gd - mu * gq
    return dn - ms * abs(s), gd - ms * math.copysign(1.0, s) * gs


def _dot6(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("bk,bk->b", a, b)


def _zeta_grad_u_rows(U: np.ndarray, r: np.ndarray, n: np.ndarray, code: int, mu: float, ms: float) -> np.ndarray:
    r""":func:`zeta_grad_u`'s gradient for many rows: motions ``U`` (B, 6) at points ``r`` with normals
    ``n`` (B, 3) -> (B, 6) (the same subgradient at the kinks)."""
    eps, phi = U[:, :3], U[:, 3:]
    d = eps + _cross(phi, r)
    gd = np.concatenate([n, _cross(r, n)], axis=1)
    if code == 0:
        return gd
    c = _cross(n, d)
    q = np.sqrt(_dot(c, c))
    pos = q > 0
    kq = np.where(pos[:, None], _cross(c / np.where(pos, q, 1.0)[:, None], n), 0.0)
    gq = np.concatenate([kq, _cross(r, kq)], axis=1)
    if code == 1:
        return gd - mu * gq
    s = _dot(phi, n)
    gs = np.concatenate([np.zeros_like(n), n], axis=1)
    if code == 2:
        F = np.hypot(mu * q, ms * s)
        okF = F > 0
        gF = np.where(okF[:, None], (mu * mu * q[:, None] * gq + ms * ms * s[:, None] * gs) / np.where(okF, F, 1.0)[:, None], 0.0)
        return gd - gF
    return np.where((mu * q >= ms * np.abs(s))[:, None], gd - mu * gq, gd - ms * np.copysign(1.0, s)[:, None] * gs)


def _position_map(geom, rho: float, offset: np.ndarray):
    """A chart of one contact's position near its worst position ``offset``.

    Returns ``(f, y0, scale)``: ``f(y)`` maps coordinates (K, k) to points, normals and first tangents
    (each (K, 3)); on the boundary of the region ``y`` is the curve parameter (k = 1), inside it the
    two position coordinates (k = 2), on a region of radius 0 there are none (k = 0)."""
    if geom[0] == "curved":
        pa = geom[1]
        p = pa.p0 + offset
        if rho > 0 and pa.dist2(p) >= rho * rho * (1 - 1e-9):
            c = float(np.clip(offset[0] / pa.P, -1.0, 1.0))
            g0 = math.atan2(math.copysign(math.sqrt(max(1 - c * c, 0.0)), offset[1] if offset[1] != 0 else 1.0), c)
            return (lambda y: pa.frames(pa.boundary(y[:, 0]))), np.array([g0]), np.array([1.0])
        if rho == 0:
            return (lambda y: pa.frames(np.broadcast_to(pa.p0, (len(y), 2)))), np.zeros(0), np.zeros(0)
        return (lambda y: pa.frames(pa.p0 + y)), offset.copy(), pa.scale
    _, r0, n, o, t = geom

    def const(y, v):
        return np.broadcast_to(v, (len(y), 3))

    if rho == 0.0:
        return (lambda y: (const(y, r0), const(y, n), const(y, o))), np.zeros(0), np.zeros(0)
    if float(offset @ offset) >= rho * rho * (1 - 1e-9):
        return ((lambda y: (r0 + rho * (np.cos(y[:, :1]) * o + np.sin(y[:, :1]) * t), const(y, n), const(y, o))),
                np.array([math.atan2(offset[1], offset[0])]), np.array([1.0]))
    return (lambda y: (r0 + y[:, :1] * o + y[:, 1:2] * t, const(y, n), const(y, o))), offset.copy(), np.array([rho, rho])


def _slip(u: np.ndarray, r: np.ndarray, n: np.ndarray) -> tuple[float, float]:
    r"""The tangential movement :math:`\|n\times\delta\|` and :math:`\|\delta\|` of motion ``u`` at the point
    ``r`` with normal ``n`` (eq. 12)."""
    d = u[:3] + _cross3(u[3:], r)
    c = _cross3(n, d)
    return math.sqrt(float(c @ c)), math.sqrt(float(d @ d))


def apex_flags(u: np.ndarray, offsets: np.ndarray, active, geoms: list, codes, rho: float,
               kink_rtol: float) -> tuple[bool, ...]:
    r"""Which active contacts :func:`kkt_newton` models at the apex of their cone for ``kink_rtol``:
    friction and a tangential movement :math:`\|n\times\delta\|` at most ``kink_rtol`` times
    :math:`\|\delta\|` at the worst position (its ``kinks`` argument)."""
    flags = []
    for i in active:
        f, y, _ = _position_map(geoms[i], rho, offsets[i])
        r, n, _ = f(y[None] if len(y) else np.zeros((1, 0)))
        q, nd = _slip(u, r[0], n[0])
        flags.append(bool(codes[i] != 0 and q <= kink_rtol * max(nd, 1e-300)))
    return tuple(flags)


def kkt_newton(u: np.ndarray, offsets: np.ndarray, active, geoms: list, codes, mu, ms, rho: float, *,
               iters: int = 12, h: float = 1e-4, tol: float = 1e-14, kink_rtol: float = 1e-6,
               kinks=None, info: dict | None = None) -> np.ndarray | None:
    r"""Newton's method on the first-order conditions of eq. (40) in ``u`` and the worst positions.

    For the active contacts ``active`` (the ones attaining :math:`\min_i g_i(u)`), each worst position in
    a chart :math:`y_i` (the curve parameter on the region boundary, or two coordinates inside it),
    solve the KKT system of :math:`\max t` s.t. :math:`\zeta_i(u, y_i) \ge t`, :math:`\|u\| = 1`:

    .. math:: \sum_i \lambda_i \nabla_u\psi_i = 2\nu u,\quad \partial_{y_i}\psi_i = 0,\quad
              \psi_i = t,\quad \textstyle\sum_i\lambda_i = 1,\quad \|u\| = 1,

    with :math:`\psi_i = \zeta_i` where the contact slips, and, for a hard contact whose worst
    position has zero tangential movement :math:`T_i = (o^T\delta, t^T\delta)` (the apex of its cone,
    where :math:`\zeta_i` is not differentiable), :math:`\psi_i = n^T\delta - \mu_i w_i^T T_i` with
    the subgradient :math:`w_i` (:math:`\|w_i\| \le 1`) as two more unknowns and :math:`T_i = 0` as two
    more equations.  (On the pipe of Example 2 the optimum is of this kind: C1's worst position is
    where its slip vanishes, on the boundary of its region.)  Gradients in ``u`` are analytic, in
    ``y`` five-point central differences (step ``h`` in the chart's scaled coordinates: error
    :math:`O(h^4)` plus rounding :math:`\sim 10^{-16}|\psi|/h`, about 1e-10 here; the three-point rule
    with ``h = 1e-6`` had a noise floor near the 1e-8 acceptance, so at the pipe's nearly degenerate
    optima near :math:`\rho^s` the step converged or failed by the luck of rounding); the Jacobian is a
    forward difference of the residual, all its columns from one batched evaluation.

    Returns the unit motion found, or None when the iteration fails or its multipliers are
    inadmissible; the caller keeps it only if the exact inner maximisation confirms it is better.
    ``info``, when given a dict, receives the solution's ``t``, ``nu`` and the active contacts'
    ``points`` ({contact: (3,)}).

    The alternating ascent (worst positions, then the fixed-contact optimum) stalls on curved
    regions: the fixed-contact model misses the curvature that the moving contacts add to
    :math:`g_i(u)`, and the alternation crawls; this step sees it and converges quadratically.
    """
    (un, got), = kkt_newton_many([(u, offsets, active, geoms, codes, mu, ms, rho, kinks)], iters=iters, h=h,
                                 tol=tol, kink_rtol=kink_rtol)
    if info is not None and got is not None:
        info.update(got)
    return un


def _geom_key(geom) -> tuple:
    """What identifies a contact's geometry in :func:`kkt_newton_many`'s grouping: the patch object of a
    curved region (cached per problem and radius), the frame's values of a planar face."""
    if geom[0] == "curved":
        return ("curved", id(geom[1]))
    return ("planar",) + tuple(np.asarray(v, dtype=float).tobytes() for v in geom[1:])


class _KKTSystem:
    """The KKT system of :func:`kkt_newton` for one model (active contacts, their charts and apex flags)
    and its residual at many points at once: the rows of several problems of the same model (e.g. the
    lanes of :func:`graspkit.robustness._ascend_together`) go through one batched evaluation, each row
    computed as it would be alone."""

    def __init__(self, act, maps, ks, scl, kink, codes, mu, ms, h: float) -> None:
        self.act, self.maps, self.ks, self.scl, self.kink = act, maps, ks, scl, kink
        self.codes, self.mu, self.ms, self.h = codes, mu, ms, h
        a = self.a = len(act)
        self.oy = 6 + np.cumsum([0] + ks)
        self.ol = self.oy[-1]  # lambdas
        self.ow = self.ol + a + 2 + np.cumsum([0] + [2 * int(k) for k in kink])  # w's after nu, t
        self.nx = int(self.ow[-1])
        # the y-derivatives of psi: the five-point central difference (error O(h^4) + rounding/h)
        fd = np.array([1.0, -1.0, 2.0, -2.0])
        self.stencils = []
        for k in ks:
            st = np.zeros((1 + 4 * k, k))
            for c in range(k):
                st[1 + 4 * c:5 + 4 * c, c] = h * fd
            self.stencils.append(st)
        self.steps = np.full(self.nx, 1e-7)
        self._jac_index: dict = {}

    def psi(self, j, i, U, r, n, o, w):
        """psi_j at the stencil points of every row, and its u-gradient and (kink) T_j at the centre:
        U (B, 6); r, n, o (B, S, 3); w (B, 2 or 0) -> values (B, S), gradients (B, 6), T (B, 2) or None."""
        e, f = U[:, :3], U[:, 3:]
        mu, ms, codes = self.mu, self.ms, self.codes
        if self.kink[j]:
            tt = _cross(n, o)
            v = n - mu[i] * (w[:, None, 0:1] * o + w[:, None, 1:2] * tt)
            lin = _dot(v, e[:, None, :]) + _dot(_cross(r, v), f[:, None, :])  # (B, S)
            g = np.concatenate([v[:, 0], _cross(r[:, 0], v[:, 0])], axis=1)
            d = e + _cross(f, r[:, 0])
            return lin, g, np.stack([_dot(o[:, 0], d), _dot(tt[:, 0], d)], axis=1)
        vals = zeta_values(e, f, r, n, int(codes[i]), float(mu[i]), float(ms[i]))
        g = _zeta_grad_u_rows(U, r[:, 0], n[:, 0], int(codes[i]), float(mu[i]), float(ms[i]))
        return vals, g, None

    def jac_index(self, L: int):
        """For ``L`` blocks of rows ``z``, ``z + steps e_c`` (c < nx): per contact j, the rows whose
        position of contact j differs (the centre and its own y-columns) and the map of every row to
        one of them (rows z + steps e_c move contact j's position only for c in its y-block)."""
        hit = self._jac_index.get(L)
        if hit is None:
            B, out = 1 + self.nx, []
            for j in range(self.a):
                rows = np.r_[0, 1 + self.oy[j]:1 + self.oy[j + 1]]
                m = np.zeros(B, dtype=int)
                m[1 + self.oy[j]:1 + self.oy[j + 1]] = np.arange(1, self.ks[j] + 1)
                out.append(((np.arange(L)[:, None] * B + rows[None]).ravel(),
                            (np.arange(L)[:, None] * len(rows) + m[None]).ravel()))
            hit = self._jac_index[L] = out
        return hit

    def resid_many(self, X, jac: int = 0):
        """The KKT residual at the rows of X (B, nx) -> (B, nx) (one pass).  ``jac = L > 0``: X is ``L``
        blocks of ``z`` and ``z + steps e_c`` for every column c (see :meth:`resid_jac`); the surface
        frames are evaluated at the distinct positions only."""
        B = len(X)
        a, ol, oy, ow, h = self.a, self.ol, self.oy, self.ow, self.h
        U = X[:, :6]
        lam = X[:, ol:ol + a]
        nu, t = X[:, ol + a], X[:, ol + a + 1]
        Ru = -2.0 * nu[:, None] * U
        rest = []
        index = self.jac_index(jac) if jac else None
        for j, i in enumerate(self.act):
            k, st = self.ks[j], self.stencils[j]
            y = X[:, oy[j]:oy[j + 1]]
            S = len(st)
            if jac and k:
                rows, m = index[j]
                yd = y[rows]
                q = (yd[:, None, :] + st[None] * self.scl[j]).reshape(len(yd) * S, k)
                r, n, o = (v.reshape(len(yd), S, 3)[m] for v in self.maps[j](q))
            else:
                q = (y[:, None, :] + st[None] * self.scl[j]).reshape(B * S, k) if k else np.zeros((B, 0))
                r, n, o = (v.reshape(B, S, 3) for v in self.maps[j](q))
            vals, g, T = self.psi(j, i, U, r, n, o, X[:, ow[j]:ow[j + 1]])
            Ru = Ru + lam[:, j:j + 1] * g
            if k:
                v4 = vals[:, 1:].reshape(B, k, 4)
                rest.append((8.0 * (v4[..., 0] - v4[..., 1]) - (v4[..., 2] - v4[..., 3])) / (12.0 * h))
            rest.append((vals[:, 0] - t)[:, None])
            if T is not None:
                rest.append(T)
        return np.concatenate([Ru] + rest + [(lam.sum(axis=1) - 1.0)[:, None], _dot6(U, U)[:, None] - 1.0], axis=1)

    def resid_jac(self, Z):
        """The residuals at the rows of ``Z`` (L, nx) and their forward-difference Jacobians (L, nx, nx),
        from one batched evaluation (the cost is per call more than per row: a trial point of the line
        search comes with its Jacobian, used by the next iteration when the point is accepted)."""
        L, nx = Z.shape
        rows = (Z[:, None, :] + np.vstack([np.zeros(nx), np.diag(self.steps)])[None]).reshape(L * (1 + nx), nx)
        # (the first row of each block is z itself: z + 0.0 == z)
        Rz = self.resid_many(rows, jac=L).reshape(L, 1 + nx, nx)
        return Rz[:, 0], ((Rz[:, 1:] - Rz[:, :1]) / self.steps[None, :, None]).transpose(0, 2, 1)


def _kkt_setup(u, offsets, active, geoms, codes, mu, ms, rho, kink_rtol, kinks):
    """The model of one :func:`kkt_newton` problem and its starting point: (key, system arguments, x0,
    maps) or None (a soft contact at the apex of its cone: not handled)."""
    act = [int(i) for i in active]
    a = len(act)
    maps, y0, scl, kink, frm = [], [], [], [], []
    for i in act:
        f, y, sc = _position_map(geoms[i], rho, offsets[i])
        r, n, o = f(y[None] if len(y) else np.zeros((1, 0)))
        if kinks is not None:
            at_apex = bool(kinks[len(maps)])
        else:
            q, nd = _slip(u, r[0], n[0])
            at_apex = codes[i] != 0 and q <= kink_rtol * max(nd, 1e-300)
        if at_apex and codes[i] != 1:
            return None  # a soft contact at the apex: not handled
        maps.append(f)
        frm.append((r, n, o))
        y0.append(y)
        scl.append(sc)
        kink.append(bool(at_apex))
    ks = [len(y) for y in y0]
    oy = 6 + np.cumsum([0] + ks)
    ol = oy[-1]
    ow = ol + a + 2 + np.cumsum([0] + [2 * int(k) for k in kink])
    nx = ow[-1]
    # start: u, y0; lambda, nu and lambda_j w_j by least squares on the u-stationarity (linear in them)
    x = np.zeros(nx)
    x[:6] = u
    for j in range(a):
        x[oy[j]:oy[j + 1]] = y0[j]
    cols, vals0 = [], []
    for j, i in enumerate(act):
        r, n, o = frm[j]
        _, g = zeta_grad_u(u, r[0], n[0], 1 if kink[j] else int(codes[i]), 0.0 if kink[j] else float(mu[i]), float(ms[i]))
        cols.append(g)
        d = u[:3] + _cross3(u[3:], r[0])
        vals0.append(float(n[0] @ d) if kink[j] else float(zeta_values(u[None, :3], u[None, 3:], r[:1], n[:1], int(codes[i]), float(mu[i]), float(ms[i]))[0, 0]))
    extra = []
    for j, i in enumerate(act):
        if kink[j]:
            r, n, o = frm[j]
            tt = _cross3(n[0], o[0])
            for v in (o[0], tt):
                extra.append(-mu[i] * np.concatenate([v, _cross3(r[0], v)]))
    A = np.zeros((7, a + 1 + len(extra)))
    A[:6, :a] = np.array(cols).T
    A[:6, a] = -2.0 * u
    if extra:
        A[:6, a + 1:] = np.array(extra).T
    A[6, :a] = 1.0
    sol = np.linalg.lstsq(A, np.r_[np.zeros(6), 1.0], rcond=None)[0]
    x[ol:ol + a] = sol[:a]
    x[ol + a] = sol[a]
    x[ol + a + 1] = min(vals0)
    e_ = 0
    for j in range(a):
        if kink[j]:
            lw = sol[a + 1 + 2 * e_:a + 3 + 2 * e_]
            x[ow[j]:ow[j + 1]] = lw / sol[j] if abs(sol[j]) > 1e-300 else 0.0
            e_ += 1
    key = (tuple(act), tuple(kink), tuple(ks), tuple(_geom_key(geoms[i]) for i in act), float(rho),
           tuple((int(codes[i]), float(mu[i]), float(ms[i])) for i in act),
           tuple(np.asarray(s, dtype=float).tobytes() for s in scl))
    return key, (act, maps, ks, scl, kink, codes, mu, ms), x


def _solve_each(J: np.ndarray, rhs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``solve(J[l], rhs[l])`` for every l, and which succeeded (a singular J[l] fails alone)."""
    try:
        return np.linalg.solve(J, rhs[..., None])[..., 0], np.ones(len(J), dtype=bool)
    except np.linalg.LinAlgError:
        out, ok = np.zeros_like(rhs), np.ones(len(J), dtype=bool)
        for l in range(len(J)):
            try:
                out[l] = np.linalg.solve(J[l], rhs[l])
            except np.linalg.LinAlgError:
                ok[l] = False
        return out, ok


def _kkt_iterate(sysm: _KKTSystem, X: np.ndarray, iters: int, tol: float):
    """Newton's method with backtracking on the residual, for the rows of ``X`` (L, nx) side by side:
    each row takes the steps it would take alone.  Returns (X, R, ok (L,))."""
    R, J = sysm.resid_jac(X)
    L = len(X)
    state = np.zeros(L, dtype=int)  # 0 iterating, 1 stopped, -1 failed
    for _ in range(iters):
        live = np.flatnonzero(state == 0)
        if not len(live):
            break
        dx = np.zeros((L, sysm.nx))
        dl, ok = _solve_each(J[live], -R[live])
        dx[live] = dl
        ok &= np.all(np.isfinite(dl), axis=1)
        state[live[~ok]] = -1
        live = live[ok]
        ro = np.max(np.abs(R), axis=1)
        if not len(live):
            continue
        # backtracking on the residual: each row takes the first of the steps that decreases it; the
        # three trial points of every row in one evaluation (the cost is per call more than per row)
        alphas = _KKT_STEPS[:, None, None]
        xn = (X[live][None] + alphas * dx[live][None]).reshape(-1, sysm.nx)
        Rn, Jn = sysm.resid_jac(xn)
        Rn, Jn = Rn.reshape(3, len(live), sysm.nx), Jn.reshape(3, len(live), sysm.nx, sysm.nx)
        xn = xn.reshape(3, len(live), sysm.nx)
        rn = np.max(np.abs(Rn), axis=2)  # (3, live)
        dec = rn < ro[live][None]
        any_dec = dec.any(axis=0)
        first = np.argmax(dec, axis=0)
        got, k = live[any_dec], first[any_dec]
        cols = np.flatnonzero(any_dec)
        X[got], R[got], J[got] = xn[k, cols], Rn[k, cols], Jn[k, cols]
        rg, og = rn[k, cols], ro[got]
        conv = (rg <= tol) | (np.max(np.abs(dx[got]), axis=1) <= 1e-12) | ((rg < 1e-8) & (rg > 0.1 * og))
        state[got[conv]] = 1  # converged, or stagnating at the finite-difference noise floor
        # no decrease along the Newton direction: at the finite-difference noise floor, or the model
        # does not fit
        trying = live[~any_dec]
        state[trying] = np.where(ro[trying] < 1e-8, 1, -1)
    return X, R, state >= 0


#: The steps of _kkt_iterate's backtracking, tried in this order.
_KKT_STEPS = np.array([1.0, 0.25, 0.0625])


def kkt_newton_many(problems, *, iters: int = 12, h: float = 1e-4, tol: float = 1e-14, kink_rtol: float = 1e-6):
    r""":func:`kkt_newton` of several problems ``(u, offsets, active, geoms, codes, mu, ms, rho, kinks)``
    at once: the problems of one model (the same active contacts, charts, apex flags and geometry) are
    iterated side by side (:class:`_KKTSystem`: one residual evaluation per step for all of them, each
    taking the steps it takes alone).  Returns, per problem, ``(u, info)`` (``info`` the dict of
    :func:`kkt_newton`) or ``(None, None)``."""
    out: list = [(None, None)] * len(problems)
    groups: dict = {}
    for p, (u, offsets, active, geoms, codes, mu, ms, rho, kinks) in enumerate(problems):
        s = _kkt_setup(np.asarray(u, dtype=float), offsets, active, geoms, codes, mu, ms, rho, kink_rtol, kinks)
        if s is not None:
            g = groups.setdefault(s[0], [s[1], [], []])
            g[1].append(p)
            g[2].append(s[2])
    for args, idx, xs in groups.values():
        sysm = _KKTSystem(*args, h=h)
        X, R, ok = _kkt_iterate(sysm, np.array(xs), iters, tol)
        a, ol, oy, ow = sysm.a, sysm.ol, sysm.oy, sysm.ow
        for l, p in enumerate(idx):
            x = X[l]
            lam = x[ol:ol + a]
            if not ok[l] or not np.all(np.isfinite(x)) or np.any(lam < -1e-9) or np.max(np.abs(R[l])) > 1e-8:
                continue
            if any(sysm.kink[j] and np.linalg.norm(x[ow[j]:ow[j + 1]]) > 1 + 1e-9 for j in range(a)):
                continue
            info = dict(t=float(x[ol + a + 1]), nu=float(x[ol + a]),
                        points={i: sysm.maps[j](x[oy[j]:oy[j + 1]][None] if sysm.ks[j] else np.zeros((1, 0)))[0][0]
                                for j, i in enumerate(sysm.act)})
            un = x[:6]
            out[p] = (un / np.linalg.norm(un), info)
    return out


# ----------------------------------------------------------------------------- fixed-contact solves side by side


def maximize_on_sphere_many(terms_list, U0: np.ndarray, *, tau0=1e-2, tau_min=1e-13,
                            tau_factor: float = 100.0, trials: int = 8) -> np.ndarray:
    r""":func:`graspkit._barrier.maximize_on_sphere` of several fixed-contact problems at once (the same
    number of margin terms and wrench dimension): the lanes of
    :func:`graspkit.robustness._ascend_together` each ask for one at the worst positions of their
    motion, and on these small problems the cost is per numpy call, not per problem.

    The same method, step for step per problem: the log barrier :math:`t + \tau\sum_j\log s_j(u, t)`
    (:math:`s_j = a_j^2 - \|B_j^Tu\|^2`, :math:`a_j = c_j^Tu - t`, or :math:`a_j` for a term without
    friction) maximised on the sphere by Riemannian Newton steps (the Hessian shifted to be negative
    definite, the backtracking line search on the barrier taking the first of the steps
    :math:`1, 1/2, 1/4, \dots` that gains enough, ``trials`` of them evaluated in one pass), ``tau``
    from ``tau0`` to ``tau_min`` times the problem's scale by factors ``tau_factor`` (``tau0`` and
    ``tau_min`` may be given per problem).  The sums and products are batched, so the points agree with
    the one-problem solver to rounding (about 1e-16 on the pipe), not bit for bit.  Returns the unit
    motions (L, w).
    """
    L = len(terms_list)
    c = np.stack([tm.c for tm in terms_list])  # (L, J, w)
    B = np.stack([tm.B for tm in terms_list])  # (L, J, w, 3)
    _, J, w = c.shape
    n = w + 1
    soc = np.linalg.norm(B, axis=(2, 3)) > 0  # (L, J)
    g = np.concatenate([c, -np.ones((L, J, 1))], axis=2)  # rows (c_j, -1) in z = (u, t)
    Bt = np.concatenate([B, np.zeros((L, J, 1, 3))], axis=2)
    hs = 2 * np.einsum("ljn,ljm->ljnm", g, g) - 2 * np.einsum("ljnk,ljmk->ljnm", Bt, Bt)
    hess_s = np.where(soc[:, :, None, None], hs, 0.0).reshape(L, J, n * n)
    S = np.array([tm.scale for tm in terms_list])
    keep = np.array([np.delete(np.arange(w), j) for j in range(w)])  # the columns of a tangent basis
    eye_keep = np.eye(w)[keep].transpose(0, 2, 1)  # (w, w, w-1): the identity's columns keep[k]
    eye_t = np.eye(w - 1)[None]
    rows = np.arange(L)
    # the products below are batched matrix products (np.matmul) of these views: on the small arrays
    # of the lanes the cost is per call, and matmul calls cost less than einsum's
    ct = c.transpose(0, 2, 1)  # (L, w, J)
    Bw = B.transpose(0, 2, 1, 3).reshape(L, w, J * 3)  # (L, w, 3J)
    soc3 = soc[:, :, None]

    def parts(U, T):
        """a, y, s of every term at U (L, ..., w), T (L, ...)."""
        lead = U.shape[:-1]
        U2 = U.reshape(L, -1, w)
        a = np.matmul(U2, ct).reshape(lead + (J,)) - T[..., None]
        y = np.matmul(U2, Bw).reshape(lead + (J, 3))
        return a, y, np.where(soc.reshape((L,) + (1,) * (U.ndim - 2) + (J,)), a * a - (y * y).sum(axis=-1), a)

    def objective(U, T, tau):
        """Barrier objective (L, ...), -inf outside its domain, and the parts ``a, y, s`` it was
        computed from (the derivatives at an accepted point use these very numbers: near the boundary,
        where ``s`` is a difference of nearly equal squares, a recomputation in another product's
        rounding could leave the domain)."""
        a, y, s = parts(U, T)
        ok = (a.min(axis=-1) > 0) & (s.min(axis=-1) > 0)
        tb = tau.reshape((L,) + (1,) * (T.ndim - 1))
        return np.where(ok, T + tb * np.log(np.where(ok[..., None], s, 1.0)).sum(axis=-1), -np.inf), a, y, s

    def derivatives(a, y, s, tau):
        """Gradient (L, n) and Hessian (L, n, n) of the barrier objective at the point of parts a, y, s."""
        By = np.matmul(Bt, y[..., None])[..., 0]
        grad_s = np.where(soc3, 2 * a[:, :, None] * g - 2 * By, g)
        # a problem left out of the domain (stage: not live) gets finite, unused values; s itself elsewhere
        s = np.where(s > 0, s, 1.0)
        dphi = grad_s / s[:, :, None]
        grad = tau[:, None] * dphi.sum(axis=1)
        grad[:, w] += 1.0
        hess = tau[:, None, None] * (np.matmul((1.0 / s)[:, None, :], hess_s).reshape(L, n, n)
                                     - np.matmul(dphi.transpose(0, 2, 1), dphi))
        return grad, hess

    def tangent_bases(U):
        """Orthonormal bases of the complements of the unit rows of U (Householder, as _barrier's): (L, w, w-1)."""
        k = np.argmax(np.abs(U), axis=1)
        V = U.copy()
        V[rows, k] += np.copysign(1.0, U[rows, k])
        kk = keep[k]
        return eye_keep[k] - V[:, :, None] * V[rows[:, None], kk][:, None, :] * (2.0 / (V * V).sum(axis=1))[:, None, None]

    def stage(U, T, tau, live, max_iter=60, tol=1e-15):
        """One barrier weight: Newton steps for the problems ``live`` (the others are evaluated along,
        at their points, and left there)."""
        # the objective at (u, t) and its parts (then carried over from the accepted trial)
        f0, A0, Y0, S0 = objective(U[:, None], T[:, None], tau)
        f0, A0, Y0, S0 = f0[:, 0], A0[:, 0], Y0[:, 0], S0[:, 0]
        # a point accepted within rounding of the boundary may leave the domain when its parts are
        # recomputed here in another product's shape (one point, not a batch of trial steps: seeded
        # random grasp 39 of tests/test_rho_s_curved.py at rho = 3 met s = 0 at tau = 3e-13): it stays
        live = live & np.isfinite(f0)
        for _ in range(max_iter):
            if not live.any():
                break
            grad, hess = derivatives(A0, Y0, S0, tau)
            Z = np.zeros((L, n, w))
            Z[:, :w, :w - 1] = tangent_bases(U)
            Z[:, w, w - 1] = 1.0
            Zt = Z.transpose(0, 2, 1)
            lam = (U * grad[:, :w]).sum(axis=1)
            H = np.matmul(np.matmul(Zt, hess), Z)
            H[:, :w - 1, :w - 1] -= lam[:, None, None] * eye_t
            gz = np.matmul(Zt, grad[:, :, None])[:, :, 0]
            evals, evecs = np.linalg.eigh(0.5 * (H + H.transpose(0, 2, 1)))
            shift = np.maximum(0.0, evals.max(axis=1) + 1e-12 * np.maximum(1.0, np.abs(evals).max(axis=1)))
            # Newton direction for maximisation: (-H + shift) d = g
            d = np.matmul(evecs, (np.matmul(gz[:, None, :], evecs)[:, 0] / (shift[:, None] - evals))[:, :, None])[:, :, 0]
            dec = (gz * d).sum(axis=1)
            live &= dec > tol * np.maximum(1.0, tau)
            if not live.any():
                break
            searching = live.copy()
            Un, Tn, fn = U.copy(), T.copy(), f0.copy()
            An, Yn, Sn = A0.copy(), Y0.copy(), S0.copy()
            first = 0
            Zu = Zt[:, :, :w]  # (L, w, w): sd @ Zu = the motion part of Z sd
            while searching.any():  # backtracking: the first step 2^-k that gains enough, `trials` at a time
                step = 0.5 ** np.arange(first, first + trials)
                step = step[step > 1e-20]
                if not len(step):
                    break
                sd = step[None, :, None] * d[:, None, :]  # (L, K, n)
                uu = U[:, None, :] + np.matmul(sd, Zu)
                uu /= np.linalg.norm(uu, axis=2, keepdims=True)
                tt = T[:, None] + sd[:, :, -1]
                ff, aa, yy, ss = objective(uu, tt, tau)
                acc = np.isfinite(ff) & ((ff >= f0[:, None] + 0.25 * step[None] * dec[:, None])
                                         | ((step[None] < 1e-12) & (ff >= f0[:, None])))
                got = searching & acc.any(axis=1)
                j = np.argmax(acc, axis=1)
                Un[got], Tn[got], fn[got] = uu[got, j[got]], tt[got, j[got]], ff[got, j[got]]
                An[got], Yn[got], Sn[got] = aa[got, j[got]], yy[got, j[got]], ss[got, j[got]]
                searching &= ~got
                first += trials
            live &= ~searching  # no acceptable step: the stage ends for that problem
            U, T, f0 = np.where(live[:, None], Un, U), np.where(live, Tn, T), np.where(live, fn, f0)
            A0, S0 = np.where(live[:, None], An, A0), np.where(live[:, None], Sn, S0)
            Y0 = np.where(live[:, None, None], Yn, Y0)
        return U, T

    U = np.array(U0, dtype=float)
    U /= np.linalg.norm(U, axis=1, keepdims=True)
    tau = np.broadcast_to(np.asarray(tau0, dtype=float), (L,)) * S
    tau_end = np.broadcast_to(np.asarray(tau_min, dtype=float), (L,)) * S
    T = np.array([float(tm.h(u)) for tm, u in zip(terms_list, U)]) - (J + 1) * tau
    while True:  # defensive, as _barrier's
        bad = ~np.isfinite(objective(U, T, np.ones(L))[0])
        if not bad.any():
            break
        T = np.where(bad, T - S, T)
    going = np.ones(L, dtype=bool)
    while going.any():
        U, T = stage(U, T, tau, going)
        going &= ~(tau <= tau_end)
        tau = np.where(going, tau / tau_factor, tau)
    return U
