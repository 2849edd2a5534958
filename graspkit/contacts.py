r"""Contact models of paper 003 (Zheng & Qian 2005), section 2 and section 4.4.

Four models, spatial (3-D) and, for the first two, planar (2-D):

============== ============================ ===== ===== =========================================
model          paper name                   q (3-D) q (2-D) dual cone of consistent movements
============== ============================ ===== ===== =========================================
frictionless   FPC, eq. (6)                 1     1     :math:`d_n \ge 0` (eq. 36)
hard           PCwF, eq. (7)                3     2     :math:`\mu\|d_t\| \le d_n` (eq. 37)
soft_linear    SFCl, eq. (8)                4     --    :math:`\mu\|d_t\|\le d_n,\ \mu_s|d_s|\le d_n` (eq. 38)
soft_elliptic  SFCe, eq. (9)                4     --    :math:`\sqrt{\mu^2\|d_t\|^2+\mu_s^2 d_s^2}\le d_n` (eq. 39)
============== ============================ ===== ===== =========================================

The functional movement of contact *i* is :math:`d_i = G_i^T u` (eq. 14) with components
:math:`(d_n, d_o, d_t[, d_s])` in the contact frame ``(n, o, t)``, ``n = o x t``.  The margin
:math:`\zeta_i(d_i)` of Algorithm 1, step 2 is the signed amount by which :math:`d_i` lies inside its
dual cone; for SFCl the paper gives no formula, and eq. (38) gives
:math:`\zeta = d_n - \max(\mu\|d_t\|, \mu_s|d_s|)`.  For every model
:math:`\zeta_i(d) = \min\{f^T d : f \in F_i,\ f_n = 1\}` where :math:`F_i` is the friction cone
(eqs. 6-9): the dual-cone margin is the least work a unit normal force can do, which is how the
force-closure test turns into a support-function problem (see :mod:`graspkit.closure`).

Units: ``mu`` is dimensionless; ``mu_spin`` (the paper's :math:`\mu_s` or :math:`\mu'_s`) has length
units, the same unit as contact positions.  A friction reduction rate :math:`\kappa \ge 1` divides both
(eq. 10): see :meth:`Contact.reduced`.

References
----------
Y. Zheng and W.-H. Qian, "Coping with the grasping uncertainties in force-closure analysis",
IJRR 24(4), 2005, eqs. (3)-(10) and (36)-(39).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from enum import Enum
from typing import Any

import numpy as np

from ._checks import check_positive, check_unit_normal, check_vector
from .errors import SpecError

__all__ = ["ContactModel", "Contact", "make_contact", "zeta", "in_dual_cone", "in_force_cone", "tangent_frame"]


class ContactModel(str, Enum):
    """The contact models of paper 003, named as in grasp files."""

    FRICTIONLESS = "frictionless"
    HARD = "hard"
    SOFT_LINEAR = "soft_linear"
    SOFT_ELLIPTIC = "soft_elliptic"

    @property
    def has_friction(self) -> bool:
        return self is not ContactModel.FRICTIONLESS

    @property
    def is_soft(self) -> bool:
        return self in (ContactModel.SOFT_LINEAR, ContactModel.SOFT_ELLIPTIC)

    def force_dim(self, dim: int) -> int:
        """Number q_i of contact-force components (eq. 1) in a ``dim``-D grasp."""
        if dim == 3:
            return {"frictionless": 1, "hard": 3, "soft_linear": 4, "soft_elliptic": 4}[self.value]
        if self.is_soft:
            raise SpecError(f"model: soft contacts have no planar version, got {self.value!r}")
        return 1 if self is ContactModel.FRICTIONLESS else 2


MODEL_NAMES = tuple(m.value for m in ContactModel)


def tangent_frame(normal: np.ndarray) -> np.ndarray:
    """Contact frame of a unit inward normal.

    Returns the ``(3, 3)`` matrix with columns ``(n, o, t)``, ``n = o x t``, for a spatial normal, or
    the ``(2, 2)`` matrix with columns ``(n, t)``, ``t = n`` rotated by +90 degrees, for a planar one.
    The choice of ``o`` is deterministic; no margin in graspkit depends on it (every cone is
    rotationally symmetric about ``n``).
    """
    n = np.asarray(normal, dtype=float)
    if n.shape == (2,):
        return np.column_stack([n, [-n[1], n[0]]])
    axis = np.zeros(3)
    axis[int(np.argmin(np.abs(n)))] = 1.0
    o = _cross3(axis, n)
    o /= np.linalg.norm(o)
    t = _cross3(n, o)
    return np.column_stack([n, o, t])


def _cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.cross(a, b)`` of two 3-vectors, bit for bit (the same products and differences), without its
    axis handling (about 10x less overhead; frames and wrench bases are formed for every contact often)."""
    a0, a1, a2 = a
    b0, b1, b2 = b
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


@dataclass(frozen=True, eq=False)
class Contact:
    """One contact: position, unit inward normal, model and friction coefficients.

    Build it with :func:`make_contact` (which validates); the constructor trusts its arguments.

    Attributes
    ----------
    position : ndarray, shape (3,) or (2,)
        Contact point (for a soft contact, the centre of the contact area), in the object frame.
    normal : ndarray, same shape
        Unit normal pointing into the object.
    model : ContactModel
    mu : float
        Tangential friction coefficient (0 for frictionless contacts).
    mu_spin : float
        Torsional friction coefficient, length units (soft contacts only, else 0).
    """

    position: np.ndarray
    normal: np.ndarray
    model: ContactModel
    mu: float = 0.0
    mu_spin: float = 0.0

    @property
    def dim(self) -> int:
        return int(self.position.shape[0])

    @property
    def q(self) -> int:
        return self.model.force_dim(self.dim)

    def frame(self) -> np.ndarray:
        """Columns ``(n, o, t)`` (3-D) or ``(n, t)`` (2-D); see :func:`tangent_frame`."""
        return tangent_frame(self.normal)

    def wrench_basis(self) -> np.ndarray:
        r"""The block :math:`G_i` of the grasp matrix, eqs. (3)-(5).

        Shape ``(6, q_i)`` (wrench ``[force; torque]``, torque about the frame origin) or ``(3, q_i)``
        for a planar contact (``[fx, fy, tau_z]``).
        """
        frame = self.frame()
        r = self.position
        if self.dim == 3:
            forces = frame[:, : min(self.q, 3)]
            torques = np.column_stack([_cross3(r, forces[:, j]) for j in range(forces.shape[1])])
            block = np.vstack([forces, torques])
            if self.q == 4:
                block = np.column_stack([block, np.r_[0.0, 0.0, 0.0, self.normal]])
            return block
        forces = frame[:, : self.q]
        torques = r[0] * forces[1] - r[1] * forces[0]
        return np.vstack([forces, torques])

    def reduced(self, kappa: float) -> "Contact":
        """The contact with every friction coefficient divided by ``kappa`` (eq. 10)."""
        if kappa == 1.0:
            return self
        return dataclasses.replace(self, mu=self.mu / kappa, mu_spin=self.mu_spin / kappa)

    def moved(self, rotation: np.ndarray, translation: np.ndarray, scale: float = 1.0) -> "Contact":
        """The contact after ``x -> scale * (R x) + p`` (``mu_spin`` scales with length)."""
        return dataclasses.replace(
            self,
            position=scale * (rotation @ self.position) + translation,
            normal=rotation @ self.normal,
            mu_spin=self.mu_spin * scale,
        )

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "model": self.model.value,
            "position": self.position.tolist(),
            "normal": self.normal.tolist(),
        }
        if self.model.has_friction:
            out["mu"] = self.mu
        if self.model.is_soft:
            out["mu_spin"] = self.mu_spin
        return out


def make_contact(
    position: Any,
    normal: Any,
    model: str | ContactModel = "hard",
    mu: float | None = None,
    mu_spin: float | None = None,
    *,
    name: str = "contact",
) -> Contact:
    """Validated :class:`Contact`.

    ``normal`` need not be unit (it is normalised) but must be non-zero; ``mu`` is required (> 0)
    for friction models and ``mu_spin`` (> 0, length units) for soft ones. Errors name the field as
    ``{name}.field``.
    """
    try:
        model = ContactModel(model)
    except ValueError:
        raise SpecError(f"{name}.model: must be one of {', '.join(MODEL_NAMES)}, got {model!r}") from None
    pos = check_vector(position, f"{name}.position", (2, 3))
    nrm = check_unit_normal(normal, f"{name}.normal", (2, 3))
    if nrm.shape != pos.shape:
        raise SpecError(f"{name}.normal: must have {pos.shape[0]} components like the position, got {nrm.shape[0]}")
    if pos.shape[0] == 2 and model.is_soft:
        raise SpecError(f"{name}.model: soft contacts have no planar version, got {model.value!r}")
    mu_v = 0.0
    spin_v = 0.0
    if model.has_friction:
        if mu is None:
            raise SpecError(f"{name}.mu: required for a {model.value!r} contact")
        mu_v = check_positive(mu, f"{name}.mu")
    elif mu not in (None, 0, 0.0):
        raise SpecError(f"{name}.mu: a frictionless contact takes no friction coefficient, got {mu!r}")
    if model.is_soft:
        if mu_spin is None:
            raise SpecError(f"{name}.mu_spin: required for a {model.value!r} contact")
        spin_v = check_positive(mu_spin, f"{name}.mu_spin")
    elif mu_spin not in (None, 0, 0.0):
        raise SpecError(f"{name}.mu_spin: only soft contacts take a torsional coefficient, got {mu_spin!r}")
    return Contact(position=pos, normal=nrm, model=model, mu=mu_v, mu_spin=spin_v)


def zeta(model: str | ContactModel, d: Any, mu: float = 0.0, mu_spin: float = 0.0) -> np.ndarray:
    r"""Dual-cone margin :math:`\zeta_i` of functional movements ``d`` (Algorithm 1, step 2).

    Parameters
    ----------
    model : ContactModel or str
    d : array_like, shape (..., q_i)
        Functional movements in the contact frame: ``(d_n, d_o, d_t, d_s)`` (3-D, as many as the
        model has), or ``(d_n, d_t)`` for a planar hard contact.
    mu, mu_spin : float
        Effective (already reduced) coefficients.

    Returns
    -------
    ndarray, shape (...)
        :math:`\zeta_i \ge 0` exactly when ``d`` is consistent (in the dual cone, eqs. 36-39).
        FPC: :math:`d_n`; PCwF: :math:`d_n-\mu\|d_t\|`; SFCl: :math:`d_n-\max(\mu\|d_t\|,\mu_s|d_s|)`;
        SFCe: :math:`d_n-\sqrt{\mu^2\|d_t\|^2+\mu_s^2 d_s^2}`.
    """
    model = ContactModel(model)
    d = np.asarray(d, dtype=float)
    dn = d[..., 0]
    if model is ContactModel.FRICTIONLESS:
        return dn
    if model is ContactModel.HARD:
        return dn - mu * np.linalg.norm(d[..., 1:], axis=-1)
    tang = np.linalg.norm(d[..., 1:3], axis=-1)
    spin = np.abs(d[..., 3])
    if model is ContactModel.SOFT_LINEAR:
        return dn - np.maximum(mu * tang, mu_spin * spin)
    return dn - np.hypot(mu * tang, mu_spin * spin)


def in_dual_cone(model: str | ContactModel, d: Any, mu: float = 0.0, mu_spin: float = 0.0, *, tol: float = 0.0) -> np.ndarray:
    """True where ``d`` is a consistent functional movement (eqs. 36-39), within ``tol``."""
    return zeta(model, d, mu, mu_spin) >= -tol


def in_force_cone(model: str | ContactModel, f: Any, mu: float = 0.0, mu_spin: float = 0.0, *, tol: float = 0.0) -> np.ndarray:
    """True where contact forces ``f`` (shape (..., q_i)) are feasible, eqs. (6)-(9), within ``tol``."""
    model = ContactModel(model)
    f = np.asarray(f, dtype=float)
    fn = f[..., 0]
    if model is ContactModel.FRICTIONLESS:
        return fn >= -tol
    if model is ContactModel.HARD:
        return np.linalg.norm(f[..., 1:], axis=-1) <= mu * fn + tol
    tang = np.linalg.norm(f[..., 1:3], axis=-1)
    spin = np.abs(f[..., 3])
    if model is ContactModel.SOFT_LINEAR:
        return (fn >= -tol) & (tang / mu + spin / mu_spin <= fn + tol)
    return (fn >= -tol) & (np.hypot(tang / mu, spin / mu_spin) <= fn + tol)
