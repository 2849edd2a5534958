"""The certified bracket of the structural rho^s (graspkit._rho_s_bound: branch and bound over caps).

* the caps: the icosahedral triangles and their 4-way splits are covered by their circumscribed caps;
* soundness of a cap's lower bound: never above v at many directions of the cap (structural solver, and
  Clarabel written from the definitions, eqs. 12-14), and equal to the optimum of the same relaxation
  solved by Clarabel (the relaxation built here column by column from the definitions); the Lipschitz
  relaxation is never sharper than the shared one; the closed-form screen is a valid bound too;
* Example 1 (paper 003): the bracket contains rho^s = 2.5 and is within rtol; its upper end is attained;
* the seeded random planar-face grasps of tests/test_rho_s_structural.py (graspkit.testing): the bracket
  contains the value of a search 10 times denser (4000 + 240 per circle, 12 local solves), the lower end
  is never above an attained value.  Grasp 17, where the default search returns 1.598 and the dense one
  1.3885: the minimum is a degenerate motion (a rotation about an axis through two moved hard contacts,
  delta_i = 0) that no strictly feasible point attains; the bracket closes on it, about 0.748, and
  Clarabel agrees at the returned direction.
"""

import numpy as np
import pytest
import scipy.sparse as sp

from graspkit import _rho_s_bound as bd
from graspkit import _rho_s_structural as st
from graspkit.contact_regions import contact_regions
from graspkit.robustness import _problem
from graspkit.testing import attained_zeta, seeded_planar_face_grasp

clarabel = pytest.importorskip("clarabel", reason="clarabel is in the test extra")


def _data(grasp, regions=None):
    P = _problem(grasp, regions if regions is not None else contact_regions(grasp), 1.0)
    return P, st.structural_data(P.r0, P.n, P.o, P.t, P.code, P.mu, P.mu_s)


def _points_in_cap(c, alpha, k, rng):
    """k directions uniformly spread over the cap (centre c, angular radius alpha), plus its rim."""
    B = st.tangent_basis(c[None])[0]
    r = alpha * np.sqrt(rng.uniform(size=k))
    r[: k // 8] = alpha
    th = rng.uniform(0, 2 * np.pi, k)
    return np.cos(r)[:, None] * c + np.sin(r)[:, None] * (np.cos(th)[:, None] * B[:, 0] + np.sin(th)[:, None] * B[:, 1])


def _solve_clarabel(q, rows, consts, cones):
    """min q.z s.t. rows z + consts in the cones (a list of (kind, dim)); the optimum (inf when infeasible)."""
    A = -np.array(rows)
    b = np.array(consts)
    kinds = [clarabel.SecondOrderConeT(d) if k == "soc" else clarabel.NonnegativeConeT(d) for k, d in cones]
    s = clarabel.DefaultSettings()
    s.verbose = False
    s.tol_gap_abs = s.tol_gap_rel = s.tol_feas = 1e-10
    n = len(q)
    sol = clarabel.DefaultSolver(sp.csc_matrix((n, n)), np.asarray(q, float), sp.csc_matrix(A), b, kinds, s).solve()
    if "Infeasible" in str(sol.status):
        return np.inf
    assert str(sol.status).endswith("Solved"), sol.status
    return float(np.dot(q, sol.x))


def _zeta_cones(D, f, i, rows, consts, cones):
    """Append the cone(s) of zeta_i >= 0 for the affine (d_n, d_o, d_t, d_s) = f(z), given as a function."""
    n = f.n
    f0 = f(np.zeros(n))
    cols = np.array([f(e) - f0 for e in np.eye(n)]).T  # (4, n): the affine map, evaluated column by column
    dn, do, dt, ds = [(f0[k], cols[k]) for k in range(4)]
    mu = D.mu[i]
    if D.spin_lin[i]:
        parts = [dn, (mu * do[0], mu * do[1]), (mu * dt[0], mu * dt[1])]
        for sg in (1.0, -1.0):
            rows.append(dn[1] - sg * D.lin_mu_s[i] * ds[1])
            consts.append(dn[0] - sg * D.lin_mu_s[i] * ds[0])
            cones.append(("lin", 1))
    else:
        ms = D.soc_mu_s[i]
        parts = [dn, (mu * do[0], mu * do[1]), (mu * dt[0], mu * dt[1]), (ms * ds[0], ms * ds[1])]
    for c0, row in parts:
        rows.append(row)
        consts.append(c0)
    cones.append(("soc", len(parts)))


def shared_relaxation_clarabel(D, c, alpha):
    r"""The shared relaxation of the cap (c, alpha), from its definition: z = (eps, w, t, x_i, p_i),
    delta_i = eps + (c + B w) x R0_i + c x X_i + p_i, s_i = (c + B w).n_i, |w| <= tan(alpha),
    |x_i| <= t, |p_i| <= tan(alpha) t; min t (scaled units)."""
    m = D.m
    n = 6 + 5 * m
    B = st.tangent_basis(c[None])[0]
    ta = np.tan(alpha)
    rows, consts, cones = [], [], []
    for i in range(m):
        def f(z, i=i):
            eps, w, x, p = z[0:3], z[3:5], z[6 + 2 * i:8 + 2 * i], z[6 + 2 * m + 3 * i:9 + 2 * m + 3 * i]
            phi = c + B @ w
            X = x[0] * D.o[i] + x[1] * D.t[i]
            delta = eps + np.cross(phi, D.R0[i]) + np.cross(c, X) + p
            return np.array([delta @ D.n[i], delta @ D.o[i], delta @ D.t[i], phi @ D.n[i]])
        f.n = n
        _zeta_cones(D, f, i, rows, consts, cones)
        e = np.eye(n)
        for row in (e[5], e[6 + 2 * i], e[7 + 2 * i]):
            rows.append(row)
            consts.append(0.0)
        cones.append(("soc", 3))
        rows.append(ta * e[5])
        consts.append(0.0)
        for k in range(3):
            rows.append(e[6 + 2 * m + 3 * i + k])
            consts.append(0.0)
        cones.append(("soc", 4))
    e = np.eye(n)
    rows += [np.zeros(n), e[3], e[4]]
    consts += [ta, 0.0, 0.0]
    cones.append(("soc", 3))
    return _solve_clarabel(e[5], rows, consts, cones)


def v_clarabel_scaled(D, phi, cap):
    """v(phi) (scaled units) from the definitions: z = (eps, t, x_i), delta_i = eps + phi x (R0_i + X_i)."""
    m = D.m
    n = 4 + 2 * m
    rows, consts, cones = [], [], []
    e = np.eye(n)
    for i in range(m):
        def f(z, i=i):
            X = z[4 + 2 * i] * D.o[i] + z[5 + 2 * i] * D.t[i]
            delta = z[0:3] + np.cross(phi, D.R0[i] + X)
            return np.array([delta @ D.n[i], delta @ D.o[i], delta @ D.t[i], phi @ D.n[i]])
        f.n = n
        _zeta_cones(D, f, i, rows, consts, cones)
        for row in (e[3], e[4 + 2 * i], e[5 + 2 * i]):
            rows.append(row)
            consts.append(0.0)
        cones.append(("soc", 3))
    rows.append(-e[3])
    consts.append(cap)
    cones.append(("lin", 1))
    return _solve_clarabel(e[3], rows, consts, cones)


# ----------------------------------------------------------------------------- caps


def test_caps_cover_the_sphere_and_their_triangles():
    rng = np.random.default_rng(0)
    T = bd.icosahedron()
    for level in range(3):
        c, al = bd.triangle_caps(T)
        assert al.max() < np.pi / 2
        P = rng.normal(size=(3000, 3))
        P /= np.linalg.norm(P, axis=1, keepdims=True)
        ang = np.arccos(np.clip(P @ c.T, -1, 1))
        assert (ang <= al[None]).any(1).all()  # the caps cover the sphere
        # points of each triangle (normalised convex combinations) lie in its cap and in a child's cap
        kids = bd.split_triangles(T)
        kc, ka = bd.triangle_caps(kids)
        wts = rng.dirichlet(np.ones(3), size=40)
        for j in range(0, len(T), max(1, len(T) // 20)):
            q = wts @ T[j]
            q /= np.linalg.norm(q, axis=1, keepdims=True)
            assert (np.arccos(np.clip(q @ c[j], -1, 1)) <= al[j]).all()
            kid = slice(4 * j, 4 * j + 4)
            assert (np.arccos(np.clip(q @ kc[kid].T, -1, 1)) <= ka[kid][None]).any(1).all()
        T = kids


# ----------------------------------------------------------------------------- soundness of the cap bounds


@pytest.mark.parametrize("index", [7, 17, 23, 31])
def test_cap_lower_bound_sound(index):
    g = seeded_planar_face_grasp(index)
    _, D = _data(g)
    cap = 10.0 / D.L
    rng = np.random.default_rng(index)
    c = rng.normal(size=(5, 3))
    c /= np.linalg.norm(c, axis=1, keepdims=True)
    al = np.array([0.4, 0.1, 0.02, 0.004, 0.0008])
    shared = bd.cap_lower_bound(D, c, al, gap_tol=1e-9)
    lip = bd.cap_lower_bound(D, c, al, relaxation="lipschitz", gap_tol=1e-9)
    screen = bd.cap_screen(D, c, 2 * np.sin(al / 2))
    assert np.isfinite(shared.lower).all() and np.isfinite(lip.lower).all()
    assert (shared.primal - shared.lower <= 1e-8).all()  # solved to its own gap: an attained relaxed value
    assert (lip.lower <= shared.lower + 1e-7).all()  # the shared relaxation is the sharper
    for j in range(len(c)):
        # the same relaxation solved by Clarabel from its definition: the certificate is its optimum
        ref = shared_relaxation_clarabel(D, c[j], al[j])
        assert shared.lower[j] <= ref + 1e-9 and shared.lower[j] >= ref - 1e-6, (j, shared.lower[j], ref)
        # brute force: v at many directions of the cap (structural solver where it was not relaxed,
        # Clarabel at a few) is never below the bound
        P = _points_in_cap(c[j], al[j], 160, rng)
        sol = st.solve_v(D, P, cap)
        exact = (sol.relax == 0) & np.isfinite(sol.v)
        bound = max(shared.lower[j], lip.lower[j], screen[j])
        assert (sol.v[exact] >= bound - 1e-9).all(), (j, sol.v[exact].min(), bound)
        for phi in P[:: 40]:
            assert v_clarabel_scaled(D, phi, cap) >= bound - 1e-8


def test_warm_started_bound_is_the_same():
    # the bound started from a point of v(c) (as in the search) equals the cold one to the gap
    g = seeded_planar_face_grasp(12)
    _, D = _data(g)
    rng = np.random.default_rng(1)
    c = rng.normal(size=(6, 3))
    c /= np.linalg.norm(c, axis=1, keepdims=True)
    al = np.full(6, 0.01)
    t, lo, e, x = bd.exact_v(D, c, 10.0 / D.L)
    ok = np.isfinite(t)
    assert ok.sum() >= 4
    assert np.allclose(t[ok], lo[ok], atol=1e-8)
    cold = bd.cap_lower_bound(D, c, al, gap_tol=1e-10)
    warm = bd.cap_lower_bound(D, c, al, gap_tol=1e-10, warm=(e, x, ok))
    assert np.allclose(cold.lower, warm.lower, atol=3e-10)
    assert (warm.lower <= t + 1e-12).all()  # the cap contains its centre


# ----------------------------------------------------------------------------- Example 1 and random grasps


def _check_attained(grasp, P, res):
    u = np.concatenate([res.eps, res.phi])
    pos = P.r0 + res.x[:, 0:1] * P.o + res.x[:, 1:2] * P.t
    assert np.hypot(res.x[:, 0], res.x[:, 1]).max() <= res.upper * (1 + 1e-12)
    assert attained_zeta(grasp, u, pos).min() >= -1e-9 * np.linalg.norm(u) * P.scale


def test_wedge_bracket():
    from pathlib import Path

    from graspkit.spec import load_grasp_file

    gf = load_grasp_file(Path(__file__).resolve().parents[1] / "examples" / "wedge.yaml")
    g = gf.require_grasp("robustness")
    P, D = _data(g, contact_regions(gf))
    res = bd.certify(D, 1.05 * 4.0 / D.L, rtol=1e-2)
    assert res.converged
    assert res.lower <= 2.5 <= res.upper + 1e-9  # rho^s = 2.5 exactly (zeta*(2.5) = 0, Table 1)
    assert res.upper - res.lower <= 1e-2 * res.upper
    assert res.upper == pytest.approx(2.5, abs=1e-4)
    _check_attained(g, P, res)


# a search 10 times denser (st.search(D, 1.05 * 10 / D.L, samples=4000, circle_points=240, n_local=12)),
# computed once: the first 15 force-closure grasps of the seeded stream
DENSE = {7: 2.8958510, 12: 0.7415185, 17: 1.3885018, 20: 2.6701873, 22: 2.5396209, 23: 0.7169724, 24: 1.5956647,
         28: 2.1409082, 29: 2.6564500, 30: 2.1655016, 31: 4.0113896, 33: 2.2568178, 35: 2.8464804, 37: 2.8463208,
         39: 0.8260532}


@pytest.mark.parametrize("index", sorted(set(DENSE) - {17}))
def test_random_grasp_bracket(index):
    g = seeded_planar_face_grasp(index)
    P, D = _data(g)
    cap = 1.05 * 10.0 / D.L
    base = st.search(D, cap)
    rtol = 5e-2
    res = bd.certify(D, cap, rtol=rtol)
    assert res.converged and res.upper - res.lower <= rtol * res.upper
    assert res.lower <= DENSE[index] + 1e-6 <= res.upper + 2e-6  # contains the dense search's value
    for _, v in base.candidates:  # never above an attained value
        assert res.lower <= v
    _check_attained(g, P, res)


def test_grasp17_degenerate_minimum():
    # The search without its step 6 returns 1.202 (1.598 before the joint solve's line search took several
    # trial steps per call: its creeping iteration towards the degenerate point depends on rounding) and the
    # dense one 1.3885; the true minimum is a degenerate motion: a rotation about an axis through two moved
    # hard contacts (delta_i = 0, zeta_i = 0 exactly), which no strictly feasible point attains, so both
    # structural searches miss it.  The bracket closes on it.
    g = seeded_planar_face_grasp(17)
    P, D = _data(g)
    cap = 1.05 * 10.0 / D.L
    rtol = 5e-2
    res = bd.certify(D, cap, rtol=rtol)
    assert res.converged and res.upper - res.lower <= rtol * res.upper
    assert res.upper <= 0.7593 < min(DENSE[17], st.search(D, cap, polish_starts=False).value)  # without step 6
    _check_attained(g, P, res)
    # Clarabel at the returned direction, from the definitions: v(phi) lies in the bracket
    v_ref = v_clarabel_scaled(D, res.phi, cap) * D.L
    assert res.lower <= v_ref <= res.upper + 1e-6
    # and at a degenerate direction found on the way (two contacts on the axis): 1.1024, above the bound
    phi = np.array([0.7430682, -0.6542532, -0.1407209])
    assert v_clarabel_scaled(D, phi / np.linalg.norm(phi), cap) * D.L == pytest.approx(1.1024, abs=2e-3)


def test_axis_motion_is_attained():
    # the motions keeping contacts on the rotation axis are consistent: zeta_i = 0 on the axis contacts
    g = seeded_planar_face_grasp(17)
    P, D = _data(g)
    phi = np.array([[0.7430682, -0.6542532, -0.1407209]])
    phi /= np.linalg.norm(phi)
    S = np.array([False, True, False, True])
    t, e, x = bd.axis_v(D, phi, S, 10.0 / D.L)
    assert t[0] * D.L == pytest.approx(v_clarabel_scaled(D, phi[0], 10.0 / D.L) * D.L, abs=1e-6)
    z = bd.zeta_scaled(D, e, phi, x)[0]
    assert np.abs(z[S]).max() <= 1e-12 and z.min() >= -1e-12


# the certified brackets of H3's branch and bound (bd.certify(D, cap, rtol=1e-4), original units)
BRACKETS = {17: (0.7477587461810016, 0.7478274226309094), 23: (0.716934586327863, 0.7169787583007592)}


@pytest.mark.parametrize("index", sorted(BRACKETS))
def test_default_search_reaches_the_certified_bracket(index):
    # Grasp 17: the minimum keeps two hard contacts on the rotation axis (the search's pair-axis
    # candidates, polished with both held on the axis); grasp 23: the joint local solve of the best
    # candidate stalls at 0.73759 and the SLSQP polish finishes it.  The default search lands in the
    # bracket (to its rtol 1e-4) with an attained value (zeta_i >= 0 recomputed at explicit positions).
    g = seeded_planar_face_grasp(index)
    P, D = _data(g)
    res = st.search(D, 1.05 * 10.0 / D.L)
    lo, hi = BRACKETS[index]
    assert lo - 1e-4 * hi <= res.value <= hi + 1e-4 * hi, res.value
    assert res.refined
    u = np.concatenate([res.eps, res.phi])
    pos = P.r0 + res.x[:, 0:1] * P.o + res.x[:, 1:2] * P.t
    assert np.hypot(res.x[:, 0], res.x[:, 1]).max() <= res.value * (1 + 1e-12)
    assert attained_zeta(g, u, pos).min() >= -1e-12 * np.linalg.norm(u) * P.scale


@pytest.mark.parametrize("index", [17, 23])
def test_degenerate_minimum_does_not_depend_on_the_contact_order(index):
    # rho^s is a property of the grasp, not of the order its contacts are listed in.  Step 6 of the
    # search solved each pair's axis in one sense of rotation only (from the first listed contact to
    # the second): grasp 17 with its contacts reversed gave 1.0084 (after a Brent fallback, 16 s) for
    # the certified 0.7478 (bracket [0.74776, 0.74783], see above); both senses are tried now
    from graspkit import Grasp
    from graspkit.robustness import rho_s

    g = seeded_planar_face_grasp(index)
    fwd = rho_s(g, upper=10.0).rho_s
    rev = rho_s(Grasp(list(g.contacts)[::-1]), upper=10.0).rho_s
    assert rev == pytest.approx(fwd, rel=1e-9)
    assert fwd == pytest.approx({17: 0.7478209, 23: 0.7169724}[index], abs=2e-7)


def test_axis_socp_line_search_warns_nothing():
    """The axis SOCPs of the structural search's step 6 (axis_v, via zeta_star's structural seed) try line-search
    steps far outside the cones, whose barrier overflows to +inf and which are rejected: no RuntimeWarning
    reaches the user (seeded grasp 87 at rho 2.5 printed 18 of them), and the answer is attained."""
    import warnings

    from graspkit import robustness

    g = seeded_planar_face_grasp(87)
    robustness._SEED_CACHE.clear()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = robustness.zeta_star(g, 2.5)
    assert [w for w in caught if issubclass(w.category, RuntimeWarning)] == []
    z = attained_zeta(g, res.motion, res.worst_contacts)
    assert z.min() == pytest.approx(res.zeta_star, abs=1e-9)
