"""Algorithm 1 on planar faces against a stronger search (graspkit.testing.strong_planar_zeta_star:
440 starts, none abandoned, the joint solver from the 8 best unconverged ends).

The cases are the three of the 188-case harness (seeded grasps 0-59 at rho 0.5, 1.5, 2.5 and the
wedge; bench/check_alg1_global.py) where zeta_star with 4 starts fell short of the stronger search
before this session's changes (6 starts on planar faces, the SQP's multipliers after failed steps).
"""

import numpy as np
import pytest

from graspkit.robustness import zeta_star
from graspkit.testing import attained_zeta, seeded_planar_face_grasp, strong_planar_zeta_star


@pytest.mark.parametrize("index, rho, four_starts", [(17, 1.5, -1.249e-16), (38, 2.5, 2.1374110)])
def test_default_starts_reach_the_stronger_search(index, rho, four_starts):
    g = seeded_planar_face_grasp(index)
    strong, _ = strong_planar_zeta_star(g, rho)
    res = zeta_star(g, rho)
    # the default (6 starts on planar faces) reaches the stronger search's maximum, which 4 starts
    # missed (before this session) by 2.9e-3 (grasp 17: a zero value at 2x its rho^s 0.7478) and
    # 6.4e-3 (grasp 38)
    assert res.zeta_star >= strong - 1e-9 * max(1.0, abs(strong))
    assert strong > four_starts + 1e-3
    # the value is attained: the returned motion and worst contacts, recomputed from the grasp matrix
    z = attained_zeta(g, res.motion, res.worst_contacts)
    assert z.min() == pytest.approx(res.zeta_star, abs=1e-9)


def test_grasp_42_reaches_the_basin_that_four_starts_abandoned():
    # grasp 42 at rho 1.5: with 4, 8 or 16 starts and the multipliers of the last good step only, the
    # better basin (0.9445877) was reached only from SQP starts abandoned below the first converged
    # one (0.9082386); with the multipliers of a failed subproblem after two failed steps
    # (graspkit._alg1_planar.sqp) and 6 starts it is reached
    g = seeded_planar_face_grasp(42)
    strong, _ = strong_planar_zeta_star(g, 1.5)
    assert strong == pytest.approx(0.9445877, abs=1e-6)
    res = zeta_star(g, 1.5)
    assert res.zeta_star >= strong - 1e-9
    assert attained_zeta(g, res.motion, res.worst_contacts).min() == pytest.approx(res.zeta_star, abs=1e-9)


def test_strong_search_is_attained_and_bounds_zeta_star_on_the_wedge():
    # on the wedge (paper 003 Example 1; zeta*(4) is checked against the paper in
    # test_robustness_paper.py) the stronger search agrees with zeta_star to rounding
    from pathlib import Path

    from graspkit.spec import load_grasp_file

    gf = load_grasp_file(Path(__file__).resolve().parent.parent / "examples" / "wedge.yaml")
    strong, u = strong_planar_zeta_star(gf, 4.0)
    assert np.linalg.norm(u) == pytest.approx(1.0, abs=1e-12)
    assert strong == pytest.approx(zeta_star(gf, 4.0).zeta_star, abs=1e-9)


@pytest.mark.parametrize("bad", [0, -1, 2.5, True, "4"])
def test_n_polish_must_be_a_positive_integer(bad):
    from graspkit.errors import SpecError

    with pytest.raises(SpecError, match="n_polish"):
        zeta_star(seeded_planar_face_grasp(3), 1.0, n_polish=bad)


def test_grasp_78_reaches_the_stronger_search_with_the_predictor_path_seed():
    # grasp 78 at rho 1.5 (bench/check_alg1_global.py --grasps 60-99): before the look-ahead spares, the nominal
    # seed of force_closure's faster predictor path (its motion 2.4e-9 from the strictly centred path's, the
    # same flat maximum) let a lane reach a lower point before it was dropped, and zeta_star returned
    # -0.0678167; the planar nominal seed at rho > 0 is now that path's (graspkit.robustness._planar_nominal_seed,
    # one polish), and the stronger search's maximum is reached
    from graspkit import robustness as R
    from graspkit.closure import force_closure

    g = seeded_planar_face_grasp(78)
    grasp, regs = R._resolve(g)
    P = R._problem(grasp, regs, 1.0, 1.5)
    fast = force_closure(R._grasp_at(P, P.r0), 1.0, random_starts=0)
    strict = R._nominal_closure(P)
    seed = R._planar_nominal_seed(P)
    assert seed.zeta_star == pytest.approx(strict.zeta_star, abs=1e-12)  # the same maximum
    assert 1e-10 < np.linalg.norm(strict.motion - fast.motion) < 1e-7
    assert np.linalg.norm(seed.motion - strict.motion) > 1e-10  # not the strict path's motion
    strong, _ = strong_planar_zeta_star(g, 1.5)
    assert strong == pytest.approx(-0.0666076, abs=1e-6)
    res = zeta_star(g, 1.5)
    assert res.zeta_star >= strong - 1e-9
    assert attained_zeta(g, res.motion, res.worst_contacts).min() == pytest.approx(res.zeta_star, abs=1e-9)


def test_stalled_sqp_starts_are_polished_by_the_joint_solver_grasp_103():
    # grasp 103 at rho 0.5 (bench/check_alg1_global.py --grasps 100-139): three of the six SQP starts were
    # dropped at their rate of progress while their models predicted the gain to catch up with the
    # converged -0.3973977 (stalled at a non-smooth point, 3.6e-3 .. 3.3e-2 x scale below); from them
    # the joint solver reaches the stronger search's maximum, three margins equal
    from graspkit import _alg1_planar as A
    from graspkit import robustness as R

    g = seeded_planar_face_grasp(103)
    strong, _ = strong_planar_zeta_star(g, 0.5)
    assert strong == pytest.approx(-0.3915803, abs=1e-6)
    res = zeta_star(g, 0.5)
    assert res.zeta_star >= strong - 1e-9
    assert res.zeta_star > -0.3973977 + 5e-3  # the converged SQP end, all the former code returned
    z = attained_zeta(g, res.motion, res.worst_contacts)
    assert z.min() == pytest.approx(res.zeta_star, abs=1e-9)
    assert np.sum(z <= res.zeta_star + 1e-7) >= 3  # a non-smooth maximum: three contacts binding
    # the diagnosis: Algorithm 1's six SQP starts (the screened candidates of the same pool), one converged
    # (to -0.3973977), the stalled ones flagged, and the joint solver from a stalled end alone rises
    grasp, regs = R._resolve(g)
    P = R._problem(grasp, regs, 1.0, 0.5)
    P.seeds["nominal"] = R._nominal_closure(P).motion[None]
    U = np.vstack([R._sphere_sample(1500, np.random.default_rng(20050404)), R._sphere_sample(200, np.random.default_rng(0)),
                   P.seeds["nominal"], R._structural_seed(P, 0.5)])
    sq = A.sqp(R._face_data(P), U[R._screen(P, U, 0.5, 6)], 0.5, P.scale, meet=R._SQP_MEET)
    assert sq.value[sq.converged].max() == pytest.approx(-0.3973977, abs=1e-6)
    stalled = np.flatnonzero(sq.stalled)
    assert len(stalled) >= 1 and np.all(sq.abandoned[stalled]) and np.all(sq.value[stalled] < -0.3973977)
    k = int(stalled[np.argmax(sq.value[stalled])])
    best = max(v for _, v, _, _ in R._joint_polish(P, 0.5, [(sq.u[k], sq.x[k])]))
    assert best >= strong - 1e-9


def test_joint_lanes_below_the_bar_are_dropped_and_the_others_unchanged_grasp_103():
    # graspkit._alg1_joint.joint_maximize_many(bar=...): after a stage at weight tau a lane whose t plus
    # the barrier's gap theta * tau is below a value already attained stops.  Grasp 103 at rho 0.5, the
    # starts the SQP stalled at, the bar its converged value: the lane that ends at -0.5048 (below the
    # bar) is dropped, the others end where they end without the bar, bit for bit, at -0.3915803
    from graspkit import _alg1_joint as J
    from graspkit import _alg1_planar as A
    from graspkit import robustness as R

    grasp, regs = R._resolve(seeded_planar_face_grasp(103))
    P = R._problem(grasp, regs, 1.0, 0.5)
    P.seeds["nominal"] = R._nominal_closure(P).motion[None]
    U = np.vstack([R._sphere_sample(1500, np.random.default_rng(20050404)), R._sphere_sample(200, np.random.default_rng(0)),
                   P.seeds["nominal"], R._structural_seed(P, 0.5)])
    sq = A.sqp(R._face_data(P), U[R._screen(P, U, 0.5, 6)], 0.5, P.scale, meet=R._SQP_MEET)
    bar = float(sq.value[sq.converged].max())
    k = np.flatnonzero(sq.stalled)
    D = R._joint(P)
    free = J.joint_maximize_many(D, sq.u[k], sq.x[k], 0.5, P.scale)
    cut = J.joint_maximize_many(D, sq.u[k], sq.x[k], 0.5, P.scale, bar=bar)

    def value(r):
        return float(R._margins(P, r.u[None], 0.5)[0].min())

    dropped = [j for j in range(len(k)) if cut[j] is None and free[j] is not None]
    assert dropped and all(value(free[j]) < bar for j in dropped)
    for a, b in zip(free, cut):
        if b is not None:
            assert a is not None and np.array_equal(a.u, b.u) and a.t == b.t
    assert max(value(r) for r in cut if r is not None) == max(value(r) for r in free if r is not None)
    assert max(value(r) for r in cut if r is not None) == pytest.approx(-0.3915803, abs=1e-6)
