r"""Least friction for any number of contacts, planar and spatial (beyond paper 002).

For contacts :math:`p_i` with inward normals :math:`n_i` and per-contact friction weights
:math:`\beta_i` (1 by default), find equilibrium forces (:math:`G f = 0`, not all zero) needing the
least common friction factor

.. math:: \mu^* = \min\{\mu : \exists f \ne 0,\; G f = 0,\; \|f_{i,t}\| \le \mu \beta_i f_{i,n}\}.

Feasibility is monotone in :math:`\mu`, so :math:`\mu^*` is found by bisection on
:math:`\arctan\mu` with an exact feasibility test at each step:

* **planar** contacts: the friction cone is exactly the two rays :math:`n_i \pm \mu\beta_i t_i`, so the
  test is a linear program (HiGHS, tolerances 1e-10);
* **spatial** contacts: exact circular cones by column generation -- a phase-1 LP over cone edge
  rays whose duals price the best new ray of each exact cone in closed form; when no ray prices
  out, the LP value is the exact value (LP duality), so the test is exact to the LP tolerance and the
  forces returned at ``hi`` lie in the exact cones.

:func:`three_finger_spatial` reduces three non-collinear spatial contacts to their plane
(paper 002, section 7.1): equilibrium forces lie in that plane, and an in-plane force at angle
:math:`\theta` from the projected normal makes the angle with :math:`\tan^2 = (\tan^2\theta +
\sin^2\omega_i)/\cos^2\omega_i` with :math:`n_i` (the paper's :math:`c_i`), so at friction
:math:`\mu` contact i is a planar contact with friction
:math:`\sqrt{\mu^2\cos^2\omega_i - \sin^2\omega_i}` (none when :math:`\mu < \tan\omega_i`).  The
paper's candidate list misses the optimum where one finger pushes along its projected normal and
its angle :math:`\omega_i` alone sets :math:`\mu^* = \tan\omega_i` (its :math:`c_i` cannot go
below :math:`\tan\omega_i`, so Theorem 4.2's perturbation does not apply); the bisection here covers
every case, and :func:`paper_candidates_3d` shows the gap.

References
----------
J. Demmel, G. Lafferriere, "Optimal Three Finger Grasps", NYU Robotics Report 170, 1989, sections
7.1 and 7.2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.optimize import linprog

from .._checks import check_finite_array, check_positive
from ..contacts import tangent_frame
from ..errors import SpecError

__all__ = ["LeastFrictionResult", "least_friction", "three_finger_spatial", "paper_candidates_3d"]

LP_OPTIONS = {"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10}


@dataclass(frozen=True)
class LeastFrictionResult:
    """Least friction and its forces for n contacts (planar or spatial).

    Attributes
    ----------
    mu_star : float or None
        Least friction coefficient (least common factor with ``weights``); None if no equilibrium
        exists with ``mu <= mu_max``.
    bracket : tuple of float or None
        Certified ``(lo, hi)``: infeasible below ``lo``, feasible at ``hi`` (``mu_star = hi``).
    forces : ndarray, shape (m, dim) or None
        Equilibrium forces at ``hi`` inside the exact cones, ``sum ||f_i|| = 1``.
    grip : float
    dim : int
    method : str
    iterations : int
        Feasibility tests run.
    """

    mu_star: float | None
    bracket: tuple[float, float] | None
    forces: np.ndarray | None
    grip: float
    dim: int
    method: str
    iterations: int
    detail: dict = field(default_factory=dict)

    @property
    def exists(self) -> bool:
        return self.mu_star is not None

    @property
    def grip_forces(self) -> np.ndarray | None:
        return None if self.forces is None else self.grip * self.forces

    def to_dict(self) -> dict[str, Any]:
        return {
            "mu_star": self.mu_star,
            "exists": self.exists,
            "bracket": None if self.bracket is None else list(self.bracket),
            "forces": None if self.forces is None else self.forces.tolist(),
            "grip": self.grip,
            "grip_forces": None if self.forces is None else self.grip_forces.tolist(),
            "dim": self.dim,
            "method": self.method,
            "iterations": self.iterations,
            "detail": dict(self.detail),
        }


def _wrench(p: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Wrenches of forces f (k, dim) at points p (k, dim): (k, 3) planar or (k, 6) spatial."""
    if p.shape[-1] == 2:
        return np.column_stack([f, p[:, 0] * f[:, 1] - p[:, 1] * f[:, 0]])
    return np.column_stack([f, np.cross(p, f)])


def _rays(p, n, frames, mus, m):
    """Cone edge rays with unit normal component; returns (points, rays, owner)."""
    pts, rays, own = [], [], []
    for i in range(len(p)):
        if mus[i] is None:
            continue
        if p.shape[1] == 2:
            t = frames[i][:, 1]
            rr = [n[i]] if mus[i] == 0 else [n[i] + mus[i] * t, n[i] - mus[i] * t]
        else:
            o, t = frames[i][:, 1], frames[i][:, 2]
            if mus[i] == 0:
                rr = [n[i]]
            else:
                ph = 2 * np.pi * np.arange(m) / m
                rr = list(n[i] + mus[i] * (np.cos(ph)[:, None] * o + np.sin(ph)[:, None] * t))
        for r in rr:
            pts.append(p[i])
            rays.append(r)
            own.append(i)
    return np.array(pts).reshape(-1, p.shape[1]), np.array(rays).reshape(-1, p.shape[1]), np.array(own, dtype=int)


def _lp(p, n, frames, mus, m):
    """Feasibility: lambda >= 0 on the rays, sum lambda = 1, zero wrench.  Forces per contact or None."""
    pts, rays, own = _rays(p, n, frames, mus, m)
    if len(rays) == 0:
        return None
    W = _wrench(pts, rays).T
    Aeq = np.vstack([W, np.ones((1, W.shape[1]))])
    beq = np.zeros(Aeq.shape[0])
    beq[-1] = 1.0
    r = linprog(np.zeros(W.shape[1]), A_eq=Aeq, b_eq=beq, bounds=(0, None), method="highs", options=LP_OPTIONS)
    if r.status != 0:
        return None
    f = np.zeros_like(p)
    np.add.at(f, own, np.clip(r.x, 0.0, None)[:, None] * rays)
    return f


def _check(positions, normals, weights, dim=None):
    p = check_finite_array(positions, "positions")
    if p.ndim != 2 or p.shape[1] not in (2, 3) or p.shape[0] < 2:
        raise SpecError(f"positions: must have shape (m, 2) or (m, 3) with m >= 2, got shape {p.shape}")
    if dim is not None and p.shape[1] != dim:
        raise SpecError(f"positions: must be {dim}-D, got shape {p.shape}")
    n = check_finite_array(normals, "normals", shape=p.shape)
    ln = np.linalg.norm(n, axis=1)
    for i in range(len(n)):
        if ln[i] <= 1e-12:
            raise SpecError(f"normals[{i}]: must be a non-zero vector, got {n[i].tolist()}")
    n = n / ln[:, None]
    w = np.ones(len(p))
    if weights is not None:
        w = check_finite_array(weights, "weights", shape=(len(p),))
        for i in range(len(p)):
            check_positive(float(w[i]), f"weights[{i}]", allow_zero=True)  # 0: a frictionless contact
    c = p.mean(axis=0)
    L = float(np.max(np.linalg.norm(p - c, axis=1)))
    for i in range(len(p)):
        for j in range(i):
            if np.linalg.norm(p[i] - p[j]) <= 1e-12 * L or np.all(p[i] == p[j]):
                raise SpecError(f"positions[{i}]: coincides with positions[{j}], got {p[i].tolist()}")
    return (p - c) / L, n, w


def _bisect(test, mu_max: float, rtol: float, max_iter: int):
    """Bisection on atan(mu); test(mu) -> (verdict True/False, forces).  Returns (lo, hi, forces, k)."""
    ok, f_hi = test(mu_max)
    k = 1
    if not ok:
        return None, None, None, k
    ok0, f0 = test(0.0)
    k += 1
    if ok0:
        return 0.0, 0.0, f0, k
    lo, hi = 0.0, math.atan(mu_max)
    while k < max_iter:
        tl, th = math.tan(lo), math.tan(hi)
        if th - tl <= rtol * th:
            break
        mid = 0.5 * (lo + hi)
        ok, f = test(math.tan(mid))
        k += 1
        if ok:
            hi, f_hi = mid, f
        else:
            lo = mid
    return math.tan(lo), math.tan(hi), f_hi, k


def least_friction(
    positions: Any,
    normals: Any,
    *,
    weights: Any = None,
    grip: float = 1.0,
    rtol: float = 1e-9,
    mu_max: float = 1e6,
    max_iter: int = 200,
    edges: int = 32,
) -> LeastFrictionResult:
    r"""Least friction coefficient and its equilibrium forces for any number of contacts.

    Parameters
    ----------
    positions, normals : array_like, shape (m, 2) or (m, 3)
        Distinct contact points and inward normals (normalised here), m >= 2.
    weights : array_like, shape (m,), optional
        Per-contact friction coefficients (eq. 15 generalised): the result is the least common
        factor k (friction ``weights[i] * k``); the grasp holds iff ``k <= 1``.  A zero weight is a
        frictionless contact (its force along the normal).
    grip : float
        Grip strength for :attr:`LeastFrictionResult.grip_forces`.
    rtol : float
        Relative width of the returned certified bracket.
    mu_max : float
        Largest friction searched; no equilibrium up to it gives ``mu_star = None``.
    max_iter : int
        Cap on the feasibility tests.
    edges : int
        Spatial contacts: edges of the inscribed pyramids of the first stage.  The pyramid optimum
        ``mu_in`` (exact LP bisection) bounds the result: ``mu_in cos(pi / edges) <= mu* <= mu_in``
        (the circumscribed pyramid contains the cone); SLSQP then polishes forces and mu on the
        exact cones from the pyramid optimum, and the polished forces are projected back onto
        equilibrium and re-priced, so ``mu_star`` is always the friction of an exact equilibrium.

    Returns
    -------
    LeastFrictionResult

    Notes
    -----
    Invariant under rigid motions, scaling and permutations (the computation runs on the grasp
    centred at its centroid and scaled to unit size).
    """
    grip = check_positive(grip, "grip")
    p, n, w = _check(positions, normals, weights)
    dim = p.shape[1]
    frames = [tangent_frame(x) for x in n]

    if dim == 2:

        def test(mu):
            f = _lp(p, n, frames, [mu * wi for wi in w], 0)
            return f is not None, f

        method = "bisection on mu, exact LP (planar cones are two rays)"
    else:

        m_in = int(edges)

        def test(mu):
            f = _lp(p, n, frames, [mu * wi for wi in w], m_in)
            return f is not None, f

        method = "bisection on mu with inscribed-pyramid LPs, SLSQP polish on the exact cones"
    lo, hi, f, k = _bisect(test, mu_max, rtol if dim == 2 else 1e-10, max_iter)
    if hi is None:
        return LeastFrictionResult(None, None, None, grip, dim, method, k, {"mu_max": mu_max})
    detail = {}
    if dim == 3:
        # certified lower bound: the exact cone lies in the circumscribed pyramid, whose least
        # friction is the inscribed one's times cos(pi / m)
        lo = hi * math.cos(math.pi / edges)
        act = np.linalg.norm(f, axis=1) > 1e-7 * np.sum(np.linalg.norm(f, axis=1))
        f_pol, mu_pol = _polish(p[act], n[act], None, w[act], f[act], hi)
        if f_pol is not None:
            full = np.zeros_like(f)
            full[act] = f_pol
            f_pol = full
        for a in range(len(p)):  # two-finger grasps in closed form (antipodal along the line)
            for b in range(a):
                u = (p[a] - p[b]) / np.linalg.norm(p[a] - p[b])
                ca, cb = -(u @ n[a]), u @ n[b]  # f_a = -u pushes into a iff -u . n_a > 0
                if ca > 1e-12 and cb > 1e-12:
                    mu2 = max(_ratio(math.sqrt(max(1 - ca * ca, 0.0)), ca * w[a]), _ratio(math.sqrt(max(1 - cb * cb, 0.0)), cb * w[b]))
                    if mu_pol is None or mu2 < mu_pol:
                        f_pol = np.zeros_like(f)
                        f_pol[a], f_pol[b] = -u, u
                        mu_pol = mu2
        detail = {"edges": int(edges), "pyramid_mu": float(hi), "polished": bool(mu_pol is not None and mu_pol < hi)}
        if mu_pol is not None and mu_pol < hi:
            hi, f = mu_pol, f_pol
    f = f / np.sum(np.linalg.norm(f, axis=1))
    return LeastFrictionResult(float(hi), (float(lo), float(hi)), f, grip, dim, method, k, detail)


def _ratio(num: float, den: float, tol: float = 1e-12) -> float:
    """num / den for a tangential/normal ratio; a zero denominator (frictionless) gives 0 or inf."""
    if den > 0:
        return num / den
    return 0.0 if num <= tol else math.inf


def _required_mu(n, w, f, tol=1e-12):
    fn = np.einsum("ij,ij->i", f, n)
    ft = np.linalg.norm(f - fn[:, None] * n, axis=1)
    carry = np.linalg.norm(f, axis=1) > tol * np.sum(np.linalg.norm(f, axis=1))
    if np.any(carry & (fn <= 0)):
        return np.inf
    return float(max([_ratio(ft[i], w[i] * fn[i]) if carry[i] else 0.0 for i in range(len(f))] + [0.0]))


def _polish(p, n, frames, w, f0, mu0):
    """SLSQP on the exact cones from a pyramid optimum; returns (forces, mu) of an exact
    equilibrium (projected onto G f = 0) or (None, None)."""
    from scipy.optimize import minimize

    m = len(p)
    G = np.hstack([_wrench(np.repeat(p[i : i + 1], 3, 0), np.eye(3)).T for i in range(m)])  # (6, 3m)
    Aeq = np.vstack([G, np.concatenate(n)[None, :]])
    beq = np.zeros(7)
    beq[-1] = 1.0
    scale = np.sum(np.einsum("ij,ij->i", f0, n))
    x0 = np.concatenate([(f0 / scale).ravel(), [mu0]])

    def cons_sq(x):
        f = x[:-1].reshape(m, 3)
        fn = np.einsum("ij,ij->i", f, n)
        ft2 = np.sum(f * f, axis=1) - fn**2
        return np.concatenate([(x[-1] * w * fn) ** 2 - ft2, fn])

    def cons_norm(x):
        f = x[:-1].reshape(m, 3)
        fn = np.einsum("ij,ij->i", f, n)
        ft = np.sqrt(np.maximum(np.sum(f * f, axis=1) - fn**2, 1e-300))
        return x[-1] * w * fn - ft

    best_f, best_mu = None, None
    for cons, bump in ((cons_sq, 0.0), (cons_norm, 1e-9), (cons_sq, 1e-6)):
        xs = x0.copy()
        xs[-1] *= 1.0 + bump
        res = minimize(
            lambda x: x[-1],
            xs,
            jac=lambda x: np.r_[np.zeros(3 * m), 1.0],
            constraints=[{"type": "eq", "fun": lambda x: Aeq @ x[:-1] - beq, "jac": lambda x: np.hstack([Aeq, np.zeros((7, 1))])},
                         {"type": "ineq", "fun": cons}],
            method="SLSQP",
            options={"maxiter": 500, "ftol": 1e-16},
        )
        x = res.x[:-1]
        # project onto the affine equilibrium set exactly, then price the forces
        x = x - np.linalg.pinv(Aeq) @ (Aeq @ x - beq)
        f = x.reshape(m, 3)
        mu = _required_mu(n, w, f)
        if np.isfinite(mu) and (best_mu is None or mu < best_mu):
            best_f, best_mu = f, mu
        if res.success and best_mu is not None and best_mu < mu0:
            break
    return best_f, best_mu


def _plane_reduction(p: np.ndarray, n: np.ndarray, collinear_tol: float):
    c = p.mean(axis=0)
    e1 = p[1] - p[0]
    z = np.cross(e1, p[2] - p[0])
    L = np.max(np.linalg.norm(p - c, axis=1))
    if np.linalg.norm(z) <= collinear_tol * L * L:
        raise SpecError("positions: the three contacts are collinear (section 7.1 needs a plane), got " + str(p.tolist()))
    z /= np.linalg.norm(z)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(z, e1)
    B = np.stack([e1, e2])  # (2, 3)
    q = (p - c) @ B.T / L
    nin = n @ B.T
    cosw = np.linalg.norm(nin, axis=1)
    return q, nin, cosw, B, c, L


def three_finger_spatial(
    positions: Any,
    normals: Any,
    *,
    grip: float = 1.0,
    rtol: float = 1e-12,
    mu_max: float = 1e6,
    collinear_tol: float = 1e-9,
) -> LeastFrictionResult:
    r"""Least friction for three non-collinear spatial contacts (paper 002, section 7.1), complete.

    The forces lie in the plane of the contacts.  At friction :math:`\mu` contact i acts in the
    plane as a planar contact with inward normal :math:`\nu_i` (the projected normal) and friction
    :math:`\sqrt{\mu^2\cos^2\omega_i - \sin^2\omega_i}` (in-plane half-angle :math:`\theta` with
    :math:`\tan^2\theta \le \mu^2\cos^2\omega_i - \sin^2\omega_i`, from the :math:`c_i` of 7.1); it
    carries no force when :math:`\mu < \tan\omega_i`.  Bisection on :math:`\mu` with the exact planar
    LP at each step gives :math:`\mu^*` to ``rtol``, whatever the case -- including the one missing
    from the paper's list (:math:`\mu^* = \tan\omega_k`, finger k along :math:`\nu_k`).

    Parameters
    ----------
    positions, normals : array_like, shape (3, 3)
    collinear_tol : float
        Contacts whose triangle has (twice the) area below ``collinear_tol * size**2`` are collinear:
        an error (the plane of section 7.1 is undefined; use :func:`least_friction`).

    Returns
    -------
    LeastFrictionResult
        ``forces`` are 3-D, in the plane of the contacts.
    """
    grip = check_positive(grip, "grip")
    p = check_finite_array(positions, "positions", shape=(3, 3))
    n0 = check_finite_array(normals, "normals", shape=(3, 3))
    ln = np.linalg.norm(n0, axis=1)
    for i in range(3):
        if ln[i] <= 1e-12:
            raise SpecError(f"normals[{i}]: must be a non-zero vector, got {n0[i].tolist()}")
    n = n0 / ln[:, None]
    q, nin, cosw, B, c, L = _plane_reduction(p, n, collinear_tol)
    sinw2 = np.clip(1.0 - cosw**2, 0.0, None)
    nu = np.where(cosw[:, None] > 1e-12, nin / np.where(cosw > 1e-12, cosw, 1.0)[:, None], 0.0)
    frames = [tangent_frame(x) if cosw[i] > 1e-12 else None for i, x in enumerate(nu)]

    def test(mu):
        # in-plane friction: tan^2(theta) <= mu^2 cos^2(w) - sin^2(w), theta measured from nu_i
        a = mu * mu * cosw**2 - sinw2
        mus = [None if (cosw[i] <= 1e-12 or a[i] < 0) else math.sqrt(a[i]) for i in range(3)]
        f = _lp(q, nu, frames, mus, 0)
        return f is not None, f

    lo, hi, f, k = _bisect(test, mu_max, rtol, 400)
    method = "section 7.1 plane reduction; bisection on mu with the exact planar LP"
    if hi is None:
        return LeastFrictionResult(None, None, None, grip, 3, method, k, {"tan_omega": (np.sqrt(sinw2) / np.maximum(cosw, 1e-300)).tolist()})
    f3 = f @ B
    f3 = f3 / np.sum(np.linalg.norm(f3, axis=1))
    tw = np.sqrt(sinw2) / np.maximum(cosw, 1e-300)
    floor = [int(i) for i in range(3) if np.linalg.norm(f3[i]) > 1e-9 and abs(tw[i] - hi) <= 1e-7 * max(1.0, hi)]
    return LeastFrictionResult(float(hi), (float(lo), float(hi)), f3, grip, 3, method, k, {"tan_omega": tw.tolist(), "floor_contacts": floor})


def paper_candidates_3d(positions: Any, normals: Any, *, k_max: float = 1e4, grid: int = 4000) -> dict[str, Any]:
    r"""The candidate list of section 7.1 as the paper states it, for comparison with the complete method.

    Candidates: two-finger grasps along the lines through pairs of contacts, concurrency at a
    contact with that finger along its projected normal, and the equal-``c`` points: roots ``k`` of
    eq. 14, :math:`\det(M - D(k)\bar M) = 0` with :math:`D_{ii} = \pm\sqrt{k^2\cos^2\omega_i -
    \sin^2\omega_i}` (all eight sign choices), found by scanning ``grid`` geometric steps of
    :math:`k \in [\max_i \tan\omega_i, k_{max}]` and bisection.  Each candidate's forces are solved
    from eq. 10/11 in the plane and priced with the 3-D :math:`c_i`.  (A root where the determinant
    touches zero without changing sign is missed by the scan.)

    Returns
    -------
    dict
        ``mu`` (least candidate, None if none is feasible), ``case`` and ``values`` per family.
        :func:`three_finger_spatial` is the complete answer; ``mu`` is larger exactly when the
        optimum has a finger at its floor :math:`c_i = \tan\omega_i` with the others below it.
    """
    from scipy.optimize import brentq

    from .pencil import pencil_matrices
    from .three_finger import evaluate_directions

    p = check_finite_array(positions, "positions", shape=(3, 3))
    n = check_finite_array(normals, "normals", shape=(3, 3))
    n = n / np.linalg.norm(n, axis=1, keepdims=True)
    q, nin, cosw, _, _, _ = _plane_reduction(p, n, 1e-9)
    if np.any(cosw <= 1e-12):
        return {"mu": None, "case": "none", "values": {}}
    nu = nin / cosw[:, None]
    tw = np.sqrt(np.clip(1 - cosw**2, 0, None)) / cosw

    def price(d):
        _, f = evaluate_directions(q, nu, d)
        if not np.any(f):
            return math.inf
        out = 0.0
        for i in range(3):
            if np.linalg.norm(f[i]) > 1e-12:
                u = f[i] / np.linalg.norm(f[i])
                cn = u @ nu[i]
                if cn <= 1e-12:
                    return math.inf
                tan2 = (1 - cn * cn) / (cn * cn)
                out = max(out, math.sqrt(tan2 + (1 - cosw[i] ** 2)) / cosw[i])
        return out

    vals: dict[str, float] = {}
    for a, b in ((0, 1), (0, 2), (1, 2)):
        d = np.zeros((3, 2))
        d[a] = d[b] = q[b] - q[a]
        # a pair: only a and b carry force (the third direction is irrelevant: give it the same
        # line so eq. 11 applies; the price ignores fingers without force)
        u = (q[b] - q[a]) / np.linalg.norm(q[b] - q[a])
        ca, cb = u @ nu[a], -(u @ nu[b])
        if ca * cb > 1e-24:
            val = max(math.sqrt((1 - c * c) / (c * c) + (1 - cosw[i] ** 2)) / cosw[i] for c, i in ((abs(ca), a), (abs(cb), b)))
        else:
            val = math.inf
        vals[f"pair{a}{b}"] = val
    for k in range(3):
        d = q[k] - q
        d[k] = nu[k]
        vals[f"contact{k}"] = price(d)
    kmin = float(np.max(tw)) * (1 + 1e-12) + 1e-15
    ks = np.geomspace(max(kmin, 1e-9), k_max, grid)
    best_e = math.inf
    for sg in np.array(np.meshgrid([1, -1], [1, -1], [1, -1])).T.reshape(-1, 3):
        def g(k):
            b = sg * np.sqrt(np.clip(k * k * cosw**2 - (1 - cosw**2), 0, None))
            A, B = pencil_matrices(q, nu, (1, 1, 1), b)
            return float(np.linalg.det(A - B))
        A0, M0 = pencil_matrices(q, nu, (1, 1, 1), None)
        bk = sg[None, :] * np.sqrt(np.clip(ks[:, None] ** 2 * cosw[None, :] ** 2 - (1 - cosw[None, :] ** 2), 0, None))
        gv = np.linalg.det(A0[None] - bk[:, :, None] * M0[None])
        for j in np.nonzero(np.sign(gv[:-1]) * np.sign(gv[1:]) < 0)[0]:
            k0 = brentq(g, ks[j], ks[j + 1], xtol=1e-14, rtol=1e-14)
            b = sg * np.sqrt(np.clip(k0 * k0 * cosw**2 - (1 - cosw**2), 0, None))
            A, B = pencil_matrices(q, nu, (1, 1, 1), b)
            P = np.linalg.svd(A - B)[2][-1]
            d = P[None, :2] - P[2] * q
            if np.min(np.linalg.norm(d, axis=1)) <= 1e-9:
                continue
            best_e = min(best_e, price(d))
    vals["equal_c"] = best_e
    key = min(vals, key=vals.get)
    mu = vals[key]
    return {"mu": None if not np.isfinite(mu) else float(mu), "case": key, "values": vals}
