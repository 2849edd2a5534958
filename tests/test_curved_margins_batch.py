"""The batched inner maximisation on curved regions (graspkit._curved_margins: PatchRows,
curved_margins_many, the row versions of zeta_values and zeta_grad_u) against the one-patch,
one-motion code they batch, and the KKT Newton step of the pipe's optimum against an independent
recomputation of its first-order conditions."""

from pathlib import Path

import numpy as np
import pytest

from graspkit import _curved_margins as cm
from graspkit.contact_regions import contact_regions
from graspkit.robustness import _newton_step, _problem, _margins, zeta_star
from graspkit.spec import load_grasp_file

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


@pytest.fixture(scope="module")
def pipe():
    f = load_grasp_file(EXAMPLES / "pipe.yaml")
    return f, contact_regions(f)


def _motions(rng, n):
    U = rng.normal(size=(n, 6))
    return U / np.linalg.norm(U, axis=1, keepdims=True)


@pytest.mark.parametrize("rho", [0.4, 1.9, 3.0])
def test_patch_rows_evaluate_like_each_patch(pipe, rho):
    # frames, distances, boundary curve and membership of PatchRows (a cylinder, the torus, a cylinder
    # in one batch) equal each CurvedPatch's own, at random parameters and curve parameters
    f, regs = pipe
    P = _problem(f.grasp, regs, 1.0, rho)
    pas = [cm.make_patch(reg, rho) for reg in regs]
    rng = np.random.default_rng(5)
    which = np.repeat(np.arange(3), 4)
    R = cm.PatchRows(pas, which)
    p = np.array([pas[c].p0 for c in which])[:, None, :] + rng.uniform(-1, 1, (12, 5, 2)) * [0.4, 3.0]
    gam = rng.uniform(0, 2 * np.pi, (12, 5))
    for k, c in enumerate(which):
        for got, want in zip(R.frames(p)[:3], pas[c].frames(p[k])):
            assert np.allclose(got[k], want, rtol=0, atol=1e-12)
        assert np.allclose(R.dist2(p)[k], pas[c].dist2(p[k]), rtol=1e-14, atol=1e-14)
        assert np.array_equal(R.contains(p)[k], pas[c].contains(p[k]))
        assert np.allclose(R.boundary(gam)[k], pas[c].boundary(gam[k]), rtol=0, atol=1e-13)
    del P


@pytest.mark.parametrize("rho", [0.4, 1.9, 3.0])
def test_curved_margins_many_equals_one_contact_at_a_time(pipe, rho):
    # every model (frictionless, hard, soft elliptic, soft linear) on the pipe's three surfaces: the
    # one-pass maxima equal curved_margins of each contact called with each motion alone
    f, regs = pipe
    pas = [cm.make_patch(reg, rho) for reg in regs]
    rng = np.random.default_rng(11)
    U = _motions(rng, 12)
    for codes, mus, mss in [((1, 1, 1), (0.4, 0.4, 0.4), (0.0, 0.0, 0.0)),
                            ((0, 2, 3), (0.0, 0.5, 0.3), (0.0, 0.8, 1.5))]:
        g, p = cm.curved_margins_many(pas, np.array(codes), np.array(mus), np.array(mss), U)
        for k, u in enumerate(U):
            gk, pk = cm.curved_margins_many(pas, np.array(codes), np.array(mus), np.array(mss), u[None])
            for c, pa in enumerate(pas):
                g0, p0 = cm.curved_margins(pa, codes[c], mus[c], mss[c], u[None])
                assert gk[0, c] == pytest.approx(g0[0], abs=1e-13)
                assert np.allclose(pk[0, c], p0[0], atol=1e-10)
                assert g[k, c] >= g0[0] - 1e-12  # a batch never finds less
                # attained: zeta at the returned point is the returned value
                r, n, _ = pa.frames(p[k, c])
                z = cm.zeta_values(u[None, :3], u[None, 3:], r[None], n[None], codes[c], mus[c], mss[c])[0, 0]
                assert z == pytest.approx(g[k, c], abs=1e-12) and pa.contains(p[k, c])


def test_row_models_and_gradients(pipe):
    # the row versions of zeta_values and zeta_grad_u: equal to the one-model code, and the gradient
    # equals central differences of zeta_values in u (away from the kinks)
    rng = np.random.default_rng(2)
    B = 9
    U = _motions(rng, B)
    r = rng.normal(size=(B, 3)) * 10
    n = rng.normal(size=(B, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    for code, mu, ms in [(0, 0.0, 0.0), (1, 0.4, 0.0), (2, 0.5, 0.7), (3, 0.5, 0.7)]:
        rows = cm._zeta_values_rows(U[:, :3], U[:, 3:], r[:, None], n[:, None], np.full(B, code),
                                    np.full(B, mu), np.full(B, ms))[:, 0]
        G = cm._zeta_grad_u_rows(U, r, n, code, mu, ms)
        for b in range(B):
            z, g = cm.zeta_grad_u(U[b], r[b], n[b], code, mu, ms)
            assert rows[b] == pytest.approx(z, abs=1e-13)
            assert np.allclose(G[b], g, atol=1e-12)
            h = 1e-6
            fd = [(cm.zeta_values((U[b] + h * e)[None, :3], (U[b] + h * e)[None, 3:], r[b][None], n[b][None], code, mu, ms)
                   - cm.zeta_values((U[b] - h * e)[None, :3], (U[b] - h * e)[None, 3:], r[b][None], n[b][None], code, mu, ms))[0, 0]
                  / (2 * h) for e in np.eye(6)]
            assert np.allclose(G[b], fd, atol=1e-6)


def test_kkt_newton_at_the_pipes_optimum(pipe):
    # From the optimum of zeta*(3) perturbed by 1e-5, the Newton step on the joint first-order
    # conditions returns (after the exact inner maximisation) the optimum again: a motion within 1e-7
    # and the value to 1e-12.
    f, regs = pipe
    res = zeta_star(f, 3.0)
    P = _problem(f.grasp, regs, 1.0, 3.0)
    rng = np.random.default_rng(0)
    u0 = res.motion + 1e-5 * rng.normal(size=6)
    u0 /= np.linalg.norm(u0)
    G, X = _margins(P, u0[None], 3.0)
    assert G.min() < res.zeta_star - 1e-6
    got = _newton_step(P, u0, float(G.min()), G[0], X[0], 3.0)
    assert got is not None
    assert got[1] == pytest.approx(res.zeta_star, abs=1e-12)
    assert np.allclose(got[0], res.motion, atol=1e-7)


@pytest.mark.parametrize("rho", [1.5, 3.0])
def test_ascents_side_by_side_equal_one_after_another(pipe, rho):
    # the lanes of _ascend_together reach the values of the same starts ascended one after another
    # (each seeing the ends of the earlier ones), and every lane's value is attained at its motion
    import graspkit.robustness as rob

    f, regs = pipe
    P = rob._problem(f.grasp, regs, 1.0, rho)
    U = np.vstack([rob._sphere_sample(300, np.random.default_rng(1)), rob._axis_seeds(P, rho)])
    G, _ = rob._margins(P, U, rho, accurate=False)
    starts = list(U[np.argsort(-G.min(axis=1))[[0, 5, 40]]])
    tol = 1e-15 * P.scale
    together = rob._ascend_together(P, starts, rho, 200, tol, [])
    ends, alone = [], []
    for u0 in starts:
        alone.append(rob._ascend(P, u0, rho, 200, tol, ends))
        ends.append(alone[-1][0])
    assert max(r[1] for r in together) == pytest.approx(max(r[1] for r in alone), abs=1e-12)
    for u, val, g, x in together:
        Gu, _ = rob._margins(P, u[None], rho)
        assert Gu.min() == pytest.approx(val, abs=1e-12) and np.linalg.norm(u) == pytest.approx(1.0, abs=1e-12)


def test_crawl_reach_bounds_shrinking_gains():
    # what a crawl with gains g q^k can still add in `left` steps is at most the bound (equal for a
    # geometric sequence summed to infinity), and `left` times the gain when the gains do not shrink
    import graspkit.robustness as rob

    for g0, q, left in [(1e-5, 0.8, 15), (3e-4, 0.5, 3), (2e-6, 0.95, 40)]:
        gains = g0 * q ** np.arange(1, left + 1)
        assert gains.sum() <= rob._crawl_reach(g0, g0 / q, left) * (1 + 1e-12)
    assert rob._crawl_reach(1e-5, 5e-6, 7) == pytest.approx(7e-5)
    assert rob._crawl_reach(1e-5, float("nan"), 7) == pytest.approx(7e-5)
    assert rob._crawl_reach(-1e-9, 1e-6, 7) == 0.0


def test_apex_flags_are_kkt_newtons_own(pipe):
    # kkt_newton given the flags of apex_flags returns what it returns deciding them itself, at the
    # pipe's optimum (C1 at the apex of its cone: flagged for kink_rtol = 1e-2, and by the slip itself)
    import graspkit.robustness as rob

    f, regs = pipe
    res = zeta_star(f, 3.0)
    P = _problem(f.grasp, regs, 1.0, 3.0)
    geoms = [("curved", rob._patch(P, i, 3.0)) for i in range(3)]
    u, x = res.motion, res.offsets
    for rtol in (1e-2, 1e-7):
        flags = cm.apex_flags(u, x, (0, 1, 2), geoms, P.code, 3.0, rtol)
        pos = res.worst_contacts
        slip = [np.linalg.norm(np.cross(n, u[:3] + np.cross(u[3:], r))) / np.linalg.norm(u[:3] + np.cross(u[3:], r))
                for r, n in zip(pos, res.worst_normals)]
        assert flags == tuple(bool(s <= rtol) for s in slip)
        a = cm.kkt_newton(u, x, (0, 1, 2), geoms, P.code, P.mu, P.mu_s, 3.0, kink_rtol=rtol)
        b = cm.kkt_newton(u, x, (0, 1, 2), geoms, P.code, P.mu, P.mu_s, 3.0, kinks=flags)
        assert (a is None) == (b is None) and (a is None or np.array_equal(a, b))
    assert cm.apex_flags(u, x, (0, 1, 2), geoms, P.code, 3.0, 1e-2)[0]
