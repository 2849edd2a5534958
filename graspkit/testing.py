r"""Independent references and assertion helpers for force-closure results.

Everything here is computed by methods that share no code with :mod:`graspkit.closure` (which
searches the motion space of paper 003, Theorem 3).  The helpers build their own grasp matrix from
eqs. (3)-(5) with their own tangent frames, their own margin functions, and solve convex programs
with clarabel (the ``test`` extra) or sample at random.  Use them to check a result, in your own
tests or interactively:

>>> import numpy as np
>>> from graspkit import Grasp
>>> from graspkit.testing import reference_force_closure
>>> g = Grasp.from_arrays([[-1.0, 0.0], [1.0, 0.0]], [[1.0, 0.0], [-1.0, 0.0]], "hard", mu=0.5)
>>> ref = reference_force_closure(g)            # two planar hard fingers squeezing: force closure
>>> bool(ref.force_closure), ref.rank, round(ref.margin, 6)
(True, 3, 0.5)
>>> g3 = Grasp.from_arrays([[-1.0, 0, 0], [1.0, 0, 0]], [[1.0, 0, 0], [-1.0, 0, 0]], "hard", mu=0.5)
>>> r3 = reference_force_closure(g3)            # the same in 3-D: nothing resists spin about the axis
>>> bool(r3.force_closure), r3.rank, r3.zeta_sign
(False, 5, 0)

The functions
-------------
:func:`reference_force_closure`
    The force-space test of Murray, Li and Sastry: force closure iff ``G`` has full row rank and a
    *strictly internal* force exists (``G f = 0`` with every ``f_i`` in the interior of its cone),
    decided by one second-order-cone program whose optimal value is a signed margin.
:func:`reference_zeta_star_nonneg`
    ``max(zeta*, 0)`` exactly, as a convex program over the unit *ball* of motions (exact because
    ``min_i zeta_i(G_i^T u)`` is concave and positively homogeneous).
:func:`reference_fixed_rotation_zeta`
    Paper 003's eq. (40) with the rotation direction fixed, exactly where positive, as one convex program
    (the contact points within rho on their planes among its variables).
:func:`polytope_zeta_star_bounds`
    A bracket ``lo <= zeta* <= hi`` for either sign, from inscribed and circumscribed polyhedral
    friction cones (convex hulls with qhull).
:func:`brute_force_zeta_star`
    A lower bound of ``zeta*`` by dense random sampling of unit motions and local refinement.
:func:`assert_same_verdict`, :func:`assert_closure_result_consistent`
    Assertions on a :class:`graspkit.closure.ClosureResult`.
:func:`random_grasp`, :func:`random_rotation`
    Seeded generators for property tests.

References
----------
R. M. Murray, Z. Li and S. S. Sastry, *A Mathematical Introduction to Robotic Manipulation*,
CRC Press 1994, ch. 5, Proposition 5.2 (force closure iff G surjective and a strictly internal force
exists).
Y. Zheng and W.-H. Qian, "Coping with the grasping uncertainties in force-closure analysis",
IJRR 24(4), 2005: contact models eqs. (6)-(9), grasp matrix eqs. (3)-(5), Theorem 3, Algorithm 1.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .contacts import ContactModel
from .errors import GraspkitError, MissingExtraError
from .grasp import Grasp

__all__ = [
    "ReferenceClosure",
    "reference_force_closure",
    "reference_zeta_star_nonneg",
    "reference_fixed_rotation_zeta",
    "polytope_zeta_star_bounds",
    "brute_force_zeta_star",
    "motion_margin",
    "assert_same_verdict",
    "assert_closure_result_consistent",
    "random_grasp",
    "random_rotation",
]

_FPC = ContactModel.FRICTIONLESS
_HARD = ContactModel.HARD
_SFCL = ContactModel.SOFT_LINEAR
_SFCE = ContactModel.SOFT_ELLIPTIC


# ---------------------------------------------------------------------------------------------
# Own grasp matrix (eqs. 3-5), own tangent frames
# ---------------------------------------------------------------------------------------------
def _own_frame(n: np.ndarray) -> np.ndarray:
    """Columns (n, o, t) with n = o x t, built differently from graspkit.contacts.tangent_frame.

    Every cone of the four models is rotationally symmetric about n, so no verdict or margin
    depends on which (o, t) is chosen; using a different choice than the library is a check of that.
    """
    if n.shape == (2,):
        return np.column_stack([n, [n[1], -n[0]]])
    a = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.8 else np.array([0.0, 1.0, 0.0])
    o = a - (a @ n) * n
    o /= np.linalg.norm(o)
    t = np.cross(n, o)
    return np.column_stack([n, o, t])


def _cross2(r: np.ndarray, v: np.ndarray) -> float:
    return float(r[0] * v[1] - r[1] * v[0])


@dataclass(frozen=True)
class _Block:
    model: ContactModel
    G: np.ndarray  # (w, q_i)
    mu: float
    mu_s: float


def _blocks(grasp: Grasp, kappa: float, *, normalize: bool) -> list[_Block]:
    """Own blocks G_i (eqs. 3-5) with effective coefficients mu/kappa, mu_s/kappa.

    With ``normalize`` the grasp is first moved by the similarity x -> (x - centroid) / L, L the
    largest distance of a contact from the centroid; force closure, the rank of G and the margin of
    :func:`reference_force_closure` are invariant under it, and the numbers are better scaled.
    """
    pos = np.array([c.position for c in grasp.contacts], dtype=float)
    if normalize:
        center = pos.mean(axis=0)
        L = float(np.max(np.linalg.norm(pos - center, axis=1)))
        if not L > 0:
            L = 1.0
    else:
        center, L = np.zeros(pos.shape[1]), 1.0
    out = []
    for c, p in zip(grasp.contacts, pos):
        r = (p - center) / L
        n = np.asarray(c.normal, dtype=float)
        n = n / np.linalg.norm(n)
        F = _own_frame(n)
        mu = c.mu / kappa
        mu_s = c.mu_spin / kappa / L
        ncol = {_FPC: 1, _HARD: F.shape[1], _SFCL: 3, _SFCE: 3}[c.model]
        if r.shape == (2,):
            cols = [np.r_[F[:, j], _cross2(r, F[:, j])] for j in range(ncol)]
        else:
            cols = [np.r_[F[:, j], np.cross(r, F[:, j])] for j in range(ncol)]
            if c.model.is_soft:
                cols.append(np.r_[0.0, 0.0, 0.0, n])
        out.append(_Block(c.model, np.column_stack(cols), mu, mu_s))
    return out


def _own_grasp_matrix(blocks: list[_Block]) -> np.ndarray:
    return np.hstack([b.G for b in blocks])


def _zeta(block: _Block, d: np.ndarray) -> np.ndarray:
    """Dual-cone margins of functional movements d (..., q_i): paper 003 eqs. (36)-(39)."""
    dn = d[..., 0]
    if block.model is _FPC:
        return dn
    if block.model is _HARD:
        return dn - block.mu * np.sqrt(np.sum(d[..., 1:] ** 2, axis=-1))
    tang = block.mu * np.sqrt(d[..., 1] ** 2 + d[..., 2] ** 2)
    spin = block.mu_s * np.abs(d[..., 3])
    if block.model is _SFCL:
        return dn - np.maximum(tang, spin)
    return dn - np.sqrt(tang**2 + spin**2)


class _MarginEvaluator:
    """Vectorised u -> min_i zeta_i(G_i^T u) (own blocks), contacts grouped by model."""

    def __init__(self, blocks: list[_Block]) -> None:
        self.groups = []
        for model in (_FPC, _HARD, _SFCL, _SFCE):
            for q in (1, 2, 3, 4):
                bs = [b for b in blocks if b.model is model and b.G.shape[1] == q]
                if not bs:
                    continue
                C = np.column_stack([b.G[:, 0] for b in bs])  # (w, k)
                T = np.stack([b.G[:, 1:3] * b.mu for b in bs]) if q > 1 else None  # (k, w, <=2)
                S = np.column_stack([b.G[:, 3] * b.mu_s for b in bs]) if q == 4 else None  # (w, k)
                self.groups.append((model, C, T, S))

    def __call__(self, U: np.ndarray) -> np.ndarray:
        out = None
        for model, C, T, S in self.groups:
            z = U @ C
            if T is not None:
                tang = np.sqrt(np.sum(np.einsum("...w,kwj->...kj", U, T) ** 2, axis=-1))
                if S is None:
                    z = z - tang
                else:
                    spin = np.abs(U @ S)
                    z = z - (np.maximum(tang, spin) if model is _SFCL else np.sqrt(tang**2 + spin**2))
            z = z.min(axis=-1)
            out = z if out is None else np.minimum(out, z)
        return out


def motion_margin(grasp: Grasp, u: Any, kappa: float = 1.0) -> np.ndarray:
    r""":math:`\min_i \zeta_i(G_i^T u)` for motions ``u`` of shape (..., 6) or (..., 3) planar.

    Computed with this module's own grasp matrix and margin formulas (eqs. 36-39); ``u`` is not
    normalised.  Returns shape (...).
    """
    U = np.asarray(u, dtype=float)
    out = None
    for b in _blocks(grasp, kappa, normalize=False):
        z = _zeta(b, U @ b.G)
        out = z if out is None else np.minimum(out, z)
    return out


# ---------------------------------------------------------------------------------------------
# A tiny conic-program assembler for clarabel
# ---------------------------------------------------------------------------------------------
def _clarabel():
    try:
        import clarabel
    except ImportError:  # pragma: no cover - depends on the environment
        raise MissingExtraError(
            "graspkit.testing needs clarabel: install the 'test' extra (pip install graspkit[test])"
        ) from None
    return clarabel


class _Conic:
    """Collect constraints ``coeff @ x + const  in  cone`` and minimise ``c @ x`` with clarabel."""

    def __init__(self, nvar: int) -> None:
        self.nvar = nvar
        self.rows: list[tuple[str, np.ndarray, np.ndarray]] = []

    def add(self, kind: str, coeff: np.ndarray, const: np.ndarray | float = 0.0) -> None:
        coeff = np.atleast_2d(np.asarray(coeff, dtype=float))
        const = np.broadcast_to(np.asarray(const, dtype=float), (coeff.shape[0],)).copy()
        self.rows.append((kind, coeff, const))

    def solve(self, c: np.ndarray, *, tol: float = 1e-10, max_iter: int = 200):
        clarabel = _clarabel()
        from scipy import sparse

        A = -np.vstack([r[1] for r in self.rows])
        b = np.concatenate([r[2] for r in self.rows])
        cones = []
        for kind, coeff, _ in self.rows:
            k = coeff.shape[0]
            if kind == "zero":
                cones.append(clarabel.ZeroConeT(k))
            elif kind == "nonneg":
                cones.append(clarabel.NonnegativeConeT(k))
            else:
                cones.append(clarabel.SecondOrderConeT(k))
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        settings.max_iter = max_iter
        settings.tol_gap_abs = tol
        settings.tol_gap_rel = tol
        settings.tol_feas = tol
        settings.presolve_enable = False
        P = sparse.csc_matrix((self.nvar, self.nvar))
        solver = clarabel.DefaultSolver(P, np.asarray(c, dtype=float), sparse.csc_matrix(A), b, cones, settings)
        sol = solver.solve()
        return str(sol.status).split(".")[-1], np.array(sol.x), float(sol.obj_val)


_SOLVED = {"Solved", "AlmostSolved"}
_INFEASIBLE = {"PrimalInfeasible", "AlmostPrimalInfeasible"}


# ---------------------------------------------------------------------------------------------
# Reference force-closure test (force space)
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class ReferenceClosure:
    r"""Result of :func:`reference_force_closure`.

    Attributes
    ----------
    margin : float
        :math:`s^*`, the optimal value of the program of :func:`reference_force_closure`: over
        internal forces (``G f = 0``) with total normal force :math:`\sum_i f_{in} = 1`, the largest
        ``s`` such that every contact force stays feasible after its normal component is lowered by
        ``s`` (:math:`f_i - s\,e_n \in F_i`).  ``s* > 0`` exactly when a strictly internal force
        exists; ``s* >= 0`` exactly when some non-zero internal force exists (possibly on the cones'
        boundary); ``-inf`` when no non-zero internal force exists even without the cones.  It is
        a fraction of the total normal force (``s* <= 1/m``), dimensionless, and invariant under rigid
        motions, changes of length unit, permutations of the contacts and choices of tangent frames.
    rank : int
        Numerical rank of the grasp matrix (computed in a centred, unit-size frame).
    wrench_dim : int
        6 (spatial) or 3 (planar).
    sigma_ratio : float
        Smallest over largest of the ``wrench_dim`` singular values of that normalised ``G``.
    force_closure : bool
        ``rank == wrench_dim and margin > 0``.
    marginal : bool
        The verdict is not decidable at the tolerances: ``sigma_ratio`` within a factor
        ``rank_window`` of ``rank_tol``, or full rank and ``|margin| <= margin_tol``.
    zeta_sign : int
        The sign of paper 003's :math:`\zeta^*` that the force-space solution implies (by the conic
        alternative theorem): ``-1`` full rank and ``s* > margin_tol``; ``+1`` when ``s* < -margin_tol``
        (some motion is strictly consistent at every contact); ``0`` when ``|s*| <= margin_tol``
        (approximately) or when ``G`` is rank deficient and ``s* > margin_tol`` (then exactly:
        the consistent motions are the null space of ``G^T``, where every :math:`\zeta_i = 0`).
    normal_forces : ndarray, shape (m,)
        The normal components :math:`f_{in}` of the optimal internal force (empty when infeasible).
    status : str
        The conic solver's status.
    margin_tol, rank_tol : float
        The tolerances used.
    """

    margin: float
    rank: int
    wrench_dim: int
    sigma_ratio: float
    force_closure: bool
    marginal: bool
    zeta_sign: int
    normal_forces: np.ndarray
    status: str
    margin_tol: float
    rank_tol: float

    def to_dict(self) -> dict[str, Any]:
        return {
            "method": "force-space SOCP (Murray, Li & Sastry 1994, Prop. 5.2)",
            "force_closure": bool(self.force_closure),
            "marginal": bool(self.marginal),
            "margin": float(self.margin),
            "rank": int(self.rank),
            "wrench_dim": int(self.wrench_dim),
            "sigma_ratio": float(self.sigma_ratio),
            "zeta_sign": int(self.zeta_sign),
            "normal_forces": [float(x) for x in self.normal_forces],
            "status": self.status,
            "margin_tol": self.margin_tol,
            "rank_tol": self.rank_tol,
        }


def reference_force_closure(
    grasp: Grasp,
    kappa: float = 1.0,
    *,
    margin_tol: float = 1e-6,
    rank_tol: float = 1e-9,
    rank_window: float = 1e3,
    solver_tol: float = 1e-10,
) -> ReferenceClosure:
    r"""Force closure decided in contact-force space, independently of paper 003's motion test.

    A grasp is force-closure iff ``G`` has full row rank and there is a strictly internal force
    (Murray, Li & Sastry, Prop. 5.2).  The second condition is decided by the second-order-cone
    program

    .. math::

        s^* = \max_{f, s}\ s \quad\text{s.t.}\quad G f = 0,\ \ \sum_i f_{in} = 1,\ \
        f_i - s\,e_n \in F_i \ \ (i = 1..m)

    with the cones of eqs. (6)-(9), written exactly as conic constraints:

    * FPC: :math:`f_n - s \ge 0`;
    * PCwF: :math:`\|f_t\| \le \mu (f_n - s)` (an SOC; planar: two half-planes);
    * SFCl: :math:`a \ge \|f_t\|` (an SOC) and :math:`a/\mu + |f_s|/\mu_s \le f_n - s` (two
      half-spaces), an exact model of eq. (8) with one auxiliary variable;
    * SFCe: :math:`\|(f_t/\mu,\ f_s/\mu_s)\| \le f_n - s` (an SOC of dimension 4, eq. 9 scaled).

    Since :math:`e_n` is interior to every cone, :math:`f_i - s e_n \in F_i` with ``s > 0`` puts
    :math:`f_i` in the interior, and conversely, so ``s* > 0`` iff a strictly internal force exists.
    See :class:`ReferenceClosure` for the meaning of the margin and of ``zeta_sign``.

    Parameters
    ----------
    grasp : Grasp
    kappa : float
        Friction reduction rate (eq. 10): ``mu`` and ``mu_spin`` are divided by it.
    margin_tol : float
        ``|s*|`` at or below this (a fraction of the total normal force) is undecidable.
    rank_tol, rank_window : float
        ``G`` (centred, unit size) is rank deficient when its smallest singular value is below
        ``rank_tol`` times its largest; within a factor ``rank_window`` of that the rank is
        ambiguous and the result marginal.
    solver_tol : float
        clarabel's feasibility and gap tolerances.

    Raises
    ------
    MissingExtraError
        clarabel is not installed (the ``test`` extra).
    RuntimeError
        The conic solver failed.
    """
    if not kappa >= 1.0:
        raise GraspkitError(f"kappa: must be >= 1, got {kappa!r}")
    blocks = _blocks(grasp, kappa, normalize=True)
    G = _own_grasp_matrix(blocks)
    w, q = G.shape
    sv = np.linalg.svd(G, compute_uv=False)
    sv = np.r_[sv, np.zeros(max(0, w - sv.size))][:w]
    sigma_ratio = float(sv[-1] / sv[0]) if sv[0] > 0 else 0.0
    rank = int(np.sum(sv > rank_tol * sv[0]))
    rank_ambiguous = rank_tol / rank_window < sigma_ratio < rank_tol * rank_window

    # Feasibility of G f = 0, sum f_n = 1 (ignoring the cones): the indicator e of the normal
    # components must have a non-zero projection on null(G).  Checked here because interior-point
    # infeasibility detection is unreliable for this equality-only obstruction.
    e = np.zeros(q)
    e[np.cumsum([0] + [b.G.shape[1] for b in blocks])[:-1]] = 1.0
    _, sq, Vt = np.linalg.svd(G)
    col_rank = int(np.sum(sq > rank_tol * sq[0]))
    null = Vt[col_rank:]
    if null.shape[0] == 0 or np.linalg.norm(null @ e) <= rank_tol * np.sqrt(q):
        return ReferenceClosure(
            margin=-np.inf, rank=rank, wrench_dim=w, sigma_ratio=sigma_ratio, force_closure=False,
            marginal=bool(rank_ambiguous), zeta_sign=1, normal_forces=np.zeros(0),
            status="NoInternalForce", margin_tol=margin_tol, rank_tol=rank_tol,
        )

    # variables: f (q), s, then one auxiliary a_i per soft-linear contact
    n_aux = sum(b.model is _SFCL for b in blocks)
    nvar = q + 1 + n_aux
    S = q
    prob = _Conic(nvar)
    eq = np.zeros((w + 1, nvar))
    eq[:w, :q] = G
    col, aux = 0, q + 1
    for b in blocks:
        eq[w, col] = 1.0
        col += b.G.shape[1]
    prob.add("zero", eq, np.r_[np.zeros(w), -1.0])
    col = 0
    for b in blocks:
        k = b.G.shape[1]
        fn = np.zeros(nvar)
        fn[col] = 1.0
        fn[S] = -1.0  # f_n - s
        if b.model is _FPC:
            prob.add("nonneg", fn)
        elif b.model is _HARD and k == 2:
            for sign in (1.0, -1.0):
                row = b.mu * fn
                row[col + 1] = -sign
                prob.add("nonneg", row)
        elif b.model is _HARD:
            rows = np.zeros((3, nvar))
            rows[0] = b.mu * fn
            rows[1, col + 1] = 1.0
            rows[2, col + 2] = 1.0
            prob.add("soc", rows)
        elif b.model is _SFCL:
            rows = np.zeros((3, nvar))
            rows[0, aux] = 1.0
            rows[1, col + 1] = 1.0
            rows[2, col + 2] = 1.0
            prob.add("soc", rows)
            for sign in (1.0, -1.0):
                row = fn.copy()
                row[aux] = -1.0 / b.mu
                row[col + 3] = -sign / b.mu_s
                prob.add("nonneg", row)
            aux += 1
        else:  # SFCe
            rows = np.zeros((4, nvar))
            rows[0] = fn
            rows[1, col + 1] = 1.0 / b.mu
            rows[2, col + 2] = 1.0 / b.mu
            rows[3, col + 3] = 1.0 / b.mu_s
            prob.add("soc", rows)
        col += k
    c = np.zeros(nvar)
    c[S] = -1.0
    status, x, _ = prob.solve(c, tol=solver_tol)
    if status in _INFEASIBLE:
        margin = -np.inf
        normal = np.zeros(0)
    elif status in _SOLVED:
        margin = float(x[S])
        idx = np.cumsum([0] + [b.G.shape[1] for b in blocks])[:-1]
        normal = x[idx].copy()
    else:
        raise RuntimeError(f"reference_force_closure: clarabel stopped with status {status}")

    full = rank == w
    if margin > margin_tol:
        zeta_sign = -1 if full else 0
    elif margin < -margin_tol:
        zeta_sign = 1
    else:
        zeta_sign = 0
    marginal = bool(rank_ambiguous or (full and abs(margin) <= margin_tol))
    return ReferenceClosure(
        margin=margin,
        rank=rank,
        wrench_dim=w,
        sigma_ratio=sigma_ratio,
        force_closure=bool(full and margin > 0),
        marginal=marginal,
        zeta_sign=zeta_sign,
        normal_forces=normal,
        status=status,
        margin_tol=margin_tol,
        rank_tol=rank_tol,
    )


# ---------------------------------------------------------------------------------------------
# max(zeta*, 0) exactly (motion space, convex because of the unit ball)
# ---------------------------------------------------------------------------------------------
def _add_zeta_constraints(prob: _Conic, blocks: list[_Block], nvar: int, t_index: int) -> None:
    """Constraints zeta_i(G_i^T u) >= t for every contact, u = x[:w], t = x[t_index]."""
    for b in blocks:
        D = np.zeros((b.G.shape[1], nvar))
        D[:, : b.G.shape[0]] = b.G.T  # d = G_i^T u
        dn_t = D[0].copy()
        dn_t[t_index] -= 1.0  # d_n - t
        if b.model is _FPC:
            prob.add("nonneg", dn_t)
        elif b.model is _HARD and b.G.shape[1] == 2:
            prob.add("nonneg", np.vstack([dn_t - b.mu * D[1], dn_t + b.mu * D[1]]))
        elif b.model is _HARD:
            prob.add("soc", np.vstack([dn_t, b.mu * D[1], b.mu * D[2]]))
        elif b.model is _SFCL:
            prob.add("soc", np.vstack([dn_t, b.mu * D[1], b.mu * D[2]]))
            prob.add("nonneg", np.vstack([dn_t - b.mu_s * D[3], dn_t + b.mu_s * D[3]]))
        else:
            prob.add("soc", np.vstack([dn_t, b.mu * D[1], b.mu * D[2], b.mu_s * D[3]]))


def reference_zeta_star_nonneg(grasp: Grasp, kappa: float = 1.0, *, solver_tol: float = 1e-10) -> tuple[float, np.ndarray]:
    r"""``max(zeta*, 0)`` and a maximising motion, by one convex program.

    .. math:: \max_{\|u\| \le 1}\ \min_i \zeta_i(G_i^T u)

    The objective is concave and positively homogeneous, so over the unit ball its maximum is
    :math:`\max(\zeta^*, 0)`: when :math:`\zeta^* > 0` (not force-closure, a strictly consistent motion
    exists) it is attained on the unit sphere and equals paper 003's :math:`\zeta^*` exactly; when
    :math:`\zeta^* \le 0` it is 0, at ``u = 0``.  Computed in the grasp's own frame and units, since
    :math:`\zeta^*` depends on both.

    Returns
    -------
    value : float
    motion : ndarray, shape (6,) or (3,)
        The maximiser (norm 1 when ``value > 0``; arbitrary, possibly 0, otherwise).
    """
    blocks = _blocks(grasp, kappa, normalize=False)
    w = blocks[0].G.shape[0]
    nvar = w + 1
    prob = _Conic(nvar)
    ball = np.zeros((w + 1, nvar))
    ball[1:, :w] = np.eye(w)
    prob.add("soc", ball, np.r_[1.0, np.zeros(w)])
    _add_zeta_constraints(prob, blocks, nvar, w)
    c = np.zeros(nvar)
    c[w] = -1.0
    status, x, _ = prob.solve(c, tol=solver_tol)
    if status not in _SOLVED:
        raise RuntimeError(f"reference_zeta_star_nonneg: clarabel stopped with status {status}")
    return max(float(x[w]), 0.0), x[:w].copy()


def reference_fixed_rotation_zeta(grasp: Grasp, rho: float, phi: Any, kappa: float = 1.0, *,
                                  solver_tol: float = 1e-11) -> tuple[float, np.ndarray]:
    r"""Paper 003's eq. (40) with the rotation direction fixed, by one convex program: the largest
    :math:`\min_i \zeta_i(u, r_i)` over unit motions :math:`u = (\varepsilon, s\hat\varphi)`, ``s >= 0``, and
    contact points :math:`r_i` on the contact's plane within ``rho`` of its nominal point, when positive
    (0 otherwise, at ``u = 0``).

    Every contact of ``grasp`` is a point on the plane through it with its normal (a bare grasp's regions, or
    a face's for ``rho <= rho_U``).  With :math:`r_i = r_{0i} + x_i`, :math:`x_i` in the plane, the velocity
    :math:`\varepsilon + s\hat\varphi\times r_{0i} + \hat\varphi\times(s x_i)` is linear in
    :math:`(\varepsilon, s, s x_i)`, the disc :math:`\|x_i\| \le \rho` is the cone :math:`\|s x_i\| \le s\rho`,
    and every :math:`\zeta_i` (eqs. 36-39, this module's own frames) is concave and positively homogeneous in
    them; over the ball :math:`\|\varepsilon\|^2 + s^2 \le 1` the maximum is attained on the sphere when it is
    positive.  So this is exact for positive values: :math:`\zeta^*(\rho, \kappa) = \max_{\hat\varphi}` of it
    wherever :math:`\zeta^* > 0` (the outer maximisation over :math:`\hat\varphi\in S^2` is left to the
    caller).  Solved with clarabel (the ``test`` extra).

    Returns
    -------
    value : float
    motion : ndarray, shape (6,)
        ``(epsilon, s * phi_hat)``: norm 1 when ``value > 0``.
    """
    ph = np.asarray(phi, dtype=float).reshape(3)
    ph = ph / np.linalg.norm(ph)
    contacts = grasp.reduced(kappa).contacts
    m = len(contacts)
    nvar = 4 + 2 * m + 1
    iw = nvar - 1
    prob = _Conic(nvar)
    for i, c in enumerate(contacts):
        F = _own_frame(np.asarray(c.normal, dtype=float) / np.linalg.norm(c.normal))
        n, o, t = F[:, 0], F[:, 1], F[:, 2]
        V = np.zeros((3, nvar))  # the velocity at r_0i + x_i, in (eps, s, s x_i)
        V[:, 0:3] = np.eye(3)
        V[:, 3] = np.cross(ph, np.asarray(c.position, dtype=float))
        V[:, 4 + 2 * i] = np.cross(ph, o)
        V[:, 5 + 2 * i] = np.cross(ph, t)
        dn_w = n @ V
        dn_w[iw] -= 1.0  # d_n - w
        do, dt = o @ V, t @ V
        ds = np.zeros(nvar)
        ds[3] = ph @ n  # the spin of s phi_hat
        mu, ms = c.mu, c.mu_spin
        if c.model is _FPC:
            prob.add("nonneg", dn_w)
        elif c.model is _HARD:
            prob.add("soc", np.vstack([dn_w, mu * do, mu * dt]))
        elif c.model is _SFCL:
            prob.add("soc", np.vstack([dn_w, mu * do, mu * dt]))
            prob.add("nonneg", np.vstack([dn_w - ms * ds, dn_w + ms * ds]))
        else:
            prob.add("soc", np.vstack([dn_w, mu * do, mu * dt, ms * ds]))
        disc = np.zeros((3, nvar))
        disc[0, 3] = rho
        disc[1, 4 + 2 * i] = disc[2, 5 + 2 * i] = 1.0
        prob.add("soc", disc)
    ball = np.zeros((5, nvar))
    ball[1:5, 0:4] = np.eye(4)
    prob.add("soc", ball, np.r_[1.0, np.zeros(4)])
    s_row = np.zeros(nvar)
    s_row[3] = 1.0
    prob.add("nonneg", s_row)
    cost = np.zeros(nvar)
    cost[iw] = -1.0
    status, x, _ = prob.solve(cost, tol=solver_tol)
    if status not in _SOLVED:
        raise RuntimeError(f"reference_fixed_rotation_zeta: clarabel stopped with status {status}")
    return max(float(x[iw]), 0.0), np.r_[x[0:3], x[3] * ph]


# ---------------------------------------------------------------------------------------------
# Polyhedral bracket of zeta* (either sign)
# ---------------------------------------------------------------------------------------------
def _fibonacci_sphere(n: int) -> np.ndarray:
    k = np.arange(n) + 0.5
    z = 1.0 - 2.0 * k / n
    r = np.sqrt(1.0 - z * z)
    phi = np.pi * (1.0 + np.sqrt(5.0)) * k
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), z])


def _hull_inradius(points: np.ndarray) -> float:
    """Distance from the origin to the boundary of conv(points) (origin assumed interior)."""
    from scipy.spatial import ConvexHull

    eqs = ConvexHull(points).equations
    return float(np.min(-eqs[:, -1]))


def _min_support(points: np.ndarray, *, solver_tol: float = 1e-11) -> float:
    r""":math:`\min_{\|v\|=1} h_P(v)` for ``P = conv(points)`` in R^w.

    Equals the distance from 0 to the boundary when 0 is interior (smallest facet offset of the
    qhull hull), else minus the distance from 0 to P (a small SOCP).
    """
    from scipy.spatial import ConvexHull, QhullError

    w = points.shape[1]
    centred = points - points.mean(axis=0)
    sv = np.linalg.svd(centred, compute_uv=False)
    if sv.size >= w and sv[w - 1] > 1e-10 * sv[0]:
        eqs = None
        # cocircular points (regular polygons) can trip qhull's merging; joggling (QJ) moves the
        # points by ~1e-11 of their size, far below the tolerances this bracket is used with
        for options in (None, "QJ"):
            try:
                eqs = ConvexHull(points, qhull_options=options).equations
                break
            except QhullError:
                continue
        if eqs is None:
            raise RuntimeError("polytope_zeta_star_bounds: qhull failed on a full-dimensional point set")
        b = -eqs[:, -1]
        if np.min(b) > 0:
            return float(np.min(b))
    # 0 is not interior: -dist(0, P) = -min ||V^T lam||, lam in the simplex
    n = points.shape[0]
    nvar = n + 1
    prob = _Conic(nvar)
    prob.add("zero", np.r_[np.ones(n), 0.0][None, :], -1.0)
    prob.add("nonneg", np.hstack([np.eye(n), np.zeros((n, 1))]))
    soc = np.zeros((w + 1, nvar))
    soc[0, n] = 1.0
    soc[1:, :n] = points.T
    prob.add("soc", soc)
    c = np.zeros(nvar)
    c[n] = 1.0
    status, x, _ = prob.solve(c, tol=solver_tol)
    if status not in _SOLVED:
        raise RuntimeError(f"polytope_zeta_star_bounds: clarabel stopped with status {status}")
    return -max(float(x[n]), 0.0)


def polytope_zeta_star_bounds(
    grasp: Grasp, kappa: float = 1.0, *, k: int = 16, sphere_points: int = 40
) -> tuple[float, float]:
    r"""Bracket ``(lo, hi)`` of paper 003's :math:`\zeta^*`, for either sign.

    With :math:`W = \{G f : f \in F,\ \sum_i f_{in} = 1\} = \mathrm{conv}\bigcup_i G_i(\{1\}\times X_i)`
    (eq. 25), :math:`\min_i\zeta_i(G_i^Tu) = -h_W(-u)` (``h`` the support function), so
    :math:`\zeta^* = -\min_{\|v\|=1} h_W(v)`.  Replacing each friction section :math:`X_i`
    (eqs. 26-29) by an inscribed polytope gives :math:`W_{in} \subset W` and so ``hi``; a
    circumscribed one gives :math:`W_{out} \supset W` and ``lo``:

    * PCwF: regular ``k``-gon of radius ``mu`` (in) and ``mu / cos(pi/k)`` (out); planar: exact;
    * SFCl (a double cone): those polygons plus the two apexes ``(0, 0, +-mu_s)``;
    * SFCe (an ellipsoid): ``sphere_points`` Fibonacci points of the unit sphere, scaled by
      ``diag(mu, mu, mu_s)``, and for ``out`` divided by the inradius of their hull;
    * FPC: the single point.

    Frictionless and planar grasps are polytopes already, so ``lo == hi`` up to round-off.  Cost
    grows quickly with the number of points in 6-D; keep ``k`` and ``sphere_points`` modest.
    """
    blocks = _blocks(grasp, kappa, normalize=False)
    ang = 2 * np.pi * (np.arange(k) + 0.5) / k
    circle = np.column_stack([np.cos(ang), np.sin(ang)])
    sph = _fibonacci_sphere(sphere_points)
    sph_out = sph / _hull_inradius(sph)
    inner, outer = [], []
    for b in blocks:
        c0 = b.G[:, 0]
        if b.model is _FPC:
            xi = xo = np.zeros((1, 0))
        elif b.model is _HARD and b.G.shape[1] == 2:
            xi = xo = np.array([[b.mu], [-b.mu]])
        elif b.model is _HARD:
            xi = b.mu * circle
            xo = xi / np.cos(np.pi / k)
        elif b.model is _SFCL:
            tips = np.array([[0.0, 0.0, b.mu_s], [0.0, 0.0, -b.mu_s]])
            xi = np.vstack([np.column_stack([b.mu * circle, np.zeros(k)]), tips])
            xo = np.vstack([np.column_stack([b.mu * circle / np.cos(np.pi / k), np.zeros(k)]), tips])
        else:
            scale = np.array([b.mu, b.mu, b.mu_s])
            xi = sph * scale
            xo = sph_out * scale
        inner.append(c0 + xi @ b.G[:, 1:].T)
        outer.append(c0 + xo @ b.G[:, 1:].T)
    hi = -_min_support(np.vstack(inner))
    lo = -_min_support(np.vstack(outer))
    return lo, hi


# ---------------------------------------------------------------------------------------------
# Brute force lower bound
# ---------------------------------------------------------------------------------------------
def brute_force_zeta_star(
    grasp: Grasp, kappa: float = 1.0, *, n: int = 20000, seed: int = 0, refine: int = 3, maxfev_per_dim: int = 200
) -> tuple[float, np.ndarray]:
    r"""A lower bound of :math:`\zeta^* = \max_{\|u\|=1} \min_i \zeta_i(G_i^T u)` by sampling.

    ``n`` unit motions drawn uniformly (plus the ``2 w`` signed unit axes), then the ``refine`` best
    are polished by Nelder-Mead on :math:`u \mapsto \min_i\zeta_i(G_i^T u/\|u\|)` (at most
    ``maxfev_per_dim * w`` evaluations each).  Every value
    reported is the objective at a unit vector, so the result never exceeds :math:`\zeta^*`
    (beyond round-off); it is usually close to it, but that is not guaranteed.

    Returns
    -------
    value : float
    motion : ndarray, shape (6,) or (3,), unit norm
    """
    from scipy.optimize import minimize

    rng = np.random.default_rng(seed)
    blocks = _blocks(grasp, kappa, normalize=False)
    w = blocks[0].G.shape[0]

    margin = _MarginEvaluator(blocks)

    def f(U: np.ndarray) -> np.ndarray:
        return margin(U / np.linalg.norm(U, axis=-1, keepdims=True))

    U = rng.standard_normal((n, w))
    U = np.vstack([U, np.eye(w), -np.eye(w)])
    vals = f(U)
    order = np.argsort(vals)[::-1][:refine]
    best_v, best_u = float(vals[order[0]]), U[order[0]] / np.linalg.norm(U[order[0]])
    for j in order:
        res = minimize(
            lambda x: -float(f(x[None, :])[0]),
            U[j] / np.linalg.norm(U[j]),
            method="Nelder-Mead",
            options={"xatol": 1e-9, "fatol": 1e-12, "maxfev": maxfev_per_dim * w, "adaptive": True},
        )
        if np.linalg.norm(res.x) > 0:
            u = res.x / np.linalg.norm(res.x)
            v = float(f(u[None, :])[0])
            if v > best_v:
                best_v, best_u = v, u
    return best_v, best_u


# ---------------------------------------------------------------------------------------------
# Assertions
# ---------------------------------------------------------------------------------------------
def assert_same_verdict(result: Any, reference: ReferenceClosure, margin: float | None = None, *, allow_marginal: bool = False) -> None:
    """Assert that a force-closure ``result`` agrees with a :class:`ReferenceClosure`.

    * When the reference is undecidable (rank ambiguous, or full rank and ``|s*| <= margin``;
      ``margin`` defaults to ``reference.margin_tol``) nothing is asserted.
    * When the reference implies :math:`\\zeta^* = 0` exactly (rank-deficient ``G`` with a strictly
      internal force) the result must not claim force closure unless it reports itself marginal.
    * Otherwise ``result.force_closure`` must equal ``reference.force_closure``, and
      ``result.marginal`` must be False unless ``allow_marginal``.

    Raises
    ------
    AssertionError
        With both results in the message.
    """
    tol = reference.margin_tol if margin is None else margin
    full = reference.rank == reference.wrench_dim
    rank_ambiguous = reference.marginal and not (full and abs(reference.margin) <= reference.margin_tol)
    if rank_ambiguous or (full and abs(reference.margin) <= tol):
        return
    msg = (
        f"force_closure={result.force_closure} marginal={result.marginal} zeta_star={result.zeta_star!r} "
        f"bracket={tuple(result.bracket)!r}; reference: {reference.to_dict()}"
    )
    if not full and reference.margin > tol:  # zeta* = 0 exactly
        if result.force_closure and not result.marginal:
            raise AssertionError("claims force closure where zeta* = 0 exactly (rank-deficient G): " + msg)
        return
    if bool(result.force_closure) != bool(reference.force_closure):
        raise AssertionError("verdicts differ: " + msg)
    if result.marginal and not allow_marginal:
        raise AssertionError("reports marginal where the reference is decisive: " + msg)


def assert_closure_result_consistent(result: Any, grasp: Grasp, kappa: float = 1.0, *, atol: float = 1e-9) -> None:
    r"""Assert the internal consistency of a force-closure result.

    * ``motion`` has shape ``(wrench_dim,)`` and unit norm (``atol``);
    * :math:`\min_i \zeta_i(G_i^T u^*)`, recomputed with this module's own ``G`` and margins, equals
      ``zeta_star`` (``atol`` times ``1 + max_i ||G_i||``);
    * ``bracket[0] <= zeta_star <= bracket[1]``;
    * Theorem 3: ``force_closure`` implies ``zeta_star < 0`` and ``bracket[1] < 0``; a result that is
      neither force-closure nor marginal has ``zeta_star >= -atol * scale``;
    * unless ``marginal``, the bracket does not reach beyond ``atol * scale`` on both sides of 0.

    A marginal result may carry either verdict (its ``zeta_star`` may have either sign).
    """
    w = grasp.wrench_dim
    u = np.asarray(result.motion, dtype=float)
    if u.shape != (w,):
        raise AssertionError(f"motion has shape {u.shape}, expected ({w},)")
    if abs(np.linalg.norm(u) - 1.0) > atol:
        raise AssertionError(f"||motion|| = {np.linalg.norm(u)!r}, expected 1")
    scale = 1.0 + max(float(np.linalg.norm(b.G, 2)) for b in _blocks(grasp, kappa, normalize=False))
    z = float(motion_margin(grasp, u, kappa))
    if abs(z - result.zeta_star) > atol * scale:
        raise AssertionError(f"min_i zeta_i(G_i^T motion) = {z!r} but zeta_star = {result.zeta_star!r}")
    lo, hi = result.bracket
    if not (lo <= result.zeta_star <= hi):
        raise AssertionError(f"zeta_star = {result.zeta_star!r} outside bracket {(lo, hi)!r}")
    if result.force_closure and not (result.zeta_star < 0 and hi < 0):
        raise AssertionError(f"force_closure = True but zeta_star = {result.zeta_star!r}, bracket {(lo, hi)!r}")
    if not result.force_closure and not result.marginal and result.zeta_star < -atol * scale:
        raise AssertionError(f"force_closure = False, not marginal, but zeta_star = {result.zeta_star!r} < 0")
    if not result.marginal and lo < -atol * scale and hi > atol * scale:
        raise AssertionError(f"bracket {(lo, hi)!r} straddles 0 but marginal is False")


# ---------------------------------------------------------------------------------------------
# Seeded generators
# ---------------------------------------------------------------------------------------------
def random_rotation(rng: np.random.Generator, dim: int = 3) -> np.ndarray:
    """A uniformly random rotation matrix (det +1), shape (dim, dim)."""
    Q, R = np.linalg.qr(rng.standard_normal((dim, dim)))
    Q = Q * np.sign(np.diag(R))
    if np.linalg.det(Q) < 0:
        Q[:, 0] = -Q[:, 0]
    return Q


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def random_grasp(
    rng: np.random.Generator,
    m: int | None = None,
    *,
    dim: int = 3,
    models: Any = None,
    kind: str | None = None,
    mu: tuple[float, float] = (0.15, 1.0),
    mu_spin: tuple[float, float] = (0.02, 0.4),
    normal_noise: float = 0.15,
) -> Grasp:
    """A random grasp for property tests (reproducible from ``rng``).

    Parameters
    ----------
    rng : numpy.random.Generator
    m : int, optional
        Number of contacts; default uniform in 2..7.
    dim : 2 or 3
    models : str or sequence of str, optional
        One model for all, or one per contact; default a random mix (spatial: all four models;
        planar: frictionless or hard).
    kind : {"ellipsoid", "box", "free"}, optional
        Where the contacts lie: on an ellipsoid (inward normals, perturbed by ``normal_noise``
        radians-ish), on the faces of a box (exact face normals), or anywhere with any normal.
        Default: random.
    mu, mu_spin : (low, high)
        Uniform ranges; ``mu_spin`` is multiplied by the object's size (it has length units).
    """
    if m is None:
        m = int(rng.integers(2, 8))
    if kind is None:
        kind = ("ellipsoid", "box", "free")[int(rng.integers(3))]
    if models is None:
        if dim == 3:
            names = ("frictionless", "hard", "soft_linear", "soft_elliptic")
            models = [names[j] for j in rng.choice(4, size=m, p=[0.2, 0.4, 0.2, 0.2])]
        else:
            models = [("frictionless", "hard")[j] for j in rng.choice(2, size=m, p=[0.3, 0.7])]
    elif isinstance(models, str):
        models = [models] * m
    center = rng.uniform(-1.0, 1.0, dim)
    if kind == "ellipsoid":
        axes = rng.uniform(0.5, 2.0, dim)
        s = _unit(rng.standard_normal((m, dim)))
        pos = center + axes * s
        nrm = -_unit(s / axes)
        nrm = _unit(nrm + normal_noise * rng.standard_normal((m, dim)))
        size = float(np.max(axes))
    elif kind == "box":
        half = rng.uniform(0.3, 2.0, dim)
        pos = np.empty((m, dim))
        nrm = np.zeros((m, dim))
        for i in range(m):
            ax = int(rng.integers(dim))
            sign = 1.0 if rng.random() < 0.5 else -1.0
            p = rng.uniform(-half, half)
            p[ax] = sign * half[ax]
            pos[i] = center + p
            nrm[i, ax] = -sign
        size = float(np.max(half))
    elif kind == "free":
        pos = center + rng.uniform(-1.5, 1.5, (m, dim))
        nrm = _unit(rng.standard_normal((m, dim)))
        size = 1.5
    else:
        raise GraspkitError(f"kind: must be ellipsoid, box or free, got {kind!r}")
    mus = rng.uniform(*mu, m)
    spins = rng.uniform(*mu_spin, m) * size
    return Grasp.from_arrays(pos, nrm, list(models), mu=list(mus), mu_spin=list(spins))


#: Half extents of the box of the peer benchmark's recipe (``../shared/peers/dexnet_bench.py``).
RECIPE_BOX = np.array([1.0, 0.6, 0.4])


def sphere_grasps(rng: np.random.Generator, n: int, m: int) -> tuple[np.ndarray, np.ndarray]:
    """``n`` grasps of ``m`` contacts uniform on the unit sphere, inward normals: ((n, m, 3), (n, m, 3))."""
    p = rng.normal(size=(n, m, 3))
    p /= np.linalg.norm(p, axis=2, keepdims=True)
    return p, -p


def box_grasps(rng: np.random.Generator, n: int, m: int, half: Any = RECIPE_BOX) -> tuple[np.ndarray, np.ndarray]:
    """``n`` grasps of ``m`` contacts uniform (by area) on the box of half extents ``half``, inward normals."""
    half = np.asarray(half, dtype=float)
    pos = np.empty((n, m, 3))
    nin = np.zeros((n, m, 3))
    areas = np.array([half[1] * half[2], half[0] * half[2], half[0] * half[1]]).repeat(2)
    for k in range(n):
        for i, f in enumerate(rng.choice(6, size=m, p=areas / areas.sum())):
            ax, sign = f // 2, (1.0 if f % 2 == 0 else -1.0)
            u = rng.uniform(-1, 1, 3) * half
            u[ax] = sign * half[ax]
            pos[k, i] = u
            nin[k, i, ax] = -sign
    return pos, nin


def seeded_planar_face_grasp(index: int) -> Grasp:
    """Grasp ``index`` of a fixed seeded stream of random spatial grasps for the robustness tests:
    3-7 contacts in [-10, 10]^3, inward normals roughly towards the origin, models drawn from all four
    (frictionless 0.3, hard 0.4, soft elliptic 0.15, soft linear 0.15), mu in [0.2, 1], mu_spin in
    [0.5, 3].  As a bare grasp every contact lies on the unbounded plane through it."""
    rng = np.random.default_rng(11)
    for _ in range(index + 1):
        m = rng.integers(3, 8)
        pos = rng.uniform(-1, 1, size=(m, 3))
        inward = -pos + 0.5 * rng.normal(size=(m, 3))
        models = list(rng.choice(["frictionless", "hard", "soft_elliptic", "soft_linear"], size=m, p=[0.3, 0.4, 0.15, 0.15]))
        mu, ms = list(rng.uniform(0.2, 1.0, m)), list(rng.uniform(0.5, 3, m))
    return Grasp.from_arrays(pos * 10, inward, models, mu=mu, mu_spin=ms)


def attained_zeta(grasp: Grasp, u: Any, positions: Any, kappa: float = 1.0) -> np.ndarray:
    r""":math:`\zeta_i(u, r_i)` with contact ``i`` moved to ``positions[i]`` (its normal kept: a planar
    face), recomputed from each moved contact's grasp-matrix block (eqs. 3-5) and
    :func:`graspkit.contacts.zeta` (eq. 14) with friction divided by ``kappa``: the value a returned
    motion and worst-case placement of :func:`graspkit.robustness.zeta_star` attain, shape (m,)."""
    from .contacts import zeta

    u = np.asarray(u, dtype=float)
    out = []
    for c, r in zip(grasp.reduced(kappa).contacts, np.asarray(positions, dtype=float)):
        moved = Grasp.from_arrays([r], [c.normal], [c.model.value], mu=c.mu or None, mu_spin=c.mu_spin or None)
        d = moved.contacts[0].wrench_basis().T @ u
        out.append(float(zeta(c.model, d, c.mu, c.mu_spin)))
    return np.array(out)


def strong_planar_zeta_star(source: Any, rho: float, kappa: float = 1.0, *, random_starts: int = 400,
                            screened: int = 40, joint_from: int = 8, seed: int = 5) -> tuple[float, np.ndarray]:
    r"""A stronger, slower search for Algorithm 1's :math:`\zeta^*(\rho, \kappa)` on planar faces than
    :func:`graspkit.robustness.zeta_star`, to measure how far the latter falls short of the global
    maximum: the SQP of :mod:`graspkit._alg1_planar` from ``screened`` best points of the deterministic
    sample plus ``random_starts`` random unit motions, abandoning none, then the joint solver of
    :mod:`graspkit._alg1_joint` from the ``joint_from`` best ends that did not converge.  Returns
    ``(value, motion)``: the best exact :math:`\min_i g_i` attained (a lower bound of the true
    maximum, like zeta_star's own) and its motion."""
    import warnings

    from . import _alg1_planar as faces
    from . import robustness as R

    grasp, regs = R._resolve(source)
    P = R._problem(grasp, regs, kappa, rho)
    if P.curved:
        raise GraspkitError("strong_planar_zeta_star: planar faces only")
    D = R._face_data(P)
    U = R._sphere_sample(1500, np.random.default_rng(20050404))
    G, _ = faces.margins(D, U, rho, 16, 3)
    V = np.random.default_rng(seed).normal(size=(random_starts, 6))
    S = np.vstack([U[np.argsort(-G.min(axis=1))[:screened]], V / np.linalg.norm(V, axis=1, keepdims=True)])
    with warnings.catch_warnings():  # hopeless = inf: inf * 0 in the (disabled) abandonment test
        warnings.simplefilter("ignore", RuntimeWarning)
        sq = faces.sqp(D, S, rho, P.scale, hopeless=np.inf)
    k = int(np.argmax(sq.value))
    best, motion = float(sq.value[k]), sq.u[k]
    loose = np.flatnonzero(~sq.converged)
    loose = loose[np.argsort(-sq.value[loose], kind="stable")[:joint_from]]
    if len(loose):
        for u, val, _, _ in R._joint_polish(P, rho, [(sq.u[j], sq.x[j]) for j in loose]):
            if val > best:
                best, motion = val, u
    return best, motion


def structural_problem(source: Any, kappa: float = 1.0):
    """The data of the structural rho^s search (:func:`graspkit._rho_s_structural.structural_data`) of a grasp
    (or grasp file) with its own regions, friction divided by ``kappa``, as :func:`graspkit.robustness.rho_s`
    builds it."""
    from . import _rho_s_structural as st
    from . import robustness

    grasp, regs = robustness._resolve(source, None)
    P = robustness._problem(grasp, regs, kappa)
    return st.structural_data(P.r0, P.n, P.o, P.t, P.code, P.mu, P.mu_s)


def screened_sample(D: Any, cap: float, samples: int = 1000) -> tuple[np.ndarray, np.ndarray]:
    """The sample directions the structural search solves below the scaled ``cap`` (the Fibonacci lattice
    and the normal circles, after both of its screens) and their friction lower bounds of v."""
    from . import _rho_s_structural as st

    S = np.vstack([st.fibonacci_sphere(samples), st.normal_circles(D, 48)])
    S = S[st.relaxed_lower_bound(D, S) <= cap * (1 + 1e-9)]
    lb = st.friction_lower_bound(D, S, relax=3 * D.nu * st.TAU_STALL)
    keep = lb <= cap * (1 + 1e-9)
    return S[keep], lb[keep]
