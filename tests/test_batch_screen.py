"""The certificate screens of graspkit.batch's "screen" route against the exact-cone conic reference.

Every decision of :func:`graspkit.batch._hard_screened` (spatial hard contacts, m >= 4) must be exact:
a force-closure certificate is an internal force strictly inside every cone (with ``G`` of full rank), a
not-force-closure certificate a wrench direction strictly inside every dual cone.  Checked here one
grasp at a time against graspkit.testing.reference_force_closure (clarabel, exact cones), stage by stage,
on seeded random grasps and on constructed marginal and degenerate ones; the margins must be the
documented bounds on the reference's margin s*.
"""

import numpy as np
import pytest

from graspkit.batch import STAGES, _hard_screened, as_batch, batch_force_closure
from graspkit.grasp import Grasp
from graspkit.testing import RECIPE_BOX, box_grasps, random_rotation, reference_force_closure, sphere_grasps

TOL = 1e-9
BOX = RECIPE_BOX


sphere, box = sphere_grasps, box_grasps  # the peer recipe's generators


def screened(P, N, mu):
    b = as_batch(P, N, "hard", mu)
    return _hard_screened(b.positions, b.normals, b.mu, tol=TOL), b


def check_decisions(P, N, mu):
    """Every decided grasp against the reference; returns the count of decisions per stage."""
    (margin, stage), b = screened(P, N, mu)
    counts = np.bincount(stage, minlength=len(STAGES))
    for k in np.flatnonzero(stage > 0):
        ref = reference_force_closure(Grasp.from_arrays(P[k], N[k], "hard", mu=list(b.mu[k])))
        where = (k, STAGES[stage[k]], margin[k], ref.margin)
        if margin[k] > TOL:  # certified force closure: 0 < margin <= s*
            assert ref.force_closure or ref.marginal, where
            assert margin[k] <= ref.margin + 1e-8, where
        elif margin[k] < -TOL:  # certified not force-closure: s* <= margin < 0
            assert not ref.force_closure, where
            assert ref.margin <= margin[k] + 1e-8, where
        else:  # bracket within the marginal band
            assert abs(ref.margin) <= 1e-7, where
    return counts


@pytest.mark.parametrize("shape", ["sphere", "box"])
@pytest.mark.parametrize("m", [4, 5, 6])
def test_every_stage_agrees_with_reference(shape, m):
    rng = np.random.default_rng(100 + m + (0 if shape == "sphere" else 50))
    P, N = (sphere if shape == "sphere" else box)(rng, 120, m)
    counts = check_decisions(P, N, 0.5)
    assert counts[2] > 0 and counts[4] > 0  # the normal-force screen and the barrier both decide
    if shape == "box" or m == 4:
        assert counts[3] > 0  # translations separate (all normals within a cap of half-angle atan(1/mu))
    assert counts[0] <= 3  # almost nothing is left to the exact route


def test_random_friction_and_tilted_normals_agree():
    rng = np.random.default_rng(11)
    P, N = sphere(rng, 200, 4)
    N = N + 0.5 * rng.normal(size=N.shape)
    mu = rng.uniform(0.1, 1.2, (200, 4))
    counts = check_decisions(P, N, mu)
    assert counts[2:].sum() >= 195


def test_square_at_tan_gamma_is_marginal_not_guessed():
    # four contacts on a square, normals tilted up by gamma: every force in a cone has f_z > 0 when
    # mu < tan(gamma) (no internal force at all), and force closure holds for mu > tan(gamma): s* = 0
    # exactly at mu = tan(gamma).  The screens must decide both sides and never guess at the boundary.
    gamma = 0.35
    a = np.pi / 2 * np.arange(4) + 0.1
    p = np.stack([np.cos(a), np.sin(a), 0 * a], axis=1)
    n = -np.cos(gamma) * p + np.sin(gamma) * np.array([0, 0, 1.0])
    mus = np.tan(gamma) * np.array([1 - 1e-3, 1 + 1e-3, 1.0, 1 - 1e-7, 1 + 1e-7])
    P, N = np.repeat(p[None], 5, 0), np.repeat(n[None], 5, 0)
    (margin, stage), _ = screened(P, N, mus[:, None])
    assert stage[0] > 0 and margin[0] < -TOL
    assert stage[1] > 0 and margin[1] > TOL
    for k in (2, 3, 4):  # within ~1e-7 of the boundary: marginal or left to the exact route
        assert stage[k] == 0 or abs(margin[k]) <= 1e-6, (k, margin[k])
    res = batch_force_closure(P, N, "hard", mus[:, None])
    assert res.force_closure.tolist()[:2] == [False, True] and not res.force_closure[2]
    check_decisions(P, N, mus[:, None])


def test_rank_deficient_grasps_never_certified_force_closure():
    # contacts on one line: G has rank 5 (no torque about the line), yet the squeeze along the line is
    # strictly inside every cone -- the normal-force candidate alone would call it force-closure
    x = np.array([-1.0, -0.3, 0.4, 1.0])
    P = np.zeros((3, 4, 3))
    P[:, :, 0] = x
    N = np.zeros((3, 4, 3))
    N[:, :, 0] = [1.0, 1.0, -1.0, -1.0]
    P[1, :, 1] = [0, 1e-12, -1e-12, 0]  # within rounding of a line
    P[2] = P[0]
    P[2, 1] = P[2, 0]  # repeated contacts
    P[2, 2] = P[2, 3]
    (margin, stage), _ = screened(P, N, 0.5)
    assert not (margin[stage > 0] > TOL).any()
    # (coincident contacts are a validation error of Grasp, hence of the exact route: two only)
    res = batch_force_closure(P[:2], N[:2], "hard", 0.5)
    assert not res.force_closure.any()
    for k in range(2):
        assert not reference_force_closure(Grasp.from_arrays(P[k], N[k], "hard", mu=0.5)).force_closure


def test_structural_boundary_box_grasps():
    # two fingers pressing on the top face, an opposed pair on the +-x faces: for some of these the
    # origin lies on the boundary of the wrench space for a structural reason (s* = 0 to ~1e-11)
    rng = np.random.default_rng(530)
    n = 150
    P = np.empty((n, 4, 3))
    N = np.zeros((n, 4, 3))
    P[:, :2, :2] = rng.uniform(-1, 1, (n, 2, 2)) * BOX[:2]
    P[:, :2, 2] = BOX[2]
    N[:, :2, 2] = -1.0
    for i, sx in ((2, 1.0), (3, -1.0)):
        P[:, i, 1:] = rng.uniform(-1, 1, (n, 2)) * BOX[1:]
        P[:, i, 0] = sx
        N[:, i, 0] = -sx
    counts = check_decisions(P, N, 0.5)
    assert counts[2:].sum() >= n - 5
    res = batch_force_closure(P, N, "hard", 0.5)
    refs = [reference_force_closure(Grasp.from_arrays(P[k], N[k], "hard", mu=0.5)) for k in range(n)]
    assert sum(r.marginal for r in refs) >= 3  # the construction does produce boundary grasps
    for k, r in enumerate(refs):
        if not r.marginal and not res.marginal[k]:
            assert bool(res.force_closure[k]) == r.force_closure, k
        if r.marginal:
            assert not res.force_closure[k]


def test_contacts_on_one_face_are_not_force_closure():
    rng = np.random.default_rng(4)
    P = np.zeros((20, 4, 3))
    P[..., :2] = rng.uniform(-1, 1, (20, 4, 2))
    P[..., 2] = 0.4
    N = np.zeros_like(P)
    N[..., 2] = -1.0
    (margin, stage), _ = screened(P, N, 0.5)
    # equal normals: no internal force has a positive total normal force (stage 1), else a translation
    assert np.isin(stage, [1, 3]).all() and (margin < -TOL).all()


def test_screen_and_exact_routes_same_verdicts_and_bracketing_margins():
    rng = np.random.default_rng(20240611)
    P1, N1 = sphere(rng, 300, 4)
    P2, N2 = box(rng, 300, 4)
    P, N = np.concatenate([P1, P2]), np.concatenate([N1, N2])
    fast = batch_force_closure(P, N, "hard", 0.5)
    exact = batch_force_closure(P, N, "hard", 0.5, exact_margin=True)
    np.testing.assert_array_equal(fast.force_closure, exact.force_closure)
    np.testing.assert_array_equal(fast.marginal, exact.marginal)
    s = fast.method == "screen"
    assert s.sum() >= 590
    fc = s & fast.force_closure
    no = s & ~fast.force_closure & ~fast.marginal
    assert (fast.margin[fc] <= exact.margin[fc] + 1e-9).all() and (fast.margin[fc] > TOL).all()
    assert (exact.margin[no] <= fast.margin[no] + 1e-9).all() and (fast.margin[no] < -TOL).all()


def test_screen_verdicts_invariant_under_rigid_motion_and_unit():
    rng = np.random.default_rng(6)
    P, N = sphere(rng, 300, 4)
    N = N + 0.3 * rng.normal(size=N.shape)
    base = batch_force_closure(P, N, "hard", 0.5)
    R = random_rotation(rng)
    for scale in (1.0, 1e3, 1e-3):
        moved = batch_force_closure(scale * P @ R.T + rng.normal(size=3) * 50, N @ R.T, "hard", 0.5)
        np.testing.assert_array_equal(moved.force_closure, base.force_closure)
        np.testing.assert_array_equal(moved.marginal, base.marginal)
    perm = batch_force_closure(P[:, [3, 1, 0, 2]], N[:, [3, 1, 0, 2]], "hard", 0.5)
    np.testing.assert_array_equal(perm.force_closure, base.force_closure)


def test_cli_batch_exact_margin_flag(tmp_path, capsys):
    from graspkit import cli

    rng = np.random.default_rng(8)
    P, N = sphere(rng, 40, 4)
    np.savez(tmp_path / "g.npz", positions=P, normals=N, mu=np.float64(0.5))
    out = {}
    for flag in ([], ["--exact-margin"]):
        path = tmp_path / f"r{len(flag)}.npz"
        assert cli.main(["batch", str(tmp_path / "g.npz"), "--out", str(path), "--quiet", *flag]) == 0
        out[len(flag)] = np.load(path, allow_pickle=True)
    capsys.readouterr()
    assert set(out[0]["method"]) == {"screen"} and set(out[1]["method"]) == {"socp"}
    np.testing.assert_array_equal(out[0]["force_closure"], out[1]["force_closure"])
    fc = out[0]["force_closure"]
    assert (out[0]["margin"][fc] <= out[1]["margin"][fc] + 1e-9).all()
