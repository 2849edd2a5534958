r"""Degenerate minima of the structural :math:`\rho^s` problem with two or more hard contacts on the rotation axis.

A motion that is a pure rotation about a line through a moved hard contact leaves it still
(:math:`\delta_i = 0`, so :math:`\zeta_i = 0`, the apex of its cone).  When the cheapest consistent
motion puts *k* >= 2 hard contacts on the axis, the line must meet all *k* of their discs; no strictly
feasible point attains such a minimum, so the barrier search of :mod:`graspkit._rho_s_structural`
does not see it (a needle in the space of rotation directions), and its step 6 only tries pairs
(:func:`graspkit._rho_s_structural.pair_axis_starts`).  Seeded grasp 234 at kappa = 1
(:func:`graspkit.testing.seeded_planar_face_grasp`, four hard contacts) is one: three of them on the
axis at the certified :math:`\rho^s \in [0.7255506, 0.7255513]`, where the search returns 2.044 from
1000 samples and still 2.044 from 5000.

:func:`descend_on_axis` is the local solve over those motions from a direction near such a minimum
(the branch and bound of :func:`graspkit._rho_s_bound.certify` gives one, see
:func:`graspkit.robustness._rho_s_structural`): at a fixed direction, the motions that keep the set on
the axis form an SOCP with an interior (:func:`graspkit._rho_s_bound.axis_v`), and a pattern search
over the directions minimises its value.  (An SLSQP over the offsets with the set kept collinear by
equality constraints, as :func:`graspkit._rho_s_structural.polish_axis` does for a pair, stopped at
0.7255777 on grasp 234 from the branch and bound's point at rtol 3e-2; the pattern search reaches
0.7255515 in 33 batched SOCPs.)  All in the search's centred, scaled frame.
"""

from __future__ import annotations

import numpy as np

from . import _rho_s_structural as st

__all__ = ["axis_set", "descend_on_axis"]


def axis_set(D: st.StructuralData, phi: np.ndarray, eps: np.ndarray, x: np.ndarray, tol: float = 1e-6) -> np.ndarray:
    """The hard contacts whose motion ``delta_i`` vanishes (``< tol``, scaled frame) at the point
    ``(eps, phi, x)`` (centroid translation, unit rotation, offsets (m, 2)): (m,) bool."""
    return st._axis_hits(D, phi, eps, x, tol)


def descend_on_axis(D: st.StructuralData, S: np.ndarray, phi: np.ndarray, cap: float, *, step: float = 0.02,
                    min_step: float = 1e-9, max_rounds: int = 200):
    r"""A local minimum over unit rotation directions of :math:`v_S(\varphi)`, the least radius of a
    consistent motion that rotates about an axis parallel to :math:`\varphi` through the moved contacts
    ``S`` (:func:`graspkit._rho_s_bound.axis_v`: at a fixed direction an SOCP with an interior), by a
    pattern search from ``phi``: the eight directions at angle ``step`` around the current one (one
    batched SOCP), a move to the best when it is lower (and ``step`` x 1.5), else ``step`` x 0.3,
    until ``step < min_step``.  Returns ``(value, phi)`` (scaled; ``inf`` when ``v_S`` is infeasible
    below the cap at ``phi``)."""
    from . import _rho_s_bound as bd

    S = np.asarray(S, dtype=bool)
    phi = np.asarray(phi, dtype=float) / np.linalg.norm(phi)
    best = float(bd.axis_v(D, phi[None], S, cap)[0][0])
    if not np.isfinite(best):
        return best, phi
    ang = np.arange(8) * (np.pi / 4)
    ring = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    for _ in range(max_rounds):
        if step < min_step:
            break
        B = st.tangent_basis(phi[None])[0]
        Pn = phi + step * ring @ B.T
        Pn /= np.linalg.norm(Pn, axis=1, keepdims=True)
        v = bd.axis_v(D, Pn, S, cap)[0]
        k = int(np.argmin(v))
        if v[k] < best:
            best, phi = float(v[k]), Pn[k]
            step *= 1.5
        else:
            step *= 0.3
    return best, phi
