r"""Log-barrier Newton methods for the margin problems of paper 003 at fixed contacts.

Both solve :math:`\max t` subject to :math:`c_j^T u - t \ge \|B_j^T u\|` for every margin term *j*
(i.e. :math:`t \le \min_i \zeta_i(u)`), with ``u`` either on the unit sphere (the non-convex problem of
Theorem 3 / eq. 40 at rho = 0) or in the unit ball (a convex relaxation that is exact whenever the
optimum is >= 0).  The cone constraints enter through the standard second-order-cone barrier
:math:`\log(a^2 - \|y\|^2)`, so the non-smooth apex of a cone (a contact with zero tangential movement,
common at the optimum) is handled without special cases.  The barrier weight ``tau`` is driven from
``tau0`` to ``tau_min`` (relative to the problem's scale) by factors of ``tau_factor``; each stage is
solved by (Riemannian, on the sphere) Newton steps with a backtracking line search.

Two ways to follow the path (``follow``):

* ``"strict"`` (the default): every stage is centred to a Newton decrement of ``1e-15 max(1, tau)``,
  each starting from the previous stage's centre.
* ``"predict"`` (what :func:`graspkit.closure.force_closure` polishes with): the first stages, while
  ``tau > PREDICT_BELOW`` times the scale (1e-2 and 1e-4 at the default weights), exactly as
  ``"strict"``: they decide which local maximum the path reaches (centring the first of them loosely
  was seen to end at a lower one).  From then on a stage starts from the tangent predictor of the
  central path :math:`z(\tau') \approx z(\tau) + (\tau' - \tau)\, dz/d\tau`, with
  :math:`dz/d\tau = H^{-1} e_t / \tau` (differentiating the centring condition
  :math:`e_t + \tau\nabla\Phi = 0`; *H* the Riemannian Hessian of the barrier objective at the
  centre, already factored by the stage's last Newton iteration), halved until it stays inside the
  barrier's domain; these stages are centred loosely (decrement :math:`\le 10^{-3}\tau`), only the
  last one strictly.  The standard predictor-corrector practice of path following: the last stage's
  centre, the returned point, is the strict path's to rounding (h to about 1e-14 of the scale, the
  motion to about 1e-9 where the maximum is flat), in about two thirds of its Newton iterations.
  Its Newton systems are solved by Cholesky factorisations where that gives the same step
  (:func:`_factor`), about a third of the cost of the eigen decomposition.

Every iteration is a few matrix products on the stacked terms (:class:`_Problem`) and a rank-2
update for the tangent basis (:func:`_newton_system`), so the ``"strict"`` path is the original
method step for step, to rounding.

These are internal: :func:`graspkit.closure.force_closure` decides where to start them and how to
certify the result.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg.lapack import dpotrf, dpotrs

from ._wrench_sets import WrenchTerms

__all__ = ["maximize_on_sphere", "maximize_in_ball"]

#: Decrement tolerance of the last stage, relative to max(1, tau): centred to rounding.
STRICT_DECREMENT = 1e-15
#: Decrement tolerance of an intermediate stage of the ``"predict"`` path, relative to tau.
LOOSE_DECREMENT = 1e-3
#: The ``"predict"`` path centres strictly while tau > PREDICT_BELOW (relative to the scale; with the
#: default weights the stages 1e-2 and 1e-4): the early stages decide which local maximum the path
#: reaches, and a loosely centred first stage was seen to reach a different one.
PREDICT_BELOW = 1e-5


class _Problem:
    """Constant data of one barrier problem, precomputed once: term rows g_j = (c_j, -1), the c_j and B_j
    side by side (one product gives every ``c_j^T u`` and ``B_j^T u``), the B_j zero-padded to the
    n = w + 1 coordinates z = (u, t), and the constant Hessians of the barrier arguments s_j(z)
    (quadratic in z), flattened: every evaluation is a few matrix products on the stacked terms."""

    def __init__(self, terms: WrenchTerms, ball: bool) -> None:
        J, w = terms.c.shape
        n = w + 1
        self.w, self.n, self.J = w, n, J
        self.ball = ball
        self.c = terms.c
        soc = np.linalg.norm(terms.B, axis=(1, 2)) > 0
        self.soc = soc.astype(float)  # 1 for a cone term, 0 for a linear (frictionless) one
        self.lin = 1.0 - self.soc
        self.soc2 = 2.0 * self.soc
        self.ones = np.ones(J)
        self.sum3 = np.kron(np.eye(J), np.ones((3, 1)))  # (3J, J): (y * y) @ sum3 = |y_j|^2
        self.g = np.concatenate([terms.c, -np.ones((J, 1))], axis=1)  # (J, n)
        # [c_1 .. c_J | B_1 .. B_J]: u @ CB = (c_j^T u)_j followed by the y_j = B_j^T u, row by row
        self.CB = np.concatenate([terms.c.T, terms.B.transpose(1, 0, 2).reshape(w, 3 * J)], axis=1)
        Bt = np.concatenate([terms.B, np.zeros((J, 1, 3))], axis=1)  # (J, n, 3)
        # block-diagonal: y_flat @ BY = ((B_j y_j, 0))_j flattened, (3J, J n)
        BY = np.zeros((J, 3, J, n))
        BY[np.arange(J), :, np.arange(J), :] = Bt.transpose(0, 2, 1)
        self.BY = BY.reshape(3 * J, J * n)
        hs = 2 * np.einsum("jn,jm->jnm", self.g, self.g) - 2 * np.einsum("jnk,jmk->jnm", Bt, Bt)
        self.hess_s = (hs * self.soc[:, None, None]).reshape(J, n * n)

    def parts(self, u: np.ndarray, t: float):
        """``a_j = c_j^T u - t``, ``y_j = B_j^T u`` (flat, 3J) and the barrier arguments ``s_j``
        (``a_j^2 - |y_j|^2`` for a cone term, ``a_j`` for a linear one; ``|y_j|^2`` from ``y_j``, not as a
        quadratic form in ``u``: near the cone's boundary at small ``tau`` that keeps ``s_j`` accurate)."""
        J = self.J
        r = u @ self.CB
        a = r[:J] - t
        y = r[J:]
        s = a * (a * self.soc + self.lin) - (y * y) @ self.sum3
        return a, y, s

    def evaluate(self, u: np.ndarray, t: float, tau: float):
        """``(objective, parts)``, objective None outside the barrier's domain."""
        p = self.parts(u, t)
        a, _, s = p
        if min(a.tolist()) <= 0:
            return None, p
        try:
            logs = math.fsum(map(math.log, s.tolist()))
        except ValueError:  # some s_j <= 0
            return None, p
        val = t + tau * logs
        if self.ball:
            q = 1.0 - float(u @ u)
            if q <= 0:
                return None, p
            val += tau * math.log(q)
        return val, p

    def feasible(self, u: np.ndarray, t: float) -> bool:
        return self.evaluate(u, t, 1.0)[0] is not None

    def derivatives(self, u: np.ndarray, t: float, tau: float, parts=None):
        """Gradient (n,) and Hessian (n, n) of the barrier objective in z = (u, t)."""
        a, y, s = self.parts(u, t) if parts is None else parts
        n = self.n
        r = 1.0 / s
        By = (y @ self.BY).reshape(self.J, n)
        dphi = self.g * ((a * self.soc2 + self.lin) * r)[:, None] - By * (r + r)[:, None]
        grad = tau * (self.ones @ dphi)
        grad[self.w] += 1.0
        hess = tau * ((r @ self.hess_s).reshape(n, n) - dphi.T @ dphi)
        if self.ball:
            w = self.w
            q = 1.0 - float(u @ u)
            gb = np.zeros(n)
            gb[:w] = -2 * u / q
            hess[:w, :w] -= (2 * tau / q) * np.eye(w)
            hess -= tau * np.outer(gb, gb)
            grad += tau * gb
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


_KEPT: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}


def _kept(n: int, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Indices 0..n-1 except k, and the flat indices of the (n-1, n-1) block they keep of an (n, n)
    matrix; cached."""
    hit = _KEPT.get((n, k))
    if hit is None:
        keep = np.delete(np.arange(n), k)
        hit = _KEPT[(n, k)] = (keep, (keep[:, None] * n + keep[None, :]).ravel())
    return hit


class _Step:
    """The Newton system of a stage's last iterate: the Householder reflection (``v``, ``beta``) and
    the kept coordinates of the tangent basis (None in the ball), and the factored negated reduced
    Hessian (``solve``); the predictor of the next stage reuses it."""

    __slots__ = ("v", "beta", "keep", "chol", "evals", "evecs", "shift")

    def __init__(self, v, beta, keep, chol, evals, evecs, shift):
        self.v, self.beta, self.keep = v, beta, keep
        self.chol, self.evals, self.evecs, self.shift = chol, evals, evecs, shift

    def solve(self, g: np.ndarray) -> np.ndarray:
        """``(-H + shift)^{-1} g``."""
        if self.chol is not None:
            return dpotrs(self.chol, g)[0]
        return self.evecs @ ((g @ self.evecs) / (self.shift - self.evals))

    def ambient(self, d: np.ndarray) -> np.ndarray:
        """A reduced direction ``d`` in the coordinates z = (u, t): ``(Z d)`` with Z the tangent basis
        (the Householder reflection's columns except k, and e_t)."""
        if self.v is None:
            return d
        full = np.zeros(len(self.v))
        full[self.keep] = d
        return full - (self.beta * float(self.v @ full)) * self.v


def _factor(H: np.ndarray, fast: bool):
    """``(chol, evals, evecs, shift)`` of the Newton system ``(-H + shift) d = g``.

    The shift is ``max(0, lambda_max(H) + 1e-12 max(1, |lambda|_max))`` (from the eigenvalues: a
    regularisation where H is not safely negative definite).  ``fast``: when the Cholesky factorisation
    of ``-H - delta I``, ``delta = 1e-12 max(1, ||H||_F)`` exists, every eigenvalue of ``-H`` exceeds
    ``delta`` (which bounds the eigenvalue term of the shift), so the shift is 0 and ``-H``'s own
    Cholesky factor solves the system, the same solution as the eigen decomposition's to rounding, at
    a fraction of its cost; otherwise the eigen decomposition."""
    if fast:
        A = -H
        delta = 1e-12 * max(1.0, math.sqrt(float(np.vdot(A, A))))
        w = A.shape[0]
        margin = A.copy()
        margin.flat[:: w + 1] -= delta
        if dpotrf(margin, 0, 0, 1)[1] == 0:
            chol, info = dpotrf(A, 0, 0, 1)
            if info == 0:
                return chol, None, None, 0.0
    evals, evecs = np.linalg.eigh(0.5 * (H + H.T))
    top = float(evals[-1])
    shift = max(0.0, top + 1e-12 * max(1.0, top, -float(evals[0])))
    return None, evals, evecs, shift


def _newton_system(pb: _Problem, u, t, tau, sphere, parts):
    """Reduced gradient and Hessian of the barrier objective at (u, t), and the reflection data.

    On the sphere the tangent basis is the Householder reflection ``P = I - beta v v^T`` (``v = u +-
    e_k``, padded with 0 for t) without its column k: ``Z^T hess Z`` is ``P hess P`` without row and
    column k, formed as the rank-2 update ``hess - beta (v q^T + q v^T)``,
    ``q = hess v - (beta v^T hess v / 2) v``; the Riemannian term ``-lambda I`` (``lambda = u^T grad_u``)
    is subtracted on the tangent diagonal."""
    grad, hess = pb.derivatives(u, t, tau, parts)
    if not sphere:
        return None, None, None, grad, hess
    w, n = pb.w, pb.n
    k = int(abs(u).argmax())
    v = np.zeros(n)
    v[:w] = u
    v[k] += math.copysign(1.0, float(u[k]))
    beta = 2.0 / float(v @ v)
    p = hess @ v
    q = p - (0.5 * beta * float(v @ p)) * v
    M = np.multiply.outer(v, q)
    keep, flat = _kept(n, k)
    H = (hess - beta * (M + M.T)).take(flat).reshape(w, w)
    H.flat[0 : (w - 1) * (w + 1) : w + 1] -= float(u @ grad[:w])  # the first w-1 diagonal entries
    g = (grad - (beta * float(v @ grad)) * v).take(keep)
    return v, beta, keep, g, H


def _move(u, t, du, dt, step, sphere):
    un = u + step * du
    if sphere:
        un /= math.sqrt(float(un @ un))
    return un, t + step * dt


def _newton_stage(pb: _Problem, u, t, tau, sphere, max_iter=60, tol=1e-15, f0=None, parts=None, fast=False):
    """Newton iterations at fixed ``tau`` until the decrement is <= ``tol * max(1, tau)`` (``fast``: the
    Newton systems factored by :func:`_factor`'s Cholesky test).

    Returns ``(u, t, f, parts, step)``: the point, its objective and parts, and the Newton system of
    the last iterate (a :class:`_Step`, None when the stage stopped on a failed line search)."""
    last = None
    for _ in range(max_iter):
        if parts is None:
            f0, parts = pb.evaluate(u, t, tau)
        v, beta, keep, g, H = _newton_system(pb, u, t, tau, sphere, parts)
        last = _Step(v, beta, keep, *_factor(H, fast))
        # Newton direction for maximisation: solve (-H + shift) d = g
        d = last.solve(g)
        decrement = float(g @ d)
        if decrement <= tol * max(1.0, tau):
            break
        if f0 is None:
            f0 = pb.evaluate(u, t, tau)[0]
        dz = last.ambient(d)
        du, dt = dz[:-1], float(dz[-1])
        step = 1.0
        while step > 1e-20:
            un, tn = _move(u, t, du, dt, step, sphere)
            fn, pn = pb.evaluate(un, tn, tau)
            if fn is not None:
                if fn >= f0 + 0.25 * step * decrement or (step < 1e-12 and fn >= f0):
                    break
            step *= 0.5
        else:
            return u, t, f0, parts, None
        u, t, f0, parts = un, tn, fn, pn
    return u, t, f0, parts, last


def _predict(pb: _Problem, u, t, tau_new, tau, sphere, last: _Step):
    """The tangent predictor of the central path from the centre (u, t) at ``tau`` to ``tau_new``,
    halved until inside the domain: ``(u, t, objective at tau_new, parts)``, or the centre itself."""
    e_t = np.zeros(pb.n - 1 if sphere else pb.n)
    e_t[-1] = 1.0  # the last reduced coordinate is t
    dz = last.ambient((1.0 - tau_new / tau) * last.solve(e_t))
    du, dt = dz[:-1], float(dz[-1])
    step = 1.0
    while step > 1e-3:
        un, tn = _move(u, t, du, dt, step, sphere)
        fn, pn = pb.evaluate(un, tn, tau_new)
        if fn is not None:
            return un, tn, fn, pn
        step *= 0.5
    return u, t, None, None


def _solve(terms: WrenchTerms, u0: np.ndarray, sphere: bool, ball: bool, tau0: float, tau_min: float, tau_factor: float,
           follow: str = "strict", predict_below: float | None = None, cholesky: bool | None = None):
    if follow not in ("strict", "predict"):
        raise ValueError(f"follow: must be 'strict' or 'predict', got {follow!r}")
    if predict_below is None:
        predict_below = PREDICT_BELOW
    fast = follow == "predict" if cholesky is None else bool(cholesky)
    pb = _Problem(terms, ball)
    S = terms.scale
    u = np.asarray(u0, dtype=float).copy()
    if sphere:
        u /= math.sqrt(float(u @ u))
    J = len(terms.c)
    tau = tau0 * S
    t = float(terms.h(u)) - (J + 1) * tau
    while not pb.feasible(u, t):  # pragma: no cover - defensive
        t -= S
    f, parts = None, None
    while True:
        predict = follow == "predict" and tau <= predict_below * S
        final = tau <= tau_min * S
        tol = STRICT_DECREMENT if (final or not predict) else LOOSE_DECREMENT * tau / max(1.0, tau)
        u, t, f, parts, last = _newton_stage(pb, u, t, tau, sphere, tol=tol, f0=f, parts=parts, fast=fast)
        if final:
            break
        tau_new = tau / tau_factor
        if follow == "predict" and tau_new <= predict_below * S and last is not None:
            u, t, f, parts = _predict(pb, u, t, tau_new, tau, sphere, last)
        else:
            f, parts = None, None
        tau = tau_new
    return u


def maximize_on_sphere(
    terms: WrenchTerms,
    u0: np.ndarray,
    *,
    tau0: float = 1e-2,
    tau_min: float = 1e-13,
    tau_factor: float = 100.0,
    follow: str = "strict",
) -> tuple[np.ndarray, float]:
    """Local maximum of ``h(u) = min_i zeta_i(u)`` on the unit sphere near ``u0``: ``(u, h(u))``.

    ``follow``: ``"strict"`` or ``"predict"`` (see the module docstring)."""
    u = _solve(terms, u0, True, False, tau0, tau_min, tau_factor, follow)
    return u, float(terms.h(u))


def maximize_in_ball(
    terms: WrenchTerms,
    u0: np.ndarray | None = None,
    *,
    tau0: float = 1e-2,
    tau_min: float = 1e-13,
    tau_factor: float = 100.0,
    follow: str = "strict",
    cholesky: bool | None = None,
) -> tuple[np.ndarray, float]:
    """Global maximum of the concave ``h`` over the unit ball (convex): ``(u, h(u))``.

    The maximum is >= 0 (at u = 0); when it is > 0 it is attained on the sphere and equals zeta*.
    ``follow`` as for :func:`maximize_on_sphere`; ``cholesky`` (default: with ``"predict"``) solves the
    Newton systems by :func:`_factor`'s Cholesky test (the same steps to rounding).
    """
    w = terms.c.shape[1]
    u = np.zeros(w) if u0 is None else 0.5 * np.asarray(u0, dtype=float) / max(1.0, np.linalg.norm(u0))
    u = _solve(terms, u, False, True, tau0, tau_min, tau_factor, follow, cholesky=cholesky)
    return u, float(terms.h(u))
