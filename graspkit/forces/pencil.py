r"""The 3 x 3 matrix pencil :math:`A - \mu B` of Demmel & Lafferriere, eq. (8), and its singular cases.

For three planar contacts :math:`p_i` with unit inward normals :math:`n_i` and tangents
:math:`t_i = R_{90} n_i`, row :math:`i` of the pencil is

.. math:: s_i\,(t_i^T,\; -p_i^T t_i) \;-\; \mu\,\beta_i\,(-n_i^T,\; p_i^T n_i)

(paper 002, eqs. 6-8, with the sign pattern :math:`s` of section 5 and the per-contact friction
weights :math:`\beta_i` of eq. 15).  A vector :math:`P = [x, y, z]` is a right null vector iff
:math:`(s_i t_i + \mu \beta_i n_i)^T (x - z p_i) = 0` for every :math:`i`: the lines from the contacts
to the point :math:`(x, y)/z` (or along the direction :math:`(x, y)` when :math:`z = 0`) make equal
(weighted) friction angles with the normals.

A general-purpose QZ solver returns meaningless eigenvalues for a *singular* pencil
(:math:`\det(A - \mu B) \equiv 0`).  :func:`det_coefficients` gives the determinant as a cubic in
:math:`\mu`, :func:`is_singular` tests it against a tolerance scaled to the rows, and
:func:`polynomial_null_vector` returns the minimal-degree polynomial null vector :math:`P(\mu)`
(Proposition 5.3), computed from the block-Toeplitz coefficient equations.  :func:`kronecker_structure`
names the Kronecker canonical form among the four of Theorem A.2.

References
----------
J. Demmel, G. Lafferriere, "Optimal Three Finger Grasps", NYU Robotics Report 170, 1989: section 5,
Proposition 5.3 and appendix A (Theorems A.1, A.2).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = [
    "SIGN_PATTERNS",
    "pencil_matrices",
    "det_coefficients",
    "is_singular",
    "polynomial_null_vector",
    "PolynomialNullVector",
    "kronecker_structure",
]

#: The four sign patterns of section 5 (the first row is fixed; mu of either sign covers the rest).
SIGN_PATTERNS = np.array([[1, 1, 1], [1, 1, -1], [1, -1, 1], [1, -1, -1]], dtype=float)

#: Default relative tolerance of the singularity test (coefficients of the determinant cubic
#: against the product of the row norms).
SINGULAR_RTOL = 1e-10


def pencil_matrices(positions: np.ndarray, normals: np.ndarray, signs: Any = (1, 1, 1), weights: Any = None) -> tuple[np.ndarray, np.ndarray]:
    r"""The matrices ``A = S M`` and ``B = D Mbar`` of eqs. (8) and (15).

    Parameters
    ----------
    positions, normals : ndarray, shape (3, 2)
        Contact points and unit inward normals.
    signs : array_like, shape (3,)
        The sign pattern multiplying the rows of ``M`` (section 5: "the second and third rows of M
        changed to their negatives").
    weights : array_like, shape (3,), optional
        Per-contact friction coefficients ``beta_i`` (eq. 15); ``None`` for equal friction.

    Returns
    -------
    A, B : ndarray, shape (3, 3)
        ``M`` has rows ``(t_i, eta_i)`` with ``eta_i = -p_i . t_i``; ``Mbar`` has rows
        ``(-n_i, -gamma_i)`` with ``gamma_i = -p_i . n_i``.
    """
    p = np.asarray(positions, dtype=float)
    n = np.asarray(normals, dtype=float)
    t = np.stack([-n[:, 1], n[:, 0]], axis=1)
    s = np.asarray(signs, dtype=float)
    w = np.ones(3) if weights is None else np.asarray(weights, dtype=float)
    M = np.column_stack([t, -np.einsum("ij,ij->i", p, t)])
    Mbar = np.column_stack([-n, np.einsum("ij,ij->i", p, n)])
    return s[:, None] * M, w[:, None] * Mbar


def det_coefficients(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    r"""Coefficients ``(c0, c1, c2, c3)`` of :math:`\det(A - \mu B) = c_0 + c_1\mu + c_2\mu^2 + c_3\mu^3`.

    Works on stacks: ``A, B`` of shape ``(..., 3, 3)`` give ``(..., 4)``.  Computed exactly by
    multilinearity of the determinant in the rows (no sampling, no interpolation).
    """
    a = np.asarray(A, dtype=float)
    b = -np.asarray(B, dtype=float)
    a1, a2, a3 = a[..., 0, :], a[..., 1, :], a[..., 2, :]
    b1, b2, b3 = b[..., 0, :], b[..., 1, :], b[..., 2, :]

    def trip(x, y, z):
        return np.einsum("...i,...i->...", x, np.cross(y, z))

    c0 = trip(a1, a2, a3)
    c1 = trip(b1, a2, a3) + trip(a1, b2, a3) + trip(a1, a2, b3)
    c2 = trip(a1, b2, b3) + trip(b1, a2, b3) + trip(b1, b2, a3)
    c3 = trip(b1, b2, b3)
    return np.stack([c0, c1, c2, c3], axis=-1)


def _row_scale(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    r = np.sqrt(np.sum(np.asarray(A) ** 2, axis=-1) + np.sum(np.asarray(B) ** 2, axis=-1))
    return np.prod(r, axis=-1)


def is_singular(A: np.ndarray, B: np.ndarray, *, rtol: float = SINGULAR_RTOL) -> np.ndarray | bool:
    r"""Whether :math:`\det(A - \mu B)` vanishes identically (a singular pencil, section 5).

    The four cubic coefficients are compared with ``rtol`` times the product of the row norms
    :math:`\prod_i \|[A_i, B_i]\|`, which bounds each coefficient by Hadamard's inequality, so the
    test is invariant under scaling of rows.  Works on stacks ``(..., 3, 3)``.
    """
    c = det_coefficients(A, B)
    out = np.max(np.abs(c), axis=-1) <= rtol * _row_scale(A, B)
    return bool(out) if np.ndim(out) == 0 else out


@dataclass(frozen=True)
class PolynomialNullVector:
    r"""A polynomial right null vector :math:`P(\mu) = \sum_k C_k \mu^k` of a singular pencil.

    Attributes
    ----------
    coefficients : ndarray, shape (degree + 1, 3)
        ``coefficients[k]`` is :math:`C_k`; the vector is normalised to unit Frobenius norm.
    degree : int
        The right minimal index (0, 1 or 2): the size ``i`` of the block :math:`L_i` (Theorem A.1).
    """

    coefficients: np.ndarray
    degree: int

    def __call__(self, mu: Any) -> np.ndarray:
        mu = np.asarray(mu, dtype=float)
        powers = mu[..., None] ** np.arange(self.degree + 1)
        return np.einsum("...k,kj->...j", powers, self.coefficients)

    def component(self, j: int) -> np.ndarray:
        """Coefficients (lowest degree first) of component ``j`` (``2`` is :math:`d(\\mu)`)."""
        return self.coefficients[:, j].copy()

    def to_dict(self) -> dict[str, Any]:
        return {"degree": self.degree, "coefficients": self.coefficients.tolist()}


def _toeplitz(A: np.ndarray, B: np.ndarray, k: int) -> np.ndarray:
    """Coefficient equations of (A - mu B) sum_j C_j mu^j = 0: shape (3(k+2), 3(k+1))."""
    m = A.shape[0]
    n = A.shape[1]
    T = np.zeros((m * (k + 2), n * (k + 1)))
    for j in range(k + 1):
        T[m * j : m * (j + 1), n * j : n * (j + 1)] = A
        T[m * (j + 1) : m * (j + 2), n * j : n * (j + 1)] = -B
    return T


def polynomial_null_vector(A: np.ndarray, B: np.ndarray, *, rtol: float = 1e-9, max_degree: int = 2) -> PolynomialNullVector | None:
    r"""The minimal-degree polynomial right null vector of a singular pencil (Proposition 5.3).

    Solves, for ``k = 0, 1, ..., max_degree``, the block-Toeplitz system
    :math:`A C_0 = 0,\; A C_j - B C_{j-1} = 0,\; B C_k = 0` whose solutions are the coefficient
    vectors of :math:`P(\mu) = \sum_j C_j\mu^j` with :math:`(A - \mu B) P(\mu) \equiv 0`; the first
    ``k`` with a null singular value (below ``rtol`` times the largest) is the right minimal index.

    Returns
    -------
    PolynomialNullVector or None
        None when no polynomial null vector of degree ``<= max_degree`` exists (a regular pencil).
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    for k in range(max_degree + 1):
        T = _toeplitz(A, B, k)
        _, sv, vt = np.linalg.svd(T)
        if sv[-1] <= rtol * max(sv[0], 1e-300):  # T is tall, so sv has one value per unknown
            C = vt[-1].reshape(k + 1, A.shape[1])
            return PolynomialNullVector(C / np.linalg.norm(C), k)
    return None


def _normal_rank(A: np.ndarray, B: np.ndarray, rtol: float, rng: np.random.Generator) -> int:
    ranks = []
    for mu in rng.standard_normal(3):
        s = np.linalg.svd(A - mu * B, compute_uv=False)
        ranks.append(int(np.sum(s > rtol * max(s[0], 1e-300))))
    return max(ranks)


def kronecker_structure(A: np.ndarray, B: np.ndarray, *, rtol: float = 1e-9) -> str:
    r"""The Kronecker canonical form of a 3 x 3 pencil among the four of Theorem A.2.

    Returns one of ``"R3"`` (regular), ``"R1+L1+L0T"``, ``"L2+L0T"``, ``"L1+L1T"``, or, for pencils
    outside the theorem (which have an :math:`L_0` block, i.e. a constant null vector, impossible
    for distinct contacts), a string ``"L<e>+L<h>T+R<r>"`` built from the minimal indices.

    The form is read off the normal rank, the right minimal index (degree of the polynomial null
    vector of :math:`A - \mu B`) and the left minimal index (the same for :math:`A^T - \mu B^T`):
    a block :math:`L_\epsilon` is :math:`\epsilon \times (\epsilon + 1)`, :math:`L_\eta^T` is
    :math:`(\eta + 1) \times \eta`, and the regular part fills the rest.
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    rng = np.random.default_rng(0)
    r = _normal_rank(A, B, rtol, rng)
    if r == 3:
        return "R3"
    right = polynomial_null_vector(A, B, rtol=rtol)
    left = polynomial_null_vector(A.T, B.T, rtol=rtol)
    if r == 2 and right is not None and left is not None:
        e, h = right.degree, left.degree
        reg = 2 - e - h
        parts = [f"R{reg}"] if reg > 0 else []
        parts += [f"L{e}", f"L{h}T"]
        return "+".join(parts)
    e = "?" if right is None else right.degree
    h = "?" if left is None else left.degree
    return f"rank{r}:L{e}+L{h}T"
