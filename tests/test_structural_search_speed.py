"""The fast paths of the structural rho^s search equal their reference forms (no timing here; see
bench/bench_structural_search.py): the neighbour minima by partition vs a full argsort, a subset of a batched
barrier solve vs the whole batch, the line searches with several trials per call, ``fun(0)`` given and
later trials on a subset vs one trial per call, the contact sums in numpy's order, the phase-2 Hessian blocks
by zeroing vs recomputed, and the batched barrier value vs one problem at a time."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import graspkit._rho_s_bound as bd
import graspkit._rho_s_structural as st
from graspkit import robustness
from graspkit.spec import load_grasp_file
from graspkit.testing import seeded_planar_face_grasp

WEDGE = Path(__file__).resolve().parents[1] / "examples" / "wedge.yaml"


def _data(P):
    return st.structural_data(P.r0, P.n, P.o, P.t, P.code, P.mu, P.mu_s)


@pytest.fixture(scope="module")
def wedge():
    gf = load_grasp_file(str(WEDGE))
    grasp, regs = robustness._resolve(gf, None)
    P = robustness._problem(grasp, regs, 1.0)
    D = _data(P)
    return D, 1.05 * robustness.rho_upper(P.regions) / D.L


def _screened(D, cap, samples):
    """The sample directions the search solves (lattice and circles, both screens)."""
    P = np.vstack([st.fibonacci_sphere(samples), st.normal_circles(D, 48)])
    P = P[st.relaxed_lower_bound(D, P) <= cap * (1 + 1e-9)]
    return P[st.friction_lower_bound(D, P, relax=3 * D.nu * st.TAU_STALL) <= cap * (1 + 1e-9)]


def test_neighbour_minima_partition_equals_sort(wedge):
    D, cap = wedge
    rng = np.random.default_rng(5)
    for samples in (300, 1000):
        P = np.vstack([st.fibonacci_sphere(samples), st.normal_circles(D, 48)])
        for frac in (0.0, 0.5, 0.9, 1.0):
            v = rng.random(len(P))
            v[rng.random(len(P)) < frac] = np.inf
            for k in (1, 8, 20):
                assert np.array_equal(st._neighbour_minima(P, v, k), st._neighbour_minima_sorted(P, v, k))
    P = np.vstack([st.fibonacci_sphere(12)])
    v = np.arange(12.0)
    assert np.array_equal(st._neighbour_minima(P, v, 30), st._neighbour_minima_sorted(P, v, 30))  # k >= N


def test_neighbour_minima_on_the_wedge_coarse_values(wedge):
    D, cap = wedge
    P = np.vstack([st.fibonacci_sphere(1000), st.normal_circles(D, 48)])
    P = P[st.relaxed_lower_bound(D, P) <= cap * (1 + 1e-9)]
    todo = st.friction_lower_bound(D, P, relax=3 * D.nu * st.TAU_STALL) <= cap * (1 + 1e-9)
    v = st._solve_where(D, P, todo, cap, tau_min=1e-4, tau0=0.01).v
    assert np.isfinite(v).sum() > 100
    assert np.array_equal(st._neighbour_minima(P, v, 8), st._neighbour_minima_sorted(P, v, 8))


@pytest.mark.parametrize("case", ["wedge", 17, 7])
def test_subset_of_a_batch_solves_as_in_the_batch(wedge, case):
    """Each problem of the batched barrier evolves on its own (its tau, phase and stopping), so a subset
    solved alone gives the same result as in the whole batch (the basis of the compaction and of the line
    searches on the problems still searching).  Bit for bit on the wedge; on seeded grasps 17 and 7 one
    problem of 148 and 180 differs by 1 ulp in ``x`` (and ``v`` on grasp 7), already so before this
    module's line searches on subsets: the BLAS products of the Newton step are not row by row identical
    for every batch size."""
    if case == "wedge":
        D, cap = wedge
    else:
        D = _seeded_data(case)
        cap = 1.05 * 10.0 / D.L
    P = _screened(D, cap, 300)
    full = st.solve_v(D, P, cap, tau_min=1e-4, tau0=0.01)
    sub = np.arange(0, len(P), 3)
    part = st.solve_v(D, P[sub], cap, tau_min=1e-4, tau0=0.01)
    same = np.ones(len(sub), dtype=bool)
    for name in ("v", "eps", "x", "tau", "relax", "converged"):
        a, b = getattr(part, name), getattr(full, name)[sub]
        same &= (a == b).reshape(len(sub), -1).all(1)
        assert np.allclose(a, b, rtol=1e-14, atol=1e-15), name
    assert same.all() if case == "wedge" else same.sum() >= len(sub) - 1


def _seeded_data(k):
    """StructuralData of seeded grasp ``k`` at kappa 1 (as rho_s builds it)."""
    seen = {}
    orig = st.search

    def grab(D, cap, **kw):
        seen["D"] = D
        return orig(D, cap, **kw)

    st.search = grab
    try:
        robustness.rho_s(seeded_planar_face_grasp(k), 1.0, upper=10, check=False, sphere_samples=20)
    finally:
        st.search = orig
    return seen["D"]


def test_backtrack_trials_equals_one_trial_per_call():
    rng = np.random.default_rng(2)
    N = 40
    c = rng.standard_normal((3, N))
    dec = np.abs(rng.standard_normal(N)) * 10

    def fun(al, idx=None):  # rows: (K, N) trial lengths; infeasible (inf) beyond a per-problem radius
        cc = c if idx is None else c[:, idx]
        out = cc[0] + al * cc[1] + al * al * cc[2] * 50
        return np.where(al < np.abs(cc[0]) + 0.01, out, np.inf)

    todo = rng.random(N) < 0.8
    ref = st._backtrack(lambda al: fun(al[None])[0], dec, todo)
    f0 = fun(np.zeros((1, N)))[0]
    for first, chunk in ((1, 1), (4, 4), (2, 7)):
        assert np.array_equal(st._backtrack_trials(fun, dec, todo, first=first, chunk=chunk), ref)
        for subset in (0.0, 0.5, 1.0):
            got = st._backtrack_trials(fun, dec, todo, first=first, chunk=chunk, f0=f0, subset=subset)
            assert np.array_equal(got, ref)


def test_contact_sums_in_numpy_order():
    rng = np.random.default_rng(3)
    for m in list(range(1, 41)) + [128, 130]:
        q = rng.standard_normal((3, m, 17)) * np.exp(8 * rng.standard_normal((3, m, 17)))
        assert np.array_equal(st._sum_contacts(q), np.ascontiguousarray(q.transpose(0, 2, 1)).sum(-1)), m


def test_phase2_hessian_blocks_by_zeroing(wedge):
    D, cap = wedge
    P = _screened(D, cap, 300)[:20]
    F = st._Fixed(D, P)
    F.gamma[:] = 1.0
    HB = list(st._hess_blocks(F, D))
    F.gamma[:] = 0.0
    ref = st._hess_blocks(F, D)
    for h, cols in zip(HB, st._THETA_COLS):
        if h is not None:
            for c_ in cols:
                h[:, :, c_] = 0.0
    for h, r in zip(HB, ref):
        assert (h is None) == (r is None)
        if h is not None:
            assert np.array_equal(h, r)  # equal values (a zero may differ in sign only)


def test_batched_barrier_value_equals_rows(wedge):
    D, cap = wedge
    P = _screened(D, cap, 300)[:9]
    rng = np.random.default_rng(4)
    # any (N, M) points, feasible or not, in the layout of the exact rows of _rho_s_bound
    A, b, cones, _, _ = bd._exact_rows(D, P, True, cap)
    z = rng.standard_normal((4, len(P), A.shape[2])) * 0.01
    z[..., 3] = 2.0 * rng.random((4, len(P))) - 0.2  # phase 1: theta raises every d_n (feasible when large)
    s = np.einsum("nmj,knj->knm", A, z) + b
    got = bd._barrier_value(s, cones)
    for k in range(len(s)):
        assert np.array_equal(got[k], bd._barrier_value(s[k], cones))
    assert np.isfinite(got).any() and not np.isfinite(got).all()


def test_search_results_unchanged_by_compaction_policy(wedge, monkeypatch):
    """The whole search with the line searches' subset evaluations disabled (every trial on every problem)
    gives the same bits."""
    D, cap = wedge
    fast = st.search(D, cap, samples=300)
    orig = st._backtrack_trials

    def plain(fun, dec, todo, first=4, chunk=4, halvings=60, f0=None, subset=0.0):
        return orig(fun, dec, todo, first=first, chunk=chunk, halvings=halvings)

    monkeypatch.setattr(st, "_backtrack_trials", plain)
    ref = st.search(D, cap, samples=300)
    assert fast.value == ref.value and np.array_equal(fast.phi, ref.phi)
    assert [c[1] for c in fast.candidates] == [c[1] for c in ref.candidates]
    assert fast.newton_iterations == ref.newton_iterations
