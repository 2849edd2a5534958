r"""The structural direct method for :math:`\rho^s` on planar faces (paper 003, Algorithm 2 without bisection).

Write a motion ``u = [epsilon; phi]`` and a contact on its planar face ``r = r_0 + x_1 o + x_2 t``.  For a
fixed rotation ``phi`` every :math:`\zeta_i` of the four contact models is jointly concave in
``(epsilon, x_i)`` (see :mod:`graspkit.robustness`), and the constraint :math:`\zeta_i \ge 0` is
invariant under positive scaling of ``u``.  Hence, for a unit rotation direction :math:`\hat\varphi`,

.. math::

    v(\hat\varphi) = \min\ t \quad\text{s.t.}\quad \exists\,\varepsilon\in\mathbb R^3,\ x_i\in\mathbb R^2:\
    \|x_i\| \le t,\ \zeta_i(\varepsilon, \hat\varphi, x_i) \ge 0\ \ (i = 1..m)

is a second-order-cone program (``+inf`` when infeasible), and when the nominal grasp is force-closure
(no consistent pure translation; on planar faces a translation does not see the contact positions)
:math:`\rho^s = \min_{\hat\varphi\in S^2} v(\hat\varphi)`.

Each contact constraint is written as one second-order cone :math:`a \ge \|y\|` with
``a = d_n`` and ``y = (mu d_o, mu d_t, mu_s d_s)`` (``mu = 0`` for a frictionless contact, ``mu_s = 0``
for a hard one and for the friction part of the soft linear model, whose torsion part
:math:`d_n \ge \mu_s |d_s|` is the two linear constraints :math:`d_n \mp \mu_s d_s \ge 0`), and
:math:`\|x_i\| \le t` as another cone.  The barrier :math:`-\log(a^2 - \|y\|^2)` (domain ``a > 0``)
is the standard self-concordant barrier of the cone (parameter 2; for ``y = 0`` it is
:math:`-2\log a`).

Solver (all problems of a batch at once, numpy only)
----------------------------------------------------
A log-barrier path-following Newton method on ``z = (epsilon, t, x_1..x_m)`` in a centred frame of
unit size (lengths divided by ``L = max_i ||r_0i - c||``, ``c`` the centroid of the nominal
contacts; ``epsilon`` is then the translation of the centroid).  The Newton system is
block-arrow (each ``x_i`` couples only with ``epsilon`` and ``t``): the ``x_i`` blocks (2 x 2) are
eliminated by a Schur complement, leaving a 4 x 4 system per problem.  The Hessian of every barrier term
:math:`-\log s` is :math:`\nabla s\nabla s^T/s^2 - \nabla^2 s/s` with a constant :math:`\nabla^2 s`
(:math:`\delta_i` is affine at a fixed rotation), so the blocks of the Schur complement are built
directly (batched outer products and one contraction over the contacts, no per-contact 6 x 6
Hessians), and the line search evaluates its trial steps several at a time (every argument is a
polynomial in the step length): the same Newton iterates, in fewer numpy calls.  Phase 1 maximises ``w``
subject to :math:`d_n - w \ge \|y\|`, :math:`\|x_i\| \le T` (``T`` the cap, slightly above the upper
end of the search) from ``epsilon = 0, x = 0``; as soon as ``w > 0`` the point is strictly feasible
for phase 2 (``min t``); when the barrier bound :math:`w^* \le w + 2\nu\tau` is negative the
problem is infeasible below the cap (``v > T``, reported ``inf``).  Phase 2 follows the central
path to ``tau_min``: the returned ``t`` is attained by a strictly feasible point and
:math:`t - v \le 2\nu\tau_{min}` (in scaled units), with :math:`\nu` the barrier parameter.
A ball :math:`\|\varepsilon\| \le E` (``E = 1e3`` scaled units) keeps phase 1 bounded; it is
inactive at every solution met (it would bind only for a grasp within rounding of admitting a pure
translation).

Rounding: the search is sensitive to the last bit of the coarse solutions (one ulp more on every Newton
step of the batched barrier moved the returned ``phi`` by up to 7e-6 and values by 1.5e-12 on seeded
grasps 0-99, and changed iteration counts: the joint local solves start from them), so the line searches'
shortcuts perform the same floating-point operations, bit for bit: ``fun(0)`` from the current arguments,
the trials in a contact-major layout whose contact sums follow numpy's order for a last axis
(:func:`_sum_contacts`), later trials on the problems still searching only (each problem's value depends on
its own data).  The BLAS products and solves keep their shapes: a problem solved in a smaller batch may
differ by an ulp (tests/test_structural_search_speed.py), so the compaction policy is part of the result.
Cheaper forms of the same operations (tests/test_structural_exact_forms.py): the constant Hessian blocks built
from the gradient columns (the 27 entries used, formed once per batch for a uniform ``gamma``), per-contact
columns and contact-major sums from ``WIDE_BATCH`` problems on (a trailing broadcast over 3 to 6 columns
costs several times more per element), and in :func:`refine` the parts at ``g + dg`` of a step every problem
took whole reused by the next step.

Degenerate directions: when the best placement puts a contact exactly on the rotation axis
(:math:`\delta_i = 0`, at the apex of its cone) the feasible set has an empty interior and
:math:`w^* = 0`.  Phase 1 then ends with :math:`-2\nu\tau \le w \le 0` at ``tau_stall = 1e-10``; such a
problem is solved relaxed, :math:`\zeta_i \ge -r` with :math:`r \le 3\nu\tau_{stall}` (scaled units),
which can only lower ``v`` (the relaxation is reported in ``VSolution.relax``).  These are slow
(hundreds of Newton steps) and their coarse values are poor.

Search over the sphere
----------------------
1. Sample: a deterministic Fibonacci lattice of ``samples`` directions plus ``circle_points``
   directions on each great circle :math:`\hat\varphi^Tn_i = 0` of a contact with friction (there
   the in-face offset stops turning the sliding motion and ``v`` has V-shaped valleys: on the wedge
   the optimum lies on such a circle, which the lattice alone sees only from the walls).
2. Screen: every model has :math:`\zeta_i \le d_n`, so the frictionless relaxation is a closed-form
   lower bound of ``v`` (:func:`relaxed_lower_bound`, Farkas' lemma over the generators of
   :math:`\{y\ge0: \sum y_in_i = 0\}`, enumerated once); directions whose bound exceeds the cap are
   dropped unsolved (on the wedge at kappa = 1: 195 of the 300 + 48 with the cap 1.05 rho^U of
   :func:`graspkit.robustness._structural_seed`).  A second bound relaxes each cone with friction to
   ``friction_sides`` half-spaces :math:`d_n \ge \mu\,\xi^T(d_o, d_t)` (:func:`friction_lower_bound`, the
   same Farkas argument over the generators of its rows, enumerated once per grasp when there are at
   most ``max_friction_rows`` rows); the directions it proves infeasible below the cap (even with the
   relaxation phase 1 may apply, ``zeta_i >= -3 nu tau_stall``) keep their place among the neighbours
   with ``v = inf``, unsolved (on the wedge: 93 of the remaining 153, whose phase-1 solves cost a third
   of the coarse step; the answer is the same, tests/test_structural_speed.py).
3. Coarse: ``v`` of the rest by the batched barrier to ``coarse_tau``.
4. Local: the sample points that are minima of ``v`` among their ``neighbours`` nearest sample
   points (the best ``n_local``) are refined together by a *joint* barrier Newton method over
   ``(epsilon, w, t, x)`` with ``phi = phi_0 + B w`` (``B`` a basis of the tangent plane at ``phi_0``,
   re-centred at every barrier stage, steps in ``w`` limited to ``trust``): a local solve of the full
   non-convex problem :math:`\min\max_i\|x_i\|` s.t. :math:`\zeta_i(u, x_i) \ge 0`, started from the
   convex solutions; its Hessian is made positive definite by a shift of its Schur complement.
   Candidates that cannot come near the best current (attained) value are abandoned (heuristic).
   When the best candidate does not converge (it does not reach ``tau_min``, or it left a barrier stage
   uncentred after ``stage_limit`` steps: a creeping approach to a degenerate point, grasps 17 and 23),
   the local solves are restarted once from convex solutions centred to ``retry_tau``.
5. Final: ``v`` is re-solved at the refined directions by the convex method (warm started), to
   ``tau_min``.
6. Degenerate and stalled minima (:func:`_polished`).  (a) For each pair of hard contacts, rotations
   about an axis through both (:func:`pair_axis_starts`: directions near their chord, solved by
   :func:`graspkit._rho_s_bound.axis_v` with both held on the axis, an SOCP with an interior; pairs whose
   closed-form bound over the whole swing cap exceeds the best value are skipped, and so are those whose nine
   directions :func:`held_axis_infeasible` proves all inconsistent: the wedge's only pair); those within
   ``axis_slack`` of the best value are polished by :func:`polish_axis` (SLSQP over the offsets, the axis
   being the line through the two moved contacts, so they stay at the apex exactly).  (b) When the
   joint solve of the best candidate did not converge, :func:`polish` (SLSQP on the full problem with the
   smooth form of the cones) from it.  Each polished direction is re-solved by :func:`attained_v` (the
   barrier, and ``axis_v`` for the contacts found on the axis) and kept only when its point has every
   ``zeta_i >= -1e-12`` recomputed at the explicit positions.  Nothing is random.

   Such minima are needles: on grasp 17 (below) v is 0.748 at the minimiser and above 3.8 at every sample
   direction within the swing cap of the pair, so no screen on the sample can decide which pairs to try;
   every pair not excluded by the certified closed-form bound costs one batched axis SOCP (9 directions,
   at most 60 Newton steps a phase, stopped once its bound passes ``(1 + axis_slack)`` times the best
   value).  Measured (bench/bench_rho_s_bound.py --step6): the wedge about 1.1x (one pair, infeasible
   axis; its SOCPs are now skipped by the held-axis screen), random grasps of up to 5 hard contacts 1.1-1.6x the
   search without step 6.

   (c) Then (``more_axis_starts``, the default), screened with the best value ``b`` so far: pairs whose axis
   leans far from their chord (:func:`wide_pair_starts`: rings at 0.6 and 0.9 of the swing, polished by
   :func:`polish_axis`), and three or more hard contacts on the axis (:func:`line_axis_starts`: the sets
   whose nominal points a line can pass within ``b`` of, :func:`line_sets` (the smallest altitude of each
   triple at most ``2 b``), started from their best-fit line and a ring round it, solved by ``axis_v``
   with the set held, polished by :func:`graspkit._rho_s_line.polish_line`), each re-solved by
   :func:`attained_v` with its set held and kept only when lower.  Their directions pass two closed-form
   screens before any SOCP: the pair screen of :func:`pair_axis_starts` (for a set, over the swing cap of
   its farthest pair) and :func:`held_axis_infeasible` (one contact row against one held contact's
   disc).  Seeded grasp 234 at kappa 1 (three contacts on the axis): 2.044 -> 0.7255513043 (certified
   [0.725550583, 0.725551306]); grasp 415 (a pair leaning 16 degrees): 4.6004175 -> 3.5784110316; both
   were found before only by the branch and bound fallback of the caller's check.  On the wedge (two hard
   contacts) the step costs its screens only (about 0.5 ms).

   The three SLSQP polishes get the analytic Jacobians of their constraints (:class:`_SmoothCones` and the
   chain rule through the motion: :func:`_smooth_cones`, :func:`_axis_constraints`,
   :func:`graspkit._rho_s_line._line_constraints`; tests/test_structural_polish_jacobians.py checks them
   against central differences); SLSQP formed them before by forward differences, which on seeded grasp 103 (7
   contacts, kappa 1, the cap of :func:`graspkit.robustness._structural_seed`) were 0.86 s of the search's
   1.3 s.  A polish counts as converged when SLSQP succeeds or stops at a KKT point (:func:`_slsqp_converged`:
   with exact Jacobians SLSQP may end its line search at a minimum reached to rounding).  Measured against
   75eecd1 (one BLAS thread, best of 3): the search on grasps 103, 150, 199 1.22-1.26, 1.04-1.07, 0.95 s ->
   0.62-0.67, 0.68, 0.74-0.76 s; ``rho_s`` of them 1.44, 1.24, 1.36 -> 0.81, 0.90, 1.10 s, and of grasp 104 at
   kappa 1 3.1 -> 0.61 s (its polish now converges, so no Brent run).  The polished points move in the last
   digits: on seeded grasps 0-299 at kappa 1 and 2 (``rho_s``, 1000 samples) 577 of 600 values equal bit for
   bit, 17 lower and 6 higher, all within 1e-12 relative but grasp 103 at kappa 1 (5.0e-10 lower) and 104
   (3.9e-11 lower); the same check rounds.

Global optimality is not certified: the result is the best local minimum reached from the sample.
Every returned value is an upper bound of :math:`\rho^s` attained by an explicit consistent motion
and contact placement (checked by the caller).  Against a search 10 times denser (4000 + 240 per
circle, 12 local solves) on 15 random force-closure grasps of 3-7 contacts of all four models, the
defaults without step 6 agreed to 1e-7 on 13; on the 2 others (grasps 17 and 23 of
:func:`graspkit.testing.seeded_planar_face_grasp`) the local solve of the best candidate did not converge
and both were wrong: 1.598 and 0.73759 against the certified brackets [0.747759, 0.747827] (a rotation about
an axis through two moved hard contacts, which no strictly feasible point attains) and [0.716935,
0.716979] of :func:`graspkit._rho_s_bound.certify`.  Step 6 reaches 0.747821 and 0.716972 (refined) and
changes none of the 13 others.  When ``SearchResult.refined`` is False the caller
(:func:`graspkit.robustness.rho_s`) also runs Brent's method and keeps the smaller value.

The caller also checks the value (``rho_s(..., check=True)``, the default): Algorithm 1 at 0.999 times it;
the rotation of a consistent motion found there seeds a new local solve (``search(..., seeds=...)`` with
``samples = circle_points = 0``).  Audit (bench/check_rho_s_structural.py, seeded grasps 0-99 at kappa 1 and 2,
65 with rho^s > 0): with the default 1000 samples no value too high, neither by Algorithm 1 at 0.999 rho^s
nor against 5000 samples; with 300 samples only grasp 59 (1.2291539, a consistent motion exists at 1.2046;
1000 and 5000 give 1.1916282), which the check corrects in one round.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ._wrench_sets import _sphere_points

__all__ = ["StructuralData", "structural_data", "solve_v", "search", "fibonacci_sphere", "SearchResult", "polish",
           "CurveContinuation",
           "polish_axis", "pair_axis_starts", "wide_pair_starts", "line_sets", "line_axis_starts",
           "held_axis_infeasible", "attained_v"]

E_BALL = 1e3


@dataclass(frozen=True, eq=False)
class StructuralData:
    """Scaled, centred data of a grasp on planar faces (``m`` contacts).

    ``R0 = (r0 - c) / L``; ``mus = mu_s / L``; ``soc_mu_s`` the torsion weight inside the cone (elliptic
    model only); ``spin_lin`` marks the soft linear contacts (two extra linear constraints)."""

    n: np.ndarray  # (m, 3)
    o: np.ndarray
    t: np.ndarray
    R0: np.ndarray
    mu: np.ndarray  # (m,)
    soc_mu_s: np.ndarray
    lin_mu_s: np.ndarray
    spin_lin: np.ndarray  # bool (m,)
    c: np.ndarray
    L: float
    rays: np.ndarray | None = None  # (V, m): generators of {y >= 0 : N^T y = 0} (the screen), or None
    # the friction screen (friction_lower_bound): contact (J,) and in-face direction (J, 2) of each relaxed
    # row, the generators (V, J) of {y >= 0 : sum_j y_j N_j = 0} and their residuals |sum_j y_j N_j| (V,)
    frow: np.ndarray | None = None
    fxi: np.ndarray | None = None
    frays: np.ndarray | None = None
    fres: np.ndarray | None = None

    @property
    def m(self) -> int:
        return int(self.n.shape[0])

    @property
    def nu(self) -> float:
        """Barrier parameter of phase 2 (cones 2 each, linear 1 each, the epsilon ball 2)."""
        return float(4 * self.m + 2 * int(self.spin_lin.sum()) + 2)


def structural_data(r0, n, o, t, code, mu, mu_s) -> StructuralData:
    """From contact positions (m, 3), frames, model codes (0 frictionless, 1 hard, 2 soft elliptic,
    3 soft linear) and friction coefficients (``mu_s`` in length units)."""
    r0 = np.asarray(r0, dtype=float)
    c = r0.mean(axis=0)
    L = float(np.max(np.linalg.norm(r0 - c, axis=1)))
    if not L > 0:
        L = 1.0
    code = np.asarray(code)
    mu = np.where(code == 0, 0.0, np.asarray(mu, dtype=float))
    ms = np.asarray(mu_s, dtype=float) / L
    n = np.asarray(n, float)
    o, t = np.asarray(o, float), np.asarray(t, float)
    frow, fxi, frays, fres = _friction_screen_data(n, o, t, mu)
    return StructuralData(
        n=n, o=o, t=t, R0=(r0 - c) / L, mu=mu,
        soc_mu_s=np.where(code == 2, ms, 0.0), lin_mu_s=np.where(code == 3, ms, 0.0), spin_lin=code == 3, c=c, L=L,
        rays=_normal_rays(n) if len(n) <= max_screen_contacts else None,
        frow=frow, fxi=fxi, frays=frays, fres=fres,
    )


max_screen_contacts = 14
#: the friction screen relaxes each cone with friction to the most half-spaces of ``friction_sides`` that keep
#: the rows at most ``max_friction_rows`` (the enumeration of the generators grows as rows^4), else it is skipped
friction_sides = (4, 3, 2)
max_friction_rows = 16


def _friction_screen_data(n, o, t, mu):
    r"""Rows of the polyhedral relaxation of :func:`friction_lower_bound`: one per frictionless contact
    (:math:`\xi = 0`) and ``k`` per contact with friction (:math:`\xi` at ``k`` equal angles on the unit
    circle, ``k`` from ``friction_sides``), with the generators of :math:`\{y\ge0: \sum_j y_jN_j = 0\}`,
    :math:`N_j = n_i - \mu_i(\xi_1o_i + \xi_2t_i)` (:func:`_cone_generators`) and their residuals.
    ``(None,) * 4`` when there are too many rows or no friction (the frictionless screen is the bound then)."""
    fric = mu > 0
    nf = int(fric.sum())
    fits = [k for k in friction_sides if (len(mu) - nf) + k * nf <= max_friction_rows]
    if not nf or not fits:
        return None, None, None, None
    k = fits[0]
    th = 2 * np.pi * np.arange(k) / k
    circle = np.column_stack([np.cos(th), np.sin(th)])
    frow = np.concatenate([np.full(k if f else 1, i) for i, f in enumerate(fric)])
    fxi = np.concatenate([circle if f else np.zeros((1, 2)) for f in fric])
    N = n[frow] - mu[frow, None] * (fxi[:, 0:1] * o[frow] + fxi[:, 1:2] * t[frow])
    rays = _cone_generators(N)
    return frow, fxi, rays, np.linalg.norm(rays @ N, axis=1)


def _cone_generators(N: np.ndarray, tol: float = 1e-10) -> np.ndarray:
    r"""Generators (V, J) of the cone {y >= 0 : sum_j y_j N_j = 0} (rows N (J, 3)), each scaled to sum 1:
    the extreme rays, of supports of 2..4 rows (as :func:`_normal_rays`).  On a 4-row support the
    solution of :math:`\sum_k y_kN_k = 0, \sum_k y_k = 1` is the generalised cross product of the four
    rows (Cramer's rule: :math:`y_k \propto (-1)^k\det` of the other three) over its sum, a ray when
    all four have one sign.  Any of them is a valid Farkas multiplier; a missed one would only weaken
    the bound."""
    J = len(N)
    out = [_cone_generators_k(N, k, tol) for k in (2, 3)]
    subs = _subsets(J, 4)
    # the coordinates (S,) of the four rows of each subset; u . (v x w) as _cross forms v x w, summed in the order
    # of numpy's sum over a last axis of 3 (from 0), with the products v x w shared by two minors formed once
    a, b, c, d = ([N[subs[:, k], j] for j in range(3)] for k in range(4))

    def cross(v, w):
        return v[1] * w[2] - v[2] * w[1], v[2] * w[0] - v[0] * w[2], v[0] * w[1] - v[1] * w[0]

    def dot(u, q):
        return 0.0 + u[0] * q[0] + u[1] * q[1] + u[2] * q[2]

    cd = cross(c, d)
    minors = np.stack([dot(b, cd), -dot(a, cd), dot(a, cross(b, d)), -dot(a, cross(b, c))], axis=1)  # (S, 4)
    total = minors.sum(1)  # = -+ det [N_S^T; 1^T]
    scale = np.prod(np.sqrt(1.0 + (N**2).sum(-1))[subs], axis=1)  # per row once (the same values)
    ok = np.abs(total) > 1e-9 * scale
    y = minors[ok] / total[ok, None]
    good = y.min(1) > tol
    full = np.zeros((int(good.sum()), J))
    np.put_along_axis(full, subs[ok][good], y[good], axis=1)
    out.append(full)
    return np.vstack(out)


_SUBSETS: dict[tuple[int, int], np.ndarray] = {}


def _subsets(J: int, k: int) -> np.ndarray:
    """The ``k``-element subsets of ``range(J)`` as rows (S, k), cached."""
    import itertools

    hit = _SUBSETS.get((J, k))
    if hit is None:
        hit = _SUBSETS[(J, k)] = np.array(list(itertools.combinations(range(J), k)), dtype=int).reshape(-1, k)
    return hit


def _cone_generators_k(N: np.ndarray, k: int, tol: float) -> np.ndarray:
    """The generators of :func:`_cone_generators` with a support of ``k`` rows (least squares on the
    ``k``-row subsets of full column rank), shape (V, J)."""
    J = len(N)
    subs = _subsets(J, k)
    if len(subs) == 0:
        return np.zeros((0, J))
    b = np.array([0.0, 0.0, 0.0, 1.0])
    A = np.concatenate([np.swapaxes(N[subs], 1, 2), np.ones((len(subs), 1, k))], axis=1)  # (S, 4, k)
    G = np.swapaxes(A, 1, 2) @ A
    ok = np.linalg.det(G) > tol * np.prod(np.einsum("sii->si", G), axis=1)  # full column rank
    if not ok.any():
        return np.zeros((0, J))
    A, G, subs = A[ok], G[ok], subs[ok]
    y = np.linalg.solve(G, (np.swapaxes(A, 1, 2) @ b)[..., None])[..., 0]
    good = (np.abs(A @ y[..., None] - b[:, None])[..., 0].max(1) < 1e-9) & (y.min(1) > tol)
    full = np.zeros((int(good.sum()), J))
    np.put_along_axis(full, subs[good], y[good], axis=1)
    return full


def _normal_rays(n: np.ndarray, tol: float = 1e-10) -> np.ndarray:
    """Generators (V, m) of the cone {y >= 0 : sum_i y_i n_i = 0}, each scaled to sum 1.

    Every extreme ray has a support of at most 4 contacts (rank of [n^T; 1^T]), so the supports of
    2..4 contacts are enumerated, solving [n_S^T; 1^T] y_S = (0, 0, 0, 1) for each (batched)."""
    import itertools

    m = len(n)
    out = []
    b = np.array([0.0, 0.0, 0.0, 1.0])
    for k in range(2, 5):
        subs = np.array(list(itertools.combinations(range(m), k)), dtype=int)
        if subs.size == 0:
            continue
        A = np.concatenate([np.swapaxes(n[subs], 1, 2), np.ones((len(subs), 1, k))], axis=1)  # (S, 4, k)
        G = np.swapaxes(A, 1, 2) @ A
        sv = np.linalg.svd(G, compute_uv=False)
        ok = sv[:, -1] > tol * sv[:, 0]
        if not ok.any():
            continue
        A, subs = A[ok], subs[ok]
        y = np.linalg.solve(np.swapaxes(A, 1, 2) @ A, (np.swapaxes(A, 1, 2) @ b)[..., None])[..., 0]
        ok = (np.abs(A @ y[..., None] - b[:, None])[..., 0].max(1) < 1e-9) & (y.min(1) > tol)
        for sub, yy in zip(subs[ok], y[ok]):
            full = np.zeros(m)
            full[sub] = yy
            out.append(full)
    return np.array(out).reshape(-1, m)


def relaxed_lower_bound(D: StructuralData, phi: np.ndarray) -> np.ndarray:
    r"""A lower bound of v(phi) (scaled units), shape (N,): the frictionless relaxation.

    Every model has :math:`\zeta_i \le d_n = n_i^T\varepsilon + c_i + a_i^Tx_i`, so v is at least the smallest
    ``T`` for which :math:`n_i^T\varepsilon + c_i + T\|a_i\| \ge 0` has a solution; by Farkas' lemma that is
    :math:`\max_y -\sum y_i c_i / \sum y_i \|a_i\|` over the generators ``y`` of
    :math:`\{y\ge 0: \sum y_i n_i = 0\}` (``inf`` when a generator has ``sum y_i ||a_i|| = 0`` and
    ``sum y_i c_i < 0``).  ``-inf`` (no bound) when the generators were not enumerated."""
    if D.rays is None or len(D.rays) == 0:
        return np.full(len(phi), -np.inf)
    c0 = np.einsum("nmk,mk->nm", _cross(phi[:, None, :], D.R0[None]), D.n)
    na = np.hypot(phi @ D.t.T, phi @ D.o.T)
    num = -(c0 @ D.rays.T)
    return _farkas_max(num, na @ D.rays.T)


def friction_lower_bound(D: StructuralData, phi: np.ndarray, relax: float = 0.0) -> np.ndarray:
    r"""A lower bound of v(phi) (scaled units), shape (N,): the polyhedral relaxation of the cones.

    Every model has :math:`\zeta_i \le d_n - \mu_i\|(d_o, d_t)\| \le d_n - \mu_i\,\xi^T(d_o, d_t)` for every unit
    :math:`\xi`, so with the rows ``j = (i, xi)`` of ``D`` (``xi = 0`` for a frictionless contact) each
    :math:`N_j^T\varepsilon + c_j + g_j^Tx_i \ge -r` (``r = relax``: every :math:`\zeta_i \ge 0` relaxed to
    :math:`\ge -r`) must hold with :math:`\|x_i\| \le v`, hence :math:`c_j + r + v\|g_j\| \ge -N_j^T\varepsilon`
    (each row choosing its own :math:`x_i`: a further relaxation).  By Farkas' lemma over the generators
    ``y`` of :math:`\{y\ge0: \sum_j y_jN_j = 0\}`,
    :math:`v \ge -\sum_j y_j(c_j + r) / \sum_j y_j\|g_j\|` (``inf`` when the denominator vanishes and the
    numerator is positive), here less :math:`E\,|\sum_j y_jN_j| / \sum_j y_j\|g_j\|` for the rounding of the
    generators (``E`` the radius of the epsilon ball of the barrier problems, which holds every
    translation they consider).  ``-inf`` (no bound) when ``D`` has no friction rows."""
    if D.frays is None or len(D.frays) == 0:
        return np.full(len(phi), -np.inf)
    i, xi = D.frow, D.fxi
    mu = D.mu[i]
    pr = _cross(phi[:, None, :], D.R0[None])  # phi x R0, (N, m, 3)
    a0 = np.einsum("nmk,mk->nm", pr, D.n)[:, i]
    bo = np.einsum("nmk,mk->nm", pr, D.o)[:, i]
    bt = np.einsum("nmk,mk->nm", pr, D.t)[:, i]
    pn, po, pt = (phi @ D.n.T)[:, i], (phi @ D.o.T)[:, i], (phi @ D.t.T)[:, i]
    c = a0 - mu * (xi[:, 0] * bo + xi[:, 1] * bt) + relax
    # x-gradient of d_n - mu xi . (d_o, d_t): (-phi.t, phi.o) - mu (xi_1 (0, -phi.n) + xi_2 (phi.n, 0))
    g = np.hypot(-pt - mu * xi[:, 1] * pn, po + mu * xi[:, 0] * pn)
    num = -(c @ D.frays.T) - E_BALL * D.fres
    return _farkas_max(num, g @ D.frays.T)


def _farkas_max(num: np.ndarray, den: np.ndarray) -> np.ndarray:
    """Row maxima (N,) of the Farkas bounds ``num / den`` (N, V), ``inf`` where ``den <= 1e-12`` and ``num > 1e-9``,
    ``-inf`` where ``den <= 1e-12`` otherwise (no bound).  When every ``den > 1e-12`` (the rule on the sample) the
    quotients alone: the same values in fewer passes over the (N, V) arrays."""
    if den.size and den.min() > 1e-12:
        return (num / den).max(1)
    pos = den > 1e-12
    lb = np.where(pos, num / np.where(pos, den, 1.0), np.where(num > 1e-9, np.inf, -np.inf))
    return lb.max(1)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b over the last axis (broadcast), without numpy's cross overhead."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    c0 = a1 * b2 - a2 * b1  # of the broadcast shape and type
    out = np.empty(c0.shape + (3,), dtype=c0.dtype)
    out[..., 0] = c0
    out[..., 1] = a2 * b0 - a0 * b2
    out[..., 2] = a0 * b1 - a1 * b0
    return out


def fibonacci_sphere(k: int) -> np.ndarray:
    """``k`` nearly uniform deterministic points on the unit sphere, shape (k, 3) (Fibonacci lattice)."""
    return _sphere_points(k)


def normal_circles(D: StructuralData, k: int) -> np.ndarray:
    """``k`` directions on each great circle ``phi . n_i = 0`` of a contact with friction (distinct
    normals up to sign), shape (K, 3).  On these circles the in-face offset stops turning the sliding
    motion (``d_s = 0``) and ``v`` typically has a V-shaped valley (it does on the wedge), which a
    uniform sample would only see from its walls."""
    out: list[np.ndarray] = []
    seen: list[np.ndarray] = []
    for i in np.flatnonzero((D.mu > 0) | (D.soc_mu_s > 0) | D.spin_lin):
        nv = D.n[i]
        if any(abs(float(nv @ q)) > 1 - 1e-9 for q in seen):
            continue
        seen.append(nv)
        b = tangent_basis(nv[None])[0]
        th = (np.arange(k) + 0.5) * (2 * np.pi / k)
        out.append(np.cos(th)[:, None] * b[:, 0] + np.sin(th)[:, None] * b[:, 1])
    return np.vstack(out) if out else np.zeros((0, 3))


def tangent_basis(phi: np.ndarray) -> np.ndarray:
    """Orthonormal bases (N, 3, 2) of the planes orthogonal to the unit vectors ``phi`` (N, 3)."""
    k = np.argmin(np.abs(phi), axis=1)
    a = np.zeros_like(phi)
    a[np.arange(len(phi)), k] = 1.0
    b1 = _cross(phi, a)
    b1 /= np.linalg.norm(b1, axis=1, keepdims=True)
    b2 = _cross(phi, b1)
    return np.stack([b1, b2], axis=2)


# ----------------------------------------------------------------------------- the barrier


def _backtrack(fun, dec: np.ndarray, todo: np.ndarray) -> np.ndarray:
    """Batched Armijo backtracking: per problem the first ``alpha`` in 1, 1/2, 1/4, ... (60 halvings)
    with ``fun(alpha) <= fun(0) - alpha dec / 4`` (a finite value), for the problems in ``todo``; 0
    where none is found."""
    f0 = fun(np.zeros(len(dec)))
    alpha = np.ones(len(dec))
    todo = todo.copy()
    for _ in range(60):
        ft = fun(alpha)
        good = np.isfinite(ft) & (ft <= f0 - 0.25 * alpha * dec + 1e-13 * np.abs(f0))
        todo &= ~good
        if not todo.any():
            break
        alpha = np.where(todo, 0.5 * alpha, alpha)
    alpha[todo] = 0.0
    return alpha


_POW2 = np.ldexp(1.0, -np.arange(64))  # the trial step lengths 2^-j


def _backtrack_trials(fun, dec: np.ndarray, todo: np.ndarray, first: int = 4, chunk: int = 4,
                      halvings: int = 60, f0: np.ndarray | None = None, subset: float = 0.0) -> np.ndarray:
    """The step lengths of :func:`_backtrack` (the first ``alpha = 2^-j``, ``j < halvings``, with
    ``fun(alpha) <= fun(0) - alpha dec / 4 + 1e-13 |fun(0)|``, finite; 0 where none), with ``fun``
    evaluated on several trial lengths per call: ``fun(al)`` takes ``al`` of shape (K, 1) (the same length for
    every problem, broadcast against the problems' arrays) and returns (K, N).  The first call evaluates ``0``
    (unless ``f0 = fun(0)`` is given) and the ``first`` longest steps, the next ones ``chunk`` shorter steps each, until every problem in ``todo`` has its step: the
    same steps as one trial per call, in fewer (numpy-overhead bound) calls.

    ``subset > 0``: ``fun(al, idx)`` also evaluates the problems ``idx`` only (returning (K, len(idx)));
    a later call does so when at most ``subset`` times the problems still search (each problem's value
    depends on its own data only, so the steps are the same)."""
    N = len(dec)
    alpha = np.ones(N)
    todo = todo.copy()
    # the Armijo bound f0 - alpha dec / 4 + 1e-13 |f0| (alpha dec / 4 = alpha (dec / 4): scalings by powers of 2)
    qd = 0.25 * dec
    tol = None if f0 is None else 1e-13 * np.abs(f0)
    j = 0
    while j < halvings:
        left = np.flatnonzero(todo)
        if left.size == 0:
            break
        k = min(first if j == 0 else chunk, halvings - j)
        al = _POW2[j:j + k]
        if j > 0 and left.size <= subset * N:
            ft = fun(al[:, None], left)
            good = np.isfinite(ft) & (ft <= f0[left] - al[:, None] * qd[left] + tol[left])
            hit = good.any(0)
            alpha[left[hit]] = al[good.argmax(0)[hit]]
            todo[left[hit]] = False
            j += k
            continue
        if f0 is None:
            A = np.zeros((k + 1, 1))
            A[1:, 0] = al
            ft = fun(A)
            f0, ft = ft[0], ft[1:]
            tol = 1e-13 * np.abs(f0)
        else:
            ft = fun(al[:, None])
        good = np.isfinite(ft) & (ft <= f0 - al[:, None] * qd + tol) & todo
        hit = good.any(0)
        alpha[hit] = al[good.argmax(0)[hit]]
        todo &= ~hit
        j += k
    alpha[todo] = 0.0
    return alpha


def _sum_contacts(q: np.ndarray) -> np.ndarray:
    """``q`` (K, m, N) summed over its contact axis 1 in the order numpy's ``sum`` over a contiguous last axis
    of length ``m`` adds (so equal bit for bit to ``q.transpose(0, 2, 1).sum(-1)``): one by one below 8
    terms, else its pairwise scheme of 8 running sums (numpy's ``pairwise_sum``, blocks up to 128)."""
    m = q.shape[1]
    if m < 8:
        return q.sum(1)  # a middle axis is summed in order, as a last axis of fewer than 8 terms
    if m > 128:
        return np.ascontiguousarray(q.transpose(0, 2, 1)).sum(-1)
    r = [q[:, j].copy() for j in range(8)]
    i = 8
    while i < m - m % 8:
        for j in range(8):
            r[j] += q[:, i + j]
        i += 8
    out = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))
    for i in range(m - m % 8, m):
        out += q[:, i]
    return out


def _contact_sum(q: np.ndarray) -> np.ndarray:
    """``q`` (N, m, k) summed over its contact axis 1, equal bit for bit to ``q.sum(1)`` (numpy adds a middle axis in
    order, from 0), through a contact-major copy whose rows are added whole (a middle-axis sum over a short last
    axis runs numpy's inner loop N m times)."""
    return np.ascontiguousarray(q.transpose(1, 0, 2)).sum(0)


class _Batch:
    """State of N barrier problems.  Local variable layout of contact i: globals ``g`` =
    ``(e0, e1, e2, [w0, w1,] theta)`` (``p`` of them), then ``x_i`` (2)."""

    def __init__(self, D: StructuralData, phi0: np.ndarray, joint: bool):
        self.D = D
        self.N = len(phi0)
        self.joint = joint
        self.p = 6 if joint else 4
        self.phi0 = phi0.copy()
        self.B = tangent_basis(phi0) if joint else None
        self.has_spin = bool(D.spin_lin.any())
        self._NOT = np.stack([D.n, D.o, D.t])  # (3, m, 3)
        # per-problem phase parameters: cone argument d_n - gamma * theta, ball argument beta * theta + T,
        # objective sigma * theta
        self.gamma = np.zeros(self.N)
        self.shift = np.zeros(self.N)  # relaxation zeta_i >= -shift of degenerate problems (see solve_v)
        self.beta = np.ones(self.N)
        self.T = np.zeros(self.N)
        self.sigma = np.ones(self.N)
        self.next_parts = None  # _parts at the point step returned, when known (see step)

    # -- quantities --------------------------------------------------------------------------
    def _phi(self, g):
        """The rotation (..., N, 3) at the variables ``g`` (..., N, p)."""
        if self.joint:
            return self.phi0 + np.einsum("nkj,...nj->...nk", self.B, g[..., 3:5])
        return self.phi0

    def _parts(self, g, x):
        """Cone arguments a (..., N, m), y (..., N, m, 3), spin linear arguments (..., N, m, 2), ball args
        (..., N), at ``g`` (..., N, p) and ``x`` (..., N, m, 2) (leading axes: several points at once)."""
        D = self.D
        e, th = g[..., 0:3], g[..., -1]
        phi = self._phi(g)
        r = D.R0 + x[..., 0:1] * D.o + x[..., 1:2] * D.t  # (..., N, m, 3)
        delta = e[..., None, :] + _cross(phi[..., None, :], r)
        qn = np.einsum("...mk,mk->...m", delta, D.n)
        qo = np.einsum("...mk,mk->...m", delta, D.o)
        qt = np.einsum("...mk,mk->...m", delta, D.t)
        qs = phi @ D.n.T
        a = qn - self.gamma[:, None] * th[..., None] + self.shift[:, None]
        y = np.empty(a.shape + (3,))
        y[..., 0] = D.mu * qo
        y[..., 1] = D.mu * qt
        y[..., 2] = D.soc_mu_s * qs
        if self.has_spin:
            lin = np.empty(a.shape + (2,))
            lin[..., 0] = a - D.lin_mu_s * qs
            lin[..., 1] = a + D.lin_mu_s * qs
        else:  # lin_mu_s = 0: both are a (read only where a contact is soft linear: nowhere)
            lin = np.broadcast_to(a[..., None], a.shape + (2,))
        targ = self.beta * th + self.T
        return a, y, lin, targ, phi, r, e

    def derivatives(self, g, x, tau, parts=None):
        r"""Gradient and Hessian of the barrier objective in blocks: per-contact gradients ``gl``
        (N, m, k) (``k = p + 2``: the ``p`` globals then ``x_i``), the global Hessian summed over the
        contacts and with the objective and epsilon-ball terms ``Hgg`` (N, p, p) and its gradient ``gg``
        (N, p) (the global-only part), the global-x blocks ``Hgx`` (N, m, p, 2) and the x blocks ``Hxx``
        (N, m, 2, 2).  ``parts``: :meth:`_parts` at ``(g, x)`` when known.

        Every barrier term is :math:`-\log s` of a quadratic ``s``, whose Hessian is
        :math:`\nabla s\nabla s^T/s^2 - \nabla^2 s/s`; the constant parts of :math:`\nabla^2 s` are sums of
        outer products too (:math:`2(\nabla a\nabla a^T - \sum_l\nabla y_l\nabla y_l^T)` for a cone), so the
        Hessian of contact ``i`` is :math:`\sum_r W_r v_r v_r^T` plus the bilinear ``(w, x)`` terms of the
        rotation and the ball's diagonal: a few batched products build every block."""
        D = self.D
        N, m, p = self.N, D.m, self.p
        k = p + 2
        a, y, lin, targ, phi, r, e = self._parts(g, x) if parts is None else parts
        ith = p - 1
        spin = self.has_spin
        R = 8 if spin else 6
        pn = phi @ D.n.T
        po = phi @ D.o.T
        pt = phi @ D.t.T
        # rank-one rows v_r (N, m, R, k) and weights W_r (N, m, R): grad(s)/s (1), grad a (-2/s), the
        # three grad y_l (+2/s), the soft linear pair grad(d_n -+ mu_s q_s) (1/l^2), the ball's grad/sb (1)
        if getattr(self, "_VW0", None) is None:  # the constant entries, once per batch
            V0 = np.zeros((N, m, R, k))
            V0[..., 1, 0:3] = D.n
            V0[..., 2, 0:3] = D.mu[:, None] * D.o
            V0[..., 3, 0:3] = D.mu[:, None] * D.t
            W0 = np.empty((N, m, R))
            W0[..., 0] = 1.0
            W0[..., R - 1] = 1.0
            self._VW0 = (V0, W0)
        V, W = self._VW0[0].copy(), self._VW0[1].copy()
        V[..., 1, ith] = -self.gamma[:, None]
        V[..., 1, p] = -pt
        V[..., 1, p + 1] = po
        V[..., 2, p + 1] = -D.mu * pn
        V[..., 3, p] = D.mu * pn
        if self.joint:
            B = self.B
            # r x n, r x o, r x t at once (N, 3, m, 3), each times B: the same products as one at a time
            rB = _cross(r[:, None], self._NOT) @ B[:, None]
            V[..., 1, 3:5] = rB[:, 0]
            V[..., 2, 3:5] = D.mu[:, None] * rB[:, 1]
            V[..., 3, 3:5] = D.mu[:, None] * rB[:, 2]
            Btn = D.n @ B  # (N, m, 2)
            V[..., 4, 3:5] = D.soc_mu_s[:, None] * Btn
        ny2 = (y * y).sum(-1)
        ny = np.sqrt(ny2)
        s = (a - ny) * (a + ny)
        inv = 1.0 / s
        gs = 2 * a[..., None] * V[..., 1, :] - 2 * (y[..., :, None] * V[..., 2:5, :]).sum(-2)
        V[..., 0, :] = gs * inv[..., None]
        W[..., 1] = -2 * inv
        W[..., 2:5] = 2 * inv[..., None]
        gl = -V[..., 0, :]
        if spin:
            sel = D.spin_lin[None]
            Gs = np.zeros((N, m, k))
            if self.joint:
                Gs[..., 3:5] = Btn
            lm = D.lin_mu_s[:, None]
            for j, sgn in ((0, -1.0), (1, 1.0)):
                sl = np.where(sel, lin[..., j], 1.0)
                w8 = np.where(sel, 1.0 / sl, 0.0)
                V[..., 5 + j, :] = V[..., 1, :] + sgn * lm * Gs
                W[..., 5 + j] = w8 * w8
                gl -= V[..., 5 + j, :] * w8[..., None]
            w8sum = np.where(sel, 1.0 / np.where(sel, lin[..., 0], 1.0) + 1.0 / np.where(sel, lin[..., 1], 1.0), 0.0)
        # ball: targ^2 - |x|^2 > 0
        sb = targ[:, None] ** 2 - (x * x).sum(-1)
        ib = 1.0 / sb
        V[..., R - 1, ith] = 2 * (targ * self.beta)[:, None] * ib
        V[..., R - 1, p:] = -2 * x * ib[..., None]
        gl -= V[..., R - 1, :]
        Vw = V * W[..., None]
        Hgg = np.swapaxes(Vw[..., :p].reshape(N, m * R, p), 1, 2) @ V[..., :p].reshape(N, m * R, p)
        Hgx = np.swapaxes(Vw[..., :p], -1, -2) @ V[..., p:]
        Hxx = np.swapaxes(Vw[..., p:], -1, -2) @ V[..., p:]
        Hgg[:, ith, ith] -= 2 * self.beta**2 * ib.sum(1)
        Hxx[..., 0, 0] += 2 * ib
        Hxx[..., 1, 1] += 2 * ib
        if self.joint:
            # the bilinear (w, x) second derivatives: d2 q_n = (-B^T t, B^T o), d2 q_o = (0, -B^T n),
            # d2 q_t = (B^T n, 0) (columns x_1, x_2), weighted by -(2/s) (a, -mu y_0, -mu y_1) and, for the
            # soft linear pair, by -(1/l_- + 1/l_+) through d_n
            Bto, Btt = D.o @ B, D.t @ B
            ca = -2 * a * inv
            if spin:
                ca = ca - w8sum
            cy0 = 2 * D.mu * y[..., 0] * inv
            cy1 = 2 * D.mu * y[..., 1] * inv
            Hgx[..., 3:5, 0] += -ca[..., None] * Btt + cy1[..., None] * Btn
            Hgx[..., 3:5, 1] += ca[..., None] * Bto - cy0[..., None] * Btn
        # global: objective and the epsilon ball
        gg = np.zeros((N, p))
        gg[:, ith] = self.sigma / tau
        se = E_BALL**2 - (e * e).sum(-1)
        gg[:, 0:3] += 2 * e / se[:, None]
        Hgg[:, 0:3, 0:3] += _TWO_EYE3[None] / se[:, None, None] + 4 * e[:, :, None] * e[:, None, :] / (se * se)[:, None, None]
        return gl, gg, Hgg, Hgx, Hxx

    def newton(self, g, x, tau, parts=None):
        """Newton direction (dg, dx) and the squared decrement, shape (N,)."""
        p = self.p
        with np.errstate(divide="ignore", invalid="ignore"):  # boundary points: see ``bad`` below
            gl, gg, Hgg, Hgx, Hxx = self.derivatives(g, x, tau, parts)
            gx = gl[..., p:]
            det = Hxx[..., 0, 0] * Hxx[..., 1, 1] - Hxx[..., 0, 1] * Hxx[..., 1, 0]
            Inv = np.empty_like(Hxx)
            Inv[..., 0, 0] = Hxx[..., 1, 1] / det
            Inv[..., 1, 1] = Hxx[..., 0, 0] / det
            Inv[..., 0, 1] = -Hxx[..., 0, 1] / det
            Inv[..., 1, 0] = -Hxx[..., 1, 0] / det
            HgxI = Hgx @ Inv
            S = Hgg - (HgxI @ np.swapaxes(Hgx, -1, -2)).sum(1)
            gtot = gg + gl[..., :p].sum(1)
            rhs = -(gtot - (HgxI @ gx[..., None])[..., 0].sum(1))
        S = 0.5 * (S + np.swapaxes(S, 1, 2))
        # a problem whose point sits exactly on a cone's or the ball's boundary (a finished candidate
        # still in the batch: its barrier terms divide by 0) gets no step instead of poisoning the
        # batch (numpy's eigh raised LinAlgError on its nan rows: seeded grasp 7 rotated, grasp 17 with
        # its contacts permuted); the line search accepts interior points only, so an active problem is
        # never there
        # (one finite sum: every entry finite, no problem is bad; else the per-problem test)
        with np.errstate(invalid="ignore", over="ignore"):
            fine = np.isfinite(S.sum() + rhs.sum() + HgxI.sum() + gx.sum())
        bad = None if fine else ~(np.isfinite(S).all(axis=(1, 2)) & np.isfinite(rhs).all(axis=1)
                                  & np.isfinite(HgxI).all(axis=(1, 2, 3)) & np.isfinite(gx).all(axis=(1, 2)))
        if bad is not None and bad.any():
            S[bad] = np.eye(p)
            rhs[bad] = 0.0
            HgxI[bad] = 0.0
            Inv[bad] = 0.0
            gx = np.where(bad[:, None, None], 0.0, gx)
            Hgx = np.where(bad[:, None, None, None], 0.0, Hgx)
            gtot = np.where(bad[:, None], 0.0, gtot)
        if self.joint:
            ev, V = np.linalg.eigh(S)
            shift = np.maximum(0.0, -ev[:, :1] + 1e-10 * np.abs(ev).max(1, keepdims=True))
            dg = (V @ ((np.swapaxes(V, 1, 2) @ rhs[..., None])[..., 0] / (ev + shift))[..., None])[..., 0]
        else:
            dg = np.linalg.solve(S, rhs[..., None])[..., 0]
        dx = -(Inv @ (gx + (np.swapaxes(Hgx, -1, -2) @ dg[:, None, :, None])[..., 0])[..., None])[..., 0]
        dec = -(gtot * dg).sum(1) - (gx * dx).sum(axis=(1, 2))
        return dg, dx, dec

    def step(self, g, x, tau, active, scale=None):
        """One damped Newton step for the active problems; returns (g, x, decrement^2).  ``scale`` (N,):
        factors of the Newton directions (the predictor of :func:`refine`)."""
        P0 = self._parts(g, x) if self.next_parts is None else self.next_parts
        self.next_parts = None
        dg, dx, dec = self.newton(g, x, tau, P0)
        idle = ~active
        dg[idle] = 0.0
        dx[idle] = 0.0
        decpos = np.maximum(dec, 0.0)
        if scale is not None:
            dg *= scale[:, None]
            dx *= scale[:, None, None]
            decpos = decpos * scale
        if self.joint:  # keep the rotation chart local
            w_ = dg[:, 3:5]
            nw = np.sqrt((w_ * w_).sum(1))  # = np.linalg.norm(w_, axis=1), without its overhead
            f = np.minimum(1.0, self.trust / np.maximum(nw, 1e-300))
            dg *= f[:, None]
            dx *= f[:, None, None]
            decpos = decpos * f
        # every argument is a quadratic polynomial in the step length (bilinear in (w, x)): fit it
        # exactly from three evaluations, then the backtracking trials are cheap
        P1m = self._parts(np.array([g + dg, g - dg]), np.array([x + dx, x - dx]))  # both ends at once

        def quad(k):
            q0, q1, qm = P0[k], P1m[k][0], P1m[k][1]
            return q0, 0.5 * (q1 - qm), 0.5 * (q1 + qm) - q0

        has_spin = self.has_spin
        A, Y, Tq = quad(0), quad(1), quad(3)
        Lq = quad(2) if has_spin else None
        sig = self.sigma
        th0, dth = g[:, -1], dg[:, -1]
        spin = self.D.spin_lin[None, :, None]

        def f(al):  # al (K, 1): K trial lengths at once
            Al = al[..., None]
            a = A[0] + Al * (A[1] + Al * A[2])
            y = Y[0] + Al[..., None] * (Y[1] + Al[..., None] * Y[2])
            targ = Tq[0] + al * (Tq[1] + al * Tq[2])
            xx = x + Al[..., None] * dx
            ee = g[:, 0:3] + Al * dg[:, 0:3]
            ny = np.sqrt((y * y).sum(-1))
            sc = (a - ny) * (a + ny)
            nx = np.hypot(xx[..., 0], xx[..., 1])
            sb = (targ[..., None] - nx) * (targ[..., None] + nx)
            se = E_BALL**2 - (ee * ee).sum(-1)
            with np.errstate(divide="ignore", invalid="ignore"):  # an argument <= 0: nan or +inf, infeasible
                v = -np.log(sc).sum(-1) - np.log(sb).sum(-1)
                if has_spin:  # (else the logs of 1: a zero)
                    lin = Lq[0] + Al[..., None] * (Lq[1] + Al[..., None] * Lq[2])
                    v -= np.log(np.where(spin, lin, 1.0)).sum(axis=(-2, -1))
                v -= np.log(se)
            ok = (v < np.inf) & (a > ny).all(-1) & (targ > 0)
            return np.where(ok, sig * (th0 + al * dth) / tau + v, np.inf)

        alpha = _backtrack_trials(f, decpos, active)
        alpha[idle] = 0.0
        if (alpha[active] == 1.0).all():
            # every active problem took its whole step and the idle ones none (d = 0): the new point is g + dg,
            # x + dx exactly (1 d = d, 0 d = 0), where P1m was formed (the same operations on a slice of a stack):
            # the parts of the next step, unless the caller moves the point or the chart first (refine clears them)
            self.next_parts = tuple(q[0] for q in P1m)
        return g + alpha[:, None] * dg, x + alpha[:, None, None] * dx, dec


class _Fixed:
    """Constant data of N barrier problems at fixed rotations (every constraint argument is affine in
    the variables).  Local variables of contact i: ``(e0, e1, e2, theta, x_i1, x_i2)``."""

    def __init__(self, D: StructuralData, phi: np.ndarray):
        N = len(phi)
        pn, po, pt = phi @ D.n.T, phi @ D.o.T, phi @ D.t.T
        mu = D.mu[None]
        # the components (N, m) of phi x R0 (as _cross forms them) and their dot products with n, o, t summed in
        # the order of numpy's sum over a last axis of 3 (from 0)
        p0, p1, p2 = phi[:, 0:1], phi[:, 1:2], phi[:, 2:3]
        r0, r1, r2 = D.R0[:, 0], D.R0[:, 1], D.R0[:, 2]
        pr = (p1 * r2 - p2 * r1, p2 * r0 - p0 * r2, p0 * r1 - p1 * r0)

        def dot(w):
            return 0.0 + pr[0] * w[:, 0] + pr[1] * w[:, 1] + pr[2] * w[:, 2]

        self.a0 = dot(D.n)
        self.y00 = mu * dot(D.o)
        self.y01 = mu * dot(D.t)
        self.y2 = D.soc_mu_s[None] * pn
        self.ax1, self.ax2 = -pt, po  # d d_n / d x
        self.k = mu * pn  # d y0 / d x2 = -k, d y1 / d x1 = +k
        self.lin = D.lin_mu_s[None] * pn  # torsion term of the soft linear model
        self.gamma = np.zeros(N)
        self.beta = np.ones(N)
        self.T = np.zeros(N)
        self.sigma = np.ones(N)
        self.shift = np.zeros(N)

    names = ("a0", "y00", "y01", "y2", "ax1", "ax2", "k", "lin", "gamma", "beta", "T", "sigma", "shift")

    def subset(self, idx):
        F = _Fixed.__new__(_Fixed)
        for name in self.names:
            setattr(F, name, getattr(self, name)[idx])
        return F

    def hessians(self, D: StructuralData):
        """Constant Hessians (N, m, 6, 6) of a^2 - |y|^2 and of the outer product Ga Ga^T."""
        N, m = self.a0.shape
        Ga = np.zeros((N, m, 6))
        Ga[..., 0:3] = D.n[None]
        Ga[..., 3] = -self.gamma[:, None]
        Ga[..., 4] = self.ax1
        Ga[..., 5] = self.ax2
        Gy0 = np.zeros((N, m, 6))
        Gy0[..., 0:3] = D.mu[None, :, None] * D.o[None]
        Gy0[..., 5] = -self.k
        Gy1 = np.zeros((N, m, 6))
        Gy1[..., 0:3] = D.mu[None, :, None] * D.t[None]
        Gy1[..., 4] = self.k
        GaGa = Ga[..., :, None] * Ga[..., None, :]
        Hs = 2 * GaGa - 2 * (Gy0[..., :, None] * Gy0[..., None, :] + Gy1[..., :, None] * Gy1[..., None, :])
        return Hs, GaGa


def _hess_blocks(F, D: StructuralData):
    """The constant Hessians of :meth:`_Fixed.hessians` split into the blocks the Newton system uses:
    for ``Hs`` (of a^2 - |y|^2) and ``GaGa`` (of the soft linear pair; ``None`` without one), the
    global block flattened (N, m, 16), the two columns of the global-x block (N, m, 4) each and the x
    block (N, m, 3) as (xx11, xx12, xx22).

    Built entry by entry from the gradients (``Ga``, ``Gy0``, ``Gy1`` of :meth:`_Fixed.hessians`, whose
    x-columns are ``(ax1, ax2)``, ``(0, -k)`` and ``(k, 0)``): the same products and sums as the full
    (N, m, 6, 6) outer products, without forming them (27 of the 36 entries are used)."""
    N, m = F.a0.shape
    # the global columns (., m, 4) of the three gradients; theta: -gamma in Ga, 0 in Gy0 and Gy1.  Only Ga's theta
    # entry depends on the problem, through gamma, which is the same for every problem when the blocks are built
    # (phase 1 or warm phase 2): then the global block is formed once and copied to the N problems
    gam = F.gamma if F.gamma.min() < F.gamma.max() else F.gamma[:1]
    Ga = np.zeros((len(gam), m, 4))
    Ga[..., 0:3] = D.n
    Ga[..., 3] = -gam[:, None]
    Gy0 = np.zeros((1, m, 4))
    Gy0[..., 0:3] = D.mu[:, None] * D.o
    Gy1 = np.zeros((1, m, 4))
    Gy1[..., 0:3] = D.mu[:, None] * D.t
    ax1, ax2, k = F.ax1, F.ax2, F.k
    mk = -k

    def outer(u, v):
        return u[..., :, None] * v[..., None, :]

    GaGa = outer(Ga, Ga).reshape(-1, m, 16)
    Hs = 2 * GaGa - 2 * (outer(Gy0, Gy0) + outer(Gy1, Gy1)).reshape(1, m, 16)
    # global-x columns: x1 (Ga: ax1, Gy0: 0, Gy1: k) and x2 (Ga: ax2, Gy0: -k, Gy1: 0)
    ga1, ga2 = Ga * ax1[..., None], Ga * ax2[..., None]
    hs1 = 2 * ga1 - 2 * (Gy0 * 0.0 + Gy1 * k[..., None])
    hs2 = 2 * ga2 - 2 * (Gy0 * mk[..., None] + Gy1 * 0.0)
    # x block: (x1, x1), (x1, x2), (x2, x2)
    aa = (ax1 * ax1, ax1 * ax2, ax2 * ax2)
    xs = np.stack([2 * aa[0] - 2 * (0.0 * 0.0 + k * k), 2 * aa[1] - 2 * (0.0 * mk + k * 0.0),
                   2 * aa[2] - 2 * (mk * mk + 0.0 * 0.0)], axis=-1)
    out = (np.broadcast_to(Hs, (N, m, 16)).copy(), hs1, hs2, xs)
    if not D.spin_lin.any():
        return out + (None,) * 4
    return out + (np.broadcast_to(GaGa, (N, m, 16)).copy(), ga1, ga2, np.stack(aa, axis=-1))


#: the entries of the blocks of :func:`_hess_blocks` in the row or column of theta (index 3 of the globals)
_THETA_COLS = ((slice(3, 16, 4), slice(12, 16)), (3,), (3,), ()) * 2

_TWO_EYE3 = 2 * np.eye(3)

#: from this many problems on, _fixed_solve forms its per-contact blocks column by column (fewer, faster passes over
#: the data; below, fewer numpy calls): the same values either way
WIDE_BATCH = 8
#: phase 1 ends a problem whose barrier bound brackets w* = 0 below this weight by relaxing it (see solve_v)
TAU_STALL = 1e-10
#: the prune of solve_v also bounds the least final value by the attained t of an unfinished phase-2 problem plus
#: this many nu tau_min (its barrier bound), checked at the end (else solved again without it); False: off
COARSE_EARLY_PRUNE = 2.0


def _fixed_solve(D, phi, cap, tau_min, tau_factor, center_tol, final_tol, max_iter, tau0=0.1, warm=None,
                 tau_stall=TAU_STALL, stage_limit=None, prune=None, early_prune=None):
    N, m = len(phi), D.m
    early_prune = COARSE_EARLY_PRUNE if early_prune is None else early_prune
    F = _Fixed(D, phi)
    nu = D.nu
    n_, o_, t_ = D.n.T, D.o.T, D.t.T
    nT, oT, tT = (np.ascontiguousarray(w_) for w_ in (n_, o_, t_))  # their rows (m,) per coordinate
    mu = D.mu[None]
    spin = D.spin_lin[None] if D.spin_lin.any() else None
    e = np.zeros((N, 3))
    x = np.zeros((N, m, 2))
    th = np.zeros(N)
    phase = np.ones(N, dtype=int)
    tau = np.full(N, float(tau0))
    if warm is not None:  # strictly feasible phase-2 points (e, t, x) and their barrier weights
        e, th, x, tau, F.shift = (np.array(w_, dtype=float) for w_ in warm)
        phase[:] = 2
    else:
        # phase 1 from e = 0, x = 0: w below every margin
        F.gamma[:], F.beta[:], F.T[:], F.sigma[:] = 1.0, 0.0, cap, -1.0
        mg = F.a0 - np.sqrt(F.y00**2 + F.y01**2 + F.y2**2)
        if spin is not None:
            mg = np.minimum(mg, np.where(spin, F.a0 - np.abs(F.lin), np.inf))
        th = mg.min(1) - 1.0
    x1, x2 = x[..., 0].copy(), x[..., 1].copy()  # the offsets, each (N, m) contiguous
    HB = list(_hess_blocks(F, D))
    done = np.zeros(N, dtype=bool)
    infeasible = np.zeros(N, dtype=bool)
    converged = np.zeros(N, dtype=bool)
    stage_its = np.zeros(N, dtype=int)  # Newton steps in the current barrier stage
    forced = np.zeros(N, dtype=bool)  # a phase-2 stage left uncentred after stage_limit steps
    if prune is not None:  # (lower bounds of v (N,), a, b): stop a problem once its bound exceeds a * ub + b
        lbv, pa, pb = np.asarray(prune[0], dtype=float), float(prune[1]), float(prune[2])
    pruned = np.zeros(N, dtype=bool)
    ub = np.inf  # the least value of a finished problem
    ub_early = np.inf  # the least bound of unfinished problems a cut used (checked at the end)
    out_v, out_tau = np.full(N, np.inf), np.ones(N)
    out_e, out_x = np.zeros((N, 3)), np.zeros((N, m, 2))
    out_conv = np.zeros(N, dtype=bool)
    out_shift = np.zeros(N)
    orig = np.arange(N)
    mu2 = 2 * mu
    spinT = None if spin is None else spin.T  # (m, 1)

    def flush(sel):
        o = orig[sel]
        out_v[o] = np.where(infeasible[sel] | (phase[sel] == 1) | pruned[sel], np.inf, th[sel])
        out_tau[o], out_e[o], out_conv[o] = tau[sel], e[sel], converged[sel] & ~forced[sel]
        out_x[o, :, 0], out_x[o, :, 1] = x1[sel], x2[sel]
        out_shift[o] = F.shift[sel]

    def rehess(sel):
        # gamma -> 0 (phase 2): the only entries of the constant Hessians that depend on gamma are those of
        # theta (index 3) in grad a (so in Hs and GaGa), which become 0
        for h, cols in zip(HB, _THETA_COLS):
            if h is not None:
                for c in cols:
                    h[sel, :, c] = 0.0

    it = 0
    while not done.all() and it < max_iter:
        it += 1
        if np.count_nonzero(done) / N > 0.3:  # compact: work on the unfinished problems only
            flush(done)
            k = np.flatnonzero(~done)
            orig, e, th, x1, x2, tau, phase = orig[k], e[k], th[k], x1[k], x2[k], tau[k], phase[k]
            done, infeasible, converged = done[k], infeasible[k], converged[k]
            stage_its, forced, pruned = stage_its[k], forced[k], pruned[k]
            if prune is not None:
                lbv = lbv[k]
            HB = [None if h is None else h[k] for h in HB]
            F = F.subset(k)
            N = len(orig)
        a = F.a0 + e @ n_ + F.ax1 * x1 + F.ax2 * x2 - (F.gamma * th - F.shift)[:, None]
        y0 = F.y00 + mu * (e @ o_) - F.k * x2
        y1 = F.y01 + mu * (e @ t_) + F.k * x1
        ny = np.sqrt(y0 * y0 + y1 * y1 + F.y2 * F.y2)
        s = (a - ny) * (a + ny)
        inv = 1.0 / s
        # gradient of -log s in the local variables (e, theta, x1, x2): -U, U = grad(s) / s
        U = np.empty((N, m, 6))
        a2 = 2 * a
        if N >= WIDE_BATCH:
            # column by column on (N, m) arrays (a trailing broadcast over 3 or 6 columns is several times slower
            # per element), each the same elementwise operations: grad(s) then times 1 / s
            for j in range(3):
                U[..., j] = (a2 * nT[j] - mu2 * (y0 * oT[j] + y1 * tT[j])) * inv
            U[..., 3] = -2 * a * F.gamma[:, None] * inv
            U[..., 4] = 2 * (a * F.ax1 - y1 * F.k) * inv
            U[..., 5] = 2 * (a * F.ax2 + y0 * F.k) * inv
        else:  # fewer numpy calls
            U[..., 0:3] = a2[..., None] * D.n - mu2[..., None] * (y0[..., None] * D.o + y1[..., None] * D.t)
            U[..., 3] = -2 * a * F.gamma[:, None]
            U[..., 4] = 2 * (a * F.ax1 - y1 * F.k)
            U[..., 5] = 2 * (a * F.ax2 + y0 * F.k)
            U *= inv[..., None]
        gl = -U
        if spin is not None:
            lm = np.where(spin, a - F.lin, 1.0)
            lp = np.where(spin, a + F.lin, 1.0)
            w1 = np.where(spin, 1.0 / lm + 1.0 / lp, 0.0)
            w2 = np.where(spin, 1.0 / lm**2 + 1.0 / lp**2, 0.0)
            gl[..., 0:3] -= w1[..., None] * D.n[None]
            gl[..., 3] += w1 * F.gamma[:, None]
            gl[..., 4] -= w1 * F.ax1
            gl[..., 5] -= w1 * F.ax2
        targ = F.beta * th + F.T
        sb = targ[:, None] ** 2 - (x1 * x1 + x2 * x2)
        ib = 1.0 / sb
        gbt = 2 * (targ * F.beta)[:, None] * ib
        gbx0, gbx1 = -2 * x1 * ib, -2 * x2 * ib
        gl[..., 3] -= gbt
        gl[..., 4] -= gbx0
        gl[..., 5] -= gbx1
        # Hessian of the barrier per contact, H = U U^T - Hs / s (+ GaGa w2, + the ball's), in blocks:
        # global (summed over the contacts), global-x columns, x (2 x 2)
        Ug, U0, U1 = U[..., :4], U[..., 4], U[..., 5]
        S = np.swapaxes(Ug, 1, 2) @ Ug
        S += (-inv[:, None, :] @ HB[0]).reshape(N, 4, 4)
        Hg0 = Ug * U0[..., None] - inv[..., None] * HB[1]
        Hg1 = Ug * U1[..., None] - inv[..., None] * HB[2]
        Cxx = HB[3]
        h00 = U0 * U0 - inv * Cxx[..., 0] + 2 * ib + gbx0 * gbx0
        h01 = U0 * U1 - inv * Cxx[..., 1] + gbx0 * gbx1
        h11 = U1 * U1 - inv * Cxx[..., 2] + 2 * ib + gbx1 * gbx1
        if spin is not None:
            S += (w2[:, None, :] @ HB[4]).reshape(N, 4, 4)
            Hg0 += w2[..., None] * HB[5]
            Hg1 += w2[..., None] * HB[6]
            h00 += w2 * HB[7][..., 0]
            h01 += w2 * HB[7][..., 1]
            h11 += w2 * HB[7][..., 2]
        S[:, 3, 3] += (gbt * gbt - 2 * (F.beta**2)[:, None] * ib).sum(1)
        Hg0[..., 3] += gbt * gbx0
        Hg1[..., 3] += gbt * gbx1
        # global part: objective and the epsilon ball; Schur complement of the x blocks
        gg = _contact_sum(gl[..., :4]) if N >= WIDE_BATCH else gl[..., :4].sum(1)
        gg[:, 3] += F.sigma / tau
        se = E_BALL**2 - (e * e).sum(-1)
        gg[:, 0:3] += 2 * e / se[:, None]
        S[:, 0:3, 0:3] += _TWO_EYE3 / se[:, None, None] + 4 * e[:, :, None] * e[:, None, :] / (se * se)[:, None, None]
        det = h00 * h11 - h01 * h01
        i00, i01, i11 = h11 / det, -h01 / det, h00 / det
        HI0 = Hg0 * i00[..., None] + Hg1 * i01[..., None]  # (Hgx Hxx^-1) columns
        HI1 = Hg0 * i01[..., None] + Hg1 * i11[..., None]
        S -= np.swapaxes(HI0, 1, 2) @ Hg0 + np.swapaxes(HI1, 1, 2) @ Hg1
        gx0, gx1 = gl[..., 4], gl[..., 5]
        hg = HI0 * gx0[..., None] + HI1 * gx1[..., None]
        rhs = -(gg - (_contact_sum(hg) if N >= WIDE_BATCH else hg.sum(1)))
        try:
            dg = np.linalg.solve(S, rhs[..., None])[..., 0]
        except np.linalg.LinAlgError:  # a singular Schur complement (degenerate problem): least squares
            dg = (np.linalg.pinv(S) @ rhs[..., None])[..., 0]
        q0 = gx0 + (Hg0 @ dg[:, :, None])[..., 0]
        q1 = gx1 + (Hg1 @ dg[:, :, None])[..., 0]
        dx1, dx2 = -(i00 * q0 + i01 * q1), -(i01 * q0 + i11 * q1)
        dec = -(gg * dg).sum(1) - (gx0 * dx1 + gx1 * dx2).sum(1)
        active = ~done
        dg[done] = 0.0
        dx1[done] = 0.0
        dx2[done] = 0.0
        # line search: every argument is affine along the step, so each trial is a few (N, m) polynomials
        de, dth = dg[:, 0:3], dg[:, 3]
        da = de @ n_ + F.ax1 * dx1 + F.ax2 * dx2 - (F.gamma * dth)[:, None]
        dy0 = mu * (de @ o_) - F.k * dx2
        dy1 = mu * (de @ t_) + F.k * dx1
        c1 = 2 * (a * da - y0 * dy0 - y1 * dy1)
        c2 = da * da - dy0 * dy0 - dy1 * dy1
        dtg = F.beta * dth
        b1 = 2 * (targ[:, None] * dtg[:, None] - (x1 * dx1 + x2 * dx2))
        b2 = dtg[:, None] ** 2 - (dx1 * dx1 + dx2 * dx2)
        e1 = -2 * (e * de).sum(1)
        e2 = -(de * de).sum(1)

        # contact-major (m, N) copies of the per-contact coefficients: the trials are (K, m, N), whose sums
        # over the contacts add contiguous rows (in the order of numpy's sum over a last axis: _sum_contacts)
        lineT = [np.ascontiguousarray(q.T) for q in ((s, c1, c2, a, da, sb, b1, b2) if spin is None else
                                                      (s, c1, c2, a, da, sb, b1, b2, F.lin))]
        line = (se, e1, e2, targ, dtg, th, dth, tau, F.sigma)

        def barrier(al, idx=None):  # al (K, 1): K trial lengths at once (of the problems idx, default all)
            if idx is None:
                qT, (se_, e1_, e2_, tg_, dtg_, th_, dth_, tau_, sig_) = lineT, line
            else:
                qT, (se_, e1_, e2_, tg_, dtg_, th_, dth_, tau_, sig_) = [q[:, idx] for q in lineT], [q[idx] for q in line]
            s_, c1_, c2_, a_, da_, sb_, b1_, b2_ = qT[:8]
            A = al[:, None, :]
            sc = s_ + A * (c1_ + A * c2_)
            aa = a_ + A * da_
            sbb = sb_ + A * (b1_ + A * b2_)
            see = se_ + al * (e1_ + al * e2_)
            # an argument <= 0: nan or +inf, infeasible (solve_v, the only caller, ignores those warnings)
            f = -_sum_contacts(np.log(sc)) - _sum_contacts(np.log(sbb))
            f -= np.log(see)
            if spin is not None:
                lin_ = qT[8]
                f -= _sum_contacts(np.where(spinT, np.log(aa - lin_) + np.log(aa + lin_), 0.0))
            ok = (f < np.inf) & (aa > 0).all(1) & (tg_ + al * dtg_ > 0)
            return np.where(ok, f + sig_ * (th_ + al * dth_) / tau_, np.inf)

        # barrier(0) from the current arguments (the same values: each trial argument at 0 is exact)
        f0 = -np.log(s).sum(-1) - np.log(sb).sum(-1)
        f0 -= np.log(se)
        if spin is not None:
            f0 -= np.where(spin, np.log(a - F.lin) + np.log(a + F.lin), 0.0).sum(-1)
        f0 = np.where((f0 < np.inf) & (a > 0).all(-1) & (targ > 0), f0 + F.sigma * th / tau, np.inf)
        alpha = _backtrack_trials(barrier, np.maximum(dec, 0.0), active, f0=f0, subset=0.5, first=8, chunk=8)
        alpha[done] = 0.0
        e = e + alpha[:, None] * de
        th = th + alpha * dth
        x1 = x1 + alpha[:, None] * dx1
        x2 = x2 + alpha[:, None] * dx2
        # phase 1 -> 2 as soon as w > 0 (the phase-1 tests only while a problem is in phase 1)
        sw = active & (phase == 1) & (th > 0) if (phase == 1).any() else None
        if sw is not None and sw.any():
            phase[sw] = 2
            F.gamma[sw], F.beta[sw], F.T[sw], F.sigma[sw] = 0.0, 1.0, 0.0, 1.0
            t0 = np.hypot(x1[sw], x2[sw]).max(1)
            th[sw] = np.maximum(1.05 * t0, t0 + 1e-3 * cap)
            tau[sw] = np.maximum(th[sw], 1e-3) / nu
            dec[sw] = np.inf
            stage_its[sw] = 0
            rehess(sw)
        stage_its += 1
        cen = active & (dec <= np.where(tau <= tau_min, final_tol, center_tol))
        if stage_limit is not None:
            slow = active & ~cen & (phase == 2) & (stage_its > stage_limit)
            forced |= slow
            cen |= slow
        if (phase == 1).any():
            p1 = cen & (phase == 1)
            # w* = 0 within the barrier bound: feasible at most with an empty interior (e.g. a contact
            # that must sit on the rotation axis, delta_i = 0).  Relax zeta_i >= 0 to zeta_i >= -shift
            # (shift <= 3 nu tau_stall) and continue with phase 2 from the current point
            deg = p1 & (tau < tau_stall) & (th <= 0) & (th + 2 * nu * tau >= 0)
            if deg.any():
                phase[deg] = 2
                F.shift[deg] = -th[deg] + nu * tau[deg]
                F.gamma[deg], F.beta[deg], F.T[deg], F.sigma[deg] = 0.0, 1.0, 0.0, 1.0
                t0 = np.hypot(x1[deg], x2[deg]).max(1)
                th[deg] = np.maximum(1.05 * t0, t0 + 1e-3 * cap)
                tau[deg] = np.maximum(th[deg], 1e-3) / nu
                stage_its[deg] = 0
                rehess(deg)
                cen &= ~deg
                p1 &= ~deg
            inf_now = p1 & ((th + 2 * nu * tau < 0) | (tau < 1e-14))
            infeasible |= inf_now
            done |= inf_now
            converged |= inf_now
        p2 = cen & (phase == 2)
        fin = p2 & (tau <= tau_min)
        done |= fin
        converged |= fin
        if prune is not None:
            if fin.any():
                ub = min(ub, float(th[fin].min()))
            ub_cut = ub
            live = (phase == 2) & ~done
            if early_prune is not False and live.any():
                # before (and besides) the finished ones: a phase-2 problem's t is attained (v <= t), and its
                # final value is at most v + 2 nu tau_min (the barrier bound), so t + 2 nu tau_min bounds the
                # least final value above as the finished values do, unless that problem is then pruned or
                # left uncentred (stage_limit); whether the bound held is checked at the end (below).  On
                # the wedge 130 of the 165 coarse problems stop at steps 9-12 instead of 117 at step 19
                ub_cut = min(ub, float(th[live].min()) + early_prune * nu * tau_min)
            cut = ~done & (lbv > pa * ub_cut + pb)
            if ub_cut < ub and cut.any():
                ub_early = min(ub_early, ub_cut)
            done |= cut
            pruned |= cut
        more = cen & ~done
        if more.any():
            tau[more] = np.maximum(tau[more] / tau_factor, np.where(phase[more] == 2, tau_min, 0.0))
            stage_its[more] = 0
    flush(np.ones(N, dtype=bool))
    if ub_early < np.inf and not (np.isfinite(out_v).any() and out_v[np.isfinite(out_v)].min() <= ub_early):
        # an early cut used a bound below the least final value: the cut problems might have been local minima
        # within the slack of it (the rule of search's coarse_slack needs ub >= that value), so solve again
        # with the finished values only
        again = _fixed_solve(D, phi, cap, tau_min, tau_factor, center_tol, final_tol, max_iter, tau0, warm,
                             tau_stall, stage_limit, prune, early_prune=False)
        again.iterations += it
        return again
    return VSolution(phi=phi, v=out_v, gap=np.where(np.isfinite(out_v), 2 * nu * out_tau, np.inf), eps=out_e,
                     x=out_x, tau=out_tau, converged=out_conv, iterations=it, relax=out_shift)


@dataclass
class VSolution:
    """Solutions of the inner problem for N directions (scaled units)."""

    phi: np.ndarray  # (N, 3), unit
    v: np.ndarray  # (N,), inf when infeasible below the cap
    gap: np.ndarray  # (N,), bound on v_returned - v_true
    eps: np.ndarray  # (N, 3) translation of the centroid (scaled)
    x: np.ndarray  # (N, m, 2) scaled offsets
    tau: np.ndarray
    converged: np.ndarray
    iterations: int
    relax: np.ndarray | None = None  # (N,) the relaxation zeta_i >= -relax of degenerate problems (0: none)


def solve_v(D: StructuralData, phi: np.ndarray, cap: float, *, tau_min: float = 1e-12, tau_factor: float = 30.0,
            center_tol: float = 1.0, final_tol: float = 1e-9, max_iter: int = 400, tau0: float = 0.1,
            warm=None, stage_limit: int | None = None, prune: tuple | None = None) -> VSolution:
    r"""v(phi) for the directions ``phi`` (N, 3), below the scaled cap ``cap`` (phases 1 and 2).

    ``tau_min`` is the final barrier weight (the bound on the error is ``gap = 2 nu tau_min``);
    the centring stops at a squared Newton decrement ``center_tol`` (``final_tol`` at ``tau_min``).
    ``warm = (eps, t, x, tau, relax)`` starts phase 2 from strictly feasible points (for the unit
    ``phi``) of the problems relaxed by ``relax``.

    A problem whose phase 1 ends with :math:`w^* = 0` within the barrier bound at ``tau_stall``
    (feasible at most with an empty interior, e.g. when a contact must sit on the rotation axis) is
    solved relaxed, :math:`\zeta_i \ge -r` with ``r = relax <= 3 nu tau_stall``: its ``v`` is then that of
    the relaxed problem (at most the true one).

    ``stage_limit``: a phase-2 stage not centred after this many Newton steps is taken as centred (the
    problem moves on; at ``tau_min`` it finishes with ``converged = False`` and its attained value, whose
    gap is then not the barrier bound).  For the coarse sample only (:func:`search`): some relaxed problems
    crawl with full Newton steps at a constant decrement (seeded grasp 59: 277 iterations, 108 with 30;
    tests/test_coarse_stage_limit.py).

    ``prune = (lb, a, b)``: a problem whose lower bound ``lb`` (N,) of v exceeds ``a ub + b``, ``ub`` the least
    value of a problem finished so far, is stopped and reported ``v = inf`` (:func:`search`'s
    ``coarse_slack``).  ``ub`` is also bounded by the attained ``t`` of each unfinished phase-2 problem plus its
    barrier bound ``2 nu tau_min`` (``COARSE_EARLY_PRUNE``: on the wedge the coarse batch of 1000 samples cuts 130
    of its 165 problems at steps 9-12, against 117 at step 19 with the finished values alone, the first to
    finish); when the least final value exceeds a bound a cut used (the problem it came from was pruned or
    left uncentred later), the batch is solved again with the finished values only, so that every cut has
    ``ub`` at least the least final value, as :func:`search` needs."""
    phi = np.asarray(phi, dtype=float)
    phi = phi / np.sqrt((phi * phi).sum(1))[:, None]  # = np.linalg.norm(phi, axis=1, keepdims=True), without its overhead
    # a finished problem stays in the batch at its point, which may lie on a cone's or the ball's
    # boundary: its Newton terms divide by 0, and its step is discarded (``dg[done] = 0``)
    with np.errstate(divide="ignore", invalid="ignore"):
        return _fixed_solve(D, phi, cap, tau_min, tau_factor, center_tol, final_tol, max_iter, tau0, warm,
                            stage_limit=stage_limit, prune=prune)


def refine(D: StructuralData, sol: VSolution, idx: np.ndarray, *, tau_min: float = 1e-11, tau_factor: float = 30.0,
           center_tol: float = 1.0, final_tol: float = 1.0, max_iter: int = 200, tau_start: float = 1.0,
           trust: float = 0.3, prune_rtol: float = -1e-9, stage_limit: int = 30,
           travel_rtol: float = 0.05, predict: bool = True):
    """Joint local solve over (epsilon, phi, t, x) from the phase-2 solutions ``idx`` of ``sol``.

    A candidate is abandoned once its current (attained) ``t``, less its barrier allowance
    ``2 nu tau``, exceeds the best finished one by more than ``prune_rtol`` (relative; the default
    abandons those that can no longer beat it), and, before, once it exceeds the best current ``t`` of
    all candidates by more than ``travel_rtol`` (a heuristic: it would have to travel to another
    valley to win).
    Returns the unit directions (K, 3), a mask of the candidates that reached ``tau_min`` centred at
    every stage (one that moved on after ``stage_limit`` steps without centring is not counted: on
    the degenerate minima of grasps 17 and 23 the joint solve creeps towards a point it cannot
    attain, and may still reach ``tau_min``), their ``t`` (K,), the warm start ``(eps, t, x, tau)`` for :func:`solve_v` at those directions,
    and the number of Newton iterations.

    ``predict``: the first Newton step of each stage after the first is scaled by ``tau_new / tau_old``
    (``1 / tau_factor``), the tangent of the central path ``z(tau) ~ z* + c tau`` there (the plain
    Newton step at the new weight is ``tau_factor`` times longer and the line search cuts it).  On the
    wedge 18 Newton steps instead of 22, the same minimum; on seeded grasps 0-299 at kappa 1 and 2 the same
    values to 7.7e-9 (relative, within the barrier gaps), and grasp 199 at kappa 2 (one BLAS thread) now
    converges instead of falling back to Brent's method (tests/test_refine_predictor.py)."""
    phi0 = sol.phi[idx]
    K = len(idx)
    bt = _Batch(D, phi0, joint=True)
    bt.trust = trust
    if sol.relax is not None:
        bt.shift = sol.relax[idx].copy()
    g = np.zeros((K, 6))
    g[:, 0:3] = sol.eps[idx]
    g[:, 5] = sol.v[idx]
    x = sol.x[idx].copy()
    tau = np.maximum(sol.tau[idx], 1e-8) * tau_start
    nu = D.nu
    done = np.zeros(K, dtype=bool)
    finished = np.zeros(K, dtype=bool)
    stage_its = np.zeros(K, dtype=int)
    forced = np.zeros(K, dtype=bool)  # a stage left uncentred (stage_limit): not a converged local solve
    pred = np.ones(K) if predict else None
    it = 0
    while not done.all() and it < max_iter:
        it += 1
        g, x, dec = bt.step(g, x, tau, ~done, pred)
        if predict:
            pred[:] = 1.0
        stage_its += 1
        cen = ~done & (dec <= np.where(tau <= tau_min, final_tol, center_tol))
        stuck = ~done & ~cen & (stage_its > stage_limit)
        if stuck.any():  # slow centring (flat valleys of v): give up if another finished, else move on
            if finished.any():
                done |= stuck
            else:
                forced |= stuck & (tau > tau_min)
                cen |= stuck & (tau > tau_min)
        fin = cen & (tau <= tau_min)
        done |= fin
        finished |= fin
        # every candidate's t is attained (strictly feasible point): abandon those that can no
        # longer come near the best one (heuristic slack ``travel_rtol`` for non-local descent), and
        # once one has finished, those that cannot beat it
        best_now = g[:, 5].min()
        low = g[:, 5] - 2 * nu * tau
        drop = ~done & (low > best_now * (1 + travel_rtol))
        if finished.any():
            drop |= ~done & (low > g[finished, 5].min() * (1 + prune_rtol))
        done |= drop
        more = cen & ~done
        if more.any():
            bt.next_parts = None  # the point and the chart move
            # re-centre the chart: phi = phi0 + B w normalised, scale e accordingly
            phi = bt._phi(g)[more]
            nrm = np.sqrt((phi * phi).sum(1))  # = np.linalg.norm(phi, axis=1)
            bt.phi0[more] = phi / nrm[:, None]
            bt.B[more] = tangent_basis(bt.phi0[more])
            g[more, 0:3] /= nrm[:, None]
            bt.shift[more] /= nrm
            g[more, 3:5] = 0.0
            new = np.maximum(tau[more] / tau_factor, tau_min)
            if predict:
                pred[more] = new / tau[more]
            tau[more] = new
            stage_its[more] = 0
    phi = bt._phi(g)
    nrm = np.sqrt((phi * phi).sum(1))  # = np.linalg.norm(phi, axis=1)
    # unit phi: e and the cone arguments scale by 1 / |phi|, and so does the relaxation
    warm = (g[:, 0:3] / nrm[:, None], g[:, 5].copy(), x, tau, bt.shift / nrm)
    return phi / nrm[:, None], finished & ~forced, g[:, 5].copy(), warm, it


@dataclass
class SearchResult:
    """Result of :func:`search` (original units)."""

    value: float  # min over the sphere of v (inf when no direction is feasible below the cap)
    phi: np.ndarray  # (3,) unit rotation direction
    eps: np.ndarray  # (3,) translation at the original frame origin, for the unit phi
    x: np.ndarray  # (m, 2) in-face offsets (original units)
    gap: float  # bound on value - v(phi) (original units)
    candidates: list  # (phi, v) of the refined local minima, best first
    solves: int  # directions solved by the convex method
    newton_iterations: int
    refined: bool = True  # the joint local solve of the best candidate reached tau_min (centred to center_tol)
    relax: float = 0.0  # relaxation zeta_i >= -relax of the best direction (scaled; 0 when exact)


@dataclass(eq=False)
class CurveContinuation:
    r"""What one point of a :math:`\rho^s`-:math:`\kappa` curve (Algorithm 3) passes to the next
    (:func:`graspkit.robustness.rho_s_curve`; mutable, one per curve).

    ``known_force_closure``: the nominal grasp is force-closure at every :math:`\kappa` of the curve, so
    the per-point test is skipped.  It is set when the frictionless grasp (the limit :math:`\kappa\to\infty`,
    eq. 10) was certified force-closure: every model has :math:`\zeta_i \le d_n`, the frictionless
    :math:`\zeta_i`, so a motion consistent with friction :math:`\mu/\kappa` at the nominal contacts is
    consistent without friction, and none is.  ``nominal_force_closure`` records the verdict of the
    nominal test of the last call that ran it.

    ``points``: ``(kappa, value, phi)`` of the points done (structural value in original units, the unit
    rotation direction of its minimum).  :math:`\rho^s` is non-increasing in :math:`\kappa` (a placement
    and motion consistent with friction :math:`\mu/\kappa'` stay consistent with less friction), so the
    least value at a smaller or equal :math:`\kappa` is attained at this one too: it bounds the search
    (:func:`bounded_cap`), and its direction seeds the local solves."""

    known_force_closure: bool = False
    nominal_force_closure: bool | None = None
    points: list = field(default_factory=list)
    kappa: float = 1.0  # of the point being computed

    def previous(self):
        """``(value, phi)`` of the least value done at a kappa <= ``self.kappa`` (None when there is none)."""
        done = [(v, p) for k, v, p in self.points if k <= self.kappa and np.isfinite(v)]
        return min(done, key=lambda vp: vp[0]) if done else None


#: the continuation's cap: this factor times the previous value (the search's own cap is 1.05 upper)
CONTINUATION_CAP = 1.05


def _solve_where(D: StructuralData, P: np.ndarray, todo: np.ndarray, cap: float, **kw) -> VSolution:
    """:func:`solve_v` at the unit directions ``P[todo]``; the others reported infeasible (``v = inf``)."""
    if todo.all():
        return solve_v(D, P, cap, **kw)
    K, m = len(P), D.m
    out = VSolution(phi=P.copy(), v=np.full(K, np.inf), gap=np.full(K, np.inf), eps=np.zeros((K, 3)),
                    x=np.zeros((K, m, 2)), tau=np.ones(K), converged=np.ones(K, dtype=bool), iterations=0,
                    relax=np.zeros(K))
    if todo.any():
        sub = solve_v(D, P[todo], cap, **kw)
        for name in ("phi", "v", "gap", "eps", "x", "tau", "converged", "relax"):
            getattr(out, name)[todo] = getattr(sub, name)
        out.iterations = sub.iterations
    return out


def _neighbour_minima(P: np.ndarray, v: np.ndarray, k: int) -> np.ndarray:
    """Indices of the finite ``v`` at unit points ``P`` (N, 3) that are at most ``v`` at each of their ``k``
    nearest points (the largest ``P_i . P_j``).  Only the rows of finite points are formed, and the
    ``k + 1`` largest of a row (the point itself among them: it does not change the minimum) are found by
    a partition instead of a full sort: the same sets as :func:`_neighbour_minima_sorted` except at exact
    ties of the ``k``-th and ``k+1``-th distances (tests/test_structural_search_speed.py)."""
    fin = np.flatnonzero(np.isfinite(v))
    if fin.size == 0:
        return fin
    k1 = min(k + 1, len(P))
    nb = np.argpartition(-(P[fin] @ P.T), k1 - 1, axis=1)[:, :k1]
    vv = np.where(np.isfinite(v), v, np.inf)
    return fin[v[fin] <= vv[nb].min(axis=1)]


def _neighbour_minima_sorted(P: np.ndarray, v: np.ndarray, k: int) -> np.ndarray:
    """The reference form of :func:`_neighbour_minima` (a full argsort of every row)."""
    fin = np.isfinite(v)
    C = P @ P.T
    nb = np.argsort(-C, axis=1)[:, 1 : k + 1]
    vv = np.where(fin, v, np.inf)
    loc = fin & (vv <= vv[nb].min(axis=1))
    return np.flatnonzero(loc)


def search(D: StructuralData, cap: float, *, samples: int = 300, circle_points: int = 48, n_local: int = 4, neighbours: int = 8,
           coarse_tau: float = 1e-4, tau_min: float = 1e-12, refine_iter: int = 200, coarse_iter: int = 400,
           tau0: float = 0.01, retry_tau: float = 1e-8, polish_starts: bool = True,
           axis_slack: float = 0.25, seeds: np.ndarray | None = None,
           coarse_stage_limit: int | None = 30, coarse_slack: float | None = 0.2,
           more_axis_starts: bool = True) -> SearchResult:
    """min over phi in S^2 of v(phi) below the scaled ``cap``: sample, refine the best local minima,
    re-solve the convex problem at the refined directions that can still be the best; then (unless
    ``polish_starts`` is False) the degenerate axis candidates and the polish of step 6 (module
    docstring; ``more_axis_starts=False`` leaves out its part (c), the leaning pairs and the sets of three or
    more hard contacts on the axis).

    ``seeds`` (K, 3): extra rotation directions, solved with the sample and always refined (besides the
    ``n_local`` best sample minima), e.g. the rotations of consistent motions found by Algorithm 1 (the
    check of :func:`graspkit.robustness.rho_s`); with ``samples = circle_points = 0`` only they are.

    ``coarse_stage_limit``: the ``stage_limit`` of the coarse :func:`solve_v` of the sample (``None``: none).
    On seeded grasps 0-299 at kappa 1 and 2 the values of rho_s are bit for bit those without it, and the
    search on grasps 0-29 is 1.22x faster.

    ``coarse_slack`` (``None``: off): only sample minima with a coarse value at most ``(1 + coarse_slack) vmin +
    2 nu coarse_tau`` are refined (the refinement abandons those far above the best after its first step,
    ``travel_rtol``), and a direction is dropped from the coarse batch (``v = inf``) once its
    :func:`friction_lower_bound` exceeds that bound at the least finished value (``>= vmin``), or at an
    unfinished problem's attained ``t`` plus its barrier bound when that is ``>= vmin`` (checked: :func:`solve_v`):
    it could not be refined, nor change which neighbour is a local minimum that could (tests/test_coarse_prune.py).  On the
    wedge the bound is within 1 % of v on most directions: 23 coarse iterations instead of 35.  On seeded
    grasps 0-299 at kappa 1 and 2, rho_s within 1.4e-12 of the values without it, 1.31x less CPU in all."""
    seeds = np.zeros((0, 3)) if seeds is None else np.asarray(seeds, dtype=float).reshape(-1, 3)
    seeds = seeds[np.linalg.norm(seeds, axis=1) > 0]
    seeds = seeds / np.linalg.norm(seeds, axis=1, keepdims=True)
    parts = [fibonacci_sphere(samples)] if samples > 0 else []
    if circle_points > 0:
        parts.append(normal_circles(D, circle_points))
    P = np.vstack(parts + [seeds])
    is_seed = np.arange(len(P)) >= len(P) - len(seeds)
    lb = relaxed_lower_bound(D, P)
    keep = lb <= cap * (1 + 1e-9)  # the others are certainly infeasible below the cap
    P, is_seed = P[keep], is_seed[keep]
    if len(P) == 0:
        return SearchResult(np.inf, fibonacci_sphere(1)[0], np.zeros(3), np.zeros((D.m, 2)), 0.0, [], 0, 0, True)
    # the friction screen: directions certainly infeasible below the cap, even relaxed as phase 1 may relax
    # a problem (zeta_i >= -3 nu tau_stall), keep their place among the neighbours with v = inf unsolved
    flb = friction_lower_bound(D, P, relax=3 * D.nu * TAU_STALL)
    todo = flb <= cap * (1 + 1e-9)
    prune = None
    if coarse_slack is not None:  # seeds are never pruned
        prune = (np.where(is_seed, -np.inf, flb)[todo], 1.0 + coarse_slack, 2 * D.nu * coarse_tau)
    coarse = _solve_where(D, P, todo, cap, tau_min=coarse_tau, max_iter=coarse_iter, tau0=tau0,
                          stage_limit=coarse_stage_limit, prune=prune)
    its = coarse.iterations
    solves = int(todo.sum())
    sampled = np.flatnonzero(~is_seed)
    if len(sampled) >= 2:
        loc = sampled[_neighbour_minima(P[sampled], coarse.v[sampled], neighbours)]
    else:
        loc = sampled[np.isfinite(coarse.v[sampled])]
    if prune is not None and np.isfinite(coarse.v).any():
        # local minima far above the least value are not refined (the refinement would abandon them after its
        # first step: travel_rtol); with this rule the problems pruned above (v = inf) change no choice
        loc = loc[coarse.v[loc] <= prune[1] * coarse.v[np.isfinite(coarse.v)].min() + prune[2]]
    loc = loc[np.argsort(coarse.v[loc])][:n_local]
    loc = np.concatenate([loc, np.flatnonzero(is_seed & np.isfinite(coarse.v))])
    if loc.size == 0:
        return SearchResult(np.inf, P[0], np.zeros(3), np.zeros((D.m, 2)), 0.0, [], solves, its, True)
    phis, finished, tj, warm, it2 = refine(D, coarse, loc, tau_min=max(tau_min, 1e-11), max_iter=refine_iter)
    its += it2
    if not finished[np.argmin(tj)]:
        # the best candidate did not converge (typically a degenerate, relaxed start that was poorly
        # centred at the coarse accuracy): restart the local solves from better-centred convex solutions
        sub = solve_v(D, P[loc], cap, tau_min=retry_tau, tau0=tau0)
        its += sub.iterations
        solves += len(loc)
        ok = np.isfinite(sub.v)
        if ok.any():
            idx = np.flatnonzero(ok)
            p2, f2, t2, w2, it3 = refine(D, sub, idx, tau_min=max(tau_min, 1e-11), max_iter=refine_iter)
            its += it3
            phis, finished, tj = np.vstack([phis, p2]), np.concatenate([finished, f2]), np.concatenate([tj, t2])
            warm = tuple(np.concatenate([a_, b_]) for a_, b_ in zip(warm, w2))
    keep = tj <= tj.min() * 1.01 + 1e-12
    final = solve_v(D, phis[keep], cap, tau_min=tau_min, warm=tuple(w_[keep] for w_ in warm))
    its += final.iterations
    solves += len(final.v)
    order = np.argsort(final.v)
    j = int(order[0])
    L = D.L
    cands = [(final.phi[i].copy(), float(final.v[i] * L)) for i in order if np.isfinite(final.v[i])]
    best = (float(final.v[j]), final.phi[j].copy(), final.eps[j], final.x[j], float(final.gap[j]),
            bool(finished[keep][j]), float(final.relax[j]))
    if polish_starts and np.isfinite(best[0]):
        best, more, n_more = _polished(D, cap, best, tau_min, axis_slack, more_axis_starts)
        solves += n_more
        cands = sorted(cands + [(p_, v_ * L) for p_, v_ in more], key=lambda c_: c_[1])
    v, phi, e, x, gap, refined, relax = best
    eps = e * L - _cross(phi, D.c)  # back to the original frame origin
    return SearchResult(float(v * L), phi.copy(), eps, x * L, float(gap * L), cands, solves, its, refined, relax)


def _polished(D: StructuralData, cap: float, best: tuple, tau_min: float, axis_slack: float,
              more_axis_starts: bool = True):
    """Step 6 of :func:`search`: the degenerate axis candidates of :func:`pair_axis_starts` (those
    within ``axis_slack`` of the best value) polished by :func:`polish_axis`, and, when the best
    candidate's joint solve did not converge, a :func:`polish` of it; each polished direction is
    re-solved by :func:`attained_v` (with the contacts found on the axis).  Then (unless
    ``more_axis_starts`` is False), screened with the best value so far, the pairs whose rotation axis
    leans far from their chord (:func:`wide_pair_starts`, polished the same way) and three or more hard
    contacts on the axis (:func:`_line_polished`).  Returns the best of ``best`` and the attained results
    (same tuple layout), the new ``(phi, v)`` candidates (scaled) and the number of SOCPs."""
    starts, solves = pair_axis_starts(D, cap, best[0], stop_at=best[0] * (1 + axis_slack))
    phis, axes, ok, tried = _polished_pairs(D, starts, best[0] * (1 + axis_slack))
    if not best[5]:
        ph, e, x, conv = polish(D, best[1], best[2], best[3], best[0])
        phis.append(ph)
        axes.append(_axis_hits(D, ph, e, x))
        ok.append(conv)
    best, more, n = _best_attained(D, cap, tau_min, best, phis, axes, ok)
    solves += n
    if more_axis_starts:
        starts, n = wide_pair_starts(D, cap, best[0], stop_at=best[0] * (1 + axis_slack), skip=frozenset(tried))
        solves += n
        phis, axes, ok, _ = _polished_pairs(D, starts, best[0] * (1 + axis_slack))
        best, more2, n = _best_attained(D, cap, tau_min, best, phis, axes, ok)
        best, more3, n3 = _line_polished(D, cap, best, tau_min, axis_slack)
        more, solves = more + more2 + more3, solves + n + n3
    return best, more, solves


def _polished_pairs(D: StructuralData, starts: list, limit: float):
    """The pair starts ``(v, phi, eps, x, S, sense)`` with ``v <= limit`` polished by :func:`polish_axis`: their
    directions, held contacts, convergence flags and the set of ``(i, j, sense)`` tried."""
    phis, axes, ok, tried = [], [], [], set()
    for v, p, e, x, S, sense in starts:
        if v <= limit:
            ph, conv = polish_axis(D, S, x, v, sense=sense)
            phis.append(ph)
            axes.append(S)
            ok.append(conv)
            tried.add((*np.flatnonzero(S), sense))
    return phis, axes, ok, tried


def _best_attained(D: StructuralData, cap: float, tau_min: float, best: tuple, phis: list, axes: list, ok: list):
    """The polished directions ``phis`` re-solved by :func:`attained_v` with the hard contacts ``axes``
    held on the axis: the best of ``best`` and them (the tuple layout of :func:`search`, ``refined`` from
    ``ok``, whether the polish converged), the ``(phi, v)`` attained (scaled) and the number of SOCPs."""
    good = [k for k, p_ in enumerate(phis) if np.isfinite(p_).all()]
    if not good:
        return best, [], 0
    P = np.array([phis[k] for k in good])
    axes, ok = [axes[k] for k in good], [ok[k] for k in good]
    val, E, X, gap = attained_v(D, P, cap, tau_min, np.array(axes))
    more = [(P[k].copy(), float(val[k])) for k in range(len(P)) if np.isfinite(val[k])]
    k = int(np.argmin(val))
    if val[k] < best[0]:
        # a polish that did not converge but lowers a converged candidate by no more than that candidate's own
        # barrier gap does not contradict its convergence (seeded grasp 183 at kappa 1: 1.1e-9 lower, gap 1e-8;
        # flagged unconverged, rho_s then ran Brent's method, 0.4 -> 4.6 s, for the same value)
        refined = bool(ok[k]) or (bool(best[5]) and best[0] - float(val[k]) <= best[4])
        best = (float(val[k]), P[k].copy(), E[k], X[k], float(gap[k]), refined, 0.0)
    return best, more, 2 * len(P)


def _line_polished(D: StructuralData, cap: float, best: tuple, tau_min: float, axis_slack: float):
    """Step 6 (c) of :func:`search`: the candidates of :func:`line_axis_starts` within ``axis_slack`` of the
    best value, polished over the rotations about a line through their set
    (:func:`graspkit._rho_s_line.polish_line`) and re-solved by :func:`attained_v` with the set held on
    the axis; returns as :func:`_best_attained` (the SOCPs of the starts included)."""
    from . import _rho_s_line as ln

    starts, solves = line_axis_starts(D, cap, best[0], stop_at=best[0] * (1 + axis_slack))
    phis, axes, ok = [], [], []
    for v, p, e, x, S, sense in starts:
        if v <= best[0] * (1 + axis_slack):
            ph, conv = ln.polish_line(D, S, p, e, x)
            phis.append(ph)
            axes.append(S)
            ok.append(conv)
    best, more, n = _best_attained(D, cap, tau_min, best, phis, axes, ok)
    return best, more, solves + n


# ----------------------------------------------------------------------------- polish and axis candidates

#: the linear map w -> [w]_x (the matrix with [w]_x v = w x v), as ``(w @ _SKEW).reshape(..., 3, 3)``
_SKEW = np.zeros((3, 9))
_SKEW[2, 1], _SKEW[1, 2], _SKEW[2, 3], _SKEW[0, 5], _SKEW[1, 6], _SKEW[0, 7] = -1.0, 1.0, 1.0, -1.0, -1.0, 1.0


def _skew(w: np.ndarray) -> np.ndarray:
    """[w]_x of the vectors ``w`` (..., 3): (..., 3, 3), with [w]_x v = w x v."""
    return (w @ _SKEW).reshape(w.shape[:-1] + (3, 3))


def _offset_columns(E: np.ndarray, col: np.ndarray, n: int) -> np.ndarray:
    """d r_k / d z (k, 3, n) of the contact points ``r_k = R0_k + E_k x_k`` (``E`` (k, 3, 2) the face
    bases ``[o_k t_k]``) whose offsets ``x_k`` are the variables ``col[k], col[k] + 1`` of ``z`` (n,)."""
    out = np.zeros((len(E), 3, n))
    k = np.arange(len(E))
    out[k, :, col] = E[:, :, 0]
    out[k, :, col + 1] = E[:, :, 1]
    return out


class _SmoothCones:
    r"""The smooth cone rows of the contacts ``idx`` and their Jacobians, from the motion :math:`\delta_k` at
    the contacts and the rotation :math:`\varphi` (scaled frame): with ``g = (d_n, d_o, d_t)`` (the rows of
    ``G_k = [n_k o_k t_k]^T`` times :math:`\delta_k`) and :math:`d_s = n_k^T\varphi`,
    :math:`\zeta_k = d_n - q`, :math:`q = \sqrt{\mu^2(d_o^2 + d_t^2) + (\mu_s d_s)^2 + 10^{-300}}` (the
    cone :math:`d_n \ge \|y\|`, written so that it is smooth where ``q > 0``), and the soft linear pairs
    :math:`d_n \mp \mu_s d_s`.  The Jacobian is the chain rule:
    :math:`d\zeta = dd_n - (\mu^2(d_o\,dd_o + d_t\,dd_t) + \mu_s^2 d_s\,dd_s)/q` (bounded where ``q -> 0``:
    :math:`q \ge \mu\|(d_o, d_t)\|`)."""

    def __init__(self, D: StructuralData, idx: np.ndarray):
        self.G = np.stack([D.n[idx], D.o[idx], D.t[idx]], axis=1)  # (k, 3, 3)
        self.n = D.n[idx]
        self.mu, self.soc = D.mu[idx], D.soc_mu_s[idx]
        self.mu2, self.soc2 = self.mu**2, self.soc**2
        s = D.spin_lin[idx]
        self.s = s if s.any() else None
        self.lin = D.lin_mu_s[idx][s]

    def project(self, delta: np.ndarray) -> np.ndarray:
        """``g = G_k delta_k`` (k, 3)."""
        return (self.G @ delta[:, :, None])[:, :, 0]

    def values(self, g: np.ndarray, ds: np.ndarray):
        """``zeta`` (k,) and the soft linear pair rows (a list of two arrays, or empty)."""
        dn, do, dt = g[:, 0], g[:, 1], g[:, 2]
        zeta = dn - np.sqrt(self.mu2 * (do * do + dt * dt) + (self.soc * ds) ** 2 + 1e-300)
        if self.s is None:
            return zeta, []
        return zeta, [dn[self.s] - self.lin * ds[self.s], dn[self.s] + self.lin * ds[self.s]]

    def jacobians(self, g: np.ndarray, Dg: np.ndarray, ds: np.ndarray, Dds: np.ndarray):
        """The rows of :meth:`values` differentiated: ``Dg`` (k, 3, n) = d g / d z, ``Dds`` (k, n)."""
        do, dt = g[:, 1], g[:, 2]
        q = np.sqrt(self.mu2 * (do * do + dt * dt) + (self.soc * ds) ** 2 + 1e-300)
        w = (self.mu2 / q)[:, None]
        Dz = Dg[:, 0] - w * (do[:, None] * Dg[:, 1] + dt[:, None] * Dg[:, 2]) - (self.soc2 * ds / q)[:, None] * Dds
        if self.s is None:
            return Dz, []
        Dn, Ds, lin = Dg[self.s, 0], Dds[self.s], self.lin[:, None]
        return Dz, [Dn - lin * Ds, Dn + lin * Ds]


def _disc_jacobian(t: float, x: np.ndarray, tcol: int, xcol: np.ndarray, n: int) -> np.ndarray:
    """d(t^2 - ||x_k||^2)/dz (k, n), ``t`` the variable ``tcol`` and ``x_k`` the variables ``xcol[k], xcol[k] + 1``."""
    J = np.zeros((len(x), n))
    k = np.arange(len(x))
    J[:, tcol] = 2.0 * t
    J[k, xcol] = -2.0 * x[:, 0]
    J[k, xcol + 1] = -2.0 * x[:, 1]
    return J


def _slsqp_converged(res, cons, jac, grad: np.ndarray, viol: float = 1e-12, stat: float = 1e-7) -> bool:
    r"""Whether SLSQP's end point ``res`` (of min f s.t. ``cons(z) >= 0``, constant gradient ``grad``) is a local
    minimum to first order: SLSQP reports success, or it stopped because its line search found no descent
    (status 8) at a KKT point: every row ``>= -viol``, :math:`|\nabla f - J^T\lambda|_\infty \le` ``stat`` and
    :math:`|\lambda_i c_i| \le` ``viol`` with SLSQP's multipliers :math:`\lambda \ge 0`.  With the exact
    Jacobians the second happens at minima reached to rounding (seeded grasp 199 at kappa 2, 234 at kappa 1:
    rows >= -1.3e-13, stationarity <= 1.1e-8; where status 8 came from a point that is not a minimum,
    stationarity 3e-3 to 2e-2), where the finite-difference Jacobian had ended with success."""
    if res.success:
        return True
    lam = getattr(res, "multipliers", None)
    if res.status != 8 or lam is None:
        return False
    c = cons(res.x)
    if len(lam) != len(c) or not np.isfinite(c).all() or c.min() < -viol or lam.min() < 0:
        return False
    return bool(np.abs(grad - jac(res.x).T @ lam).max() <= stat and np.abs(lam * c).max() <= viol)


def _smooth_cones(D: StructuralData, phi0: np.ndarray, B: np.ndarray):
    r"""The constraints of the joint problem at ``phi = phi0 + B w`` as smooth functions of
    ``z = (epsilon, w, t, x)`` (scaled frame), all ``>= 0``: the cones of eqs. 12-14 as
    :math:`d_n - \sqrt{\mu^2(d_o^2 + d_t^2) + (\mu_s d_s)^2}` (:class:`_SmoothCones`; they reach the apex
    :math:`\delta_i = 0`, where the barrier form has no interior), the soft linear torsion pairs
    :math:`d_n \mp \mu_s d_s` and :math:`t^2 - \|x_i\|^2`.  Returns ``(cons, jac)``: the rows and their
    analytic Jacobian (rows, n): :math:`\delta_i = \varepsilon + \varphi\times r_i` with
    :math:`r_i = R_{0i} + [o_i\ t_i]x_i`, so :math:`d\delta_i = d\varepsilon + [\varphi]_\times dr_i -
    [r_i]_\times B\,dw`."""
    m = D.m
    n = 6 + 2 * m
    C = _SmoothCones(D, np.arange(m))
    E = np.stack([D.o, D.t], axis=2)  # (m, 3, 2)
    xcol = 6 + 2 * np.arange(m)
    Deps = np.zeros((3, n))
    Deps[:, 0:3] = np.eye(3)
    Dphi = np.zeros((3, n))
    Dphi[:, 3:5] = B
    Dr = _offset_columns(E, xcol, n)
    Dds = D.n @ Dphi

    def parts(z):
        phi = phi0 + B @ z[3:5]
        x = z[6:].reshape(m, 2)
        r = D.R0 + (E @ x[:, :, None])[:, :, 0]
        delta = z[0:3] + r @ _skew(phi).T
        return phi, x, r, C.project(delta), D.n @ phi

    def cons(z):
        phi, x, r, g, ds = parts(z)
        zeta, lin = C.values(g, ds)
        return np.concatenate([zeta, z[5] * z[5] - (x * x).sum(1)] + lin)

    def jac(z):
        phi, x, r, g, ds = parts(z)
        Ddelta = Deps + _skew(phi) @ Dr - _skew(r) @ Dphi
        Dz, lin = C.jacobians(g, C.G @ Ddelta, ds, Dds)
        return np.vstack([Dz, _disc_jacobian(z[5], x, 5, xcol, n)] + lin)

    return cons, jac


def polish(D: StructuralData, phi: np.ndarray, eps: np.ndarray, x: np.ndarray, t: float, *, max_iter: int = 100):
    """A local solve (scipy SLSQP) of the full problem min t s.t. zeta_i(u, x_i) >= 0, ||x_i|| <= t over
    ``(epsilon, phi, t, x)`` from one point (scaled frame, unit ``phi``), with the smooth constraints of
    :func:`_smooth_cones` -- which, unlike the barrier, reach degenerate minima (contacts at the apex
    of their cone, on the rotation axis).  Returns the unit direction, ``(eps, x)`` for it (not
    necessarily feasible: the caller re-solves at the direction) and whether SLSQP converged."""
    from scipy.optimize import minimize

    B = tangent_basis(phi[None])[0]
    z0 = np.concatenate([eps, np.zeros(2), [t], x.ravel()])
    c = np.zeros_like(z0)
    c[5] = 1.0
    cons, jac = _smooth_cones(D, phi, B)
    res = minimize(lambda z: z[5], z0, jac=lambda z: c, method="SLSQP",
                   constraints=[{"type": "ineq", "fun": cons, "jac": jac}],
                   options={"maxiter": max_iter, "ftol": 1e-14})
    z = res.x
    p = phi + B @ z[3:5]
    nrm = float(np.linalg.norm(p))
    return p / nrm, z[0:3] / nrm, z[6:].reshape(D.m, 2), _slsqp_converged(res, cons, jac, c)


def _hard(D: StructuralData) -> np.ndarray:
    return (D.mu > 0) & (D.soc_mu_s == 0) & ~D.spin_lin


def attained_v(D: StructuralData, phi: np.ndarray, cap: float, tau_min: float, axis: np.ndarray | None = None,
               ztol: float = 1e-12):
    """v at the unit directions ``phi`` (K, 3) by the barrier (kept where it is exact, ``relax = 0``)
    and, where ``axis`` (K, m) marks hard contacts, by :func:`graspkit._rho_s_bound.axis_v` with those
    contacts held on the rotation axis; a value is kept only when its point has every
    ``zeta_i >= -ztol`` recomputed explicitly (it is then ``max_i ||x_i||``).  Returns
    ``(value, eps, x, gap)`` (K,), (K, 3), (K, m, 2), (K,), ``inf`` where nothing is attained."""
    from . import _rho_s_bound as bd

    K = len(phi)
    val, E, X, gap = np.full(K, np.inf), np.zeros((K, 3)), np.zeros((K, D.m, 2)), np.zeros(K)

    def take(j, t, e, x, gp):
        fin = np.isfinite(t)
        if not fin.any():
            return
        z = bd.zeta_scaled(D, e[fin], phi[j][fin], x[fin])
        ok = np.flatnonzero(fin)[z.min(1) >= -ztol]
        tt = np.hypot(x[ok, :, 0], x[ok, :, 1]).max(1)
        jj = j[ok]
        better = tt < val[jj]
        jj, ok, tt = jj[better], ok[better], tt[better]
        val[jj], E[jj], X[jj], gap[jj] = tt, e[ok], x[ok], gp[ok]

    sol = solve_v(D, phi, cap, tau_min=tau_min)
    exact = sol.relax == 0
    take(np.arange(K)[exact], np.where(exact, sol.v, np.inf)[exact], sol.eps[exact], sol.x[exact], sol.gap[exact])
    if axis is not None:
        for pat in np.unique(axis[axis.any(1)], axis=0):
            j = np.flatnonzero((axis == pat).all(1))
            t, e, x = bd.axis_v(D, phi[j], pat, cap)
            take(j, t, e, x, np.full(len(j), 2e-9))
    return val, E, X, gap


def _axis_hits(D: StructuralData, phi: np.ndarray, eps: np.ndarray, x: np.ndarray, tol: float = 1e-6) -> np.ndarray:
    """Hard contacts whose motion delta_i vanishes (``< tol``, scaled) at a point: (m,) bool."""
    r = D.R0 + x[:, 0:1] * D.o + x[:, 1:2] * D.t
    return (np.linalg.norm(eps + _cross(phi[None], r), axis=1) < tol) & _hard(D)


def _best_held_start(D: StructuralData, P: np.ndarray, S: np.ndarray, cap: float, gap_tol: float, max_iter: int,
                     stop_at: float):
    """``axis_v`` at the unit directions ``P`` with the hard contacts ``S`` held on the axis (below ``cap``, to a
    gap ``gap_tol`` or ``max_iter`` Newton steps per phase, or until a lower bound reaches ``stop_at``): the
    best point whose ``zeta_i >= -1e-12`` recomputed, ``(t, phi, eps, x)`` (scaled), or ``None``."""
    from . import _rho_s_bound as bd

    t, e, x = bd.axis_v(D, P, S, cap, gap_tol=gap_tol, max_iter=max_iter, stop_at=stop_at)
    fin = np.isfinite(t)
    if fin.any():
        z = bd.zeta_scaled(D, e[fin], P[fin], x[fin])
        t[np.flatnonzero(fin)[z.min(1) < -1e-12]] = np.inf
    k = int(np.argmin(t))
    return (float(t[k]), P[k], e[k], x[k]) if np.isfinite(t[k]) else None


def _screened_chords(D: StructuralData, b: float, best: float | None):
    """Per pair of hard contacts ``i < j`` and sense of rotation (both: the consistent one depends on the
    geometry, not on the order of the contacts; grasp 17 with its contacts listed in reverse: 1.37 with one
    sense, 0.7478), ``(i, j, sense, p0, nd, swing)``: the unit chord ``p0 = sense (R0_i - R0_j) / nd``, and
    the swing ``asin(2 b / nd)`` of an axis through both discs of radius ``b``.  Left out: coincident nominal
    points, and, when ``best`` is given and ``2 b < nd``, the pairs whose whole swing cap the closed-form
    bound :func:`graspkit._rho_s_bound.cap_screen` puts above ``best``."""
    hit = _CHORDS[0]
    if hit is not None and hit[0] is D and hit[1] == b and hit[2] == best:  # step 6 (a) then (c), best unchanged
        yield from hit[3]
        return
    out = list(_chords(D, b, best))
    _CHORDS[0] = (D, b, best, out)
    yield from out


#: the last result of _screened_chords (its data, b, best and chords: step 6 (c) asks again with the same best)
_CHORDS: list = [None]


def _chords(D: StructuralData, b: float, best: float | None):
    """The chords of :func:`_screened_chords`, computed."""
    from . import _rho_s_bound as bd

    H = np.flatnonzero(_hard(D))
    for a in range(len(H)):
        for c in range(a + 1, len(H)):
            i, j = H[a], H[c]
            for sense in (1.0, -1.0):
                d = D.R0[i] - D.R0[j]
                nd = float(np.linalg.norm(d))
                if nd < 1e-9:
                    continue
                p0 = sense * d / nd
                swing = np.arcsin(min(1.0, 2 * b / nd))
                if best is not None and 2 * b < nd and \
                        bd.cap_screen(D, p0[None], np.array([2 * np.sin(swing / 2)]))[0] > best:
                    continue
                yield i, j, sense, p0, nd, swing


def pair_axis_starts(D: StructuralData, cap: float, best: float | None = None, ring: int = 8, start_gap: float = 1e-3,
                     start_iter: int = 60, stop_at: float = np.inf):
    """Degenerate candidates: for each pair of hard contacts, rotations about an axis through both
    (their nominal chord ``R0_i - R0_j`` and a ring of ``ring`` directions around it at an angle of
    half the chord's swing ``asin(2 b / |R0_i - R0_j|)`` (``b = best``, else ``cap``), at most 0.1),
    solved by ``axis_v`` with both held on the axis.  A pair is skipped when the closed-form bound
    :func:`graspkit._rho_s_bound.cap_screen` over the whole swing cap (every axis through both discs of
    radius ``b``) exceeds ``best``: no such motion can beat it.  The SOCPs are solved to a gap of
    ``start_gap * b`` or ``start_iter`` Newton steps per phase, or until their lower bound reaches
    ``stop_at``, only (they are starts of :func:`polish_axis`).  Both senses of rotation are tried.  Returns
    for each remaining pair and sense its best attained ``(value, phi, eps, x, mask, sense)`` (scaled),
    and the number of SOCPs."""
    b_ = cap if best is None or not np.isfinite(best) else best

    out, solves = [], 0
    for i, j, sense, p0, nd, swing in _screened_chords(D, b_, best):
        h = min(0.1, 0.5 * swing)
        Bs = tangent_basis(p0[None])[0]
        th = np.arange(ring) * (2 * np.pi / ring)
        P = np.vstack([p0, p0 + h * (np.cos(th)[:, None] * Bs[:, 0] + np.sin(th)[:, None] * Bs[:, 1])])
        P /= np.linalg.norm(P, axis=1, keepdims=True)
        if (friction_lower_bound(D, P) > stop_at).all():
            continue  # holding two contacts on the axis only adds constraints: v_axis >= v > stop_at
        if held_axis_infeasible(D, P, np.array([i, j]), min(stop_at, cap)).all():
            # no rotation about an axis through both (moved by at most min(stop_at, cap)) is consistent at any
            # direction of P, so axis_v has no point there with v <= stop_at (its zeta >= -1e-12 matches the
            # screen's 1e-12 margin) and the caller polishes only v <= stop_at: the pair adds nothing (the
            # wedge's only pair, whose 9 SOCPs were a sixth of its search).  All or nothing, so that a solved
            # batch keeps its shape (its bits)
            continue
        S = np.zeros(D.m, dtype=bool)
        S[[i, j]] = True
        solves += len(P)
        hit = _best_held_start(D, P, S, cap, start_gap * b_, start_iter, stop_at)
        if hit is not None:
            out.append(hit + (S, sense))
    return out, solves


def _axis_constraints(D: StructuralData, S: np.ndarray, sense: float):
    r"""The constraints of :func:`polish_axis` over ``z = (t, x_1..x_m)`` (scaled frame), all ``>= 0``: the
    smooth cones (:class:`_SmoothCones`) of the contacts not in ``S``, :math:`t^2 - \|x_k\|^2` for all, the soft
    linear pairs.  With :math:`r_k = R_{0k} + [o_k\ t_k]x_k`, :math:`\varphi = \pm(r_i - r_j)` and
    :math:`\varepsilon = -\varphi\times r_i`, :math:`\delta_k = \varphi\times w_k`, :math:`w_k = r_k - r_i`, so
    :math:`d\delta_k = [\varphi]_\times dw_k - [w_k]_\times d\varphi` with the constant
    :math:`d\varphi = \pm(dr_i - dr_j)`, :math:`dw_k = dr_k - dr_i`.  Returns ``(motion, cons, jac)``:
    ``motion(z)`` the rotation :math:`\varphi`, and the rows with their analytic Jacobian (rows, 1 + 2m)."""
    m = D.m
    n = 1 + 2 * m
    i, j = np.flatnonzero(S)
    F = np.flatnonzero(~S)
    C = _SmoothCones(D, F)
    E = np.stack([D.o, D.t], axis=2)  # (m, 3, 2)
    xcol = 1 + 2 * np.arange(m)
    Dr = _offset_columns(E, xcol, n)
    Dphi = sense * (Dr[i] - Dr[j])
    DW = Dr[F] - Dr[i]
    Dds = C.n @ Dphi

    def parts(z):
        x = z[1:].reshape(m, 2)
        r = D.R0 + (E @ x[:, :, None])[:, :, 0]
        phi = sense * (r[i] - r[j])
        W = r[F] - r[i]
        return x, phi, W, C.project(W @ _skew(phi).T), C.n @ phi

    def motion(z):
        return parts(z)[1]

    def cons(z):
        x, phi, W, g, ds = parts(z)
        zeta, lin = C.values(g, ds)
        return np.concatenate([zeta, z[0] * z[0] - (x * x).sum(1)] + lin)

    def jac(z):
        x, phi, W, g, ds = parts(z)
        Ddelta = _skew(phi) @ DW - _skew(W) @ Dphi
        Dz, lin = C.jacobians(g, C.G @ Ddelta, ds, Dds)
        return np.vstack([Dz, _disc_jacobian(z[0], x, 0, xcol, n)] + lin)

    return motion, cons, jac


def polish_axis(D: StructuralData, S: np.ndarray, x: np.ndarray, t: float, *, sense: float = 1.0,
                max_iter: int = 100):
    r"""A local solve (SLSQP) over the motions that keep the two hard contacts ``S`` (bool (m,)) on the
    rotation axis: with :math:`r_i = R_{0i} + X_i` the axis is the line through :math:`r_i, r_j`,
    :math:`\varphi = \pm(r_i - r_j)` (``sense``, ``i < j``), :math:`\varepsilon = -\varphi\times r_i` (so
    :math:`\delta_i = \delta_j = 0` identically), and the variables are ``(t, x)``; the other contacts keep the
    smooth cone constraints (:func:`_axis_constraints`, with their analytic Jacobian).  Returns the unit
    direction and whether SLSQP converged."""
    from scipy.optimize import minimize

    motion, cons, jac = _axis_constraints(D, S, sense)
    z0 = np.concatenate([[t], x.ravel()])
    c = np.zeros_like(z0)
    c[0] = 1.0
    res = minimize(lambda z: z[0], z0, jac=lambda z: c, method="SLSQP",
                   constraints=[{"type": "ineq", "fun": cons, "jac": jac}],
                   options={"maxiter": max_iter, "ftol": 1e-14})
    phi = motion(res.x)
    return phi / np.linalg.norm(phi), _slsqp_converged(res, cons, jac, c)


def _set_widths(R: np.ndarray) -> np.ndarray:
    r"""Twice the least radius of a cylinder round three points, for the triangles ``R`` (K, 3, 3): the
    smallest altitude (twice the area over the longest side).  A line within ``b`` of all three
    points exists only when it is at most ``2 b`` (a line's distances are at least those of its
    projection on the plane orthogonal to it, and the width of a triangle inside a disc of radius
    ``b`` is at most ``2 b``; the line in the triangle's plane midway across the smallest altitude attains
    half of it)."""
    e = np.stack([R[:, 1] - R[:, 2], R[:, 2] - R[:, 0], R[:, 0] - R[:, 1]], axis=1)
    area2 = np.linalg.norm(_cross(e[:, 0], e[:, 1]), axis=1)
    return area2 / np.linalg.norm(e, axis=2).max(1)


def line_sets(D: StructuralData, b: float) -> list:
    """The sets of three or more hard contacts (sorted index arrays) whose nominal points a line can pass
    within ``b`` (scaled) of (:func:`_set_widths` of every triple of the set at most ``2 b``): the
    contacts a rotation axis can meet where they are moved to, by at most ``b`` in their faces."""
    from itertools import combinations

    H = np.flatnonzero(_hard(D))
    if len(H) < 3:
        return []
    tri = np.array(list(combinations(H, 3)))
    fits = {tuple(t) for t in tri[_set_widths(D.R0[tri]) <= 2 * b]}
    out, level = [], sorted(fits)
    while level:
        out += [np.array(s) for s in level]
        grown = {s + (h,) for s in level for h in H[H > s[-1]]}
        level = sorted(s for s in grown if all(t in fits for t in combinations(s, 3)))
    return out


def line_axis_starts(D: StructuralData, cap: float, best: float, ring: int = 8, start_gap: float = 1e-3,
                     start_iter: int = 60, stop_at: float = np.inf):
    r"""Degenerate candidates with three or more hard contacts on the rotation axis (:func:`line_sets`
    with ``b = best``): for each set and sense of rotation, the best-fit line of its nominal points
    (their principal direction, oriented along the chord of the set's farthest pair) and a ring of
    ``ring`` directions round it, as :func:`pair_axis_starts` does, solved by ``axis_v`` with the whole set
    held on the axis.  A set is skipped when the closed-form bound
    :func:`graspkit._rho_s_bound.cap_screen` over the swing cap of its farthest pair exceeds ``best``
    (every axis through the set passes through that pair's discs of radius ``best``); of the start
    directions only those that pass :func:`held_axis_infeasible` and :func:`friction_lower_bound` (at
    ``stop_at``) are solved, below ``stop_at``.  Returns, like
    :func:`pair_axis_starts`, the best attained ``(value, phi, eps, x, mask, sense)`` (scaled) of each set and
    sense that has one, and the number of SOCPs."""
    from . import _rho_s_bound as bd

    out, solves = [], 0
    for idx in line_sets(D, best):
        R = D.R0[idx]
        far = np.linalg.norm(R[:, None] - R[None], axis=2)
        i, j = np.unravel_index(int(np.argmax(far)), far.shape)
        i, j = min(i, j), max(i, j)
        chord = R[i] - R[j]
        nd = float(np.linalg.norm(chord))
        d = np.linalg.svd(R - R.mean(0))[2][0]
        d = d if d @ chord >= 0 else -d
        swing = np.arcsin(min(1.0, 2 * best / nd))
        S = np.zeros(D.m, dtype=bool)
        S[idx] = True
        for sense in (1.0, -1.0):
            if 2 * best < nd and bd.cap_screen(D, sense * chord[None] / nd, np.array([2 * np.sin(swing / 2)]))[0] > best:
                continue
            p0 = sense * d
            h = min(0.1, 0.5 * swing)
            Bs = tangent_basis(p0[None])[0]
            th = np.arange(ring) * (2 * np.pi / ring)
            P = np.vstack([p0, p0 + h * (np.cos(th)[:, None] * Bs[:, 0] + np.sin(th)[:, None] * Bs[:, 1])])
            P /= np.linalg.norm(P, axis=1, keepdims=True)
            P = P[(friction_lower_bound(D, P) <= stop_at) & ~held_axis_infeasible(D, P, idx, min(stop_at, cap))]
            if len(P) == 0:
                continue
            solves += len(P)
            hit = _best_held_start(D, P, S, min(cap, stop_at), start_gap * best, start_iter, stop_at)
            if hit is not None:
                out.append(hit + (S, sense))
    return out, solves


#: the rings of :func:`wide_pair_starts`: their angles from the chord (fractions of the swing) and the
#: largest arc between neighbouring directions of a ring (radians)
WIDE_RINGS = (0.6, 0.9)
WIDE_SPACING = 0.2


def _ring(p0: np.ndarray, Bs: np.ndarray, a: float) -> np.ndarray:
    """The directions at angle ``a`` from the unit ``p0`` (``Bs``: an orthonormal basis of its complement, (3, 2)),
    at least 8 and about ``WIDE_SPACING`` apart along the ring."""
    k = max(8, int(np.ceil(2 * np.pi * np.sin(a) / WIDE_SPACING)))
    th = np.arange(k) * (2 * np.pi / k)
    return p0 * np.cos(a) + np.sin(a) * (np.cos(th)[:, None] * Bs[:, 0] + np.sin(th)[:, None] * Bs[:, 1])


def wide_pair_starts(D: StructuralData, cap: float, best: float, start_gap: float = 1e-3, start_iter: int = 60,
                     stop_at: float = np.inf, skip: frozenset = frozenset()):
    r"""Degenerate pair candidates far from the chord: :func:`pair_axis_starts` tries the chord of each pair of
    hard contacts and a ring at most 0.1 round it, but a consistent rotation about a line through two moved
    contacts may lean by up to the whole swing ``asin(2 b / |R0_i - R0_j|)`` (``b = best``; seeded grasp 415
    at kappa 1: 16 degrees of a 22-degree swing, the axis infeasible below the cap within 0.25 of the
    chord).  For each pair and sense not in ``skip`` (``(i, j, sense)``) and not excluded by the closed-form
    bound of :func:`pair_axis_starts`, rings at the fractions ``WIDE_RINGS`` of the swing (directions at most
    ``WIDE_SPACING`` apart), those that pass :func:`held_axis_infeasible` and whose :func:`friction_lower_bound`
    is at most ``stop_at`` solved by ``axis_v`` with both held on the axis, below ``stop_at`` (so that phase 1
    proves the others infeasible).  Returns as :func:`pair_axis_starts`."""
    out, solves = [], 0
    for i, j, sense, p0, nd, swing in _screened_chords(D, best, best):
        if (i, j, sense) in skip:
            continue
        Bs = tangent_basis(p0[None])[0]
        P = np.vstack([_ring(p0, Bs, a) for a in swing * np.asarray(WIDE_RINGS)])
        P = P[~held_axis_infeasible(D, P, np.array([i, j]), min(stop_at, cap))]
        P = P[friction_lower_bound(D, P) <= stop_at] if len(P) else P
        if len(P) == 0:
            continue
        S = np.zeros(D.m, dtype=bool)
        S[[i, j]] = True
        solves += len(P)
        hit = _best_held_start(D, P, S, min(cap, stop_at), start_gap * best, start_iter, stop_at)
        if hit is not None:
            out.append(hit + (S, sense))
    return out, solves


#: the in-face directions of the rows of :func:`held_axis_infeasible` for each contact with friction
HELD_ROW_SIDES = 8


def held_axis_infeasible(D: StructuralData, P: np.ndarray, held: np.ndarray, b: float) -> np.ndarray:
    r"""A closed-form screen of rotations about an axis that meets the contacts ``held`` (indices) where
    they are moved to, by at most ``b`` (scaled), at the unit directions ``P`` (K, 3): True where no such
    rotation has :math:`\|x_k\| \le b` and :math:`\zeta_k \ge 0` for all ``k``.

    Such a motion is :math:`\delta_k = \varphi\times(R_{0k} + X_k - a)` with ``a`` on the axis, within ``b``
    of each held :math:`R_{0i}` across it (:math:`|a - p_i| \le b`, ``p_i`` the projection of
    :math:`R_{0i}` on the plane orthogonal to :math:`\varphi`).  Every model has
    :math:`\zeta_k \le N^T\delta_k` for each row :math:`N = n_k - \mu_k(\xi_1o_k + \xi_2t_k)` (``|xi| = 1``
    at ``HELD_ROW_SIDES`` angles, and ``xi = 0``), which needs
    :math:`a^Tw \le N^T(\varphi\times R_{0k}) + b\,\|(w^To_k, w^Tt_k)\|`, :math:`w = N\times\varphi` (the offset
    doing its best); it fails for every ``a`` within ``b`` of two held points when the least
    :math:`a^Tw` over the intersection of their discs (:func:`_lens_min`; over the disc,
    :math:`p_i^Tw - b\|w\|`, for one held contact) exceeds the right side, and for every ``a`` when the
    discs do not meet.  One row and one pair of held contacts at a time: a necessary condition only."""
    th = 2 * np.pi * np.arange(HELD_ROW_SIDES) / HELD_ROW_SIDES
    fric = np.flatnonzero(D.mu > 0)
    k = np.concatenate([np.arange(D.m), np.repeat(fric, HELD_ROW_SIDES)])
    c, s_ = np.tile(np.cos(th), len(fric)), np.tile(np.sin(th), len(fric))
    mu = np.concatenate([np.zeros(D.m), D.mu[fric].repeat(HELD_ROW_SIDES)])
    N = D.n[k] - mu[:, None] * (np.concatenate([np.zeros(D.m), c])[:, None] * D.o[k]
                                + np.concatenate([np.zeros(D.m), s_])[:, None] * D.t[k])
    free = ~np.isin(k, held)
    N, k = N[free], k[free]
    w = _cross(N[None], P[:, None, :])  # (K, J, 3)
    rhs = (N[None] * _cross(P[:, None, :], D.R0[k][None])).sum(-1)
    rhs = rhs + b * np.hypot((w * D.o[k][None]).sum(-1), (w * D.t[k][None]).sum(-1))
    held = np.atleast_1d(held)
    p = D.R0[held][None] - (P @ D.R0[held].T)[:, :, None] * P[:, None, :]  # (K, h, 3) held points across the axis
    if len(held) == 1:
        return (_disc_min(p[:, 0], w, b) > rhs + 1e-12).any(1)
    out = np.zeros(len(P), dtype=bool)
    for a in range(len(held)):
        for c in range(a + 1, len(held)):
            empty, low = _lens_min(p[:, a], p[:, c], P, w, b)
            out |= empty | (low > rhs + 1e-12).any(1)
    return out


def _disc_min(p: np.ndarray, w: np.ndarray, b: float) -> np.ndarray:
    """min of ``a^T w`` (K, J) over the disc of centre ``p`` (K, 3) and radius ``b`` in the plane of ``w``."""
    return (p[:, None, :] * w).sum(-1) - b * np.linalg.norm(w, axis=-1)


def _lens_min(p: np.ndarray, q: np.ndarray, P: np.ndarray, w: np.ndarray, b: float):
    """min of ``a^T w`` (K, J) over the intersection of the discs of radius ``b`` round ``p`` and ``q`` (K, 3)
    in the planes orthogonal to ``P`` (K, 3), with ``w`` (K, J, 3) in them: a disc's own minimiser when it
    lies in the other disc, else the lesser corner (where the circles cross); and where the discs do not
    meet (K,) (``min`` is then ``inf``)."""
    nw = np.linalg.norm(w, axis=-1, keepdims=True)
    u = np.where(nw > 0, w / np.where(nw > 0, nw, 1.0), 0.0)
    best = np.full(w.shape[:2], np.inf)
    for c0, c1 in ((p, q), (q, p)):
        arg = c0[:, None, :] - b * u
        inside = np.linalg.norm(arg - c1[:, None, :], axis=-1) <= b * (1 + 1e-12)
        best = np.where(inside, np.minimum(best, (arg * w).sum(-1)), best)
    half = 0.5 * np.linalg.norm(p - q, axis=1)
    empty = half > b
    v = _cross(P, p - q)
    v /= np.maximum(np.linalg.norm(v, axis=1, keepdims=True), 1e-300)
    h = np.sqrt(np.maximum(b * b - half * half, 0.0))
    mid = 0.5 * (p + q)
    for sg in (1.0, -1.0):
        corner = mid + sg * h[:, None] * v
        best = np.minimum(best, (corner[:, None, :] * w).sum(-1))
    return empty, np.where(empty[:, None], np.inf, best)
