"""graspkit._alg1_joint (Algorithm 1 of paper 003, eq. 40, on planar faces: the joint local solve in the
motion and the positions): the barrier's derivatives against finite differences, its end points against
clarabel (the fixed-motion inner maxima of every contact, an SOCP each) and against a dense sample of
motions around them (a local maximum of min_i g_i), and the cases of random grasps it fixes (the
former polish, the alternating ascent, stopped short where the optimum is not smooth)."""

import numpy as np
import pytest
import scipy.sparse as sp

from graspkit import _alg1_joint as J
from graspkit import _alg1_planar as A
from graspkit import robustness as R
from graspkit.grasp import Grasp
from graspkit.testing import attained_zeta, seeded_planar_face_grasp

clarabel = pytest.importorskip("clarabel", reason="clarabel is in the test extra")


def _problem(grasp, rho):
    g, regs = R._resolve(grasp)
    return R._problem(g, regs, 1.0, rho)


def _data(P):
    return J.joint_data(P.r0, P.n, P.o, P.t, P.code, P.mu, P.mu_s)


def _mixed_grasp():
    """One contact of each model (frictionless, hard, soft elliptic, soft linear) plus a second hard one."""
    return Grasp.from_arrays(
        [(-25, 25, 15), (25, 25, 25), (-5, 0, 15), (0, 35 * np.sqrt(3), 15), (3, -20, 2)],
        [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, -np.sqrt(3)), (0.2, 1, 0.1)],
        ["soft_elliptic", "hard", "frictionless", "soft_linear", "hard"],
        mu=[0.2, 0.3, None, 0.25, 0.5],
        mu_spin=[0.2, None, None, 0.5, None],
    )


# ----------------------------------------------------------------------------- the barrier's derivatives


def test_barrier_derivatives_match_finite_differences():
    g = _mixed_grasp()
    P = _problem(g, 1.0)
    D = _data(P)
    rng = np.random.default_rng(3)
    rho2 = 1.3 ** 2
    for _ in range(3):
        u = rng.normal(size=6)
        u /= np.linalg.norm(u)
        X = rng.uniform(-0.8, 0.8, size=(len(g), 2))
        _, _, w, _, v, _ = J._slacks(D, u, X, 0.0)
        t = float(np.where(D.soc, w - np.linalg.norm(v, axis=1), w).min()) - 0.5  # strictly inside
        tau = 0.3
        z0 = np.concatenate([u, X.ravel(), [t]])

        def f(z):
            return J._barrier_value(D, z[:6], z[6:-1].reshape(-1, 2), z[-1], tau, rho2)

        grad, hess = J._barrier_derivatives(D, u, X, t, tau, rho2)
        h = 1e-5
        E = np.eye(len(z0))
        fd_g = np.array([(f(z0 + h * e) - f(z0 - h * e)) / (2 * h) for e in E])
        assert grad == pytest.approx(fd_g, rel=1e-6, abs=1e-6)
        fd_h = np.array([(J._barrier_derivatives(D, *(lambda z: (z[:6], z[6:-1].reshape(-1, 2), z[-1]))(z0 + h * e), tau, rho2)[0]
                          - J._barrier_derivatives(D, *(lambda z: (z[:6], z[6:-1].reshape(-1, 2), z[-1]))(z0 - h * e), tau, rho2)[0])
                         / (2 * h) for e in E])
        assert hess == pytest.approx(fd_h, rel=1e-5, abs=1e-5 * np.abs(hess).max())


# ----------------------------------------------------------------------------- end points


def _inner_socp(P, i, u, rho):
    """max over ||x|| <= rho of zeta_i(u, x) by clarabel: variables z = (x1, x2, t); the movement
    components of eq. (12) at r = r0 + x1 o + x2 t are affine in x for a fixed u."""
    eps, phi = u[:3], u[3:]
    n, o, tt, r0 = P.n[i], P.o[i], P.t[i], P.r0[i]

    def comp(e):  # d_e = c + gx . x
        return float((eps + np.cross(phi, r0)) @ e), np.array([np.cross(phi, o) @ e, np.cross(phi, tt) @ e])

    (cn, gn), (co, go), (ct, gt) = comp(n), comp(o), comp(tt)
    spin = float(phi @ n)
    mu, ms, code = float(P.mu[i]), float(P.mu_s[i]), int(P.code[i])
    A_rows, b, cones = [[0, 0, 0], [-1, 0, 0], [0, -1, 0]], [rho, 0.0, 0.0], [clarabel.SecondOrderConeT(3)]
    w_row, w_b = [-gn[0], -gn[1], 1.0], cn  # s = d_n - t
    if code == 0:
        A_rows.append(w_row), b.append(w_b), cones.append(clarabel.NonnegativeConeT(1))
    else:
        A_rows += [w_row, list(-mu * np.append(go, 0.0)), list(-mu * np.append(gt, 0.0))]
        b += [w_b, mu * co, mu * ct]
        k = 3
        if code == 2:
            A_rows.append([0.0, 0.0, 0.0]), b.append(ms * spin)
            k = 4
        cones.append(clarabel.SecondOrderConeT(k))
        if code == 3:
            A_rows += [w_row, w_row]
            b += [w_b - ms * spin, w_b + ms * spin]
            cones.append(clarabel.NonnegativeConeT(2))
    st = clarabel.DefaultSettings()
    st.verbose = False
    st.tol_gap_abs = st.tol_gap_rel = st.tol_feas = 1e-12
    sol = clarabel.DefaultSolver(sp.csc_matrix((3, 3)), np.array([0.0, 0.0, -1.0]), sp.csc_matrix(np.array(A_rows)),
                                 np.array(b), cones, st).solve()
    return float(sol.x[2])


def _starts(P, rho):
    """The starts the SQP of _zeta does not converge on (its end points), as _zeta chooses them."""
    pool = [R._sphere_sample(1500, np.random.default_rng(20050404)), R._sphere_sample(200, np.random.default_rng(0)),
            R.force_closure(R._grasp_at(P, P.r0), 1.0, random_starts=0).motion[None], R._structural_seed(P, rho)]
    U = np.vstack(pool)
    starts = np.array([U[k] for k in R._screen(P, U, rho, 4)])
    sq = A.sqp(R._face_data(P), starts, rho, P.scale)
    keep = ~sq.converged & ~sq.abandoned
    return sq.u[keep], sq.x[keep], sq.value[keep]


@pytest.fixture(scope="module")
def grasp7_end():
    """The joint solver from the first non-converged start of seeded grasp 7 at rho = 1.5 (2 hard
    contacts and one soft-linear binding, an apex on a boundary circle)."""
    rho = 1.5
    P = _problem(seeded_planar_face_grasp(7), rho)
    U0, X0, v0 = _starts(P, rho)
    assert len(U0) >= 1
    res = J.joint_maximize(_data(P), U0[0], X0[0], rho, P.scale, tau0=1e-4)
    G, X = R._margins(P, res.u[None], rho)
    return P, rho, res, G[0], X[0], float(v0[0])


def test_end_point_inner_maxima_against_clarabel(grasp7_end):
    P, rho, res, g, x, v0 = grasp7_end
    ref = np.array([_inner_socp(P, i, res.u, rho) for i in range(len(P.r0))])
    assert g == pytest.approx(ref, abs=1e-8 * P.scale)
    # the solver's t is a lower bound of the attained value, short of it by the barrier's gap only
    assert res.t <= ref.min() + 1e-9 * P.scale
    assert ref.min() - res.t <= 1e-9 * P.scale
    assert ref.min() > v0  # above the SQP's end point
    # its offsets are in the discs and attain t (zeta_i at them, recomputed from the definitions)
    assert np.all(np.linalg.norm(res.x, axis=1) < rho)
    pos = P.r0 + res.x[:, :1] * P.o + res.x[:, 1:] * P.t
    assert attained_zeta(P.grasp, res.u, pos).min() >= res.t - 1e-12 * P.scale


def test_end_point_is_a_local_maximum(grasp7_end):
    # no motion in a dense sample of small caps around u* does better (exact inner maxima)
    P, rho, res, g, x, _ = grasp7_end
    val = float(g.min())
    rng = np.random.default_rng(1)
    Q = A._tangent_bases(res.u[None])[0]
    out = []
    for r in (1e-6, 1e-4, 1e-3, 1e-2):
        d = rng.normal(size=(1000, 5))
        d *= r / np.linalg.norm(d, axis=1, keepdims=True)
        U = res.u + d @ Q.T
        out.append(R._margins(P, U / np.linalg.norm(U, axis=1, keepdims=True), rho)[0].min(axis=1).max())
    assert max(out) <= val + 1e-10 * P.scale
    # binding: the contacts at the minimum, one of them at the apex of its cone on its circle
    binding = np.flatnonzero(g <= val + 1e-8 * P.scale)
    assert len(binding) >= 2


def test_small_case_against_a_dense_grid():
    # three contacts, rho = 0.5: the joint solver's value from the best screened start is the maximum of
    # a dense sample of the sphere (exact inner maxima), to the sample's resolution, and not below it
    g = Grasp.from_arrays([(1, 0, 0), (-1, 0.3, 0), (0, -1, 0.2)], [(-1, 0, 0), (1, 0, 0.1), (0.1, 1, 0)],
                          ["hard", "hard", "soft_linear"], mu=[0.5, 0.4, 0.3], mu_spin=[None, None, 1.0])
    rho = 0.5
    P = _problem(g, rho)
    U = R._sphere_sample(60000, np.random.default_rng(5))
    h = R._margins(P, U, rho)[0].min(axis=1)
    k = int(np.argmax(h))
    res = J.joint_maximize(_data(P), U[k], R._margins(P, U[k][None], rho)[1][0], rho, P.scale, tau0=1e-4)
    val = float(R._margins(P, res.u[None], rho)[0].min())
    assert val >= h.max() - 1e-12
    assert val - res.t <= 1e-9 * P.scale
    # a finer sample around the end point does not beat it
    Q = A._tangent_bases(res.u[None])[0]
    d = np.random.default_rng(6).normal(size=(4000, 5)) * 1e-3
    W = res.u + d @ Q.T
    assert R._margins(P, W / np.linalg.norm(W, axis=1, keepdims=True), rho)[0].min(axis=1).max() <= val + 1e-10


# ----------------------------------------------------------------------------- cases it fixes


# the value of the former polish (the alternating ascent, commit fe90d9a) and the one reached now; the
# largest rises of seeded grasps 0-59 at rho in {0.5, 1.5, 2.5} (none fell by more than 6e-12)
@pytest.mark.parametrize("index, rho, before, reached", [
    (7, 1.5, -0.200266195275883, -0.189364727828460),  # above the former dense run's -0.191029
    (45, 2.5, 0.949346742277995, 0.959190762145197),
    (15, 1.5, 1.073446454063676, 1.076719277151596),
    (35, 1.5, -0.120759506330313, -0.118177734627140),
    (53, 1.5, 0.017383293526789, 0.023302030336855),  # from a start the SQP dropped (_JOINT_BAND)
])
def test_seeded_cases_rise(index, rho, before, reached):
    g = seeded_planar_face_grasp(index)
    res = R.zeta_star(g, rho)
    assert res.method == "sample+sqp+joint"
    assert res.zeta_star == pytest.approx(reached, abs=1e-9)
    assert res.zeta_star > before + 1e-3
    # attained: zeta_i recomputed from the definitions at the returned motion and contacts, in the discs
    assert attained_zeta(g, res.motion, res.worst_contacts).min() == pytest.approx(res.zeta_star, abs=1e-9)
    assert np.linalg.norm(res.worst_contacts - g.positions, axis=1).max() <= rho * (1 + 1e-12)


def test_lanes_side_by_side_are_the_lone_runs(grasp7_end):
    # joint_maximize_many: a lane that meets an earlier one is dropped (None); the others end where
    # they end alone
    P, rho, res, _, _, _ = grasp7_end
    U0, X0, _ = _starts(P, rho)
    D = _data(P)
    U = np.vstack([U0, U0[:1]])  # the first start twice
    X = np.concatenate([X0, X0[:1]])
    many = J.joint_maximize_many(D, U, X, rho, P.scale, tau0=1e-4)
    assert many[-1] is None and many[0] is not None
    for k, r in enumerate(many):
        if r is not None:
            alone = J.joint_maximize(D, U[k], X[k], rho, P.scale, tau0=1e-4)
            assert np.allclose(r.u, alone.u, atol=1e-12) and r.t == pytest.approx(alone.t, abs=1e-12)
    assert np.allclose(many[0].u, res.u, atol=1e-12)
