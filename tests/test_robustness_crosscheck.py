"""Independent cross-checks of graspkit.robustness (paper 003, Algorithms 1-3) on planar faces.

* the inner maximisation over a disc against the conic solver Clarabel (the ``test`` extra) on seeded
  random motions, for all four contact models;
* zeta* against dense brute force (random motions and a grid over every disc);
* the global optimum from 20 seeds;
* the kappa -> infinity limit against a direct frictionless computation by linear programming;
* invariants: rigid motion and change of unit, monotonicity in rho and kappa.
"""

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.optimize import linprog, minimize

from graspkit.contact_regions import contact_regions
from graspkit.grasp import Grasp
from graspkit.robustness import _margins, _problem, rho_s, rho_s_curve, zeta_star

clarabel = pytest.importorskip("clarabel", reason="clarabel is in the test extra")


def _inner_clarabel(P, i, u, rho):
    """max over ||x|| <= rho of zeta_i(u, r0 + x1 o + x2 t), an SOCP in z = (x1, x2, t)."""
    eps, phi = u[:3], u[3:]
    n, o, t = P.n[i], P.o[i], P.t[i]
    d0 = eps + np.cross(phi, P.r0[i])
    a0, b1, b2, s = d0 @ n, d0 @ o, d0 @ t, phi @ n
    a1, a2 = -(phi @ t), phi @ o
    mu, ms, code = P.mu[i], P.mu_s[i], P.code[i]
    rows, rhs, cones = [], [], []
    # disc: (rho, x1, x2) in SOC
    rows += [[0, 0, 0], [-1, 0, 0], [0, -1, 0]]
    rhs += [rho, 0, 0]
    cones.append(clarabel.SecondOrderConeT(3))
    lin = [-a1, -a2, 1.0]  # a0 + a.x - t = rhs - row.z
    if code == 0:
        rows.append(lin)
        rhs.append(a0)
        cones.append(clarabel.NonnegativeConeT(1))
    elif code in (1, 2):
        rows += [lin, [0, mu * s, 0], [-mu * s, 0, 0]]
        rhs += [a0, mu * b1, mu * b2]
        k = 3
        if code == 2:
            rows.append([0, 0, 0])
            rhs.append(ms * s)
            k = 4
        cones.append(clarabel.SecondOrderConeT(k))
    else:  # soft linear: two cones
        rows += [lin, [0, mu * s, 0], [-mu * s, 0, 0], lin]
        rhs += [a0, mu * b1, mu * b2, a0 - ms * abs(s)]
        cones += [clarabel.SecondOrderConeT(3), clarabel.NonnegativeConeT(1)]
    A = sp.csc_matrix(np.array(rows, dtype=float))
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = 1e-11
    sol = clarabel.DefaultSolver(sp.csc_matrix((3, 3)), np.array([0, 0, -1.0]), A, np.array(rhs, dtype=float), cones, settings).solve()
    return sol.x[2]


def _mixed_grasp():
    """One contact of each model on planes of the wedge's geometry (seeded choice of frames)."""
    return Grasp.from_arrays(
        [(-25, 25, 15), (25, 25, 25), (-5, 0, 15), (0, 35 * np.sqrt(3), 15)],
        [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, -np.sqrt(3))],
        ["soft_elliptic", "hard", "frictionless", "soft_linear"],
        mu=[0.2, 0.3, None, 0.25],
        mu_spin=[0.2, None, None, 0.5],
    )


@pytest.mark.parametrize("rho", [0.7, 4.0])
def test_inner_max_against_clarabel(rho):
    g = _mixed_grasp()
    P = _problem(g, contact_regions(g), 1.0)
    rng = np.random.default_rng(7)
    U = rng.normal(size=(40, 6))
    U /= np.linalg.norm(U, axis=1, keepdims=True)
    U[:5, 3:] *= 1e-3  # nearly pure translations
    U[5:10, 3:] = np.outer(np.ones(5), [1.0, 0, 0]) * 0.1  # rotations about contact normals
    G, X = _margins(P, U, rho)
    for k in range(len(U)):
        for i in range(len(g)):
            ref = _inner_clarabel(P, i, U[k], rho)
            assert G[k, i] == pytest.approx(ref, abs=1e-7 * max(1.0, abs(ref))), (k, i)
    assert np.all(np.linalg.norm(X, axis=2) <= rho * (1 + 1e-12))


def test_zeta_star_against_brute_force(wedge):
    regs = contact_regions(wedge)
    rho = 1.5
    res = zeta_star(wedge, rho, regions=regs)
    P = _problem(wedge, regs, 1.0)
    # 1) the inner maximisation at u* against a fine polar grid on every disc
    ang = np.linspace(0, 2 * np.pi, 721)
    rad = np.linspace(0, rho, 121)
    x = np.stack(np.meshgrid(rad, ang), -1).reshape(-1, 2)
    pts = np.column_stack([x[:, 0] * np.cos(x[:, 1]), x[:, 0] * np.sin(x[:, 1])])
    from graspkit.robustness import _coefficients, _values

    C = _coefficients(P, res.motion[None])
    V = _values(P, C, np.broadcast_to(pts[:, 0], (1, 7, len(pts))), np.broadcast_to(pts[:, 1], (1, 7, len(pts))))
    brute = V.max(axis=2)[0]
    assert np.all(brute <= res.contact_margins + 1e-12)
    assert np.allclose(brute, res.contact_margins, atol=5e-6)
    # 2) brute force over motions, with the exact inner maxima (checked against Clarabel above):
    #    20000 seeded random unit motions (rotations scaled down: the optimum is nearly a
    #    translation) and 8000 perturbations of u* at scales 1e-1 ... 1e-5.  None beats zeta*, and
    #    the nearest perturbations come within 1e-4 of it (u* is a maximum, and the largest found).
    rng = np.random.default_rng(11)
    U = np.column_stack([rng.normal(size=(20000, 3)), 0.05 * rng.normal(size=(20000, 3))])
    U /= np.linalg.norm(U, axis=1, keepdims=True)
    h = _margins(P, U, rho)[0].min(axis=1)
    assert h.max() <= res.zeta_star + 1e-12
    scales = np.repeat(10.0 ** -np.arange(1, 6), 1600)[:, None]
    V = res.motion + scales * rng.normal(size=(8000, 6))
    V /= np.linalg.norm(V, axis=1, keepdims=True)
    hv = _margins(P, V, rho)[0].min(axis=1)
    assert hv.max() <= res.zeta_star + 1e-12
    assert hv.max() >= res.zeta_star - 1e-4  # a kink: the decrease is linear in the step (1e-5)


def test_global_optimum_20_seeds(wedge):
    regs = contact_regions(wedge)
    ref = None
    for seed in range(20):
        r = zeta_star(wedge, 3.0, regions=regs, seed=seed, samples=300, random_starts=300)
        if ref is None:
            ref = r
        assert r.zeta_star == pytest.approx(ref.zeta_star, abs=1e-8), seed
        assert np.allclose(r.motion, ref.motion, atol=1e-5), seed
    assert ref.zeta_star == pytest.approx(1.8513e-2, abs=5e-7)  # Table 1, loop 2


def _lp_limit(grasp: Grasp, upper: float) -> float:
    """rho^s of the frictionless grasp by linear programming: for frictionless contacts on planes,
    max over R_i of zeta_i = c_i.u + rho |n_i x phi|, so for a fixed rotation phi (|phi| = 1, by
    homogeneity) the smallest rho admitting a consistent motion is the LP
    min rho s.t. n_i.eps + |n_i x phi| rho >= -(r_i x n_i).phi; then minimise over phi in S^2."""
    n = grasp.normals
    r = grasp.positions

    def lp(phi):
        phi = phi / np.linalg.norm(phi)
        w = np.linalg.norm(np.cross(n, phi), axis=1)
        A = -np.column_stack([n, w])
        b = np.einsum("ij,j->i", np.cross(r, n), phi)
        res = linprog([0, 0, 0, 1], A_ub=A, b_ub=b, bounds=[(None, None)] * 3 + [(0, upper)], method="highs")
        return res.fun if res.status == 0 else upper

    k = np.arange(800) + 0.5
    z = 1 - 2 * k / 800
    a = np.pi * (3 - np.sqrt(5)) * k
    grid = np.column_stack([np.sqrt(1 - z * z) * np.cos(a), np.sqrt(1 - z * z) * np.sin(a), z])
    vals = np.array([lp(p) for p in grid])
    best = upper
    for j in np.argsort(vals)[:5]:
        res = minimize(lambda p: lp(p), grid[j], method="Nelder-Mead", options={"xatol": 1e-10, "fatol": 1e-12, "maxiter": 2000})
        best = min(best, res.fun)
    return best


FAST = dict(samples=600, random_starts=100, n_polish=3)


@pytest.fixture(scope="module")
def curve():
    from conftest import wedge_grasp

    g = wedge_grasp()
    return g, rho_s_curve(g, kappas=[3.0, 1e4], upper=4.0, tol_rho=1e-8, **FAST)


def test_kappa_infinity_limit_against_lp(curve):
    # paper: |rho^s(kappa) - 1.3175| < 1e-4 for kappa > 1e4 (form closure).  The direct
    # frictionless value is 1.317353 (LP and graspkit agree to 1e-7), so the printed 1.3175 is
    # 1.5e-4 too high: the paper's bound holds only to 2e-4.
    wedge, c = curve
    ref = _lp_limit(wedge, 4.0)
    assert c.form_closure
    assert c.rho_s_limit == pytest.approx(ref, abs=1e-7)
    assert c.rho_s_limit == pytest.approx(1.317353, abs=1e-6)
    assert abs(c.rho_s_limit - 1.3175) < 2e-4
    # a large kappa approaches the limit from above (rho^s is non-increasing in kappa)
    assert c.rho_s_limit - 1e-7 <= c.rho_s[1] <= c.rho_s_limit + 1e-3


def test_rho_s_non_increasing_in_kappa(curve):
    _, c = curve
    # rho^s(1) = 2.5 (Example 1, test_robustness_paper) >= rho^s(3) >= rho^s(1e4) >= the limit
    assert 2.5 + 1e-8 >= c.rho_s[0] >= c.rho_s[1] - 1e-8
    assert c.rho_s[1] >= c.rho_s_limit - 1e-7


def test_invariants_rigid_motion_and_units(wedge):
    th = 0.7
    R = np.array([[np.cos(th), -np.sin(th), 0], [np.sin(th), np.cos(th), 0], [0, 0, 1]]) @ np.array(
        [[1, 0, 0], [0, np.cos(0.3), -np.sin(0.3)], [0, np.sin(0.3), np.cos(0.3)]]
    )
    p = np.array([12.0, -40.0, 7.0])
    kw = FAST
    base = 2.5  # Example 1 (test_robustness_paper.test_rho_s_direct_agrees)
    moved = rho_s(wedge.moved(R, p), upper=4.0, tol_rho=1e-5, **kw).rho_s
    scaled = rho_s(wedge.moved(np.eye(3), np.zeros(3), scale=10.0), upper=40.0, tol_rho=1e-4, **kw).rho_s  # mm -> 0.1 mm
    assert moved == pytest.approx(base, abs=2e-5)
    assert scaled == pytest.approx(10 * base, abs=2e-4)


def test_zeta_star_monotone(wedge):
    regs = contact_regions(wedge)
    z = [zeta_star(wedge, r, regions=regs, **FAST).zeta_star for r in (0.0, 1.0, 2.0, 3.5)]
    assert np.all(np.diff(z) > 0)  # zeta* non-decreasing in rho (strictly here)
    zk = [zeta_star(wedge, 1.0, k, regions=regs, **FAST).zeta_star for k in (1.0, 2.0, 5.0)]
    assert np.all(np.diff(zk) >= -1e-12)  # and in kappa


def test_not_force_closure_and_degenerate():
    # two opposed hard fingers with small friction on a box: not force-closure at rho = 0, rho^s = 0
    g = Grasp.from_arrays([(0, 0, 1), (0, 0, -1)], [(0, 0, -1), (0, 0, 1)], "hard", mu=0.2)
    assert not zeta_star(g, 0.0).force_closure
    r = rho_s(g, upper=1.0)
    assert r.rho_s == 0.0 and not r.limited_by_rho_U
    with pytest.raises(ValueError, match="upper"):
        rho_s(g)  # unbounded planes: an upper end is required
    with pytest.raises(ValueError, match="method"):
        rho_s(g, upper=1.0, method="newton")
    with pytest.raises(ValueError, match="kappa"):
        zeta_star(g, 0.0, 0.5)
    with pytest.raises(ValueError, match="rho"):
        zeta_star(g, -1.0)
