"""Paper 000 (Yu, Li & Tsuji), section 5: the quadrilateral (2,7), (2,2), (13,2), (8,7), mu = 0.5.

The paper prints 3 decimals; unless said otherwise values are compared to 1.5e-3 (half a unit of
the last digit for the printed value, plus up to a unit for values the paper derived from other
rounded numbers).  Many polytope matrices of section 5.2 are PDF-conversion garbage (the same two
matrices repeated under different names, eqs. 67-90; see ../shared/papers/README.md), so only the
polytopes whose printed vertices are coherent (eqs. 63, 65, 66) are tested against the text; the
rest is tested against the mathematics (cross-check tests in test_regions_crosscheck.py).

Paper numbering: edges 1, 2, 4 are graspkit's 0-based edges 0, 1, 3; span vectors h_1..h_4 are the
columns of eq. (57), which graspkit may list in another order -- ``paper_order`` finds the match.
"""

from __future__ import annotations

import numpy as np
import pytest

from graspkit.geometry import Polygon
from graspkit.planar import edge_candidate, edge_candidates, finger_forces, finger_position_region

VERTS = [(2, 7), (2, 2), (13, 2), (8, 7)]
MU = 0.5
TOL = 1.5e-3

#: Section 5: friction-cone edges e_i1, e_i2 for edges 1..4.
PAPER_E = {
    1: [(0.894, -0.447), (0.894, 0.447)],
    2: [(0.447, 0.894), (-0.447, 0.894)],
    3: [(-0.949, -0.316), (-0.316, -0.949)],
    4: [(-0.447, -0.894), (0.447, -0.894)],
}
#: Eq. (57), columns h_11..h_14 (rows k11 k12 k21 k22 k41 k42).
PAPER_H1 = np.array(
    [
        [0.000, 0.000, 0.000, 0.566],
        [0.000, 0.000, 0.566, 0.000],
        [0.000, 0.707, 0.000, 0.000],
        [0.707, 0.000, 0.424, 0.707],
        [0.000, 0.707, 0.707, 0.424],
        [0.707, 0.000, 0.000, 0.000],
    ]
)
#: Eqs. (59)-(62): P_j = {[c] l + d = 0}, l = [l1 l2 l4].
PAPER_P = np.array(
    [
        [0.000, 0.894, 0.894, -7.602],
        [0.000, 0.894, 0.894, -3.130],
        [0.716, 0.537, 0.894, -6.708],
        [1.192, 1.491, 0.894, -9.091],
    ]
)
L_A = np.array([2.016, 6.191, 1.300])  # eq. (68)
#: Eq. (69): columns of the force cone at l_a, rows f1x f1y f2x f2y f4x f4y.
PAPER_F = np.array(
    [
        [0.528, 0.157, 0.436, 0.000],
        [0.127, -0.078, 0.218, 0.000],
        [-0.232, -0.340, -0.104, -0.202],
        [0.464, 0.679, 0.446, 0.678],
        [-0.295, 0.182, -0.332, 0.202],
        [-0.591, -0.600, -0.665, -0.675],
    ]
)


@pytest.fixture(scope="module")
def poly():
    return Polygon.from_vertices(VERTS)


@pytest.fixture(scope="module")
def region(poly):
    return finger_position_region(poly, [0, 1, 3], MU)


def paper_order(region) -> list[int]:
    """graspkit's span-vector index of each paper column h_1j of eq. (57)."""
    H = region.candidate.span_vectors
    order = []
    for j in range(PAPER_H1.shape[1]):
        d = np.abs(H - PAPER_H1[:, j]).max(axis=1)
        order.append(int(np.argmin(d)))
    return order


def test_polygon_data(poly):
    # section 5: t_i and L_i as printed
    assert np.allclose(poly.edge_directions, [(0, -1), (1, 0), (-0.707, 0.707), (-1, 0)], atol=TOL)
    assert np.allclose(poly.edge_lengths, [5, 11, 7.071, 6], atol=TOL)


def test_cone_edges(poly):
    c = edge_candidate(poly, [0, 1, 2, 3], MU)  # all four edges: every e_ij
    for i in range(4):
        assert np.allclose(c.cone_edges[i], PAPER_E[i + 1], atol=TOL), i + 1


def test_all_four_triples_are_candidates(poly):
    cands = edge_candidates(poly, 3, MU)
    assert [c.edges for c in cands] == [(0, 1, 2), (0, 1, 3), (0, 2, 3), (1, 2, 3)]
    assert all(c.is_candidate for c in cands)
    # every span vector really balances the forces (eq. 4) and is >= 0
    for c in cands:
        assert np.all(c.span_vectors >= 0)
        assert np.abs(c.span_vectors @ c.E1.T).max() < 1e-12


def test_h1_eq57(region):
    H = region.candidate.span_vectors
    assert H.shape == (4, 6)
    order = paper_order(region)
    assert sorted(order) == [0, 1, 2, 3]
    # the paper's columns have unit norm too, so "up to positive scale" is equality here
    assert np.allclose(H[order].T, PAPER_H1, atol=TOL)


def test_hyperplanes_eqs59_62(region):
    """P_1..P_4 up to a positive factor: the paper scales each so that its l4 coefficient is
    0.894 (= 2/sqrt(5)); graspkit's g_j uses the unit-norm h_1j.  With that scale graspkit gives
    P_1..P_3 as printed (-7.6026, -3.1305; 0.7155 0.5367 -6.7082) but P_4 = [1.1926 1.4907
    0.8944] l - 9.0933 where eq. (62) prints -9.091: the offset is off by 2.3e-3, more than the
    printed rounding.  Recomputing with the paper's rounded e_ij and h_14 (0.566/0.707/0.424) gives
    -9.098, so that is not the explanation either; the other three hyperplanes agree to 5e-4 and
    P_4's coefficients to 6e-4, so this is taken as a rounding/printing slip in eq. (62).
    Tolerance for P_4: 2.5e-3."""
    order = paper_order(region)
    for j, idx in enumerate(order):
        c, d = region.coefficients[idx], region.offsets[idx]
        scale = (2 / np.sqrt(5)) / c[2]
        assert scale > 0
        got = np.append(c, d) * scale
        tol = 2.5e-3 if j == 3 else TOL
        assert np.allclose(got, PAPER_P[j], atol=tol), (j + 1, got)


def test_v12_1_empty(region):
    """Eq. (63): V_12^1 = {g_1 >= 0, g_2 <= 0} in the box is empty (P_1 and P_2 are parallel:
    g_1 >= 0 needs l2 + l4 >= 8.5, g_2 <= 0 needs l2 + l4 <= 3.5)."""
    q, r = [o + 1 for o in paper_order(region)[:2]]
    p = region.paper_polytope(q, r, 1)
    assert p.is_empty and p.volume == 0.0
    assert not region.paper_polytope(q, r, 2).is_empty


def _same_vertex_set(got: np.ndarray, want: np.ndarray, tol: float) -> bool:
    if len(got) != len(want):
        return False
    d = np.abs(got[:, None, :] - want[None, :, :]).max(axis=2)
    return bool(np.all(d.min(axis=0) <= tol) and np.all(d.min(axis=1) <= tol))


def test_v34_1_eq65(region):
    """Eq. (65): V_34^1 has the four printed vertices (0,2.5,6), (5,0,3.5), (3.125,0,6), (1.875,0,6)."""
    o = paper_order(region)
    p = region.paper_polytope(o[2] + 1, o[3] + 1, 1)
    want = np.array([[0, 2.5, 6], [5, 0, 3.5], [3.125, 0, 6], [1.875, 0, 6]])
    assert _same_vertex_set(p.vertices, want, TOL)


def test_v34_2_eq66_and_la(region):
    """Eq. (66) with its continuation after Fig. 7 (the eight columns beta_1..beta_8): V_34^2.

    The paper prints 6.098 and 2.099 where the exact vertices are (0, 6.1, 0) and (5, 2.1, 0):
    both lie on P_4, and the paper's rounded P_4 (eq. 62) gives 9.091/1.491 = 6.0973 and
    (9.091 - 5*1.192)/1.491 = 2.0999 -- so the paper computed them from the rounded hyperplane.
    Tolerance 3e-3 for that reason.  l_a (eq. 68) is the mean of these eight vertices
    (beta_i = 0.125)."""
    o = paper_order(region)
    p = region.paper_polytope(o[2] + 1, o[3] + 1, 2)
    want = np.array(
        [[0, 2.5, 6], [5, 0, 3.5], [1.125, 11, 0], [0, 6.098, 0], [5, 2.099, 0], [5, 5.833, 0], [0, 11, 0.9], [0, 11, 0]]
    )
    assert _same_vertex_set(p.vertices, want, 3e-3)
    assert np.allclose(p.vertices.mean(axis=0), L_A, atol=TOL)
    assert p.contains(L_A)


def test_union_of_paper_polytopes_is_region(region):
    """Eq. (49)/(67): V_l is the union of the V_qr; the volume of the exact description
    (box minus two convex sets) is at least every V_qr's and l_a is graspable."""
    for p in region.paper_polytopes:
        assert p.volume <= region.volume + 1e-9
        if not p.is_empty:
            assert np.all(region.contains(p.vertices))
    assert region.classify(L_A) == 3  # force closure


def test_force_cone_eq69(region):
    """Eq. (69), up to the order of the columns.  The paper's last entry, f_4y = -0.675 of the
    fourth column, violates force balance: that column has f_1 = 0, so f_4 = -f_2 and
    f_4y = -0.678 (graspkit's value, and the paper's own f_2y of that column).  Asserted: -0.678."""
    ff = finger_forces(region, L_A)
    F = ff.span_vectors
    assert F.shape == (4, 6)
    want = PAPER_F.copy()
    want[5, 3] = -0.678
    for j in range(4):
        d = np.abs(F - want[:, j]).max(axis=1)
        assert d.min() <= TOL, (j, F[np.argmin(d)])
    # each column is balanced (force and moment) and inside the friction cones
    r = ff.points
    for f in F.reshape(4, 3, 2):
        assert np.abs(f.sum(axis=0)).max() < 1e-12
        assert abs(np.sum(r[:, 0] * f[:, 1] - r[:, 1] * f[:, 0])) < 1e-12
    # Fig. 8(d): one ray has finger 1 carrying no force
    assert np.sum(np.all(np.abs(F[:, :2]) < 1e-12, axis=1)) == 1
    assert ff.force_closure and ff.margin > 0
    rep = ff.representative
    assert np.abs(rep.sum(axis=0)).max() < 1e-9
