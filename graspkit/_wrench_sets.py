r"""Unit-normal-force wrench sets of contacts, and the margin functions built on them.

For contact *i* let :math:`W_i = \{G_i f : f \in F_i,\ f_n = 1\}` (the wrenches a unit normal force can
produce inside the friction cone). Every model's set is ``c_i + (a convex body)``:

* frictionless: the point :math:`c_i` (the normal wrench);
* hard, soft elliptic, planar hard: an ellipsoidal disc :math:`\{c_i + B_i x : \|x\| \le 1\}`;
* soft linear: :math:`\mathrm{conv}(\{c_i + B_{t,i}x : \|x\|\le 1\} \cup \{c_i \pm b_{s,i}\})`.

Its support function gives the dual-cone margin of paper 003: :math:`\zeta_i(u) = -\sigma_{W_i}(-u)`,
i.e. :math:`\zeta_i(u) = c_i^T u - \|B_i^T u\|` (hard, SFCe), :math:`c_i^Tu - \max(\|B_{t,i}^Tu\|, |b_{s,i}^Tu|)`
(SFCl), :math:`c_i^T u` (FPC).  Internally every contact is stored as one or two *terms*
``(c, B)``: :math:`\zeta_i = \min_{\text{terms}} (c^T u - \|B^T u\|)`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .contacts import ContactModel
from .grasp import Grasp

__all__ = ["WrenchTerms", "wrench_terms", "wrench_terms_and_blocks", "inner_polytope_points"]


@dataclass(frozen=True, eq=False)
class WrenchTerms:
    """Margin terms of a grasp.

    Attributes
    ----------
    c : ndarray, shape (J, w)
        Normal wrench of each term (``w`` = 6 or 3).
    B : ndarray, shape (J, w, 3)
        Tangential (and spin) wrench directions scaled by the friction coefficients, zero-padded to
        three columns; a frictionless term has ``B = 0``.
    contact : ndarray of int, shape (J,)
        Index of the contact each term belongs to.
    m : int
        Number of contacts.
    exact_polytope : bool
        True when every ``W_i`` is a polytope (frictionless and planar contacts), so that
        :func:`inner_polytope_points` returns ``W_i``'s vertices exactly.
    scale : float
        ``max_i ||c_i||``: the magnitude of margins, used to make tolerances relative.
    """

    c: np.ndarray
    B: np.ndarray
    contact: np.ndarray
    m: int
    models: tuple[ContactModel, ...]
    exact_polytope: bool
    scale: float

    @cached_property
    def _cb(self) -> np.ndarray:
        """``[c_1 .. c_J | B_1 .. B_J]``, (w, 4J): one product gives every ``c_j^T u`` and ``B_j^T u``."""
        J, w = self.c.shape
        return np.concatenate([self.c.T, self.B.transpose(1, 0, 2).reshape(w, 3 * J)], axis=1)

    def term_margins(self, u: np.ndarray) -> np.ndarray:
        """``c_j^T u - ||B_j^T u||`` for every term: shape (..., J) for ``u`` of shape (..., w)."""
        J = self.c.shape[0]
        r = np.asarray(u, dtype=float) @ self._cb
        tang = r[..., J:].reshape(r.shape[:-1] + (J, 3))
        return r[..., :J] - np.sqrt((tang * tang).sum(axis=-1))

    def margins(self, u: np.ndarray) -> np.ndarray:
        """Per-contact margins :math:`\\zeta_i(u)`, shape (..., m)."""
        tm = self.term_margins(u)
        out = np.full(tm.shape[:-1] + (self.m,), np.inf)
        for j, i in enumerate(self.contact):
            out[..., i] = np.minimum(out[..., i], tm[..., j])
        return out

    def support_points(self, v: np.ndarray) -> np.ndarray:
        """For every term, the point of its set ``c + B x`` (``||x|| <= 1``) furthest along ``v``: (J, w)."""
        y = v @ self.B  # (J, 3)
        ny = np.linalg.norm(y, axis=1)
        x = np.divide(y, ny[:, None], out=np.zeros_like(y), where=ny[:, None] > 0)
        return self.c + np.einsum("jwk,jk->jw", self.B, x)

    def h(self, u: np.ndarray) -> np.ndarray:
        """:math:`\\min_i \\zeta_i(u)`, shape (...)."""
        return self.term_margins(u).min(axis=-1)


def wrench_terms(grasp: Grasp) -> WrenchTerms:
    """Margin terms of ``grasp`` (friction coefficients as stored: reduce by kappa first)."""
    return wrench_terms_and_blocks(grasp)[0]


def wrench_terms_and_blocks(grasp: Grasp) -> tuple[WrenchTerms, list[np.ndarray]]:
    """:func:`wrench_terms` and the grasp-matrix blocks ``G_i`` (eqs. 3-5) it was built from, so that a
    caller needing both (:func:`graspkit.closure.force_closure`: its rank test) computes them once;
    ``np.hstack(blocks)`` is ``grasp.grasp_matrix()`` (the blocks do not depend on friction)."""
    cs, Bs, idx = [], [], []
    w = grasp.wrench_dim
    blocks = []
    for i, con in enumerate(grasp.contacts):
        G = con.wrench_basis()
        blocks.append(G)
        c = G[:, 0]
        B = np.zeros((w, 3))
        model = con.model
        if model is ContactModel.HARD:
            k = G.shape[1] - 1
            B[:, :k] = con.mu * G[:, 1:]
        elif model is ContactModel.SOFT_ELLIPTIC:
            B[:, :2] = con.mu * G[:, 1:3]
            B[:, 2] = con.mu_spin * G[:, 3]
        elif model is ContactModel.SOFT_LINEAR:
            B[:, :2] = con.mu * G[:, 1:3]
            B2 = np.zeros((w, 3))
            B2[:, 0] = con.mu_spin * G[:, 3]
            cs.append(c)
            Bs.append(B2)
            idx.append(i)
        cs.append(c)
        Bs.append(B)
        idx.append(i)
    exact = all(c.model is ContactModel.FRICTIONLESS or c.dim == 2 for c in grasp.contacts)
    c_arr = np.array(cs)
    terms = WrenchTerms(
        c=c_arr,
        B=np.array(Bs),
        contact=np.array(idx),
        m=len(grasp),
        models=tuple(c.model for c in grasp.contacts),
        exact_polytope=exact,
        scale=float(np.max(np.linalg.norm(c_arr, axis=1))),
    )
    return terms, blocks


def _sphere_points(n: int) -> np.ndarray:
    """``n`` nearly uniform unit vectors in R^3 (Fibonacci lattice), deterministic."""
    k = np.arange(n) + 0.5
    z = 1.0 - 2.0 * k / n
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    phi = np.pi * (3.0 - np.sqrt(5.0)) * k
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), z])


def inner_polytope_points(terms: WrenchTerms, circle_points: int = 24, sphere_points: int = 64) -> np.ndarray:
    """Points on the boundaries of the sets :math:`W_i` whose convex hull lies inside their union's hull.

    Circles (hard contacts) get ``circle_points`` points, ellipsoids (soft elliptic) ``sphere_points``;
    polytopic sets (frictionless, planar, the spin tips of soft linear) get their vertices exactly.
    Returns shape (P, w).
    """
    ang = 2.0 * np.pi * np.arange(circle_points) / circle_points
    circle = np.column_stack([np.cos(ang), np.sin(ang), np.zeros_like(ang)])
    sphere = _sphere_points(sphere_points)
    pts = []
    for j in range(len(terms.c)):
        c, B = terms.c[j], terms.B[j]
        rank = int(np.sum(np.linalg.norm(B, axis=0) > 0))
        if rank == 0:
            pts.append(c[None, :])
        elif rank == 1:
            pts.append(np.vstack([c + B[:, 0], c - B[:, 0]]))
        elif rank == 2:
            pts.append(c + circle @ B.T)
        else:
            pts.append(c + sphere @ B.T)
    return np.vstack(pts)
