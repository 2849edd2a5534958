"""Batched exact force closure (graspkit.batch) against an independent exact-cone conic test.

Reference: graspkit.testing.reference_force_closure (force-space SOCP, clarabel, exact cones). Grasps
are the benchmark's recipe (../shared/peers/dexnet_bench.py: 3 contacts on a unit sphere and on a
1.0 x 0.6 x 0.4 box, inward normals, mu = 0.5), re-generated here with a seeded RNG, plus random
ellipsoid grasps with per-contact mu, planar grasps, and 4-contact grasps (certified route).
"""

import numpy as np
import pytest

from graspkit.batch import batch_force_closure
from graspkit.errors import SpecError
from graspkit.grasp import Grasp
from graspkit.testing import box_grasps, random_rotation, reference_force_closure, sphere_grasps



sphere, box = sphere_grasps, box_grasps  # the peer recipe's generators


def check_against_reference(P, N, mu, models="hard", **kw):
    res = batch_force_closure(P, N, models, mu, **kw)
    compared = 0
    for k in range(len(P)):
        muk = mu if (mu is None or np.isscalar(mu)) else list(mu[k])
        ref = reference_force_closure(Grasp.from_arrays(P[k], N[k], models, mu=muk))
        if ref.marginal or res.marginal[k]:
            continue
        compared += 1
        assert bool(res.force_closure[k]) == ref.force_closure, (k, res.margin[k], ref.margin)
    return res, compared


@pytest.mark.parametrize("shape", ["sphere", "box"])
def test_three_contacts_agree_with_conic_reference(shape):
    rng = np.random.default_rng(20240611)
    P, N = (sphere if shape == "sphere" else box)(rng, 150, 3)
    res, compared = check_against_reference(P, N, 0.5)
    assert set(res.method) == {"triangle"}
    assert compared >= 140  # almost none is marginal with exact cones
    assert 0 < res.force_closure.sum() < len(P)  # both verdicts occur


def test_three_contacts_random_mu_agree():
    rng = np.random.default_rng(7)
    P, _ = sphere(rng, 150, 3)
    N = -P + 0.3 * rng.normal(size=P.shape)
    mu = rng.uniform(0.15, 1.0, (150, 3))
    res, compared = check_against_reference(P, N, mu)
    assert compared >= 140 and 0 < res.force_closure.sum() < 150


def test_planar_three_contacts_agree():
    rng = np.random.default_rng(3)
    P = rng.normal(size=(120, 3, 2))
    N = -P + 0.4 * rng.normal(size=P.shape)
    res, compared = check_against_reference(P, N, 0.4)
    assert compared >= 110 and 0 < res.force_closure.sum() < 120


@pytest.mark.parametrize("shape", ["sphere", "box"])
@pytest.mark.parametrize("exact_margin", [False, True])
def test_four_contacts_agree_with_conic_reference(shape, exact_margin):
    # exact_margin=False: the "screen" route (certificates); True: the "socp" route (s* itself)
    rng = np.random.default_rng(20240612)
    P, N = (sphere if shape == "sphere" else box)(rng, 120, 4)
    res, compared = check_against_reference(P, N, 0.5, exact_margin=exact_margin)
    assert np.count_nonzero(res.method == ("socp" if exact_margin else "screen")) >= 110
    assert compared >= 100 and 0 < res.force_closure.sum() < len(P)


def test_socp_margin_equals_reference_margin():
    # same program, independent solvers (batched barrier here, clarabel there): same optimum
    rng = np.random.default_rng(21)
    cases = [
        ("hard", 5, 0.5, None),
        ("soft_elliptic", 3, 0.4, 0.05),
        (["hard", "soft_elliptic", "frictionless", "hard"], 4, 0.6, 0.1),
    ]
    for models, m, mu, spin in cases:
        P, _ = sphere(rng, 25, m)
        N = -P + 0.3 * rng.normal(size=P.shape)
        res = batch_force_closure(P, N, models, mu, spin, exact_margin=True)
        assert np.count_nonzero(res.method == "socp") >= 15
        for k in np.flatnonzero(res.method == "socp")[:15]:
            g = Grasp.from_arrays(P[k], N[k], models, mu=mu, mu_spin=spin)
            ref = reference_force_closure(g)
            assert res.margin[k] == pytest.approx(ref.margin, abs=1e-8), (models, k)


def test_frictionless_grasps_socp_route():
    # frictionless force closure needs >= 7 contacts (Markenscoff et al.); 6 never suffice
    rng = np.random.default_rng(22)
    for m, expect_some in ((6, False), (9, True)):
        P, N = sphere(rng, 60, m)
        N = N + 0.4 * rng.normal(size=N.shape)
        res, compared = check_against_reference(P, N, None, "frictionless")
        assert compared >= 50
        assert bool(res.force_closure.any()) is expect_some


def test_symmetric_grasp_marginal_exactly_at_tan_gamma():
    # three contacts at 120 degrees, normals tilted out of the plane by gamma: the wedge in the plane
    # has half-angle arccos(cos(alpha)/cos(gamma)), so force closure iff mu > tan(gamma) exactly.
    gamma = 0.3
    a = 2 * np.pi * np.arange(3) / 3
    p = np.stack([np.cos(a), np.sin(a), 0 * a], axis=1)
    n = -np.cos(gamma) * p + np.sin(gamma) * np.array([0, 0, 1.0])
    mus = np.tan(gamma) * np.array([1 - 1e-3, 1.0, 1 + 1e-3])
    res = batch_force_closure(np.repeat(p[None], 3, 0), np.repeat(n[None], 3, 0), "hard", mus[:, None])
    assert res.force_closure.tolist()[0::2] == [False, True]
    assert res.marginal.tolist()[0::2] == [False, False]
    # at mu = tan(gamma) the margin is sin(theta) with theta ~ sqrt(rounding of alpha - gamma): tiny
    assert abs(res.margin[1]) < 1e-7
    # and the certified single-grasp test agrees away from the boundary
    ref = reference_force_closure(Grasp.from_arrays(p, n, "hard", mu=mus[2]))
    assert ref.force_closure


def test_invariant_under_rigid_motion_unit_change_and_permutation():
    rng = np.random.default_rng(5)
    P, _ = sphere(rng, 300, 3)
    N = -P + 0.3 * rng.normal(size=P.shape)
    base = batch_force_closure(P, N, "hard", 0.5)
    R = random_rotation(rng)
    t = rng.normal(size=3) * 100
    for scale in (1.0, 1000.0, 1e-3):  # metres -> millimetres -> kilometres
        moved = batch_force_closure(scale * P @ R.T + t, N @ R.T, "hard", 0.5)
        np.testing.assert_array_equal(moved.force_closure, base.force_closure)
        np.testing.assert_allclose(moved.margin, base.margin, atol=1e-9)
    perm = batch_force_closure(P[:, [2, 0, 1]], N[:, [2, 0, 1]], "hard", 0.5)
    np.testing.assert_allclose(perm.margin, base.margin, atol=1e-12)


def test_verdict_not_unit_dependent_unlike_absolute_threshold():
    # The peer (Dex-Net force_closure_qp) calls a grasp force-closure when its QP residual is below an
    # absolute 1e-3, so shrinking the object changes its verdict.  Here a grasp with a small margin
    # keeps its verdict and its margin from micrometres to kilometres.
    gamma = 0.3
    a = 2 * np.pi * np.arange(3) / 3
    p = np.stack([np.cos(a), np.sin(a), 0 * a], axis=1)
    n = -np.cos(gamma) * p + np.sin(gamma) * np.array([0, 0, 1.0])
    mu = np.tan(gamma) * (1 + 1e-4)
    scales = 10.0 ** np.arange(-6, 4)
    res = batch_force_closure(scales[:, None, None] * p[None], np.repeat(n[None], len(scales), 0), "hard", mu)
    assert res.force_closure.all()
    np.testing.assert_allclose(res.margin, res.margin[0], rtol=1e-9)


def test_collinear_contacts_take_certified_route():
    p = np.array([[[-1.0, 0, 0], [0, 0, 0], [1, 0, 0]]])
    n = np.array([[[1.0, 0, 0], [0, 1, 0], [-1, 0, 0]]])
    res = batch_force_closure(p, n, "hard", 0.5)
    assert res.method[0] == "certified" and not res.force_closure[0]


def test_bad_input_one_line_errors():
    with pytest.raises(SpecError, match=r"normals\[0\]\[1\]: must be a non-zero vector"):
        batch_force_closure(np.ones((1, 3, 3)), np.array([[[1, 0, 0], [0, 0, 0], [0, 1, 0]]]), "hard", 0.5)
    with pytest.raises(SpecError, match=r"mu\[0\]\[2\]: must be > 0"):
        batch_force_closure(np.eye(3)[None], -np.eye(3)[None], "hard", [0.5, 0.5, -1])
    with pytest.raises(SpecError, match="normals: must have the shape"):
        batch_force_closure(np.eye(3)[None], np.eye(3)[None, :2], "hard", 0.5)


def test_hull_boundary_grasps_are_certified_not_force_closure():
    # Box grasps where two fingers squeeze along their line while the third cannot push in the plane
    # of the three: the origin lies exactly on the boundary of the wrench space (the conic reference
    # finds a margin ~1e-11 and calls them marginal; the peer's README counts 74 such "marginal"
    # grasps).  The verdict is not in doubt: every internal force lies in the contacts' plane, and a
    # contact whose normal makes an angle > arctan(mu) with that plane can only carry f = 0 there,
    # which is not strictly inside its cone.  Checked here independently of graspkit.batch.
    rng = np.random.default_rng(20240611)
    P, N = box(rng, 300, 3)
    res = batch_force_closure(P, N, "hard", 0.5)
    seen = 0
    for k in range(len(P)):
        ref = reference_force_closure(Grasp.from_arrays(P[k], N[k], "hard", mu=0.5))
        if not ref.marginal:
            continue
        seen += 1
        nu = np.cross(P[k, 1] - P[k, 0], P[k, 2] - P[k, 0])
        nu /= np.linalg.norm(nu)
        assert np.max(np.abs(N[k] @ nu)) > np.sin(np.arctan(0.5))  # some cone misses the plane
        assert not res.force_closure[k] and not res.marginal[k] and res.margin[k] < -1e-3
    assert seen >= 5


@pytest.mark.parametrize("m", [2, 4, 5])
def test_planar_socp_route_agrees_with_conic_reference(m):
    rng = np.random.default_rng(30 + m)
    P = rng.normal(size=(80, m, 2))
    N = -P + 0.4 * rng.normal(size=P.shape)
    res, compared = check_against_reference(P, N, 0.4)
    assert set(res.method) == {"socp"} and compared >= 75
    assert 0 < res.force_closure.sum() < len(P)
