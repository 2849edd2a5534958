"""Paper 002 (Demmel & Lafferriere 1989): appendix A pencils, Theorem 5.1, section 6 Procedure on the
degenerate families, per-contact friction (section 7.2) and invariants.

Reference values are either printed in the paper (matrices of appendix A), closed forms derived in
the comments, or an independent linear program (bisection on mu, tests/test_forces_crosscheck.py).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from graspkit.errors import SpecError
from graspkit.forces import three_finger_forces
from graspkit.forces.pencil import (
    SIGN_PATTERNS,
    det_coefficients,
    is_singular,
    kronecker_structure,
    pencil_matrices,
    polynomial_null_vector,
)
from graspkit.forces.three_finger import evaluate_directions

from test_forces_crosscheck import ATOL, RTOL, _check_lp_certificate, grasp_set, lp_bisection

LAMS = (-1.7, 0.0, 0.4, 3.0)


def _agree(a, b):
    if a is None or b is None:
        return a is None and b is None
    return abs(a - b) <= ATOL + RTOL * max(abs(a), abs(b))


# ----------------------------------------------------------------------------- appendix A, case 2

CASE2_P = np.array([[-1.0, 0.0], [0.0, 0.0], [1.0, 0.0]])
# the printed pencil rows (t_i + lam n_i, ...) = (-1, -lam, .), (1, lam, .), (-1, -lam, .) give
# t = (-1,0), (1,0), (-1,0) and n = (0,-1), (0,1), (0,-1), i.e. t_i = -R90 n_i.
CASE2_N = np.array([[0.0, -1.0], [0.0, 1.0], [0.0, -1.0]])


def test_case2_pencil_is_the_printed_one_and_singular():
    # the printed rows need t_i = -R90 n_i: graspkit's pattern (-1, -1, -1) (= (1, 1, 1) with -mu)
    A, B = pencil_matrices(CASE2_P, CASE2_N, (-1, -1, -1))
    for lam in LAMS:
        printed = np.array([[-1, -lam, -1], [1, lam, 0], [-1, -lam, 1]], dtype=float)
        np.testing.assert_allclose(A - lam * B, printed, atol=1e-15)
    assert is_singular(A, B)
    np.testing.assert_allclose(det_coefficients(A, B), 0.0, atol=1e-15)


def test_case2_printed_equivalence_and_kronecker_form():
    A, B = pencil_matrices(CASE2_P, CASE2_N, (-1, -1, -1))
    P = np.array([[0, -1, 0], [0, 1, 1], [1, 2, 1]], dtype=float)
    Q = np.diag([-1.0, 1.0, 1.0])
    for lam in LAMS:
        np.testing.assert_allclose(P @ (A - lam * B) @ Q, [[1, -lam, 0], [0, 0, 1], [0, 0, 0]], atol=1e-14)
    # The text calls this L1 + N0 + L0^T; the 1 x 1 block [1] is N_1 (an eigenvalue at infinity:
    # B has rank 1 < normal rank 2), so the form is R1 + L1 + L0^T as Theorem A.2 lists.
    assert kronecker_structure(A, B) == "R1+L1+L0T"
    assert np.linalg.matrix_rank(B) == 1
    pnv = polynomial_null_vector(A, B)
    assert pnv.degree == 1
    for lam in LAMS:  # null vector proportional to [lam, -1, 0] (printed)
        v = pnv(lam)
        assert abs(np.cross(v, [lam, -1.0, 0.0])).max() < 1e-12


def test_case2_optimum_is_frictionless_three_point_bend():
    # The text says collinear contacts only give forces along their line (x-axis), which here needs
    # infinite friction.  But [lam, -1, 0] at lam = 0 is the direction (0, -1) of the normals, and
    # eq. 11 has the solution eps = (1, 2, 1)/4: equal and opposite outer forces, double middle one.
    r = three_finger_forces(CASE2_P, CASE2_N)
    assert r.mu_star == pytest.approx(0.0, abs=1e-15)
    assert r.case == "parallel"
    np.testing.assert_allclose(r.forces, [[0, -0.25], [0, 0.5], [0, -0.25]], atol=1e-14)
    assert lp_bisection(CASE2_P, CASE2_N) == 0.0
    assert 0 in r.singular_patterns


# ----------------------------------------------------------------------------- appendix A, case 3


def _case3(angles):
    p = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    n = np.array([-1.0, 0.0]) - p
    return p, n / np.linalg.norm(n, axis=1, keepdims=True)


@pytest.mark.parametrize("angles", [(0.3, 1.0, 2.5), (0.7, 2.0, 4.0), (-2.9, -1.0, -0.2)])
def test_case3_null_vector_with_consistent_tangents(angles):
    # With t_i = R90 n_i (graspkit's convention) P(lam) = [lam^2 - 1, 2 lam, lam^2 + 1] is a null
    # vector for ANY three points of the circle: the directed angle between the lines p_i -> (-1, 0)
    # and p_i -> p is the same for all p_i (inscribed angles, mod pi).
    p, n = _case3(np.array(angles))
    A, B = pencil_matrices(p, n)
    for lam in LAMS:
        np.testing.assert_allclose((A - lam * B) @ [lam**2 - 1, 2 * lam, lam**2 + 1], 0.0, atol=1e-12)
    assert kronecker_structure(A, B) == "L2+L0T"
    assert polynomial_null_vector(A, B).degree == 2


def test_case3_with_the_papers_tangents_needs_points_on_one_side():
    # The text takes t_i parallel to p_i -> (1, 0).  That is R90 n_i on the upper half circle and
    # -R90 n_i on the lower half, so the claimed null vector holds only when the three points lie on
    # the same side of the diameter; with points on both sides its row for the odd point is not 0.
    p, n = _case3(np.array([0.7, 2.0, 4.0]))
    t = np.array([1.0, 0.0]) - p
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    M = np.column_stack([t, -np.einsum("ij,ij->i", p, t)])
    Mbar = np.column_stack([-n, np.einsum("ij,ij->i", p, n)])
    lam = 0.5
    res = (M - lam * Mbar) @ [lam**2 - 1, 2 * lam, lam**2 + 1]
    assert abs(res[0]) < 1e-12 and abs(res[1]) < 1e-12 and abs(res[2]) > 1.0
    assert kronecker_structure(M, Mbar) == "R3"  # that pencil is regular


def test_case3_every_center_on_the_circle_is_infeasible():
    # The text: "all points p on the unit circle are possible centers of grasp".  They are points of
    # equal friction angle, but none is an equilibrium: mu = 0 puts the point at (-1, 0), toward
    # which three forces from points of the same circle cannot balance, d(mu) = mu^2 + 1 has no real
    # root, and along the family the eq.-10 coefficients never share a sign.  With these inward
    # normals no grasp exists at any friction (the LP agrees).
    p, n = _case3(np.array([0.3, 1.0, 2.5]))
    A, B = pencil_matrices(p, n)
    for lam in np.linspace(-20, 20, 401):
        P = np.array([lam**2 - 1, 2 * lam, lam**2 + 1])
        mu, _ = evaluate_directions(p, n, P[:2] / P[2] - p)
        assert mu == np.inf
    r = three_finger_forces(p, n)
    assert r.mu_star is None and 0 in r.singular_patterns
    assert lp_bisection(p, n, iters=0) is None
    # with the normals of one contact reversed an equilibrium exists; the LP agrees with mu*
    n2 = n * np.array([[1.0], [-1.0], [1.0]])
    r2 = three_finger_forces(p, n2)
    assert r2.exists and _agree(r2.mu_star, lp_bisection(p, n2, iters=60))


# ----------------------------------------------------------------------------- appendix A, case 4

CASE4_P = np.array([[0.0, 0.0], [-1.0, 0.0], [0.0, -1.0]])
CASE4_N = np.array([[0.0, -1.0]] * 3)


def test_case4_printed_pencil_and_form():
    A, B = pencil_matrices(CASE4_P, CASE4_N)
    P = np.array([[1, 0, 0], [-1, 1, 0], [-1, 0, 1]], dtype=float)
    for lam in LAMS:
        np.testing.assert_allclose(A - lam * B, [[1, -lam, 0], [1, -lam, 1], [1, -lam, -lam]], atol=1e-15)
        np.testing.assert_allclose(P @ (A - lam * B), [[1, -lam, 0], [0, 0, 1], [0, 0, -lam]], atol=1e-15)
    # The theorem says case 4 could not be ruled out; the construction shows it occurs.
    assert kronecker_structure(A, B) == "L1+L1T"


def test_case4_no_grasp_is_a_result_not_an_exception():
    # All three inward normals are (0, -1): every pushing force has f_y <= 0, so the sum is zero
    # only with tangent forces (infinite friction).  mu_star is None, not inf, not an exception.
    r = three_finger_forces(CASE4_P, CASE4_N)
    assert r.mu_star is None and not r.exists and r.case == "none" and r.forces is None
    assert r.to_dict()["mu_star"] is None
    assert lp_bisection(CASE4_P, CASE4_N, iters=0) is None


# ----------------------------------------------------------------------------- case 1, Theorem 5.1


def test_case1_regular_convex_grasp_prop_5_2():
    # Paper 000's quadrilateral (examples/quadrilateral.yaml): convex, normals not in a half plane.
    p = np.array([[2.0, 4.984], [8.191, 2.0], [6.7, 7.0]])
    n = np.array([[1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
    for s in SIGN_PATTERNS:
        A, B = pencil_matrices(p, n, s)
        assert kronecker_structure(A, B) == "R3"
        assert abs(np.linalg.det(B)) > 1e-3  # Proposition 5.2: Mbar nonsingular
    r = three_finger_forces(p, n)
    # optimum: the two-finger grasp between contacts 2 and 3 (edges 2 and 4 are parallel):
    # tan = |8.191 - 6.7| / |7 - 2| = 0.2982
    assert r.mu_star == pytest.approx(1.491 / 5.0, rel=1e-12)
    assert r.case == "pair" and r.active == (1, 2)
    assert _agree(r.mu_star, lp_bisection(p, n))


def test_theorem_5_1_parallel_eigenvector_is_the_force_direction():
    # For every random grasp whose optimum is a set of parallel forces (case (b), last coordinate 0),
    # the null vector [x, y, 0] of the pencil at the eigenvalue gives the force direction (x, y); the
    # reading F_i = [-y, x] of Theorem 5.1 is perpendicular and needs a different friction.
    seen = 0
    for _, p, n in grasp_set(20260514, 400):
        r = three_finger_forces(p, n)
        if r.case != "parallel" or r.mu_star < 1e-3 or r.detail.get("singular"):
            continue
        seen += 1
        c = p.mean(0)
        q = (p - c) / np.max(np.linalg.norm(p - c, axis=1))
        A, B = pencil_matrices(q, n, SIGN_PATTERNS[r.detail["pattern"]])
        v = np.linalg.svd(A - r.detail["eigenvalue"] * B)[2][-1]
        assert abs(v[2]) < 1e-9
        assert abs(v[0] * r.direction[1] - v[1] * r.direction[0]) < 1e-9  # (x, y) is the force direction
        mu_perp, _ = evaluate_directions(p, n, np.repeat([[-v[1], v[0]]], 3, axis=0))
        assert not _agree(mu_perp if np.isfinite(mu_perp) else None, r.mu_star)
        assert _check_lp_certificate(p, n, r.mu_star)
    assert seen >= 5


# ----------------------------------------------------------------------------- degenerate families


@pytest.mark.parametrize(
    "family", ["collinear", "parallel_normals", "vertex", "near_parallel", "eigen_at_contact", "antipodal", "case2", "case3"]
)
def test_degenerate_family_against_lp(family):
    grasps = [g for g in grasp_set(5, 16 * 12) if g[0] == family][:12]
    assert len(grasps) == 12
    for _, p, n in grasps:
        r = three_finger_forces(p, n)
        assert _agree(r.mu_star, lp_bisection(p, n, iters=60)), (family, p.tolist(), n.tolist(), r.mu_star)
        if r.exists:  # the forces are an equilibrium within the friction they claim
            f = r.forces
            assert np.linalg.norm(f.sum(0)) < 1e-9
            assert abs(np.sum(p[:, 0] * f[:, 1] - p[:, 1] * f[:, 0])) < 1e-9 * (1 + np.abs(p).max())
            fn = np.einsum("ij,ij->i", f, n)
            ft = f[:, 1] * n[:, 0] - f[:, 0] * n[:, 1]
            assert np.all(np.abs(ft) <= r.mu_star * fn + 1e-9)
            assert np.sum(np.linalg.norm(f, axis=1)) == pytest.approx(1.0)


def test_eigen_point_at_contact_is_not_the_zero_force():
    # An eigen-point at a contact p_0 makes F_0 = 0 in eq. 10, which then admits eps = (1, 0, 0):
    # the all-zero force.  It must be rejected (the contact candidate F_0 = n_0 covers p_0).
    p = np.array([[0.0, 0.0], [2.0, 0.0], [0.0, 2.0]])
    n = np.array([[0.6, 0.8], [-1.0, 0.0], [0.0, -1.0]])
    mu, f = evaluate_directions(p, n, np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]))
    assert mu == np.inf and not f.any()
    hits = 0
    for _, p, n in [g for g in grasp_set(20260514, 600) if g[0] == "eigen_at_contact"]:
        r = three_finger_forces(p, n)
        hits += r.case == "contact"
        for cd in r.candidates:  # no candidate is the zero force
            assert not np.isfinite(cd.mu) or np.sum(np.linalg.norm(cd.forces, axis=1)) == pytest.approx(1.0)
        assert _check_lp_certificate(p, n, r.mu_star) if r.exists else lp_bisection(p, n, iters=0) is None
    assert hits >= 1


def test_two_finger_optimum():
    # antipodal pair along the x-axis with 0.1 rad tilt; a third contact far off to the side
    R = lambda x: np.array([[math.cos(x), -math.sin(x)], [math.sin(x), math.cos(x)]])
    p = np.array([[-1.0, 0.0], [1.0, 0.0], [0.0, 3.0]])
    n = np.array([R(0.1) @ [1.0, 0], R(-0.05) @ [-1.0, 0], [1.0, 0.0]])
    r = three_finger_forces(p, n)
    assert r.mu_star == pytest.approx(math.tan(0.1), rel=1e-12)
    assert r.case == "pair" and r.active == (0, 1)
    np.testing.assert_allclose(np.abs(r.direction), [1.0, 0.0], atol=1e-15)
    assert _agree(r.mu_star, lp_bisection(p, n))


# ----------------------------------------------------------------------------- section 7.2


def test_per_contact_friction_scales_with_weights():
    # beta = c (1, 1, 1) gives k = mu*/c exactly (eq. 15 with D = c I)
    for _, p, n in grasp_set(11, 40):
        r1 = three_finger_forces(p, n)
        r2 = three_finger_forces(p, n, weights=[2.5, 2.5, 2.5])
        if r1.exists:
            assert r2.mu_star == pytest.approx(r1.mu_star / 2.5, rel=1e-9, abs=1e-15)
            assert r2.holds == (r2.mu_star <= 1 + 1e-9)
        else:
            assert r2.mu_star is None and r2.holds is False


def test_per_contact_two_finger_closed_form():
    # antipodal pair: k = max(tan(a_i) / beta_i) over the two carrying contacts
    R = lambda x: np.array([[math.cos(x), -math.sin(x)], [math.sin(x), math.cos(x)]])
    p = np.array([[-1.0, 0.0], [1.0, 0.0], [0.0, 3.0]])
    n = np.array([R(0.1) @ [1.0, 0], R(-0.3) @ [-1.0, 0], [1.0, 0.0]])
    r = three_finger_forces(p, n, weights=[0.05, 0.6, 1.0])
    assert r.mu_star == pytest.approx(max(math.tan(0.1) / 0.05, math.tan(0.3) / 0.6), rel=1e-12)
    assert r.holds is False


# ----------------------------------------------------------------------------- invariants


def test_invariance_rigid_motion_scaling_permutation():
    rng = np.random.default_rng(3)
    for _, p, n in grasp_set(17, 120):
        r = three_finger_forces(p, n)
        th = rng.uniform(0, 2 * np.pi)
        R = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
        s = 10 ** rng.uniform(-3, 3)
        q = s * p @ R.T + rng.uniform(-100, 100, 2)
        m = n @ R.T
        perm = rng.permutation(3)
        r2 = three_finger_forces(q[perm], m[perm])
        assert _agree(r.mu_star, r2.mu_star), (p.tolist(), n.tolist(), r.mu_star, r2.mu_star)


def test_grip_scaling_and_bad_input():
    p = np.array([[2.0, 4.984], [8.191, 2.0], [6.7, 7.0]])
    n = np.array([[1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
    r = three_finger_forces(p, n, grip=20.0)
    assert np.sum(np.linalg.norm(r.grip_forces, axis=1)) == pytest.approx(20.0)
    with pytest.raises(SpecError, match=r"positions: must have shape \(3, 2\)"):
        three_finger_forces(p[:2], n[:2])
    with pytest.raises(SpecError, match=r"normals\[1\]: must be a non-zero vector"):
        three_finger_forces(p, [[1, 0], [0, 0], [0, 1]])
    with pytest.raises(SpecError, match=r"positions\[1\]: coincides with positions\[0\]"):
        three_finger_forces([[0, 0], [0, 0], [1, 1]], n)
    with pytest.raises(SpecError, match=r"weights\[2\]: must be > 0"):
        three_finger_forces(p, n, weights=[1, 1, -1])
    with pytest.raises(SpecError, match="grip: must be > 0"):
        three_finger_forces(p, n, grip=0)
