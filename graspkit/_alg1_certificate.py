r"""A proven verdict for Algorithm 1 on planar faces (paper 003, eq. 40; :func:`graspkit.robustness.zeta_star`
with ``certify``).

Algorithm 1's value is attained, so it proves *not force-closure* whenever it is ``>= 0``; but it is a
local search over the unit motions, so a *force-closure* verdict (``zeta* < 0``) rests on not having
missed a consistent motion.  The verdict "force-closure for every placement within rho" is the
statement :math:`\rho < \rho^s`, which a certified lower bound of :math:`\rho^s` proves:

* motions without rotation have the same margins at every point of a planar face, so they are
  inconsistent exactly when they are at the nominal contacts: the certified bracket of
  :func:`graspkit.closure.force_closure` on the nominal grasp covers them;
* for a rotation direction :math:`\hat\varphi`, :mod:`graspkit._rho_s_structural`'s ``v(phi)`` is the
  smallest radius admitting a consistent motion, and the branch and bound of
  :func:`graspkit._rho_s_bound.certify` over spherical caps of directions lower-bounds it on every cap;
  run with the cap ``rho`` it stops as soon as every cap's bound reaches ``rho`` (proven), or at the
  first motion consistent within ``rho`` (Algorithm 1 was wrong: that motion, polished, is returned).

The cost is that of the branch and bound: a few solves far below :math:`\rho^s`, many near it (on
the wedge of Example 1, :math:`\rho^s = 2.5`: tens of solves at ``rho = 1``, hundreds at 2, thousands
at 2.49); ``certify_budget`` bounds it, and the verdict is then reported unproven.  Curved regions have
no such bound (their normal varies over the region) and are refused.

A positive value is bracketed as well (:func:`_value_certified`): :mod:`graspkit._alg1_value_bound` bounds
:math:`\zeta^*` from above by a branch and bound over the rotation directions to the same relative
tolerance, and where it attains more than Algorithm 1 did, that motion, polished, is the answer.  At
``rho = 0`` the value of either sign is bracketed by the nominal grasp's certified bracket
(:func:`graspkit.closure.force_closure` with ``bracket_rtol`` the same tolerance).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Sequence

import numpy as np

from . import robustness as rb
from ._checks import check_positive
from .closure import force_closure
from .contact_regions import PlanarRegion
from .errors import SpecError

__all__ = ["check_certify", "certified"]


def check_certify(certify: Any, regs: Sequence[Any], what: str) -> float:
    """``certify``: a relative tolerance in (0, 1), and only where the branch and bound applies."""
    certify = check_positive(certify, "certify")
    if certify >= 1.0:
        raise SpecError(f"certify: a relative tolerance must be < 1, got {certify!r}")
    curved = [i for i, r in enumerate(regs) if not isinstance(r, PlanarRegion)]
    if curved:
        raise SpecError(f"certify: {what} needs every region on a planar face; contacts[{curved[0]}] "
                        "is on a curved surface")
    return float(certify)


def _attained(P, rho: float, res) -> tuple[bool, float]:
    """Whether the returned motion and offsets attain ``min_i zeta_i >= -tolerance`` with every offset
    within ``rho`` (re-evaluated from the coefficients), and that minimum."""
    x = np.asarray(res.offsets, dtype=float)
    z = rb._values(P, rb._coefficients(P, res.motion[None]), x[None, :, 0], x[None, :, 1])[0]
    inside = bool(np.all(np.hypot(x[:, 0], x[:, 1]) <= rho * (1 + 1e-12) + 1e-15))
    return inside and float(z.min()) >= -res.tolerance, float(z.min())


def _seed_directions(P, res) -> np.ndarray:
    """Rotation directions whose ``v`` starts the branch and bound's upper bound: the answer's and the
    structural seeds' (a consistent motion Algorithm 1 missed is most likely near them)."""
    cands = [res.motion[3:]] + [s[3:] for k, v in P.seeds.items() if isinstance(k, tuple) and k[0] == "structural"
                                 for s in v]
    keep = [c / np.linalg.norm(c) for c in cands if np.linalg.norm(c) > 1e-12]
    return np.array(keep).reshape(-1, 3)


def _value_certified(P, rho: float, res, rtol: float, budget: int):
    """A positive ``res`` with its value bracketed (:func:`graspkit._alg1_value_bound.value_bracket`):
    ``zeta_upper`` and ``value_certified`` set, the bracket appended to ``certificate``; where the branch and
    bound attains more than Algorithm 1 did, that motion polished (the SQP, the joint solver from a small
    starting weight: :func:`graspkit.robustness._small_value_escape`) becomes the answer ("+certify")."""
    from . import _alg1_value_bound as vb

    b = vb.value_bracket(P, rho, res.zeta_star, res.motion, rtol=rtol, max_solves=budget)
    if b.lower > res.zeta_star + res.tolerance:
        G, X = rb._margins(P, b.motion[None], rho)
        cand = (b.motion, float(G.min()), G[0], X[0])
        best, _, _, _ = rb._planar_polish(P, rho, b.motion[None])
        if best is not None and best[1] > cand[1]:
            cand = best
        cand, _ = rb._small_value_escape(P, rho, cand, res.tolerance, "", probe=False)
        res = rb._result(P, rho, res.tolerance, *cand, res.method + "+certify")
    upper = max(b.upper, res.zeta_star)
    done = b.converged and upper <= res.zeta_star * (1.0 + rtol)
    return dataclasses.replace(res, zeta_upper=upper, value_certified=done, certificate=(
        f"; zeta* <= {upper:.9e} (branch and bound over rotation directions, {b.solves} programs"
        + ("" if done else ", budget reached before the relative tolerance") + ")"))


def certified(P, rho: float, res, rtol: float, budget: int):
    """``res`` (a :class:`graspkit.robustness.RobustnessResult` of ``P`` at ``rho``) with its verdict
    proven, or corrected (module docstring); ``rtol`` and ``budget`` go to the branch and bound."""
    from . import _rho_s_bound as bd

    tol = res.tolerance
    fc0 = None
    if rho == 0.0:
        # zeta*(0) is the nominal grasp's force-closure quality: its certified bracket, refined to rtol, bounds
        # the value of either sign
        fc0 = force_closure(rb._grasp_at(P, P.r0), 1.0, random_starts=0, bracket_rtol=rtol)
        upper = max(float(fc0.bracket[1]), res.zeta_star)
        done = upper - res.zeta_star <= rtol * abs(res.zeta_star)
        res = dataclasses.replace(res, zeta_upper=upper, value_certified=done, certificate=(
            f"; zeta* <= {upper:.9e} (the nominal grasp's certified bracket"
            + ("" if done else ", wider than the relative tolerance") + ")"))
    elif res.zeta_star > tol:
        res = _value_certified(P, rho, res, rtol, budget)
    if res.zeta_star >= -tol:
        ok, zmin = _attained(P, rho, res)
        text = (f"attained: min_i zeta_i = {zmin:.6e} at the returned motion and contacts" if ok else
                f"not proven: the returned point gives min_i zeta_i = {zmin:.6e}")
        return dataclasses.replace(res, verdict_certified=ok, certificate=text + res.certificate)
    if fc0 is None:
        fc0 = force_closure(rb._grasp_at(P, P.r0), 1.0, random_starts=0)
    if not fc0.force_closure:  # pragma: no cover - zeta*(rho) >= zeta*(0): Algorithm 1 cannot say otherwise
        return dataclasses.replace(res, verdict_certified=False,
                                   certificate="not proven: the nominal grasp is not certified force-closure")
    if rho == 0.0:
        return dataclasses.replace(res, verdict_certified=True, certificate=(
            f"the nominal grasp's certified bracket: zeta* <= {res.zeta_upper:.9e}"))
    D = rb._structural_data(P)
    b = bd.certify(D, rho / D.L, rtol=rtol, max_solves=budget, seeds=_seed_directions(P, res),
                   stop_when_attained=True)
    if math.isfinite(b.upper) and b.upper <= rho:
        # a motion consistent within rho that Algorithm 1 missed: its value at rho is >= 0
        u = np.concatenate([b.eps, b.phi])
        u = u / np.linalg.norm(u)
        G, X = rb._margins(P, u[None], rho)
        cand = (u, float(G.min()), G[0], X[0])
        # polished as Algorithm 1 polishes its starts (the SQP, and the joint solver where it does not
        # converge); the value is attained, a local maximum from this start
        best, _, left, _ = rb._planar_polish(P, rho, u[None])
        polished = ([best] if best is not None else []) + [rb._ascend(P, w, rho, 200, 1e-15 * P.scale) for w in left]
        for c in polished:
            if c[1] > cand[1]:
                cand = c
        out = rb._result(P, rho, tol, *cand, res.method + "+certify")
        ok, _ = _attained(P, rho, out)
        return dataclasses.replace(out, verdict_certified=ok, certificate=(
            f"corrected: the branch and bound found a motion consistent within rho (it needs {b.upper:.6g}); "
            f"Algorithm 1 had returned zeta* = {res.zeta_star:.6e}"))
    lower = float(b.lower)
    if b.converged and lower >= rho:
        return dataclasses.replace(res, verdict_certified=True, rho_s_lower=lower, certificate=(
            f"no motion is consistent within rho: rho^s >= {lower:.6g} (branch and bound, {b.solves} solves), "
            "and the nominal grasp is certified force-closure"))
    return dataclasses.replace(res, verdict_certified=False, rho_s_lower=lower, certificate=(
        f"not proven: the branch and bound stopped after {b.solves} solves at rho^s >= {lower:.6g} < rho"))
