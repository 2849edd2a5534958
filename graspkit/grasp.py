r"""A grasp: contacts on an object, and its grasp matrix (paper 003, eqs. 2-5).

The grasp matrix maps contact forces to the resultant wrench, :math:`w = G f` (eq. 2).  Spatial
wrenches are ``[f; tau]`` in R^6 and planar ones ``[fx, fy, tau_z]``; torques are taken about the origin
of the frame the positions are given in.  An infinitesimal motion ``u = [epsilon; phi]`` (eq. 14) is
dual to a wrench, so it mixes a translation (length units) with a rotation (radians): any quantity
normalised by ``||u||`` depends on the frame origin and the length unit; signs and verdicts do not.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Iterable, Sequence

import numpy as np

from ._checks import check_finite_array
from .contacts import Contact, ContactModel, make_contact
from .errors import SpecError

__all__ = ["Grasp", "grasp_matrix"]


@dataclass(frozen=True, eq=False)
class Grasp:
    """An ordered, immutable set of contacts of one dimension (all planar or all spatial).

    Parameters
    ----------
    contacts : sequence of Contact
    coincident_tol : float
        Two contacts closer than this (in length units) are rejected as coincident.
    """

    contacts: tuple[Contact, ...]

    def __init__(self, contacts: Iterable[Contact], *, coincident_tol: float = 1e-9) -> None:
        contacts = tuple(contacts)
        if not contacts:
            raise SpecError("contacts: a grasp needs at least one contact, got 0")
        dims = {c.dim for c in contacts}
        if len(dims) != 1:
            raise SpecError(f"contacts: all contacts must be planar or all spatial, got dimensions {sorted(dims)}")
        pos = np.array([c.position for c in contacts])
        for j in range(1, len(contacts)):
            gaps = np.linalg.norm(pos[:j] - pos[j], axis=1)
            i = int(np.argmin(gaps))
            if gaps[i] <= coincident_tol:
                raise SpecError(
                    f"contacts[{j}].position: coincides with contacts[{i}].position, got {pos[j].tolist()}"
                )
        object.__setattr__(self, "contacts", contacts)

    # -- construction -------------------------------------------------------------------
    @classmethod
    def from_arrays(
        cls,
        positions: Any,
        normals: Any,
        models: str | Sequence[str] = "hard",
        mu: float | Sequence[float] | None = None,
        mu_spin: float | Sequence[float] | None = None,
    ) -> "Grasp":
        """Validated grasp from arrays.

        Parameters
        ----------
        positions, normals : array_like, shape (m, 3) or (m, 2)
            Contact points and inward normals (normalised here; zero normals are an error).
        models : str or sequence of m str
            Contact model names (``frictionless``, ``hard``, ``soft_linear``, ``soft_elliptic``).
        mu, mu_spin : float or sequence of m floats, optional
            Friction coefficients; a scalar applies to every contact that takes it.
        """
        pos = check_finite_array(positions, "positions")
        if pos.ndim != 2 or pos.shape[1] not in (2, 3):
            raise SpecError(f"positions: must have shape (m, 2) or (m, 3), got shape {pos.shape}")
        m = pos.shape[0]

        def per_contact(value: Any, name: str) -> list[Any]:
            if value is None or isinstance(value, (str, int, float, np.floating, np.integer)):
                return [value] * m
            seq = list(value)
            if len(seq) != m:
                raise SpecError(f"{name}: must have one entry per contact ({m}), got {len(seq)}")
            return seq

        model_list = per_contact(models, "models")
        mu_list = per_contact(mu, "mu")
        spin_list = per_contact(mu_spin, "mu_spin")
        nrm = check_finite_array(normals, "normals", shape=pos.shape)
        contacts = []
        for i in range(m):
            model = ContactModel(model_list[i]) if model_list[i] in {x.value for x in ContactModel} else model_list[i]
            mu_i = mu_list[i] if (isinstance(model, ContactModel) and model.has_friction) else None
            spin_i = spin_list[i] if (isinstance(model, ContactModel) and model.is_soft) else None
            contacts.append(make_contact(pos[i], nrm[i], model, mu_i, spin_i, name=f"contacts[{i}]"))
        return cls(contacts)

    # -- properties -----------------------------------------------------------------------
    @property
    def dim(self) -> int:
        """2 for a planar grasp, 3 for a spatial one."""
        return self.contacts[0].dim

    @property
    def wrench_dim(self) -> int:
        """3 (planar) or 6 (spatial): the length of wrenches and of motions ``u``."""
        return 3 if self.dim == 2 else 6

    @property
    def positions(self) -> np.ndarray:
        """Contact points, shape (m, dim)."""
        return np.array([c.position for c in self.contacts])

    @property
    def normals(self) -> np.ndarray:
        """Unit inward normals, shape (m, dim)."""
        return np.array([c.normal for c in self.contacts])

    def __len__(self) -> int:
        return len(self.contacts)

    def blocks(self) -> list[np.ndarray]:
        """The blocks G_i of eqs. (3)-(5), one per contact."""
        return [c.wrench_basis() for c in self.contacts]

    def grasp_matrix(self) -> np.ndarray:
        """The grasp matrix G, shape (6, q) or (3, q), eqs. (2)-(5)."""
        return grasp_matrix(self)

    # -- derived grasps ---------------------------------------------------------------------
    def reduced(self, kappa: float) -> "Grasp":
        """Every friction coefficient divided by ``kappa >= 1`` (eq. 10)."""
        return Grasp([c.reduced(kappa) for c in self.contacts])

    def moved(self, rotation: Any, translation: Any, scale: float = 1.0) -> "Grasp":
        """The grasp after the similarity ``x -> scale * R x + p`` (a rigid motion when scale = 1)."""
        R = np.asarray(rotation, dtype=float)
        p = np.asarray(translation, dtype=float)
        return Grasp([c.moved(R, p, scale) for c in self.contacts])

    def permuted(self, order: Sequence[int]) -> "Grasp":
        return Grasp([self.contacts[i] for i in order])

    def to_dict(self) -> dict[str, Any]:
        return {"contacts": [c.to_dict() for c in self.contacts]}


def grasp_matrix(grasp: Grasp) -> np.ndarray:
    """The grasp matrix ``G = [G_1 ... G_m]`` of eqs. (2)-(5): shape (6, q) or (3, q)."""
    return np.hstack(grasp.blocks())
