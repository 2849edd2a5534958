"""The cheaper parts of the structural rho^s search (graspkit._rho_s_structural) against independent computations.

* the line search with several trial steps per call picks the same steps as one trial per call;
* the generators of the friction screen are Farkas multipliers (y >= 0, sum_j y_j N_j = 0) and complete:
  the best of them equals the linear programme they stand for (scipy's HiGHS);
* the friction screen's bound lies below v(phi) from Clarabel on the definitions, the directions it
  excludes are infeasible below the cap, and on Example 1 it excludes nearly all the infeasible ones;
* the blocks of the joint (rotation-moving) barrier Newton system match finite differences of the
  barrier objective written from the definitions;
* the search gives the same answer with the friction screen switched off.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import linprog

from graspkit import _rho_s_structural as st
from graspkit.contact_regions import contact_regions
from graspkit.robustness import _problem, _resolve, rho_upper
from graspkit.spec import load_grasp_file
from graspkit.testing import seeded_planar_face_grasp

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def _data(grasp, regions=None):
    P = _problem(grasp, regions if regions is not None else contact_regions(grasp), 1.0)
    return P, st.structural_data(P.r0, P.n, P.o, P.t, P.code, P.mu, P.mu_s)


@pytest.fixture(scope="module")
def wedge():
    g, regs = _resolve(load_grasp_file(EXAMPLES / "wedge.yaml"))
    P, D = _data(g, regs)
    return P, D, 1.05 * rho_upper(P.regions) / D.L


def test_backtrack_trials_same_steps():
    rng = np.random.default_rng(3)
    N = 200
    c2 = rng.uniform(0.1, 3, N)
    dec = np.abs(rng.normal(size=N)) * 5
    wall = rng.uniform(1e-6, 2.0, N)  # infeasible (inf) beyond
    wall[:20] = 1e-25  # no acceptable step: 0

    def f(al):
        val = -dec * al + 10 * c2 * al * al
        return np.where(al < wall, val, np.inf)

    todo = rng.uniform(size=N) < 0.9
    a1 = st._backtrack(f, dec, todo)
    a2 = st._backtrack_trials(f, dec, todo)
    a1[~todo] = a2[~todo] = 0.0
    assert np.array_equal(a1, a2)
    assert (a2[:20][todo[:20]] == 0).all() and (a2[20:][todo[20:]] > 0).all()


def test_cone_generators_are_complete_farkas_multipliers():
    rng = np.random.default_rng(5)
    for J in (6, 10, 13):
        N = rng.normal(size=(J, 3))
        N[1] = -N[0]  # a support of two rows
        N[4] = -(N[2] + N[3])  # and one of three
        Y = st._cone_generators(N)
        assert (Y >= 0).all() and np.allclose(Y.sum(1), 1.0)
        assert np.abs(Y @ N).max() < 1e-12
        for _ in range(5):  # max_y c^T y over the cone's slice {y >= 0, N^T y = 0, 1^T y = 1}
            c = rng.normal(size=J)
            lp = linprog(-c, A_eq=np.vstack([N.T, np.ones(J)]), b_eq=[0, 0, 0, 1], bounds=[(0, None)] * J,
                         method="highs")
            assert lp.status == 0
            assert (Y @ c).max() == pytest.approx(-lp.fun, abs=1e-9)


def _clarabel_v(D, phi, cap):
    from test_rho_s_bound import v_clarabel_scaled  # noqa: E402  (Clarabel on the definitions)

    return v_clarabel_scaled(D, phi, cap)


# (grasp, rho^s of the dense search of tests/test_rho_s_bound.py): caps of 1.5 rho^s, where part of the sample is
# infeasible; 4 sides per friction cone (grasps 17, 35), 3 (grasp 7: five contacts with friction)
@pytest.mark.parametrize("which", ["wedge", (7, 2.8958510), (17, 0.7478), (35, 2.8464804)])
def test_friction_bound_below_v_and_screened_directions_infeasible(wedge, which):
    pytest.importorskip("clarabel", reason="clarabel is in the test extra")
    if which == "wedge":
        _, D, cap = wedge
    else:
        _, D = _data(seeded_planar_face_grasp(which[0]))
        cap = 1.5 * which[1] / D.L
    assert D.frays is not None
    P = np.vstack([st.fibonacci_sphere(300), st.normal_circles(D, 48)])
    P = P[st.relaxed_lower_bound(D, P) <= cap * (1 + 1e-9)]
    lb = st.friction_lower_bound(D, P)
    out = lb > cap * (1 + 1e-6)
    phi = np.vstack([P[out][::max(1, out.sum() // 15)], P[~out][::max(1, (~out).sum() // 15)]])
    lb = st.friction_lower_bound(D, phi)
    n_screened = 0
    for k in range(len(phi)):
        v = _clarabel_v(D, phi[k], cap)
        if np.isfinite(v):
            assert lb[k] <= v + 1e-7 * max(1.0, abs(v))
        if lb[k] > cap * (1 + 1e-6):
            n_screened += 1
            assert not np.isfinite(v) or v > cap * (1 - 1e-7)
    assert n_screened > 0


def test_friction_screen_on_example1(wedge):
    # the wedge's sample after the frictionless screen: 153 directions, 95 infeasible below the cap; the friction
    # screen excludes 93 of them and no feasible one (relaxed as the solver may relax a problem)
    _, D, cap = wedge
    P = np.vstack([st.fibonacci_sphere(300), st.normal_circles(D, 48)])
    P = P[st.relaxed_lower_bound(D, P) <= cap * (1 + 1e-9)]
    sol = st.solve_v(D, P, cap, tau_min=1e-4, tau0=0.01)
    screened = st.friction_lower_bound(D, P, relax=3 * D.nu * st.TAU_STALL) > cap * (1 + 1e-9)
    assert not np.isfinite(sol.v[screened]).any()
    assert screened.sum() >= 0.9 * (~np.isfinite(sol.v)).sum()
    assert (st.friction_lower_bound(D, P[np.isfinite(sol.v)]) <= sol.v[np.isfinite(sol.v)] + 1e-12).all()


def _barrier_objective(D, phi0, B, gamma, beta, T, sigma, shift, tau, z):
    """The joint barrier objective from the definitions (one problem), z = (e, w, theta, x_1..x_m)."""
    e, w, th, x = z[0:3], z[3:5], z[5], z[6:].reshape(D.m, 2)
    phi = phi0 + B @ w
    f = sigma * th / tau - np.log(1e6 - e @ e)
    for i in range(D.m):
        r = D.R0[i] + x[i, 0] * D.o[i] + x[i, 1] * D.t[i]
        d = e + np.cross(phi, r)
        a = d @ D.n[i] - gamma * th + shift
        y = np.array([D.mu[i] * (d @ D.o[i]), D.mu[i] * (d @ D.t[i]), D.soc_mu_s[i] * (phi @ D.n[i])])
        f -= np.log(a * a - y @ y)
        if D.spin_lin[i]:
            f -= np.log(a - D.lin_mu_s[i] * (phi @ D.n[i])) + np.log(a + D.lin_mu_s[i] * (phi @ D.n[i]))
        f -= np.log((beta * th + T) ** 2 - x[i] @ x[i])
    return f


@pytest.mark.parametrize("index", [7, 12, 31])  # soft linear and hard; all four models; elliptic and hard
def test_joint_newton_blocks_against_finite_differences(index):
    _, D = _data(seeded_planar_face_grasp(index))
    rng = np.random.default_rng(index)
    phi0 = rng.normal(size=(1, 3))
    phi0 /= np.linalg.norm(phi0)
    sol = st.solve_v(D, phi0, 1.05 * 10 / D.L, tau_min=1e-2)
    assert np.isfinite(sol.v[0])
    m = D.m
    cap = 1.05 * 10 / D.L
    for phase in (1, 2):
        bt = st._Batch(D, phi0, joint=True)
        g = np.zeros((1, 6))
        g[0, 3:5] = [0.002, -0.001] if phase == 1 else [1e-6, -5e-7]
        if phase == 2:  # a phase-2 point from the convex solve, relaxed a little, the rotation moved
            bt.shift[:] = 1e-3
            g[0, 0:3], g[0, 5] = sol.eps[0], sol.v[0] * 1.3
            x = sol.x[:1].copy()
            tau = np.array([2e-3])
        else:  # phase 1: w below every margin, the offsets inside the cap
            bt.gamma[:], bt.beta[:], bt.T[:], bt.sigma[:] = 1.0, 0.0, cap, -1.0
            x = 0.3 * cap * rng.uniform(-1, 1, size=(1, m, 2))
            a, y, lin, *_ = bt._parts(g, x)
            g[0, 5] = min((a - np.sqrt((y * y).sum(-1))).min(), np.where(D.spin_lin, np.abs(lin).min(-1), np.inf).min()) - 0.1
            tau = np.array([0.05])
        _check_blocks(D, bt, g, x, tau)


def _check_blocks(D, bt, g, x, tau):
    m = D.m
    gl, gg, Hgg, Hgx, Hxx = bt.derivatives(g, x, tau)
    grad = np.concatenate([gg[0] + gl[0, :, :6].sum(0), gl[0, :, 6:].ravel()])
    H = np.zeros((6 + 2 * m, 6 + 2 * m))
    H[:6, :6] = Hgg[0]
    for i in range(m):
        H[:6, 6 + 2 * i:8 + 2 * i] = Hgx[0, i]
        H[6 + 2 * i:8 + 2 * i, :6] = Hgx[0, i].T
        H[6 + 2 * i:8 + 2 * i, 6 + 2 * i:8 + 2 * i] = Hxx[0, i]
    z0 = np.concatenate([g[0], x[0].ravel()])
    args = (D, bt.phi0[0], bt.B[0], bt.gamma[0], bt.beta[0], bt.T[0], bt.sigma[0], bt.shift[0], tau[0])
    f = lambda z: _barrier_objective(*args, z)  # noqa: E731
    assert np.isfinite(f(z0))
    h = 1e-6
    E = np.eye(len(z0)) * h
    g_fd = np.array([(f(z0 + E[k]) - f(z0 - E[k])) / (2 * h) for k in range(len(z0))])
    H_fd = np.array([[(f(z0 + E[k] + E[l]) - f(z0 + E[k] - E[l]) - f(z0 - E[k] + E[l]) + f(z0 - E[k] - E[l]))
                      / (4 * h * h) for l in range(len(z0))] for k in range(len(z0))])
    assert np.allclose(grad, g_fd, rtol=1e-5, atol=1e-5 * np.abs(g_fd).max())
    assert np.allclose(H, H_fd, rtol=1e-4, atol=1e-4 * np.abs(H_fd).max())


@pytest.mark.parametrize("which", ["wedge", (35, 2.8464804)])
def test_search_same_without_the_friction_screen(wedge, which, monkeypatch):
    if which == "wedge":
        _, D, cap = wedge
    else:
        _, D = _data(seeded_planar_face_grasp(which[0]))
        cap = 1.5 * which[1] / D.L
    a = st.search(D, cap)
    monkeypatch.setattr(st, "friction_lower_bound", lambda D, phi, relax=0.0: np.full(len(phi), -np.inf))
    b = st.search(D, cap)
    assert b.solves > a.solves
    assert a.value == pytest.approx(b.value, rel=1e-13)
    assert np.allclose(a.phi, b.phi, atol=1e-12) and np.allclose(a.eps, b.eps, rtol=1e-12, atol=1e-12 * np.abs(b.eps).max())
