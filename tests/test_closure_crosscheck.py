"""Independent cross-check of the force-closure verdict of graspkit.closure.

graspkit.closure searches motion space (paper 003, Theorem 3: force closure iff
zeta* = max_{|u|=1} min_i zeta_i(G_i^T u) < 0).  graspkit.testing decides the same question in
contact-force space (Murray-Li-Sastry: G of full row rank and a strictly internal force), by a
second-order-cone program whose value s* (a fraction of the total normal force) is a signed margin.
By the conic alternative theorem the two are linked exactly:

* full rank, s* > 0            <=>  zeta* < 0    (force closure)
* s* < 0                       <=>  zeta* > 0    (a motion strictly consistent at every contact)
* s* = 0, or rank deficient with s* > 0  =>  zeta* = 0 exactly.

The suite: >= 2000 seeded grasps of 2 to 7 contacts, spatial (all four models) and planar
(frictionless / hard), generic ones plus marginal constructions whose answer is known in closed form
(antipodal pairs, exact friction-cone boundaries, coplanar and collinear contacts, 6 and 7 frictionless
contacts, rank-deficient grasp matrices).

Marginal: a grasp whose |s*| <= MARGIN_TOL (with full rank) has no decidable verdict at that tolerance;
it is excluded from the disagreement count, counted, and checked separately (zeta* must be ~0 there).
"""

from __future__ import annotations

import functools
import os
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import multiprocessing

import numpy as np
import pytest

from graspkit.contacts import zeta as lib_zeta
from graspkit.grasp import Grasp
from graspkit.testing import (
    assert_closure_result_consistent,
    assert_same_verdict,
    brute_force_zeta_star,
    motion_margin,
    polytope_zeta_star_bounds,
    random_grasp,
    random_rotation,
    reference_force_closure,
    reference_zeta_star_nonneg,
)

MARGIN_TOL = 1e-6  # |s*| (fraction of the total normal force) at or below this: marginal
MIN_GRASPS = 2000


def _closure():
    try:
        from graspkit import closure
    except ModuleNotFoundError as exc:  # only a missing module skips; a broken one fails
        if exc.name == "graspkit.closure":
            pytest.skip("graspkit.closure is not written yet")
        raise
    return closure


# ---------------------------------------------------------------------------------------------
# Constructions
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Case:
    label: str
    grasp: Grasp
    kappa: float = 1.0
    expect_fc: bool | None = None  # known verdict (None: not known in closed form)
    exact_zero: bool = False  # zeta* = 0 exactly, by construction


def _unit(v):
    return np.asarray(v, float) / np.linalg.norm(v)


def _rodrigues(axis, angle):
    k = _unit(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def _perp(a, rng):
    v = np.cross(a, rng.standard_normal(3))
    return _unit(v)


def _rot2(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


def two_hard_3d(rng, mode):
    """Two hard fingers at p1 = c - h a, p2 = c + h a; normals tilted from +-a by alpha_1, alpha_2.

    Rank 5 always (nothing resists the rotation about the line), so never force-closure.  An internal
    force must lie along the line: when both tilts are < atan(mu) zeta* = 0 exactly; on the cone
    boundary zeta* = 0 too (s* = 0); beyond it zeta* > 0.
    """
    a, c, h = _unit(rng.standard_normal(3)), rng.uniform(-1, 1, 3), rng.uniform(0.3, 2.0)
    mu = rng.uniform(0.2, 1.0)
    beta = np.arctan(mu)
    if mode == "inside":
        al = beta * rng.uniform(0.0, 0.9, 2)
    elif mode == "boundary":
        al = np.array([beta, beta * (1.0 if rng.random() < 0.5 else rng.uniform(0, 0.9))])
    else:
        al = np.array([beta * rng.uniform(1.1, 2.0), beta * rng.uniform(0, 1.5)])
    n1 = _rodrigues(_perp(a, rng), al[0]) @ a
    n2 = _rodrigues(_perp(a, rng), al[1]) @ -a
    g = Grasp.from_arrays([c - h * a, c + h * a], [n1, n2], "hard", mu=mu)
    return Case(f"two_hard_3d/{mode}", g, expect_fc=False, exact_zero=mode in ("inside", "boundary"))


def two_hard_2d(rng, mode, delta=0.0):
    """Two planar hard fingers: force closure iff the segment is strictly inside both friction cones
    (Nguyen).  ``boundary``: exactly on one cone's edge (zeta* = 0, s* = 0); ``near_in``/``near_out``:
    ``delta`` radians inside/outside."""
    th = rng.uniform(0, 2 * np.pi)
    a = np.array([np.cos(th), np.sin(th)])
    c, h = rng.uniform(-1, 1, 2), rng.uniform(0.3, 2.0)
    mu = rng.uniform(0.2, 1.0)
    beta = np.arctan(mu)
    signs = rng.choice([-1.0, 1.0], 2)
    if mode == "inside":
        al = beta * rng.uniform(0, 0.9, 2)
        fc = True
    elif mode == "boundary":
        al = np.array([beta, beta * (1.0 if rng.random() < 0.5 else rng.uniform(0, 0.9))])
        fc = None
    elif mode == "near_in":
        al = np.array([beta - delta, beta * rng.uniform(0, 0.9)])
        fc = True
    elif mode == "near_out":
        al = np.array([beta + delta, beta * rng.uniform(0, 0.9)])
        fc = False
    else:
        al = np.array([beta * rng.uniform(1.1, 2.0), beta * rng.uniform(0, 1.5)])
        fc = False
    if rng.random() < 0.5:
        al = al[::-1]
    n1 = _rot2(signs[0] * al[0]) @ a
    n2 = _rot2(signs[1] * al[1]) @ -a
    g = Grasp.from_arrays([c - h * a, c + h * a], [n1, n2], "hard", mu=mu)
    return Case(f"two_hard_2d/{mode}{delta:g}" if delta else f"two_hard_2d/{mode}", g, expect_fc=fc,
                exact_zero=mode == "boundary")


def soft_pair(rng, tilted):
    """Two contacts, at least one soft, normals along (or within 0.9 atan(mu) of) the line joining
    them: the squeeze is a strictly internal force and the spin friction resists the rotation about the
    line, so the grasp is force-closure."""
    pairs = [("soft_linear", "soft_linear"), ("soft_elliptic", "soft_elliptic"), ("soft_linear", "soft_elliptic"),
             ("hard", "soft_elliptic"), ("soft_linear", "hard")]
    models = list(pairs[int(rng.integers(len(pairs)))])
    a, c, h = _unit(rng.standard_normal(3)), rng.uniform(-1, 1, 3), rng.uniform(0.3, 2.0)
    mu = rng.uniform(0.2, 1.0, 2)
    spin = rng.uniform(0.02, 0.4, 2) * h
    al = np.arctan(mu.min()) * rng.uniform(0, 0.9, 2) if tilted else np.zeros(2)
    n1 = _rodrigues(_perp(a, rng), al[0]) @ a
    n2 = _rodrigues(_perp(a, rng), al[1]) @ -a
    g = Grasp.from_arrays([c - h * a, c + h * a], [n1, n2], models, mu=list(mu), mu_spin=list(spin))
    return Case(f"soft_pair/{'tilted' if tilted else 'antipodal'}", g, expect_fc=True)


def _rigid(rng, pos, nrm):
    R = random_rotation(rng, 3)
    p = rng.uniform(-1, 1, 3)
    return pos @ R.T + p, nrm @ R.T


def coplanar(rng, model, normals_in_plane=True):
    """3-6 contacts on an ellipse in a plane.  With in-plane normals, frictionless contacts cannot
    resist the out-of-plane translation (rank <= 3): never force-closure."""
    m = int(rng.integers(3, 7))
    ax = rng.uniform(0.5, 2.0, 2)
    t = rng.uniform(0, 2 * np.pi, m)
    s = np.column_stack([np.cos(t), np.sin(t)])
    pos = np.column_stack([ax * s, np.zeros(m)])
    if normals_in_plane:
        n2 = -(s / ax)
        nrm = np.column_stack([n2 / np.linalg.norm(n2, axis=1, keepdims=True), np.zeros(m)])
    else:
        nrm = np.column_stack([-(s / ax), rng.standard_normal(m) * 0.5])
        nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    pos, nrm = _rigid(rng, pos, nrm)
    models = model if model != "mixed" else list(rng.choice(["hard", "soft_linear", "soft_elliptic", "frictionless"], m))
    g = Grasp.from_arrays(pos, nrm, models, mu=list(rng.uniform(0.2, 1.0, m)), mu_spin=list(rng.uniform(0.02, 0.4, m)))
    fc = False if (model == "frictionless" and normals_in_plane) else None
    return Case(f"coplanar/{model}{'' if normals_in_plane else '/tilted'}", g, expect_fc=fc)


def collinear_hard(rng):
    """3-4 hard contacts on one line: nothing resists the rotation about it (rank <= 5)."""
    m = int(rng.integers(3, 5))
    a, c = _unit(rng.standard_normal(3)), rng.uniform(-1, 1, 3)
    ts = np.sort(rng.uniform(-2, 2, m))
    pos = c + ts[:, None] * a
    mu = rng.uniform(0.2, 1.0)
    nrm = [_rodrigues(_perp(a, rng), 0.5 * np.arctan(mu) * rng.random()) @ a]
    nrm += [_unit(rng.standard_normal(3)) for _ in range(m - 2)]
    nrm += [_rodrigues(_perp(a, rng), 0.5 * np.arctan(mu) * rng.random()) @ -a]
    return Case("collinear_hard", Grasp.from_arrays(pos, np.array(nrm), "hard", mu=mu), expect_fc=False)


def sphere_frictionless(rng, dim):
    """Frictionless contacts with exact radial normals on a sphere/circle: all normal lines meet at
    the centre, so no torque about it can be resisted (rank 3 spatial, 2 planar)."""
    m = int(rng.integers(4, 8)) if dim == 3 else int(rng.integers(3, 7))
    s = rng.standard_normal((m, dim))
    s /= np.linalg.norm(s, axis=1, keepdims=True)
    c, r = rng.uniform(-1, 1, dim), rng.uniform(0.5, 2.0)
    return Case(f"sphere_frictionless/{dim}d", Grasp.from_arrays(c + r * s, -s, "frictionless"), expect_fc=False)


def axis_pairs_frictionless(rng, extra):
    """Three antipodal frictionless pairs on a box, each pair on one line parallel to an axis: rank 3
    and a strictly positive squeeze of every pair, so zeta* = 0 exactly; with ``extra`` random
    frictionless contacts added the rank is still < 6 (never force-closure)."""
    half = rng.uniform(0.3, 2.0, 3)
    pos, nrm = [], []
    for k in range(3):
        off = rng.uniform(-half, half)
        for sign in (1.0, -1.0):
            p = off.copy()
            p[k] = sign * half[k]
            n = np.zeros(3)
            n[k] = -sign
            pos.append(p)
            nrm.append(n)
    for _ in range(extra):
        k = int(rng.integers(3))
        sign = rng.choice([-1.0, 1.0])
        p = rng.uniform(-half, half)
        p[k] = sign * half[k]
        n = np.zeros(3)
        n[k] = -sign
        pos.append(p)
        nrm.append(n)
    pos, nrm = _rigid(rng, np.array(pos), np.array(nrm))
    return Case(f"axis_pairs_frictionless/+{extra}", Grasp.from_arrays(pos, nrm, "frictionless"),
                expect_fc=False, exact_zero=extra == 0)


def generic(rng, dim, family, m=None, models=None, kind=None):
    g = random_grasp(rng, m, dim=dim, models=models, kind=kind)
    kappa = 1.0 if rng.random() < 0.7 else float(rng.uniform(1.0, 3.0))
    fc = None
    if models == "frictionless" and ((dim == 3 and len(g) <= 6) or (dim == 2 and len(g) <= 3)):
        fc = False  # Mishra-Schwartz-Sharir / Lakshminarayana: 7 (spatial) or 4 (planar) are needed
    return Case(family, g, kappa, expect_fc=fc)


@functools.lru_cache(maxsize=None)
def suite() -> tuple[Case, ...]:
    cases: list[Case] = []

    def family(seed, n, make):
        rng = np.random.default_rng(seed)
        for _ in range(n):
            cases.append(make(rng))

    family(101, 850, lambda r: generic(r, 3, "generic_3d"))
    family(102, 430, lambda r: generic(r, 2, "generic_2d"))
    family(103, 60, lambda r: generic(r, 3, "frictionless6_3d", 6, "frictionless", ("box", "ellipsoid")[int(r.integers(2))]))
    family(104, 110, lambda r: generic(r, 3, "frictionless7_3d", 7, "frictionless", "box"))
    family(105, 30, lambda r: generic(r, 2, "frictionless3_2d", 3, "frictionless"))
    family(106, 60, lambda r: generic(r, 2, "frictionless4_2d", 4, "frictionless", ("box", "ellipsoid")[int(r.integers(2))]))
    for j, mode in enumerate(["inside", "boundary", "outside"]):
        family(110 + j, (40, 25, 30)[j], lambda r, mode=mode: two_hard_3d(r, mode))
    for j, mode in enumerate(["inside", "boundary", "outside"]):
        family(120 + j, (40, 40, 30)[j], lambda r, mode=mode: two_hard_2d(r, mode))
    for j, delta in enumerate([1e-2, 1e-3, 1e-4]):
        family(130 + j, 20, lambda r, d=delta: two_hard_2d(r, "near_in", d))
        family(140 + j, 20, lambda r, d=delta: two_hard_2d(r, "near_out", d))
    family(150, 40, lambda r: soft_pair(r, False))
    family(151, 40, lambda r: soft_pair(r, True))
    family(160, 30, lambda r: coplanar(r, "frictionless"))
    family(161, 40, lambda r: coplanar(r, "hard"))
    family(162, 30, lambda r: coplanar(r, "mixed", normals_in_plane=False))
    family(170, 30, collinear_hard)
    family(171, 25, lambda r: sphere_frictionless(r, 3))
    family(172, 20, lambda r: sphere_frictionless(r, 2))
    family(173, 20, lambda r: axis_pairs_frictionless(r, 0))
    family(174, 20, lambda r: axis_pairs_frictionless(r, 1))
    return tuple(cases)


# ---------------------------------------------------------------------------------------------
# Evaluation (cached; the lead's solver is run on up to 2 processes)
# ---------------------------------------------------------------------------------------------
@functools.lru_cache(maxsize=None)
def references():
    return tuple(reference_force_closure(c.grasp, c.kappa, margin_tol=MARGIN_TOL) for c in suite())


def _lead_chunk(bounds):
    closure = _closure()
    lo, hi = bounds
    cases = suite()
    return [closure.force_closure(cases[i].grasp, cases[i].kappa) for i in range(lo, hi)]


LEAD_SECONDS: list[float] = []
_BLAS_THREADS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


@functools.lru_cache(maxsize=None)
def lead_results():
    _closure()
    cases = suite()
    workers = int(os.environ.get("GRASPKIT_TEST_WORKERS", min(2, os.cpu_count() or 1)))
    t0 = time.perf_counter()
    if workers > 1:
        # spawned workers with single-threaded BLAS (set before they import numpy): forked workers
        # would inherit a multi-threaded BLAS and oversubscribe the cores
        edges = np.linspace(0, len(cases), 4 * workers + 1).astype(int)
        chunks = [(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:])]
        saved = {k: os.environ.get(k) for k in _BLAS_THREADS}
        os.environ.update({k: "1" for k in _BLAS_THREADS})
        try:
            ctx = multiprocessing.get_context("spawn")
            with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
                out = [r for part in pool.map(_lead_chunk, chunks) for r in part]
        finally:
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
    else:
        out = _lead_chunk((0, len(cases)))
    LEAD_SECONDS.append(time.perf_counter() - t0)
    return tuple(out)


def describe(i: int) -> str:
    """A reproducing snippet for case i (full-precision arrays)."""
    c = suite()[i]
    g = c.grasp
    arr = lambda a: np.array2string(np.asarray(a), separator=", ", precision=17, floatmode="unique", max_line_width=200)
    return (
        f"case {i} [{c.label}] kappa={c.kappa!r}\n"
        f"Grasp.from_arrays(\n    {arr(g.positions)},\n    {arr(g.normals)},\n"
        f"    {[k.model.value for k in g.contacts]!r},\n    mu={[k.mu for k in g.contacts]!r},\n"
        f"    mu_spin={[k.mu_spin for k in g.contacts]!r})"
    )


def scale_of(grasp: Grasp) -> float:
    return max(float(np.linalg.norm(b[:, 0])) for b in grasp.blocks())


# ---------------------------------------------------------------------------------------------
# The reference on its own (no closure needed)
# ---------------------------------------------------------------------------------------------
def test_suite_size_and_mix():
    cases = suite()
    refs = references()
    assert len(cases) >= MIN_GRASPS
    sizes = [len(c.grasp) for c in cases]
    assert min(sizes) == 2 and max(sizes) == 7
    models3 = {k.model.value for c in cases if c.grasp.dim == 3 for k in c.grasp.contacts}
    models2 = {k.model.value for c in cases if c.grasp.dim == 2 for k in c.grasp.contacts}
    assert models3 == {"frictionless", "hard", "soft_linear", "soft_elliptic"}
    assert models2 == {"frictionless", "hard"}
    n2 = sum(c.grasp.dim == 2 for c in cases)
    assert 0.2 < n2 / len(cases) < 0.5
    fc = np.mean([r.force_closure for r in refs])
    assert 0.2 < fc < 0.8, fc  # both verdicts well represented
    assert sum(r.rank < r.wrench_dim for r in refs) >= 150  # rank-deficient grasps well represented
    assert sum(c.kappa > 1 for c in cases) >= 300


def test_reference_matches_closed_form_constructions():
    bad = []
    for i, (c, r) in enumerate(zip(suite(), references())):
        if c.expect_fc is not None and (r.force_closure != c.expect_fc or r.marginal):
            bad.append((i, c.label, r.to_dict()))
        if c.exact_zero and r.zeta_sign != 0:
            bad.append((i, c.label, r.to_dict()))
        if c.label == "two_hard_2d/boundary" and not (r.marginal and abs(r.margin) < 1e-8):
            bad.append((i, c.label, r.to_dict()))
    assert not bad, bad[:5]


def test_reference_sign_matches_exact_convex_zeta():
    # s* < 0 <=> zeta* > 0, and then max_{|u|<=1} min zeta_i = zeta* > 0; s* > 0 => that max is 0.
    bad = []
    for i, (c, r) in enumerate(zip(suite(), references())):
        v, u = reference_zeta_star_nonneg(c.grasp, c.kappa)
        tol = 1e-7 * scale_of(c.grasp)
        if (r.zeta_sign == 1 and not v > tol) or (r.zeta_sign == -1 and v > tol) or (
            r.zeta_sign == 0 and not r.marginal and v > tol
        ):
            bad.append((i, c.label, r.zeta_sign, r.margin, v))
    assert not bad, bad[:5]


def test_reference_margin_meaning_on_a_hand_case():
    # Two planar fingers squeezing along x, mu = 0.5: f_n = 1/2 each, f_t = 0, so s* = 1/2 exactly.
    # Tilting finger 1's normal by alpha: the only internal force is still the squeeze along x,
    # lambda (1, 0), so f_n1 = lambda cos(alpha), |f_t1| = lambda sin(alpha), f_n2 = lambda, with
    # lambda = 1 / (1 + cos(alpha)) from sum f_n = 1, and s* = min(f_n1 - |f_t1|/mu, f_n2)
    # = lambda (cos(alpha) - sin(alpha)/mu): zero exactly at tan(alpha) = mu, negative beyond.
    g = Grasp.from_arrays([[-1.0, 0.0], [1.0, 0.0]], [[1.0, 0.0], [-1.0, 0.0]], "hard", mu=0.5)
    r = reference_force_closure(g)
    assert r.force_closure and r.rank == 3 and r.margin == pytest.approx(0.5, abs=1e-8)
    margins = []
    for alpha in (0.2, 0.4, np.arctan(0.5), 0.5):
        n1 = [np.cos(alpha), np.sin(alpha)]
        gt = Grasp.from_arrays([[-1.0, 0.0], [1.0, 0.0]], [n1, [-1.0, 0.0]], "hard", mu=0.5)
        margins.append(reference_force_closure(gt).margin)
    expect = [(np.cos(a) - np.sin(a) / 0.5) / (np.cos(a) + 1.0) for a in (0.2, 0.4, np.arctan(0.5), 0.5)]
    assert np.allclose(margins, expect, atol=1e-8)
    assert abs(margins[2]) < 1e-9 and margins[3] < 0


def test_library_grasp_matrix_matches_eqs_3_to_5():
    # Frame-free comparison: the normal column exactly, and G_i G_i^T (invariant under the choice
    # of o, t) against blocks built here from eqs. (3)-(5).
    rng = np.random.default_rng(7)
    for i in range(60):
        g = random_grasp(rng, dim=3 if i % 3 else 2)
        for c, B in zip(g.contacts, g.blocks()):
            r, n = c.position, c.normal
            if g.dim == 3:
                P = np.eye(3) - np.outer(n, n)
                X = np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
                col = np.r_[n, X @ n]
                tang = np.vstack([P, X @ P])  # columns span the [o; r x o], [r x t] block
                GG = {"frictionless": np.outer(col, col), "hard": np.outer(col, col) + tang @ np.vstack([P, X @ P]).T}
                GG["soft_linear"] = GG["soft_elliptic"] = GG["hard"] + np.outer(np.r_[0, 0, 0, n], np.r_[0, 0, 0, n])
            else:
                t = np.array([-n[1], n[0]])
                col = np.r_[n, r[0] * n[1] - r[1] * n[0]]
                tc = np.r_[t, r[0] * t[1] - r[1] * t[0]]
                GG = {"frictionless": np.outer(col, col), "hard": np.outer(col, col) + np.outer(tc, tc)}
            assert np.allclose(B[:, 0], col, atol=1e-12)
            assert np.allclose(B @ B.T, GG[c.model.value], atol=1e-12)


# ---------------------------------------------------------------------------------------------
# The lead's force_closure against the reference
# ---------------------------------------------------------------------------------------------
def test_verdicts_agree_outside_the_marginal_band():
    results = lead_results()
    refs = references()
    disagreements, lead_marginal = [], []
    for i, (res, ref) in enumerate(zip(results, refs)):
        try:
            assert_same_verdict(res, ref, MARGIN_TOL, allow_marginal=True)
        except AssertionError as exc:
            disagreements.append(f"{exc}\n{describe(i)}")
        decisive = not ref.marginal and not (ref.rank < ref.wrench_dim and ref.margin > MARGIN_TOL)
        if decisive and res.marginal:
            lead_marginal.append(i)
    assert not disagreements, f"{len(disagreements)} disagreements; first:\n" + "\n\n".join(disagreements[:3])
    # the lead may call a grasp marginal that the reference decides (its tolerance is its own), but
    # only rarely, and only where zeta* is tiny
    assert len(lead_marginal) <= 0.01 * len(results), [describe(i) for i in lead_marginal[:3]]
    for i in lead_marginal:
        assert abs(results[i].zeta_star) < 1e-6 * scale_of(suite()[i].grasp), describe(i)


def test_marginal_grasps_are_few_and_have_zero_zeta_star():
    results, refs, cases = lead_results(), references(), suite()
    marginal = [i for i, r in enumerate(refs) if r.marginal]
    # Marginal grasps come from the exact-boundary constructions, and from random grasps where
    # s* = 0 exactly too: e.g. on a box, a single contact on a face with nothing on the opposite
    # face must carry zero force in every internal force while the others squeeze.
    assert 40 <= len(marginal) <= 0.05 * len(cases), len(marginal)
    generic_marginal = [i for i in marginal if not cases[i].label.endswith("boundary")]
    assert len(generic_marginal) <= 0.01 * len(cases), [describe(i) for i in generic_marginal[:3]]
    for i in marginal:
        res, scale = results[i], scale_of(cases[i].grasp)
        # s* ~ 0 means the origin is on the boundary of the wrench set: zeta* ~ 0, and the lead's
        # result must not certify force closure there
        assert abs(res.zeta_star) < 1e-5 * scale, (res.zeta_star, describe(i))
        assert not (res.force_closure and not res.marginal and res.bracket[1] < -1e-5 * scale), describe(i)


def test_exact_zero_constructions():
    # zeta* = 0 exactly: two hard fingers in 3-D (rank 5) with the line inside / on the cones, three
    # antipodal frictionless pairs (rank 3), two planar fingers on a cone boundary.  The lead's value
    # must be 0 to rounding and its verdict not force closure; a certified bracket must contain 0.
    results, cases = lead_results(), suite()
    n = 0
    for i, c in enumerate(cases):
        if not c.exact_zero:
            continue
        n += 1
        res, scale = results[i], scale_of(c.grasp)
        assert abs(res.zeta_star) <= 1e-9 * scale, (res.zeta_star, describe(i))
        assert not res.force_closure, describe(i)
        lo, hi = res.bracket
        assert lo <= 1e-9 * scale and hi >= -1e-9 * scale, (res.bracket, describe(i))
    assert n >= 100


def test_rank_deficient_grasps():
    # rank(G) < wrench_dim: never force closure; a strictly internal force (s* > 0) forces zeta* = 0
    # (the consistent motions are exactly null(G^T)); s* < 0 forces zeta* > 0.
    results, refs, cases = lead_results(), references(), suite()
    n = 0
    for i, (res, ref) in enumerate(zip(results, refs)):
        if ref.rank == ref.wrench_dim or ref.marginal:
            continue
        n += 1
        scale = scale_of(cases[i].grasp)
        assert not res.force_closure, describe(i)
        assert res.rank == ref.rank, (res.rank, ref.rank, describe(i))
        if ref.margin > MARGIN_TOL:
            assert abs(res.zeta_star) <= 1e-9 * scale, (res.zeta_star, describe(i))
        elif ref.margin < -MARGIN_TOL:
            assert res.zeta_star > 0, (res.zeta_star, describe(i))
    assert n >= 150


def test_results_are_internally_consistent():
    # zeta_star is attained by motion (unit norm), recomputed two ways: with the library's blocks and
    # graspkit.contacts.zeta (frames: columns of contact.frame()), and with graspkit.testing's own
    # grasp matrix and frames; zeta_star lies in bracket.
    results, cases = lead_results(), suite()
    bad = []
    for i, (res, c) in enumerate(zip(results, cases)):
        g = c.grasp.reduced(c.kappa)
        u = np.asarray(res.motion)
        scale = 1.0 + scale_of(g)
        lib = min(float(lib_zeta(k.model, B.T @ u, k.mu, k.mu_spin)) for k, B in zip(g.contacts, g.blocks()))
        own = float(motion_margin(c.grasp, u, c.kappa))
        ok = (
            u.shape == (c.grasp.wrench_dim,)
            and abs(np.linalg.norm(u) - 1.0) <= 1e-9
            and abs(lib - res.zeta_star) <= 1e-9 * scale
            and abs(own - res.zeta_star) <= 1e-9 * scale
            and res.bracket[0] <= res.zeta_star <= res.bracket[1]
        )
        try:
            assert_closure_result_consistent(res, c.grasp, c.kappa, atol=1e-9)
        except AssertionError as exc:
            ok = False
            lib = f"{lib} ({exc})"
        if not ok:
            bad.append(f"zeta_star={res.zeta_star!r} lib={lib!r} own={own!r} |u|={np.linalg.norm(u)!r} "
                       f"bracket={res.bracket!r}\n{describe(i)}")
    assert not bad, f"{len(bad)} inconsistent; first:\n" + "\n\n".join(bad[:3])


def test_positive_zeta_star_equals_exact_convex_value():
    # When zeta* > 0 it is the optimum of a convex SOCP over the unit ball (graspkit.testing); the
    # lead's value must match it.  When that optimum is 0, zeta* <= 0.
    results, cases = lead_results(), suite()
    bad = []
    for i, (res, c) in enumerate(zip(results, cases)):
        v, _ = reference_zeta_star_nonneg(c.grasp, c.kappa)
        tol = 1e-7 * (1.0 + scale_of(c.grasp))
        if v > tol and abs(res.zeta_star - v) > tol:
            bad.append((i, v, res.zeta_star))
        if v <= 1e-12 and res.zeta_star > tol:
            bad.append((i, v, res.zeta_star))
    assert not bad, [(b, describe(b[0])) for b in bad[:3]]


def _subset(pred, n, seed):
    idx = [i for i, c in enumerate(suite()) if pred(c)]
    rng = np.random.default_rng(seed)
    return sorted(rng.choice(idx, size=min(n, len(idx)), replace=False).tolist())


def test_brute_force_lower_bound():
    # Dense random sampling + Nelder-Mead never beats the lead's global maximum.
    results, cases = lead_results(), suite()
    idx = _subset(lambda c: True, 50, 11)
    for i in idx:
        c = cases[i]
        lb, u = brute_force_zeta_star(c.grasp, c.kappa, n=4000, seed=i, refine=2)
        assert np.linalg.norm(u) == pytest.approx(1.0, abs=1e-12)
        assert lb <= results[i].zeta_star + 1e-9, (lb, results[i].zeta_star, describe(i))
        assert lb <= results[i].bracket[1] + 1e-9, (lb, results[i].bracket, describe(i))


def test_zeta_star_within_polytope_bracket():
    # Inscribed / circumscribed polyhedral friction cones bracket zeta* for either sign (convex hulls
    # computed here with qhull, independently of the lead's); exact for planar and frictionless grasps.
    results, cases = lead_results(), suite()
    exact = _subset(lambda c: c.grasp.dim == 2 or all(k.model.value == "frictionless" for k in c.grasp.contacts), 120, 12)
    spatial = _subset(lambda c: c.grasp.dim == 3 and len(c.grasp) <= 5 and any(k.model.value != "frictionless" for k in c.grasp.contacts), 50, 13)
    for i in exact + spatial:
        c, res = cases[i], results[i]
        lo, hi = polytope_zeta_star_bounds(c.grasp, c.kappa, k=16, sphere_points=32)
        tol = 1e-8 * (1.0 + scale_of(c.grasp))
        assert lo - tol <= res.zeta_star <= hi + tol, (lo, res.zeta_star, hi, describe(i))
        assert res.bracket[0] <= hi + tol and lo - tol <= res.bracket[1], (lo, hi, res.bracket, describe(i))
        if i in exact:
            assert hi - lo <= tol
            assert res.zeta_star == pytest.approx(0.5 * (lo + hi), abs=tol), describe(i)


# ---------------------------------------------------------------------------------------------
# Two reproducing cases from the suite, spelled out (fast to iterate on)
# ---------------------------------------------------------------------------------------------
def test_regression_planar_origin_outside_exact_polytope():
    # Suite case 974 (generic_2d).  Planar, so K (unit-normal-force wrench set) is a polytope, and
    # the origin lies outside it: zeta* = dist(0, K) > 0.  Three independent computations agree on
    # zeta* = 1.6965154364 (convex SOCP over the unit ball, exact polytope bracket, and a sampled unit
    # motion that attains it); the value at the facet of least offset is only a lower bound.
    closure = _closure()
    g = Grasp.from_arrays(
        [[-0.653468804578824, 2.4374530635116898], [-0.3908467132116431, 2.2597516488620757],
         [-1.5207695717994771, -0.43876847170852296]],
        [[0.9170581445246615, 0.39875350727107733], [0.9264243163450656, 0.37648105674067833],
         [0.24068191511683662, 0.9706040468366551]],
        ["frictionless", "hard", "frictionless"],
        mu=[0.0, 0.5041507441963237, 0.0],
    )
    v, u = reference_zeta_star_nonneg(g)
    lo, hi = polytope_zeta_star_bounds(g)
    lb, ub = brute_force_zeta_star(g, n=2000, seed=0)
    assert v == pytest.approx(1.6965154364, abs=1e-8)
    assert lo == pytest.approx(v, abs=1e-8) and hi == pytest.approx(v, abs=1e-8)
    assert lb == pytest.approx(v, abs=1e-8)
    res = closure.force_closure(g)
    assert not res.force_closure and not res.marginal
    assert res.zeta_star == pytest.approx(v, abs=1e-8), (res.zeta_star, res.bracket, res.method)
    assert res.bracket[0] <= v + 1e-9 and v - 1e-9 <= res.bracket[1], res.bracket


def test_regression_force_closure_not_called_marginal():
    # Suite case 613 (generic_3d, box faces, kappa = 1.683).  Force closure with a comfortable
    # margin: the reference's strictly internal force keeps every contact 8.5 % of the total normal
    # force inside its cone, and polyhedral bounds give -0.1489 <= zeta* <= -0.1457.
    closure = _closure()
    g = Grasp.from_arrays(
        [[1.163981426887322, 1.6754595890285935, -0.5693198355921267],
         [0.9332365809962078, 1.2072884596187978, 0.10413306555965018],
         [0.4995868291273459, -1.0030550071024273, -0.6274397030895502],
         [0.6006770880182172, 0.17549129184973244, 0.10413306555965018],
         [0.3107272711092707, 1.7676073833752732, -0.31003400673392045],
         [0.6534270244044194, -0.041177332413895984, -0.7879900174720853]],
        [[-1, 0, 0], [0, 0, -1], [0, 1, 0], [0, 0, -1], [1, 0, 0], [0, 0, 1]],
        ["soft_linear", "soft_elliptic", "hard", "hard", "hard", "soft_elliptic"],
        mu=[0.6455655848695895, 0.24264365509105973, 0.6317714223000388, 0.9795873519029931,
            0.8644180572329387, 0.434670593693098],
        mu_spin=[0.6094275546611871, 0.5483973177384268, 0.0, 0.0, 0.0, 0.5318903320742051],
    )
    kappa = 1.6832024920447992
    ref = reference_force_closure(g, kappa)
    assert ref.force_closure and not ref.marginal and ref.margin == pytest.approx(0.0847397, abs=1e-6)
    lo, hi = polytope_zeta_star_bounds(g, kappa, k=32, sphere_points=80)
    assert -0.1489 < lo < hi < -0.1457
    res = closure.force_closure(g, kappa)
    assert lo - 1e-9 <= res.zeta_star <= hi + 1e-9
    assert res.force_closure and not res.marginal, (res.zeta_star, res.bracket, res.method)
    assert res.bracket[1] < 0
