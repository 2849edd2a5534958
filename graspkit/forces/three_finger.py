r"""Least-friction equilibrium forces for three planar point contacts (paper 002, sections 4-7.2).

Given three contacts :math:`p_i` with unit inward normals :math:`n_i`, find finger forces
:math:`f_i` in equilibrium (:math:`\sum f_i = 0`, :math:`\sum p_i \times f_i = 0`, not all zero) that
need the least Coulomb friction coefficient

.. math:: \mu^* = \min_f \max_{i:\,f_i \ne 0} \frac{|f_i^T t_i|}{\beta_i\, f_i^T n_i},

where :math:`\beta_i = 1` (equal friction, section 5) or the per-contact coefficients of section 7.2
(then :math:`\mu^*` is the least common factor :math:`k` of eq. 15 and the grasp holds iff
:math:`k \le 1`).

The Procedure of section 6: by Theorems 4.2 and 4.3 an optimum is

* case (a): concurrent at a contact :math:`p_k` (with :math:`f_k \parallel n_k`), or a two-finger grasp
  with forces along the line through two contacts (this covers collinear contacts);
* case (b): a point (or a direction, for parallel forces) where the three friction angles are equal,
  an eigenvector :math:`P` of :math:`(M - \mu \bar M)P = 0` (eq. 8) for one of the four sign patterns:
  last coordinate non-zero gives the concurrency point, zero the common direction.

Each candidate's forces are found from eq. 10 (concurrent) or eq. 11 (parallel) and kept when the
coefficients :math:`\varepsilon_i` are non-negative and the forces are not all zero; the friction it
needs is computed from the forces themselves.  The least is :math:`\mu^*`.

Singular pencils (Proposition 5.3, appendix A) are detected with :func:`graspkit.forces.pencil.is_singular`
and handled with the polynomial null vector :math:`P(\mu) = [p_1(\mu), p_2(\mu), d(\mu)]`: the only
eigenvalues that can be optimal are :math:`\mu = 0` and the real roots of :math:`d` (section 5).
Corrections to the text, checked in ``tests/test_forces_paper.py``:

* The first two coordinates of a parallel eigenvector :math:`[x, y, 0]` *are* the force direction
  (from :math:`p^T(\mu n_i + t_i) = 0` in section 5); Theorem 5.1's :math:`F_i = [-y, x]` is the
  perpendicular, which needs infinite friction.
* Collinear contacts do not make every eigenvector a force along the line: in the singular case 2 of
  appendix A (collinear contacts, parallel normals) the null vector :math:`[\mu, -1, 0]` gives parallel
  forces at any angle, and :math:`\mu = 0` is feasible (a three-point bend, forces 1:2:1).  The
  text's "no new mu's need be considered" for collinear contacts would miss it; graspkit treats
  collinear singular pencils like the others.
* Eq. 10 also admits the all-zero force (a finger whose line of action is tangent has
  :math:`F_i = 0`, and an eigen-point at a contact makes that contact's :math:`F_i = 0`); such
  solutions are rejected, and an eigen-point at a contact is left to the case-(a) candidate.
* Appendix A, case 2: the transformed pencil has the 1 x 1 block ``[1]``, an :math:`N_1` (eigenvalue
  at infinity), not ":math:`N_0`"; the form is :math:`R_1 \oplus L_1 \oplus L_0^T` as Theorem A.2
  lists.  The printed rows there need tangents :math:`t_i = -R_{90} n_i`.
* Appendix A, case 3: with tangents "parallel to the segment from :math:`p_i` to [1, 0]" the
  claimed null vector :math:`[\lambda^2-1, 2\lambda, \lambda^2+1]` holds only when the three points
  lie on one side of the diameter; with consistently oriented tangents :math:`t_i = R_{90} n_i` it
  holds for any three points of the circle.  Its equal-angle points are never equilibria with the
  stated inward normals (no grasp exists at any friction).
* Appendix A, case 4 (which the theorem "could not rule out") does occur: the construction given
  has the form :math:`L_1 \oplus L_1^T`; it admits no grasp at any friction.

References
----------
J. Demmel, G. Lafferriere, "Optimal Three Finger Grasps", NYU Robotics Report 170, 1989.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg

from .._checks import check_finite_array, check_positive
from ..errors import SpecError
from .pencil import SIGN_PATTERNS, SINGULAR_RTOL, is_singular, pencil_matrices, polynomial_null_vector

__all__ = ["ThreeFingerResult", "Candidate", "three_finger_forces", "evaluate_directions", "CASES"]

#: The values of :attr:`ThreeFingerResult.case`.
CASES = ("pair", "contact", "concurrent", "parallel", "none")

_ORDER = {c: i for i, c in enumerate(CASES)}


@dataclass(frozen=True)
class Candidate:
    """One candidate force set of the Procedure (section 6, steps 2-3).

    Attributes
    ----------
    case : str
        ``"pair"``, ``"contact"``, ``"concurrent"`` or ``"parallel"``.
    mu : float
        The friction it needs (``inf`` when infeasible).
    forces : ndarray, shape (3, 2)
        Equilibrium forces, ``sum ||f_i|| = 1`` (zeros when infeasible).
    point, direction : ndarray, shape (2,) or None
    detail : dict
        ``pattern``/``eigenvalue``/``singular`` for case (b), ``contacts`` for case (a).
    """

    case: str
    mu: float
    forces: np.ndarray
    point: np.ndarray | None
    direction: np.ndarray | None
    detail: dict = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {
            "case": self.case,
            "mu": None if not np.isfinite(self.mu) else float(self.mu),
            "forces": self.forces.tolist(),
            "point": None if self.point is None else self.point.tolist(),
            "direction": None if self.direction is None else self.direction.tolist(),
            "detail": dict(self.detail),
        }


@dataclass(frozen=True)
class ThreeFingerResult:
    r"""Least-friction equilibrium forces of three planar contacts.

    Attributes
    ----------
    mu_star : float or None
        The least friction coefficient (with ``weights``: the least common factor k of eq. 15);
        None when no equilibrium exists at any finite friction.
    forces : ndarray, shape (3, 2) or None
        Optimal forces per contact, normalised so that :math:`\sum_i \|f_i\| = 1`.
    grip : float
        The grip strength the user chose; :attr:`grip_forces` = ``grip * forces``.
    point : ndarray, shape (2,) or None
        The concurrency point of the lines of action (None for parallel forces or no grasp).
    direction : ndarray, shape (2,) or None
        The unit common direction of parallel forces (or of a two-finger grasp's line).
    case : str
        Which candidate gave the optimum: ``"pair"`` (two-finger grasp along the line through two
        contacts, case (a)), ``"contact"`` (concurrent at a contact, case (a)), ``"concurrent"`` /
        ``"parallel"`` (equal friction angles, case (b), eq. 8), or ``"none"``.
    active : tuple of int
        Contacts that carry force.
    weights : ndarray, shape (3,) or None
        Per-contact friction coefficients beta_i (section 7.2), or None.
    holds : bool or None
        With ``weights``: whether the grasp holds (k <= 1 within ``holds_rtol``); else None.
    singular_patterns : tuple of int
        Sign patterns (indices into :data:`graspkit.forces.pencil.SIGN_PATTERNS`) whose pencil is singular.
    candidates : tuple of Candidate
        Every candidate considered (feasible or not).
    """

    mu_star: float | None
    forces: np.ndarray | None
    grip: float
    point: np.ndarray | None
    direction: np.ndarray | None
    case: str
    active: tuple[int, ...]
    weights: np.ndarray | None
    holds: bool | None
    singular_patterns: tuple[int, ...]
    candidates: tuple[Candidate, ...] = field(repr=False)
    detail: dict = field(default_factory=dict)

    @property
    def exists(self) -> bool:
        """Whether an equilibrium grasp exists at some finite friction."""
        return self.mu_star is not None

    @property
    def grip_forces(self) -> np.ndarray | None:
        """Forces scaled to the grip strength: ``grip * forces`` (sum of magnitudes = grip)."""
        return None if self.forces is None else self.grip * self.forces

    def to_dict(self) -> dict[str, Any]:
        return {
            "mu_star": self.mu_star,
            "exists": self.exists,
            "case": self.case,
            "forces": None if self.forces is None else self.forces.tolist(),
            "grip": self.grip,
            "grip_forces": None if self.forces is None else self.grip_forces.tolist(),
            "point": None if self.point is None else self.point.tolist(),
            "direction": None if self.direction is None else self.direction.tolist(),
            "active": list(self.active),
            "weights": None if self.weights is None else self.weights.tolist(),
            "holds": self.holds,
            "singular_patterns": list(self.singular_patterns),
            "detail": dict(self.detail),
            "method": "Demmel & Lafferriere 1989, section 6 Procedure (eqs. 8, 10, 11, 15)",
        }


# ------------------------------------------------------------------------------ force evaluation


def _cross2(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def evaluate_directions(
    positions: np.ndarray,
    normals: np.ndarray,
    directions: np.ndarray,
    weights: np.ndarray | None = None,
    *,
    feas_tol: float = 1e-9,
    tangent_tol: float = 1e-12,
) -> tuple[np.ndarray, np.ndarray]:
    r"""Equilibrium coefficients for given lines of action (eqs. 10 and 11), vectorised.

    Parameters
    ----------
    positions, normals : ndarray, shape (..., 3, 2)
    directions : ndarray, shape (..., 3, 2)
        A direction per contact (its sign is ignored: the force pushes inward, section 4).
        All three lines must be concurrent or parallel; a zero direction is a finger without force.
    weights : ndarray, shape (..., 3), optional
    feas_tol : float
        Tolerance on negative coefficients and on the equilibrium residual, relative to the
        (normalised) forces.
    tangent_tol : float
        A force whose unit direction has a normal component ``<= tangent_tol`` is tangent: it
        needs infinite friction (this keeps rounding from turning a tangent force into a finite
        friction of order 1e15).

    Returns
    -------
    mu : ndarray, shape (...)
        The friction the equilibrium needs, ``inf`` where none exists with non-negative
        coefficients and not all forces zero.
    forces : ndarray, shape (..., 3, 2)
        The forces, normalised to ``sum ||f_i|| = 1`` (zero where infeasible).

    Notes
    -----
    The wrench matrix ``W`` (columns ``[d_i; p_i x d_i]``) of three concurrent or parallel lines has
    rank <= 2; its null vector is the cross product of two of its rows (the largest of the three is
    used).  For concurrent lines this is eq. 10's :math:`\varepsilon_i \propto d_j \times d_k`; for
    parallel lines it solves eq. 11.  A rank below 2 (e.g. two coincident lines) is left to the
    two-finger candidates and reported infeasible here.
    """
    p = np.asarray(positions, dtype=float)
    n = np.asarray(normals, dtype=float)
    d = np.asarray(directions, dtype=float)
    nd = np.einsum("...ij,...ij->...i", d, n)
    sgn = np.where(nd >= 0, 1.0, -1.0)
    d = d * sgn[..., None]
    norm = np.linalg.norm(d, axis=-1)
    du = d / np.where(norm > 0, norm, 1.0)[..., None]
    W = np.stack([du[..., 0], du[..., 1], _cross2(p, du)], axis=-2)  # (..., 3 rows, 3 contacts)
    r0, r1, r2 = W[..., 0, :], W[..., 1, :], W[..., 2, :]
    cands = np.stack([np.cross(r0, r1), np.cross(r0, r2), np.cross(r1, r2)], axis=-2)
    cn = np.linalg.norm(cands, axis=-1)
    best = np.argmax(cn, axis=-1)
    eps = np.take_along_axis(cands, best[..., None, None], axis=-2)[..., 0, :]
    big = np.take_along_axis(cn, best[..., None], axis=-1)[..., 0]
    scale = np.maximum(np.linalg.norm(W, axis=(-2, -1)) ** 2, 1e-300)
    ok = big > 1e-12 * scale
    eps = eps / np.where(ok, big, 1.0)[..., None]
    # orient: the largest |eps| positive
    imax = np.argmax(np.abs(eps), axis=-1)
    s = np.sign(np.take_along_axis(eps, imax[..., None], axis=-1))
    eps = eps * np.where(s == 0, 1.0, s)
    ok &= np.all(eps >= -feas_tol, axis=-1)
    eps = np.clip(eps, 0.0, None)
    # fingers carrying force must push inward with finite friction; zero-length directions carry none
    carry = eps > feas_tol
    nd_u = np.einsum("...ij,...ij->...i", du, n)
    zero_dir = norm <= 0
    ok &= ~np.any(carry & zero_dir, axis=-1)
    t = np.stack([-n[..., 1], n[..., 0]], axis=-1)
    td_u = np.einsum("...ij,...ij->...i", du, t)
    w = np.ones(eps.shape) if weights is None else np.broadcast_to(np.asarray(weights, dtype=float), eps.shape)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(carry, np.abs(td_u) / (w * nd_u), 0.0)
    ratio = np.where(carry & (nd_u <= tangent_tol), np.inf, ratio)
    forces = eps[..., None] * du
    total = np.sum(np.linalg.norm(forces, axis=-1), axis=-1)
    ok &= total > 0
    # residual of the equilibrium (the cross-product null vector is exact only for rank-2 W)
    res = np.linalg.norm(np.einsum("...ij,...j->...i", W, eps), axis=-1)
    ok &= res <= 1e-7 * np.maximum(np.sum(np.abs(eps), axis=-1), 1e-300) * np.sqrt(scale)
    mu = np.where(ok, np.max(ratio, axis=-1), np.inf)
    mu = np.where(np.isnan(mu), np.inf, mu)
    forces = np.where(ok[..., None, None], forces / np.where(total > 0, total, 1.0)[..., None, None], 0.0)
    return mu, forces


def _pair_candidates(p: np.ndarray, n: np.ndarray, w: np.ndarray, tangent_tol: float = 1e-12) -> list[Candidate]:
    """Two-finger grasps along the lines through pairs of contacts (case (a), section 5)."""
    out = []
    t = np.stack([-n[:, 1], n[:, 0]], axis=1)
    for a, b in ((0, 1), (0, 2), (1, 2)):
        d = p[b] - p[a]
        L = np.linalg.norm(d)
        u = d / L
        da, db = u @ n[a], -(u @ n[b])
        f = np.zeros((3, 2))
        mu = np.inf
        if da * db > 0 and min(abs(da), abs(db)) > tangent_tol:  # both push inward along the line with opposite senses
            ua = u * np.sign(da)
            mu = max(abs(ua @ t[a]) / (w[a] * abs(da)), abs(ua @ t[b]) / (w[b] * abs(db)))
            f[a], f[b] = 0.5 * ua, -0.5 * ua
        out.append(Candidate("pair", float(mu), f, None, u if np.isfinite(mu) else None, {"contacts": [a, b]}))
    return out


def _contact_candidates(p: np.ndarray, n: np.ndarray, w: np.ndarray, feas_tol: float) -> list[Candidate]:
    """Concurrency at a contact p_k with F_k = n_k (case (a), section 5)."""
    out = []
    for k in range(3):
        d = p[k] - p
        d[k] = n[k]
        mu, f = evaluate_directions(p, n, d, w, feas_tol=feas_tol)
        out.append(Candidate("contact", float(mu), f, p[k].copy(), None, {"contact": k}))
    return out


def _vector_candidate(p, n, w, P, pattern, mu_eig, singular, feas_tol, *, z_rtol=1e-12, coincide_rtol=1e-9):
    """Candidate of case (b) from an eigenvector P = [x, y, z] (Theorem 5.1, corrected)."""
    P = np.asarray(P, dtype=float)
    nrm = np.linalg.norm(P)
    if not np.isfinite(nrm) or nrm == 0:
        return None
    P = P / nrm
    x, z = P[:2], P[2]
    detail = {"pattern": int(pattern), "eigenvalue": float(mu_eig), "singular": bool(singular)}
    if abs(z) > z_rtol:
        d = x[None, :] - z * p  # = z (point - p_i): continuous as z -> 0
        lens = np.linalg.norm(d, axis=1)
        if np.any(lens <= coincide_rtol * max(1.0, np.max(lens))):
            return None  # the eigen-point is a contact: covered by the contact candidates
        mu, f = evaluate_directions(p, n, d, w, feas_tol=feas_tol)
        return Candidate("concurrent", float(mu), f, x / z, None, detail)
    d = np.repeat((x / np.linalg.norm(x))[None, :], 3, axis=0)
    mu, f = evaluate_directions(p, n, d, w, feas_tol=feas_tol)
    return Candidate("parallel", float(mu), f, None, d[0].copy(), detail)


def _null_vector(A: np.ndarray) -> np.ndarray:
    return np.linalg.svd(A)[2][-1]


def _eigen_candidates(p, n, w, feas_tol, singular_rtol, imag_tol):
    cands: list[Candidate] = []
    singular: list[int] = []
    for k, s in enumerate(SIGN_PATTERNS):
        A, B = pencil_matrices(p, n, s, w)
        if is_singular(A, B, rtol=singular_rtol):
            singular.append(k)
            pnv = polynomial_null_vector(A, B)
            if pnv is None:  # numerically singular yet no null vector: treat as regular
                pass
            else:
                dcoef = pnv.component(2)
                mus = [0.0]
                if np.max(np.abs(dcoef)) > 1e-9:
                    c = np.trim_zeros(dcoef[::-1] * (np.abs(dcoef[::-1]) > 1e-12 * np.max(np.abs(dcoef))), "f")
                    if len(c) > 1:
                        r = np.roots(c)
                        mus += [float(x.real) for x in r if abs(x.imag) <= imag_tol * (1 + abs(x))]
                for mu in mus:
                    P = pnv(mu)
                    if np.linalg.norm(P) < 1e-12:  # a common root: take the null vector at mu directly
                        P = _null_vector(A - mu * B)
                    c = _vector_candidate(p, n, w, P, k, mu, True, feas_tol)
                    if c is not None:
                        cands.append(c)
                continue
        ab = scipy.linalg.eig(A, B, right=False, homogeneous_eigvals=True)
        for a, b in zip(ab[0], ab[1]):
            if abs(b) <= 1e-14 * max(abs(a), 1e-300):
                continue  # infinite eigenvalue: infinite friction
            mu = a / b
            if abs(mu.imag) > imag_tol * (1 + abs(mu.real)):
                continue
            mu = float(mu.real)
            P = _null_vector(A - mu * B)
            c = _vector_candidate(p, n, w, P, k, mu, False, feas_tol)
            if c is not None:
                cands.append(c)
    return cands, tuple(singular)


def _check_inputs(positions: Any, normals: Any, weights: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    p = check_finite_array(positions, "positions", shape=(3, 2))
    n = check_finite_array(normals, "normals", shape=(3, 2))
    ln = np.linalg.norm(n, axis=1)
    for i in range(3):
        if ln[i] <= 1e-12:
            raise SpecError(f"normals[{i}]: must be a non-zero vector, got {n[i].tolist()}")
    n = n / ln[:, None]
    scale = max(float(np.max(np.linalg.norm(p - p.mean(axis=0), axis=1))), 1e-300)
    for i in range(3):
        for j in range(i):
            if np.linalg.norm(p[i] - p[j]) <= 1e-12 * scale or np.all(p[i] == p[j]):
                raise SpecError(f"positions[{i}]: coincides with positions[{j}], got {p[i].tolist()}")
    w = None
    if weights is not None:
        w = check_finite_array(weights, "weights", shape=(3,))
        for i in range(3):
            check_positive(float(w[i]), f"weights[{i}]")
    return p, n, w


def three_finger_forces(
    positions: Any,
    normals: Any,
    *,
    weights: Any = None,
    grip: float = 1.0,
    feas_tol: float = 1e-9,
    singular_rtol: float = SINGULAR_RTOL,
    imag_tol: float = 1e-7,
    holds_rtol: float = 1e-9,
) -> ThreeFingerResult:
    r"""The section-6 Procedure: least-friction equilibrium forces of three planar contacts.

    Parameters
    ----------
    positions : array_like, shape (3, 2)
        Distinct contact points (any length unit).
    normals : array_like, shape (3, 2)
        Inward normals (normalised here).
    weights : array_like, shape (3,), optional
        Per-contact friction coefficients :math:`\beta_i` (section 7.2, eq. 15).  Then
        ``mu_star`` is the least common factor ``k`` (friction :math:`\beta_i k` at contact i) and
        ``holds`` says whether ``k <= 1``.
    grip : float
        Grip strength: :attr:`ThreeFingerResult.grip_forces` has force magnitudes summing to it.
    feas_tol : float
        Tolerance on negative :math:`\varepsilon_i` in eqs. 10-11 (relative; forces normalised).
    singular_rtol : float
        Relative tolerance of the singular-pencil test (:func:`graspkit.forces.pencil.is_singular`),
        applied after the grasp is translated to its centroid and scaled to unit size.
    imag_tol : float
        Eigenvalues with ``|Im mu| <= imag_tol (1 + |mu|)`` count as real (a double real eigenvalue
        comes out of QZ as a pair with an imaginary part of order sqrt(machine epsilon)).
    holds_rtol : float
        ``holds`` is ``k <= 1 + holds_rtol``.

    Returns
    -------
    ThreeFingerResult
        ``mu_star`` None (not an exception, not infinity) when no equilibrium exists at any friction.

    Notes
    -----
    :math:`\mu^*` is invariant under rigid motions and scaling of the grasp and under permutations
    of the contacts; the computation runs on the grasp translated to its centroid and scaled to unit
    size, and the point is mapped back.

    References
    ----------
    Demmel & Lafferriere 1989, Theorems 4.2, 4.3, 5.1, Proposition 5.3, section 6, eq. 15.
    """
    grip = check_positive(grip, "grip")
    p0, n, w = _check_inputs(positions, normals, weights)
    c = p0.mean(axis=0)
    L = float(np.max(np.linalg.norm(p0 - c, axis=1)))
    p = (p0 - c) / L
    ww = np.ones(3) if w is None else w
    cands: list[Candidate] = []
    cands += _pair_candidates(p, n, ww)
    cands += _contact_candidates(p, n, ww, feas_tol)
    eig, singular = _eigen_candidates(p, n, ww, feas_tol, singular_rtol, imag_tol)
    cands += eig
    # map points back to the user's frame
    cands = [
        Candidate(cd.case, cd.mu, cd.forces, None if cd.point is None else cd.point * L + c, cd.direction, cd.detail)
        for cd in cands
    ]
    finite = [cd for cd in cands if np.isfinite(cd.mu)]
    if not finite:
        return ThreeFingerResult(None, None, grip, None, None, "none", (), w, False if w is not None else None, singular, tuple(cands))
    mu_min = min(cd.mu for cd in finite)
    tie = 1e-12 * max(1.0, mu_min)
    best = min((cd for cd in finite if cd.mu <= mu_min + tie), key=lambda cd: _ORDER[cd.case])
    active = tuple(int(i) for i in np.nonzero(np.linalg.norm(best.forces, axis=1) > 1e-12)[0])
    holds = None if w is None else bool(best.mu <= 1.0 + holds_rtol)
    detail = dict(best.detail)
    return ThreeFingerResult(float(best.mu), best.forces, grip, best.point, best.direction, best.case, active, w, holds, singular, tuple(cands), detail)
