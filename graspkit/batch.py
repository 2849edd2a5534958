r"""Force closure for many grasps at once: exact cones, a margin, and a ``marginal`` flag.

:func:`batch_force_closure` takes arrays of ``N`` grasps of ``m`` contacts and decides every one of them
exactly (no linearised friction cone).  Four routes:

``"triangle"`` (vectorised, closed form): three hard contacts (spatial or planar).
    A grasp is force-closure iff its grasp matrix has full rank and a strictly internal force exists
    (Murray, Li & Sastry 1994, Prop. 5.2).  For three non-collinear hard contacts ``G`` (6 x 9) has
    rank 6 and a null space of dimension 3, spanned by the three pairwise squeezes, so every internal
    force is :math:`f_i = \lambda_{ij} u_{ij} + \lambda_{ik} u_{ik}` (:math:`u_{ij}` the unit vector
    from contact *i* to contact *j*): it lies in the plane :math:`\Pi` of the contacts.  The friction
    cone of half-angle :math:`\alpha_i = \arctan\mu_i` about :math:`n_i` meets :math:`\Pi` in the wedge
    of half-angle :math:`\theta_i = \arccos(\cos\alpha_i/\cos\beta_i)` about the projection of
    :math:`n_i` (:math:`\beta_i` the angle between :math:`n_i` and :math:`\Pi`), empty when
    :math:`\beta_i \ge \alpha_i`.  ``f_i`` inside the wedge is two strict linear inequalities
    :math:`\hat a_p^T\lambda > 0` in :math:`\lambda\in\mathbb{R}^3`; with rows normalised the grasp is
    force-closure iff

    .. math:: g^* = \max_{\|\lambda\| = 1}\ \min_{p=1..6} \hat a_p^T \lambda > 0 .

    :math:`g^*` is computed exactly: every critical point of this max-min on the sphere is
    :math:`\pm` a normalised :math:`\hat a_p`, :math:`\hat a_p + \hat a_q`, or the solution of
    :math:`\hat a_p^T\lambda = \hat a_q^T\lambda = \hat a_r^T\lambda` (its KKT conditions), 82 candidates
    evaluated for all grasps at once.  ``margin = g*`` is the sine of an angle: dimensionless, and
    unchanged by rigid motions, changes of length unit and relabelling of the contacts.  When some
    wedge is empty the grasp is not force-closure and ``margin = min_i sin(theta_i) < 0`` with
    :math:`\theta_i = -\arccos(\cos\beta_i/\cos\alpha_i)` (a continuous signed extension).
``"socp"`` (vectorised, iterative): every other grasp of frictionless, hard and soft-elliptic
    contacts, spatial or planar.  The margin is that of the exact-cone program of
    :func:`graspkit.testing.reference_force_closure`,

    .. math:: s^* = \max s \ \text{ s.t. }\ G f = 0,\ \sum_i f_{in} = 1,\ f_i - s\,e_n \in F_i ,

    the largest uniform reduction of every normal force that a strictly internal force survives (a
    fraction of the total normal force: dimensionless, frame and unit independent), solved for all
    grasps at once by a log-barrier path-following method (damped Newton steps on the internal forces
    ``f = Z y``, ``Z`` a basis of ``null(G)`` in a centred frame of unit size).  The answer is a strictly
    feasible force, so ``s_hat <= s*``, and the barrier gap bounds ``s* <= s_hat + gap``
    (``gap <= 2e-10``); a grasp whose verdict the bracket does not settle, whose grasp matrix is nearly
    rank deficient or whose Newton iterations did not converge goes to the certified route.
    ``margin = -inf`` when no internal force has a positive total normal force.  When the origin
    lies on the boundary of the wrench space for a structural reason (e.g. two fingers squeeze and
    the others cannot push) ``s* = 0`` and the grasp is marginal on this route.  The triangle route
    decides such three-contact grasps: an internal force must lie in the contacts' plane, a contact
    whose cone misses that plane can carry none, so they are certified not force-closure with a
    negative margin (40 of the 1,000 three-contact grasps of the peer benchmark are of this kind --
    all on the box; the conic reference calls them marginal, its margin being ~1e-11 there -- which
    probably accounts for many of the "74 marginal" grasps its README reports).
``"screen"`` (vectorised, the default for spatial grasps of m >= 4 hard contacts): the sign of the
    same :math:`s^*` decided by certificates checked directly (:func:`_hard_screened`): an internal
    force strictly inside every cone with ``G`` of full rank (force closure), or a wrench direction whose
    contact movements lie strictly inside every dual cone (not force-closure).  Cheap screens decide most
    grasps -- the projection of equal normal forces onto ``null(G)``, and pure translations centring the
    smallest spherical cap of the normals -- and a batched barrier method supplies candidates for the
    rest, each grasp leaving once decided.  ``margin`` is then a certified bound on :math:`s^*` on the
    deciding side (``0 < margin <= s*`` or ``s* <= margin < 0``), not :math:`s^*` itself; pass
    ``exact_margin=True`` for the ``"socp"`` route.  On the 1,000 four-contact grasps of the peer
    benchmark it gives the same verdicts and marginal flags as the ``"socp"`` route, 10-15x faster.
``"certified"`` (every other grasp): :func:`graspkit.closure.force_closure`, one grasp at a time.
    ``margin = -zeta* / scale`` (paper 003's :math:`\zeta^*` over ``scale = max_i ||c_i||``); it depends
    on the frame origin and unit, the verdict does not.  Collinear three-contact grasps also take
    this route.

A grasp is ``marginal`` when ``|margin| <= marginal_tol``: the origin lies on the boundary of the
wrench space within rounding; it is then *not* called force-closure (the verdict would be a guess).

References
----------
R. M. Murray, Z. Li, S. S. Sastry, *A Mathematical Introduction to Robotic Manipulation*, 1994,
Prop. 5.2 (force closure = full rank + strictly internal force); Y. Zheng and W.-H. Qian,
IJRR 24(4), 2005, Theorem 3 (the certified route).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np

from ._checks import check_finite_array, check_positive
from .contacts import MODEL_NAMES, ContactModel
from .errors import SpecError
from .grasp import Grasp

__all__ = ["BatchClosureResult", "batch_force_closure", "as_batch", "GraspBatch"]

MARGINAL_TOL = 1e-9
COLLINEAR_TOL = 1e-10


# ----------------------------------------------------------------------------- inputs


@dataclass(frozen=True, eq=False)
class GraspBatch:
    """Validated arrays of ``N`` grasps of ``m`` contacts (see :func:`as_batch`).

    Attributes
    ----------
    positions, normals : ndarray, shape (N, m, d)
        Contact points and unit inward normals (d = 2 or 3).
    models : tuple of ContactModel, length m
        The same model sequence for every grasp.
    mu, mu_spin : ndarray, shape (N, m)
        Friction coefficients (0 where the model takes none); ``mu_spin`` in length units.
    """

    positions: np.ndarray
    normals: np.ndarray
    models: tuple[ContactModel, ...]
    mu: np.ndarray
    mu_spin: np.ndarray

    @property
    def n(self) -> int:
        return int(self.positions.shape[0])

    @property
    def m(self) -> int:
        return int(self.positions.shape[1])

    @property
    def dim(self) -> int:
        return int(self.positions.shape[2])

    def scaled(self, s: np.ndarray) -> "GraspBatch":
        """Every friction coefficient of grasp ``k`` multiplied by ``s[k]`` (eq. 10 with kappa = 1/s)."""
        s = np.asarray(s, dtype=float).reshape(-1, 1)
        return GraspBatch(self.positions, self.normals, self.models, self.mu * s, self.mu_spin * s)

    def subset(self, idx: np.ndarray) -> "GraspBatch":
        return GraspBatch(self.positions[idx], self.normals[idx], self.models, self.mu[idx], self.mu_spin[idx])

    def grasp(self, k: int) -> Grasp:
        """Grasp ``k`` as a :class:`graspkit.Grasp` (validated; errors are prefixed ``grasps[k]``)."""
        try:
            return Grasp.from_arrays(
                self.positions[k], self.normals[k], [mo.value for mo in self.models],
                mu=[float(x) if mo.has_friction else None for x, mo in zip(self.mu[k], self.models)],
                mu_spin=[float(x) if mo.is_soft else None for x, mo in zip(self.mu_spin[k], self.models)],
            )
        except SpecError as exc:
            raise SpecError(f"grasps[{k}]: {exc}") from None


def _per_contact(value: Any, name: str, n: int, m: int, need: np.ndarray) -> np.ndarray:
    out = np.zeros((n, m))
    if value is None:
        if need.any():
            raise SpecError(f"{name}: required for contact {int(np.argmax(need))} ({name} > 0)")
        return out
    arr = check_finite_array(value, name)
    try:
        arr = np.broadcast_to(arr if arr.ndim != 1 else arr[None, :], (n, m))
    except ValueError:
        raise SpecError(f"{name}: must be a number, shape (m,) or (N, m) = ({n}, {m}), got shape {arr.shape}") from None
    arr = np.where(need[None, :], arr, 0.0)
    bad = need[None, :] & ~(arr > 0)
    if bad.any():
        k, i = np.argwhere(bad)[0]
        raise SpecError(f"{name}[{k}][{i}]: must be > 0, got {arr[k, i]!r}")
    return np.array(arr, dtype=float)


def as_batch(
    positions: Any,
    normals: Any,
    models: str | Sequence[str] = "hard",
    mu: Any = None,
    mu_spin: Any = None,
    *,
    zero_tol: float = 1e-12,
) -> GraspBatch:
    """Validate arrays of grasps.

    Parameters
    ----------
    positions, normals : array_like, shape (N, m, d) or (m, d), d = 2 or 3
        Contact points and inward normals (normalised here; a zero normal is an error).
    models : str or sequence of m str
        Contact models, the same for every grasp.
    mu : float, array_like (m,) or (N, m)
        Friction coefficients (> 0) of the friction models.
    mu_spin : float, array_like (m,) or (N, m)
        Torsional coefficients (> 0, length units) of the soft models.
    """
    pos = check_finite_array(positions, "positions")
    nrm = check_finite_array(normals, "normals")
    if pos.ndim == 2:
        pos = pos[None]
    if nrm.ndim == 2:
        nrm = nrm[None]
    if pos.ndim != 3 or pos.shape[2] not in (2, 3) or pos.shape[1] < 1:
        raise SpecError(f"positions: must have shape (N, m, 3) or (N, m, 2), got shape {pos.shape}")
    if nrm.shape != pos.shape:
        raise SpecError(f"normals: must have the shape of positions {pos.shape}, got shape {nrm.shape}")
    n, m, d = pos.shape
    lens = np.linalg.norm(nrm, axis=2)
    if (lens <= zero_tol).any():
        k, i = np.argwhere(lens <= zero_tol)[0]
        raise SpecError(f"normals[{k}][{i}]: must be a non-zero vector, got {nrm[k, i].tolist()}")
    nrm = nrm / lens[..., None]
    names = [models] * m if isinstance(models, str) else list(models)
    if len(names) != m:
        raise SpecError(f"models: must have one entry per contact ({m}), got {len(names)}")
    try:
        mods = tuple(ContactModel(x) for x in names)
    except ValueError:
        bad = next(x for x in names if x not in MODEL_NAMES)
        raise SpecError(f"models: must be one of {', '.join(MODEL_NAMES)}, got {bad!r}") from None
    if d == 2 and any(mo.is_soft for mo in mods):
        raise SpecError("models: soft contacts have no planar version, got a soft model with 2-D positions")
    need_mu = np.array([mo.has_friction for mo in mods])
    need_spin = np.array([mo.is_soft for mo in mods])
    return GraspBatch(pos, nrm, mods, _per_contact(mu, "mu", n, m, need_mu), _per_contact(mu_spin, "mu_spin", n, m, need_spin))


# ----------------------------------------------------------------------------- result


@dataclass(frozen=True, eq=False)
class BatchClosureResult:
    """Result of :func:`batch_force_closure`, one entry per grasp.

    Attributes
    ----------
    force_closure : ndarray of bool, shape (N,)
        Certified force closure (never True for a marginal grasp).
    margin : ndarray of float, shape (N,)
        Signed margin, > 0 for force closure (see the module docstring for its meaning on each route).
    marginal : ndarray of bool, shape (N,)
        ``|margin| <= marginal_tol``: on the boundary of force closure within rounding.
    method : ndarray of str, shape (N,)
        ``"triangle"``, ``"screen"``, ``"socp"`` or ``"certified"``.
    marginal_tol : float
    """

    force_closure: np.ndarray
    margin: np.ndarray
    marginal: np.ndarray
    method: np.ndarray
    marginal_tol: float

    def __len__(self) -> int:
        return int(self.force_closure.shape[0])

    def to_dict(self) -> dict[str, Any]:
        return {
            "force_closure": [bool(x) for x in self.force_closure],
            "margin": [float(x) for x in self.margin],
            "marginal": [bool(x) for x in self.marginal],
            "method": [str(x) for x in self.method],
            "marginal_tol": float(self.marginal_tol),
        }


# ----------------------------------------------------------------------------- the triangle route


def _cross2(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


_PAIRS = np.array(list(itertools.combinations(range(6), 2)))
_TRIPLES = np.array(list(itertools.combinations(range(6), 3)))


def _candidates(A: np.ndarray) -> np.ndarray:
    """Critical points of max_{|l|=1} min_p A_p l up to sign: shape (N, 41, 3), unit or zero rows."""
    cands = [A, A[:, _PAIRS[:, 0]] + A[:, _PAIRS[:, 1]]]
    M0, M1, M2 = A[:, _TRIPLES[:, 0]], A[:, _TRIPLES[:, 1]], A[:, _TRIPLES[:, 2]]
    # M l = 1 solved by the adjugate (no exception for a singular M: that row gives l = 0)
    cands.append(np.cross(M1, M2) + np.cross(M2, M0) + np.cross(M0, M1))
    C = np.concatenate(cands, axis=1)
    nrm = np.sqrt(np.einsum("ncj,ncj->nc", C, C))[..., None]
    return np.divide(C, nrm, out=np.zeros_like(C), where=nrm > 1e-300)


def _maxmin(A: np.ndarray, chunk: int = 8192) -> np.ndarray:
    """max over unit l of min_p A_p l for every batch row of A (N, 6, 3), exactly (both signs)."""
    out = np.empty(A.shape[0])
    for s in range(0, A.shape[0], chunk):
        a = A[s : s + chunk]
        C = _candidates(a)
        V = np.matmul(C, a.transpose(0, 2, 1))  # (n, 41, 6)
        valid = C.any(axis=2)
        plus = np.where(valid, V.min(axis=2), -np.inf)
        minus = np.where(valid, -V.max(axis=2), -np.inf)
        out[s : s + chunk] = np.maximum(plus.max(axis=1), minus.max(axis=1))
    return out


def _triangle_margin(pos: np.ndarray, nrm: np.ndarray, mu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Exact margin of three hard contacts (module docstring); returns (margin, collinear)."""
    n = pos.shape[0]
    d = pos.shape[2]
    e01 = pos[:, 1] - pos[:, 0]
    e02 = pos[:, 2] - pos[:, 0]
    e12 = pos[:, 2] - pos[:, 1]
    L = np.max(np.stack([np.linalg.norm(e, axis=1) for e in (e01, e02, e12)]), axis=0)
    if d == 3:
        nu = np.cross(e01, e02)
        area = np.linalg.norm(nu, axis=1)
    else:
        area = np.abs(_cross2(e01, e02))
        nu = None
    collinear = area <= COLLINEAR_TOL * L * L
    safe = np.where(collinear, 1.0, area)
    if d == 3:
        nu = nu / safe[:, None]
        x = e01 / np.linalg.norm(e01, axis=1, keepdims=True)
        y = np.cross(nu, x)
        P = np.stack([np.einsum("nij,nj->ni", pos, x), np.einsum("nij,nj->ni", pos, y)], axis=2)
        N2 = np.stack([np.einsum("nij,nj->ni", nrm, x), np.einsum("nij,nj->ni", nrm, y)], axis=2)
        sinb = np.abs(np.einsum("nij,nj->ni", nrm, nu))
    else:
        P, N2 = pos, nrm
        sinb = np.zeros((n, 3))
    cosb = np.sqrt(np.clip(1.0 - sinb * sinb, 0.0, 1.0))
    cosa = 1.0 / np.sqrt(1.0 + mu * mu)
    sina = mu * cosa
    # tan(theta) = sqrt(sin^2 a - sin^2 b) / cos a  (factored: accurate near a = b)
    gap = (sina - sinb) * (sina + sinb)
    inside = gap > 0
    theta = np.where(inside, np.arctan2(np.sqrt(np.abs(gap)), cosa), -np.arctan2(np.sqrt(np.abs(gap)), cosb))
    plen = np.linalg.norm(N2, axis=2, keepdims=True)
    a_dir = np.divide(N2, plen, out=np.zeros_like(N2), where=plen > 0)
    phi = np.arctan2(a_dir[..., 1], a_dir[..., 0])
    # unit vectors u_ij in the plane; lambda = (l01, l02, l12)
    def unit(v: np.ndarray) -> np.ndarray:
        return v / np.linalg.norm(v, axis=1, keepdims=True)

    u01, u02, u12 = unit(P[:, 1] - P[:, 0]), unit(P[:, 2] - P[:, 0]), unit(P[:, 2] - P[:, 1])
    # f_0 = l01 u01 + l02 u02 ; f_1 = -l01 u01 + l12 u12 ; f_2 = -l02 u02 - l12 u12
    coeff = np.zeros((n, 3, 3, 2))  # contact, lambda index, xy
    coeff[:, 0, 0], coeff[:, 0, 1] = u01, u02
    coeff[:, 1, 0], coeff[:, 1, 2] = -u01, u12
    coeff[:, 2, 1], coeff[:, 2, 2] = -u02, -u12
    em = np.stack([np.cos(phi - theta), np.sin(phi - theta)], axis=-1)  # (n, 3, 2)
    ep = np.stack([np.cos(phi + theta), np.sin(phi + theta)], axis=-1)
    rows_m = _cross2(em[:, :, None, :], coeff)  # cross(e-, f) > 0 : (n, 3, 3)
    rows_p = -_cross2(ep[:, :, None, :], coeff)  # cross(f, e+) > 0
    A = np.concatenate([rows_m, rows_p], axis=1)  # (n, 6, 3)
    An = np.linalg.norm(A, axis=2, keepdims=True)
    A = np.divide(A, An, out=np.zeros_like(A), where=An > 0)
    margin = np.full(n, np.nan)
    ok = inside.all(axis=1) & ~collinear
    if ok.any():
        margin[ok] = _maxmin(A[ok])
    bad = ~inside.all(axis=1) & ~collinear
    margin[bad] = np.sin(theta[bad].min(axis=1))
    return margin, collinear


# ----------------------------------------------------------------------------- the SOCP route

SOCP_MODELS = (ContactModel.FRICTIONLESS, ContactModel.HARD, ContactModel.SOFT_ELLIPTIC)


def _frames(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Vectorised :func:`graspkit.contacts.tangent_frame`: ``o, t`` for unit normals (..., 3)."""
    axis = np.zeros_like(n)
    np.put_along_axis(axis, np.argmin(np.abs(n), axis=-1)[..., None], 1.0, axis=-1)
    o = np.cross(axis, n)
    o /= np.linalg.norm(o, axis=-1, keepdims=True)
    return o, np.cross(n, o)


def _socp_margin(
    batch: GraspBatch, *, rank_tol: float = 1e-9, gap_tol: float = 1e-10, max_newton: int = 300,
    t_factor: float = 30.0, decide_tol: float | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""Reference margin :math:`s^*` of every spatial grasp by a batched log-barrier method.

    .. math:: s^* = \max s\ \text{ s.t. }\ G f = 0,\ \sum_i f_{in} = 1,\ f_i - s e_n \in F_i

    (the program of :func:`graspkit.testing.reference_force_closure`, exact cones), in a centred frame of
    unit size.  Returns ``(s_hat, gap, ok)``: ``s_hat`` is attained by a strictly feasible force (a lower
    bound), ``s_hat + gap`` bounds :math:`s^*` above (``gap`` = barrier parameter times the barrier's
    complexity, valid at a centred point), ``ok`` is False where the grasp matrix is (nearly) rank
    deficient or the Newton iterations did not centre (those go to the certified route).
    """
    pos, nrm = batch.positions, batch.normals
    N, m, _ = pos.shape
    cen = pos.mean(axis=1, keepdims=True)
    L = np.linalg.norm(pos - cen, axis=2).max(axis=1)
    L = np.where(L > 0, L, 1.0)
    r = (pos - cen) / L[:, None, None]
    planar = pos.shape[2] == 2
    wd = 3 if planar else 6
    if planar:
        o = np.stack([-nrm[..., 1], nrm[..., 0]], axis=-1)
        t = None
    else:
        o, t = _frames(nrm)
    cols, kinds, offs = [], [], []
    for i, mo in enumerate(batch.models):
        offs.append(len(cols))
        if planar:
            vecs = [nrm[:, i]] + ([o[:, i]] if mo.has_friction else [])
            for v in vecs:
                tau = r[:, i, 0] * v[:, 1] - r[:, i, 1] * v[:, 0]
                cols.append(np.concatenate([v, tau[:, None]], axis=1))
        else:
            vecs = [nrm[:, i]] + ([o[:, i], t[:, i]] if mo.has_friction else [])
            for v in vecs:
                cols.append(np.concatenate([v, np.cross(r[:, i], v)], axis=1))
            if mo.is_soft:
                cols.append(np.concatenate([np.zeros((N, 3)), nrm[:, i]], axis=1))
        kinds.append(mo)
    G = np.stack(cols, axis=2)  # (N, w, q)
    q = G.shape[2]
    ok = np.ones(N, dtype=bool)
    if q <= wd:
        return np.full(N, -np.inf), np.zeros(N), np.zeros(N, dtype=bool)
    _, S, Vt = np.linalg.svd(G)
    ok &= S[:, wd - 1] > rank_tol * 1e3 * S[:, 0]
    Z = Vt[:, wd:, :].transpose(0, 2, 1)  # (N, q, k): internal forces
    k = q - wd
    e = np.zeros(q)
    e[offs] = 1.0
    a = np.einsum("q,nqk->nk", e, Z)
    na = np.linalg.norm(a, axis=1)
    none = na <= 1e-12
    na = np.where(none, 1.0, na)
    y0 = a / (na * na)[:, None]
    v = a / na[:, None]
    sgn = np.where(v[:, 0] >= 0, 1.0, -1.0)
    w = v.copy()
    w[:, 0] += sgn
    w /= np.linalg.norm(w, axis=1, keepdims=True)
    H = np.eye(k)[None] - 2 * np.einsum("ni,nj->nij", w, w)
    B = H[:, :, 1:]  # (N, k, k-1), orthonormal basis of a-perp
    F0 = np.einsum("nqk,nk->nq", Z, y0)
    FZ = np.einsum("nqk,nkj->nqj", Z, B)  # (N, q, k-1)
    nv = k  # variables: z (k-1), s
    rows_A, rows_b, blocks = [], [], []
    row = 0
    for i, mo in enumerate(kinds):
        c = offs[i]
        mu = batch.mu[:, i]
        idx = []
        if mo is ContactModel.HARD and planar:
            comps = [(c, mu, True), (c + 1, np.ones(N), False)]
        elif mo is ContactModel.HARD:
            comps = [(c, mu, True), (c + 1, np.ones(N), False), (c + 2, np.ones(N), False)]
        elif mo is ContactModel.SOFT_ELLIPTIC:
            spin = batch.mu_spin[:, i] / L
            comps = [(c, np.ones(N), True), (c + 1, 1 / mu, False), (c + 2, 1 / mu, False), (c + 3, 1 / spin, False)]
        else:
            comps = [(c, np.ones(N), True)]
        for col, scale, normal in comps:
            Ar = np.concatenate([FZ[:, col, :], (-1.0 if normal else 0.0) * np.ones((N, 1))], axis=1)
            rows_A.append(Ar * scale[:, None])
            rows_b.append(F0[:, col] * scale)
            idx.append(row)
            row += 1
        blocks.append(np.array(idx))
    A = np.stack(rows_A, axis=1)  # (N, D, nv)
    b = np.stack(rows_b, axis=1)  # (N, D)
    nu = float(sum(2 if len(ix) > 1 else 1 for ix in blocks))
    # strictly feasible start: z = 0 and s below every cone's slack
    slack = np.min(np.stack([
        (b[:, ix[0]] - np.linalg.norm(b[:, ix[1:]], axis=1)) / np.abs(A[:, ix[0], -1]) for ix in blocks
    ], axis=1), axis=1)
    x = np.zeros((N, nv))
    x[:, -1] = slack - 1.0
    es = np.zeros(nv)
    es[-1] = 1.0

    def inside(Aa: np.ndarray, ba: np.ndarray, x: np.ndarray) -> np.ndarray:
        u = np.matmul(Aa, x[..., None])[..., 0] + ba
        dom = np.ones(len(x), dtype=bool)
        for ix in blocks:
            ui = u[:, ix]
            dom &= ui[:, 0] > (np.sqrt(np.sum(ui[:, 1:] ** 2, axis=1)) if len(ix) > 1 else 0.0)
        return dom

    def derivs(Aa: np.ndarray, ba: np.ndarray, x: np.ndarray, tpar: np.ndarray):
        u = np.matmul(Aa, x[..., None])[..., 0] + ba
        n_ = len(x)
        g = np.zeros((n_, nv))
        Hs = np.zeros((n_, nv, nv))
        for ix in blocks:
            Ai = Aa[:, ix, :]
            ui = u[:, ix]
            if len(ix) == 1:
                u0 = ui[:, 0]
                g -= Ai[:, 0, :] / u0[:, None]
                Hs += np.einsum("nv,nw->nvw", Ai[:, 0, :], Ai[:, 0, :]) / (u0 * u0)[:, None, None]
            else:
                J = -np.ones(len(ix))
                J[0] = 1.0
                rad = np.sqrt(np.sum(ui[:, 1:] ** 2, axis=1))
                delta = (ui[:, 0] - rad) * (ui[:, 0] + rad)  # factored: accurate near the cone
                gd = np.matmul((2 * ui * J)[:, None, :], Ai)[:, 0, :]  # grad of delta in x
                g -= gd / delta[:, None]
                AJA = np.matmul(Ai.transpose(0, 2, 1) * J[None, None, :], Ai)
                Hs += -2 * AJA / delta[:, None, None] + np.einsum("nv,nw->nvw", gd, gd) / (delta * delta)[:, None, None]
        g[:, -1] -= tpar
        return g, Hs

    tpar = np.ones(N)
    lam = np.full(N, np.inf)
    done = np.zeros(N, dtype=bool)
    tcent = np.zeros(N)  # barrier parameter of the last centred point (0: never centred)
    reg = 1e-15 * np.eye(nv)[None]
    act = np.arange(N)
    for _ in range(max_newton):
        if act.size == 0:
            break
        Aa, ba, xa, ta = A[act], b[act], x[act], tpar[act]
        g, Hs = derivs(Aa, ba, xa, ta)
        Hr = Hs + reg * np.trace(Hs, axis1=1, axis2=2)[:, None, None]
        try:
            dx = -np.linalg.solve(Hr, g[..., None])[..., 0]
        except np.linalg.LinAlgError:
            dx = -np.matmul(np.linalg.pinv(Hr), g[..., None])[..., 0]
        dx = np.where(np.isfinite(dx), dx, 0.0)
        la = np.sqrt(np.maximum(-np.einsum("nv,nv->n", g, dx), 0.0))
        step = np.where(la > 0.25, 1.0 / (1.0 + la), 1.0)
        xn = xa + step[:, None] * dx
        dom = inside(Aa, ba, xn)
        for _ in range(30):  # safeguard (damped Newton stays inside in exact arithmetic)
            if dom.all():
                break
            step = np.where(dom, step, 0.5 * step)
            xn = xa + step[:, None] * dx
            dom = inside(Aa, ba, xn)
        x[act] = np.where(dom[:, None], xn, xa)
        lam[act] = la
        last = nu / ta <= gap_tol * np.maximum(1.0, np.abs(xa[:, -1]))  # relative far from 0
        stalled = np.all(np.abs(step[:, None] * dx) <= 1e-13 * (1.0 + np.abs(xa)), axis=1)  # rounding floor
        centred = (la < np.where(last, 1e-4, 0.1)) | stalled
        fin = centred & last
        tcent[act[centred]] = ta[centred]
        if decide_tol is not None:  # only the verdict is wanted: stop once the bracket settles it
            sa = x[act, -1]
            gc = np.where(tcent[act] > 0, 2.0 * nu / np.maximum(tcent[act], 1e-300), np.inf)
            fin |= (sa > decide_tol) | (sa + gc < -decide_tol)
        done[act[fin]] = True
        tpar[act[centred & ~fin]] *= t_factor
        act = act[~fin]
    lam = np.where(done, 0.0, lam)
    # s_hat is attained by a strictly feasible force at every iterate; the gap bound holds at the
    # last centred point (factor 2 for approximate centring, Newton decrement < 0.1)
    ok &= (tcent > 0) | none  # none: no internal force has a positive total normal force, s* = -inf
    s_hat = np.where(none, -np.inf, x[:, -1])
    gap = np.where(tcent > 0, 2.0 * nu / np.where(tcent > 0, tcent, 1.0), np.inf)
    return s_hat, np.where(none, 0.0, gap), ok


# ----------------------------------------------------------------------------- the screened route

TRIAL_STEPS = np.array([1.0, 0.5, 0.25, 0.125])

#: stage codes of :func:`_hard_screened` (what decided each grasp)
STAGES = ("undecided", "no internal force", "normal-force screen", "translation screen", "barrier certificate")
#: the order in which the stages run
STAGE_ORDER = (3, 1, 2, 4)


def _chain(op: Callable, a: np.ndarray, axis: int) -> np.ndarray:
    """``op``-reduction over a short axis by chained elementwise calls (numpy's reductions over a
    small trailing axis are several times slower)."""
    a = np.moveaxis(a, axis, 0)
    out = a[0]
    for x in a[1:]:
        out = op(out, x)
    return out


def _min_m(a: np.ndarray, axis: int = -1) -> np.ndarray:
    return _chain(np.minimum, a, axis)


def _max_m(a: np.ndarray, axis: int = -1) -> np.ndarray:
    return _chain(np.maximum, a, axis)


def _sum_m(a: np.ndarray, axis: int = -1) -> np.ndarray:
    return _chain(np.add, a, axis)


def _all_m(a: np.ndarray, axis: int = -1) -> np.ndarray:
    return _chain(np.logical_and, a, axis)


def _translation_candidates(nrm: np.ndarray) -> np.ndarray:
    """Unit translations that can centre the smallest spherical cap holding the normals: (N, c, 3).

    The centre of the smallest cap is the normalised midpoint of two normals or the circumcentre of
    three (on their side of the sphere); the sum of all normals is added.  Zero rows (degenerate
    pairs or triples) are harmless: they certify nothing.
    """
    m = nrm.shape[1]
    pairs = np.array(list(itertools.combinations(range(m), 2)))
    cands = [nrm[:, pairs[:, 0]] + nrm[:, pairs[:, 1]]]
    if m >= 3:
        tr = np.array(list(itertools.combinations(range(m), 3)))
        a, b, c = nrm[:, tr[:, 0]], nrm[:, tr[:, 1]], nrm[:, tr[:, 2]]
        cc = _cross3(b - a, c - a)
        cands.append(cc * np.where(np.einsum("nci,nci->nc", cc, a) >= 0, 1.0, -1.0)[..., None])
    cands.append(nrm.sum(axis=1, keepdims=True))
    C = np.concatenate(cands, axis=1)
    nc = np.sqrt(np.einsum("nci,nci->nc", C, C))[..., None]
    return np.divide(C, nc, out=np.zeros_like(C), where=nc > 1e-300)


def _cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product over the last axis (faster than np.cross for many small vectors)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def _dual_bound(dn: np.ndarray, dt: np.ndarray, mu: np.ndarray) -> np.ndarray:
    r"""Upper bound on :math:`s^*` from a wrench direction with contact movements ``delta = G^T v``.

    ``dn`` (..., m) normal and ``dt`` (..., m) tangential-norm components.  With
    :math:`\zeta_i = \delta_{in} - \mu_i\|\delta_{it}\|` and :math:`S = \sum_i \delta_{in}`, weak duality of
    the program of :func:`_socp_margin` gives :math:`s^* \le -\min_i\zeta_i / \max_i(S - m\zeta_i)`
    (and :math:`s^* = -\infty` when the denominator is <= 0).  Negative iff every :math:`\zeta_i > 0`:
    then ``v`` separates the origin from the grasp's wrench cone and the grasp is not force-closure.
    """
    m = dn.shape[-1]
    zeta = dn - mu * dt
    S = _sum_m(dn)
    den = _max_m(S[..., None] - m * zeta)
    zmin = _min_m(zeta)
    return np.where(den > 0, -zmin / np.where(den > 0, den, 1.0), np.where(zmin > 0, -np.inf, np.inf))


def _hard_screened(
    pos: np.ndarray, nrm: np.ndarray, mu: np.ndarray, *, tol: float = MARGINAL_TOL, rank_tol: float = 1e-9,
    max_newton: int = 60, t0: float = 30.0, t_factor: float = 30.0, centred: float = 1.0, max_halvings: int = 12,
    predict: bool = True,
) -> tuple[np.ndarray, np.ndarray]:
    r"""Verdicts of spatial hard-finger grasps (m >= 3) by exact certificates, most without an SOCP solve.

    Brackets :math:`s^*`, the margin of :func:`_socp_margin` (exact circular cones), between certified
    bounds until the bracket settles its sign or puts it within ``tol`` of zero:

    * lower bound (force closure when > ``tol``): an internal force ``f = Z y`` (``Z`` an orthonormal
      basis of ``null(G)`` from a QR factorisation of ``G^T``) gives
      :math:`\hat s = \min_i (f_{in} - \|f_{it}\|/\mu_i) / \sum_i f_{in} \le s^*`; force closure also
      needs ``G`` of full rank, certified by :math:`1/(\|R\|_F \|R^{-1}\|_F) > 10^3 rank\_tol` (a lower
      bound on :math:`\sigma_{min}/\sigma_{max}`; ``R`` the triangular factor);
    * upper bound (not force-closure when < ``-tol``): a wrench direction ``v`` with contact movements
      :math:`\delta = G^T v` gives :math:`s^* \le` :func:`_dual_bound` ``(delta)``, negative iff every
      :math:`\delta_i` lies strictly inside its dual cone (``v`` separates the origin from the wrench cone).

    Both are evaluated in floating point from the candidate itself (rounding ~1e-15, far below ``tol``).

    Stages (cheapest first, each on the grasps still undecided): (3) pure translations ``v`` centring the
    smallest spherical cap of the normals (exact over translations; needs only the normals, so it runs
    first); (2) the projection of equal unit normal forces onto ``null(G)``; (4) a batched log-barrier Newton method (long steps in the barrier weight
    with a predictor along the central path) on the force-space program, whose iterates are primal
    candidates and whose dual estimates linearised at the Newton point, projected onto the range of
    ``G^T``, are dual candidates, both tested at every step; a grasp leaves the batch once its bracket
    decides.  Verdicts rest on these checked bounds only.  A grasp is called marginal when its primal
    bound is ``>= -tol`` and either its dual bound or, at an approximately centred point (Newton
    decrement < 1/2), the barrier's duality-gap bound ``s + 2 nu / t`` is ``<= tol`` (degenerate optima,
    common at the boundary, make the dual estimate converge like ``t**-1/2``).  (1) marks grasps without
    any internal force of positive total normal force (:math:`s^* = -\infty`).

    Parameters
    ----------
    pos, nrm : ndarray, shape (N, m, 3)
        Contact points and unit inward normals.
    mu : ndarray, shape (N, m)
        Friction coefficients.
    tol : float
        Marginal band of ``s*``.
    rank_tol : float
        Rank tolerance of ``G`` (as in :func:`_socp_margin`).
    max_newton, t0, t_factor, centred, max_halvings, predict
        Barrier stage: at most ``max_newton`` Newton steps; barrier weight from ``t0``, multiplied by
        ``t_factor`` once the Newton decrement is below ``centred`` (with a predictor step along the
        central path if ``predict``); ``max_halvings`` halvings of the predictor step to stay inside.
        They change the work done, never a decision's validity.

    Returns
    -------
    margin, stage : ndarray, shape (N,)
        ``stage`` indexes :data:`STAGES`, 0 = undecided (left for the exact route); for a decided grasp
        ``margin`` is ``s_hat > tol`` (force closure), a bound ``< -tol`` (not force-closure) or, when the
        bracket lies within ``[-tol, tol]``, its primal end (marginal).
    """
    N, m, _ = pos.shape
    margin = np.full(N, np.nan)
    stage = np.zeros(N, dtype=np.int8)
    if 3 * m <= 6:
        return margin, stage
    # stage 3 first: it needs only the normals, and spares the rest of the work on the grasps it decides
    C = _translation_candidates(nrm)  # (N, c, 3), unit or zero rows
    dn = np.matmul(C, nrm.transpose(0, 2, 1))  # normal movement of every contact (N, c, m)
    dtn = np.sqrt(np.maximum(np.einsum("nci,nci->nc", C, C)[..., None] - dn * dn, 0.0))  # tangential
    best = np.argmax(_min_m(dn - mu[:, None, :] * dtn), axis=1)  # same scale: |v| = 1
    rows = np.arange(N)
    bnd = _dual_bound(dn[rows, best], dtn[rows, best], mu)
    hit = bnd < -tol
    margin[hit], stage[hit] = bnd[hit], 3
    rest = np.flatnonzero(~hit)
    if rest.size:
        margin[rest], stage[rest] = _screen_core(
            pos[rest], nrm[rest], mu[rest], tol=tol, rank_tol=rank_tol, max_newton=max_newton, t0=t0,
            t_factor=t_factor, centred=centred, max_halvings=max_halvings, predict=predict)
    return margin, stage


def _screen_core(pos: np.ndarray, nrm: np.ndarray, mu: np.ndarray, *, tol: float, rank_tol: float, max_newton: int,
                 t0: float, t_factor: float, centred: float, max_halvings: int,
                 predict: bool) -> tuple[np.ndarray, np.ndarray]:
    """Stages 1, 2 and 4 of :func:`_hard_screened` (which see) on the grasps the translations left."""
    N, m, _ = pos.shape
    q = 3 * m
    k = q - 6
    margin = np.full(N, np.nan)
    stage = np.zeros(N, dtype=np.int8)
    if k <= 0:
        return margin, stage
    cen = pos.mean(axis=1, keepdims=True)
    rc = pos - cen
    L = np.sqrt(_max_m(np.einsum("nmi,nmi->nm", rc, rc)))
    L = np.where(L > 0, L, 1.0)
    r = rc / L[:, None, None]
    o, t = _frames(nrm)
    E = np.stack([nrm, o, t], axis=2)  # (N, m, 3 comps, xyz)
    GT = np.empty((N, m, 3, 6))
    GT[..., :3] = E
    GT[..., 3:] = _cross3(r[:, :, None, :], E)
    GT = GT.reshape(N, q, 6)  # G^T: rows [e; r x e] for e = n, o, t of every contact
    Q, R = np.linalg.qr(GT, mode="complete")

    def full_rank(idx: np.ndarray) -> np.ndarray:
        """sigma_min/sigma_max of G >= 1/(|R|_F |R^-1|_F) > 1e3 rank_tol (R = triangular factor)."""
        R1 = R[idx, :6, :]
        nz = _min_m(np.abs(np.einsum("nii->ni", R1))) > 1e-300
        Ri = np.linalg.inv(np.where(nz[:, None, None], R1, np.eye(6)[None]))
        return nz & (np.einsum("nij,nij->n", R1, R1) * np.einsum("nij,nij->n", Ri, Ri) < (rank_tol * 1e3) ** -2)

    Z = Q[:, :, 6:]  # (N, q, k)
    nid = 3 * np.arange(m)
    a = _sum_m(Z[:, nid, :], axis=1)  # Z^T e
    aa = np.einsum("nk,nk->n", a, a)
    none = aa <= 1e-24
    margin[none], stage[none] = -np.inf, 1
    aa = np.where(none, 1.0, aa)
    F0 = np.matmul(Z, (a / aa[:, None])[..., None]).reshape(N, m, 3)  # unit total normal force
    s1 = _min_m(F0[..., 0] - np.sqrt(F0[..., 1] ** 2 + F0[..., 2] ** 2) / mu)
    cand = np.flatnonzero(~none & (s1 > tol))
    fc = cand[full_rank(cand)]
    margin[fc], stage[fc] = s1[fc], 2
    gi = np.flatnonzero(stage == 0)  # global ids of the active grasps
    if gi.size == 0 or max_newton <= 0:
        return margin, stage
    # --- barrier Newton on the rest: x = (z, s), f = F0 + Z B z, B an orthonormal basis of a-perp
    n_ = gi.size
    nv = k
    ah = a[gi] / np.sqrt(aa[gi])[:, None]
    w = ah.copy()
    w[:, 0] += np.where(ah[:, 0] >= 0, 1.0, -1.0)
    w /= np.linalg.norm(w, axis=1, keepdims=True)
    Hh = np.eye(k)[None] - 2 * np.einsum("ni,nj->nij", w, w)  # Householder: column 0 = -+ a-hat
    Zg = Z[gi]
    mug = mu[gi]
    A = np.zeros((n_, m, 3, nv))
    A[..., :-1] = np.matmul(Zg, Hh[:, :, 1:]).reshape(n_, m, 3, k - 1)
    A[:, :, 0, -1] = -1.0
    A[:, :, 0, :] *= mug[..., None]
    b = F0[gi].copy()  # u_i = A_i x + b_i = (mu_i (f_in - s), f_io, f_it) in the second-order cone
    b[..., 0] *= mug
    Jd = np.array([1.0, -1.0, -1.0])
    AJA = np.matmul((A * Jd[:, None]).transpose(0, 1, 3, 2), A)  # A_i^T J A_i, (n, m, nv, nv)
    x = np.zeros((n_, nv))
    x[:, -1] = s1[gi] - 1.0
    tpar = np.full(n_, t0)
    fr = full_rank(gi)
    Pe = np.matmul(Zg, a[gi][..., None])[..., 0]  # projection of e onto null(G)
    ePe = aa[gi]
    ea = np.zeros(q)
    ea[nid] = 1.0
    reg = 1e-14 * np.eye(nv)[None]

    def rad(u: np.ndarray) -> np.ndarray:
        return np.sqrt(u[..., 1] * u[..., 1] + u[..., 2] * u[..., 2])

    u = np.einsum("nmcv,nv->nmc", A, x) + b
    stuck = np.zeros(n_, dtype=int)
    live = np.ones(n_, dtype=bool)  # rows still undecided (decided rows are dropped in bulk)
    nu = 2.0 * m  # complexity of the barrier (m second-order cones)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):  # rows left behind may degenerate
        for _ in range(max_newton):
            ru = rad(u)
            lo = u[..., 0] - ru
            dl = lo * (u[..., 0] + ru)  # (n, m) > 0 inside
            # Newton direction of the barrier problem  max t s + sum_i log dl_i  at the current iterate
            uJ = u * Jd
            gdl = 2 * np.einsum("nmc,nmcv->nmv", uJ, A) / dl[..., None]  # gradients of log dl_i
            g = -_sum_m(gdl, axis=1)
            g[:, -1] -= tpar
            Hs = -2 * np.matmul((1.0 / dl)[:, None, :], AJA.reshape(n_, m, nv * nv)).reshape(n_, nv, nv)
            Hs += np.matmul(gdl.transpose(0, 2, 1), gdl)
            Hs += reg * np.trace(Hs, axis1=1, axis2=2)[:, None, None]
            rhs = np.zeros((n_, nv, 2))
            rhs[:, :, 0] = -g
            rhs[:, -1, 1] = 1.0
            try:
                sol = np.linalg.solve(Hs, rhs)
            except np.linalg.LinAlgError:  # an exactly singular Hessian somewhere in the batch
                sol = np.matmul(np.linalg.pinv(Hs), rhs)
            sol = np.where(np.isfinite(sol), sol, 0.0)
            dx, xt = sol[..., 0], sol[..., 1]  # Newton step; tangent dx/dt of the central path
            la2 = np.maximum(-np.einsum("nv,nv->n", g, dx), 0.0)  # squared Newton decrement
            # certified bounds at the current (strictly feasible) iterate
            sp = _min_m(lo / mug) + x[:, -1]
            du = np.einsum("nmcv,nv->nmc", A, dx)
            # dual estimate linearised at the Newton point: satisfies the program's equality constraints
            # exactly (it is the Newton equation), unlike the barrier gradient at a point off the path
            duJ = du * Jd
            wf = (2.0 / (tpar[:, None] * dl))[..., None] * (
                uJ + duJ - uJ * (2.0 * _sum_m(uJ * du) / dl)[..., None])
            wf[..., 0] *= mug  # as duals of the force (contact frame)
            wf = wf.reshape(n_, q)
            Pw = np.matmul(Zg, np.matmul(wf[:, None, :], Zg).transpose(0, 2, 1))[..., 0]  # projection on null(G)
            c = _sum_m(Pw[:, nid]) / ePe
            dlt = (wf - c[:, None] * ea - Pw + c[:, None] * Pe).reshape(n_, m, 3)  # in the range of G^T
            ub = _dual_bound(dlt[..., 0], rad(dlt), mug)
            # near a centred point the barrier's duality gap also bounds s* (used only to call a grasp
            # marginal, never for a verdict: degenerate optima make the dual estimate converge slowly)
            ubt = np.where(la2 < 0.25, x[:, -1] + 2.0 * nu / tpar, np.inf)
            dec_fc = (sp > tol) & fr
            dec_no = (ub < -tol) & ~dec_fc
            dec_mg = (sp >= -tol) & (np.minimum(ub, ubt) <= tol) & ~dec_fc & ~dec_no
            dec = (dec_fc | dec_no | dec_mg) & live
            if dec.any():
                fc_, no_, mg_ = dec_fc & dec, dec_no & dec, dec_mg & dec
                margin[gi[fc_]], margin[gi[no_]], margin[gi[mg_]] = sp[fc_], ub[no_], sp[mg_]
                stage[gi[dec]] = 4
                live &= ~dec
                if not live.any():
                    break
                if live.sum() < 0.7 * n_:  # drop the decided rows (until then they ride along, unused)
                    keep = live
                    gi, A, AJA, b, x, u, tpar, fr, Zg, Pe, ePe, mug, dl, stuck, dx, xt, la2, du, live = (
                        gi[keep], A[keep], AJA[keep], b[keep], x[keep], u[keep], tpar[keep], fr[keep], Zg[keep],
                        Pe[keep], ePe[keep], mug[keep], dl[keep], stuck[keep], dx[keep], xt[keep], la2[keep],
                        du[keep], live[keep])
                    n_ = gi.size
            # step: the largest of 1, 1/2, 1/4, 1/8 that stays inside and ascends the barrier objective
            # (all tried at once), else the damped Newton step 1/(1+lambda) of self-concordance theory
            f0 = tpar * x[:, -1] + _sum_m(np.log(dl))
            slack = 1e-12 * (np.abs(f0) + 1.0)  # rounding of the objective: do not stall on it
            trial = np.empty((5, n_))
            trial[:4] = TRIAL_STEPS[:, None]
            trial[4] = 1.0 / (1.0 + np.sqrt(la2))
            un = u[None] + trial[..., None, None] * du[None]
            rn = rad(un)
            inn = un[..., 0] > rn
            dln = np.where(inn, (un[..., 0] - rn) * (un[..., 0] + rn), 1.0)
            f1 = tpar * (x[:, -1] + trial * dx[:, -1]) + _sum_m(np.log(dln))
            ok = _all_m(inn)
            ok[:4] &= f1[:4] >= f0 + 0.01 * trial[:4] * la2 - slack
            first = np.argmax(ok, axis=0)
            cols = np.arange(n_)
            step = np.where(ok[first, cols], trial[first, cols], 0.0)
            stuck = np.where(step == 0.0, stuck + 1, 0)
            x += step[:, None] * dx
            u = u + step[:, None, None] * du
            up = la2 < centred * centred
            if predict and up.any():
                # predictor: the central path is nearly affine in 1/t, x(t') ~ x + t (1 - t/t') dx/dt
                h = np.where(up, tpar * (1.0 - 1.0 / t_factor), 0.0)
                dup = np.einsum("nmcv,nv->nmc", A, xt)
                for _ in range(max_halvings):
                    un = u + h[:, None, None] * dup
                    inside = _all_m(un[..., 0] > rad(un))
                    if inside.all():
                        break
                    h = np.where(inside, h, 0.5 * h)
                h = np.where(inside, h, 0.0)
                x += h[:, None] * xt
                u = u + h[:, None, None] * dup
            tpar = np.where(up, tpar * t_factor, tpar)
            live &= stuck < 2  # no progress at this barrier weight: left to the exact route (stage 0)
            if not live.any():
                break
    return margin, stage


# ----------------------------------------------------------------------------- public entry


def _socp_route(batch: GraspBatch) -> bool:
    return all(mo in SOCP_MODELS for mo in batch.models)


def _screen_route(batch: GraspBatch) -> bool:
    return batch.dim == 3 and batch.m >= 4 and all(mo is ContactModel.HARD for mo in batch.models)


def _triangle_route(batch: GraspBatch) -> bool:
    return batch.m == 3 and all(mo is ContactModel.HARD for mo in batch.models)


def batch_force_closure(
    positions: Any,
    normals: Any = None,
    models: str | Sequence[str] = "hard",
    mu: Any = None,
    mu_spin: Any = None,
    *,
    marginal_tol: float = MARGINAL_TOL,
    progress: Callable[[int, int], None] | None = None,
    seed: int = 0,
    exact_margin: bool = False,
) -> BatchClosureResult:
    r"""Exact force closure of ``N`` grasps, with a signed margin and a ``marginal`` flag.

    Parameters
    ----------
    positions : array_like, shape (N, m, d) or (m, d); or a :class:`GraspBatch`
        Contact points (d = 3, or 2 for planar grasps).  A :class:`GraspBatch` replaces all of
        ``positions, normals, models, mu, mu_spin``.
    normals : array_like, same shape
        Inward normals.
    models, mu, mu_spin
        See :func:`as_batch`.
    marginal_tol : float, default 1e-9
        A grasp with ``|margin| <= marginal_tol`` is marginal (dimensionless: the margin of the
        triangle route is the sine of an angle, that of the certified route is relative to the
        largest normal wrench).
    progress : callable(done, total), optional
        Called as the certified route works through its grasps (for a progress bar).
    seed : int
        Seed of :func:`graspkit.closure.force_closure`'s random starts.
    exact_margin : bool, default False
        Spatial grasps of four or more hard contacts are decided on the ``"screen"`` route by
        certificates whose margin is a certified bound on :math:`s^*` (``0 < margin <= s*`` for force
        closure, ``s* <= margin < 0`` otherwise; same verdicts).  ``True`` sends them to the ``"socp"``
        route, whose margin is :math:`s^*` itself to ``2e-10`` (several times slower).

    Returns
    -------
    BatchClosureResult

    Examples
    --------
    Three hard fingers at 120 degrees around a disc's rim, mu = 0.2:

    >>> import numpy as np
    >>> a = 2 * np.pi * np.arange(3) / 3
    >>> p = np.stack([np.cos(a), np.sin(a), 0 * a], axis=1)
    >>> r = batch_force_closure(p[None], -p[None], "hard", mu=0.2)
    >>> bool(r.force_closure[0]), str(r.method[0])
    (True, 'triangle')

    Four at the vertices of a regular tetrahedron inscribed in the unit sphere, mu = 0.5: the equal
    normal forces are already a strictly internal force (the "screen" route's cheapest certificate),
    and here its bound is the exact margin (1/4: every normal force can drop by a quarter of the total):

    >>> t = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]]) / np.sqrt(3)
    >>> r = batch_force_closure(t[None], -t[None], "hard", mu=0.5)
    >>> bool(r.force_closure[0]), str(r.method[0]), round(float(r.margin[0]), 6)
    (True, 'screen', 0.25)
    """
    batch = positions if isinstance(positions, GraspBatch) else as_batch(positions, normals, models, mu, mu_spin)
    marginal_tol = check_positive(marginal_tol, "marginal_tol")
    n = batch.n
    margin = np.full(n, np.nan)
    method = np.full(n, "certified", dtype=object)
    todo = np.arange(n)
    cert_fc = np.zeros(n, dtype=bool)
    cert_marginal = np.zeros(n, dtype=bool)
    if _triangle_route(batch):
        tm, col = _triangle_margin(batch.positions, batch.normals, batch.mu)
        margin[~col] = tm[~col]
        method[~col] = "triangle"
        todo = np.flatnonzero(col)
    if _screen_route(batch) and not exact_margin and todo.size:
        sm, st = _hard_screened(batch.positions[todo], batch.normals[todo], batch.mu[todo], tol=marginal_tol)
        dec = st > 0
        margin[todo[dec]] = sm[dec]
        method[todo[dec]] = "screen"
        todo = todo[~dec]
    if _socp_route(batch) and todo.size:
        sub = batch.subset(todo)
        s_hat, gap, ok = _socp_margin(sub)
        decided = ok & ((np.abs(s_hat) <= marginal_tol) | (s_hat > marginal_tol) | (s_hat + gap < -marginal_tol))
        idx = todo[decided]
        margin[idx] = s_hat[decided]
        method[idx] = "socp"
        todo = todo[~decided]
    if todo.size:
        from .closure import force_closure

        for j, k in enumerate(todo):
            res = force_closure(batch.grasp(int(k)), marginal_tol=marginal_tol, seed=seed)
            scale = res.tolerance / marginal_tol
            margin[k] = -res.zeta_star / scale
            cert_fc[k], cert_marginal[k] = res.force_closure, res.marginal
            if progress is not None:
                progress(j + 1, int(todo.size))
    fast = method != "certified"
    marginal = np.where(fast, np.abs(margin) <= marginal_tol, cert_marginal)
    fc = np.where(fast, margin > marginal_tol, cert_fc) & ~marginal
    return BatchClosureResult(fc, margin, marginal, method.astype(str), marginal_tol)
