"""graspkit._alg1_planar (Algorithm 1 of paper 003 on planar faces): the inner maxima g_i(u) against a
brute-force maximisation over the disc, their envelope gradients and implicit-function Hessians against
finite differences of g_i, and the SQP's optima against the alternating ascent of graspkit.robustness
(an independent local method: barrier solves at fixed contacts) from the same starts."""

from pathlib import Path

import numpy as np
import pytest

from graspkit import _alg1_planar as A
from graspkit import robustness as R
from graspkit.spec import load_grasp_file
from graspkit.testing import attained_zeta, seeded_planar_face_grasp

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def _problem(source, rho, kappa=1.0):
    grasp, regs = R._resolve(source)
    P = R._problem(grasp, regs, kappa, rho)
    return grasp, P, A.face_data(P.r0, P.n, P.o, P.t, P.code, P.mu, P.mu_s)


def _brute(D, U, rho, rings=60, angles=2048):
    """max of zeta_i over a polar grid of the disc (rings x angles, plus the centre): (N, m)."""
    C = A.coefficients(D, U)
    r = rho * np.sqrt(np.linspace(0.0, 1.0, rings))
    th = np.linspace(0.0, 2 * np.pi, angles, endpoint=False)
    x1 = (r[:, None] * np.cos(th)[None]).ravel()
    x2 = (r[:, None] * np.sin(th)[None]).ravel()
    N, m = C.shape[1:]
    out = np.full((N, m), -np.inf)
    for k in range(0, len(x1), 8192):
        V = A.values(D, C, np.broadcast_to(x1[k:k + 8192], (N, m, len(x1[k:k + 8192]))),
                     np.broadcast_to(x2[k:k + 8192], (N, m, len(x2[k:k + 8192]))))
        out = np.maximum(out, V.max(axis=-1))
    return out


@pytest.mark.parametrize("index", range(8))
def test_inner_maxima_against_brute_force_and_attained(index):
    grasp = seeded_planar_face_grasp(index)
    rho = 1.5
    _, P, D = _problem(grasp, rho)
    U = R._sphere_sample(40, np.random.default_rng(index))
    G, X = A.margins(D, U, rho)
    B = _brute(D, U, rho)
    # at least the grid maximum (to rounding); it may be above (the apex of a hard contact's cone is a
    # sharp peak between grid points), but it is attained, see below
    assert np.all(G >= B - 1e-12 * P.scale)
    assert np.all(np.linalg.norm(X, axis=-1) <= rho * (1 + 1e-12))
    # attained: zeta_i recomputed from the grasp-matrix blocks at the returned positions
    for k in range(0, 40, 7):
        pos = R._positions(P, X[k])
        assert attained_zeta(grasp, U[k], pos) == pytest.approx(G[k], abs=1e-12 * P.scale)


def _fd(D, u, rho, h=1e-5):
    """Central finite differences of g (m,) at u: gradient (m, 6) and Hessian (m, 6, 6)."""
    E = np.eye(6)

    def g(v):
        return A.margins(D, v[None], rho)[0][0]

    grad = np.stack([(g(u + h * E[a]) - g(u - h * E[a])) / (2 * h) for a in range(6)], axis=-1)
    hess = np.empty((D.m, 6, 6))
    for a in range(6):
        for b in range(a, 6):
            f = (g(u + h * (E[a] + E[b])) - g(u + h * (E[a] - E[b])) - g(u - h * (E[a] - E[b])) + g(u - h * (E[a] + E[b])))
            hess[:, a, b] = hess[:, b, a] = f / (4 * h * h)
    return grad, hess


@pytest.mark.parametrize("index, rho", [(0, 1.5), (4, 1.5), (6, 0.5), (9, 1.5), ("wedge", 4.0), ("wedge", 2.0)])
def test_derivatives_against_finite_differences(index, rho):
    src = load_grasp_file(EXAMPLES / "wedge.yaml") if index == "wedge" else seeded_planar_face_grasp(index)
    _, P, D = _problem(src, rho)
    rng = np.random.default_rng(3)
    checked = 0
    for _ in range(4):
        u = rng.normal(size=6)
        u /= np.linalg.norm(u)
        _, X = A.margins(D, u[None], rho)
        grad, hess, smooth = A.margin_derivatives(D, u[None], X, rho)
        fg, fh = _fd(D, u, rho)
        for i in np.flatnonzero(smooth[0]):
            s = max(1.0, float(np.abs(hess[0, i]).max()))
            assert np.abs(grad[0, i] - fg[i]).max() <= 1e-6 * P.scale
            assert np.abs(hess[0, i] - fh[i]).max() <= 1e-3 * s
            checked += 1
    assert checked >= 8


@pytest.mark.parametrize("rho, expected", [(4.0, 0.0566175932228996), (3.0, 0.018513225580678), (1.0, -0.036337696525205)])
def test_sqp_optimum_is_a_local_maximum(rho, expected):
    # from the best screened start, the SQP converges to the wedge's zeta* (the values of the previous
    # alternating-ascent implementation, checked there against a dense run), and no nearby unit
    # motion has a larger min_i g_i (a local maximum on the sphere, not only a KKT point)
    gf = load_grasp_file(EXAMPLES / "wedge.yaml")
    _, P, D = _problem(gf, rho)
    U = R._sphere_sample(1500, np.random.default_rng(20050404))
    G, _ = A.margins(D, U, rho, grid=24, iters=8)
    res = A.sqp(D, U[np.argsort(-G.min(axis=1))[:1]], rho, P.scale)
    assert res.converged[0]
    assert res.value[0] == pytest.approx(expected, abs=1e-10)
    assert res.value[0] == pytest.approx(res.g[0].min(), abs=0.0)
    assert np.linalg.norm(res.u[0]) == pytest.approx(1.0, abs=1e-12)
    rng = np.random.default_rng(1)
    for step in (1e-3, 1e-4, 1e-5):
        V = res.u[0] + step * rng.normal(size=(200, 6))
        V /= np.linalg.norm(V, axis=1, keepdims=True)
        assert A.margins(D, V, rho)[0].min(axis=1).max() <= res.value[0] + 1e-13 * P.scale


def test_sqp_does_not_stall_on_a_stale_model():
    # wedge at rho 0.1, from the pipeline's best screened start: with the multipliers of the last good
    # step only, the subproblem (nearly linear, ill-conditioned) failed again and again at the start
    # point until the radius floor (23 iterations, unconverged, the joint solver took over).  Now it
    # converges, to the value the joint solver (graspkit._alg1_joint, an independent local method)
    # reaches from there, and the point is a local maximum
    from graspkit import _alg1_joint as J

    gf = load_grasp_file(EXAMPLES / "wedge.yaml")
    rho = 0.1
    _, P, D = _problem(gf, rho)
    seen = []

    def spy(D_, U0, *a, **k):
        seen.append(np.array(U0))
        return sqp(D_, U0, *a, **k)

    sqp = A.sqp
    A.sqp = spy
    try:
        R.zeta_star(gf, rho)
    finally:
        A.sqp = sqp
    start = seen[0][:1]  # the best screened start
    res = A.sqp(D, start, rho, P.scale)
    assert res.converged[0] and res.iterations[0] <= 10
    ref = J.joint_maximize_many(R._joint(P), start, A.margins(D, start, rho)[1], rho, P.scale)[0]
    ref_value = A.margins(D, ref.u[None], rho)[0].min()
    assert ref_value == pytest.approx(-0.0591264540, abs=1e-9)
    assert res.value[0] == pytest.approx(ref_value, abs=1e-9)
    V = res.u[0] + 1e-4 * np.random.default_rng(1).normal(size=(200, 6))
    V /= np.linalg.norm(V, axis=1, keepdims=True)
    assert A.margins(D, V, rho)[0].min(axis=1).max() <= res.value[0] + 1e-12 * P.scale


def test_sqp_converged_ends_are_local_maxima_from_random_starts():
    # every end the SQP flags converged, from 48 random starts on three seeded grasps and the wedge,
    # is a local maximum: no random nearby unit motion (400 at each of three distances) has a larger
    # min_i g_i.  Before the check of the predicted gain's sign, a lane whose subproblem was lost to
    # rounding (gain ~ -1e9) was flagged converged at a point with an ascent direction (first-order
    # residual ~1 x scale): on grasp 36 at rho 0.5, 4 of these 48 ends, on 36 at 1.5, 3
    checked = 0
    wedge = load_grasp_file(EXAMPLES / "wedge.yaml")
    rng = np.random.default_rng(1)
    for index, rho in ((36, 0.5), (36, 1.5), (30, 0.5), ("wedge", 1.0), ("wedge", 4.0)):
        _, P, D = _problem(wedge if index == "wedge" else seeded_planar_face_grasp(index), rho)
        U = np.random.default_rng(0).normal(size=(48, 6))
        res = A.sqp(D, U / np.linalg.norm(U, axis=1, keepdims=True), rho, P.scale)
        for j in np.flatnonzero(res.converged):
            for step in (1e-3, 1e-4, 1e-5):
                V = res.u[j] + step * rng.normal(size=(400, 6))
                V /= np.linalg.norm(V, axis=1, keepdims=True)
                assert A.margins(D, V, rho)[0].min(axis=1).max() <= res.value[j] + 1e-12 * P.scale, (index, rho, j)
            checked += 1
    assert checked >= 5


def _qp_by_supports(g, K):
    """min over the simplex of g.l + l.K.l / 2 by enumeration: the KKT point of every support, kept
    when feasible, the lowest objective wins (the optimum is the KKT point of its own support)."""
    k = len(g)
    best, arg = np.inf, None
    for mask in range(1, 2 ** k):
        S = [i for i in range(k) if mask >> i & 1]
        M = np.zeros((len(S) + 1, len(S) + 1))
        M[:-1, :-1], M[:-1, -1], M[-1, :-1] = K[np.ix_(S, S)], -1.0, 1.0
        sol = np.linalg.lstsq(M, np.concatenate([-g[S], [1.0]]), rcond=None)[0]
        if np.all(sol[:-1] >= -1e-12):
            lam = np.zeros(k)
            lam[S] = np.maximum(sol[:-1], 0.0) / np.maximum(sol[:-1], 0.0).sum()
            obj = g @ lam + 0.5 * lam @ K @ lam
            if obj < best:
                best, arg = obj, lam
    return best, arg


@pytest.mark.parametrize("k", [3, 5, 7, 8])
def test_simplex_qp_against_support_enumeration(k):
    """The dual subproblem of the SQP (a quadratic over the simplex, K of rank 5 as p B^-1 p^T) from
    random guessed supports equals the enumeration of every support.  Before the start phase was
    fixed (it kept the KKT point of the support before its last drop, after 3 drops), 0.1-0.2 % of
    such rows ended up to 0.06 above the optimum."""
    rng = np.random.default_rng(k)
    N = 6
    worst = 0.0
    for _ in range(40):
        g = rng.normal(size=(N, k))
        Pm = rng.normal(size=(N, 5, k))
        K = np.swapaxes(Pm, 1, 2) @ Pm
        guess = rng.random((N, k)) < 0.6
        lam, tau = A._simplex_qp(g, K, guess)
        assert np.all(lam >= 0) and np.allclose(lam.sum(axis=1), 1.0)
        for n in range(N):
            ref, _ = _qp_by_supports(g[n], K[n])
            obj = g[n] @ lam[n] + 0.5 * lam[n] @ K[n] @ lam[n]
            worst = max(worst, obj - ref)
            # tau: the common value of g + K lambda on the support, minimal over the simplex
            on = lam[n] > 1e-9
            assert np.allclose((g[n] + K[n] @ lam[n])[on], tau[n], atol=1e-8)
            assert np.all(g[n] + K[n] @ lam[n] >= tau[n] - 1e-8)
    assert worst <= 1e-10


@pytest.mark.parametrize("index", ["wedge", 0, 5, 9])
def test_upper_bounds_and_pruned_screen(index):
    """margin_upper_bounds is >= the exact inner maximum (brute force over the disc) and equals it for
    frictionless contacts; the screen that skips candidates whose bound is below its last choice picks
    the same starts as screening every candidate."""
    src = load_grasp_file(EXAMPLES / "wedge.yaml") if index == "wedge" else seeded_planar_face_grasp(index)
    for rho in (0.5, 2.5):
        _, P, D = _problem(src, rho)
        U = R._sphere_sample(60, np.random.default_rng(7))
        ub = A.margin_upper_bounds(D, U, rho)
        B = _brute(D, U, rho)
        G, _ = A.margins(D, U, rho)
        assert np.all(ub >= G - 1e-12 * P.scale) and np.all(ub >= B - 1e-12 * P.scale)
        fl = D.code == 0
        assert np.allclose(ub[:, fl], G[:, fl], atol=1e-12 * P.scale)
        pool = R._sphere_sample(1500, np.random.default_rng(20050404))
        Gs, _ = A.margins(D, pool, rho, R._SCREEN_GRID, R._SCREEN_NEWTON)
        full = R._distinct_best(pool, Gs.min(axis=1), np.arange(len(pool)), 4)
        assert R._screen(P, pool, rho, 4) == full


def test_soft_linear_kink_inside_the_disc_closed_form():
    """SFCl whose maximiser is inside the disc on its kink circle (mu q = mu_s |s|): g_i = a0 +
    (a2 b1 - a1 b2)/s + (mu_s/mu)|a| - mu_s|s| is smooth there; its closed-form gradient and Hessian
    equal finite differences of the exact inner maximum."""
    grasp = seeded_planar_face_grasp(14)
    rho = 2.5
    _, P, D = _problem(grasp, rho)
    U = R._sphere_sample(3000, np.random.default_rng(11))
    G, X = A.margins(D, U, rho)
    C = A.coefficients(D, U)
    a0, a1, a2, b1, b2, s = C
    inside = (X ** 2).sum(-1) < rho * rho * (1 - 1e-6)
    e1, e2 = b1 - s * X[..., 1], b2 + s * X[..., 0]
    kink = (D.code == 3) & inside & (np.abs(np.sqrt(D.alpha * (e1 * e1 + e2 * e2)) - D.spin_l * np.abs(s)) <= 1e-9)
    rows, cols = np.nonzero(kink)
    assert len(rows) >= 3
    closed = a0 + (a2 * b1 - a1 * b2) / s + D.spin_l / np.sqrt(np.where(D.alpha > 0, D.alpha, 1)) * np.hypot(a1, a2) - D.spin_l * np.abs(s)
    assert np.allclose(G[rows, cols], closed[rows, cols], atol=1e-12 * P.scale)
    for n, i in list(zip(rows, cols))[:3]:
        grad, hess, smooth = A.margin_derivatives(D, U[n][None], X[n][None], rho)
        assert smooth[0, i]
        fg, fh = _fd(D, U[n], rho)
        assert np.abs(grad[0, i] - fg[i]).max() <= 1e-6 * P.scale
        assert np.abs(hess[0, i] - fh[i]).max() <= 1e-3 * max(1.0, float(np.abs(hess[0, i]).max()))
