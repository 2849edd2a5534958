"""Ferrari-Canny epsilon and least friction (graspkit.metrics) against independent computations.

* epsilon: a direct scipy ConvexHull of wrenches built here (own torque code, the documented edge
  placement) to 1e-9; outside the hull, the distance from a clarabel second-order-cone program;
  invariants; the peer's defects (unsigned epsilon, frame-dependent torque scale, failures as 0).
* mu_min: analytic values of symmetric grasps, bisection on mu with the exact-cone conic reference
  (graspkit.testing.reference_force_closure), force_closure at kappa around mu / mu_min, invariants.
"""

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from graspkit.batch import batch_force_closure
from graspkit.closure import force_closure
from graspkit.errors import SpecError
from graspkit.grasp import Grasp
from graspkit.metrics import epsilon, mu_min
from graspkit.testing import random_rotation, reference_force_closure


def sphere_grasps(seed, n, m, noise=0.3):
    rng = np.random.default_rng(seed)
    p = rng.normal(size=(n, m, 3))
    p /= np.linalg.norm(p, axis=2, keepdims=True)
    return p, -p + noise * rng.normal(size=p.shape)


def edge_frame(pi, ni, center):
    """The documented edge placement: unit n, r = p - centre, o towards the centre in the tangent plane,
    t = n x o."""
    ni = ni / np.linalg.norm(ni)
    r = pi - center
    o = -r - (-r @ ni) * ni
    o /= np.linalg.norm(o)
    return ni, r, o, np.cross(ni, o)


def own_wrenches(p, n, mu, k, ts, center):
    rows = []
    for pi, ni in zip(p, n):
        ni, r, o, t = edge_frame(pi, ni, center)
        for j in range(k):
            th = 2 * np.pi * j / k
            f = ni + mu * (np.cos(th) * o + np.sin(th) * t)
            tau = np.array([r[1] * f[2] - r[2] * f[1], r[2] * f[0] - r[0] * f[2], r[0] * f[1] - r[1] * f[0]])
            rows.append(np.r_[f, ts * tau])
    return np.array(rows)


def clarabel_distance(W):
    import clarabel
    from scipy import sparse

    P, d = W.shape  # variables: lambda (P), t ; minimise t s.t. ||W^T lambda|| <= t, lambda >= 0, sum = 1
    c = np.r_[np.zeros(P), 1.0]
    A = np.zeros((1 + P + 1 + d, P + 1))
    b = np.zeros(A.shape[0])
    A[0, :P], b[0] = 1.0, 1.0
    A[1 : 1 + P, :P] = -np.eye(P)
    A[1 + P, P] = -1.0
    A[2 + P :, :P] = -W.T
    s = clarabel.DefaultSettings()
    s.verbose = False
    s.tol_gap_abs = s.tol_gap_rel = s.tol_feas = 1e-11
    cones = [clarabel.ZeroConeT(1), clarabel.NonnegativeConeT(P), clarabel.SecondOrderConeT(d + 1)]
    sol = clarabel.DefaultSolver(sparse.csc_matrix((P + 1, P + 1)), c, sparse.csc_matrix(A), b, cones, s).solve()
    return float(sol.x[-1])


# ----------------------------------------------------------------------------- epsilon


def test_epsilon_matches_direct_qhull_and_conic_distance():
    p, n = sphere_grasps(1, 60, 3)
    res = epsilon(p, n, "hard", 0.5, num_edges=8)
    inside = outside = 0
    for k in range(len(p)):
        c = p[k].mean(axis=0)
        ts = 1.0 / np.linalg.norm(p[k] - c, axis=1).max()
        assert res.torque_scale[k] == pytest.approx(ts, rel=1e-14)
        W = own_wrenches(p[k], n[k], 0.5, 8, ts, c)
        b = ConvexHull(W).equations[:, -1]
        if b.max() < -1e-9:  # origin inside: epsilon = nearest facet distance
            assert res.epsilon[k] == pytest.approx(-b.max(), abs=1e-9)
            inside += 1
        elif b.max() > 1e-9:  # outside: minus the Euclidean distance to the hull
            assert res.epsilon[k] == pytest.approx(-clarabel_distance(W), abs=1e-7)
            outside += 1
    assert inside >= 5 and outside >= 20


def test_epsilon_sign_brackets_exact_force_closure():
    # the k-edge cone lies inside the exact cone and contains the exact cone of mu cos(pi/k):
    # epsilon_k(mu) > 0 => force closure at mu; epsilon_k(mu / cos(pi/k)) <= 0 => not force closure.
    p, n = sphere_grasps(2, 80, 3)
    k = 6
    fc = batch_force_closure(p, n, "hard", 0.5)
    inner = epsilon(p, n, "hard", 0.5, num_edges=k).epsilon
    outer = epsilon(p, n, "hard", 0.5 / np.cos(np.pi / k), num_edges=k).epsilon
    assert np.all(fc.force_closure[inner > 1e-12])
    assert not np.any(fc.force_closure[outer < -1e-12])
    assert (inner > 0).sum() >= 3 and (outer < 0).sum() >= 30


def test_epsilon_signed_negative_when_not_force_closure():
    # the peer's ferrari_canny_L1 is positive for grasps that are not force-closure; here the sign
    # agrees with the exact verdict wherever the cone linearisation cannot change it.
    p, n = sphere_grasps(3, 60, 3)
    fc = batch_force_closure(p, n, "hard", 0.5 / np.cos(np.pi / 8))  # not FC even with the outer cone
    eps = epsilon(p, n, "hard", 0.5, num_edges=8).epsilon
    sel = ~fc.force_closure & ~fc.marginal
    # never positive; exactly 0 (within rounding) only where the origin lies on the hull's boundary
    # (two fingers squeezing while the third cannot push in their plane)
    assert np.all(eps[sel] <= 1e-12)
    assert (eps[sel] < -1e-3).sum() >= sel.sum() - 3 and sel.sum() >= 40


def test_epsilon_invariant_under_rigid_motion_and_unit_change_with_default_scale():
    p, n = sphere_grasps(4, 20, 4)
    base = epsilon(p, n, "hard", 0.6).epsilon
    R = random_rotation(np.random.default_rng(4))
    for scale in (1.0, 1000.0):
        moved = epsilon(scale * p @ R.T + np.array([5.0, -40.0, 300.0]), n @ R.T, "hard", 0.6).epsilon
        np.testing.assert_allclose(moved, base, atol=1e-9)


def test_dexnet_default_torque_scale_is_frame_dependent_ours_is_not():
    p, n = sphere_grasps(5, 10, 4)
    shift = np.array([3.0, 3.0, 3.0])
    ours = [epsilon(q, n, "hard", 0.6).epsilon for q in (p, p + shift)]
    np.testing.assert_allclose(ours[0], ours[1], atol=1e-9)
    # Dex-Net: 1 / median(max corner of the bounding box), torques about the frame origin
    dex = []
    for q in (p, p + shift):
        ts = 1.0 / np.median(1.0 + (q[0, 0] - p[0, 0]))  # the unit sphere's bounding-box max corner
        dex.append(np.array([epsilon(q[k], n[k], "hard", 0.6, torque_scale=ts, center=np.zeros(3)).epsilon[0]
                             for k in range(len(q))]))
    assert np.max(np.abs(dex[0] - dex[1])) > 1e-3


def test_epsilon_flat_hull_is_reported_not_zero_failure():
    # two opposed hard fingers: the wrench set has rank 5 in R^6 -> degenerate, epsilon = -distance = 0
    p = np.array([[1.0, 0, 0], [-1.0, 0, 0]])
    res = epsilon(p, -p, "hard", 0.5)
    assert res.degenerate[0] and res.epsilon[0] <= 0
    assert res.epsilon[0] == pytest.approx(0.0, abs=1e-12)  # the origin lies in the flat hull
    # three frictionless contacts that push the same way: flat, origin outside, epsilon < 0
    q = np.array([[0.0, 0, 1], [1.0, 0, 1], [0, 1.0, 1]])
    res = epsilon(q, np.tile([0.0, 0, -1], (3, 1)), "frictionless")
    assert res.degenerate[0] and res.epsilon[0] < -0.1


def test_linf_contains_l1_and_planar():
    p, n = sphere_grasps(6, 6, 3, noise=0.1)
    l1 = epsilon(p, n, "hard", 0.8, num_edges=6).epsilon
    linf = epsilon(p, n, "hard", 0.8, num_edges=6, gws="Linf").epsilon
    assert np.all(linf >= np.maximum(l1, 0) - 1e-12)  # conv U W_i lies inside the Minkowski sum
    # planar square held at two opposite edge midpoints and one more edge: exact 2-edge cones
    P = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0]])
    N = np.array([[-1.0, 0.0], [1.0, 0.0], [0.0, -1.0]])
    e = epsilon(P, N, "hard", 0.5)
    assert e.epsilon[0] > 0 and batch_force_closure(P[None], N[None], "hard", 0.5).force_closure[0]


def test_epsilon_bad_input():
    p, n = sphere_grasps(7, 1, 3)
    with pytest.raises(SpecError, match="num_edges: must be an integer >= 3"):
        epsilon(p, n, "hard", 0.5, num_edges=2)
    with pytest.raises(SpecError, match="gws: must be 'L1' or 'Linf'"):
        epsilon(p, n, "hard", 0.5, gws="L2")
    with pytest.raises(SpecError, match="hull_tol: must be > 0"):
        epsilon(p, n, "hard", 0.5, hull_tol=0.0)


# ----------------------------------------------------------------------------- mu_min


def tilted_triangle(gamma, planar=False):
    a = 2 * np.pi * np.arange(3) / 3
    if planar:  # normals rotated in the plane by gamma from the radial direction
        p = np.stack([np.cos(a), np.sin(a)], axis=1)
        c, s = np.cos(gamma), np.sin(gamma)
        n = -p @ np.array([[c, s], [-s, c]])
        return p, n
    p = np.stack([np.cos(a), np.sin(a), 0 * a], axis=1)
    return p, -np.cos(gamma) * p + np.sin(gamma) * np.array([0, 0, 1.0])


@pytest.mark.parametrize("planar", [False, True])
def test_mu_min_symmetric_grasp_is_tan_gamma(planar):
    # by symmetry and quasi-convexity the best internal force is the radial one, at angle gamma
    # from every normal: mu_min = tan(gamma) exactly.
    for gamma in (0.1, 0.4, 0.9):
        p, n = tilted_triangle(gamma, planar)
        r = mu_min(p, n)
        # tolerance: the bisection treats marginal grasps (|margin| <= 1e-9) as not force-closure, and
        # in the plane the margin grows like sin(alpha - gamma): mu_min is blurred by ~1e-9 relative.
        # (Spatially the wedge opens like sqrt(alpha - gamma), so the blur is far smaller.)
        assert r.mu_min[0] == pytest.approx(np.tan(gamma), rel=1e-8 if planar else 1e-9)


def test_mu_min_zero_and_infinite():
    p, n = tilted_triangle(0.0)
    assert mu_min(p, n).mu_min[0] == 0.0  # radial normals: force-closure with any friction
    q = np.array([[0.0, 0, 1], [1.0, 0, 1], [0, 1.0, 1]])  # three fingers pushing down on one face
    assert mu_min(q, np.tile([0.0, 0, -1], (3, 1))).mu_min[0] == np.inf


def test_mu_min_agrees_with_bisection_on_conic_reference():
    p, n = sphere_grasps(8, 6, 3)
    res = mu_min(p, n, "hard", 1.0)
    for k in range(len(p)):
        lo, hi = 1e-3, 50.0
        fc = lambda mu: reference_force_closure(Grasp.from_arrays(p[k], n[k], "hard", mu=mu)).force_closure
        if not fc(hi):
            assert res.mu_min[k] > hi
            continue
        for _ in range(30):
            mid = np.sqrt(lo * hi)
            lo, hi = (lo, mid) if fc(mid) else (mid, hi)
        # the reference's margin_tol (1e-6 of the total normal force) blurs its boundary slightly
        assert res.mu_min[k] == pytest.approx(np.sqrt(lo * hi), rel=1e-4)


def test_mu_min_kappa_relation_with_force_closure():
    p, n = sphere_grasps(9, 5, 3)
    mu = 0.9
    r = mu_min(p, n, "hard", mu)
    for k in np.flatnonzero(r.mu_min < mu / 1.05):
        g = Grasp.from_arrays(p[k], n[k], "hard", mu=mu)
        kstar = mu / r.mu_min[k]
        assert force_closure(g, kappa=kstar / 1.01).force_closure
        assert not force_closure(g, kappa=kstar * 1.01).force_closure


def test_mu_min_invariant_under_rigid_motion_and_unit_change():
    p, n = sphere_grasps(10, 40, 3)
    base = mu_min(p, n).mu_min
    R = random_rotation(np.random.default_rng(10))
    moved = mu_min(1000.0 * p @ R.T + 7.0, n @ R.T).mu_min
    np.testing.assert_allclose(moved, base, rtol=1e-8)


def test_mu_min_soft_elliptic_socp_route_agrees_with_reference_bisection():
    p, n = sphere_grasps(11, 3, 3)
    res = mu_min(p, n, "soft_elliptic", 1.0, 0.1)
    assert set(res.method) == {"socp"}
    for k in range(len(p)):
        lo, hi = 1e-3, 50.0

        def fc(s):
            g = Grasp.from_arrays(p[k], n[k], "soft_elliptic", mu=s, mu_spin=0.1 * s)  # eq. 10: both scale
            return reference_force_closure(g).force_closure

        if not fc(hi):
            assert res.mu_min[k] > hi
            continue
        for _ in range(30):
            mid = np.sqrt(lo * hi)
            lo, hi = (lo, mid) if fc(mid) else (mid, hi)
        assert res.mu_min[k] == pytest.approx(np.sqrt(lo * hi), rel=1e-4)


def test_mu_min_certified_route_soft_linear():
    # soft linear contacts go through force_closure (Illinois on its margin); checked against the
    # conic reference on both sides of the bracket.
    p, n = sphere_grasps(12, 1, 3)
    r = mu_min(p, n, "soft_linear", 1.0, 0.1, certified_rtol=1e-4)
    assert r.method[0] == "certified"
    lo, hi = r.bracket[0]
    assert np.isfinite(hi) and hi / lo - 1 <= 1e-4 + 1e-12
    for s, want in ((lo / 1.01, False), (hi * 1.01, True)):
        g = Grasp.from_arrays(p[0], n[0], "soft_linear", mu=s, mu_spin=0.1 * s)
        assert reference_force_closure(g).force_closure is want


# ----------------------------------------------------------------------------- epsilon: fast routes


def box_grasps(seed, n, m):
    """Contacts on the faces of a 1.0 x 0.6 x 0.4 box (parallel and coplanar normals: degenerate and
    marginal wrench sets are common)."""
    half = np.array([0.5, 0.3, 0.2])
    rng = np.random.default_rng(seed)
    P = rng.uniform(-1, 1, (n, m, 3)) * half
    ax = rng.integers(0, 3, (n, m))
    sg = rng.choice([-1.0, 1.0], (n, m))
    N = np.zeros((n, m, 3))
    for i in range(n):
        for j in range(m):
            P[i, j, ax[i, j]] = sg[i, j] * half[ax[i, j]]
            N[i, j, ax[i, j]] = -sg[i, j]
    return P, N


@pytest.mark.parametrize("m", [3, 4])
def test_epsilon_fast_routes_equal_direct_default_qhull_on_box_grasps(m):
    # the unmerged-hull and separation shortcuts against scipy's default ConvexHull on the same
    # wrenches, on box grasps (coplanar contacts, flat sets, origin on the boundary)
    from scipy.spatial import QhullError

    P, N = box_grasps(20 + m, 150, m)
    res = epsilon(P, N, "hard", 0.5, num_edges=8)
    seen = {"inside": 0, "boundary": 0, "outside": 0, "flat": 0}
    for k in range(len(P)):
        c = P[k].mean(axis=0)
        ts = 1.0 / np.linalg.norm(P[k] - c, axis=1).max()
        W = own_wrenches(P[k], N[k], 0.5, 8, ts, c)
        try:
            b = ConvexHull(W).equations[:, -1].max()
        except QhullError:
            assert res.degenerate[k] and res.epsilon[k] <= 0
            seen["flat"] += 1
            continue
        if b <= 1e-9:
            assert res.epsilon[k] == pytest.approx(-b, abs=1e-9)
            seen["inside" if b < -1e-9 else "boundary"] += 1
        else:
            assert res.epsilon[k] <= -b + 1e-12  # minus the distance, at least the facet-plane distance
            seen["outside"] += 1
    assert seen["inside"] >= 10 and seen["outside"] >= 20 and seen["flat"] + seen["boundary"] >= 1, seen


def test_epsilon_falls_back_to_merged_hull_when_unmerged_fails(monkeypatch):
    import graspkit.metrics as metrics
    from scipy.spatial import QhullError

    p, n = sphere_grasps(13, 30, 4, noise=0.1)
    want = epsilon(p, n, "hard", 0.5).epsilon
    calls = {"Q0": 0, "default": 0}

    def hull(W, qhull_options=None):
        if qhull_options == "Q0":
            calls["Q0"] += 1
            raise QhullError("simulated precision error")
        calls["default"] += 1
        return ConvexHull(W)

    monkeypatch.setattr(metrics, "ConvexHull", hull)
    got = epsilon(p, n, "hard", 0.5).epsilon
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    assert calls["Q0"] == calls["default"] >= 5


def test_separation_screen_never_certifies_an_interior_or_boundary_origin():
    from graspkit.metrics import _separated

    p, n = sphere_grasps(14, 200, 3)
    Ws = []
    for k in range(len(p)):
        c = p[k].mean(axis=0)
        Ws.append(own_wrenches(p[k], n[k], 0.5, 8, 1.0 / np.linalg.norm(p[k] - c, axis=1).max(), c))
    Ws = np.array(Ws)
    sep = _separated(Ws)
    b = np.array([ConvexHull(W).equations[:, -1].max() for W in Ws])
    assert not np.any(sep & (b <= 1e-9))
    assert sep[b > 1e-3].mean() > 0.8  # and it catches most of the clearly separated ones
    # the origin exactly on the boundary: two opposed frictionless pushes plus one more finger
    W = np.array([[[1.0, 0, 0, 0, 0, 0], [-1.0, 0, 0, 0, 0, 0], [0, 1.0, 0, 0, 0, 0]]])
    assert not _separated(W)[0]


# ----------------------------------------------------------------------------- epsilon: soft contacts


def own_soft_wrenches(p, n, mu, mu_s, ts, center, elliptic, k=8):
    """Soft contacts from the documented formulas: f = n + mu (x o + y t), torque r x f + mu_s z n."""
    if elliptic:
        L = max(2, -(-k // 4))
        pts = [(np.cos(l * np.pi / (2 * L)) * np.cos(2 * np.pi * j / k), np.cos(l * np.pi / (2 * L)) * np.sin(2 * np.pi * j / k),
                np.sin(l * np.pi / (2 * L))) for l in range(-(L - 1), L) for j in range(k)]
    else:
        pts = [(np.cos(2 * np.pi * j / k), np.sin(2 * np.pi * j / k), 0.0) for j in range(k)]
    pts += [(0.0, 0.0, 1.0), (0.0, 0.0, -1.0)]
    rows = []
    for pi, ni in zip(p, n):
        ni, r, o, t = edge_frame(pi, ni, center)
        for x, y, z in pts:
            f = ni + mu * (x * o + y * t)
            rows.append(np.r_[f, ts * (np.cross(r, f) + mu_s * z * ni)])
    return np.array(rows)


@pytest.mark.parametrize("model", ["soft_linear", "soft_elliptic"])
def test_soft_epsilon_matches_direct_qhull(model):
    p, n = sphere_grasps(15, 30, 3)
    res = epsilon(p, n, model, 0.5, 0.2)
    inside = 0
    for k in range(len(p)):
        c = p[k].mean(axis=0)
        ts = 1.0 / np.linalg.norm(p[k] - c, axis=1).max()
        W = own_soft_wrenches(p[k], n[k], 0.5, 0.2, ts, c, model == "soft_elliptic")
        b = ConvexHull(W).equations[:, -1].max()
        if b <= 1e-9:
            assert res.epsilon[k] == pytest.approx(-b, abs=1e-9)
            inside += 1
        else:
            assert res.epsilon[k] <= -b + 1e-12
    assert inside >= 3


def test_soft_elliptic_inradius_and_sign_brackets_exact_force_closure():
    from graspkit.metrics import soft_elliptic_directions, soft_elliptic_inradius

    q = soft_elliptic_directions(8)
    assert q.shape == (26, 3) and np.allclose(np.linalg.norm(q, axis=1), 1.0)
    c = soft_elliptic_inradius(8)
    # the support function of the point set over many directions: never below c, and close to it
    u = np.random.default_rng(16).normal(size=(200000, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    h = (u @ q.T).max(axis=1)
    assert h.min() >= c - 1e-12 and h.min() < c + 2e-3
    assert soft_elliptic_inradius(16) > soft_elliptic_inradius(8) > soft_elliptic_inradius(4)
    # epsilon_k(mu, mu_s) > 0 => force-closure (exact cones); epsilon_k(mu / c, mu_s / c) <= 0 => not
    p, n = sphere_grasps(17, 80, 3, noise=0.4)
    fc = batch_force_closure(p, n, "soft_elliptic", 0.4, 0.05)
    inner = epsilon(p, n, "soft_elliptic", 0.4, 0.05).epsilon
    outer = epsilon(p, n, "soft_elliptic", 0.4 / c, 0.05 / c).epsilon
    assert np.all(fc.force_closure[inner > 1e-12])
    assert not np.any(fc.force_closure[(outer < -1e-12) & ~fc.marginal])
    assert (inner > 0).sum() >= 3 and (outer < 0).sum() >= 10


def test_epsilon_batch_in_chunks_equals_one_grasp_at_a_time(monkeypatch):
    import graspkit.metrics as metrics

    p, n = sphere_grasps(18, 25, 3)
    models = ["hard", "soft_linear", "frictionless"]
    whole = epsilon(p, n, models, 0.5, 0.1)
    monkeypatch.setattr(metrics, "_CHUNK_WRENCHES", 50)  # 2 grasps per chunk
    chunked = epsilon(p, n, models, 0.5, 0.1)
    single = [epsilon(p[k], n[k], models, 0.5, 0.1).epsilon[0] for k in range(len(p))]
    np.testing.assert_array_equal(chunked.epsilon, whole.epsilon)
    np.testing.assert_array_equal(chunked.degenerate, whole.degenerate)
    np.testing.assert_allclose(whole.epsilon, single, rtol=0, atol=1e-15)


@pytest.mark.parametrize("shape", ["box", "icosphere"])
def test_epsilon_on_mesh_sampled_grasps_equals_direct_qhull(shape):
    trimesh = pytest.importorskip("trimesh")
    from scipy.spatial import QhullError

    from graspkit.geometry.mesh import TriangleMesh, sample_contacts

    tm = trimesh.creation.box(extents=[2.0, 1.2, 0.8]) if shape == "box" else trimesh.creation.icosphere(subdivisions=2)
    mesh = TriangleMesh.from_arrays(tm.vertices, tm.faces)
    compared = 0
    for m in (3, 4):
        P, N = sample_contacts(mesh, 60, m, seed=30 + m)
        res = epsilon(P, N, "hard", 0.5)
        for k in range(len(P)):
            c = P[k].mean(axis=0)
            W = own_wrenches(P[k], N[k], 0.5, 8, 1.0 / np.linalg.norm(P[k] - c, axis=1).max(), c)
            try:
                b = ConvexHull(W).equations[:, -1].max()
            except QhullError:
                assert res.degenerate[k]
                continue
            if b <= 1e-9:
                assert res.epsilon[k] == pytest.approx(-b, abs=1e-9)
                compared += 1
            else:
                assert res.epsilon[k] <= -b + 1e-12
    assert compared >= 10
