"""The batched solves of the curved-region lanes of Algorithm 1 (graspkit.robustness._run_lanes) on
Example 2 of paper 003 (the L-shaped pipe): several fixed-contact barrier solves in one call
(graspkit._curved_margins.maximize_on_sphere_many) and several joint Newton solves in one call
(kkt_newton_many), each against the one-problem solver and an independent check of what it returns.
"""

from pathlib import Path

import numpy as np
import pytest

from graspkit import _curved_margins as cm
from graspkit import robustness as rb
from graspkit._barrier import maximize_on_sphere
from graspkit.spec import load_grasp_file

PIPE = Path(__file__).resolve().parent.parent / "examples" / "pipe.yaml"
# the pipe's symmetry x -> -x on u = [eps; phi] (eps polar, phi axial): zeta*(3)'s optimum and its mirror
# image have the same value, and which one Algorithm 1 returns is decided by rounding
MIRROR = np.array([-1, 1, 1, 1, -1, -1])


@pytest.fixture(scope="module")
def pipe():
    return load_grasp_file(PIPE)


def _problem(pipe, rho):
    grasp, regs = rb._resolve(pipe, None)
    return rb._problem(grasp, regs, 1.0, rho)


def _terms_at(P, X):
    """The fixed-contact margin terms at the worst positions X (m, 2) of a motion."""
    return rb.wrench_terms(rb._grasp_at(P, rb._positions(P, X), rb._normals(P, X)))


def _starts(P, rho, n, seed):
    U = rb._sphere_sample(n, np.random.default_rng(seed))
    G, X = rb._margins(P, U, rho)
    return U, [_terms_at(P, X[k]) for k in range(n)]


@pytest.mark.parametrize("rho,opts", [(3.0, {}), (3.0, {"tau_min": 1.5e-6}), (1.886, {}),
                                      (1.886, {"tau0": 1e-8})])
def test_barrier_many_is_the_one_problem_solver(pipe, rho, opts):
    """Six fixed-contact problems in one call: the motions of graspkit._barrier.maximize_on_sphere run
    one by one (to 1e-10; rounding differs, the batched sums are not the same arithmetic), and each a
    local maximum of h(u) = min_i zeta_i(u) on the sphere: no move of 1e-4 or 1e-6 along 40 random
    tangent directions raises h by more than rounding."""
    P = _problem(pipe, rho)
    U, terms = _starts(P, rho, 6, 1)
    got = cm.maximize_on_sphere_many(terms, U, **opts)
    one = np.array([maximize_on_sphere(tm, u, **opts)[0] for tm, u in zip(terms, U)])
    assert np.abs(got - one).max() <= 1e-10
    assert np.allclose(np.linalg.norm(got, axis=1), 1.0, atol=1e-14)
    if opts:
        return  # a solve stopped early or continued: compared with the one-problem solver only
    rng = np.random.default_rng(7)
    for tm, u in zip(terms, got):
        h0 = float(tm.h(u))
        D = rng.standard_normal((40, 6))
        D -= (D @ u)[:, None] * u  # tangent at u
        D /= np.linalg.norm(D, axis=1, keepdims=True)
        for step in (1e-4, 1e-6):
            V = u + step * D
            V /= np.linalg.norm(V, axis=1, keepdims=True)
            assert float(tm.h(V).max()) <= h0 + 1e-12 * tm.scale


def test_barrier_many_weights_per_problem(pipe):
    """tau0 and tau_min given per problem: each problem as when solved with its own weights."""
    P = _problem(pipe, 3.0)
    U, terms = _starts(P, 3.0, 3, 2)
    tau0, tau_min = [1e-2, 1e-8, 1e-2], [1.5e-6, 1e-13, 1e-13]
    got = cm.maximize_on_sphere_many(terms, U, tau0=tau0, tau_min=tau_min)
    for k in range(3):
        one = maximize_on_sphere(terms[k], U[k], tau0=tau0[k], tau_min=tau_min[k])[0]
        assert np.abs(got[k] - one).max() <= 1e-10


def test_kkt_newton_many_is_kkt_newton_alone(pipe):
    """Problems of two models and two radii (and one whose model does not fit: None) in one call: each
    result is bit for bit what kkt_newton returns on it alone, and a motion returned is attained: the
    exact inner maximisation at it gives the KKT value t (to the finite-difference accuracy)."""
    problems, checks = [], []
    motion = rb.zeta_star(pipe, 3.0).motion
    motion = motion if motion[0] > 0 else motion * MIRROR  # the image the starts were chosen about
    for rho in (3.0, 1.886):
        P = _problem(pipe, rho)
        geoms = [("curved", rb._patch(P, i, rho)) for i in range(3)]
        for k in range(3):
            u = motion + 3e-3 * np.random.default_rng(k).standard_normal(6)
            u /= np.linalg.norm(u)
            G, X = rb._margins(P, u[None], rho)
            u1, _ = maximize_on_sphere(_terms_at(P, X[0]), u)
            G, X = rb._margins(P, u1[None], rho)
            for act in ((0, 1, 2), (0,)):
                kinks = cm.apex_flags(u1, X[0], act, geoms, P.code, rho, 1e-2)
                problems.append((u1, X[0], act, geoms, P.code, P.mu, P.mu_s, rho, kinks))
                checks.append((P, rho))
    got = cm.kkt_newton_many(problems)
    assert len({(p[2], p[8], p[7]) for p in problems}) >= 3  # several models in the call
    found = 0
    for (un, info), pr, (P, rho) in zip(got, problems, checks):
        alone_info: dict = {}
        alone = cm.kkt_newton(*pr[:8], kinks=pr[8], info=alone_info)
        assert (un is None) == (alone is None)
        if un is None:
            continue
        found += 1
        assert np.array_equal(un, alone) and info["t"] == alone_info["t"]
        G, _ = rb._margins(P, un[None], rho)
        assert abs(float(G.min()) - info["t"]) <= 1e-8 * P.scale
    assert found >= 3
    assert all(un is None for (un, _), pr in zip(got, problems) if pr[2] == (0,) and pr[7] == 3.0)


@pytest.mark.parametrize("kappa", [1.0, 2.0, 3.0])
def test_screen_completes_one_contact_only_where_it_can_matter(pipe, kappa):
    """The curved screening (robustness._screen_curved: one contact screened only on the candidates whose
    bound from the other contacts can still rank) chooses the starts that screening every candidate on
    every contact chooses, on the pipe's sample at radii from 0.3 to 3 (including the narrow basin
    near rho^s)."""
    for rho in (0.3, 1.0, 1.5, 1.886, 2.5, 3.0):
        grasp, regs = rb._resolve(pipe, None)
        P = rb._problem(grasp, regs, kappa, rho)
        U = np.vstack([rb._sphere_sample(1500, np.random.default_rng(20050404)),
                       rb._sphere_sample(200, np.random.default_rng(0)), rb._axis_seeds(P, rho)])
        G, _ = rb._margins(P, U, rho, accurate=False)
        full = rb._distinct_best(U, G.min(axis=1), np.arange(len(U)), 4)
        assert rb._screen(P, U, rho, 4) == full
