r"""Force closure under friction and contact-position uncertainty (paper 003, Algorithms 1-3).

Friction may fall by a factor :math:`\kappa \ge 1` (eq. 10) and every contact may land anywhere in its
region :math:`R_i = S\cap \bar B(r_{0i}, \rho)` (eq. 11, :mod:`graspkit.contact_regions`).

* :func:`zeta_star` -- Algorithm 1, eq. (40):
  :math:`\zeta^*(\rho,\kappa) = \max_{\|u\|=1,\ r_i\in R_i} \min_i \zeta_i(u, r_i)`; the grasp is
  force-closure for every placement of the contacts in their regions iff :math:`\zeta^* < 0`.
* :func:`rho_s` -- Algorithm 2: the supremum :math:`\rho^s` of the radii that keep force closure, by the
  paper's bisection (``method="bisection"``, with its table of iterations, Tables 1-2), by a
  direct method without bisection (``method="direct"``; planar faces: the structural method,
  :math:`\rho^s = \min_{\hat\varphi\in S^2} v(\hat\varphi)`, :math:`v` a second-order-cone program per
  rotation direction, :mod:`graspkit._rho_s_structural`; with a
  curved region: :math:`\rho^s = \min_u \max_i d_i(u)` by screening and local solves,
  :mod:`graspkit._rho_s_curved`), or by a root finder (``method="brent"``, Brent's method on the
  continuous non-decreasing :math:`\zeta^*(\rho)`, Remark 3; also what ``"direct"`` falls back to
  when its own checks fail).
* :func:`rho_s_curve` -- Algorithm 3: :math:`\rho^s` over a grid of :math:`\kappa`, and the limit
  :math:`\kappa\to\infty` computed directly on the frictionless grasp (form closure, Remark 4).

Planar grasps (2-D contacts on the edges of a polygon, or on lines) are answered exactly by
:mod:`graspkit._robust_polygon`: sliding a contact along a straight edge only adds a pure torque, so
:math:`\zeta^*` is the better of two fixed-contact optima (every finger at the end of its segment in one
rotational sense) and :math:`\rho^s` the pure torques the unit-normal-force wrench polytope reaches;
``motion`` is then ``[eps_x, eps_y, omega]`` and positions are 2-D.

Method (Algorithm 1)
--------------------
For a fixed motion ``u`` the contacts decouple:
:math:`\zeta^* = \max_u \min_i g_i(u)`, :math:`g_i(u) = \max_{r\in R_i}\zeta_i(u, r)`.  On a planar face
(normal and frame constant) write :math:`r = r_{0i} + x_1 o_i + x_2 t_i`, :math:`\|x\|\le\rho`; with
:math:`\delta = \varepsilon + \varphi\times r` (eq. 12) the functional movement is

.. math:: d_n = a_0 + a^T x,\quad (d_o, d_t) = b + \varphi_n J x,\quad d_s = \varphi_n,

:math:`a = (-\varphi^T t, \varphi^T o)`, :math:`J` the rotation by +90 degrees, so
:math:`\zeta_i = a_0 + a^Tx - F(\|b + \varphi_n Jx\|)` is concave in ``x`` (``F`` convex: 0, :math:`\mu q`,
:math:`\sqrt{\mu^2q^2+\mu_s^2\varphi_n^2}`, :math:`\max(\mu q, \mu_s|\varphi_n|)`), and the six
coefficients are linear in ``u`` (:mod:`graspkit._alg1_planar`).  Its maximum over the disc is the
best of: the circle's local maximum near the best point of an angle grid (a safeguarded Newton
iteration in the angle, analytic derivatives), the kinks of ``F`` on the circle (closed form), the
maximiser of the linear part, the centre, and the closed-form unconstrained maximiser.  The outer
problem over the unit sphere has local maxima; it is solved by a dense deterministic sample of the
sphere (plus ``random_starts`` seeded samples, the fixed-contact optimum at the nominal positions
(:func:`_nominal_closure`, or its cheaper forms :func:`_curved_nominal_seed` and
:func:`_planar_nominal_seed`) and, on planar faces where no probed candidate is clearly positive, the
consistent motion of the structural :math:`\rho^s` search, :func:`_structural_seed`), screened with a
coarser angle grid (on planar faces in decreasing order of a closed-form upper bound of
:math:`\min_i g_i`, stopping once no candidate left can rank: the same choice as screening all, see
:func:`_screen`; spare starts beside them: the heads of the sample's basins, the candidates that one SQP
step lifts highest, :func:`_auditions`, and the random samples, which only add spares there,
:func:`_random_spares`), then a local method from the ``n_polish`` best distinct candidates.  On planar
faces (``rho > 0``) that is a sequential quadratic
programme on :math:`\max t` s.t. :math:`g_i(u)\ge t`, :math:`\|u\|=1`
(:func:`graspkit._alg1_planar.sqp`, all candidates at once): exact gradients of :math:`g_i` by the
envelope theorem, exact Hessians by the implicit function theorem in the maximiser's chart, the
subproblem solved in its dual (a quadratic over the simplex of multipliers), steps accepted on the
exact :math:`\min_i g_i`; it converges quadratically at a smooth optimum (``method =
"sample+sqp"``).  A candidate that is clearly beaten (it cannot catch up with a converged one in the
iterations left) is dropped; one whose iteration does not converge -- a non-smooth optimum, e.g. a
hard contact whose apex is on its region's boundary, 58 of 99 random cases -- is polished instead,
from the SQP's end point and from its screening point, by a joint local solve in the motion and the
positions (:mod:`graspkit._alg1_joint`: every contact's cone kept exact as second-order cones in the
bilinear movement components, a log-barrier Riemannian Newton method; its value is the exact
:math:`\min_i g_i` at its motion; ``method = "sample+sqp+joint"``); so is a dropped candidate within
``_JOINT_BAND`` of the best (the SQP's model, which dropped it, fails at such points: seeded grasp 40
at ``rho = 1``).  On the 180 seeded cases of grasps 0-59 at ``rho`` in {0.5, 1.5, 2.5} this reached
values up to 1.1e-2 higher than the alternating ascent it replaced (26 cases rose by more than 1e-9,
none fell by more than 6e-12), and on the 100 of them where the SQP leaves a start unconverged the
run took 3.1 times less on average (no case slower).  The result is a lower bound of the global
maximum (attained), not a certified one: against a stronger search of 440 starts abandoning none
(:func:`graspkit.testing.strong_planar_zeta_star`, bench/check_alg1_global.py) it is never short on
those 188 cases nor on 126 fresh ones (grasps 60-99 at the same radii plus the wedge), and short on 2
of grasps 100-139 (103 at 0.5 by 5.8e-3, 104 at 1.5 by 8.5e-4, as before these changes); with four
starts and the SQP's former multiplier rule it was short on three of the 188 (up to 3.6e-2, grasp 42
at 1.5; ``tests/test_alg1_global.py``).  At ``rho = 0`` the contacts are fixed and :math:`\zeta^*(0)` is the
force-closure quality, computed by :func:`graspkit.closure.force_closure` with a certified bracket
(``method = "force-closure"``; no sample).  The ascent (the only local method on curved regions)
alternates (a) the worst-case positions :math:`r_i^*(u)` and (b) the fixed-contact local maximiser of
:func:`graspkit._barrier.maximize_on_sphere` at those positions; each step cannot decrease
:math:`\min_i g_i`, and its fixed points are KKT points of eq. (40); when it slows down, a Newton step
on the joint first-order conditions (:func:`graspkit._curved_margins.kkt_newton`) takes over.  The
fixed-contact solves after the first of an ascent start at a small barrier weight (they start near the
last optimum), and the seeds that do not depend on :math:`\rho` are kept for later calls on the same
grasp data (a bounded cache).  ``tests/test_robustness_speedpath.py`` compares the default with a
dense run, and ``tests/test_alg1_planar.py`` checks the inner maxima and their derivatives against
brute force and finite differences.

Curved regions (cylinder, torus section).  The normal turns with ``r`` and :math:`\zeta_i` is not
concave in ``r``: :func:`graspkit._curved_margins.curved_margins` maximises it over the region
parametrised exactly in the surface parameters (a deterministic grid with the boundary curve, then
zooming grids on the boundary and Newton polishes inside, including the zero-slip points where the
cone's kink is).  The screening of the sphere sample uses the grid values only (a lower bound); on
curved regions it also includes rotations about the lines through two region points (they leave two
contacts at rest, the configurations where :math:`\zeta^*` crosses 0).  The alternation stalls on
curved regions (the fixed-contact step misses the curvature the moving contacts add to :math:`g_i`):
when it slows down, :func:`graspkit._curved_margins.kkt_newton` solves the joint first-order
conditions in ``u`` and the worst positions (a hard contact at the apex of its cone modelled by its
subgradient), and the result is kept only if the exact inner maximisation confirms the gain.  The
optimal motions of earlier runs on the same problem (other radii: Algorithms 2-3) are polished again
as extra starts (continuation in :math:`\rho`).  All the starts ascend side by side
(:func:`_ascend_together`: every round one call of the inner maximisation for all of them, and one
batched call each of the fixed-contact solves and of the Newton solves they ask for; a lane stops on
a point another lane has covered, and a crawl stops once its shrinking gains cannot lift it to another
lane's value), with the same steps as one ascent after another (to rounding).  The fixed-contact
solves after the first of an ascent start at a small barrier weight, as on planar faces.

Frames and units
----------------
``u = [epsilon; phi]`` mixes a translation (length) with a rotation (rad): :math:`\zeta^*` and ``u*`` depend
on the frame origin and unit (as in :mod:`graspkit.closure`); the verdict and :math:`\rho^s` do not
(:math:`\rho^s` is a length, invariant under rigid motions and scaled by a change of unit).

Scope
-----
Spatial grasps on planar faces (polyhedra, plane patches, or bare grasps: unbounded planes) and on
curved primitive surfaces (cylinders, torus sections; for :math:`\rho` below the tube diameter, and
on a torus below :math:`2(R - r)`, else a :class:`~graspkit.errors.SpecError`).  On curved regions
the worst-case ``offsets`` are surface-parameter offsets (see :class:`RobustnessResult`).  Known
limit: on the pipe of paper 003 the optimum near :math:`\rho^s` (:math:`|\zeta^*| \lesssim 10^{-3}`)
has two contacts almost at rest (one at the apex of its cone), in a basin so narrow that one run of
Algorithm 1 from the sphere sample misses it for :math:`\rho \in [1.8875, 1.8926]` (it returns a
local maximum up to 4.8e-4 lower, and the wrong verdict just above :math:`\rho^s = 1.8879486`).
The direct :func:`rho_s` does not rest on it (it only checks its answer by one run at
:math:`0.999\rho^s`); the bisection and Brent's method reach it by the continuation above (and
reproduce Table 2); :func:`zeta_star` reruns
after a short continuation from :math:`1.005\rho .. 1.04\rho` when :math:`|\zeta^*| \le 10^{-4}`
times the scale (values there are then within about 2e-6 of the maximum, not to rounding: the
Newton step does not converge at that nearly degenerate optimum).

Algorithm 1 is not certified globally optimal at ``rho > 0``: its value is attained (a lower bound of
:math:`\zeta^*`, every contact in its region) and on the paper's examples the same from every seed.  On
seeded random planar grasps of mixed models the optimum is often not smooth (a hard or soft-linear
contact at the apex of its cone on its region's boundary); with the alternating ascent as the polish
there, a run 4 times denser found higher maxima in a few cases (grasp 7 at ``rho = 1.5``: -0.191029
against -0.200266); the joint solver reaches -0.1893647 by default (``tests/test_alg1_joint.py``).

Its *verdict* can be proven on planar faces: ``zeta_star(..., certify=rtol)`` proves force closure by a
certified lower bound :math:`\rho^s \ge \rho` (branch and bound over rotation directions) and the
opposite verdict by the attained point, and corrects the answer when the branch and bound meets a
consistent motion that the search missed (:mod:`graspkit._alg1_certificate`).  A positive *value* is
bracketed too: ``zeta_upper`` is a certified upper bound from a branch and bound over the rotation
directions, where eq. (40) with the rotation direction fixed is a second-order-cone program
(:mod:`graspkit._alg1_value_bound`; the wedge of Example 1 at ``rho = 4`` to a relative 1e-6 in about 1,500
programs).  Near zero, where rotations about an axis through two hard contacts' regions leave both at rest
on a plateau of value 0, a value within ``[-tolerance, 1e-3 x scale]`` is searched again from the positive
points of those fixed-rotation programs over the structural sample of directions
(:func:`_small_value_escape`).

References
----------
Y. Zheng and W.-H. Qian, "Coping with the grasping uncertainties in force-closure analysis", IJRR
24(4), 2005: eqs. (10)-(14), (40), Algorithms 1-3, section 6 (Examples 1-2, Tables 1-2).
"""

from __future__ import annotations

import dataclasses
import inspect
import math
import weakref
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np

from . import _alg1_certificate
from . import _alg1_joint
from . import _alg1_planar as _faces
from . import _robust_polygon
from ._barrier import maximize_on_sphere
from ._curved_margins import (apex_flags, curved_margins, curved_margins_many, kkt_newton_many, make_patch,
                              maximize_on_sphere_many)
from ._checks import check_positive
from ._wrench_sets import wrench_terms
from .closure import force_closure
from .contact_regions import PlanarRegion, SurfaceRegion, contact_regions, rho_upper
from .contacts import ContactModel
from .errors import SpecError
from .grasp import Grasp

__all__ = [
    "RobustnessResult",
    "RhoSResult",
    "RhoSCurve",
    "zeta_star",
    "rho_s",
    "rho_s_curve",
    "frictionless_grasp",
    "ZetaRhoCurve",
    "zeta_rho_curve",
]

_CODES = {ContactModel.FRICTIONLESS: 0, ContactModel.HARD: 1, ContactModel.SOFT_ELLIPTIC: 2, ContactModel.SOFT_LINEAR: 3}


# ----------------------------------------------------------------------------- problem data


@dataclass(frozen=True, eq=False)
class _Problem:
    grasp: Grasp  # friction already reduced by kappa
    regions: tuple
    r0: np.ndarray  # (m, 3)
    n: np.ndarray
    o: np.ndarray
    t: np.ndarray
    code: np.ndarray
    mu: np.ndarray
    mu_s: np.ndarray
    scale: float
    # curved regions (cylinder, torus): the SurfaceRegion of each such contact, None for planar ones;
    # their per-radius grids (graspkit._curved_margins.CurvedPatch) are cached in ``patches``
    surface_regions: tuple = ()
    patches: dict = dataclasses.field(default_factory=dict, repr=False)
    # curved regions: the optimal motions of earlier runs of Algorithm 1 on this problem (other radii),
    # polished again as extra candidates (a continuation in rho for Algorithms 2-3)
    warm: list = dataclasses.field(default_factory=list, repr=False)
    # seeds of Algorithm 1 that do not depend on rho, computed once per problem (Algorithms 2-3 run
    # Algorithm 1 many times on one problem): "nominal" (the fixed-contact optimum), for rho > 0 with curved
    # regions "curved-nominal" and on planar faces "planar-nominal" (cheaper forms of it, see _nominal_key) and,
    # on planar faces, ("structural", cap) (see _structural_seed)
    seeds: dict = dataclasses.field(default_factory=dict, repr=False)
    # planar faces: the constant data of graspkit._alg1_planar (the coefficient rows of every contact)
    faces: dict = dataclasses.field(default_factory=dict, repr=False)

    @property
    def curved(self) -> tuple[int, ...]:
        """Indices of the contacts on curved surfaces (normal varying over the region)."""
        return tuple(i for i, r in enumerate(self.surface_regions) if r is not None)


def _patch(P: _Problem, i: int, rho: float):
    key = (i, float(rho))
    pa = P.patches.get(key)
    if pa is None:
        pa = P.patches[key] = make_patch(P.surface_regions[i], rho)
    return pa


def _normal_wrench_scale(g: Grasp) -> float:
    """``wrench_terms(g).scale`` (the largest contact normal wrench, the unit of the tolerances), for spatial
    contacts without forming every wrench basis: the same rows ``[n; r x n]`` and norms, so bit for bit."""
    if any(c.dim != 3 for c in g.contacts):
        return wrench_terms(g).scale
    N = np.array([c.normal for c in g.contacts])
    R = np.array([c.position for c in g.contacts])
    return float(np.max(np.linalg.norm(np.hstack([N, np.cross(R, N)]), axis=1)))


def _problem(grasp: Grasp, regions: Sequence[Any], kappa: float, rho: float | None = None) -> _Problem:
    regions = list(regions)
    surf = tuple(reg if isinstance(reg, SurfaceRegion) else None for reg in regions)
    if rho is not None and rho > 0.0:
        for i, reg in enumerate(surf):
            if reg is not None:
                try:
                    make_patch(reg, rho, boundary=4, interior=1)  # refuses radii that wrap round a tube
                except SpecError as exc:
                    raise SpecError(f"contacts[{i}]: {exc}") from None
    g = grasp.reduced(kappa)
    # the frame at the nominal point (on a curved surface it varies over the region)
    fr = np.array([grasp.contacts[i].frame() if s is not None else reg.frame for i, (reg, s) in enumerate(zip(regions, surf))])
    return _Problem(
        grasp=g,
        regions=tuple(regions),
        r0=np.array([reg.center for reg in regions]),
        n=fr[:, :, 0],
        o=fr[:, :, 1],
        t=fr[:, :, 2],
        code=np.array([_CODES[c.model] for c in g.contacts]),
        mu=np.array([c.mu for c in g.contacts]),
        mu_s=np.array([c.mu_spin for c in g.contacts]),
        scale=_normal_wrench_scale(g),
        surface_regions=surf,
    )


def _resolve(source: Any, regions: Any = None) -> tuple[Grasp, tuple]:
    """The grasp of ``source`` and its contact regions (``regions``, when given, replaces them)."""
    from .spec import GraspFile

    if isinstance(source, GraspFile):
        grasp = source.require_grasp("robustness")
    elif isinstance(source, Grasp):
        grasp = source
    else:
        raise SpecError(f"source: must be a GraspFile or a Grasp, got {type(source).__name__}")
    if regions is not None:
        return grasp, tuple(regions)
    regs = _REGIONS.get(source)
    if regs is None:
        regs = _REGIONS[source] = contact_regions(source)
    return grasp, regs


#: The contact regions of the sources seen (both classes are frozen and compare by identity; the
#: regions are frozen too), so that repeated calls on one grasp (Algorithms 2-3, curves) build them
#: once: on the pipe of paper 003 that was 5 % of a run of Algorithm 1.
_REGIONS: "weakref.WeakKeyDictionary[Any, tuple]" = weakref.WeakKeyDictionary()


# ----------------------------------------------------------------------------- inner problem


def _coefficients(P: _Problem, u: np.ndarray):
    """Per (motion, contact) coefficients of zeta_i on the face: a0, a1, a2, b1, b2, s, each (N, m)."""
    eps, phi = u[:, :3], u[:, 3:]
    d0 = eps[:, None, :] + np.cross(phi[:, None, :], P.r0[None, :, :])
    a0 = np.einsum("nmk,mk->nm", d0, P.n)
    b1 = np.einsum("nmk,mk->nm", d0, P.o)
    b2 = np.einsum("nmk,mk->nm", d0, P.t)
    s = phi @ P.n.T
    a1 = -(phi @ P.t.T)
    a2 = phi @ P.o.T
    return a0, a1, a2, b1, b2, s


def _values(P: _Problem, C, x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
    """zeta_i at in-plane offsets (x1, x2) of shape (N, m) or (N, m, K) (eq. 40 step 2)."""
    a0, a1, a2, b1, b2, s = C
    if x1.ndim == 3:
        a0, a1, a2, b1, b2, s = (c[..., None] for c in C)
        code, mu, ms = P.code[:, None], P.mu[:, None], P.mu_s[:, None]
    else:
        code, mu, ms = P.code, P.mu, P.mu_s
    dn = a0 + a1 * x1 + a2 * x2
    q = np.hypot(b1 - s * x2, b2 + s * x1)
    F = np.where(code == 1, mu * q, 0.0)
    F = np.where(code == 2, np.hypot(mu * q, ms * s), F)
    F = np.where(code == 3, np.maximum(mu * q, ms * np.abs(s)), F)
    return dn - F


def _margins(P: _Problem, u: np.ndarray, rho: float, grid: int = 48, newton_iters: int = 16, accurate: bool = True):
    """g_i(u) = max over R_i of zeta_i(u, r), all contacts: ((N, m), (N, m, 2)).

    The second array holds, for a planar contact, the in-plane offset x of the maximiser
    r = r0 + x1 o + x2 t; for a curved contact, the offset of its surface parameters from the
    nominal ones (see :func:`_curved_margins`).  ``accurate=False`` screens curved regions on their
    grid only (a lower bound of g_i; planar faces are always exact)."""
    curved = P.curved if rho > 0.0 else ()
    if not curved:
        return _planar_margins(P, u, rho, grid, newton_iters)
    u = np.asarray(u, dtype=float)
    m = len(P.r0)
    G, X = np.empty((len(u), m)), np.empty((len(u), m, 2))
    planar = tuple(i for i in range(m) if i not in curved)
    if planar:
        G[:, list(planar)], X[:, list(planar)] = _faces.margins(_face_data(P, planar), u, rho, grid, newton_iters)
    cl = list(curved)
    if accurate:  # every curved contact's polish in one pass
        g, p = curved_margins_many([_patch(P, i, rho) for i in curved], P.code[cl], P.mu[cl], P.mu_s[cl], u)
        G[:, cl] = g
        X[:, cl] = p - np.array([P.surface_regions[i].params0 for i in curved])
        return G, X
    for i in curved:
        g, p = curved_margins(_patch(P, i, rho), int(P.code[i]), float(P.mu[i]), float(P.mu_s[i]), u, accurate=False)
        G[:, i] = g
        X[:, i] = p - P.surface_regions[i].params0
    return G, X


def _face_data(P: _Problem, which: tuple[int, ...] | None = None) -> "_faces.FaceData":
    """The planar-face data of :mod:`graspkit._alg1_planar` for the contacts ``which`` of ``P`` (default
    all), computed once per problem."""
    D = P.faces.get(which)
    if D is None:
        k = slice(None) if which is None else list(which)
        D = P.faces[which] = _faces.face_data(P.r0[k], P.n[k], P.o[k], P.t[k], P.code[k], P.mu[k], P.mu_s[k])
    return D


def _planar_margins(P: _Problem, u: np.ndarray, rho: float, grid: int = 48, newton_iters: int = 16):
    """g_i(u) = max over the disc ||x|| <= rho of zeta_i(u, x), all contacts: ((N, m), (N, m, 2)).

    Candidates (:func:`graspkit._alg1_planar.margins`): the circle (a grid of ``grid`` angles, then a
    safeguarded Newton iteration in the angle from the best one, at most ``newton_iters`` steps), the
    maximiser of the linear part on the circle (exact for frictionless contacts), the centre, and the
    closed-form unconstrained maximiser of the friction models when it lies in the disc; the best is
    returned.
    """
    return _faces.margins(_face_data(P), np.asarray(u, dtype=float), rho, grid, newton_iters)


def _positions(P: _Problem, x: np.ndarray) -> np.ndarray:
    """Points of the contacts at the offsets ``x`` (m, 2) returned by :func:`_margins`."""
    pos = P.r0 + x[:, 0:1] * P.o + x[:, 1:2] * P.t
    for i in P.curved:
        reg = P.surface_regions[i]
        pos[i] = reg.surface.point(reg.params0 + x[i])
    return pos


def _normals(P: _Problem, x: np.ndarray) -> np.ndarray:
    """Inward normals at the offsets ``x`` (m, 2): constant on a planar face."""
    nrm = P.n.copy()
    for i in P.curved:
        reg = P.surface_regions[i]
        nrm[i] = reg.surface.normal(reg.params0 + x[i])
    return nrm


def _grasp_at(P: _Problem, pos: np.ndarray, nrm: np.ndarray | None = None) -> Grasp:
    """The grasp with its contacts moved to ``pos`` (and, on curved surfaces, turned to ``nrm``)."""
    if nrm is None:
        cons = [dataclasses.replace(c, position=pos[i]) for i, c in enumerate(P.grasp.contacts)]
    else:
        cons = [dataclasses.replace(c, position=pos[i], normal=nrm[i]) for i, c in enumerate(P.grasp.contacts)]
    return Grasp(cons, coincident_tol=0.0)


#: Curved regions: the alternating ascent hands over to Newton's method (kkt_newton) once a step gains
#: less than this (relative to the problem's scale).
_NEWTON_GAIN = 1e-4
#: ... and stops this many alternations after its last Newton attempt (a crawl towards a non-smooth
#: point, typically a worse local maximum).
_CRAWL_ITERS = 15
#: ... and stops after 4 consecutive alternations gaining at most this (relative to the scale): a crawl
#: along a ridge (a contact at the apex of its cone on its region's boundary).  On planar faces such a
#: crawl gained ~6e-13 an alternation for hundreds of alternations (seeded grasp 14 at rho = 2.5:
#: 1.2e-10 in 195, the iteration limit), most of the cost of Algorithm 1 on random grasps.
_CRAWL_GAIN = 1e-9
_CRAWL_GAIN_PLANAR = 1e-10
#: zeta_star on curved regions: when |zeta*| <= _LADDER_BAND * scale, rerun after a continuation from
#: the radii rho * f, f in _LADDER (the optimum near rho^s sits in a narrow basin, see Scope).
_LADDER_BAND = 1e-4
_LADDER = (1.04, 1.02, 1.01, 1.005)
#: The fixed-contact barrier solves after the first of an ascent start from a point near the previous
#: optimum, so their barrier weight starts at this (relative) value instead of 1e-2 (planar faces; on
#: curved regions too, where on the pipe it leaves the values as they were to 5e-15 and skips 2 of the 7
#: stages, the ones far from the optimum, of every alternation after the first: the check run of the
#: direct rho^s alternates most).
_WARM_TAU0 = 1e-6
#: Planar faces: the screening of the sphere sample only ranks the candidates (the local solver
#: recomputes the exact inner maxima), so it searches the circle on a coarser grid with fewer Newton steps.
_SCREEN_GRID = 16
_SCREEN_NEWTON = 3
#: Curved regions: Newton attempts an ascent makes while the alternation still gains much (besides the
#: ones once it slows down): from the first fixed-contact optimum the joint Newton step usually
#: converges already (on the pipe it saves one alternation per start).
_EARLY_NEWTON = 1
#: Curved regions: Newton's worst positions and the exact inner maximisation's are the same maximisers
#: when within this times rho (see _newton_step).
_SAME_POINT = 1e-6


def _ascend(P: _Problem, u: np.ndarray, rho: float, max_iter: int, tol: float, known: Sequence[np.ndarray] = ()):
    """Alternating ascent from u: worst positions, then the fixed-contact local maximum.

    Stops early when it reaches (within 1e-6) an end point of an earlier ascent in ``known``: from
    there it would retrace that ascent, whose value is already recorded.  The alternation can stall
    short of the maximum (always on curved regions, see :func:`graspkit._curved_margins.kkt_newton`;
    on planar faces too: on 5 of 20 random planar cases it stopped 1e-5 to 1.4e-3 below a denser run,
    and on examples/mesh_box.yaml at rho = 0.01 3e-5 below): when it stops or slows down, a Newton step
    on the joint first-order conditions takes over, kept only when the exact inner maximisation
    confirms the gain (on curved regions it is also tried once after the first alternation,
    ``_EARLY_NEWTON``).  (The steps are those of :func:`_ascent`, run alone.)"""
    return _run_lanes(P, rho, [_ascent(P, u, rho, max_iter, tol, known)])[0]


def _run_lanes(P: _Problem, rho: float, lanes: list) -> list:
    """Run ascents (generators of :func:`_ascent`) side by side: each round, the motions every lane asks
    the inner maxima of go to one call of :func:`_margins` (on curved regions its cost is per call more
    than per motion), and each lane gets its rows back; the joint Newton solves they ask for
    (:class:`_NewtonRequest`) go to one call of :func:`graspkit._curved_margins.kkt_newton_many`, and
    the fixed-contact solves (:class:`_BarrierRequest`) to one call of
    :func:`graspkit._curved_margins.maximize_on_sphere_many`, in the same way.  Returns the lanes'
    results, in order."""
    out: list = [None] * len(lanes)
    pending: dict[int, Any] = {}

    def send(k: int, value: Any) -> None:
        try:
            pending[k] = lanes[k].send(value)
        except StopIteration as stop:
            del pending[k]
            out[k] = stop.value

    for k, lane in enumerate(lanes):
        try:
            pending[k] = next(lane)
        except StopIteration as stop:
            out[k] = stop.value
    while pending:
        # the joint Newton solves the lanes ask for, all at once (kkt_newton_many), until every lane
        # waits for inner maxima
        while True:
            asking = [k for k in pending if isinstance(pending[k], _NewtonRequest)]
            if asking:
                for k, got in zip(asking, kkt_newton_many([pending[k].problem for k in asking])):
                    send(k, got)
                continue
            asking = [k for k in pending if isinstance(pending[k], _BarrierRequest)]
            if not asking:
                break
            groups: dict = {}
            for k in asking:
                groups.setdefault((pending[k].terms.c.shape, pending[k].terms.B.shape), []).append(k)
            for ks in groups.values():
                rqs = [pending[k] for k in ks]
                if len(rqs) == 1:  # one problem: the one-problem solver itself
                    got = [maximize_on_sphere(rqs[0].terms, rqs[0].u, **rqs[0].options)[0]]
                else:
                    opts = {name: [rq.options.get(name, _BARRIER_DEFAULTS[name]) for rq in rqs] for name in _BARRIER_DEFAULTS}
                    got = maximize_on_sphere_many([rq.terms for rq in rqs], np.array([rq.u for rq in rqs]), **opts)
                for k, un in zip(ks, got):
                    send(k, un)
        if not pending:
            break
        keys = list(pending)
        G, X = _margins(P, np.vstack([pending[k] for k in keys]), rho)
        row = 0
        for k in keys:
            n = len(pending[k])
            send(k, (G[row:row + n], X[row:row + n]))
            row += n
    return out


#: The barrier weights of graspkit._barrier.maximize_on_sphere's defaults, read from its signature (a
#: _BarrierRequest's options override them).
_BARRIER_DEFAULTS = {name: inspect.signature(maximize_on_sphere).parameters[name].default for name in ("tau0", "tau_min")}


@dataclass(frozen=True, eq=False)
class _BarrierRequest:
    """What a curved-region lane yields to :func:`_run_lanes` for a fixed-contact solve: the margin terms at
    its worst positions, the start ``u`` and the options of
    :func:`graspkit._curved_margins.maximize_on_sphere_many` (all lanes asking at once share one call);
    the lane is sent the motion found."""

    terms: Any
    u: np.ndarray
    options: dict


@dataclass(frozen=True, eq=False)
class _NewtonRequest:
    """What a lane yields to :func:`_run_lanes` for a joint Newton solve: the arguments ``(u, offsets,
    active, geoms, codes, mu, ms, rho, kinks)`` of one problem of
    :func:`graspkit._curved_margins.kkt_newton_many`; the lane is sent its ``(u or None, info)``."""

    problem: tuple


def _ascent(P: _Problem, u: np.ndarray, rho: float, max_iter: int, tol: float, known: Sequence[np.ndarray] = (),
            at: list | None = None, beaten: Callable[[float], bool] | None = None):
    """The steps of :func:`_ascend` as a generator: it yields the motions (n, 6) whose inner maxima it
    needs and is sent ``_margins`` of them (see :func:`_run_lanes`); it returns (u, value, g, x).
    ``known`` is read at every check (a lane may see the points of the lanes beside it); ``at``, when
    given, is kept holding this lane's current motion and value.  ``beaten(v)``, when given, says whether
    a value ``v`` is below what another lane has already reached: a curved-region crawl (no Newton attempt
    left) stops when twice what it can still gain (:func:`_crawl_reach`: its gains shrink
    geometrically) would leave it beaten, as the planar SQP drops a start that cannot catch up."""
    G, X = yield u[None]
    val = float(G.min())
    curved = bool(P.curved) and rho > 0.0
    newton_left = 2
    just_newton = False  # the last step was Newton's: retry it only after the alternation moved on
    slow = since = 0
    early_left = _EARLY_NEWTON
    last_gain = math.nan
    warm = False  # planar faces: the solves after the first start near the last optimum
    warm_curved = False  # curved regions: the same, in the lanes' batched solves
    for _ in range(max_iter):
        if at is not None:
            at[:] = [u, val]
        terms = wrench_terms(_grasp_at(P, _positions(P, X[0]), _normals(P, X[0]) if P.curved else None))
        if curved:  # the lanes' fixed-contact solves side by side (see _run_lanes)
            un = yield _BarrierRequest(terms, u, dict(tau0=_WARM_TAU0) if warm_curved else {})
            warm_curved = True
        else:
            un, _ = maximize_on_sphere(terms, u, tau0=_WARM_TAU0) if warm else maximize_on_sphere(terms, u)
        warm = not P.curved
        Gn, Xn = yield un[None]
        vn = float(Gn.min())
        if any(float(np.linalg.norm(un - k)) < 1e-6 for k in known):
            if vn > val:
                u, val, G, X = un, vn, Gn, Xn
            break
        stop = vn <= val + tol
        gain = vn - val
        if vn > val:
            u, val, G, X = un, vn, Gn, Xn
        early = curved and early_left > 0 and not stop and not just_newton and gain > _NEWTON_GAIN * P.scale
        if early or (rho > 0.0 and newton_left > 0 and (stop or gain <= _NEWTON_GAIN * P.scale) and not just_newton):
            if early:
                early_left -= 1
            else:
                newton_left -= 1
            got = yield from _newton_steps(P, u, val, G[0], X[0], rho)
            if got is not None and got[1] > val + tol:
                u, val, G, X, settled = got
                just_newton = True
                if curved and any(float(np.linalg.norm(u - k)) < 1e-6 for k in known):
                    break  # Newton landed on an earlier ascent's end point (as above for the alternation)
                if curved and settled:
                    break  # the next alternation cannot gain (see _newton_steps)
                continue
        just_newton = just_newton and gain <= 1e-9 * P.scale
        if stop:
            break
        # the alternation can crawl towards a non-smooth point (a contact at the apex of its cone)
        # that Newton cannot resolve; stop once it gains almost nothing
        slow = slow + 1 if gain <= (_CRAWL_GAIN if curved else _CRAWL_GAIN_PLANAR) * P.scale else 0
        since = since + 1 if curved and newton_left == 0 else 0
        if slow >= 4 or since > _CRAWL_ITERS:
            break
        if since and beaten is not None and beaten(val + 2.0 * _crawl_reach(gain, last_gain, _CRAWL_ITERS + 1 - since)):
            break
        last_gain = gain
    if at is not None:
        at[:] = []
    return u, val, G[0], X[0]


def _crawl_reach(gain: float, last_gain: float, left: int) -> float:
    """What ``left`` more alternations of a crawl can add at most if its gains keep shrinking by the
    ratio of the last two (``gain`` after ``last_gain``), or, when they do not shrink, stay at ``gain``:
    ``gain * min(left, q / (1 - q))``."""
    gain = max(gain, 0.0)
    q = gain / last_gain if last_gain > 0 else math.inf
    return gain * (min(left, q / (1.0 - q)) if q < 1.0 else left)


#: Curved regions: the bands of _newton_steps' active sets, in the order tried: the wide one first (on
#: the pipe of Example 2 the first fixed-contact optimum of every ascent has C2 and C3 within 1e-3 but
#: not 1e-6 of the minimum, and the narrow band's model, C1 alone or C1 + C2, always failed, after
#: four residual evaluations; tests/test_curved_newton_steps.py).  Planar faces keep (1e-6, 1e-3).
_BANDS_CURVED = (1e-3, 1e-6)


def _newton_step(P: _Problem, u: np.ndarray, val: float, g: np.ndarray, x: np.ndarray, rho: float):
    r""":func:`graspkit._curved_margins.kkt_newton` from (u, worst positions x), for the contacts near
    the minimum of g; returns (u, value, G, X, settled) after the exact inner maximisation, or None.

    ``settled``: the fixed-contact problem at the new worst positions has its global optimum at u, so
    the next alternation cannot gain.  For fixed positions every :math:`\zeta_i` is concave in u (a
    linear function minus a norm of one), so :math:`\max t` s.t. :math:`\zeta_i(u)\ge t`,
    :math:`\|u\|\le 1` is convex; Newton's point satisfies its KKT conditions (multipliers
    :math:`\lambda \ge 0`, subgradients :math:`\|w\|\le 1` at a cone's apex, :math:`\nu > 0` for the
    ball) when the exact inner maximisation returns the same worst positions (within ``_SAME_POINT``
    times rho: the same maximisers, Newton's located to its finite-difference accuracy, ~1e-8 on the
    pipe, which moves the fixed-contact optimum by far less than the ascent's tolerance), and with
    :math:`t > 0` the ball's optimum is on the sphere."""
    return _run_lanes(P, rho, [_newton_steps(P, u, val, g, x, rho)])[0]


def _newton_steps(P: _Problem, u: np.ndarray, val: float, g: np.ndarray, x: np.ndarray, rho: float):
    """:func:`_newton_step` as a generator (it yields the motions whose inner maxima it needs, see
    :func:`_run_lanes`)."""
    geoms = [("curved", _patch(P, i, rho)) if P.surface_regions[i] is not None else ("planar", P.r0[i], P.n[i], P.o[i], P.t[i])
             for i in range(len(P.r0))]
    best = None
    tried: list[tuple] = []
    # active sets: the contacts within a band of the minimum; a contact whose worst position has a
    # slip below kink_rtol (relative) is modelled at the apex of its cone (the alternation crawls
    # towards such points, so a loose threshold first, then the smooth model)
    for band in _BANDS_CURVED if P.curved else (1e-6, 1e-3):
        act = tuple(int(i) for i in np.flatnonzero(g <= val + band * P.scale))
        for kink_rtol in (1e-2, 1e-7):
            kinks = apex_flags(u, x, act, geoms, P.code, rho, kink_rtol)
            if (act, kinks) in tried:  # the same model as an earlier attempt: the same outcome
                continue
            tried.append((act, kinks))
            un, info = yield _NewtonRequest((u, x, act, geoms, P.code, P.mu, P.mu_s, rho, kinks))
            if un is not None:
                break
        if un is None:
            continue
        Gn, Xn = yield un[None]
        vn = float(Gn.min())
        if vn > val and (best is None or vn > best[1]):
            pos = _positions(P, Xn[0])
            settled = vn > 0.0 and info["t"] > 0.0 and info["nu"] > 0.0 and all(
                float(np.linalg.norm(r - pos[i])) <= _SAME_POINT * rho for i, r in info["points"].items())
            best = (un, vn, Gn, Xn, settled)
            break
    return best


def _ascend_together(P: _Problem, starts: list, rho: float, max_iter: int, tol: float, ends: list) -> list:
    """Curved regions: the ascents from ``starts`` side by side (:func:`_run_lanes`).  As when they run
    one after the other, a lane stops when it reaches a point already covered: an end in ``ends``, the
    end of a lane that has finished, or the current point of an earlier lane still running (from there
    that lane carries on, its value already at least this one's); a crawling lane also stops when it
    cannot catch up with another (see :func:`_ascent`)."""
    n = len(starts)
    at: list[list] = [[] for _ in range(n)]
    done: list = []
    reached = [-math.inf]  # the best value of a finished lane

    class _Covered:
        """The points lane ``j`` checks against (read afresh at every check)."""

        def __init__(self, j: int) -> None:
            self.j = j

        def __iter__(self):
            yield from ends
            yield from done
            for i in range(self.j):
                yield from at[i][:1]

    def beaten(j: int) -> Callable[[float], bool]:
        """Whether a value is below the best of a finished lane or the current value of another lane
        (values only rise along an ascent: that lane ends at least there)."""
        return lambda v: v < max([reached[0]] + [a[1] for i, a in enumerate(at) if i != j and a]) - tol

    lanes = [_ascent(P, u0, rho, max_iter, tol, _Covered(j), at[j], beaten(j)) for j, u0 in enumerate(starts)]
    wrapped = [_recording(lane, done, reached) for lane in lanes]
    return _run_lanes(P, rho, wrapped)


def _recording(lane, done: list, reached: list):
    """Pass a lane's requests through; when it finishes, append its end motion to ``done`` and raise
    ``reached[0]`` to its value."""
    res = yield from lane
    done.append(res[0])
    reached[0] = max(reached[0], res[1])
    return res


def _axis_seeds(P: _Problem, rho: float, points: int = 16) -> np.ndarray:
    """Rotations about the lines through two region points (both signs), unit norm.

    Such a motion leaves both points at rest (delta = 0, zeta = 0 there), so it is the natural
    candidate where zeta* crosses 0; on the pipe of paper 003 the optimum near rho^s is within 1e-4
    of one (C1 and C3 almost at rest) in a basin too narrow for the sphere sample to hit.  Points:
    ``points`` on each region boundary and the centre."""
    pts = []
    for i in range(len(P.r0)):
        if P.surface_regions[i] is not None:
            pa = _patch(P, i, rho)
            k = np.linspace(0, pa.n_boundary, points, endpoint=False).astype(int)
            pts.append(np.vstack([pa.grid_pts[k], pa.r0[None]]))
        else:
            th = np.linspace(0, 2 * np.pi, points, endpoint=False)
            pts.append(np.vstack([P.r0[i] + rho * (np.cos(th)[:, None] * P.o[i] + np.sin(th)[:, None] * P.t[i]), P.r0[i][None]]))
    out = []
    m = len(pts)
    for i in range(m):
        for j in range(i + 1, m):
            a = np.repeat(pts[i], len(pts[j]), axis=0)
            b = np.tile(pts[j], (len(pts[i]), 1))
            phi = b - a
            nrm = np.linalg.norm(phi, axis=1, keepdims=True)
            phi = phi / np.where(nrm > 0, nrm, 1.0)
            u = np.hstack([-np.cross(phi, a), phi])
            out += [u, -u]
    U = np.vstack(out)
    return U / np.linalg.norm(U, axis=1, keepdims=True)


def _sphere_sample(n: int, rng: np.random.Generator) -> np.ndarray:
    x = rng.normal(size=(n, 6))
    return x / np.linalg.norm(x, axis=1, keepdims=True)


_DETERMINISTIC_SAMPLES: dict[int, np.ndarray] = {}


def _deterministic_sample(n: int) -> np.ndarray:
    """The fixed sample of Algorithm 1 (``_sphere_sample(n, default_rng(20050404))``), formed once per size
    (read-only)."""
    hit = _DETERMINISTIC_SAMPLES.get(n)
    if hit is None:
        hit = _DETERMINISTIC_SAMPLES[n] = _sphere_sample(n, np.random.default_rng(20050404))
        hit.flags.writeable = False
    return hit


# ----------------------------------------------------------------------------- results


@dataclass(frozen=True, eq=False)
class RobustnessResult:
    r"""Result of :func:`zeta_star` (Algorithm 1).

    Attributes
    ----------
    zeta_star : float
        :math:`\zeta^*(\rho,\kappa)` of eq. (40) (the largest value found; the ascent makes it a value
        attained by ``motion`` and ``worst_contacts``).
    force_closure : bool
        ``zeta_star < -tolerance``: force-closure for every placement in the regions.
    marginal : bool
        ``|zeta_star| <= tolerance`` (on the boundary within rounding; not called force-closure).
    motion : ndarray (6,)
        The unit motion ``u* = [epsilon; phi]`` (``(3,)``, ``[eps_x, eps_y, omega]``, for a planar grasp).
    worst_contacts : ndarray (m, 3)
        The worst-case positions :math:`r_i^*` (each contact's maximiser of :math:`\zeta_i(u^*, r)`).
    offsets : ndarray (m, 2)
        Where they are in their regions: on a planar face the in-face coordinates along the
        nominal ``(o_i, t_i)`` (:math:`r_i^* = r_{0i} + x_1 o_i + x_2 t_i`); on a curved surface
        (cylinder, torus section) the offset of the surface parameters from the nominal ones,
        :math:`r_i^* = S_i(p_{0i} + x)` (cylinder ``(theta, s)``, torus ``(phi, psi)``, as in
        :mod:`graspkit.geometry.surfaces`).
    worst_normals : ndarray (m, 3)
        Inward normals at the worst-case positions (the nominal ones on planar faces).
    contact_margins : ndarray (m,)
        :math:`g_i(u^*) = \max_{R_i}\zeta_i(u^*, \cdot)`; ``binding`` lists the contacts within
        ``tolerance`` of the minimum.
    rho, kappa, rho_U : float
        Radius, friction reduction rate and the regularity bound of the regions.
    method : str
        How the optimum was polished: ``"sample+sqp"`` (planar faces, the SQP of
        :func:`graspkit._alg1_planar.sqp`), ``"sample+sqp+joint"`` (some candidates also
        by the joint solver of :mod:`graspkit._alg1_joint`, where the SQP did not converge), ``"sample+alternating-ascent"``
        (curved regions), ``"force-closure"`` (``rho = 0``: the fixed-contact optimum of
        :func:`graspkit.closure.force_closure`, certified there); see the module docstring.
        ``"+certify"`` is appended when the branch and bound of ``certify`` found a consistent motion
        that Algorithm 1 had missed (the answer is then that motion's, polished), ``"+escape"`` when the
        search near zero (:func:`_small_value_escape`) raised the value.
    verdict_certified : bool or None
        With ``certify``: whether the verdict is proven (``None`` without ``certify``).  *Not
        force-closure* (or marginal) is proven by the attained point itself (re-evaluated);
        *force-closure* by the nominal grasp's certified bracket and a certified lower bound
        ``rho_s_lower >= rho`` of :math:`\rho^s` (no consistent motion needs less than that radius);
        ``False`` when the branch and bound's budget ran out first.
    rho_s_lower : float
        With ``certify`` on a force-closure verdict: the certified lower bound of :math:`\rho^s`
        reached (``nan`` otherwise).
    certificate : str
        With ``certify``: how the verdict was proven, or why not (and, for a positive value, its bracket).
    zeta_upper : float
        With ``certify`` on planar faces and a positive value: a certified upper bound of :math:`\zeta^*`
        (branch and bound over the rotation directions, :mod:`graspkit._alg1_value_bound`), so that
        ``zeta_star <= zeta* <= zeta_upper``; at ``rho = 0`` for either sign (the nominal grasp's certified
        bracket, :func:`graspkit.closure.force_closure`); ``nan`` otherwise.
    value_certified : bool or None
        Where ``zeta_upper`` is set: whether ``zeta_upper - zeta_star <= certify * |zeta_star|`` was reached
        (within ``certify_budget`` programs; ``None`` where ``zeta_upper`` is not set).
    """

    zeta_star: float
    force_closure: bool
    marginal: bool
    motion: np.ndarray
    worst_contacts: np.ndarray
    offsets: np.ndarray
    contact_margins: np.ndarray
    binding: tuple[int, ...]
    rho: float
    kappa: float
    rho_U: float
    tolerance: float
    method: str = "sample+alternating-ascent"
    worst_normals: np.ndarray | None = None
    verdict_certified: bool | None = None
    rho_s_lower: float = math.nan
    certificate: str = ""
    zeta_upper: float = math.nan
    value_certified: bool | None = None

    def to_dict(self) -> dict[str, Any]:
        return {
            "zeta_star": float(self.zeta_star),
            "force_closure": bool(self.force_closure),
            "marginal": bool(self.marginal),
            "motion": [float(v) for v in self.motion],
            "worst_contacts": self.worst_contacts.tolist(),
            "offsets": self.offsets.tolist(),
            "worst_normals": None if self.worst_normals is None else self.worst_normals.tolist(),
            "contact_margins": [float(v) for v in self.contact_margins],
            "binding": list(self.binding),
            "rho": float(self.rho),
            "kappa": float(self.kappa),
            "rho_U": float(self.rho_U) if math.isfinite(self.rho_U) else None,
            "tolerance": float(self.tolerance),
            "method": self.method,
            "verdict_certified": self.verdict_certified,
            "rho_s_lower": float(self.rho_s_lower) if math.isfinite(self.rho_s_lower) else None,
            "certificate": self.certificate,
            "zeta_upper": float(self.zeta_upper) if math.isfinite(self.zeta_upper) else None,
            "value_certified": self.value_certified,
        }


def _check_kappa(kappa: Any) -> float:
    kappa = check_positive(kappa, "kappa")
    if kappa < 1.0:
        raise SpecError(f"kappa: must be >= 1, got {kappa!r}")
    return float(kappa)


def _check_rho(rho: Any, rho_U: float) -> float:
    rho = check_positive(rho, "rho", allow_zero=True)
    if rho > rho_U * (1 + 1e-12):
        raise SpecError(
            f"rho: must be <= rho_U = {rho_U:.6g} (a region would reach a face edge, where points are not "
            f"regular; paper 003 eq. 11), got {rho!r}"
        )
    return float(rho)


def _nominal_closure(P: _Problem):
    """The force-closure test of the nominal grasp (``P.grasp`` is already reduced), with the polytope
    starts alone and the strictly centred barrier path of its polish (``follow="strict"``): its value is
    zeta*(0) and its motion Algorithm 1's answer at ``rho = 0``.  (It was also the nominal seed at
    ``rho > 0`` on planar faces until the look-ahead spares made a cheaper one safe,
    :func:`_planar_nominal_seed`.)"""
    return force_closure(_grasp_at(P, P.r0), 1.0, random_starts=0, _follow="strict")


def _nominal_verdict(P: _Problem):
    """The force-closure test of the nominal grasp for the planar direct rho^s, where only its verdict
    is used: the inner polytope refined only until it certifies the verdict (``bracket_rtol=1``: the
    verdict is that of :func:`_nominal_closure`, whose rounds only tighten the bracket further once the
    origin is inside, and the offset of the nearest facet only grows with them), and no polish (its
    ``zeta_star`` and ``motion`` are the best facet's: a lower bound).  Its motion seeds the check
    (:func:`_planar_check`), in place of Algorithm 1's own nominal seed.  On the wedge ~3.5 ms of CPU against
    10.7; on force-closure random grasps up to ~5x less (seeded grasp 12: 83 ms before)."""
    return force_closure(_grasp_at(P, P.r0), 1.0, random_starts=0, bracket_rtol=1.0, max_polish=1, _follow="none")


def _curved_nominal_seed(P: _Problem):
    """With curved regions: the force-closure test of the nominal grasp whose motion seeds Algorithm 1 at
    ``rho > 0`` (and whose verdict the curved direct rho^s uses): :func:`_nominal_closure`'s strict path,
    but the inner polytope refined only until it certifies the verdict (``bracket_rtol=1``) and the best
    start alone polished (``max_polish=1``).  On the pipe its motion is the strict one's to 4e-16, in 5.8 ms
    of CPU against 14.5, and zeta* of 183 cold curved cases (the pipe at 4 radii, the random grasps 0-59 of
    tests/test_rho_s_curved.py at 0.5, 1.5 and 3) moved by at most 1.7e-16.  Planar faces have their own
    cheaper seed (:func:`_planar_nominal_seed`).  ``zeta*(0)`` is the strict test's value everywhere."""
    return force_closure(_grasp_at(P, P.r0), 1.0, random_starts=0, bracket_rtol=1.0, max_polish=1, _follow="strict")


def _nominal_key(P: _Problem, rho: float) -> str:
    """The key in ``P.seeds`` of Algorithm 1's nominal seed at ``rho``: ``"nominal"`` (:func:`_nominal_closure`,
    whose value is zeta*(0)) at ``rho = 0``; above, ``"curved-nominal"`` (:func:`_curved_nominal_seed`) with a
    curved region and ``"planar-nominal"`` (:func:`_planar_nominal_seed`) on planar faces (the check of the
    direct rho^s gives its own there, :func:`_planar_check`)."""
    if rho == 0.0:
        return "nominal"
    return "curved-nominal" if P.curved else "planar-nominal"


def _planar_nominal_seed(P: _Problem):
    """On planar faces at ``rho > 0``: the force-closure test of the nominal grasp whose motion seeds Algorithm
    1, its inner polytope refined only until the verdict is certified (``bracket_rtol=1``) and the best start
    alone polished (``max_polish=1``), on the predictor path: 5.6 ms of CPU on the wedge against 10.7 for
    :func:`_nominal_closure` (whose value stays zeta*(0)).

    Planar faces took the strict seed until the look-ahead spares (``_LOOKAHEAD_SPARES``): the cheaper ones
    lost grasp 215's maximum at 1.5 (a spare that reached it turned on the seed's last digits) and grasp 78's
    at 1.5 (-0.0666076 -> -0.0678167, the predictor path).  With them, on the 786 cases of seeded grasps 0-259
    at rho 0.5, 1.5, 2.5 and the wedge, this seed and the strict path with the same refinement (7.4 ms) gave the
    strict seed's values to 5.6e-12 (none lower by more than 3.3e-12); the unpolished facet motion of
    :func:`_nominal_verdict` (3.5 ms) did not: grasp 132 at 2.5 fell by 7.3e-4, to a lower local maximum."""
    return force_closure(_grasp_at(P, P.r0), 1.0, random_starts=0, bracket_rtol=1.0, max_polish=1)


def _structural_seed(P: _Problem, rho: float) -> np.ndarray:
    """Planar faces: the unit motion attaining the structural :math:`\rho^s` search's minimum (no rows
    when no rotation is consistent below the cap), cached per cap in ``P.seeds``.

    It is consistent (every zeta_i >= 0) at every radius >= its own, so from there on it proves the
    grasp not force-closure whatever the sphere sample sees: without it, Algorithm 1 on a random grasp
    of soft-linear and hard contacts (tests/test_rho_s_structural.py, seed 7) missed the maximum at
    rho = 2.92 > rho^s = 2.8959 and called the grasp force-closure.

    :func:`zeta_star` computes it only where it can matter (``lazy_structural`` of :func:`_zeta`): the 64
    deterministic candidates of highest upper bound are screened first (:func:`_clearly_positive`), and only
    when none of their values (attained: lower bounds of zeta*) is clearly positive (``> tolerance``) does it
    join the candidates, at the end, so that the choice and the run are those it always had.  Otherwise the
    answer is attained above the tolerance, the verdict this seed protects is proven without it, and its
    value did not need it: on the 786 cases of seeded grasps 0-259 at rho 0.5, 1.5, 2.5 and the wedge, run
    without this seed, no positive value was lower by more than 2.5e-12, and the four lower by more (up to
    2.9e-2, grasp 35 at 2.5) are force-closure ones.  A first call on a grasp that is clearly not
    force-closure then skips the structural search (22 ms of CPU on the wedge).  Two variants were dropped:
    checked after the whole screening, the run repeats the screening wherever the grasp is force-closure
    (the bisection of Algorithm 2 to 4e-9 on the wedge: +21 % of CPU against the eager seed, +10-14 % with
    the probe); polished beside the answer after a run without it, the seed did not restore the values of
    Table 1 of paper 003 near rho^s (there it counts by knocking the nominal seed out of the distinct starts,
    so that a sampled start near it is polished).  The check of the direct rho^s (:func:`_planar_check`)
    keeps it among the candidates, as its verdicts were validated.  Curved regions have no such seed."""
    from . import _rho_s_structural as st

    cap = _structural_cap(P, rho)
    hit = P.seeds.get(("structural", cap))
    if hit is None:
        D = _structural_data(P)
        res = st.search(D, cap / D.L)
        if math.isfinite(res.value):
            u = np.concatenate([res.eps, res.phi])
            hit = (u / np.linalg.norm(u))[None]
        else:
            hit = np.zeros((0, 6))
        P.seeds[("structural", cap)] = hit
        P.seeds[("structural_value", cap)] = float(res.value)  # the search's rho^s (inf: none below the cap)
    return hit


def _structural_cap(P: _Problem, rho: float) -> float:
    """The cap of :func:`_structural_seed`'s search: 1.05 rho_U (4.2 rho on unbounded planes)."""
    rho_U = rho_upper(P.regions)
    return 1.05 * (rho_U if math.isfinite(rho_U) else 4.0 * rho)


#: The rho-independent seeds of Algorithm 1 (P.seeds: the nominal fixed-contact optimum and, on planar
#: faces, the structural motion, both deterministic functions of the problem data) of the most recent problems,
#: so that repeated calls of zeta_star on one grasp (other radii, a zeta*-rho curve) compute them once.
_SEED_CACHE: "OrderedDict[bytes, dict]" = OrderedDict()
_SEED_CACHE_SIZE = 64


def _seed_key(P: _Problem) -> bytes:
    """The data the seeds depend on: positions, frames, models and (reduced) friction coefficients."""
    arrs = (P.r0, P.n, P.o, P.t, P.code.astype(np.int64), P.mu, P.mu_s)
    return b"|".join(np.ascontiguousarray(a, dtype=np.int64 if a is arrs[4] else float).tobytes() for a in arrs) + \
        repr(float(rho_upper(P.regions))).encode()


def _update_seed_cache(key: bytes, P: _Problem) -> None:
    """Store the seeds of ``P`` under ``key`` as the most recent entry of the bounded cache."""
    _SEED_CACHE[key] = dict(P.seeds)
    _SEED_CACHE.move_to_end(key)
    while len(_SEED_CACHE) > _SEED_CACHE_SIZE:
        _SEED_CACHE.popitem(last=False)


def _distinct_best(U: np.ndarray, h: np.ndarray, idx: np.ndarray, n: int) -> list[int]:
    """The first ``n`` of the rows ``idx`` of ``U`` in decreasing ``h`` (ties: lower index first) that
    are more than 0.15 rad from every one taken before."""
    chosen: list[int] = []
    for k in idx[np.lexsort((idx, -h[idx]))]:
        if all(float(U[k] @ U[j]) < math.cos(0.15) for j in chosen):
            chosen.append(int(k))
            if len(chosen) >= n:
                break
    return chosen


def _basin_heads(U: np.ndarray, h: np.ndarray, pool: np.ndarray, radius: float) -> list[int]:
    """The rows ``pool`` of ``U`` (unit motions) with no row of higher ``h`` in ``pool`` (ties: lower
    index first) within ``radius`` rad, in decreasing ``h``: nearest-better clustering of the sample,
    each such row the best sampled point of its own basin at the sample's resolution."""
    order = pool[np.lexsort((pool, -h[pool]))]
    C = U[order] @ U[order].T
    C[np.triu_indices(len(order))] = -np.inf  # only the better rows (before in the order)
    return [int(k) for k in order[C.max(axis=1, initial=-np.inf) < math.cos(radius)]]


#: Planar faces: spare SQP starts besides the ``n_polish`` best distinct candidates (see _screen): the
#: best sampled points of other basins of the sample (nearest-better clustering, _basin_heads at
#: _BASIN_RADIUS) among the candidates at least as high as the (n_polish + _SCREEN_DEEP)-th distinct one,
#: iterated beside the polished starts without changing their paths (graspkit._alg1_planar.sqp,
#: ``spare_from``).  Seeded grasp 157 at rho 2.5: the six starts all end at one local maximum 1.6198001,
#: the better basin's head (1.6710587, the stronger search's value) is the 3rd spare (the 13th distinct
#: candidate).  On the 786 cases of seeded grasps 0-259 at rho 0.5, 1.5, 2.5 and the wedge no value changed
#: otherwise (bench/check_alg1_global.py).  (Grasp 215 at 1.5, whose maximum the spares of seed 0's random
#: points reached, is now reached by a look-ahead spare from every seed: _LOOKAHEAD_SPARES.)
_SPARE_STARTS = 3
#: Planar faces: spare SQP starts from the ``random_starts`` points (:func:`_random_spares`).  The starts and
#: the other spares come from the deterministic candidates alone (the sample and the seeds), so that a seed
#: of the random starts can only add a basin: screened together, the random points displaced the basin of
#: grasp 157's maximum at 2.5 with seed 2 (1.6198001 against 1.6710587), and only seeds 0, 1, 12 and 19
#: reached grasp 215's at 1.5 (bench/check_alg1_seed_spread.py).  With 2 such spares: 157 at 2.5 from all
#: 20 seeds, 215 at 1.5 from 9 (0, 4, 5, 7, 9, 11, 12, 17, 19; now from all 20 by _LOOKAHEAD_SPARES), and
#: seed 5 lifted 104 at 1.5 to 9.68e-4 (above the stronger search's 8.50e-4; the others give 0); no value of
#: the 786-case set moved (seed 0), at 3 % more CPU there.  The starts are those without random starts, their
#: paths bit for bit (the SQP splits the spares' products off, graspkit._alg1_planar.sqp), and so are the
#: other spares, theirs to rounding.
_RANDOM_SPARES = 2
_SCREEN_DEEP = 18
#: ... the radius of the basins: 2.3 x the mean distance of a sample point to its nearest neighbour
#: (0.30 rad for the 1,700 points on the 5-sphere).  Grasp 157 at 2.5: at 0.5 the first three heads
#: besides the six starts are points of their basin again, at 0.9 the only heads are two of the starts.
_BASIN_RADIUS = 0.7


def _random_spares(P: _Problem, R: np.ndarray, rho: float, taken: np.ndarray) -> list[int]:
    """Planar faces: the rows of ``R`` (the random candidates) that start spare SQP runs: the best
    ``_RANDOM_SPARES`` by the screening value (ties: lower index first) that are more than
    ``_BASIN_RADIUS`` from every start and spare in ``taken`` and from each other (another basin)."""
    G, _ = _faces.margins(_face_data(P), R, rho, _SCREEN_GRID, _SCREEN_NEWTON)
    h = G.min(axis=1)
    near = math.cos(_BASIN_RADIUS)
    out: list[int] = []
    away = list(taken)
    for k in np.lexsort((np.arange(len(R)), -h)):
        if all(float(R[k] @ w) < near for w in away):
            out.append(int(k))
            away.append(R[k])
            if len(out) >= _RANDOM_SPARES:
                break
    return out


#: Planar faces: spare SQP starts chosen by one step of the SQP (see :func:`_auditions`).  A candidate's
#: screening value says little of the maximum its ascent reaches: on seeded grasp 215 at rho 1.5 almost every
#: sample point within 0.7 rad of the maximum's motion (-0.3704337, the stronger search's value) ascends to it,
#: but the best of them ranks 18th by its screening value, below the points of another basin (-0.3791587),
#: whose maximum lies 0.62 rad away (nearer than _BASIN_RADIUS: no basin head stands for the first); after one
#: SQP step it ranks 3rd.  So the screened candidates at least as high as the deepest choice of _screen (about
#: 15 once those near the starts and spares are left out) take the SQP's first iteration beside the starts,
#: and the best 2 after it go on as spares.  215 at 1.5 then reaches its maximum without random starts and
#: from every one of 20 seeds (9 before); on the 786-case set (seed 0) no value moved by more than 3.4e-12.
#: The first iteration's extra rows cost ~1.2 ms on the wedge's warm zeta*(4) (a separate one-step SQP call
#: on them cost 2.4).
_LOOKAHEAD_SPARES = 2
#: ... the distance (rad) of an audition from every start and spare, and of the kept ones from each other
_AUDITION_APART = 0.15


def _auditions(U: np.ndarray, pool: np.ndarray, taken: list[int]) -> list[int]:
    """Planar faces: the rows of ``pool`` (the screened candidates at least as high as the deepest choice of
    :func:`_screen`) more than ``_AUDITION_APART`` rad from every row of ``taken`` (the starts and spares): they
    take the SQP's first iteration beside the starts, and the ``_LOOKAHEAD_SPARES`` best after it go on as
    spares (:func:`graspkit._alg1_planar.sqp`, ``audition_from``)."""
    if _LOOKAHEAD_SPARES <= 0 or len(pool) == 0:
        return []
    pool = np.asarray(pool, dtype=int)
    if taken:
        pool = pool[(U[pool] @ U[taken].T).max(axis=1) < math.cos(_AUDITION_APART)]
    return [int(k) for k in pool]


def _screen(P: _Problem, U: np.ndarray, rho: float, n_polish: int, chunk: int = 64, spares: int = 0,
            pre: tuple | None = None):
    r"""The starts of the local solves: the ``n_polish`` best distinct candidates ``U`` by the value
    :math:`h = \min_i g_i` of a screening inner maximisation; with ``spares`` (planar faces), also the
    first ``spares`` heads of the sample's basins (:func:`_basin_heads`) that are not among them and
    the auditions for the look-ahead spares (:func:`_auditions`), as a triple of lists (starts, spares,
    auditions).

    Curved regions: ``h`` on the patches' grids (:func:`_screen_curved`: one contact only where it can
    matter, the same choice).  Planar faces: a coarser circle
    search than the local solver's, and only where it can matter: the candidates are screened in
    decreasing order of the closed-form bound :math:`\min_i \bar g_i \ge h`
    (:func:`graspkit._alg1_planar.margin_upper_bounds`), a chunk at a time, until the last chosen value
    exceeds the bound of every candidate left, which then comes after it in the order.  The choice is
    that of screening all (on the wedge the first chunk, 64 of the 1,700 candidates, decides; about 30
    have a bound above the last choice)."""
    if P.curved and rho > 0.0:
        return _screen_curved(P, U, rho, n_polish, chunk)
    D = _face_data(P)
    deep = n_polish + (_SCREEN_DEEP if spares else 0)
    # pre: the upper bounds and the first chunk's values, computed already (by the same calls on these rows)
    ub = _faces.margin_upper_bounds(D, U, rho).min(axis=1) if pre is None else pre[0]
    by_bound = np.argsort(-ub, kind="stable")
    h = np.full(len(U), -np.inf)
    done = 0
    while True:
        take = by_bound[done:done + chunk]
        if done == 0 and pre is not None and len(pre[1]) == len(take):
            h[take] = pre[1]
        else:
            G, _ = _faces.margins(D, U[take], rho, _SCREEN_GRID, _SCREEN_NEWTON)
            h[take] = G.min(axis=1)
        done += len(take)
        chosen = _distinct_best(U, h, by_bound[:done], deep)
        if done == len(U) or (len(chosen) == deep and h[chosen[-1]] > ub[by_bound[done]]):
            break
        chunk *= 2
    if not spares:
        return chosen
    # every candidate at least as high as the deepest choice is screened: their basin heads exactly
    pool = by_bound[:done][h[by_bound[:done]] >= h[chosen[-1]]]
    heads = [k for k in _basin_heads(U, h, pool, _BASIN_RADIUS) if k not in chosen[:n_polish]]
    return chosen[:n_polish], heads[:spares], _auditions(U, pool, chosen[:n_polish] + heads[:spares])


def _screen_curved(P: _Problem, U: np.ndarray, rho: float, n_polish: int, chunk: int = 64) -> list[int]:
    r""":func:`_screen` with curved regions: the choice of screening every candidate on every contact
    (grid maxima on the curved regions, as ``_margins(..., accurate=False)``), with one curved contact
    -- the one least often the minimum on the first ``chunk`` candidates -- screened only where it can
    matter: the other contacts give the bound :math:`\min_{i\ne k} g_i \ge h`, and the candidates are
    completed in decreasing order of it, a chunk at a time, until the last chosen value exceeds the bound
    of every candidate left, which then comes after it in the order (as on planar faces; on the pipe
    10-50% of the candidates are completed)."""
    curved = P.curved
    planar = tuple(i for i in range(len(P.r0)) if i not in curved)

    def grid(i, V):
        return curved_margins(_patch(P, i, rho), int(P.code[i]), float(P.mu[i]), float(P.mu_s[i]), V, accurate=False)[0]

    if len(U) <= chunk or not curved:
        G, _ = _margins(P, U, rho, accurate=False)
        return _distinct_best(U, G.min(axis=1), np.arange(len(U)), n_polish)
    head = U[:chunk]
    Gh, _ = _margins(P, head, rho, accurate=False)
    k = curved[int(np.argmin(np.bincount(Gh[:, list(curved)].argmin(axis=1), minlength=len(curved))))]
    bounds = [grid(i, U) for i in curved if i != k]
    if planar:
        bounds.append(_faces.margins(_face_data(P, planar), U, rho, 48, 16)[0].min(axis=1))
    if not bounds:
        return _distinct_best(U, grid(k, U), np.arange(len(U)), n_polish)
    ub = np.min(bounds, axis=0)
    by_bound = np.argsort(-ub, kind="stable")
    h = np.full(len(U), -np.inf)
    done = 0
    while True:
        take = by_bound[done:done + chunk]
        h[take] = np.minimum(ub[take], grid(k, U[take]))
        done += len(take)
        chosen = _distinct_best(U, h, by_bound[:done], n_polish)
        if done == len(U) or (len(chosen) == n_polish and h[chosen[-1]] > ub[by_bound[done]]):
            return chosen
        chunk *= 2


#: Planar faces, the starts where the SQP does not converge: "joint" (the joint local solver of
#: graspkit._alg1_joint), "ascent" (the alternating ascent, the former method: 1.3-4 x slower and
#: up to 1.1e-2 lower on the seeded grasps 0-59).  A measurement switch for the benches, not an option.
_PLANAR_NONSMOOTH = "joint"
#: Planar faces: a start the SQP abandons (it could not catch up with a converged one on the SQP's
#: model, which fails at a non-smooth point) within this band (relative to the scale) of the best
#: value, and not at a converged end point, is polished by the joint solver too; -1 disables.  Seeded
#: grasp 40 at rho = 1: the start dropped 6.1e-4 below reaches 1.9e-4 above the best (the rotated
#: grasp's value), grasp 53 at 1.5 one 9.2e-5 below reaches 8.8e-4 above; on the wedge the dropped
#: starts within 1e-3 end where a converged one is, the others (2.6e-3 .. 4.1e-3 below) all lower
#: (the cost of this: one joint solve on the wedge at rho = 2 and 3, zeta*(2) warm 15 -> 27 ms).
#: A start the SQP stalled at (``SQPResult.stalled``: dropped at its rate of progress while its model
#: predicted the gain to catch up, the model failing at a non-smooth point) is polished at any
#: distance below the best: seeded grasp 103 at rho = 0.5, three starts stalled 3.6e-3 .. 3.3e-2 x
#: scale below the converged -0.3973977 each reach -0.3915803 (the stronger search's value), grasp
#: 139 at 1.5 and 155 at 0.5 (bench/check_alg1_global.py --grasps 100-179) rise by 3.9e-3 and 2.5e-3.
#: The joint lanes that cannot end above the best value already attained (their ``t`` plus the
#: barrier's gap below it after a stage: ``bar`` of graspkit._alg1_joint.joint_maximize_many) stop
#: there: on the wedge the stalled starts' lanes at rho 0.5 and 3 after their first stage.  At rho 1
#: and 2 the stalled start's lane climbs to the converged end point and is dropped there (``known``);
#: stopping such lanes earlier, once their distance to a known end falls with the weight, would save
#: 401 of the 111,569 joint iterations of the 296 joint polishes in 426 cases (the wedge at its six
#: radii, seeded grasps 0-59 and 100-179 at rho 0.5, 1.5, 2.5; /tmp trace, not shipped): not done.
_JOINT_BAND = 1e-3
#: ... and only when its SQP end point is farther than this (a distance of unit motions) from every
#: converged end point: on the wedge at rho = 2 and 3 the dropped start's end is 0.047 and 0.083 from
#: the converged optimum and its joint solve returns there (zeta*(2) warm 30 -> 16 ms with 0.1); the
#: starts that rise on grasps 40 and 53 end 0.13-0.41 away.  0.1 against 1e-4 changed no value on
#: the 188 cases of the wedge and seeded grasps 0-59 x rho 0.5/1.5/2.5 (/tmp harness, not shipped).
_JOINT_BAND_NEAR = 0.1
#: Planar faces: the starting barrier weights of the joint solver (relative to the scale), one run
#: each, the best kept.  1e-4: from 1e-2 and 1e-3 the path drifted to lower maxima (seeded grasp 43 at
#: 2.5: 0.2798245 against 0.2824099 from the SQP's end point at 0.2815533), from 1e-5 and less Newton
#: crawled (stages at their iteration limit); adding 1e-3 to 1e-4 changed no value on grasps 0-59.
_JOINT_TAU0 = (1e-4,)


def _joint(P: _Problem):
    """The data of graspkit._alg1_joint for P's planar contacts, computed once per problem."""
    D = P.faces.get("joint")
    if D is None:
        D = P.faces["joint"] = _alg1_joint.joint_data(P.r0, P.n, P.o, P.t, P.code, P.mu, P.mu_s)
    return D


def _joint_polish(P: _Problem, rho: float, starts: list, known: Sequence[np.ndarray] = (), bar: float | None = None) -> list:
    """The joint local solves of eq. (40) (:func:`graspkit._alg1_joint.joint_maximize_many`) from the
    ``starts`` (motion, offsets or None for the worst ones), side by side (a lane that meets another
    is dropped, so is one that reaches a motion in ``known``, or one whose barrier gap says it cannot
    end above ``bar``, a value already attained, or above another lane), from each starting weight of
    ``_JOINT_TAU0``; then the exact inner maxima at their
    motions: a list of (u, value, g, x), the value the one attained (min_i exact g_i(u)), not the
    solver's."""
    U0 = np.array([u for u, _ in starts])
    need = [k for k, (_, x) in enumerate(starts) if x is None]
    X0 = np.array([x if x is not None else np.zeros((len(P.r0), 2)) for _, x in starts])
    if need:
        X0[need] = _margins(P, U0[need], rho)[1]
    ends = []
    for tau0 in _JOINT_TAU0:
        ends += [r.u for r in _alg1_joint.joint_maximize_many(_joint(P), U0, X0, rho, P.scale, tau0=tau0, known=known,
                                                              bar=bar) if r is not None]
    if not ends:
        return []
    G, X = _margins(P, np.array(ends), rho)
    return [(u, float(G[k].min()), G[k], X[k]) for k, u in enumerate(ends)]


#: Planar faces: an SQP start that comes within this distance of a converged end point (unit motions)
#: is stopped as converging to it -- the distance ``_JOINT_BAND_NEAR`` takes as "the same basin".
#: With 1e-4 (the SQP's default) a start crawling at ~0.045 from the converged end, never nearer, ran
#: on (wedge rho 2: 16 iterations instead of 7, zeta*(2) 30 -> 20 ms with 0.1; zeta*(4) 21 -> 18);
#: values within 3e-14 of 1e-4's on the 188 seeded cases (grasps 0-59 at rho 0.5, 1.5, 2.5, the wedge),
#: and on grasps 100-139 at those radii within 3e-12 of the code before this session's SQP changes.
_SQP_MEET = 0.1


def _planar_polish(P: _Problem, rho: float, starts: np.ndarray, band: bool = True, floor: float = -math.inf,
                   sqp_iter: int = 60, spares: int = 0, auditions: int = 0):
    """Planar faces, rho > 0: every start polished at once by the SQP on the exact inner maxima
    (:func:`graspkit._alg1_planar.sqp`); from the starts where it does not converge (a non-smooth
    optimum), from their SQP end points and from the screening points, and from the dropped starts
    within ``_JOINT_BAND`` of the best or stalled (``SQPResult.stalled``), the joint solver
    (:mod:`graspkit._alg1_joint`), whose lanes stop when their barrier gap says they cannot end above
    the SQP's best value or ``floor``, whichever is higher (the check of the direct rho^s: only
    whether a value reaches its zero test matters there).  The SQP's own rule for dropping starts is
    left relative to its best converged value: measured against the floor too, it dropped the start
    that shows seeded grasp 59's 300-sample search too high (tests/test_rho_s_planar_check.py), a
    start below the floor by 3e-5 whose predicted gain was smaller.  ``sqp_iter``: the SQP's
    iteration limit (a start still not converged there goes on in the joint solver).  The last
    ``spares`` starts are spares (``_SPARE_STARTS``), iterated beside the others, whose paths they
    leave as they were; a spare counts where it ends above every start (the joint solver too from
    there when it did not converge).  The last ``auditions`` of the spares audition for
    ``_LOOKAHEAD_SPARES`` places (:func:`_auditions`): the best after the SQP's first iteration go on.
    Returns (best, converged ends, starts left for the alternating ascent, method)."""
    n = len(starts) - spares
    aud = {} if auditions == 0 else dict(audition_from=len(starts) - auditions, audition_keep=_LOOKAHEAD_SPARES,
                                         audition_apart=_AUDITION_APART)
    sq = _faces.sqp(_face_data(P), starts, rho, P.scale, meet=_SQP_MEET, max_iter=sqp_iter, spare_from=n,
                    merge=_SQP_MEET, **aud)
    method = "sample+sqp"
    best = None
    ends: list[np.ndarray] = []
    loose: list[tuple[np.ndarray, np.ndarray]] = []  # (motion, offsets) of the non-converged starts
    for k in range(n):
        cand = (sq.u[k], float(sq.value[k]), sq.g[k], sq.x[k])
        if sq.converged[k]:
            ends.append(sq.u[k])
        elif not sq.abandoned[k]:
            # from the SQP's end point (attained, it competes too) and from the screening point: either
            # may reach the higher maximum (seeded grasp 9 at rho 2.5: 1.1510283 from the end point,
            # 1.1425292 from the screening point with the alternating ascent; grasp 28 at 2.5 the other way)
            loose += [(sq.u[k], sq.x[k]), (starts[k], None)]
        else:
            continue
        if best is None or cand[1] > best[1]:
            best = cand
    if _PLANAR_NONSMOOTH == "ascent":  # the former polish
        return best, ends, [u for u, _ in loose], method + ("+alternating-ascent" if loose else "")
    if band and _JOINT_BAND >= 0.0 and best is not None:
        for k in np.flatnonzero(sq.abandoned[:n]):
            if (sq.stalled[k] or float(sq.value[k]) >= best[1] - _JOINT_BAND * P.scale) and \
                    all(float(np.linalg.norm(sq.u[k] - e)) > _JOINT_BAND_NEAR for e in ends):
                loose.append((sq.u[k], sq.x[k]))
    for k in range(n, len(starts)):  # the spares: only where they end above every other start
        if sq.converged[k]:
            ends.append(sq.u[k])
        if best is not None and float(sq.value[k]) > best[1] and (sq.converged[k] or not sq.abandoned[k]):
            if not sq.converged[k]:
                loose += [(sq.u[k], sq.x[k]), (starts[k], None)]
            best = (sq.u[k], float(sq.value[k]), sq.g[k], sq.x[k])
    if not loose:
        return best, ends, [], method
    try:
        polished = _joint_polish(P, rho, loose, ends, max(best[1] if best is not None else -np.inf, floor))
    except np.linalg.LinAlgError:  # pragma: no cover - not met on grasps 0-59; the former polish instead
        return best, ends, [u for u, _ in loose], method + "+alternating-ascent"
    for cand in polished:
        if cand[1] > best[1]:
            best = cand
    return best, ends, [], "sample+sqp+joint"


#: Planar faces: :func:`_small_value_escape` runs where Algorithm 1's value lies in [-tolerance, this x scale].
_ESCAPE_BAND = 1e-3
#: ... the starting barrier weight (relative to the scale) of its joint solves: small, so that the central path
#: does not smooth away a maximum of the value's own size (seeded grasp 104 at rho 1.5: from the same start,
#: 1e-4, the joint solver's default _JOINT_TAU0, ends on the zero plateau; 1e-5 to 1e-7 reach 1.3595813e-3)
_ESCAPE_TAU0 = 1e-6
#: ... the probe's positive directions it polishes (the best by their value at rho)
_ESCAPE_STARTS = 4
#: ... the rotation directions of the probe: the structural search's sample (graspkit._rho_s_structural.search)
_ESCAPE_SAMPLES, _ESCAPE_CIRCLE_POINTS = 300, 48


def _structural_data(P: _Problem):
    """The data of graspkit._rho_s_structural for P's planar contacts, computed once per problem."""
    from . import _rho_s_structural as st

    D = P.faces.get("structural")
    if D is None:
        D = P.faces["structural"] = st.structural_data(P.r0, P.n, P.o, P.t, P.code, P.mu, P.mu_s)
    return D


def _escape_probe(P: _Problem, rho: float) -> np.ndarray:
    r"""Planar faces: unit motions of the convex problems of the rotation directions (the structural sample of
    :func:`graspkit._rho_s_structural.search`) that admit a consistent motion within ``rho``: for each direction
    :math:`\hat\varphi` with :math:`v(\hat\varphi) \le \rho` the strictly feasible point of
    :func:`graspkit._rho_s_structural.solve_v` (every :math:`\zeta_i > 0` at a radius below ``rho``), as a motion
    ``(epsilon, phi) / |.|`` (K, 6).  The directions the closed-form lower bounds put above ``rho`` are not
    solved."""
    from . import _rho_s_structural as st

    D = _structural_data(P)
    cap = rho / D.L
    PH = np.vstack([st.fibonacci_sphere(_ESCAPE_SAMPLES), st.normal_circles(D, _ESCAPE_CIRCLE_POINTS)])
    todo = (st.relaxed_lower_bound(D, PH) <= cap) & \
        (st.friction_lower_bound(D, PH, relax=3 * D.nu * st.TAU_STALL) <= cap)
    if not todo.any():
        return np.zeros((0, 6))
    sol = st.solve_v(D, PH[todo], cap, tau_min=1e-6)
    ok = np.isfinite(sol.v)
    U = np.hstack([sol.eps[ok] * D.L - np.cross(sol.phi[ok], D.c), sol.phi[ok]])
    return U / np.linalg.norm(U, axis=1, keepdims=True)


def _small_value_escape(P: _Problem, rho: float, best: tuple, tol: float, method: str,
                        probe: bool = True, known: Sequence[np.ndarray] = ()) -> tuple[tuple, str]:
    r"""Planar faces: Algorithm 1's best ``(u, value, g, x)`` when its value lies near zero
    (``[-tol, _ESCAPE_BAND * scale]``), searched again; returns (best, method).

    Near zero the landscape of :math:`\min_i g_i` has flat plateaus: a rotation about an axis through two
    hard contacts' regions leaves both at rest, :math:`g_i = 0`, over an open set of motions, and a positive
    maximum can sit in a narrow basin beside it.  On seeded grasp 104 at rho 1.5 the SQP and the joint solver
    end on the plateau (value 0, "marginal") from 19 of 20 seeds; seed 5 reached 1.1445e-3; the maximum is
    1.3595813e-3 (tests/test_alg1_escape.py: the fixed-rotation conic problem, solved by clarabel and
    maximised over the rotation direction, attains it).  Two things miss it: the basin is too narrow for the
    sample (below 0.27 rad), and the joint solver's starting weight (``_JOINT_TAU0``, 1e-4 of the scale)
    smooths away a maximum smaller than its barrier gap, so that from a start inside the basin it still
    descends to the plateau.  So:

    * where the value is within ``tol`` of zero (the plateau), the probe (:func:`_escape_probe`): for each
      rotation direction of the structural sample the fixed-rotation problem is convex
      (:mod:`graspkit._rho_s_structural`), and its strictly feasible point below ``rho`` is a motion with every
      margin positive where one exists; on grasp 104, 1 of the 348 directions (1.2 degrees from the
      maximum's); the joint solver then starts from the ``_ESCAPE_STARTS`` best probe motions whose value
      exceeds ``tol``;
    * where the value is positive (seed 5's 1.1445e-3 on grasp 104), the joint solver from ``best`` itself;
    * the joint solves start at the weight ``_ESCAPE_TAU0``, and a lane that reaches a motion of ``known``
      (the SQP's converged end points: a smooth local maximum, where the joint solver ends where it starts)
      is dropped after its first stage (on the wedge at rho = 3, 0.0185 inside the band: the escape costs
      6 ms of the call's 60 instead of 70);
    * the exact inner maxima at their ends; the best replaces ``best`` when higher.

    Values are attained, so the escape can only raise the answer (a marginal or negative value turns
    positive only where a consistent motion with every margin positive is found).  ``probe=False``: no
    probe.  The probe is skipped, too, where the structural search of this call (:func:`_structural_seed`)
    put rho^s above ``rho``: then no direction of its sample admits a consistent motion within ``rho`` (on
    the wedge the bisection of Algorithm 2 to 4e-9 meets several values within the tolerance below
    rho^s = 2.5, and the probe costs ~30 ms at each).  On the 786-case set (seeded grasps 0-259 at rho
    0.5, 1.5 and 2.5, the wedge at 6 radii) only grasp 104 at 1.5 changed (0 -> 1.3595813e-3)."""
    v_s = P.seeds.get(("structural_value", _structural_cap(P, rho)))
    starts = []
    if best[1] > tol:
        starts.append((best[0], best[3]))
    elif probe and not (v_s is not None and rho < v_s):
        U = _escape_probe(P, rho)
        if len(U):
            G, X = _margins(P, U, rho)
            h = G.min(axis=1)
            starts = [(U[k], X[k]) for k in np.argsort(-h, kind="stable")[:_ESCAPE_STARTS] if h[k] > tol]
    if not starts:
        return best, method
    ends = [r.u for r in _alg1_joint.joint_maximize_many(_joint(P), np.array([u for u, _ in starts]),
                                                          np.array([x for _, x in starts]), rho, P.scale,
                                                          tau0=_ESCAPE_TAU0, bar=best[1], known=known)
            if r is not None]
    if not ends:
        return best, method
    G, X = _margins(P, np.array(ends), rho)
    k = int(np.argmax(G.min(axis=1)))
    if float(G[k].min()) > best[1]:
        return (ends[k], float(G[k].min()), G[k], X[k]), method + "+escape"
    return best, method


#: Planar faces: the candidates of highest upper bound whose screening value :func:`_clearly_positive` tries
_POSITIVE_PROBES = 64


def _clearly_positive(P: _Problem, U: np.ndarray, rho: float, tol: float) -> tuple[bool, tuple]:
    r"""Planar faces: whether one of the ``_POSITIVE_PROBES`` rows of ``U`` (the deterministic candidates) of
    highest closed-form upper bound of :math:`\min_i g_i` has a screening value (attained: a lower bound of
    zeta*) above ``tol``; then zeta* > tol is proven, and Algorithm 1 runs without the structural seed
    (:func:`_structural_seed`).  A probe, not the screening: where it finds none the seed joins the candidates,
    as it always did.  Also returned: the upper bounds and the probes' screening values, which are the first
    ones :func:`_screen` computes on these rows (``pre``: the same calls on the same rows)."""
    D = _face_data(P)
    ub = _faces.margin_upper_bounds(D, U, rho).min(axis=1)
    top = np.argsort(-ub, kind="stable")[:_POSITIVE_PROBES]
    G, _ = _faces.margins(D, U[top], rho, _SCREEN_GRID, _SCREEN_NEWTON)
    h = G.min(axis=1)
    return bool(h.max() > tol), (ub, h)


def _select(P: _Problem, rho: float, pool: list, n_polish: int, n_spares: int, random_starts: int,
            pre: tuple | None = None):
    """The candidates of :func:`_zeta` (``pool``: the deterministic sample, the random one if ``random_starts``,
    then the seeds) stacked, and the indices of the starts, the spares and the auditions among them; ``pre``:
    the first screening values of the deterministic candidates, from :func:`_clearly_positive`."""
    U = np.vstack(pool)
    if rho > 0.0 and not P.curved and n_spares > 0 and random_starts > 0:
        # the starts and spares of the deterministic candidates alone, then the random ones as spares only:
        # a seed can add a basin, never displace one (see _RANDOM_SPARES)
        det = np.vstack([pool[0]] + pool[2:])
        chosen, spares, auds = _screen(P, det, rho, n_polish, spares=n_spares, pre=pre)
        extra_spares = _random_spares(P, pool[1], rho, det[chosen + spares])
        return np.vstack([det, pool[1]]), chosen, spares + [len(det) + k for k in extra_spares], auds
    if random_starts > 0:  # pre is of the deterministic candidates alone
        pre = None
    if rho > 0.0 and not P.curved and n_spares > 0:
        return (U, *_screen(P, U, rho, n_polish, spares=n_spares, pre=pre))
    return U, _screen(P, U, rho, n_polish, pre=pre), [], []


def _zeta(P: _Problem, rho: float, *, seed: int | None, samples: int, random_starts: int, n_polish: int,
          max_iter: int, marginal_tol: float, joint_band: bool = True, floor: float = -math.inf,
          sqp_iter: int = 60, n_spares: int | None = None, lazy_structural: bool = True,
          escape: bool = True) -> RobustnessResult:
    """Algorithm 1 on problem ``P`` at ``rho`` (see :func:`zeta_star`); ``joint_band=False`` skips the
    joint solves from the starts the SQP drops (``_JOINT_BAND``; planar faces); ``floor``: the joint
    solves stop below it too; ``sqp_iter``: the SQP's iteration limit; ``n_spares``: spare SQP starts
    from the sample's basins (``_SPARE_STARTS`` when None; :func:`_screen`, :func:`_planar_polish`);
    ``lazy_structural`` (planar faces): the structural seed only where no probe of the candidates is clearly
    positive (:func:`_clearly_positive`, :func:`_structural_seed`), else always; ``escape`` (planar faces): a
    value near zero is searched again from the positive directions of the rotations' convex problems
    (:func:`_small_value_escape`)."""
    tol = marginal_tol * P.scale
    # the rho-independent seeds are shared by calls on the same data
    key = _seed_key(P)
    for k, v in _SEED_CACHE.get(key, {}).items():
        P.seeds.setdefault(k, v)
    nkey = _nominal_key(P, rho)
    if nkey not in P.seeds:
        # P.grasp is already reduced; the polytope starts alone (no extra random start, as rho_s): the same motion
        # to rounding on every grasp checked (bench/check_alg1_seeds.py --nominal-random-starts 0)
        P.seeds[nkey] = {"curved-nominal": _curved_nominal_seed, "planar-nominal": _planar_nominal_seed,
                         "nominal": _nominal_closure}[nkey](P).motion[None]
    # the rho-dependent candidates (the structural seed is cached in P.seeds, so before the cache update); with
    # ``lazy_structural`` (planar faces) the structural seed joins them only where no probe is clearly positive
    # (see _structural_seed)
    lazy = lazy_structural and rho > 0.0 and not P.curved
    extra = None if rho == 0.0 or lazy else _axis_seeds(P, rho) if P.curved else _structural_seed(P, rho)
    _update_seed_cache(key, P)
    if rho == 0.0:
        # the contacts at their nominal points: zeta*(0) is the force-closure quality that
        # graspkit.closure.force_closure computes with a certified bracket; its motion is the nominal seed
        u = P.seeds["nominal"][0]
        G, X = _margins(P, u[None], 0.0)
        return _result(P, rho, tol, u, float(G.min()), G[0], X[0], "force-closure")
    pool = [_deterministic_sample(samples)]  # fixed: the deterministic sample
    if random_starts > 0:
        pool.append(_sphere_sample(random_starts, np.random.default_rng(seed)))
    pool += [P.seeds[nkey]] + ([] if extra is None else [extra])
    pre = None
    if lazy:
        positive, pre = _clearly_positive(P, np.vstack([pool[0]] + pool[1 + (random_starts > 0):]), rho, tol)
        if not positive:
            # no candidate shown clearly positive: the structural seed joins them (at the end, as without
            # lazy_structural)
            pool.append(_structural_seed(P, rho))
            _update_seed_cache(key, P)
            pre = None
    n_spares = _SPARE_STARTS if n_spares is None else n_spares
    U, chosen, spares, auds = _select(P, rho, pool, n_polish, n_spares, random_starts, pre)
    best = None
    ends: list[np.ndarray] = []
    starts = [U[k] for k in chosen]
    method = "sample+alternating-ascent"
    if P.curved and rho > 0.0:  # continuation: the optima of earlier runs at other radii
        starts = list(P.warm) + starts
    elif rho > 0.0 and starts:
        best, ends, starts, method = _planar_polish(P, rho, np.array(starts + [U[k] for k in spares + auds]),
                                                    joint_band, floor, sqp_iter, len(spares) + len(auds), len(auds))
    if P.curved and rho > 0.0:  # all starts side by side: one inner-maximisation call per round
        results = _ascend_together(P, starts, rho, max_iter, 1e-15 * P.scale, ends)
    else:
        results = []
        for u0 in starts:
            results.append(_ascend(P, u0, rho, max_iter, 1e-15 * P.scale, ends))
            ends.append(results[-1][0])
    for u, val, g, x in results:
        if best is None or val > best[1]:
            best = (u, val, g, x)
    if escape and rho > 0.0 and not P.curved and -tol <= best[1] <= _ESCAPE_BAND * P.scale:
        best, method = _small_value_escape(P, rho, best, tol, method, known=ends)
    u, val, g, x = best  # type: ignore[misc]
    if P.curved and rho > 0.0 and all(float(u @ w) < math.cos(1e-3) for w in P.warm):
        P.warm.append(u)
        del P.warm[:-4]
    return _result(P, rho, tol, u, val, g, x, method)


def _result(P: _Problem, rho: float, tol: float, u: np.ndarray, val: float, g: np.ndarray, x: np.ndarray,
            method: str) -> RobustnessResult:
    """The :class:`RobustnessResult` (at kappa = 1: the caller sets it) of the motion ``u`` with value
    ``val``, margins ``g`` and worst-case offsets ``x``."""
    binding = tuple(int(i) for i in np.flatnonzero(g <= val + max(tol, 1e-7 * abs(val))))
    return RobustnessResult(
        zeta_star=val,
        force_closure=bool(val < -tol),
        marginal=bool(abs(val) <= tol),
        motion=u,
        worst_contacts=_positions(P, x),
        worst_normals=_normals(P, x),
        offsets=x,
        contact_margins=g,
        binding=binding,
        rho=rho,
        kappa=1.0,
        rho_U=rho_upper(P.regions),
        tolerance=tol,
        method=method,
    )


#: Default ``n_polish`` of :func:`zeta_star` on planar faces.  6, not 4: against a stronger search
#: (the SQP from 440 starts without abandoning any, then the joint solver from its 8 best unconverged
#: ends; bench/check_alg1_global.py) on seeded grasps 0-59 at rho 0.5, 1.5 and 2.5 plus the wedge
#: (188 cases), 4 starts fell short on 3 cases (grasp 17 at 1.5 by 2.9e-3, 38 at 2.5 by 6.4e-3, 42
#: at 1.5 by 3.6e-2), 6 on one (42), 8 and 16 on the same one; with the SQP's multipliers of a failed
#: subproblem after two failed steps (graspkit._alg1_planar.sqp), 4 starts fell short on 2 (40 at
#: rho 1 by 1.7e-3, 36 at 1.5 by 6.0e-3) and 6 on none, nor on 126 fresh cases (grasps 60-99), in
#: 52 s of CPU over the 188 against 54 s before both changes.
_N_POLISH_PLANAR = 6
#: Default ``n_polish`` with a curved region: each start is an alternating ascent, ~2x the time of
#: the pipe's zeta*(3) from 6 starts (46 -> 97 ms) for the same value.
_N_POLISH_CURVED = 4


def zeta_star(
    source: Any,
    rho: float,
    kappa: float = 1.0,
    *,
    regions: Sequence[Any] | None = None,
    seed: int | None = 0,
    samples: int = 1500,
    random_starts: int = 200,
    n_polish: int | None = None,
    max_iter: int = 200,
    marginal_tol: float = 1e-9,
    certify: float | None = None,
    certify_budget: int = 50_000,
) -> RobustnessResult:
    r"""Algorithm 1: :math:`\zeta^*(\rho, \kappa)` of eq. (40), the verdict, ``u*`` and the worst contacts.

    Parameters
    ----------
    source : GraspFile or Grasp
        The grasp; a grasp file with a polyhedron bounds the regions by the faces (``rho_U``); a bare
        :class:`Grasp` puts every contact on the unbounded plane through it.
    rho : float
        Radius of the contact regions (length units), ``0 <= rho <= rho_U``.
    kappa : float, default 1
        Friction reduction rate >= 1 (eq. 10).
    regions : sequence, optional
        Regions to use instead of :func:`graspkit.contact_regions.contact_regions` of ``source``.
    seed : int or None, default 0
        Seed of the ``random_starts`` extra sample points (the deterministic sample alone finds the
        global maximum on the paper's examples; the result is the same from any seed there).  On planar
        faces the random points only add spare starts (``_RANDOM_SPARES``) to those of the deterministic
        candidates, so a seed can reach another basin but never displace one; on 2 of 480 seeded random
        cases the value still depends on the seed (bench/check_alg1_seed_spread.py).
    samples : int, default 1500
        Size of the deterministic sample of the unit sphere.
    random_starts : int, default 200
        Extra seeded random sample points.
    n_polish : int, optional
        Best distinct candidates polished locally (planar faces: the SQP, then the joint solver where it
        does not converge; curved regions: the alternating ascent).  Default ``_N_POLISH_PLANAR`` = 6
        on planar faces, ``_N_POLISH_CURVED`` = 4 with a curved region (see their comments).  On planar
        faces ``_SPARE_STARTS`` = 3 more starts, the best sampled points of other basins of the sample,
        ``_LOOKAHEAD_SPARES`` = 2, the screened candidates one SQP step lifts highest, and
        ``_RANDOM_SPARES`` = 2 from the random points, run beside them and count where they end above
        all of them.
    max_iter : int, default 200
        Iterations of each ascent.
    marginal_tol : float, default 1e-9
        Relative tolerance (times the largest contact normal wrench) of the verdict.
    certify : float, optional
        Planar faces: prove the verdict (see :func:`graspkit._alg1_certificate.certified` and
        ``RobustnessResult.verdict_certified``);
        the value is the relative resolution of the branch and bound over rotation directions
        (:func:`graspkit._rho_s_bound.certify`, e.g. ``1e-3``).  Milliseconds to seconds: the cost grows
        as ``rho`` approaches :math:`\rho^s` from below.  A positive value is also bracketed to this
        relative tolerance (``zeta_upper``, ``value_certified``: :mod:`graspkit._alg1_value_bound`; on the
        wedge of Example 1 at rho = 4, about 1 s at 1e-3), and where that branch and bound attains a higher
        value than the search it becomes the answer (``method`` ends in ``"+certify"``).
    certify_budget : int, default 50000
        At most this many convex solves of each branch and bound.

    Returns
    -------
    RobustnessResult
    """
    grasp, regs = _resolve(source, regions)
    kappa = _check_kappa(kappa)
    rho = _check_rho(rho, rho_upper(regs))
    if grasp.dim == 2:  # a planar grasp on polygon edges: exact, the verdict proven (graspkit._robust_polygon)
        if certify is not None:
            check_positive(certify, "certify")
        return _robust_polygon.zeta_star_polygon(grasp, regs, rho, kappa, marginal_tol)
    if certify is not None:
        certify = _alg1_certificate.check_certify(certify, regs, "a certified verdict")
        certify_budget = int(check_positive(certify_budget, "certify_budget"))
    P = _problem(grasp, regs, kappa, rho)
    if n_polish is None:
        n_polish = _N_POLISH_CURVED if P.curved else _N_POLISH_PLANAR
    elif isinstance(n_polish, bool) or not isinstance(n_polish, (int, np.integer)) or n_polish < 1:
        raise SpecError(f"n_polish: must be an integer >= 1, got {n_polish!r}")
    kw = dict(seed=seed, samples=samples, random_starts=random_starts, n_polish=int(n_polish), max_iter=max_iter,
              marginal_tol=marginal_tol)
    res = _zeta(P, rho, **kw)
    if P.curved and rho > 0.0 and abs(res.zeta_star) <= _LADDER_BAND * P.scale:
        # near the verdict's boundary on curved regions: a short continuation from slightly larger
        # radii (their optima are polished again as starts, see _zeta), keeping the better answer
        rU = rho_upper(regs)
        for f in _LADDER:
            if rho * f <= rU:
                _zeta(P, rho * f, **kw)
        again = _zeta(P, rho, **kw)
        if again.zeta_star > res.zeta_star:
            res = again
    if certify is not None:
        res = _alg1_certificate.certified(P, rho, res, certify, certify_budget)
    return dataclasses.replace(res, kappa=kappa)


# ----------------------------------------------------------------------------- Algorithm 2


@dataclass(frozen=True, eq=False)
class RhoSResult:
    r"""Result of :func:`rho_s` (Algorithm 2).

    Attributes
    ----------
    rho_s : float
        :math:`\rho^s`, the supremum of the radii keeping force closure (0 when the nominal grasp is
        not force-closure).
    kappa : float
    method : str
        ``"bisection"``, ``"direct"`` (the structural method on planar faces, the method of
        :mod:`graspkit._rho_s_curved` with curved regions) or ``"brent"`` (also when ``"direct"``
        failed its own checks; ``note`` says why).
    upper : float
        Upper end of the search (``rho_U`` unless given).
    limited_by_rho_U : bool
        The grasp is still force-closure at ``upper``: :math:`\rho^s` is at least ``upper``, and the
        answer is ``upper`` (Algorithm 2, step 2).
    table : tuple of dict
        The iterations: ``loop``, ``rho1``, ``rho2``, ``rho``, ``zeta`` for the bisection (as Tables
        1-2, steps 3-5 only); ``loop``, ``rho``, ``zeta`` of every evaluation for Brent's method;
        empty for the structural method (see ``candidates``).
    evaluations : int
        Runs of Algorithm 1 (including steps 1 and 2); the structural method runs only the
        force-closure test of the nominal grasp (counted as 1; the runs of its check are
        ``check_rounds``).
    bracket : (float, float)
        Bisection: the final ``(rho1, rho2)`` with :math:`\zeta^*(\rho_1) < 0 \le \zeta^*(\rho_2)`;
        Brent: ``rho_s -+ tol_rho``; structural: ``(rho_s - gap, rho_s)``, the interval holding
        :math:`v(\hat\varphi)` at the returned direction (the upper end is attained by ``motion``
        and ``worst_contacts``); direct with curved regions: ``(rho_s, rho_s)``, attained (no lower
        bound is certified; Algorithm 1 finds the grasp force-closure at 0.999 ``rho_s``).
    motion : ndarray (6,) or None
        Direct methods: a unit consistent motion ``[epsilon; phi]`` (frame of the grasp) at
        :math:`\rho^s`: :math:`\zeta_i(u, r_i^*) \ge 0` for every contact.
    worst_contacts : ndarray (m, 3) or None
        Direct methods: the contact positions :math:`r_i^*`, each within ``rho_s`` of its nominal
        point on its face or surface, at which ``motion`` is consistent (the grasp there is not
        force-closure).
    offsets : ndarray (m, 2) or None
        Their in-face coordinates along ``(o_i, t_i)``; on a curved surface the offset of the
        surface parameters from the nominal ones (as in :class:`RobustnessResult`).
    certificate : float
        Direct methods: :math:`\min_i \zeta_i(u, r_i^*) / \mathrm{scale}`, evaluated by
        :func:`_values` (curved: :func:`graspkit._curved_margins.zeta_values` at the points and
        normals of the surfaces) independently of the solver (``>= -1e-9`` expected: the motion is
        consistent up to rounding; the curved method requires ``>= -zero_rtol``); ``nan`` otherwise.
    gap : float
        Structural method: bound on ``rho_s - v(phi)`` at the returned direction (barrier gap).
    candidates : tuple of dict
        Structural method: ``phi`` and ``rho`` (= v) of the refined local minima, best first.
        Curved method: every local solve, ``mode`` (``screen``, ``rest``, ``release``, ``polish``),
        ``rest``, ``start`` (the screened value) and ``rho`` (attained, ``inf`` if it failed the
        check).
    solves : int
        Structural method: directions for which the convex problem was solved; curved method:
        local solves.
    note : str
        Why ``"direct"`` was answered by Brent's method (the structural local refinement did not
        converge, or no local solve of the curved method passed its checks), or by the branch and
        bound (the planar check failed), else empty.
    rest : tuple of int
        Curved method: the contacts at rest (:math:`\delta_i = 0`, on the rotation axis) in the
        mode that gave ``rho_s``.
    lower_bound : float
        Structural method with ``certify`` (or after a failed check, at a relative gap of 1e-2): a
        certified lower bound of :math:`\rho^s` (the branch and bound of :mod:`graspkit._rho_s_bound`:
        every rotation direction is covered by a cap whose relaxed convex problem, checked by a dual
        point, is at least this); the grasp tolerates every
        placement within ``lower_bound``.  ``nan`` when not computed.
    certified : bool
        ``certify`` reached its relative tolerance: ``rho_s - lower_bound <= certify * rho_s``
        (``False`` with a valid but wider bracket when the budget ran out).
    checked : bool
        Structural method (``check``, without ``certify``): Algorithm 1 ran at :math:`0.999\rho^s` (at
        ``upper`` when ``limited_by_rho_U``) and found the grasp force-closure there (no consistent
        motion below the returned value, as far as Algorithm 1 sees); ``False`` when it did not run
        or still found one after the seeded re-solves (``note`` says so).
    check_zeta : float
        Structural method: the largest value (over scale) that last run of Algorithm 1 attained, negative
        when ``checked``; its joint solves stop once they cannot reach the zero test, so it may be below
        the :math:`\zeta^*/\mathrm{scale}` of :func:`zeta_star` there; ``nan`` when the check did not run.
    check_rounds : int
        Structural method: runs of Algorithm 1 by the check (1 when it passes at once; each further one
        follows a seeded re-solve, whose candidates carry ``check: True``); 0 when it did not run.
    """

    rho_s: float
    kappa: float
    method: str
    upper: float
    limited_by_rho_U: bool
    table: tuple[dict[str, float], ...]
    evaluations: int
    bracket: tuple[float, float]
    rho_U: float
    motion: np.ndarray | None = None
    worst_contacts: np.ndarray | None = None
    offsets: np.ndarray | None = None
    certificate: float = math.nan
    gap: float = math.nan
    candidates: tuple[dict[str, Any], ...] = ()
    solves: int = 0
    note: str = ""
    rest: tuple[int, ...] = ()
    lower_bound: float = math.nan
    certified: bool = False
    checked: bool = False
    check_zeta: float = math.nan
    check_rounds: int = 0

    def to_dict(self) -> dict[str, Any]:
        d = {
            "rho_s": float(self.rho_s),
            "kappa": float(self.kappa),
            "method": self.method,
            "upper": float(self.upper),
            "limited_by_rho_U": bool(self.limited_by_rho_U),
            "table": [dict(r) for r in self.table],
            "evaluations": int(self.evaluations),
            "bracket": [float(self.bracket[0]), float(self.bracket[1])],
            "rho_U": float(self.rho_U) if math.isfinite(self.rho_U) else None,
        }
        if self.note:
            d["note"] = self.note
        if not math.isnan(self.lower_bound):
            d["lower_bound"] = float(self.lower_bound)
            d["certified"] = bool(self.certified)
        if not math.isnan(self.check_zeta):
            d["checked"] = bool(self.checked)
            d["check_zeta"] = float(self.check_zeta)
            d["check_rounds"] = int(self.check_rounds)
        if self.motion is not None:
            d.update({
                "motion": [float(v) for v in self.motion],
                "worst_contacts": np.asarray(self.worst_contacts).tolist(),
                "offsets": np.asarray(self.offsets).tolist(),
                "certificate": float(self.certificate),
                "gap": float(self.gap),
                "candidates": [_plain(c) for c in self.candidates],
                "solves": int(self.solves),
                "rest": [int(i) for i in self.rest],
            })
        return d


def _plain(value: Any) -> Any:
    """JSON-ready copy of a candidate record (arrays and tuples to lists, numbers to float)."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_plain(v) for v in value]
    if isinstance(value, (bool, np.bool_, str)):
        return value if isinstance(value, str) else bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    return float(value)


#: Planar faces: the structural search's answer is checked like the curved one (Algorithm 1 at
#: (1 - _CURVED_CHECK) times it); a consistent motion found there seeds a new local solve from its rotation, at
#: most _PLANAR_CHECK_ROUNDS times.
_PLANAR_CHECK_ROUNDS = 3
#: ... with the caller's Algorithm 1 settings but at most this many iterations per alternating ascent (the
#: cost of Algorithm 1 on random grasps is mostly the ascents from non-smooth optima).  Any motion it returns
#: with zeta* >= 0 is attained, so the cap can only miss a consistent motion, never invent one.
_PLANAR_CHECK_MAX_ITER = 10
#: ... and at most this many SQP iterations (graspkit._alg1_planar.sqp; 60 in zeta_star): a start not converged
#: by then goes on in the joint solver, which stops it once it cannot reach the zero test (``floor``).  On
#: random grasps the check's starts crawl at non-smooth points, just below 0, to the SQP's limit (23 of 51
#: checks on seeded grasps 0-299 ran 60 iterations).  With 15: on seeded grasps 0-299 at kappa 1 and 2 the same
#: values, check rounds and notes; 1.08-1.10x less CPU than with 60 over the 101 of every other non-zero case (the
#: two limits alternated in one process); 30 gave 1.05x.
_PLANAR_CHECK_SQP_ITER = 15


def _planar_check(P: _Problem, rho: float, zkw: dict[str, Any], nominal: np.ndarray,
                  motion: np.ndarray | None, zero_rtol: float) -> RobustnessResult:
    r"""Algorithm 1 (:func:`_zeta` with the caller's settings ``zkw``, ``max_iter`` at most
    ``_PLANAR_CHECK_MAX_ITER``) at ``rho`` on planar faces, its two rho-independent seeds given instead of
    recomputed: ``nominal`` (in place of :func:`_planar_nominal_seed`'s motion, formerly
    :func:`_nominal_closure`'s, 12 ms on the wedge: the unpolished motion of the direct method's nominal test
    :func:`_nominal_verdict`; with it, with the strict one or with a one-facet polish, the check gave the
    same values, rounds and notes on seeded grasps 0-299 at kappa 1 and 2; without a nominal seed also, but it
    then missed a too-high value of a weak search, seeded grasp 24 with 8 and 20 sphere samples) and, in place
    of :func:`_structural_seed`'s own 300-sample search, ``motion`` (the structural search's minimum,
    consistent at its value, above ``rho``: an ordinary candidate here).  Without the second the check
    would repeat a structural search: on the wedge 60 ms of CPU instead of 17 (a loaded machine; the
    search itself ~100 there).  The global seed cache is left as it was (later calls of :func:`zeta_star`
    see neither seed: so that they do not depend on whether rho_s ran first).

    It is a heuristic, not a certificate: a motion with ``zeta* >= 0`` is attained (a genuine consistent
    motion), but ``zeta* < 0`` only says that this run of Algorithm 1 found none.  On deliberately weak
    searches (8 or 20 sphere samples, ``n_local = 1``) over the 42 non-trivial grasps of seeded grasps
    0-99, 11 too-high values (by 3-50%), it found a consistent motion below 9 (with ``max_iter`` 200, 20
    or 10 alike; ``n_polish = 2`` found 8); the two it missed (grasps 61 and 64, 5% and 18% too high) are
    misses of Algorithm 1 itself (with the seed of :func:`_structural_seed`, a 300-sample search stronger
    than those weak ones, it finds both).

    ``zero_rtol``: the zero test (a value at least ``-zero_rtol * scale`` fails the check); the joint
    solves stop once their barrier gap says they cannot reach it (:func:`_planar_polish`'s ``floor``):
    on seeded grasps 0-299 at kappa 1 and 2 the same verdicts and values, 7 % less CPU in all."""
    zkw = dict(zkw, max_iter=min(int(zkw["max_iter"]), _PLANAR_CHECK_MAX_ITER))
    rho_U = rho_upper(P.regions)
    skey = ("structural", 1.05 * (rho_U if math.isfinite(rho_U) else 4.0 * rho))
    key = _seed_key(P)
    cached = _SEED_CACHE.get(key, {})
    given = {k: v for k, v in ((_nominal_key(P, rho), nominal[None]), (skey, None if motion is None else motion[None]))
             if v is not None and k not in P.seeds}
    before = {k: (k in cached, cached.get(k)) for k in given}
    P.seeds.update(given)
    try:
        # no joint solves from the SQP's dropped starts (_JOINT_BAND: they raise a value by ~1e-3 at
        # most, and on the wedge they cost the check 40 %: 82 -> 116 ms of one-thread CPU for rho^s)
        # and its joint solves stop once they cannot reach the zero test (the check's verdict; the value it
        # reports, an attained one, may then be lower than a full Algorithm 1's)
        # and no spare starts (on the wedge they would cost the check ~15 %; its verdicts were validated without)
        return _zeta(P, rho, **zkw, joint_band=False, floor=-zero_rtol * P.scale, sqp_iter=_PLANAR_CHECK_SQP_ITER,
                     n_spares=0, lazy_structural=False)
    finally:
        # the given seeds are this check's own: P.seeds and the cache's entry as they were
        entry = _SEED_CACHE.get(key)
        for k, (had, old) in before.items():
            del P.seeds[k]
            if entry is not None:
                if had:
                    entry[k] = old
                else:
                    entry.pop(k, None)


#: Planar faces: when the check fails (Algorithm 1 still finds a consistent motion below the search's value
#: after the rounds of local solves), the branch and bound of :func:`graspkit._rho_s_bound.certify` to this
#: relative gap replaces the search (see :func:`_planar_check_fallback`).
_CHECK_FALLBACK_RTOL = 1e-2


def _polish_on_axis(D: Any, cap: float, tau_min: float, point: tuple) -> tuple:
    """An attained point ``(value, eps, phi, x, gap)`` of the structural problem (original units, the
    translation at the frame origin), lowered when two or more hard contacts are on its rotation axis
    by :func:`graspkit._rho_s_line.polish_line` over the rotations about a line through them, the value
    re-solved and re-checked at the new direction by :func:`graspkit._rho_s_structural.attained_v` with
    those contacts held on the axis (else unchanged)."""
    from . import _rho_s_line as ln
    from . import _rho_s_structural as st

    value, eps, phi, x, gap = point
    e, xs = (eps + np.cross(phi, D.c)) / D.L, x / D.L
    S = st._axis_hits(D, phi, e, xs)  # the hard contacts on the rotation axis
    if S.sum() < 2:
        return point
    ph, _ = ln.polish_line(D, S, phi, e, xs)
    val, E, X, gp = st.attained_v(D, ph[None], cap, tau_min, S[None])
    if not val[0] * D.L < value:
        return point
    return float(val[0] * D.L), E[0] * D.L - np.cross(ph, D.c), ph, X[0] * D.L, float(gp[0] * D.L)


def _planar_check_fallback(P: _Problem, D: Any, cap: float, upper: float, tau_min: float, budget: int,
                           zkw: dict[str, Any], nominal: np.ndarray, zero_rtol: float, point: tuple, note: str):
    r"""The planar check failed: Algorithm 1 finds a consistent motion below the search's value ``point[0]``
    and the local solves from its rotation do not improve it -- typically a minimum with several hard
    contacts on the rotation axis, which no strictly feasible point attains (:mod:`graspkit._rho_s_line`;
    seeded grasp 234 at kappa 1: three, the search 2.044 from 1000 samples and from 5000, the check's
    local solve 0.9733, the true value 0.7255513; since step 6 (c) of the search it finds that minimum itself,
    and tests/test_rho_s_check_fallback.py runs this fallback with the step disabled).  The branch and bound of
    :func:`graspkit._rho_s_bound.certify` (``_CHECK_FALLBACK_RTOL``, at most ``budget`` SOCPs) brackets the
    minimum; from its attained point, when two or more hard contacts are on the axis there, a local
    solve over the rotations about a line through them (:func:`graspkit._rho_s_line.polish_line`)
    polishes the value; then the check runs once more.  Returns ``(value, eps, phi, x, gap, lower,
    certified, note, solves, checked, check_zeta)``: the smallest attained value found, the branch and
    bound's certified lower bound and whether it reached its tolerance."""
    from . import _rho_s_bound as bd

    value, eps, phi, x, gap = point
    with np.errstate(all="ignore"):  # line-search trials of caps it then prunes overflow to inf (rejected)
        b = bd.certify(D, cap, rtol=_CHECK_FALLBACK_RTOL, max_solves=budget, seeds=phi[None])
    solves = b.solves
    found = value
    if b.upper < value:
        value, eps, phi, x, gap = _polish_on_axis(D, cap, tau_min, (float(b.upper), b.eps, b.phi, b.x, 0.0))
    lower, certified = min(float(b.lower), upper), bool(b.converged)
    u0 = np.concatenate([eps, phi])
    z = _planar_check(P, (1.0 - _CURVED_CHECK) * value, zkw, nominal, u0 / np.linalg.norm(u0), zero_rtol)
    check_zeta = z.zeta_star / P.scale
    checked = bool(z.zeta_star < -zero_rtol * P.scale)
    done = (f"replaced the search's {found:.10g} by {value:.10g}" if value < found else
            f"found nothing below the search's {found:.10g}")
    note = (f"{note}; the branch and bound of certify (rtol {_CHECK_FALLBACK_RTOL:g}) {done} "
            f"(certified >= {lower:.10g})" + ("" if checked else "; Algorithm 1 still finds a consistent motion below it"))
    return value, eps, phi, x, gap, lower, certified, note, solves, checked, check_zeta


def _rho_s_structural(P: _Problem, upper: float, tol_rho: float, sphere_samples: int, n_local: int,
                      certify: float | None = None, certify_budget: int = 50_000,
                      zkw: dict[str, Any] | None = None, zero_rtol: float = 1e-12,
                      cont: Any = None) -> RhoSResult:
    """The structural direct method on planar faces (see :mod:`graspkit._rho_s_structural`); ``note``
    is set when the joint local solve of its best candidate did not converge, or when the check did not
    pass.  With ``certify`` (a relative tolerance) the branch and bound of :mod:`graspkit._rho_s_bound`
    brackets the minimum over the sphere too; its attained point replaces the search's when lower.

    With ``zkw`` (Algorithm 1's settings) and without ``certify``, the check: Algorithm 1 at
    ``(1 - _CURVED_CHECK)`` times the value (at ``upper`` when nothing is consistent below it) by
    :func:`_planar_check`.  ``zeta* < -zero_rtol * scale`` there passes (``checked``; ``check_zeta`` its
    zeta*/scale); else its motion is consistent below the value, so the search missed that basin:
    its rotation seeds a local solve (:func:`graspkit._rho_s_structural.search` with ``seeds`` only,
    whose convex solve at that rotation is already at most the check radius), and the check runs again
    at the new value, at most ``_PLANAR_CHECK_ROUNDS`` rounds.  A check that still fails runs
    :func:`_planar_check_fallback` (the branch and bound) and sets ``note``, ``lower_bound`` and
    ``certified``.

    ``cont`` (a :class:`graspkit._rho_s_structural.CurveContinuation`, from :func:`rho_s_curve`): the
    nominal test is skipped when it says the grasp is force-closure at every kappa and there is no check
    (the check needs the nominal motion); the search runs first below ``CONTINUATION_CAP`` times the least
    value of the curve at a smaller kappa (an attained value here too: rho^s is non-increasing in
    kappa), with that point's rotation as an extra seed, and again as without ``cont`` when it finds
    nothing there or its best candidate did not converge."""
    from . import _rho_s_structural as st

    rho_U = rho_upper(P.regions)
    fc0 = None
    if cont is None or not cont.known_force_closure or zkw is not None:
        # the nominal grasp (P.grasp is already reduced); the verdict is certified by its bracket, the
        # extra random local searches only matter for the value of zeta*(0)
        fc0 = _nominal_verdict(P)
        if cont is not None:
            cont.nominal_force_closure = bool(fc0.force_closure)
        if not fc0.force_closure:  # a consistent motion at rho = 0 (marginal counts as not force-closure)
            return RhoSResult(0.0, 1.0, "direct", upper, False, (), 1, (0.0, 0.0), rho_U)
    D = _structural_data(P)
    tau_min = min(1e-6, max(1e-13, tol_rho / (2.0 * D.nu * D.L)))
    cap = 1.05 * upper / D.L
    prev = cont.previous() if cont is not None and certify is None else None
    res = None
    if prev is not None and st.CONTINUATION_CAP * prev[0] < 1.05 * upper:
        res = st.search(D, st.CONTINUATION_CAP * prev[0] / D.L, samples=sphere_samples, n_local=n_local,
                        tau_min=tau_min, seeds=prev[1][None])
        if not (math.isfinite(res.value) and res.refined):
            res = None
    if res is None:
        res = st.search(D, cap, samples=sphere_samples, n_local=n_local, tau_min=tau_min)
    note = "" if res.refined else "direct: the local refinement of the best rotation did not converge"
    value, eps, phi, x, gap, solves = res.value, res.eps, res.phi, res.x, res.gap, res.solves
    cands = tuple({"phi": c[0], "rho": c[1]} for c in res.candidates)
    lower, certified = math.nan, False
    if certify is not None:
        from . import _rho_s_bound as bd

        with np.errstate(all="ignore"):  # line-search trials of caps it then prunes overflow to inf (rejected)
            b = bd.certify(D, cap, rtol=certify, max_solves=certify_budget,
                           seeds=res.phi[None] if math.isfinite(res.value) else None)
        solves += b.solves
        lower, certified = min(float(b.lower), upper), bool(b.converged)
        if b.upper < value:  # the branch and bound found a lower attained point (e.g. a contact on the axis)
            value, eps, phi, x, gap = _polish_on_axis(D, cap, tau_min, (float(b.upper), b.eps, b.phi, b.x, 0.0))
            note = ""
    rounds, checked, check_zeta = 0, False, math.nan
    if zkw is not None and certify is None:
        for _ in range(_PLANAR_CHECK_ROUNDS):
            at = (1.0 - _CURVED_CHECK) * value if math.isfinite(value) and value <= upper else upper
            u0 = np.concatenate([eps, phi]) if math.isfinite(value) else None
            z = _planar_check(P, at, zkw, fc0.motion, None if u0 is None else u0 / np.linalg.norm(u0), zero_rtol)
            rounds += 1
            check_zeta = z.zeta_star / P.scale
            if z.zeta_star < -zero_rtol * P.scale:
                checked = True
                break
            # Algorithm 1's motion is consistent at ``at``: v at its rotation is at most ``at``
            again = st.search(D, cap, samples=0, circle_points=0, seeds=z.motion[None, 3:], n_local=n_local,
                              tau_min=tau_min)
            solves += again.solves
            cands = tuple(sorted(cands + tuple({"phi": c[0], "rho": c[1], "check": True} for c in again.candidates),
                                 key=lambda c: c["rho"]))
            if not again.value < value:
                note = (f"direct: Algorithm 1 finds a consistent motion at {at:.8g} below the value {value:.8g} "
                        "and the local solve from its rotation did not improve")
                break
            value, eps, phi, x, gap = again.value, again.eps, again.phi, again.x, again.gap
            note = "" if again.refined else "direct: the local refinement of the best rotation did not converge"
        else:
            note = "direct: Algorithm 1 still finds consistent motions below the value"
        if not checked and rounds and math.isfinite(value) and value <= upper:
            value, eps, phi, x, gap, lower, certified, note, more, checked, check_zeta = _planar_check_fallback(
                P, D, cap, upper, tau_min, certify_budget, zkw, fc0.motion, zero_rtol, (value, eps, phi, x, gap), note)
            solves += more
            rounds += 1
    if not math.isfinite(value) or value > upper:
        return RhoSResult(upper, 1.0, "direct", upper, True, (), 1, (upper, upper), rho_U, solves=solves,
                          note=note, lower_bound=lower, certified=certified, checked=checked,
                          check_zeta=check_zeta, check_rounds=rounds)
    u = np.concatenate([eps, phi])
    u = u / np.linalg.norm(u)
    z = _values(P, _coefficients(P, u[None]), x[None, :, 0], x[None, :, 1])[0]
    cert = float(z.min() / P.scale)
    lo = value - gap if math.isnan(lower) else lower
    return RhoSResult(value, 1.0, "direct", upper, False, (), 1, (lo, value), rho_U,
                      motion=u, worst_contacts=_positions(P, x), offsets=x, certificate=cert, gap=gap,
                      candidates=cands, solves=solves, note=note, lower_bound=lower, certified=certified,
                      checked=checked, check_zeta=check_zeta, check_rounds=rounds)


#: Curved direct rho^s: Algorithm 1 checks the answer at (1 - _CURVED_CHECK) times it (a consistent motion
#: there starts a new local solve; at most _CURVED_CHECK_ROUNDS rounds, then Brent's method).
_CURVED_CHECK = 1e-3
_CURVED_CHECK_ROUNDS = 3


def _rho_s_curved_direct(P: _Problem, upper: float, zkw: dict[str, Any], zero_rtol: float,
                         curved_kw: dict[str, Any], check: bool = True) -> RhoSResult:
    """The direct method with curved regions (see :mod:`graspkit._rho_s_curved`).  ``note`` is set
    when its own checks fail (no attained candidate, or no consistent motion found below ``upper``
    while Algorithm 1 finds the grasp not force-closure there); the caller then runs Brent's method."""
    from . import _rho_s_curved as cv

    rho_U = rho_upper(P.regions)
    fc0 = _curved_nominal_seed(P)  # its verdict is certified by its bracket
    # the nominal seed of Algorithm 1 (the check below) is this same solve's motion (see _zeta)
    P.seeds.setdefault("curved-nominal", fc0.motion[None])
    if not fc0.force_closure:  # a consistent motion at rho = 0 (marginal counts as not force-closure)
        return RhoSResult(0.0, 1.0, "direct", upper, False, (), 1, (0.0, 0.0), rho_U)
    try:
        res = cv.direct_rho_s(P.regions, P.code, P.mu, P.mu_s, upper, scale=P.scale, zeta_rtol=zero_rtol,
                              **curved_kw)
    except SpecError as exc:  # e.g. a region the charts do not support
        return RhoSResult(math.nan, 1.0, "direct", upper, False, (), 1, (math.nan, math.nan), rho_U,
                          note=f"direct: {exc}")
    cands = tuple(dict(c) for c in res.candidates)
    if res.motion is None:
        # nothing consistent below upper: force-closure at upper (step 2), confirmed by Algorithm 1
        z = _zeta(P, upper, **zkw).zeta_star
        if z < -zero_rtol * P.scale:
            return RhoSResult(upper, 1.0, "direct", upper, True, (), 2, (upper, upper), rho_U, candidates=cands,
                              solves=len(cands))
        return RhoSResult(math.nan, 1.0, "direct", upper, False, (), 2, (math.nan, math.nan), rho_U,
                          candidates=cands, solves=len(cands),
                          note="direct: no consistent motion found below upper, but Algorithm 1 finds one at upper")
    # the check against Algorithm 1: a consistent motion it finds at (1 - _CURVED_CHECK) x the value means
    # the screening missed a lower basin (on the pipe at kappa = 7.857: 0.3610 returned, 0.1949 exists);
    # its motion starts a new local solve, up to _CURVED_CHECK_ROUNDS times, then Brent's method below
    evals = 1
    for _ in range(_CURVED_CHECK_ROUNDS if check else 0):
        try:
            z = _zeta(P, (1.0 - _CURVED_CHECK) * res.value, **zkw)
        except SpecError:  # a radius the curved inner maximisation refuses (wrapping round a tube): no check
            break
        evals += 1
        if z.zeta_star < -zero_rtol * P.scale:
            break
        again = cv.direct_rho_s(P.regions, P.code, P.mu, P.mu_s, upper, scale=P.scale, zeta_rtol=zero_rtol,
                                starts=z.motion[None], **curved_kw)
        cands += tuple(dict(c, check=True) for c in again.candidates)
        if again.motion is None or again.value >= res.value:
            return RhoSResult(math.nan, 1.0, "direct", upper, False, (), evals, (math.nan, math.nan), rho_U,
                              candidates=cands, solves=len(cands),
                              note=f"direct: Algorithm 1 finds a consistent motion at {(1 - _CURVED_CHECK) * res.value:.8g} "
                                   f"below the value {res.value:.8g} and the local solve from it did not improve")
        res = again
    else:
        if check:
            return RhoSResult(math.nan, 1.0, "direct", upper, False, (), evals, (math.nan, math.nan), rho_U,
                              candidates=cands, solves=len(cands),
                              note="direct: Algorithm 1 still finds consistent motions below the value")
    offsets = res.params.copy()
    for i in P.curved:
        offsets[i] = res.params[i] - P.surface_regions[i].params0
    note = "" if res.released else ("direct: the polish of the best still lowered the value in its last round "
                                    "(attained, possibly not a local minimum)")
    return RhoSResult(res.value, 1.0, "direct", upper, False, (), evals, (res.value, res.value), rho_U, motion=res.motion, worst_contacts=res.positions, offsets=offsets,
                      certificate=float(res.zeta.min() / P.scale), candidates=cands, solves=len(cands), note=note,
                      rest=res.rest)


def _rho_s(P: _Problem, method: str, upper: float, tol_rho: float, zkw: dict[str, Any], zero_rtol: float,
           sphere_samples: int = 1000, n_local: int = 4, curved_kw: dict[str, Any] | None = None,
           certify: float | None = None, certify_budget: int = 50_000, check: bool = True,
           cont: Any = None) -> RhoSResult:
    note = ""
    if method == "direct":
        if not getattr(P, "curved", ()) and all(isinstance(r, PlanarRegion) for r in P.regions):
            res = _rho_s_structural(P, upper, tol_rho, sphere_samples, n_local, certify, certify_budget,
                                    zkw if check else None, zero_rtol, cont)
            if not res.note or not math.isnan(res.lower_bound):  # certified bracket: no need of Brent
                return res
            # not converged: the structural value is still attained (an upper bound of rho^s); Brent's
            # value is one too when Algorithm 1 misses a consistent motion -- keep the smaller
            b = _rho_s(P, "brent", upper, tol_rho, zkw, zero_rtol)
            if res.rho_s < b.rho_s - max(tol_rho, res.gap if math.isfinite(res.gap) else 0.0):
                return dataclasses.replace(res, note=res.note + f"; Brent's method gave the larger {b.rho_s:.10g} "
                                           "(Algorithm 1 missed the consistent motion returned here)")
            return dataclasses.replace(b, note=res.note + "; Brent's method used")
        else:
            res = _rho_s_curved_direct(P, upper, zkw, zero_rtol, curved_kw or {}, check)
            if not res.note or res.motion is not None:  # attained: an upper bound of rho^s, the best found
                return res
            b = _rho_s(P, "brent", upper, tol_rho, zkw, zero_rtol)
            return dataclasses.replace(b, note=res.note + "; Brent's method used")
        method = "brent"
    evals = 0
    rho_U = rho_upper(P.regions)

    def Z(r: float) -> float:
        nonlocal evals
        evals += 1
        return _zeta(P, r, **zkw).zeta_star

    ztol = zero_rtol * P.scale
    z0 = Z(0.0)
    if z0 >= -ztol:
        return RhoSResult(0.0, 1.0, method, upper, False, (), evals, (0.0, 0.0), rho_U, note=note)
    zu = Z(upper)
    if zu < -ztol:
        return RhoSResult(upper, 1.0, method, upper, True, (), evals, (upper, upper), rho_U, note=note)
    table: list[dict[str, float]] = []
    if method == "bisection":
        r1, r2 = 0.0, upper
        loop = 0
        while r2 - r1 > tol_rho:
            loop += 1
            r = 0.5 * (r1 + r2)
            z = Z(r)
            table.append({"loop": loop, "rho1": r1, "rho2": r2, "rho": r, "zeta": z})
            if z < -ztol:
                r1 = r
            else:
                r2 = r
        return RhoSResult(0.5 * (r1 + r2), 1.0, method, upper, False, tuple(table), evals, (r1, r2), rho_U)

    # brent: Brent's method on the continuous non-decreasing zeta*(rho), bracket [0, upper]
    from scipy.optimize import brentq

    def F(r: float) -> float:
        z = Z(r)
        table.append({"loop": len(table) + 1, "rho": r, "zeta": z})
        return z

    r = brentq(F, 0.0, upper, xtol=tol_rho, rtol=4 * np.finfo(float).eps)
    return RhoSResult(float(r), 1.0, method, upper, False, tuple(table), evals, (float(r) - tol_rho, float(r) + tol_rho), rho_U,
                      note=note)


def rho_s(
    source: Any,
    kappa: float = 1.0,
    *,
    method: str = "direct",
    upper: float | None = None,
    tol_rho: float | None = None,
    regions: Sequence[Any] | None = None,
    seed: int | None = 0,
    samples: int = 1500,
    random_starts: int = 200,
    n_polish: int = 4,
    max_iter: int = 200,
    marginal_tol: float = 1e-9,
    zero_rtol: float = 1e-12,
    sphere_samples: int = 1000,
    n_local: int = 4,
    certify: float | None = None,
    certify_budget: int = 50_000,
    check: bool = True,
    _continuation: Any = None,
) -> RhoSResult:
    r"""Algorithm 2: :math:`\rho^s(\kappa)`, the supremum of the radii that keep force closure.

    Parameters
    ----------
    source : GraspFile or Grasp
    kappa : float, default 1
    method : {"direct", "bisection", "brent"}
        ``"bisection"``: the paper's steps 1-5, halving ``[rho1, rho2]`` until
        ``rho2 - rho1 <= tol_rho`` and returning the midpoint (its table matches Tables 1-2).
        ``"direct"`` (every region on a planar face): no bisection and no run of Algorithm 1 beyond
        the nominal force-closure test.  For a unit rotation direction :math:`\hat\varphi` the
        smallest radius admitting a consistent motion with that rotation,
        :math:`v(\hat\varphi) = \min t` s.t. :math:`\|x_i\|\le t`, :math:`\zeta_i(\varepsilon,
        \hat\varphi, x_i)\ge 0`, is a second-order-cone program (every :math:`\zeta_i` is jointly
        concave in :math:`(\varepsilon, x_i)` on a face), and :math:`\rho^s = \min_{S^2} v` when the
        nominal grasp is force-closure (pure translations do not see the positions on planar faces).
        :math:`v` is solved for a deterministic Fibonacci sample of ``sphere_samples`` directions by
        a batched barrier method, the best ``n_local`` local minima are refined by a joint local
        solve over the rotation too, and :math:`v` is re-solved at the result to ``tol_rho``.  The
        answer is attained (``motion``, ``worst_contacts``, checked in ``certificate``), so it is
        never above the true :math:`\rho^s` by more than rounding; that it is the global minimum
        rests on the sample (not certified).  When the local refinement of its best direction does
        not converge (degenerate directions, where a contact must sit on the rotation axis) it also
        runs ``"brent"`` and returns the smaller of the two values (both are then only upper
        bounds), saying so in ``note``.
        ``"direct"`` with a curved region (cylinder, torus section; planar faces may be mixed in):
        :math:`\rho^s = \min_{u\ne0}\max_i d_i(u)`, :math:`d_i(u)` the distance from
        :math:`r_{0i}` to the points of :math:`S_i` where :math:`\zeta_i(u, \cdot) \ge 0`, without
        bisection and without running Algorithm 1 (:mod:`graspkit._rho_s_curved`): a
        deterministic screening of motions (a sample of the unit sphere and the rotations about
        the lines through two region points) on grids of the regions, then SLSQP solves of the
        non-linear program by mode (the contacts held at rest, the apex of their cones, on the
        rotation axis), a polish with the rest contacts released.  The answer is attained
        (``motion``, ``worst_contacts``, ``rest``; ``certificate`` the recomputed
        :math:`\min_i\zeta_i/\mathrm{scale}`), an upper bound of :math:`\rho^s` to rounding; it is
        a local minimum of the best basin screened (global optimality not certified).  On the pipe
        of Example 2 it returns 1.8879486 (C1 and C3 at rest), 2.4e-6 below the root of Algorithm
        1's :math:`\zeta^*` (which falls short of the maximum there).  When no local solve passes
        its checks it falls back to ``"brent"`` (``note`` says so); when nothing consistent is
        found below ``upper`` one run of Algorithm 1 at ``upper`` confirms ``limited_by_rho_U``.
        ``"brent"``: Brent's method on :math:`\zeta^*(\rho)` (continuous and non-decreasing,
        Remark 2, so the sign change in ``[0, upper]`` is unique unless :math:`\zeta^*` has a zero
        plateau), to ``tol_rho``; the table lists every evaluation.
    upper : float, optional
        Upper end of the search; default ``rho_U`` (must be finite: give it for a bare grasp).
    tol_rho : float, optional
        Termination tolerance on rho: default 1e-4 for bisection (the paper's) and
        ``1e-9 * upper`` for the direct and Brent methods (for ``"direct"`` the bound on the barrier
        gap of the final convex solve, floored at ``2e-13 nu L``, ``L`` the grasp's size).
    seed, samples, random_starts, n_polish, max_iter, marginal_tol
        As :func:`zeta_star` (Algorithm 1: bisection, Brent).
    sphere_samples, n_local : int, default 1000, 4
        ``"direct"``: size of the sample of rotation directions and number of local minima refined
        (300 missed the basin of seeded grasp 59's minimum, 1.2292 returned for 1.1916: an answer too
        high, found by the invariance audit of ``tests/test_invariance_contact_order.py``; 1000 costs
        1.2-1.3x on the test grasps).
    certify : float, optional
        ``"direct"`` on planar faces: also bracket :math:`\rho^s` by a branch and bound over the
        rotation directions (:mod:`graspkit._rho_s_bound`) to this relative tolerance (e.g. 1e-2;
        costs about 1-10 s on the test grasps, 30x-300x the search); sets ``lower_bound`` and
        ``certified``, and returns the branch and bound's attained point when it is lower than the
        search's (degenerate minima, a contact on the rotation axis, that the search can miss).
    check : bool, default True
        ``"direct"`` with curved regions: run Algorithm 1 at :math:`0.999\rho^s`; when it finds a
        consistent motion there (the screening missed a lower basin: on the pipe at
        :math:`\kappa = 7.857` the screening's 0.3610 against 0.1949), a local solve starts from it
        (up to 3 rounds, then Brent's method).  It costs one run of Algorithm 1 near
        :math:`\rho^s` (about 1-2 s on the pipe, ~10x the direct method itself); ``False`` skips it.
        ``"direct"`` on planar faces (without ``certify``): the same check (at ``upper`` when
        ``limited_by_rho_U``), Algorithm 1 with the settings above but at most 10 iterations per
        alternating ascent; a consistent motion it finds seeds the structural local solve from its
        rotation (up to 3 rounds; then the branch and bound of ``certify`` at a relative gap of 1e-2
        brackets the minimum, its attained point replaces the search's when lower, polished over the
        rotations about a line through the hard contacts on its axis, and ``note``, ``lower_bound`` and
        ``certified`` say so: seeded grasp 234 at kappa 1, three hard contacts on the axis, 0.9733 ->
        0.7255513 against the certified [0.7255506, 0.7255513], ~12 s).  ``checked`` and ``check_zeta``
        report it.  With 300 sphere samples seeded grasp 59
        returned 1.2291539 unchecked (Algorithm 1 finds a consistent motion at 1.2046); the check
        brings it to 1.1916282 in one round.  Cost: one run of Algorithm 1, given the search's motion
        and the nominal one as seeds, when it passes (it did on all 65 non-trivial cases of seeded grasps
        0-99 at kappa 1 and 2, values unchanged; bench/check_rho_s_structural.py); each further round
        adds a run and a seeded local solve.  Measured in CPU time: the wedge 1.3x the search alone
        (57 -> 75 ms); the seeded grasps at kappa 1 a median 1.8x (+0.42 s, at most +0.90 s), at kappa 2
        1.3x (+0.09 s, at most +0.80 s).  It is not a certificate (``certify`` is): it finds only the
        consistent motions Algorithm 1 finds.
    _continuation : internal
        :func:`rho_s_curve`'s :class:`graspkit._rho_s_structural.CurveContinuation` (planar faces, ``"direct"``).
    certify_budget : int, default 50000
        Largest number of convex problems the branch and bound may solve (then ``certified`` is
        False and ``lower_bound`` is the valid but wider bound reached).
    zero_rtol : float, default 1e-12
        The zero test of steps 1, 2 and 4: :math:`\zeta^*(\rho)` counts as < 0 (force-closure) when it
        is below ``-zero_rtol * scale`` (``scale`` = the largest contact normal wrench).  In Example 1
        :math:`\zeta^*(2.5)` is exactly 0 and evaluates to about -7e-13, so 2.5 counts as not
        force-closure, as in Table 1 (loop 3).

    Returns
    -------
    RhoSResult
    """
    grasp, regs = _resolve(source, regions)
    kappa = _check_kappa(kappa)
    if grasp.dim == 2:  # a planar grasp on polygon edges: exact (graspkit._robust_polygon)
        if method != "direct":
            raise SpecError(f"method: a planar grasp has an exact rho^s (method='direct'), got method={method!r}")
        if certify is not None:
            check_positive(certify, "certify")
        rU = rho_upper(regs)
        up = None if upper is None else _check_rho(check_positive(upper, "upper"), rU)
        return _robust_polygon.rho_s_polygon(grasp, regs, kappa, up, marginal_tol)
    if method not in ("direct", "bisection", "brent"):
        raise SpecError(f"method: must be 'direct', 'bisection' or 'brent', got {method!r}")
    rU = rho_upper(regs)
    up = rU if upper is None else _check_rho(check_positive(upper, "upper"), rU)
    if not math.isfinite(up):
        raise SpecError("upper: the regions are unbounded (rho_U = inf); give a finite upper end")
    tr = (1e-4 if method == "bisection" else 1e-9 * up) if tol_rho is None else check_positive(tol_rho, "tol_rho")
    if certify is not None:
        if method != "direct":
            raise SpecError(f"certify: needs method='direct', got method={method!r}")
        certify = _alg1_certificate.check_certify(certify, regs, "a certified bracket")
        certify_budget = int(check_positive(certify_budget, "certify_budget"))
    P = _problem(grasp, regs, kappa)
    zkw = dict(seed=seed, samples=samples, random_starts=random_starts, n_polish=n_polish, max_iter=max_iter,
               marginal_tol=marginal_tol)
    if _continuation is not None:
        _continuation.kappa = kappa
    res = _rho_s(P, method, up, tr, zkw, zero_rtol, int(sphere_samples), int(n_local), certify=certify,
                 certify_budget=certify_budget, check=bool(check), cont=_continuation)
    if certify is not None and res.rho_s == 0.0 and not res.limited_by_rho_U:  # the nominal grasp is not force-closure
        res = dataclasses.replace(res, lower_bound=0.0, certified=True)
    return dataclasses.replace(res, kappa=kappa)


# ----------------------------------------------------------------------------- Algorithm 3


def frictionless_grasp(grasp: Grasp) -> Grasp:
    r"""The grasp with every contact frictionless: the limit :math:`\kappa\to\infty` (eq. 10)."""
    return Grasp([dataclasses.replace(c, model=ContactModel.FRICTIONLESS, mu=0.0, mu_spin=0.0) for c in grasp.contacts])


@dataclass(frozen=True, eq=False)
class RhoSCurve:
    r"""Result of :func:`rho_s_curve` (Algorithm 3).

    Attributes
    ----------
    kappa, rho_s : ndarray (N,)
        The grid and :math:`\rho^s(\kappa)`.
    form_closure : bool
        The frictionless grasp is force-closure (form closure, Remark 4).
    rho_s_limit : float
        :math:`\lim_{\kappa\to\infty}\rho^s(\kappa)`: :math:`\rho^s` of the frictionless grasp
        (computed directly; 0 when not form-closure).
    limited_by_rho_U : ndarray of bool (N,)
    carried : ndarray of bool (N,)
        The value is that of a smaller :math:`\kappa` of the grid, whose computed :math:`\rho^s` was
        lower: a placement and motion consistent with friction :math:`\mu/\kappa'` stay consistent
        with less friction (every :math:`\zeta_i` grows as :math:`\mu` falls), so
        :math:`\rho^s` is non-increasing in :math:`\kappa` and the method's own answer at this
        :math:`\kappa` was too high (a basin it missed).
    """

    kappa: np.ndarray
    rho_s: np.ndarray
    form_closure: bool
    rho_s_limit: float
    limit_limited_by_rho_U: bool
    limited_by_rho_U: np.ndarray
    upper: float
    carried: np.ndarray | None = None

    def to_dict(self) -> dict[str, Any]:
        return {
            "kappa": [float(v) for v in self.kappa],
            "rho_s": [float(v) for v in self.rho_s],
            "form_closure": bool(self.form_closure),
            "rho_s_limit": float(self.rho_s_limit),
            "limit_limited_by_rho_U": bool(self.limit_limited_by_rho_U),
            "limited_by_rho_U": [bool(v) for v in self.limited_by_rho_U],
            "upper": float(self.upper),
            "carried": [bool(v) for v in self.carried] if self.carried is not None else [False] * len(self.kappa),
        }


def rho_s_curve(
    source: Any,
    kappa_max: float = 20.0,
    points: int = 40,
    *,
    kappas: Sequence[float] | None = None,
    upper: float | None = None,
    regions: Sequence[Any] | None = None,
    progress: Callable[[int, int, float, float], None] | None = None,
    check: bool | None = None,
    **kw: Any,
) -> RhoSCurve:
    r"""Algorithm 3: the :math:`\rho^s`-:math:`\kappa` curve and its limit :math:`\kappa\to\infty`.

    On planar faces (``method="direct"``) the points are continued
    (:class:`graspkit._rho_s_structural.CurveContinuation`): the limit is computed first, and when the
    frictionless grasp is force-closure (certified) every point skips its nominal force-closure test (each
    :math:`\zeta_i \le d_n`, so a consistent motion with friction would be one without); each point's
    structural search runs below 1.05 times the least value at a smaller :math:`\kappa` (attained there,
    and :math:`\rho^s` is non-increasing in :math:`\kappa`), seeded with its rotation, and again without the
    bound when that finds nothing or its best candidate does not converge.  On the wedge (40 points) this
    halves the time of independent points; the values are those of independent :func:`rho_s` calls within
    1.5e-10 (tests/test_rho_s_curve_continuation.py).

    Parameters
    ----------
    source : GraspFile or Grasp
    kappa_max : float, default 20
    points : int, default 40
        Grid ``linspace(1, kappa_max, points)`` (unless ``kappas`` is given); a kappa repeated in the
        grid is solved once.
    kappas : sequence of float, optional
        An explicit grid (each >= 1).
    upper, regions : optional
        As :func:`rho_s`.
    progress : callable, optional
        Called as ``progress(k, total, kappa, rho_s)`` after each point (the CLI prints to stderr).
    check : bool, optional
        Run :func:`rho_s`'s Algorithm-1 check at every point (``rho_s(..., check=True)``, its default
        for a single call).  Default: on with a curved region (there it corrects the pipe's
        :math:`\rho^s` at :math:`\kappa = 7.857`), off on planar faces (on the wedge it adds ~25 % to
        the curve, one run of Algorithm 1 per point, and it changed no value of the curves tested; the
        curve then keeps only the weaker safety net of its monotone carry-over below).
    **kw
        Passed to :func:`rho_s` (``method``, ``seed``, ...).

    Returns
    -------
    RhoSCurve
    """
    grasp, regs = _resolve(source, regions)
    if check is None:
        check = not all(isinstance(r, PlanarRegion) for r in regs)
    if kappas is None:
        kmax = _check_kappa(kappa_max)
        if not isinstance(points, (int, np.integer)) or points < 1:
            raise SpecError(f"points: must be an integer >= 1, got {points!r}")
        grid = np.linspace(1.0, kmax, int(points))
    else:
        grid = np.array([_check_kappa(k) for k in kappas], dtype=float)
    vals = np.zeros(len(grid))
    lim = np.zeros(len(grid), dtype=bool)
    carried = np.zeros(len(grid), dtype=bool)
    from . import _rho_s_structural as st

    # the limit first: a certified force-closure frictionless grasp is force-closure at every kappa
    # (CurveContinuation), which spares every point its nominal test
    fg = frictionless_grasp(grasp)
    lim_cont = st.CurveContinuation()
    rl = rho_s(fg, 1.0, regions=regs, upper=upper if upper is not None else rho_upper(regs), check=check,
               _continuation=lim_cont, **kw)
    cont = st.CurveContinuation(known_force_closure=lim_cont.nominal_force_closure is True)
    # a kappa given twice (or a grid linspace(1, 1, N)) is solved once: equal kappas, equal answers
    solved: dict[float, RhoSResult] = {}
    for k, kap in enumerate(grid):
        again = float(kap) in solved
        r = solved[float(kap)] if again else rho_s(grasp, float(kap), regions=regs, upper=upper, check=check,
                                                   _continuation=cont, **kw)
        solved[float(kap)] = r
        vals[k], lim[k] = r.rho_s, r.limited_by_rho_U
        if not again and r.motion is not None and not r.limited_by_rho_U and r.method == "direct":
            phi = np.asarray(r.motion[3:], dtype=float)
            if np.linalg.norm(phi) > 0:
                cont.points.append((float(kap), float(r.rho_s), phi / np.linalg.norm(phi)))
        if progress is not None:
            progress(k + 1, len(grid), float(kap), r.rho_s)
    # rho^s is non-increasing in kappa (what is consistent with friction mu / kappa stays consistent
    # with less): an answer above that of a smaller kappa missed a basin; carry the smaller one over
    order = np.argsort(grid, kind="stable")
    low, low_lim = math.inf, False
    for k in order:
        if vals[k] > low * (1 + 1e-9):
            vals[k], lim[k], carried[k] = low, low_lim, True
        elif vals[k] < low:
            low, low_lim = vals[k], lim[k]
    return RhoSCurve(
        kappa=grid,
        rho_s=vals,
        form_closure=bool(rl.rho_s > 0),
        rho_s_limit=float(rl.rho_s),
        limit_limited_by_rho_U=rl.limited_by_rho_U,
        limited_by_rho_U=lim,
        upper=float(rl.upper),
        carried=carried,
    )


# ----------------------------------------------------------------------------- the zeta*-rho curve


@dataclass(frozen=True, eq=False)
class ZetaRhoCurve:
    r""":math:`\zeta^*` over a grid of radii at one :math:`\kappa` (the paper's Figs. 8 and 12).

    Attributes
    ----------
    rho, zeta_star : ndarray (N,)
    kappa : float
    """

    rho: np.ndarray
    zeta_star: np.ndarray
    kappa: float

    def to_dict(self) -> dict[str, Any]:
        return {"rho": [float(v) for v in self.rho], "zeta_star": [float(v) for v in self.zeta_star], "kappa": float(self.kappa)}


def zeta_rho_curve(source: Any, rhos: Sequence[float], kappa: float = 1.0, **kw: Any) -> ZetaRhoCurve:
    r""":func:`zeta_star` at every radius of ``rhos`` (Algorithm 1 repeated; Figs. 8 and 12).

    ``**kw`` goes to :func:`zeta_star`.
    """
    grasp, regs = _resolve(source)
    kw.setdefault("regions", regs)
    vals = [zeta_star(grasp, float(r), kappa, **kw).zeta_star for r in rhos]
    return ZetaRhoCurve(np.asarray(rhos, dtype=float), np.array(vals), _check_kappa(kappa))
