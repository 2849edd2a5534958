"""The fast paths of the force-closure test (graspkit.closure) give the answers of the plain ones.

Three shortcuts make ``force_closure`` faster without changing what it computes:

* the polish follows the barrier path with a predictor and loose intermediate centring
  (``graspkit._barrier.maximize_on_sphere(follow="predict")``); only the last stage is centred
  strictly, so it must end where the strictly centred path of every stage (``follow="strict"``, the
  reference) ends: the same local maximum, h to 1e-12 of the grasp's scale, the motion to 1e-8;
* among starts whose maxima tie (to ``closure.POLISH_TIE`` of the scale: the mirror maxima of a
  symmetric grasp) the first is kept, so that rounding does not pick the reported motion;
* a grasp with a fixed probe motion of h > tol (the origin outside K) goes to the convex relaxation
  before any hull: the result of the hull path, bit for bit;
* qhull runs with ``Q5`` added to scipy's defaults: the same facets bit for bit;
* Newton systems are solved by Cholesky where the eigen decomposition's shift is provably 0;
* the rank test reuses the grasp-matrix blocks of the margin terms, and h(u) is one matrix product:
  equal to ``grasp.grasp_matrix()`` bit for bit and to the per-term formula to rounding.

Every answer is also checked on its own: the bracket contains zeta* (the motion attains its lower
end, recomputed by graspkit.testing.motion_margin, and no polished random start beats its upper end).
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from graspkit import _barrier, closure
from graspkit._wrench_sets import wrench_terms, wrench_terms_and_blocks
from graspkit.closure import force_closure
from graspkit.grasp import Grasp
from graspkit.testing import motion_margin, random_grasp, seeded_planar_face_grasp

from conftest import pipe_grasp, wedge_grasp


@functools.lru_cache(maxsize=None)
def grasps() -> tuple[tuple[str, Grasp, float], ...]:
    """The paper's examples, seeded planar-face grasps and random grasps of mixed models, kappa 1 and 2."""
    out = [("wedge", wedge_grasp(), 1.0), ("pipe", pipe_grasp(), 1.0), ("wedge", wedge_grasp(), 2.0)]
    out += [(f"spf{k}", seeded_planar_face_grasp(k), 1.0 + (k % 2)) for k in range(24)]
    rng = np.random.default_rng(2024)
    for k in range(24):
        dim = 3 if k % 4 else 2
        out.append((f"random{k}", random_grasp(rng, dim=dim), 1.0 + (k % 3 == 0)))
    return tuple(out)


def polish_starts(grasp: Grasp, kappa: float, n_random: int, seed: int):
    """The starts force_closure polishes (facet directions of the inner polytope) and random ones."""
    terms = wrench_terms(grasp.reduced(kappa))
    starts = []
    orig = closure._polish

    def spy(tm, st, *rest):
        starts.extend(np.array(s) for s in st)
        return orig(tm, st, *rest)

    closure._polish = spy
    try:
        force_closure(grasp, kappa, random_starts=0)
    finally:
        closure._polish = orig
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(n_random, terms.c.shape[1]))
    starts += list(x / np.linalg.norm(x, axis=1, keepdims=True))
    return terms, starts


def test_predictor_path_ends_where_the_strict_path_ends():
    worst_h, worst_u, n = 0.0, 0.0, 0
    for k, (label, grasp, kappa) in enumerate(grasps()):
        terms, starts = polish_starts(grasp, kappa, 4, k)
        for u0 in starts:
            u_ref, h_ref = _barrier.maximize_on_sphere(terms, u0, follow="strict")
            u, h = _barrier.maximize_on_sphere(terms, u0, follow="predict")
            assert abs(h - h_ref) <= 1e-12 * terms.scale, (label, kappa, h, h_ref)
            assert np.abs(u - u_ref).max() <= 1e-8, (label, kappa, u, u_ref)
            assert np.linalg.norm(u) == pytest.approx(1.0, abs=1e-14)
            worst_h = max(worst_h, abs(h - h_ref) / terms.scale)
            worst_u = max(worst_u, float(np.abs(u - u_ref).max()))
            n += 1
    assert n >= 200


def test_predictor_path_is_a_local_maximum():
    # independent of the reference path: no small tangent move raises h(u) = min_i zeta_i(u) beyond rounding
    rng = np.random.default_rng(5)
    for label, grasp, kappa in grasps()[:20]:
        terms, starts = polish_starts(grasp, kappa, 1, 3)
        for u0 in starts:
            u, h = _barrier.maximize_on_sphere(terms, u0, follow="predict")
            D = rng.standard_normal((40, len(u)))
            D -= (D @ u)[:, None] * u
            D /= np.linalg.norm(D, axis=1, keepdims=True)
            for step in (1e-4, 1e-6):
                V = u + step * D
                V /= np.linalg.norm(V, axis=1, keepdims=True)
                assert float(terms.h(V).max()) <= h + 1e-12 * terms.scale, label


def test_ball_predictor_path_ends_where_the_strict_path_ends():
    # the convex relaxation (origin outside K): the same maximum value
    for label, grasp, kappa in grasps():
        terms = wrench_terms(grasp.reduced(kappa))
        _, v_ref = _barrier.maximize_in_ball(terms, follow="strict")
        _, v = _barrier.maximize_in_ball(terms, follow="predict")
        assert abs(v - v_ref) <= 1e-12 * terms.scale, (label, kappa, v, v_ref)


def test_tied_maxima_keep_the_first_start():
    # the pipe is symmetric under x -> -x: its two facet starts reach mirror maxima of equal value;
    # which one is reported must not hang on rounding (the first start's is kept)
    terms, starts = polish_starts(pipe_grasp(), 1.0, 0, 0)
    assert len(starts) == 2
    ends = [_barrier.maximize_on_sphere(terms, u0, follow="predict") for u0 in starts]
    mirror = np.array([-1, 1, 1, 1, -1, -1])
    assert np.abs(ends[0][0] * mirror - ends[1][0]).max() <= 1e-8  # mirror images
    assert abs(ends[0][1] - ends[1][1]) <= closure.POLISH_TIE * terms.scale
    for order in (starts, starts[::-1]):
        u, val = closure._polish(terms, order)
        first = _barrier.maximize_on_sphere(terms, order[0], follow="predict")[0]
        assert np.array_equal(u, first)
    assert np.array_equal(force_closure(pipe_grasp(), random_starts=0).motion, ends[0][0])  # the first facet's


def test_hull_options_give_scipys_default_facets():
    # closure._hull adds qhull's Q5 (no correction of outer planes) to scipy's defaults: the facet
    # equations must be those of a default ConvexHull, bit for bit, on the refinement rounds' inputs
    inputs = []
    orig = closure._hull

    def record(points):
        inputs.append(np.array(points))
        return orig(points)

    closure._hull = record
    try:
        for _, g, kappa in grasps():
            force_closure(g, kappa, random_starts=0)
    finally:
        closure._hull = orig
    compared = 0
    for p in inputs:
        try:
            ref = closure.ConvexHull(p)
        except closure.QhullError:
            continue
        got, joggled = orig(p)
        assert not joggled and np.array_equal(got.equations, ref.equations)
        compared += 1
    assert compared >= 40 and any(p.shape[1] == 3 for p in inputs)


def test_cholesky_step_is_the_eigen_step(monkeypatch):
    # _barrier._factor's fast path (Cholesky where the shift is provably 0) against the eigen
    # decomposition with its shift, on the Newton systems met while polishing
    systems = []
    orig = _barrier._factor

    def record(H, fast):
        systems.append(np.array(H))
        return orig(H, fast)

    monkeypatch.setattr(_barrier, "_factor", record)
    for label, grasp, kappa in grasps()[:12]:
        terms, starts = polish_starts(grasp, kappa, 1, 1)
        for u0 in starts:
            _barrier.maximize_on_sphere(terms, u0, follow="predict")
    rng = np.random.default_rng(11)
    fast = 0
    for H in systems:
        g = rng.standard_normal(len(H))
        step = _barrier._Step(None, None, None, *orig(H, True))
        ref = _barrier._Step(None, None, None, *orig(H, False))
        d, d_ref = step.solve(g), ref.solve(g)
        A = -0.5 * (H + H.T) + ref.shift * np.eye(len(H))
        # both solve the same system to rounding (backward error), so agree to rounding times its condition
        for x in (d, d_ref):
            assert np.linalg.norm(A @ x - g) <= 1e-12 * (np.linalg.norm(A, 2) * np.linalg.norm(x) + np.linalg.norm(g))
        cond = np.abs(ref.evals - ref.shift).max() / np.abs(ref.evals - ref.shift).min()
        assert np.linalg.norm(d - d_ref) <= 1e-13 * max(cond, 1e3) * np.linalg.norm(d_ref)
        fast += step.chol is not None
        if step.chol is not None:
            assert ref.shift == 0.0  # the eigen decomposition needs no shift there either
    assert len(systems) >= 500 and fast >= 0.8 * len(systems)


def test_outside_probe_gives_the_answer_without_it(monkeypatch):
    # force_closure asks the convex relaxation first when a fixed probe motion has h > tol: the result
    # must be the one the inner polytope path gives (bit for bit), and the probe must fire on some
    fired = []
    probe = closure._probe_directions

    def spy(w):
        fired.append(w)
        return probe(w)

    monkeypatch.setattr(closure, "_probe_directions", spy)
    rng = np.random.default_rng(31)
    cases = list(grasps()) + [(f"free{k}", random_grasp(rng, kind="free"), 1.0) for k in range(20)]
    fast, hulls = [], []
    orig_hull = closure._adapted_inner_polytope
    for _, g, kappa in cases:
        calls = []
        monkeypatch.setattr(closure, "_adapted_inner_polytope", lambda *a, **k: calls.append(1) or orig_hull(*a, **k))
        fast.append(force_closure(g, kappa, random_starts=0))
        hulls.append(len(calls))
    never = lambda w: np.zeros((1, w))  # noqa: E731  (h(0) = 0: never above the tolerance)
    monkeypatch.setattr(closure, "_probe_directions", never)
    monkeypatch.setattr(closure, "_adapted_inner_polytope", orig_hull)
    skipped = 0
    for (label, g, kappa), a, n_hulls in zip(cases, fast, hulls):
        b = force_closure(g, kappa, random_starts=0)
        assert a.to_dict() == b.to_dict(), label
        skipped += a.method == "convex" and n_hulls == 0
    assert fired and skipped >= 3


def test_bracket_contains_zeta_star():
    for k, (label, grasp, kappa) in enumerate(grasps()):
        res = force_closure(grasp, kappa, random_starts=0)
        lo, hi = res.bracket
        assert lo <= res.zeta_star <= hi, label
        scale = res.tolerance / 1e-9
        # the motion attains the value (margins recomputed from the grasp matrix by graspkit.testing)
        assert float(motion_margin(grasp, res.motion, kappa).min()) == pytest.approx(res.zeta_star, abs=1e-12 * scale)
        # no polished random start beats the certified upper end
        terms, starts = polish_starts(grasp, kappa, 4, 100 + k)
        for u0 in starts:
            assert _barrier.maximize_on_sphere(terms, u0, follow="strict")[1] <= hi + 1e-12 * scale, label


def test_grasp_matrix_and_margins_of_the_shared_terms():
    rng = np.random.default_rng(9)
    for label, grasp, kappa in grasps():
        terms, blocks = wrench_terms_and_blocks(grasp.reduced(kappa))
        assert np.array_equal(np.hstack(blocks), grasp.grasp_matrix()), label
        U = rng.standard_normal((50, terms.c.shape[1]))
        want = U @ terms.c.T - np.linalg.norm(np.einsum("nw,jwk->njk", U, terms.B), axis=-1)
        assert np.allclose(terms.term_margins(U), want, rtol=0, atol=1e-13 * terms.scale), label
        assert terms.term_margins(U[0]).shape == (len(terms.c),)
