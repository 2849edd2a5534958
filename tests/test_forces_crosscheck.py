"""Independent cross-checks of the least-friction forces (paper 002) against linear programming.

Reference: bisection on mu with a linear feasibility program written here (normal/tangential force
components a_i, b_i with |b_i| <= mu beta_i a_i, sum a_i = 1, force and torque balance), solved by
HiGHS with tight tolerances (1e-10; the default 1e-7 accepts slightly infeasible two-finger grasps
below mu*).  The planar friction cone is exactly these two inequalities, so the LP is exact.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import linprog

from graspkit.forces import batch_three_finger, three_finger_forces

LP_OPTS = {"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10}
RTOL = 1e-6
# The LP accepts |b_i| <= mu a_i + 1e-10 (its feasibility tolerance); with normal components a_i of
# order 0.1 that shifts mu by about 1e-9 absolute, seen on the nearly parallel family (mu ~ 1e-6).
ATOL = 1e-8


def lp_feasible(p, n, mu, beta=None):
    m = len(p)
    beta = np.ones(m) if beta is None else np.asarray(beta, float)
    t = np.stack([-n[:, 1], n[:, 0]], axis=1)
    # variables x = [a_1, b_1, ..., a_m, b_m]; f_i = a_i n_i + b_i t_i
    Aeq = np.zeros((4, 2 * m))
    for i in range(m):
        for k, e in enumerate((n[i], t[i])):
            Aeq[0, 2 * i + k] = e[0]
            Aeq[1, 2 * i + k] = e[1]
            Aeq[2, 2 * i + k] = p[i, 0] * e[1] - p[i, 1] * e[0]
        Aeq[3, 2 * i] = 1.0
    beq = np.array([0, 0, 0, 1.0])
    Aub = np.zeros((2 * m, 2 * m))
    for i in range(m):
        Aub[2 * i, 2 * i], Aub[2 * i, 2 * i + 1] = -mu * beta[i], 1.0
        Aub[2 * i + 1, 2 * i], Aub[2 * i + 1, 2 * i + 1] = -mu * beta[i], -1.0
    bounds = [(0, None) if k % 2 == 0 else (None, None) for k in range(2 * m)]
    r = linprog(np.zeros(2 * m), A_ub=Aub, b_ub=np.zeros(2 * m), A_eq=Aeq, b_eq=beq, bounds=bounds, method="highs", options=LP_OPTS)
    return r.status == 0


def lp_bisection(p, n, beta=None, *, iters=34, mu_max=1e6):
    """Least mu by bisection on the angle atan(mu) in [0, atan(mu_max)]; None if infeasible at mu_max."""
    c = p.mean(axis=0)
    L = np.max(np.linalg.norm(p - c, axis=1))
    p = (p - c) / L
    if not lp_feasible(p, n, mu_max, beta):
        return None
    if lp_feasible(p, n, 0.0, beta):
        return 0.0
    lo, hi = 0.0, math.atan(mu_max)
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        if lp_feasible(p, n, math.tan(mid), beta):
            hi = mid
        else:
            lo = mid
    return math.tan(hi)


# ----------------------------------------------------------------------------- random grasps


def _unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _rot(v, a):
    c, s = np.cos(a), np.sin(a)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


def _polygon(rng, convex):
    k = int(rng.integers(3, 9))
    ang = np.sort(rng.uniform(0, 2 * np.pi, k))
    rad = np.ones(k) if convex else rng.uniform(0.3, 1.0, k)
    return np.stack([rad * np.cos(ang), rad * np.sin(ang)], axis=1)  # CCW star-shaped


def _on_polygon(rng, V, at_vertex=False):
    k = len(V)
    e = int(rng.integers(k))
    a, b = V[e], V[(e + 1) % k]
    s = 0.0 if at_vertex else rng.uniform(0.02, 0.98)
    d = b - a
    nrm = _unit(np.array([-d[1], d[0]]))  # CCW: inward normal is the edge direction turned +90
    return a + s * d, nrm


def random_grasp(rng, family):
    if family in ("convex", "nonconvex", "vertex"):
        V = _polygon(rng, family == "convex")
        pts, nrm = [], []
        while len(pts) < 3:
            pp, nn = _on_polygon(rng, V, at_vertex=(family == "vertex" and len(pts) == 0))
            if all(np.linalg.norm(pp - q) > 1e-3 for q in pts):
                pts.append(pp)
                nrm.append(nn)
        return np.array(pts), np.array(nrm)
    if family == "collinear":
        d = _unit(rng.standard_normal(2))
        s = np.sort(rng.uniform(-1, 1, 3)) + np.array([0, 0.1, 0.2])
        p = s[:, None] * d[None, :] + rng.standard_normal(2)
        return p, _unit(rng.standard_normal((3, 2)))
    if family == "parallel_normals":
        nn = _unit(rng.standard_normal(2))
        sg = rng.choice([-1.0, 1.0], 3)
        return rng.uniform(-1, 1, (3, 2)), sg[:, None] * nn[None, :]
    if family == "case2":  # collinear contacts with parallel normals: singular pencil
        d = _unit(rng.standard_normal(2))
        nn = np.array([-d[1], d[0]])
        s = np.sort(rng.uniform(-1, 1, 3)) + np.array([0, 0.1, 0.2])
        sg = rng.choice([-1.0, 1.0], 3)
        return s[:, None] * d[None, :], sg[:, None] * nn[None, :]
    if family == "case3":  # appendix A case 3: points on a circle, normals toward a point of it
        a = rng.uniform(0, 2 * np.pi, 3)
        a = a[[0, 1, 2]] + np.array([0, 0.3, 0.6])
        p = np.stack([np.cos(a), np.sin(a)], axis=1)
        sg = rng.choice([-1.0, 1.0], 3)
        return p, sg[:, None] * _unit(np.array([-1.0, 0.0]) - p)
    if family == "near_parallel":  # case 2 perturbed: nearly parallel optimal forces
        p, n = random_grasp(rng, "case2")
        return p + 1e-5 * rng.standard_normal((3, 2)), _unit(n + 1e-5 * rng.standard_normal((3, 2)))
    if family == "eigen_at_contact":  # |c_i(p_k)| = |c_j(p_k)|: an eigen-point at contact k
        p = rng.uniform(-1, 1, (3, 2))
        al = rng.uniform(0.05, 1.2)
        n = np.zeros((3, 2))
        n[0] = _unit(rng.standard_normal(2))
        for i in (1, 2):
            n[i] = _rot(_unit(p[0] - p[i]), al * rng.choice([-1.0, 1.0])) * rng.choice([-1.0, 1.0])
        return p, n
    if family == "antipodal":  # two-finger optimum: an antipodal pair plus a third contact
        p = rng.uniform(-1, 1, (3, 2))
        u = _unit(p[1] - p[0])
        n = _unit(rng.standard_normal((3, 2)))
        n[0] = _rot(u, rng.uniform(-0.3, 0.3))
        n[1] = _rot(-u, rng.uniform(-0.3, 0.3))
        return p, n
    raise ValueError(family)


FAMILIES = ["convex"] * 3 + ["nonconvex"] * 3 + ["vertex", "collinear", "parallel_normals", "case2", "case3", "near_parallel", "eigen_at_contact", "antipodal"]


def grasp_set(seed, count):
    rng = np.random.default_rng(seed)
    out = []
    for k in range(count):
        fam = FAMILIES[k % len(FAMILIES)]
        out.append((fam,) + random_grasp(rng, fam))
    return out


def _agree(a, b):
    if a is None or b is None:
        return a is None and b is None
    return abs(a - b) <= ATOL + RTOL * max(abs(a), abs(b))


def _check_lp_certificate(p, n, mu, beta=None):
    """mu feasible (slightly above) and (1 - 1e-6) mu infeasible, by the LP."""
    c = p.mean(axis=0)
    L = np.max(np.linalg.norm(p - c, axis=1))
    q = (p - c) / L
    ok_hi = lp_feasible(q, n, mu * (1 + 1e-8) + 1e-12, beta)
    below = mu * (1 - RTOL) - ATOL
    ok_lo = below <= 0 or not lp_feasible(q, n, below, beta)
    return ok_hi and ok_lo


def test_eigenvalue_method_matches_lp_bisection_on_600_grasps():
    grasps = grasp_set(20260514, 600)
    mism = []
    fams = {}
    for fam, p, n in grasps:
        r = three_finger_forces(p, n)
        mu = r.mu_star
        fams.setdefault(fam, [0, 0])
        fams[fam][0] += 1
        if mu is None:
            ref = lp_bisection(p, n, iters=0)
            ok = ref is None
        else:
            fams[fam][1] += 1
            ok = _check_lp_certificate(p, n, mu)
        if not ok:
            mism.append((fam, p.tolist(), n.tolist(), mu, lp_bisection(p, n)))
    assert not mism, f"{len(mism)} mismatches, first: {mism[0]}"
    # every family contributed, and most have grasps that exist
    assert set(fams) == set(FAMILIES)


def test_full_lp_bisection_agrees_on_a_subset():
    for fam, p, n in grasp_set(7, 48):
        r = three_finger_forces(p, n)
        ref = lp_bisection(p, n)
        assert _agree(r.mu_star, ref), (fam, p.tolist(), n.tolist(), r.mu_star, ref)


def test_per_contact_friction_matches_lp_on_500_grasps():
    rng = np.random.default_rng(99)
    mism = []
    for fam, p, n in grasp_set(123, 500):
        beta = rng.uniform(0.2, 2.0, 3)
        r = three_finger_forces(p, n, weights=beta)
        if r.mu_star is None:
            ok = lp_bisection(p, n, beta, iters=0) is None
        else:
            ok = _check_lp_certificate(p, n, r.mu_star, beta)
            assert r.holds == (r.mu_star <= 1 + 1e-9)
        if not ok:
            mism.append((fam, p.tolist(), n.tolist(), beta.tolist(), r.mu_star, lp_bisection(p, n, beta)))
    assert not mism, f"{len(mism)} mismatches, first: {mism[0]}"



def test_batch_equals_single_calls_and_lp():
    # the vectorised path (closed-form cubic roots, pruning, fallback) against the single routine
    # (QZ + SVD), which the tests above check against the LP; with and without per-contact friction
    grasps = grasp_set(20260514, 600)
    P = np.array([g[1] for g in grasps])
    N = np.array([g[2] for g in grasps])
    beta = np.random.default_rng(5).uniform(0.2, 2.0, (len(grasps), 3))
    for weights, count in ((None, 600), (beta, 200)):
        res = batch_three_finger(P, N, weights=weights)
        for i, (fam, p, n) in enumerate(grasps[:count]):
            r = three_finger_forces(p, n, weights=None if weights is None else weights[i])
            got = float(res.mu_star[i]) if res.exists[i] else None
            assert _agree(r.mu_star, got), (fam, i, r.mu_star, got)
            if r.exists:
                f = res.forces[i]
                assert np.linalg.norm(f.sum(0)) < 1e-9
                assert abs(np.sum(p[:, 0] * f[:, 1] - p[:, 1] * f[:, 0])) < 1e-8
    assert res.fallback.any() and not res.fallback.all()  # singular families do reach the fallback
    # shape checks of the boundary
    with pytest.raises(Exception, match=r"positions: must have shape \(n, 3, 2\)"):
        batch_three_finger(P[:, :2], N[:, :2])


# ----------------------------------------------------------------------------- n fingers and 3-D

from graspkit.forces import least_friction, three_finger_spatial  # noqa: E402
from graspkit.forces.general import paper_candidates_3d  # noqa: E402


def _clarabel_margin(p, n, theta):
    """Largest s such that an equilibrium G f = 0 with sum n_i.f_i = 1 has every force at least s
    inside its cone of half-angle theta: cos(theta)||f_t,i|| <= sin(theta) n_i.f_i - s (clarabel SOCP).

    s >= 0 iff an equilibrium exists at friction tan(theta); s is concave in theta and crosses 0 with
    a non-zero slope at mu*, so a sign test just above and just below mu* is well conditioned (a
    residual min ||G f|| is not: it can grow only quadratically below mu*).  The cone is written by
    its half-angle so that steep cones (mu ~ 200) stay well scaled.  -inf when no equilibrium exists
    at any friction."""
    import clarabel
    from scipy import sparse

    m = len(p)
    nv = 3 * m + 1  # f_1..f_m (world coordinates), s
    G = np.zeros((6, 3 * m))
    for i in range(m):
        G[:3, 3 * i : 3 * i + 3] = np.eye(3)
        px, py, pz = p[i]
        G[3:, 3 * i : 3 * i + 3] = [[0, -pz, py], [pz, 0, -px], [-py, px, 0]]
    eq = np.zeros((7, nv))
    eq[:6, : 3 * m] = G
    for i in range(m):
        eq[6, 3 * i : 3 * i + 3] = n[i]
    rows_A, rows_b, cones = [eq], [np.r_[np.zeros(6), 1.0]], [clarabel.ZeroConeT(7)]
    for i in range(m):  # s = b - A x in SOC: (sin(theta) n.f - s, cos(theta) t1.f, cos(theta) t2.f)
        t1 = np.cross(n[i], [1.0, 0, 0] if abs(n[i][0]) < 0.9 else [0, 1.0, 0])
        t1 /= np.linalg.norm(t1)
        t2 = np.cross(n[i], t1)
        A = np.zeros((3, nv))
        A[0, 3 * i : 3 * i + 3] = -np.sin(theta) * n[i]
        A[0, -1] = 1.0
        A[1, 3 * i : 3 * i + 3] = -np.cos(theta) * t1
        A[2, 3 * i : 3 * i + 3] = -np.cos(theta) * t2
        rows_A.append(A)
        rows_b.append(np.zeros(3))
        cones.append(clarabel.SecondOrderConeT(3))
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = 1e-11
    c = np.zeros(nv)
    c[-1] = -1.0  # maximise s
    solver = clarabel.DefaultSolver(sparse.csc_matrix((nv, nv)), c, sparse.csc_matrix(np.vstack(rows_A)), np.concatenate(rows_b), cones, settings)
    sol = solver.solve()
    status = str(sol.status).split(".")[-1]
    if status in ("PrimalInfeasible", "AlmostPrimalInfeasible"):
        return -np.inf
    return float(sol.x[-1])


# clarabel solves these to ~1e-11 (at mu* it returns |s| <~ 1e-11); a relative change 1e-6 of theta
# below mu* moves s by 4e-10 on the least favourable of the 500 grasps (one finger carries a tiny force,
# so s has a small slope), and by ~1e-7 typically
MARGIN_TOL = 5e-11


def _conic_certificate(p, n, mu):
    c = p.mean(0)
    q = (p - c) / np.max(np.linalg.norm(p - c, axis=1))
    if mu is None:
        return _clarabel_margin(q, n, np.arctan(1e5)) < -MARGIN_TOL
    # Tolerances are relative in the cone half-angle theta = atan(mu), the well-conditioned variable:
    # near 90 degrees a relative change 1e-6 of theta is a relative change (1 + mu^2) theta / mu * 1e-6
    # of mu, so a steep optimum (mu* ~ 200) is checked to ~3e-4 in mu, a moderate one to ~1e-6.
    theta = np.arctan(mu)
    hi = _clarabel_margin(q, n, theta * (1 + 1e-7) + 1e-9) >= -MARGIN_TOL
    lo = theta * (1 - RTOL) <= ATOL or _clarabel_margin(q, n, theta * (1 - RTOL) - ATOL) < -MARGIN_TOL
    return hi and lo


def spatial_grasps(seed, count, m=3):
    rng = np.random.default_rng(seed)
    out = []
    for k in range(count):
        p = rng.uniform(-1, 1, (m, 3))
        inward = -p + 0.6 * rng.standard_normal((m, 3))  # roughly toward the centre
        n = inward / np.linalg.norm(inward, axis=1, keepdims=True)
        if m >= 3 and k % 5 == 0:  # one steep normal: the missing case of section 7.1 (mu* = tan omega_k)
            z = np.cross(p[1] - p[0], p[2] - p[0])
            z /= np.linalg.norm(z)
            nin = n[2] - (n[2] @ z) * z
            w = rng.uniform(0.3, 1.2)
            n[2] = np.cos(w) * nin / np.linalg.norm(nin) + np.sin(w) * z
        out.append((p, n))
    return out


def test_three_finger_spatial_matches_conic_program_and_paper_list_gap():
    # The complete method (plane reduction + exact planar LP bisection) against clarabel; and the
    # paper's section-7.1 list (pairs, contacts, roots of eq. 14) against it: never below, equal
    # whenever no finger sits at its floor c_i = tan(omega_i), larger on some floor optima.
    mism, floors, gaps = [], 0, 0
    # 500 seeded grasps, every fifth with one steep normal (the floor case the paper's list misses)
    for p, n in spatial_grasps(41, 500):
        r = three_finger_spatial(p, n, rtol=1e-9)
        floor = bool(r.exists and r.detail["floor_contacts"])
        floors += floor
        if not _conic_certificate(p, n, r.mu_star):
            mism.append((p.tolist(), n.tolist(), r.mu_star))
        paper = paper_candidates_3d(p, n)["mu"]
        if r.exists:
            assert paper is not None and paper >= r.mu_star * (1 - 1e-9)
            if not floor:
                assert _agree(paper, r.mu_star), (p.tolist(), n.tolist(), paper, r.mu_star)
            gaps += paper > r.mu_star * (1 + 1e-6)
    assert not mism, f"{len(mism)} mismatches, first {mism[0]}"
    assert floors >= 3 and gaps >= 3  # floor optima occur, are found, and the paper's list misses some


def test_spatial_n_fingers_match_conic_program():
    mism = []
    for m in (2, 3, 4, 5):
        for p, n in spatial_grasps(100 + m, 4, m):
            r = least_friction(p, n)
            assert not r.exists or r.bracket[0] <= r.mu_star * (1 + 1e-12)
            if not _conic_certificate(p, n, r.mu_star):
                mism.append((m, p.tolist(), n.tolist(), r.mu_star))
            if m == 3 and r.exists:
                assert _agree(r.mu_star, three_finger_spatial(p, n).mu_star)
    assert not mism, f"{len(mism)} mismatches, first {mism[0]}"


def test_planar_n_fingers_lp_equals_eigenvalue_method_for_three():
    for fam, p, n in grasp_set(8, 32):
        assert _agree(least_friction(p, n).mu_star, three_finger_forces(p, n).mu_star), (fam, p.tolist(), n.tolist())
    rng = np.random.default_rng(4)
    for m in (4, 5, 6):  # more fingers: against the independent LP bisection of this file
        for _ in range(4):
            p = rng.uniform(-1, 1, (m, 2))
            n = _unit(-p + 0.8 * rng.standard_normal((m, 2)))
            r = least_friction(p, n)
            assert _agree(r.mu_star, lp_bisection(p, n, iters=60))
            if r.exists:
                f = r.forces
                assert np.linalg.norm(f.sum(0)) < 1e-8
                fn = np.einsum("ij,ij->i", f, n)
                ft = f[:, 1] * n[:, 0] - f[:, 0] * n[:, 1]
                assert np.all(np.abs(ft) <= r.mu_star * fn + 1e-9)


def test_section_7_1_candidate_list_misses_the_floor_optimum():
    # Three contacts in the plane z = 0 whose in-plane normals nu_i all point at q = (0, 1), tilted
    # out of the plane by omega = (0.1, 0.15, 0.6).  In 3-D c_i >= tan(omega_i) (equality iff the
    # force is along nu_i), so Theorem 4.2's perturbation fails for a finger at that floor: the
    # optimum is mu* = tan(0.6) with finger 3 along nu_3 and fingers 1, 2 at smaller, unequal c_i.
    # That point is not on the paper's list: not a contact, not on a line through two contacts, not
    # an equal-c point (on the line of nu_3 the sets c_1 <= T and c_2 <= T overlap in an interval, so
    # c_1 = c_2 = T there has no solution), and the list's case (a) values are all larger.
    om = np.array([0.1, 0.15, 0.6])
    P = np.array([[-1.0, 0.0, 0.0], [1.5, 0.0, 0.0], [0.0, 6.0, 0.0]])
    q = np.array([0.0, 1.0, 0.0])
    nu = (q - P) / np.linalg.norm(q - P, axis=1, keepdims=True)
    N = np.cos(om)[:, None] * nu + np.sin(om)[:, None] * np.array([0.0, 0.0, 1.0])
    T = math.tan(0.6)

    def c3d(i, x):  # section 7.1: c_i = sqrt(tan^2 theta_i + sin^2 omega_i) / cos omega_i
        d = x - P[i]
        th = math.atan2(abs(d[0] * nu[i][1] - d[1] * nu[i][0]), abs(d @ nu[i]))
        return math.sqrt(math.tan(th) ** 2 + math.sin(om[i]) ** 2) / math.cos(om[i])

    r = three_finger_spatial(P, N)
    assert r.mu_star == pytest.approx(T, rel=1e-9) and r.detail["floor_contacts"] == [2]
    assert _conic_certificate(P, N, r.mu_star)
    pairs = [max(c3d(a, P[b]), c3d(b, P[a])) for a, b in ((0, 1), (0, 2), (1, 2))]
    contacts = [max(c3d(j, P[k]) for j in range(3) if j != k) for k in range(3)]
    assert min(pairs + [max(cv, math.tan(om[k])) for k, cv in enumerate(contacts)]) > T + 0.01
    s = np.linspace(-4.0, 5.9, 20001)  # points P3 + s' nu_3 along the line x = 0
    line = np.stack([np.zeros_like(s), s, np.zeros_like(s)], axis=1)
    ok1 = np.array([c3d(0, x) <= T for x in line])
    ok2 = np.array([c3d(1, x) <= T for x in line])
    both = ok1 & ok2
    assert both.sum() > 100  # an interval of optimal points with c_1, c_2 < T inside
    edges = np.nonzero(np.diff(both.astype(int)))[0]
    for e in edges:  # at the interval's ends only one of c_1, c_2 reaches T: no equal-c point
        x = line[e]
        assert abs(c3d(0, x) - c3d(1, x)) > 1e-3
