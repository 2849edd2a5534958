r"""Finger forces at a chosen finger position vector (Yu, Li & Tsuji, section 4).

At ``l`` the equilibrium force sets are :math:`f = E_2 k` with :math:`k \ge 0`, :math:`E_1 k = 0`
(force balance, eq. 4) and :math:`(l^T A + b) k = 0` (moment balance, eq. 52).  The paper writes
them as :math:`F_l = \{E_2 H_1 H_2 \alpha_f : \alpha_f \ge 0\}` (eqs. 53-56).  graspkit computes
the span vectors of :math:`F_l` directly as the extreme rays of
:math:`\{k \ge 0 : [E_1;\ l^T A + b]\, k = 0\}` (the same cone; extreme rays are found by exact
support enumeration, so none is redundant) mapped by :math:`E_2`, each scaled to unit norm like the
columns of the paper's eq. (69).

The representative force set maximises the smallest *friction margin*
:math:`\mu_i f_i^T n_i - |f_i^T t_i|` over the fingers, subject to equilibrium and
:math:`\sum_i f_i^T n_i = 1` (a linear program, scipy's HiGHS).  Since
:math:`\mu f^T n - |f^T t| = \tfrac{2\mu}{\sqrt{1+\mu^2}} \min(k_1, k_2)`, a positive margin means
every finger strictly inside its friction cone.

References
----------
Y. Yu, Y. Li and S. Tsuji, "A Novel Analytical Method for Finger Position Regions on Grasped
Object", section 4 and section 5.3, eqs. (50)-(56), (68)-(69).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .._checks import check_finite_array
from ..errors import SpecError
from .edge_candidates import RAY_TOL, extreme_rays
from .regions import CLASS_NAMES, OUTSIDE_BOX, FingerRegion

__all__ = ["FingerForces", "finger_forces"]


@dataclass(frozen=True, eq=False)
class FingerForces:
    r"""The equilibrium force cone :math:`F_l` at one finger position vector.

    Attributes
    ----------
    l : ndarray, shape (n,)
    points : ndarray, shape (n, 2)
        Contact points :math:`r_i` (eq. 9).
    classification : str
        ``"force_closure"``, ``"equilibrium_only"``, ``"not_graspable"`` or ``"outside_box"``
        (:meth:`FingerRegion.classify`).
    span_vectors : ndarray, shape (J, 2n)
        Columns of :math:`E_2 H_1 H_2` (eq. 55) as rows, unit norm, entries
        ``f_1x, f_1y, f_2x, ...``; empty when no nonzero equilibrium exists.
    k_span_vectors : ndarray, shape (J, 2n)
        The same rays as cone-edge magnitudes ``k`` (``f = E_2 k``).
    representative : ndarray or None, shape (n, 2)
        The force set with the largest smallest friction margin, normal components summing to 1.
    margin : float or None
        That margin (``> 0``: strictly inside every friction cone).
    """

    l: np.ndarray
    points: np.ndarray
    classification: str
    span_vectors: np.ndarray
    k_span_vectors: np.ndarray
    representative: np.ndarray | None
    margin: float | None

    @property
    def graspable(self) -> bool:
        return self.classification in ("force_closure", "equilibrium_only")

    @property
    def force_closure(self) -> bool:
        return self.classification == "force_closure"

    def to_dict(self) -> dict[str, Any]:
        return {
            "l": self.l.tolist(),
            "points": self.points.tolist(),
            "graspable": self.graspable,
            "force_closure": self.force_closure,
            "classification": self.classification,
            "force_cone": self.span_vectors.tolist(),
            "representative_forces": None if self.representative is None else self.representative.tolist(),
            "friction_margin": self.margin,
        }


def finger_forces(region: FingerRegion, l: Any, *, ray_tol: float = RAY_TOL) -> FingerForces:
    """Span vectors of the force cone :math:`F_l` (eq. 56) and a representative force set at ``l``.

    Parameters
    ----------
    region : FingerRegion
    l : array_like, shape (n,)
        Finger position vector, inside the box ``0 <= l <= L`` (within ``region.tol``).
    ray_tol : float
        Relative tolerance of the extreme-ray computation.

    Returns
    -------
    FingerForces
        At a position outside :math:`V_l` the cone is ``{0}``: no span vectors, no representative.

    Raises
    ------
    SpecError
        Wrong length of ``l``, or ``l`` outside the box.
    """
    from scipy.optimize import linprog

    lv = check_finite_array(l, "l", (region.n_fingers,))
    cls = region.classify(lv)
    if cls == OUTSIDE_BOX:
        raise SpecError(f"l: must satisfy 0 <= l <= L = {np.round(region.lengths, 6).tolist()}, got {lv.tolist()}")
    lv = np.clip(lv, 0.0, region.lengths)
    cand = region.candidate
    n = cand.n_fingers
    pts = region.points(lv)
    empty = np.zeros((0, 2 * n))
    if not cand.is_candidate:
        return FingerForces(lv, pts, CLASS_NAMES[cls], empty, empty, None, None)
    moment_row = lv @ region.A + region.b
    M = np.vstack([cand.E1, moment_row])
    krays = extreme_rays(M, tol=ray_tol)
    if len(krays) == 0:
        return FingerForces(lv, pts, CLASS_NAMES[cls], empty, empty, None, None)
    E2 = cand.E2
    f = krays @ E2.T
    f = f / np.linalg.norm(f, axis=1, keepdims=True) + 0.0  # + 0.0: no negative zeros
    # representative: maximise s, k_ij >= s * c_i/(2 mu_i), sum_i (k_i1 + k_i2)/c_i = 1
    mu = cand.mu
    c = np.sqrt(1.0 + mu**2)
    w = np.repeat(c / (2.0 * mu), 2)  # margin_i = min(k_i1, k_i2) / w_i
    N = 2 * n
    cost = np.zeros(N + 1)
    cost[-1] = -1.0
    A_ub = np.hstack([-np.eye(N), w[:, None]])  # s * w - k <= 0
    A_eq = np.vstack([np.hstack([M, np.zeros((3, 1))]), np.concatenate([np.repeat(1.0 / c, 2), [0.0]])])
    b_eq = np.concatenate([np.zeros(3), [1.0]])
    bounds = [(0, None)] * N + [(None, None)]
    res = linprog(cost, A_ub=A_ub, b_ub=np.zeros(N), A_eq=A_eq, b_eq=b_eq, bounds=bounds, method="highs")
    rep = margin = None
    if res.status == 0:
        k = res.x[:N]
        rep = (E2 @ k).reshape(n, 2) + 0.0
        margin = float(max(res.x[-1], 0.0))
    return FingerForces(lv, pts, CLASS_NAMES[cls], f, krays, rep, margin)
