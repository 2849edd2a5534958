"""Algorithm 1 on planar faces: the spare starts from the heads of the sample's basins (nearest-better
clustering, graspkit.robustness._basin_heads) and the look-ahead spares (the screened candidates one SQP
step lifts highest, graspkit.robustness._auditions) reach maxima that the six best distinct screened
starts miss, against the stronger search graspkit.testing.strong_planar_zeta_star (440 starts, none
abandoned, the joint solver from the 8 best unconverged ends: an independent computation).
"""

import math

import numpy as np
import pytest

from graspkit import robustness as R
from graspkit.robustness import zeta_star
from graspkit.testing import attained_zeta, seeded_planar_face_grasp, strong_planar_zeta_star


@pytest.mark.parametrize("index, rho, six_starts", [(157, 2.5, 1.6198001), (215, 1.5, -0.3791587)])
def test_spare_starts_reach_the_stronger_search(index, rho, six_starts):
    # grasp 157 at 2.5: the six starts all end at one non-smooth local maximum (1.6198001), the
    # better basin's head is the 13th distinct screened start; grasp 215 at 1.5: the 7th
    g = seeded_planar_face_grasp(index)
    strong, _ = strong_planar_zeta_star(g, rho)
    assert strong > six_starts + 5e-3
    res = zeta_star(g, rho)
    assert res.zeta_star >= strong - 1e-9 * max(1.0, abs(strong))
    # attained: the returned motion and worst contacts, recomputed from the grasp matrix
    z = attained_zeta(g, res.motion, res.worst_contacts)
    assert z.min() == pytest.approx(res.zeta_star, abs=1e-9)


def test_a_seed_of_the_random_starts_only_adds_basins():
    # grasp 157 at 2.5: screened together with the deterministic candidates, seed 2's random points
    # displaced the basin of the maximum (1.6198001 against 1.6710587); now the starts and spares come
    # from the deterministic candidates alone and random points only add spares (R._RANDOM_SPARES), so
    # every seed gives at least the value without random starts
    g = seeded_planar_face_grasp(157)
    strong, _ = strong_planar_zeta_star(g, 2.5)
    alone = zeta_star(g, 2.5, random_starts=0).zeta_star
    assert alone >= strong - 1e-9 * max(1.0, abs(strong))
    for seed in (2, 3):
        assert zeta_star(g, 2.5, seed=seed).zeta_star >= alone - 1e-12 * max(1.0, abs(alone))


def test_random_spares_leave_the_taken_basins():
    # the random spares are the best screened random points farther than _BASIN_RADIUS from every
    # start, spare and each other
    g = seeded_planar_face_grasp(215)
    grasp, regs = R._resolve(g)
    P = R._problem(grasp, regs, 1.0, 1.5)
    rng = np.random.default_rng(7)
    Rr = rng.normal(size=(200, 6))
    Rr /= np.linalg.norm(Rr, axis=1, keepdims=True)
    taken = Rr[:3].copy()
    picked = R._random_spares(P, Rr, 1.5, taken)
    assert 0 < len(picked) <= R._RANDOM_SPARES
    rows = [Rr[k] for k in picked]
    assert all(float(r @ w) < math.cos(R._BASIN_RADIUS) for r in rows for w in taken)
    assert all(float(a @ b) < math.cos(R._BASIN_RADIUS) for i, a in enumerate(rows) for b in rows[:i])


def test_basin_heads_of_a_sampled_circle():
    # on a great circle, h = cos(3 theta) has three maxima 120 deg apart: with a spacing of 5 deg the
    # heads at 0.7 rad are the best sampled point of each basin, in decreasing h
    th = np.radians(np.arange(0.0, 360.0, 5.0)) + 0.01
    U = np.zeros((len(th), 6))
    U[:, 0], U[:, 1] = np.cos(th), np.sin(th)
    h = np.cos(3 * th) + 1e-3 * np.sin(th)
    heads = R._basin_heads(U, h, np.arange(len(th)), 0.7)
    assert len(heads) == 3
    assert list(h[heads]) == sorted(h[heads], reverse=True)
    peaks = np.degrees(th[heads]) % 360.0
    assert all(min(abs(p - c), 360 - abs(p - c)) < 5.0 for p, c in zip(sorted(peaks), (0.0, 120.0, 240.0)))
    # a point within the radius of a better one is not a head; the pool's best always is
    assert int(np.argmax(h)) == heads[0]
    assert all(math.acos(min(1.0, float(U[a] @ U[b]))) > 0.7 for i, a in enumerate(heads) for b in heads[:i])


def test_lookahead_spare_reaches_the_maximum_the_screening_value_hides():
    # grasp 215 at 1.5: almost every sample point within 0.7 rad of the maximum's motion (-0.3704337)
    # ascends to it, but their screening values rank low (the best 18th), below points of the other basin
    # (-0.3791587, 0.62 rad away); after one SQP step the best of them is 3rd.  The look-ahead spare
    # (R._LOOKAHEAD_SPARES) reaches the maximum without random starts; without it they miss it
    g = seeded_planar_face_grasp(215)
    strong, _ = strong_planar_zeta_star(g, 1.5)
    res = zeta_star(g, 1.5, random_starts=0)
    assert res.zeta_star >= strong - 1e-9 * max(1.0, abs(strong))
    z = attained_zeta(g, res.motion, res.worst_contacts)
    assert z.min() == pytest.approx(res.zeta_star, abs=1e-9)


def test_without_lookahead_spares_the_maximum_of_215_is_missed(monkeypatch):
    # the counterpart of the test above: the look-ahead spares are what reaches it
    monkeypatch.setattr(R, "_LOOKAHEAD_SPARES", 0)
    g = seeded_planar_face_grasp(215)
    assert zeta_star(g, 1.5, random_starts=0).zeta_star == pytest.approx(-0.3791587, abs=1e-6)


def test_every_seed_reaches_the_maximum_of_215():
    # before the look-ahead spares, 11 of 20 seeds of the random starts gave -0.3791587
    # (bench/check_alg1_seed_spread.py --grasps 210-219 --rho 1.5)
    g = seeded_planar_face_grasp(215)
    vals = [zeta_star(g, 1.5, seed=s).zeta_star for s in (1, 2, 3, 6, 8)]
    assert max(vals) - min(vals) <= 1e-8
    assert min(vals) == pytest.approx(-0.3704337, abs=1e-6)


def test_auditions_are_the_pool_rows_away_from_the_taken_ones():
    U = R._sphere_sample(400, np.random.default_rng(3))
    pool = np.arange(0, 400, 5)
    taken = [0, 5, 10, 200]
    auds = R._auditions(U, pool, taken)
    near = math.cos(R._AUDITION_APART)
    expect = [int(k) for k in pool if all(float(U[k] @ U[w]) < near for w in taken)]
    assert auds == expect and 0 < len(auds) < len(pool)


def test_keep_auditions_keeps_the_best_apart():
    from graspkit._alg1_planar import _keep_auditions
    th = np.radians([0.0, 5.0, 40.0, 80.0, 120.0])  # rows 0 and 1 are 0.087 rad apart
    U0 = np.zeros((5, 6))
    U0[:, 0], U0[:, 1] = np.cos(th), np.sin(th)
    val = np.array([3.0, 4.0, 1.0, 2.0, 2.0])
    live, gave_up = np.ones(5, dtype=bool), np.zeros(5, dtype=bool)
    _keep_auditions(val, U0, live, gave_up, 2, 0.15)
    # the best (row 1), then row 0 is too near it: the next best apart are rows 3 and 4 (a tie: the first)
    assert list(np.flatnonzero(live)) == [1, 3]
    assert list(np.flatnonzero(gave_up)) == [0, 2, 4]


def test_auditions_leave_the_starts_paths_unchanged():
    # the auditions run as spares in the starts' calls, whose products are split off: the starts' end
    # points, values and iteration counts are those of a run without them, bit for bit
    from graspkit import _alg1_planar as fa
    g = seeded_planar_face_grasp(215)
    grasp, regs = R._resolve(g)
    P = R._problem(grasp, regs, 1.0, 1.5)
    D = R._face_data(P)
    U = R._sphere_sample(300, np.random.default_rng(5))
    starts, auds = U[:6], U[6:40]
    alone = fa.sqp(D, starts, 1.5, P.scale, spare_from=6)
    both = fa.sqp(D, np.vstack([starts, auds]), 1.5, P.scale, spare_from=6, audition_from=6, audition_keep=2)
    assert np.array_equal(alone.u, both.u[:6]) and np.array_equal(alone.value, both.value[:6])
    assert np.array_equal(alone.iterations, both.iterations[:6])
    # at most two auditions go on after the first iteration
    assert int((both.iterations[6:] > 1).sum()) <= 2
