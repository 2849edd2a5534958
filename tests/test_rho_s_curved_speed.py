"""The fast paths of the curved direct rho^s and of Algorithm 1's batched fixed-contact solves against
their slow references (no timings here; bench/bench_robustness_pipe.py measures the speed).

* ``Chart.jet_floats`` (plain floats) against ``Chart.jet`` (numpy) on cylinder, torus and face charts;
* ``_Local._eval_floats`` (the SLSQP callbacks of hard and frictionless contacts, the chain rule of each
  rest mode written out) against the numpy chain rule ``gu @ du/dz`` of the generic pieces
  (``_Local._zeta_pieces``), and its gradients against central differences of its values;
* ``maximize_on_sphere_many`` (batched matrix products) against the one-problem solver
  ``graspkit._barrier.maximize_on_sphere``, problem by problem;
* Algorithm 1 on the pipe with eight starts (the batched barrier once failed there: a point accepted by
  its line search left the domain when its derivatives recomputed it in another product's rounding);
* the direct rho^s of the pipe, checked by Algorithm 1, still the published 1.8879486.
"""

from pathlib import Path

import numpy as np
import pytest

from graspkit import _rho_s_curved as cv
from graspkit._barrier import maximize_on_sphere
from graspkit._curved_margins import maximize_on_sphere_many
from graspkit._wrench_sets import wrench_terms
from graspkit.contact_regions import PlanarRegion
from graspkit.robustness import _grasp_at, _problem, _resolve, _zeta, rho_s
from graspkit.spec import load_grasp_file

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


@pytest.fixture(scope="module")
def pipe():
    grasp, regs = _resolve(load_grasp_file(EXAMPLES / "pipe.yaml"))
    return grasp, regs, _problem(grasp, regs, 1.0)


def _charts(P, planar_second=False):
    regs = list(P.regions)
    if planar_second:  # C2 on the tangent plane of its surface at the nominal point
        c = P.grasp.contacts[1]
        regs[1] = PlanarRegion(c.position.copy(), c.frame(), np.inf)
    r0 = np.array([np.asarray(r.center, float) for r in regs])
    c = r0.mean(axis=0)
    L = float(np.max(np.linalg.norm(r0 - c, axis=1)))
    return cv.make_charts(regs, c, L), L


def test_jet_floats_equal_jet(pipe):
    rng = np.random.default_rng(0)
    for planar in (False, True):
        charts, _ = _charts(pipe[2], planar)
        for ch in charts:
            for q in rng.normal(scale=0.4, size=(20, 2)):
                r, n, dr, dn = ch.jet(q)
                got = ch.jet_floats(float(q[0]), float(q[1]))
                want = (r, n, dr[:, 0], dr[:, 1], dn[:, 0], dn[:, 1])
                for a, b in zip(got, want):
                    assert np.allclose(a, b, rtol=0, atol=1e-15)


def _reference_eval(loc, z):
    """The constraints and gradients of one mode from numpy jets, the generic pieces and du/dz."""
    m = loc.m
    jets = [loc.ch[i].jet(z[1 + 2 * i:3 + 2 * i]) for i in range(m)]
    u, du = loc._motion(z, jets)
    cons, grads = [], []
    for i in range(m):
        r, n, dr, dn = jets[i]
        dv = r - loc.ch[i].r0
        g = np.zeros(loc.nz)
        g[0], g[1 + 2 * i:3 + 2 * i] = 1.0, -2.0 * (dv @ dr)
        cons.append(z[0] - dv @ dv)
        grads.append(g)
        if i in loc.rest:
            continue
        d = u[:3] + np.cross(u[3:], r)
        skew = np.array([[0.0, -u[5], u[4]], [u[5], 0.0, -u[3]], [-u[4], u[3], 0.0]])
        for val, gu, gq in loc._zeta_pieces(i, u, d, r, n, dr, dn, skew @ dr):
            g = gu @ du
            g[1 + 2 * i:3 + 2 * i] += gq
            cons.append(val)
            grads.append(g)
    return np.array(cons), np.array(grads)


@pytest.mark.parametrize("planar", [False, True])
@pytest.mark.parametrize("rest,sign", [((), 1.0), ((0,), 1.0), ((1,), 1.0), ((0, 2), 1.0), ((1, 2), -1.0)])
def test_eval_floats_equals_the_numpy_chain_rule(pipe, rest, sign, planar):
    P = pipe[2]
    charts, L = _charts(P, planar)
    rng = np.random.default_rng(1)
    for code, smooth in ((P.code, 0.0), (P.code, 1e-5), (np.zeros(3, dtype=int), 0.0)):
        loc = cv._Local(charts, code, P.mu, P.mu_s / L, rest, sign, smooth=smooth)
        assert loc._plain
        for _ in range(5):
            z = rng.normal(scale=0.3, size=loc.nz)
            (c, G), eq = loc._eval_floats(z)
            c0, G0 = _reference_eval(loc, z)
            assert np.allclose(c, c0, rtol=0, atol=1e-14) and np.allclose(G, G0, rtol=0, atol=1e-13)
            h = 1e-6  # and the gradients are those of the values
            fd = np.array([(loc._eval_floats(z + h * e)[0][0] - loc._eval_floats(z - h * e)[0][0]) / (2 * h)
                           for e in np.eye(loc.nz)]).T
            assert np.allclose(G, fd, rtol=0, atol=1e-6)
            if loc.nm:
                v = z[1 + 2 * loc.m:]
                assert eq[0][0] == pytest.approx(v @ v - 1.0, abs=1e-14)


def test_batched_barrier_equals_the_one_problem_solver(pipe):
    grasp, regs, P = pipe
    rng = np.random.default_rng(2)
    terms = []
    for _ in range(5):  # the margin terms at moved contacts: points on the surfaces near the nominal ones
        par = [np.asarray(reg.params0) + rng.normal(scale=0.05, size=2) for reg in regs]
        pos = np.array([reg.surface.point(p) for reg, p in zip(regs, par)])
        nrm = np.array([reg.surface.normal(p) for reg, p in zip(regs, par)])
        terms.append(wrench_terms(_grasp_at(P, pos, nrm)))
    U0 = rng.normal(size=(5, 6))
    U0 /= np.linalg.norm(U0, axis=1, keepdims=True)
    for tau0 in (1e-2, 1e-6):
        got = maximize_on_sphere_many(terms, U0, tau0=tau0)
        for tm, u0, u in zip(terms, U0, got):
            want, _ = maximize_on_sphere(tm, u0, tau0=tau0)
            assert tm.h(u) == pytest.approx(tm.h(want), abs=1e-12 * tm.scale)
            assert np.allclose(u, want, atol=1e-8)


def test_algorithm1_with_eight_starts(pipe):
    grasp, regs, _ = pipe
    zkw = dict(seed=0, samples=1500, random_starts=200, max_iter=200, marginal_tol=1e-9)
    vals = [_zeta(_problem(grasp, regs, 1.0), 0.999 * 1.8879485995683978, n_polish=k, **zkw).zeta_star for k in (4, 8)]
    assert np.all(np.isfinite(vals)) and vals[1] == pytest.approx(vals[0], abs=1e-12)
    assert vals[0] < 0  # the check of rho_s passes at 0.999 rho^s


def test_pipe_rho_s_checked(pipe):
    grasp, regs, _ = pipe
    res = rho_s(grasp, regions=regs)
    assert res.rho_s == pytest.approx(1.8879485996, abs=1e-9) and res.evaluations == 2 and not res.note
    assert res.rest == (0, 2)
