"""Independent checks of the exact finger position regions (paper 000, section 3).

* Membership against a linear program on the Coulomb inequalities themselves (forces f_i as the
  unknowns, |f_i . t_i| <= mu f_i . n_i, force and moment balance, sum f_i . n_i = 1) -- no span
  vectors, no hyperplanes -- at thousands of seeded random positions on random convex and
  non-convex polygons, n = 2, 3, 4.  Points within DELTA of a hyperplane P_j are skipped (there
  the LP's own feasibility tolerance decides); elsewhere zero disagreements are allowed.
* Force closure against a second LP (the largest smallest friction margin is > 0) and, at a few
  points, graspkit.closure.force_closure (paper 003's exact test).
* Volumes against Monte Carlo, within 4 standard deviations.
* Invariants: rigid motion, scaling (volume x s^n), vertex list starting elsewhere.
"""

from __future__ import annotations

from itertools import combinations

import numpy as np
import pytest
from scipy.optimize import linprog, nnls

from graspkit.closure import force_closure
from graspkit.geometry import Polygon
from graspkit.grasp import Grasp
from graspkit.planar import finger_position_region, finger_position_regions, pocket_edges

MU = 0.4
DELTA = 1e-5  # relative to the box diagonal


def random_convex(rng, k):
    ang = np.sort(rng.uniform(0, 2 * np.pi, k))
    rad = rng.uniform(2.0, 3.0)
    return Polygon.from_vertices(np.column_stack([rad * np.cos(ang), 1.3 * rad * np.sin(ang)]) + rng.normal(size=2))


def random_star(rng, k):
    ang = np.sort(rng.uniform(0, 2 * np.pi, k))
    rad = rng.uniform(0.8, 3.0, k)
    return Polygon.from_vertices(np.column_stack([rad * np.cos(ang), rad * np.sin(ang)]))


def coulomb_lp(region, l, mu, *, margin=False):
    """Feasibility (or the max. smallest friction margin) of equilibrium at l, from the Coulomb
    inequalities alone.  Returns the LP status (0 feasible/optimal) and the margin."""
    n = region.n_fingers
    poly = region.polygon
    idx = list(region.edges)
    nrm = poly.inward_normals[idx]
    tan = poly.edge_directions[idx]
    r = region.starts + l[:, None] * region.directions
    N = 2 * n
    A_eq = np.zeros((4, N + 1))
    for i in range(n):
        A_eq[0, 2 * i] = 1
        A_eq[1, 2 * i + 1] = 1
        A_eq[2, 2 * i : 2 * i + 2] = [-r[i, 1], r[i, 0]]
        A_eq[3, 2 * i : 2 * i + 2] = nrm[i]
    b_eq = [0, 0, 0, 1]
    rows = []
    for i in range(n):
        for s in (1, -1):
            row = np.zeros(N + 1)
            row[2 * i : 2 * i + 2] = -(mu * nrm[i] + s * tan[i])  # mu n.f +- t.f >= margin
            row[-1] = 1.0
            rows.append(row)
    A_ub = np.array(rows)
    c = np.zeros(N + 1)
    if margin:
        c[-1] = -1
        bounds = [(None, None)] * N + [(None, 1.0)]
    else:
        bounds = [(None, None)] * N + [(0, 0)]
    res = linprog(c, A_ub=A_ub, b_ub=np.zeros(len(rows)), A_eq=A_eq, b_eq=b_eq, bounds=bounds, method="highs")
    return res.status, (None if res.status != 0 else -res.fun)


def far_from_planes(region, pts):
    d = region.moments(pts) / np.linalg.norm(region.coefficients, axis=1)
    return np.min(np.abs(d), axis=1) > DELTA * np.linalg.norm(region.lengths)


def pick_regions(poly, n, count):
    regs = [r for r in finger_position_regions(poly, n, MU) if r.is_candidate and 0 < r.volume < r.box_volume]
    return regs[:count]


CASES = [("convex", 2, 7), ("convex", 3, 7), ("convex", 4, 6), ("star", 2, 8), ("star", 3, 8), ("star", 4, 7)]


@pytest.mark.parametrize("kind,n,k", CASES)
def test_membership_matches_coulomb_lp(kind, n, k):
    rng = np.random.default_rng(1000 + 10 * n + k)
    poly = random_convex(rng, k) if kind == "convex" else random_star(rng, k)
    if kind == "star":
        assert not poly.is_convex and pocket_edges(poly)
    regs = pick_regions(poly, n, 3)
    assert regs, "no candidate with a proper region"
    checked = 0
    for reg in regs:
        pts = rng.uniform(0, 1, (250, n)) * reg.lengths
        keep = far_from_planes(reg, pts)
        mine = reg.contains(pts)
        for l, ok, m in zip(pts, keep, mine):
            if not ok:
                continue
            status, _ = coulomb_lp(reg, l, MU)
            assert (status == 0) == bool(m), (reg.edges, l.tolist(), status, m)
            checked += 1
        # Monte Carlo volume (membership is cross-checked above; the volume comes from qhull)
        big = rng.uniform(0, 1, (20000, n)) * reg.lengths
        p_hat = reg.contains(big).mean()
        p = reg.volume / reg.box_volume
        assert abs(p_hat - p) <= 4 * np.sqrt(p * (1 - p) / len(big)) + 1e-12, (p_hat, p)
    assert checked > 500


@pytest.mark.parametrize("kind,n", [("convex", 2), ("convex", 3), ("star", 3), ("star", 4)])
def test_force_closure_matches_margin_lp(kind, n):
    rng = np.random.default_rng(7 + n)
    poly = random_convex(rng, 6) if kind == "convex" else random_star(rng, 7)
    regs = pick_regions(poly, n, 2)
    assert regs
    counts = np.zeros(4, int)
    for reg in regs:
        pts = rng.uniform(0, 1, (80, n)) * reg.lengths
        cls = reg.classify(pts)
        for l, c, ok in zip(pts, cls, far_from_planes(reg, pts)):
            if not ok:
                continue
            status, marg = coulomb_lp(reg, l, MU, margin=True)
            fc_lp = status == 0 and marg > 1e-9
            assert fc_lp == (c == 3), (reg.edges, l.tolist(), marg, c)
            counts[c] += 1
    assert counts[3] > 0 and counts[1] > 0  # both verdicts were exercised


def test_force_closure_matches_graspkit_closure():
    """paper 003's exact test on the planar grasp at the fingers' points."""
    poly = Polygon.from_vertices([(2, 7), (2, 2), (13, 2), (8, 7)])
    reg = finger_position_region(poly, [0, 1, 3], 0.5)
    rng = np.random.default_rng(3)
    pts = rng.uniform(0, 1, (40, 3)) * reg.lengths
    pts = pts[far_from_planes(reg, pts)][:12]
    cls = reg.classify(pts)
    assert len(set(cls.tolist())) == 2  # both verdicts occur
    for l, c in zip(pts, cls):
        g = Grasp.from_arrays(reg.points(l), poly.inward_normals[[0, 1, 3]], "hard", mu=0.5)
        assert force_closure(g).force_closure == (c == 3), l


def test_not_full_support_has_no_force_closure():
    """A triangle with a tiny mu: for two fingers the cone is {0} (excluded); with all three, every
    finger force is forced onto a friction-cone edge or zero, unless the cone covers all k_ij."""
    poly = Polygon.from_vertices([(0, 0), (4, 0), (0, 3)])
    regs = finger_position_regions(poly, 2, 0.1)
    assert all(not r.is_candidate for r in regs)
    assert all("is {0}" in r.candidate.reason for r in regs)
    # rectangle, fingers on two adjacent edges: no equilibrium (normals at 90 deg, mu < 1)
    rect = Polygon.from_vertices([(0, 0), (4, 0), (4, 2), (0, 2)])
    r = finger_position_region(rect, [0, 1], 0.5)
    assert not r.is_candidate and r.volume == 0
    # opposite edges: equilibrium where the segment between the fingers is inside both cones
    r = finger_position_region(rect, [0, 2], 0.5)
    # l0 along bottom from (0,0); l2 along top from (4,2) leftwards: x-offset |l0 - (4 - l2)| <= 0.5 * 2
    pts = np.random.default_rng(0).uniform(0, 1, (5000, 2)) * r.lengths
    want = np.abs(pts[:, 0] - (4 - pts[:, 1])) < 1.0
    assert np.array_equal(r.contains(pts), want)
    # exact area: 4*4 minus two triangles of legs 3 = 16 - 9 = 7
    assert r.volume == pytest.approx(7.0, rel=1e-12)
    assert r.force_closure_volume == pytest.approx(7.0, rel=1e-12)


def test_single_span_vector_lower_dimensional():
    """A single span vector: a triangle whose edges 0 and 1 meet so that exactly one pair of
    friction-cone edges is antiparallel (edge directions at pi - 2 atan(mu)).  The region is then
    P_1 ∩ box, of dimension n - 1 = 1 and volume 0, which Proposition 2 (a union over *pairs* of
    hyperplanes) would miss; on it equilibrium exists but only with forces on the cone edges."""
    mu = 0.3
    a = np.pi - 2 * np.arctan(mu)
    poly = Polygon.from_vertices([(0.0, 0.0), (6.0, 0.0), (6.0 + 5 * np.cos(a), 5 * np.sin(a))])
    reg = finger_position_region(poly, [0, 1], mu)
    assert reg.is_candidate
    assert len(reg.candidate.span_vectors) == 1
    assert not reg.candidate.full_support
    assert reg.volume == 0.0 and reg.force_closure_volume == 0.0
    (P,) = reg.paper_polytopes
    assert P.label == "P_1" and P.dimension == 1
    c, d = reg.coefficients[0], reg.offsets[0]
    assert np.abs(P.vertices @ c + d).max() < 1e-9
    mid = P.vertices.mean(axis=0)
    assert reg.classify(mid) == 2  # equilibrium only
    assert coulomb_lp(reg, mid, mu)[0] == 0
    off = mid + 0.05 * c / np.linalg.norm(c)
    assert reg.classify(off) == 1 and coulomb_lp(reg, off, mu)[0] != 0


def _compare(reg_a, reg_b, map_l, rng, rel=1e-9):
    assert reg_a.volume == pytest.approx(reg_b.volume, rel=rel, abs=1e-12)
    pts = rng.uniform(0, 1, (3000, reg_a.n_fingers)) * reg_a.lengths
    keep = far_from_planes(reg_a, pts)
    assert np.array_equal(reg_a.classify(pts[keep]), reg_b.classify(map_l(pts[keep])))


def test_invariants_rigid_motion_scaling_start_vertex():
    rng = np.random.default_rng(11)
    poly = random_star(rng, 7)
    th = 0.7
    rot = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    moved = poly.moved(rot, [3.0, -2.0])
    s = 2.5
    scaled = poly.moved(np.eye(2), [0.0, 0.0], s)
    shift = 3
    rolled = Polygon.from_vertices(np.roll(poly.vertices, -shift, axis=0))
    k = poly.n_edges
    for n in (2, 3, 4):
        for edges in list(combinations(range(k), n))[::5]:
            a = finger_position_region(poly, edges, MU)
            if not a.is_candidate:
                assert not finger_position_region(moved, edges, MU).is_candidate
                continue
            _compare(a, finger_position_region(moved, edges, MU), lambda l: l, rng)
            b = finger_position_region(scaled, edges, MU)
            assert b.volume == pytest.approx(a.volume * s**n, rel=1e-9, abs=1e-12)
            pts = rng.uniform(0, 1, (2000, n)) * a.lengths
            keep = far_from_planes(a, pts)
            assert np.array_equal(a.classify(pts[keep]), b.classify(s * pts[keep]))
            # rolled list: edge e becomes (e - shift) % k; order the fingers as given
            e2 = [(e - shift) % k for e in edges]
            c = finger_position_region(rolled, e2, MU)
            _compare(a, c, lambda l: l, rng)


@pytest.mark.parametrize("n", [2, 3, 4])
def test_span_vectors_complete_and_irredundant(n):
    """H1 (eq. 7) against LPs on {k >= 0 : E1 k = 0}: random points of the cone (LP vertices for
    random objectives on the slice sum k = 1) are nonnegative combinations of the span vectors
    (NNLS residual 0), and no span vector is a nonnegative combination of the others."""
    rng = np.random.default_rng(50 + n)
    poly = random_star(rng, 7)
    for edges in list(combinations(range(7), n))[::4]:
        reg = finger_position_region(poly, edges, MU)
        E1, H = reg.candidate.E1, reg.candidate.span_vectors
        N = 2 * n
        A_eq = np.vstack([E1, np.ones(N)])
        res = linprog(rng.normal(size=N), A_eq=A_eq, b_eq=[0, 0, 1], bounds=[(0, None)] * N, method="highs")
        if not reg.is_candidate:
            assert res.status == 2  # infeasible: the cone is {0}
            continue
        assert res.status == 0
        assert np.abs(H @ E1.T).max() < 1e-12 and H.min() >= 0
        for _ in range(3):
            res = linprog(rng.normal(size=N), A_eq=A_eq, b_eq=[0, 0, 1], bounds=[(0, None)] * N, method="highs")
            _, resid = nnls(H.T, res.x)
            assert resid < 1e-9
        for j in range(len(H)):
            others = np.delete(H, j, axis=0)
            if len(others):
                _, resid = nnls(others.T, H[j])
                assert resid > 1e-6


def test_halfspace_path_matches_brute_force(monkeypatch):
    """Large polytopes (n >= 5 fingers) go through qhull's halfspace intersection instead of
    brute-force vertex enumeration: both give the same volumes where both apply (n = 3, 4)."""
    from graspkit.planar import regions as R

    rng = np.random.default_rng(77)
    poly = random_convex(rng, 8)
    regs = [r for n in (3, 4) for r in pick_regions(poly, n, 3)]
    assert len(regs) >= 4
    monkeypatch.setattr(R, "MAX_SUBSETS", 0)
    for r in regs:
        q = finger_position_region(poly, r.edges, MU)
        assert q.volume == pytest.approx(r.volume, rel=1e-9, abs=1e-12)


def test_five_fingers_volume_monte_carlo():
    rng = np.random.default_rng(8)
    poly = random_convex(rng, 8)
    regs = pick_regions(poly, 5, 2)
    assert regs
    for reg in regs:
        pts = rng.uniform(0, 1, (40000, 5)) * reg.lengths
        p_hat = reg.contains(pts).mean()
        p = reg.volume / reg.box_volume
        assert abs(p_hat - p) <= 4 * np.sqrt(p * (1 - p) / len(pts)) + 1e-12
        sub = pts[:150][far_from_planes(reg, pts[:150])]
        for l, m in zip(sub, reg.contains(sub)):
            assert (coulomb_lp(reg, l, MU)[0] == 0) == bool(m)
