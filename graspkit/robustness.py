r"""Force closure under friction and contact-position uncertainty (paper 003, Algorithms 1-3).

Friction may fall by a factor :math:`\kappa \ge 1` (eq. 10) and every contact may land anywhere in its
region :math:`R_i = S\cap \bar B(r_{0i}, \rho)` (eq. 11, :mod:`graspkit.contact_regions`).

* :func:`zeta_star` -- Algorithm 1, eq. (40):
  :math:`\zeta^*(\rho,\kappa) = \max_{\|u\|=1,\ r_i\in R_i} \min_i \zeta_i(u, r_i)`; the grasp is
  force-closure for every placement of the contacts in their regions iff :math:`\zeta^* < 0`.
* :func:`rho_s` -- Algorithm 2: the supremum :math:`\rho^s` of the radii that keep force closure, by the
  paper's bisection (``method="bisection"``, with its table of iterations, Tables 1-2) or by a
  root finder (``method="direct"``, Brent's method on the continuous non-decreasing
  :math:`\zeta^*(\rho)`, Remark 3), which needs far fewer evaluations of Algorithm 1.
* :func:`rho_s_curve` -- Algorithm 3: :math:`\rho^s` over a grid of :math:`\kappa`, and the limit
  :math:`\kappa\to\infty` computed directly on the frictionless grasp (form closure, Remark 4).

Method (Algorithm 1)
--------------------
For a fixed motion ``u`` the contacts decouple:
:math:`\zeta^* = \max_u \min_i g_i(u)`, :math:`g_i(u) = \max_{r\in R_i}\zeta_i(u, r)`.  On a planar face
(normal and frame constant) write :math:`r = r_{0i} + x_1 o_i + x_2 t_i`, :math:`\|x\|\le\rho`; with
:math:`\delta = \varepsilon + \varphi\times r` (eq. 12) the functional movement is

.. math:: d_n = a_0 + a^T x,\quad (d_o, d_t) = b + \varphi_n J x,\quad d_s = \varphi_n,

:math:`a = (-\varphi^T t, \varphi^T o)`, :math:`J` the rotation by +90 degrees, so
:math:`\zeta_i = a_0 + a^Tx - F(\|b + \varphi_n Jx\|)` is concave in ``x`` (``F`` convex: 0, :math:`\mu q`,
:math:`\sqrt{\mu^2q^2+\mu_s^2\varphi_n^2}`, :math:`\max(\mu q, \mu_s|\varphi_n|)`).  Its maximum over the
disc is either the unconstrained maximiser (closed form) or on the circle (a 1-D search: a dense
grid, then golden section).  The outer problem over the unit sphere has local maxima; it is solved by
a dense deterministic sample of the sphere (plus ``random_starts`` seeded samples and the fixed-contact
optimum at the nominal positions), then an ascent from the best distinct candidates that alternates
(a) the worst-case positions :math:`r_i^*(u)` and (b) the fixed-contact local maximiser of
:func:`graspkit._barrier.maximize_on_sphere` at those positions; each step cannot decrease
:math:`\min_i g_i`, and its fixed points are KKT points of eq. (40).

Frames and units
----------------
``u = [epsilon; phi]`` mixes a translation (length) with a rotation (rad): :math:`\zeta^*` and ``u*`` depend
on the frame origin and unit (as in :mod:`graspkit.closure`); the verdict and :math:`\rho^s` do not
(:math:`\rho^s` is a length, invariant under rigid motions and scaled by a change of unit).

Scope
-----
Spatial grasps on planar faces (polyhedra, plane patches, or bare grasps: unbounded planes).  Regions
on curved surfaces (cylinders, tori) are refused with a :class:`~graspkit.errors.SpecError` for
:math:`\rho > 0` (at :math:`\rho = 0` only the nominal contacts matter and any object works).

References
----------
Y. Zheng and W.-H. Qian, "Coping with the grasping uncertainties in force-closure analysis", IJRR
24(4), 2005: eqs. (10)-(14), (40), Algorithms 1-3, section 6 (Examples 1-2, Tables 1-2).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np

from ._barrier import maximize_on_sphere
from ._checks import check_positive
from ._wrench_sets import wrench_terms
from .closure import force_closure
from .contact_regions import PlanarRegion, SurfaceRegion, contact_regions, rho_upper
from .contacts import ContactModel
from .errors import SpecError
from .grasp import Grasp

__all__ = [
    "RobustnessResult",
    "RhoSResult",
    "RhoSCurve",
    "zeta_star",
    "rho_s",
    "rho_s_curve",
    "frictionless_grasp",
    "ZetaRhoCurve",
    "zeta_rho_curve",
]

_CODES = {ContactModel.FRICTIONLESS: 0, ContactModel.HARD: 1, ContactModel.SOFT_ELLIPTIC: 2, ContactModel.SOFT_LINEAR: 3}


# ----------------------------------------------------------------------------- problem data


@dataclass(frozen=True, eq=False)
class _Problem:
    grasp: Grasp  # friction already reduced by kappa
    regions: tuple
    r0: np.ndarray  # (m, 3)
    n: np.ndarray
    o: np.ndarray
    t: np.ndarray
    code: np.ndarray
    mu: np.ndarray
    mu_s: np.ndarray
    scale: float


def _problem(grasp: Grasp, regions: Sequence[Any], kappa: float, rho: float | None = None) -> _Problem:
    regions = list(regions)
    for i, reg in enumerate(regions):
        if isinstance(reg, SurfaceRegion) and rho == 0.0:  # rho = 0: only the nominal point matters
            regions[i] = PlanarRegion(reg.center, grasp.contacts[i].frame(), reg.rho_U)
        elif isinstance(reg, SurfaceRegion):
            raise SpecError(
                f"contacts[{i}]: regions on curved surfaces ({type(reg.surface).__name__}) are not supported yet; "
                "only planar faces"
            )
    g = grasp.reduced(kappa)
    fr = np.array([reg.frame for reg in regions])
    terms = wrench_terms(g)
    return _Problem(
        grasp=g,
        regions=tuple(regions),
        r0=np.array([reg.center for reg in regions]),
        n=fr[:, :, 0],
        o=fr[:, :, 1],
        t=fr[:, :, 2],
        code=np.array([_CODES[c.model] for c in g.contacts]),
        mu=np.array([c.mu for c in g.contacts]),
        mu_s=np.array([c.mu_spin for c in g.contacts]),
        scale=terms.scale,
    )


def _resolve(source: Any, regions: Any = None) -> tuple[Grasp, tuple]:
    """The grasp of ``source`` and its contact regions (``regions``, when given, replaces them)."""
    from .spec import GraspFile

    if isinstance(source, GraspFile):
        grasp = source.require_grasp("robustness")
    elif isinstance(source, Grasp):
        grasp = source
    else:
        raise SpecError(f"source: must be a GraspFile or a Grasp, got {type(source).__name__}")
    return grasp, (contact_regions(source) if regions is None else tuple(regions))


# ----------------------------------------------------------------------------- inner problem


def _coefficients(P: _Problem, u: np.ndarray):
    """Per (motion, contact) coefficients of zeta_i on the face: a0, a1, a2, b1, b2, s, each (N, m)."""
    eps, phi = u[:, :3], u[:, 3:]
    d0 = eps[:, None, :] + np.cross(phi[:, None, :], P.r0[None, :, :])
    a0 = np.einsum("nmk,mk->nm", d0, P.n)
    b1 = np.einsum("nmk,mk->nm", d0, P.o)
    b2 = np.einsum("nmk,mk->nm", d0, P.t)
    s = phi @ P.n.T
    a1 = -(phi @ P.t.T)
    a2 = phi @ P.o.T
    return a0, a1, a2, b1, b2, s


def _values(P: _Problem, C, x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
    """zeta_i at in-plane offsets (x1, x2) of shape (N, m) or (N, m, K) (eq. 40 step 2)."""
    a0, a1, a2, b1, b2, s = C
    if x1.ndim == 3:
        a0, a1, a2, b1, b2, s = (c[..., None] for c in C)
        code, mu, ms = P.code[:, None], P.mu[:, None], P.mu_s[:, None]
    else:
        code, mu, ms = P.code, P.mu, P.mu_s
    dn = a0 + a1 * x1 + a2 * x2
    q = np.hypot(b1 - s * x2, b2 + s * x1)
    F = np.where(code == 1, mu * q, 0.0)
    F = np.where(code == 2, np.hypot(mu * q, ms * s), F)
    F = np.where(code == 3, np.maximum(mu * q, ms * np.abs(s)), F)
    return dn - F


def _margins(P: _Problem, u: np.ndarray, rho: float, grid: int = 48, golden_iters: int = 42):
    """g_i(u) = max over the disc ||x|| <= rho of zeta_i(u, x), all contacts: ((N, m), (N, m, 2)).

    Candidates: the circle (grid, then golden section about the best grid point), the maximiser of
    the linear part on the circle (exact for frictionless contacts), the centre, and the closed-form
    unconstrained maximiser of the friction models when it lies in the disc; the best is returned.
    """
    C = _coefficients(P, u)
    N, m = C[0].shape
    if rho == 0.0:
        z = np.zeros((N, m))
        return _values(P, C, z, z), np.zeros((N, m, 2))
    th = np.linspace(0.0, 2 * np.pi, grid, endpoint=False)
    V = _values(P, C, np.broadcast_to(rho * np.cos(th), (N, m, grid)), np.broadcast_to(rho * np.sin(th), (N, m, grid)))
    k = np.argmax(V, axis=2)
    h = 2 * np.pi / grid
    lo, hi = th[k] - h, th[k] + h
    g = (math.sqrt(5.0) - 1.0) / 2.0

    def circ(t: np.ndarray) -> np.ndarray:
        return _values(P, C, rho * np.cos(t), rho * np.sin(t))

    c, e = hi - g * (hi - lo), lo + g * (hi - lo)
    fc, fe = circ(c), circ(e)
    for _ in range(golden_iters):
        left = fc >= fe  # the maximum is in [lo, e]
        hi = np.where(left, e, hi)
        lo = np.where(left, lo, c)
        keep = np.where(left, c, e)
        fkeep = np.where(left, fc, fe)
        newpt = np.where(left, hi - g * (hi - lo), lo + g * (hi - lo))
        fnew = circ(newpt)
        c = np.where(left, newpt, keep)
        fc = np.where(left, fnew, fkeep)
        e = np.where(left, keep, newpt)
        fe = np.where(left, fkeep, fnew)
    tb = 0.5 * (lo + hi)
    X1 = [rho * np.cos(tb)]
    X2 = [rho * np.sin(tb)]
    a0, a1, a2, b1, b2, s = C
    na = np.hypot(a1, a2)
    pos = na > 0
    X1.append(np.where(pos, rho * a1 / np.where(pos, na, 1.0), 0.0))
    X2.append(np.where(pos, rho * a2 / np.where(pos, na, 1.0), 0.0))
    X1.append(np.zeros((N, m)))
    X2.append(np.zeros((N, m)))
    # unconstrained maximiser: y = b + s J x, maximise L.y - F(|y|) with L = J a / s
    ok = (np.abs(s) > 1e-300) & (P.code != 0)
    ss = np.where(ok, s, 1.0)
    L1, L2 = -a2 / ss, a1 / ss
    nL = np.hypot(L1, L2)
    mu, ms = P.mu, P.mu_s
    below = nL < mu
    safe_mu = np.where(mu > 0, mu, 1.0)
    tq_soft = ms * np.abs(s) * nL / (safe_mu * np.sqrt(np.maximum(safe_mu**2 - nL**2, 1e-300)))
    tq = np.where(P.code == 2, tq_soft, 0.0)
    tq = np.where(P.code == 3, ms * np.abs(s) / safe_mu, tq)
    tq = np.where(below, tq, 0.0)
    nLs = np.where(nL > 0, nL, 1.0)
    y1, y2 = tq * L1 / nLs, tq * L2 / nLs
    v1, v2 = y1 - b1, y2 - b2
    xs1, xs2 = v2 / ss, -v1 / ss  # x = J^T (y - b) / s
    inside = ok & below & (np.hypot(xs1, xs2) <= rho)
    X1.append(np.where(inside, xs1, 0.0))
    X2.append(np.where(inside, xs2, 0.0))
    X1a, X2a = np.stack(X1, axis=-1), np.stack(X2, axis=-1)
    Vc = _values(P, C, X1a, X2a)
    j = np.argmax(Vc, axis=-1)[..., None]
    best = np.take_along_axis(Vc, j, axis=-1)[..., 0]
    x = np.stack([np.take_along_axis(X1a, j, axis=-1)[..., 0], np.take_along_axis(X2a, j, axis=-1)[..., 0]], axis=-1)
    return best, x


def _positions(P: _Problem, x: np.ndarray) -> np.ndarray:
    return P.r0 + x[:, 0:1] * P.o + x[:, 1:2] * P.t


def _grasp_at(P: _Problem, pos: np.ndarray) -> Grasp:
    cons = [dataclasses.replace(c, position=pos[i]) for i, c in enumerate(P.grasp.contacts)]
    return Grasp(cons, coincident_tol=0.0)


def _ascend(P: _Problem, u: np.ndarray, rho: float, max_iter: int, tol: float, known: Sequence[np.ndarray] = ()):
    """Alternating ascent from u: worst positions, then the fixed-contact local maximum.

    Stops early when it reaches (within 1e-6) an end point of an earlier ascent in ``known``: from
    there it would retrace that ascent, whose value is already recorded."""
    G, X = _margins(P, u[None], rho)
    val = float(G.min())
    for _ in range(max_iter):
        terms = wrench_terms(_grasp_at(P, _positions(P, X[0])))
        un, _ = maximize_on_sphere(terms, u)
        Gn, Xn = _margins(P, un[None], rho)
        vn = float(Gn.min())
        if any(float(np.linalg.norm(un - k)) < 1e-6 for k in known):
            if vn > val:
                u, val, G, X = un, vn, Gn, Xn
            break
        if vn <= val + tol:
            if vn > val:
                u, val, G, X = un, vn, Gn, Xn
            break
        u, val, G, X = un, vn, Gn, Xn
    return u, val, G[0], X[0]


def _sphere_sample(n: int, rng: np.random.Generator) -> np.ndarray:
    x = rng.normal(size=(n, 6))
    return x / np.linalg.norm(x, axis=1, keepdims=True)


# ----------------------------------------------------------------------------- results


@dataclass(frozen=True, eq=False)
class RobustnessResult:
    r"""Result of :func:`zeta_star` (Algorithm 1).

    Attributes
    ----------
    zeta_star : float
        :math:`\zeta^*(\rho,\kappa)` of eq. (40) (the largest value found; the ascent makes it a value
        attained by ``motion`` and ``worst_contacts``).
    force_closure : bool
        ``zeta_star < -tolerance``: force-closure for every placement in the regions.
    marginal : bool
        ``|zeta_star| <= tolerance`` (on the boundary within rounding; not called force-closure).
    motion : ndarray (6,)
        The unit motion ``u* = [epsilon; phi]``.
    worst_contacts : ndarray (m, 3)
        The worst-case positions :math:`r_i^*` (each contact's maximiser of :math:`\zeta_i(u^*, r)`).
    offsets : ndarray (m, 2)
        Their in-face coordinates along ``(o_i, t_i)``.
    contact_margins : ndarray (m,)
        :math:`g_i(u^*) = \max_{R_i}\zeta_i(u^*, \cdot)`; ``binding`` lists the contacts within
        ``tolerance`` of the minimum.
    rho, kappa, rho_U : float
        Radius, friction reduction rate and the regularity bound of the regions.
    """

    zeta_star: float
    force_closure: bool
    marginal: bool
    motion: np.ndarray
    worst_contacts: np.ndarray
    offsets: np.ndarray
    contact_margins: np.ndarray
    binding: tuple[int, ...]
    rho: float
    kappa: float
    rho_U: float
    tolerance: float
    method: str = "sample+alternating-ascent"

    def to_dict(self) -> dict[str, Any]:
        return {
            "zeta_star": float(self.zeta_star),
            "force_closure": bool(self.force_closure),
            "marginal": bool(self.marginal),
            "motion": [float(v) for v in self.motion],
            "worst_contacts": self.worst_contacts.tolist(),
            "offsets": self.offsets.tolist(),
            "contact_margins": [float(v) for v in self.contact_margins],
            "binding": list(self.binding),
            "rho": float(self.rho),
            "kappa": float(self.kappa),
            "rho_U": float(self.rho_U) if math.isfinite(self.rho_U) else None,
            "tolerance": float(self.tolerance),
            "method": self.method,
        }


def _check_kappa(kappa: Any) -> float:
    kappa = check_positive(kappa, "kappa")
    if kappa < 1.0:
        raise SpecError(f"kappa: must be >= 1, got {kappa!r}")
    return float(kappa)


def _check_rho(rho: Any, rho_U: float) -> float:
    rho = check_positive(rho, "rho", allow_zero=True)
    if rho > rho_U * (1 + 1e-12):
        raise SpecError(
            f"rho: must be <= rho_U = {rho_U:.6g} (a region would reach a face edge, where points are not "
            f"regular; paper 003 eq. 11), got {rho!r}"
        )
    return float(rho)


def _zeta(P: _Problem, rho: float, *, seed: int | None, samples: int, random_starts: int, n_polish: int,
          max_iter: int, marginal_tol: float) -> RobustnessResult:
    tol = marginal_tol * P.scale
    base = _sphere_sample(samples, np.random.default_rng(20050404))  # fixed: the deterministic sample
    pool = [base]
    if random_starts > 0:
        pool.append(_sphere_sample(random_starts, np.random.default_rng(seed)))
    fc0 = force_closure(_grasp_at(P, P.r0), 1.0)  # P.grasp is already reduced
    pool.append(fc0.motion[None])
    U = np.vstack(pool)
    G, _ = _margins(P, U, rho)
    h = G.min(axis=1)
    order = np.argsort(-h)
    chosen: list[int] = []
    for k in order:
        if all(float(U[k] @ U[j]) < math.cos(0.15) for j in chosen):
            chosen.append(int(k))
            if len(chosen) >= n_polish:
                break
    best = None
    ends: list[np.ndarray] = []
    for k in chosen:
        u, val, g, x = _ascend(P, U[k], rho, max_iter, 1e-15 * P.scale, ends)
        ends.append(u)
        if best is None or val > best[1]:
            best = (u, val, g, x)
    u, val, g, x = best  # type: ignore[misc]
    binding = tuple(int(i) for i in np.flatnonzero(g <= val + max(tol, 1e-7 * abs(val))))
    return RobustnessResult(
        zeta_star=val,
        force_closure=bool(val < -tol),
        marginal=bool(abs(val) <= tol),
        motion=u,
        worst_contacts=_positions(P, x),
        offsets=x,
        contact_margins=g,
        binding=binding,
        rho=rho,
        kappa=1.0,
        rho_U=rho_upper(P.regions),
        tolerance=tol,
    )


def zeta_star(
    source: Any,
    rho: float,
    kappa: float = 1.0,
    *,
    regions: Sequence[Any] | None = None,
    seed: int | None = 0,
    samples: int = 1500,
    random_starts: int = 200,
    n_polish: int = 4,
    max_iter: int = 200,
    marginal_tol: float = 1e-9,
) -> RobustnessResult:
    r"""Algorithm 1: :math:`\zeta^*(\rho, \kappa)` of eq. (40), the verdict, ``u*`` and the worst contacts.

    Parameters
    ----------
    source : GraspFile or Grasp
        The grasp; a grasp file with a polyhedron bounds the regions by the faces (``rho_U``); a bare
        :class:`Grasp` puts every contact on the unbounded plane through it.
    rho : float
        Radius of the contact regions (length units), ``0 <= rho <= rho_U``.
    kappa : float, default 1
        Friction reduction rate >= 1 (eq. 10).
    regions : sequence, optional
        Regions to use instead of :func:`graspkit.contact_regions.contact_regions` of ``source``.
    seed : int or None, default 0
        Seed of the ``random_starts`` extra sample points (the deterministic sample alone finds the
        global maximum on the paper's examples; the result is the same from any seed).
    samples : int, default 1500
        Size of the deterministic sample of the unit sphere.
    random_starts : int, default 200
        Extra seeded random sample points.
    n_polish : int, default 4
        Best distinct candidates polished by the alternating ascent.
    max_iter : int, default 200
        Iterations of each ascent.
    marginal_tol : float, default 1e-9
        Relative tolerance (times the largest contact normal wrench) of the verdict.

    Returns
    -------
    RobustnessResult
    """
    grasp, regs = _resolve(source, regions)
    kappa = _check_kappa(kappa)
    rho = _check_rho(rho, rho_upper(regs))
    P = _problem(grasp, regs, kappa, rho)
    res = _zeta(P, rho, seed=seed, samples=samples, random_starts=random_starts, n_polish=n_polish,
                max_iter=max_iter, marginal_tol=marginal_tol)
    return dataclasses.replace(res, kappa=kappa)


# ----------------------------------------------------------------------------- Algorithm 2


@dataclass(frozen=True, eq=False)
class RhoSResult:
    r"""Result of :func:`rho_s` (Algorithm 2).

    Attributes
    ----------
    rho_s : float
        :math:`\rho^s`, the supremum of the radii keeping force closure (0 when the nominal grasp is
        not force-closure).
    kappa : float
    method : str
        ``"bisection"`` or ``"direct"``.
    upper : float
        Upper end of the search (``rho_U`` unless given).
    limited_by_rho_U : bool
        The grasp is still force-closure at ``upper``: :math:`\rho^s` is at least ``upper``, and the
        answer is ``upper`` (Algorithm 2, step 2).
    table : tuple of dict
        The iterations: ``loop``, ``rho1``, ``rho2``, ``rho``, ``zeta`` for the bisection (as Tables
        1-2, steps 3-5 only); ``loop``, ``rho``, ``zeta`` of every evaluation for the direct method.
    evaluations : int
        Runs of Algorithm 1 (including steps 1 and 2).
    bracket : (float, float)
        Bisection: the final ``(rho1, rho2)`` with :math:`\zeta^*(\rho_1) < 0 \le \zeta^*(\rho_2)`;
        direct: ``rho_s -+ tol_rho`` (Brent's guarantee).
    """

    rho_s: float
    kappa: float
    method: str
    upper: float
    limited_by_rho_U: bool
    table: tuple[dict[str, float], ...]
    evaluations: int
    bracket: tuple[float, float]
    rho_U: float

    def to_dict(self) -> dict[str, Any]:
        return {
            "rho_s": float(self.rho_s),
            "kappa": float(self.kappa),
            "method": self.method,
            "upper": float(self.upper),
            "limited_by_rho_U": bool(self.limited_by_rho_U),
            "table": [dict(r) for r in self.table],
            "evaluations": int(self.evaluations),
            "bracket": [float(self.bracket[0]), float(self.bracket[1])],
            "rho_U": float(self.rho_U) if math.isfinite(self.rho_U) else None,
        }


def _rho_s(P: _Problem, method: str, upper: float, tol_rho: float, zkw: dict[str, Any], zero_rtol: float) -> RhoSResult:
    evals = 0
    rho_U = rho_upper(P.regions)

    def Z(r: float) -> float:
        nonlocal evals
        evals += 1
        return _zeta(P, r, **zkw).zeta_star

    ztol = zero_rtol * P.scale
    z0 = Z(0.0)
    if z0 >= -ztol:
        return RhoSResult(0.0, 1.0, method, upper, False, (), evals, (0.0, 0.0), rho_U)
    zu = Z(upper)
    if zu < -ztol:
        return RhoSResult(upper, 1.0, method, upper, True, (), evals, (upper, upper), rho_U)
    table: list[dict[str, float]] = []
    if method == "bisection":
        r1, r2 = 0.0, upper
        loop = 0
        while r2 - r1 > tol_rho:
            loop += 1
            r = 0.5 * (r1 + r2)
            z = Z(r)
            table.append({"loop": loop, "rho1": r1, "rho2": r2, "rho": r, "zeta": z})
            if z < -ztol:
                r1 = r
            else:
                r2 = r
        return RhoSResult(0.5 * (r1 + r2), 1.0, method, upper, False, tuple(table), evals, (r1, r2), rho_U)

    # direct: Brent's method on the continuous non-decreasing zeta*(rho), bracket [0, upper]
    from scipy.optimize import brentq

    def F(r: float) -> float:
        z = Z(r)
        table.append({"loop": len(table) + 1, "rho": r, "zeta": z})
        return z

    r = brentq(F, 0.0, upper, xtol=tol_rho, rtol=4 * np.finfo(float).eps)
    return RhoSResult(float(r), 1.0, method, upper, False, tuple(table), evals, (float(r) - tol_rho, float(r) + tol_rho), rho_U)


def rho_s(
    source: Any,
    kappa: float = 1.0,
    *,
    method: str = "direct",
    upper: float | None = None,
    tol_rho: float | None = None,
    regions: Sequence[Any] | None = None,
    seed: int | None = 0,
    samples: int = 1500,
    random_starts: int = 200,
    n_polish: int = 4,
    max_iter: int = 200,
    marginal_tol: float = 1e-9,
    zero_rtol: float = 1e-12,
) -> RhoSResult:
    r"""Algorithm 2: :math:`\rho^s(\kappa)`, the supremum of the radii that keep force closure.

    Parameters
    ----------
    source : GraspFile or Grasp
    kappa : float, default 1
    method : {"direct", "bisection"}
        ``"bisection"``: the paper's steps 1-5, halving ``[rho1, rho2]`` until
        ``rho2 - rho1 <= tol_rho`` and returning the midpoint (its table matches Tables 1-2).
        ``"direct"``: Brent's method on :math:`\zeta^*(\rho)` (continuous and non-decreasing,
        Remark 2, so the sign change in ``[0, upper]`` is unique unless :math:`\zeta^*` has a zero
        plateau), to ``tol_rho``; the table lists every evaluation.
    upper : float, optional
        Upper end of the search; default ``rho_U`` (must be finite: give it for a bare grasp).
    tol_rho : float, optional
        Termination tolerance on rho: default 1e-4 for bisection (the paper's) and
        ``1e-9 * upper`` for the direct method.
    seed, samples, random_starts, n_polish, max_iter, marginal_tol
        As :func:`zeta_star`.
    zero_rtol : float, default 1e-12
        The zero test of steps 1, 2 and 4: :math:`\zeta^*(\rho)` counts as < 0 (force-closure) when it
        is below ``-zero_rtol * scale`` (``scale`` = the largest contact normal wrench).  In Example 1
        :math:`\zeta^*(2.5)` is exactly 0 and evaluates to about -7e-13, so 2.5 counts as not
        force-closure, as in Table 1 (loop 3).

    Returns
    -------
    RhoSResult
    """
    grasp, regs = _resolve(source, regions)
    kappa = _check_kappa(kappa)
    if method not in ("direct", "bisection"):
        raise SpecError(f"method: must be 'direct' or 'bisection', got {method!r}")
    rU = rho_upper(regs)
    up = rU if upper is None else _check_rho(check_positive(upper, "upper"), rU)
    if not math.isfinite(up):
        raise SpecError("upper: the regions are unbounded (rho_U = inf); give a finite upper end")
    tr = (1e-4 if method == "bisection" else 1e-9 * up) if tol_rho is None else check_positive(tol_rho, "tol_rho")
    P = _problem(grasp, regs, kappa)
    zkw = dict(seed=seed, samples=samples, random_starts=random_starts, n_polish=n_polish, max_iter=max_iter,
               marginal_tol=marginal_tol)
    res = _rho_s(P, method, up, tr, zkw, zero_rtol)
    return dataclasses.replace(res, kappa=kappa)


# ----------------------------------------------------------------------------- Algorithm 3


def frictionless_grasp(grasp: Grasp) -> Grasp:
    r"""The grasp with every contact frictionless: the limit :math:`\kappa\to\infty` (eq. 10)."""
    return Grasp([dataclasses.replace(c, model=ContactModel.FRICTIONLESS, mu=0.0, mu_spin=0.0) for c in grasp.contacts])


@dataclass(frozen=True, eq=False)
class RhoSCurve:
    r"""Result of :func:`rho_s_curve` (Algorithm 3).

    Attributes
    ----------
    kappa, rho_s : ndarray (N,)
        The grid and :math:`\rho^s(\kappa)`.
    form_closure : bool
        The frictionless grasp is force-closure (form closure, Remark 4).
    rho_s_limit : float
        :math:`\lim_{\kappa\to\infty}\rho^s(\kappa)`: :math:`\rho^s` of the frictionless grasp
        (computed directly; 0 when not form-closure).
    limited_by_rho_U : ndarray of bool (N,)
    """

    kappa: np.ndarray
    rho_s: np.ndarray
    form_closure: bool
    rho_s_limit: float
    limit_limited_by_rho_U: bool
    limited_by_rho_U: np.ndarray
    upper: float

    def to_dict(self) -> dict[str, Any]:
        return {
            "kappa": [float(v) for v in self.kappa],
            "rho_s": [float(v) for v in self.rho_s],
            "form_closure": bool(self.form_closure),
            "rho_s_limit": float(self.rho_s_limit),
            "limit_limited_by_rho_U": bool(self.limit_limited_by_rho_U),
            "limited_by_rho_U": [bool(v) for v in self.limited_by_rho_U],
            "upper": float(self.upper),
        }


def rho_s_curve(
    source: Any,
    kappa_max: float = 20.0,
    points: int = 40,
    *,
    kappas: Sequence[float] | None = None,
    upper: float | None = None,
    progress: Callable[[int, int, float, float], None] | None = None,
    **kw: Any,
) -> RhoSCurve:
    r"""Algorithm 3: the :math:`\rho^s`-:math:`\kappa` curve and its limit :math:`\kappa\to\infty`.

    Parameters
    ----------
    source : GraspFile or Grasp
    kappa_max : float, default 20
    points : int, default 40
        Grid ``linspace(1, kappa_max, points)`` (unless ``kappas`` is given).
    kappas : sequence of float, optional
        An explicit grid (each >= 1).
    upper : float, optional
        As :func:`rho_s`.
    progress : callable, optional
        Called as ``progress(k, total, kappa, rho_s)`` after each point (the CLI prints to stderr).
    **kw
        Passed to :func:`rho_s` (``method``, ``seed``, ...).

    Returns
    -------
    RhoSCurve
    """
    grasp, regs = _resolve(source)
    if kappas is None:
        kmax = _check_kappa(kappa_max)
        if not isinstance(points, (int, np.integer)) or points < 1:
            raise SpecError(f"points: must be an integer >= 1, got {points!r}")
        grid = np.linspace(1.0, kmax, int(points))
    else:
        grid = np.array([_check_kappa(k) for k in kappas], dtype=float)
    vals, lim = [], []
    for k, kap in enumerate(grid):
        r = rho_s(grasp, float(kap), regions=regs, upper=upper, **kw)
        vals.append(r.rho_s)
        lim.append(r.limited_by_rho_U)
        if progress is not None:
            progress(k + 1, len(grid), float(kap), r.rho_s)
    fg = frictionless_grasp(grasp)
    rl = rho_s(fg, 1.0, regions=regs, upper=upper if upper is not None else rho_upper(regs), **kw)
    return RhoSCurve(
        kappa=grid,
        rho_s=np.array(vals),
        form_closure=bool(rl.rho_s > 0),
        rho_s_limit=float(rl.rho_s),
        limit_limited_by_rho_U=rl.limited_by_rho_U,
        limited_by_rho_U=np.array(lim),
        upper=float(rl.upper),
    )


# ----------------------------------------------------------------------------- the zeta*-rho curve


@dataclass(frozen=True, eq=False)
class ZetaRhoCurve:
    r""":math:`\zeta^*` over a grid of radii at one :math:`\kappa` (the paper's Figs. 8 and 12).

    Attributes
    ----------
    rho, zeta_star : ndarray (N,)
    kappa : float
    """

    rho: np.ndarray
    zeta_star: np.ndarray
    kappa: float

    def to_dict(self) -> dict[str, Any]:
        return {"rho": [float(v) for v in self.rho], "zeta_star": [float(v) for v in self.zeta_star], "kappa": float(self.kappa)}


def zeta_rho_curve(source: Any, rhos: Sequence[float], kappa: float = 1.0, **kw: Any) -> ZetaRhoCurve:
    r""":func:`zeta_star` at every radius of ``rhos`` (Algorithm 1 repeated; Figs. 8 and 12).

    ``**kw`` goes to :func:`zeta_star`.
    """
    grasp, regs = _resolve(source)
    kw.setdefault("regions", regs)
    vals = [zeta_star(grasp, float(r), kappa, **kw).zeta_star for r in rhos]
    return ZetaRhoCurve(np.asarray(rhos, dtype=float), np.array(vals), _check_kappa(kappa))
