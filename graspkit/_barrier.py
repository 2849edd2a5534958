r"""Log-barrier Newton methods for the margin problems of paper 003 at fixed contacts.

Both solve :math:`\max t` subject to :math:`c_j^T u - t \ge \|B_j^T u\|` for every margin term *j*
(i.e. :math:`t \le \min_i \zeta_i(u)`), with ``u`` either on the unit sphere (the non-convex problem of
Theorem 3 / eq. 40 at rho = 0) or in the unit ball (a convex relaxation that is exact whenever the
optimum is >= 0).  The cone constraints enter through the standard second-order-cone barrier
:math:`\log(a^2 - \|y\|^2)`, so the non-smooth apex of a cone (a contact with zero tangential movement,
common at the optimum) is handled without special cases.  The barrier weight ``tau`` is driven from
``tau0`` to ``tau_min`` (relative to the problem's scale) by factors of ``tau_factor``; each stage is
solved by (Riemannian, on the sphere) Newton steps with a backtracking line search.

These are internal: :func:`graspkit.closure.force_closure` decides where to start them and how to
certify the result.
"""

from __future__ import annotations

import numpy as np

from ._wrench_sets import WrenchTerms

__all__ = ["maximize_on_sphere", "maximize_in_ball"]


class _Problem:
    """Constant data of one barrier problem, precomputed once: term rows g_j = (c_j, -1) and the
    constant Hessians of the barrier arguments s_j(z) (quadratic in z = (u, t))."""

    def __init__(self, terms: WrenchTerms, ball: bool) -> None:
        J, w = terms.c.shape
        self.w = w
        self.ball = ball
        self.c = terms.c
        self.B = terms.B
        self.soc = np.linalg.norm(terms.B, axis=(1, 2)) > 0
        self.g = np.concatenate([terms.c, -np.ones((J, 1))], axis=1)  # (J, n)
        self.Bt = np.concatenate([terms.B, np.zeros((J, 1, 3))], axis=1)  # (J, n, 3)
        hs = 2 * np.einsum("jn,jm->jnm", self.g, self.g) - 2 * np.einsum("jnk,jmk->jnm", self.Bt, self.Bt)
        self.hess_s = np.where(self.soc[:, None, None], hs, 0.0)

    def parts(self, u: np.ndarray, t: float):
        a = self.c @ u - t
        y = u @ self.B
        s = np.where(self.soc, a * a - (y * y).sum(axis=1), a)
        return a, y, s

    def feasible(self, u: np.ndarray, t: float) -> bool:
        return self.objective(u, t, 1.0) is not None

    def objective(self, u: np.ndarray, t: float, tau: float) -> float | None:
        """Barrier objective, or None outside its domain."""
        a, _, s = self.parts(u, t)
        if a.min() <= 0 or s.min() <= 0:
            return None
        val = t + tau * float(np.log(s).sum())
        if self.ball:
            q = 1.0 - float(u @ u)
            if q <= 0:
                return None
            val += tau * np.log(q)
        return val

    def derivatives(self, u: np.ndarray, t: float, tau: float):
        """Gradient (n,) and Hessian (n, n) of the barrier objective in z = (u, t)."""
        w = self.w
        a, y, s = self.parts(u, t)
        By = (self.Bt @ y[:, :, None])[:, :, 0]
        grad_s = np.where(self.soc[:, None], 2 * a[:, None] * self.g - 2 * By, self.g)
        dphi = grad_s / s[:, None]
        grad = tau * dphi.sum(axis=0)
        grad[w] += 1.0
        hess = tau * (np.tensordot(1.0 / s, self.hess_s, axes=1) - dphi.T @ dphi)
        if self.ball:
            q = 1.0 - u @ u
            gb = np.zeros(w + 1)
            gb[:w] = -2 * u / q
            hb = np.zeros((w + 1, w + 1))
            hb[:w, :w] = -2 * np.eye(w) / q
            hb -= np.outer(gb, gb)
            grad += tau * gb
            hess += tau * hb
        return grad, hess


def _tangent_basis(u: np.ndarray) -> np.ndarray:
    """Orthonormal basis of the complement of unit ``u``: shape (w, w-1)."""
    w = u.shape[0]
    k = int(np.argmax(np.abs(u)))
    v = u.copy()
    v[k] += np.copysign(1.0, u[k])  # Householder vector mapping u to -+e_k
    H = np.eye(w) - np.outer(v, v) * (2.0 / (v @ v))
    return H[:, _others(w, k)]


_OTHERS: dict[tuple[int, int], np.ndarray] = {}


def _others(w: int, k: int) -> np.ndarray:
    """The indices 0..w-1 except k (the columns kept by :func:`_tangent_basis`), cached."""
    hit = _OTHERS.get((w, k))
    if hit is None:
        hit = _OTHERS[(w, k)] = np.delete(np.arange(w), k)
    return hit


def _newton_stage(pb: _Problem, u, t, tau, sphere, max_iter=60, tol=1e-15):
    w = u.shape[0]
    f0 = None  # the objective at (u, t): carried over from the accepted trial point
    for _ in range(max_iter):
        grad, hess = pb.derivatives(u, t, tau)
        if sphere:
            Q = _tangent_basis(u)
            Z = np.zeros((w + 1, w))
            Z[:w, : w - 1] = Q
            Z[w, w - 1] = 1.0
            lam = float(u @ grad[:w])
            H = Z.T @ hess @ Z
            H[: w - 1, : w - 1] -= lam * np.eye(w - 1)
            g = Z.T @ grad
        else:
            H, g = hess, grad
        evals, evecs = np.linalg.eigh(0.5 * (H + H.T))
        shift = max(0.0, evals.max() + 1e-12 * max(1.0, abs(evals).max()))
        # Newton direction for maximisation: solve (-H + shift) d = g
        d = evecs @ ((evecs.T @ g) / (shift - evals))
        decrement = float(g @ d)
        if decrement <= tol * max(1.0, tau):
            break
        if f0 is None:
            f0 = pb.objective(u, t, tau)
        step = 1.0
        while step > 1e-20:
            if sphere:
                du = Z[:w] @ (step * d)
                un = u + du
                un /= np.linalg.norm(un)
                tn = t + step * d[-1]
            else:
                un = u + step * d[:w]
                tn = t + step * d[w]
            fn = pb.objective(un, tn, tau)
            if fn is not None:
                if fn >= f0 + 0.25 * step * decrement or (step < 1e-12 and fn >= f0):
                    break
            step *= 0.5
        else:
            break
        if step <= 1e-20:
            break
        u, t, f0 = un, tn, fn
    return u, t


def _solve(terms: WrenchTerms, u0: np.ndarray, sphere: bool, ball: bool, tau0: float, tau_min: float, tau_factor: float):
    pb = _Problem(terms, ball)
    S = terms.scale
    u = np.asarray(u0, dtype=float).copy()
    if sphere:
        u /= np.linalg.norm(u)
    J = len(terms.c)
    tau = tau0 * S
    t = float(terms.h(u)) - (J + 1) * tau
    while not pb.feasible(u, t):  # pragma: no cover - defensive
        t -= S
    while True:
        u, t = _newton_stage(pb, u, t, tau, sphere)
        if tau <= tau_min * S:
            break
        tau /= tau_factor
    return u


def maximize_on_sphere(
    terms: WrenchTerms,
    u0: np.ndarray,
    *,
    tau0: float = 1e-2,
    tau_min: float = 1e-13,
    tau_factor: float = 100.0,
) -> tuple[np.ndarray, float]:
    """Local maximum of ``h(u) = min_i zeta_i(u)`` on the unit sphere near ``u0``: ``(u, h(u))``."""
    u = _solve(terms, u0, True, False, tau0, tau_min, tau_factor)
    return u, float(terms.h(u))


def maximize_in_ball(
    terms: WrenchTerms,
    u0: np.ndarray | None = None,
    *,
    tau0: float = 1e-2,
    tau_min: float = 1e-13,
    tau_factor: float = 100.0,
) -> tuple[np.ndarray, float]:
    """Global maximum of the concave ``h`` over the unit ball (convex): ``(u, h(u))``.

    The maximum is >= 0 (at u = 0); when it is > 0 it is attained on the sphere and equals zeta*.
    """
    w = terms.c.shape[1]
    u = np.zeros(w) if u0 is None else 0.5 * np.asarray(u0, dtype=float) / max(1.0, np.linalg.norm(u0))
    u = _solve(terms, u, False, True, tau0, tau_min, tau_factor)
    return u, float(terms.h(u))
