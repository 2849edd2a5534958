"""Algorithm 1 on planar faces: the spare starts from the heads of the sample's basins (nearest-better
clustering, graspkit.robustness._basin_heads) reach maxima that the six best distinct screened starts
miss, against the stronger search graspkit.testing.strong_planar_zeta_star (440 starts, none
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
