"""The structural search's own step for minima with three or more hard contacts on the rotation axis.

Seeded grasp 234 (graspkit.testing.seeded_planar_face_grasp: four hard contacts, a bare grasp, upper = 10) at
kappa = 1 has its least consistent motion rotating about a line through three moved contacts (0, 1 and 3,
each at the apex of its cone, delta_i = 0), which no strictly feasible point attains.  Before the step
(graspkit._rho_s_structural.line_axis_starts, polished by graspkit._rho_s_line.polish_line) the search
returned 2.044, the check failed and only the branch and bound fallback of robustness reached 0.7255513
(tests/test_rho_s_check_fallback.py, which now runs with the step disabled).

Independent reference: graspkit._rho_s_bound.certify at rtol 1e-6 brackets the minimum in
[0.725550583, 0.725551306] (195,097 SOCPs, 221 s of CPU: run once, not here;
``rho_s(g, 1.0, upper=10.0, certify=1e-6, certify_budget=400_000)``).
"""

from __future__ import annotations

import numpy as np
import pytest

from graspkit import _rho_s_structural as st
from graspkit import robustness
from graspkit._wrench_sets import wrench_terms
from graspkit.robustness import rho_s
from graspkit.testing import attained_zeta, seeded_planar_face_grasp

LOWER_1E6, UPPER_1E6 = 0.725550583, 0.725551306  # certify at rtol 1e-6 (module docstring)


def _data(index: int, kappa: float = 1.0):
    grasp, regs = robustness._resolve(seeded_planar_face_grasp(index))
    P = robustness._problem(grasp, regs, kappa)
    D = st.structural_data(P.r0, P.n, P.o, P.t, P.code, P.mu, P.mu_s)
    return D, 1.05 * 10.0 / D.L


@pytest.fixture(scope="module")
def g234():
    g = seeded_planar_face_grasp(234)
    return g, rho_s(g, 1.0, upper=10.0)


def test_value_within_the_certified_bracket_and_checked_at_once(g234):
    _, r = g234
    # attained, so an upper bound: at least the certified lower end, and below its attained upper end
    assert LOWER_1E6 <= r.rho_s <= UPPER_1E6
    assert r.rho_s == pytest.approx(0.7255513043, abs=1e-8)
    # the search finds it: the check (Algorithm 1 at 0.999 of the value) passes on its first round, no fallback
    assert r.checked and r.check_rounds == 1
    assert r.note == ""


def test_returned_motion_is_consistent_and_rotates_about_contacts_0_1_3(g234):
    g, r = g234
    z = attained_zeta(g, r.motion, r.worst_contacts)
    assert z.min() >= -1e-9 * wrench_terms(g.reduced(1.0)).scale
    np.testing.assert_allclose(np.linalg.norm(r.worst_contacts - g.positions, axis=1).max(), r.rho_s, rtol=1e-9)
    eps, phi = r.motion[:3], r.motion[3:]
    delta = eps[None] + np.cross(phi[None], r.worst_contacts)
    still = np.linalg.norm(delta, axis=1) <= 1e-7 * np.linalg.norm(r.motion)
    assert list(np.flatnonzero(still)) == [0, 1, 3]


def test_search_needs_the_step():
    # without it (the search before the step) the search stops at 2.044, 2.8 times the certified minimum
    D, cap = _data(234)
    old = st.search(D, cap, samples=1000, more_axis_starts=False)
    new = st.search(D, cap, samples=1000)
    assert old.value > 2.0
    assert LOWER_1E6 <= new.value <= UPPER_1E6
    assert np.flatnonzero(st._axis_hits(D, new.phi, (new.eps + np.cross(new.phi, D.c)) / D.L, new.x / D.L)).tolist() \
        == [0, 1, 3]


def test_line_sets_admit_the_minimisers_triple():
    # the moved contacts are within rho^s of their nominal points and on one line: the screen keeps (0, 1, 3)
    D, _ = _data(234)
    sets = [tuple(s) for s in st.line_sets(D, UPPER_1E6 / D.L)]
    assert (0, 1, 3) in sets
    assert all(len(s) >= 3 and st._hard(D)[list(s)].all() for s in sets)


def _enclosing_radius(T: np.ndarray) -> np.ndarray:
    """Radius of the least circle holding each triangle ``T`` (K, 3, 3) (planar in 3-space): half the longest
    side when its angle is right or obtuse, else the circumradius ``abc / (4 area)``."""
    s2 = np.stack([((T[:, 1] - T[:, 2]) ** 2).sum(1), ((T[:, 2] - T[:, 0]) ** 2).sum(1),
                   ((T[:, 0] - T[:, 1]) ** 2).sum(1)], axis=1)
    big = s2.max(1)
    obtuse = 2 * big >= s2.sum(1)
    area = 0.5 * np.linalg.norm(np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0]), axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        circ = np.sqrt(s2.prod(1)) / (4 * area)
    return np.where(obtuse, 0.5 * np.sqrt(big), circ)


def test_set_widths_bound_every_line():
    # independent check of the screen: the least largest distance of a line with direction d from three points
    # is the enclosing radius of their projection along d; over 40,000 directions it is never below width/2,
    # and along the longest side it is width/2 (the line in the triangle's plane halfway across its smallest
    # altitude: the projection is a segment of that length)
    rng = np.random.default_rng(5)
    R = rng.normal(size=(12, 3, 3))
    w = st._set_widths(R)
    dirs = st.fibonacci_sphere(40_000)
    for Rk, wk in zip(R, w):
        proj = Rk[None] - (Rk @ dirs.T).T[:, :, None] * dirs[:, None, :]
        assert _enclosing_radius(proj).min() >= wk / 2 * (1 - 1e-9)
        sides = Rk[[1, 2, 0]] - Rk[[2, 0, 1]]
        d = sides[np.argmax(np.linalg.norm(sides, axis=1))]
        d = d / np.linalg.norm(d)
        along = Rk - (Rk @ d)[:, None] * d
        assert _enclosing_radius(along[None])[0] == pytest.approx(wk / 2, rel=1e-9)


def test_grasp_415_pair_axis_leaning_far_from_its_chord():
    # seeded grasp 415 at kappa 1: the axis through moved hard contacts 0 and 6 leans 16 degrees from their chord
    # (graspkit._rho_s_structural.wide_pair_starts); before, the search returned 4.6004175 and only the branch and
    # bound fallback (certify at rtol 1e-2: certified >= 3.545991961, attained 3.578411032 after the polish) found
    # this value
    g = seeded_planar_face_grasp(415)
    r = rho_s(g, 1.0, upper=10.0)
    assert 3.545991961 <= r.rho_s <= 3.578411032
    assert r.rho_s == pytest.approx(3.5784110316, abs=1e-8)
    assert r.checked and r.check_rounds == 1 and r.note == ""
    z = attained_zeta(g, r.motion, r.worst_contacts)
    assert z.min() >= -1e-9 * wrench_terms(g.reduced(1.0)).scale
    delta = r.motion[None, :3] + np.cross(r.motion[None, 3:], r.worst_contacts)
    still = np.linalg.norm(delta, axis=1) <= 1e-7 * np.linalg.norm(r.motion)
    assert list(np.flatnonzero(still)) == [0, 6]


@pytest.mark.parametrize("index", [17, 415])
def test_held_axis_screen_keeps_every_attained_axis(index):
    # the closed-form screen of the axis steps against the SOCP it saves (graspkit._rho_s_bound.axis_v): no
    # direction where a rotation about an axis through both moved contacts attains max ||x_i|| <= b is flagged
    from graspkit import _rho_s_bound as bd

    D, cap = _data(index)
    H = np.flatnonzero(st._hard(D))
    flagged = attained = 0
    for a in range(len(H)):
        for c in range(a + 1, len(H)):
            i, j = H[a], H[c]
            b = 0.3
            d = D.R0[i] - D.R0[j]
            nd = np.linalg.norm(d)
            swing = np.arcsin(min(1.0, 2 * b / nd))
            B = st.tangent_basis(d[None] / nd)[0]
            th = np.linspace(0, 2 * np.pi, 10, endpoint=False)
            P = np.vstack([sg * d / nd * np.cos(al) + np.sin(al) * (np.cos(th)[:, None] * B[:, 0] + np.sin(th)[:, None] * B[:, 1])
                           for sg in (1.0, -1.0) for al in np.linspace(0, swing, 4)])
            bad = st.held_axis_infeasible(D, P, np.array([i, j]), b)
            S = np.zeros(D.m, dtype=bool)
            S[[i, j]] = True
            with np.errstate(all="ignore"):
                t, _, _ = bd.axis_v(D, P, S, cap)
            ok = np.isfinite(t) & (t <= b)
            assert not (ok & bad).any()
            flagged += int(bad.sum())
            attained += int(ok.sum())
    assert flagged > 0 and attained > 0


def test_grasp_183_marginal_polish_keeps_the_converged_flag():
    # step 6's polish lowers the refined candidate of seeded grasp 183 at kappa 1 by ~1e-9 (less than that
    # candidate's barrier gap) without SLSQP reporting success; the search used to call the result
    # unconverged and rho_s then ran Brent's method (0.4 -> 4.6 s) for the same value.  Independent
    # reference: rho_s(g, 1, upper=10, certify=1e-4) certifies >= 1.6558212 (run once, not here); the value
    # before the step was 1.6559650468674334 (attained)
    g = seeded_planar_face_grasp(183)
    r = rho_s(g, 1.0, upper=10.0)
    assert r.note == "" and r.checked and r.check_rounds == 1
    assert 1.6558212 <= r.rho_s <= 1.6559650468674334 * (1 + 1e-12)
    z = attained_zeta(g, r.motion, r.worst_contacts)
    assert z.min() >= -1e-9 * wrench_terms(g.reduced(1.0)).scale
    np.testing.assert_allclose(np.linalg.norm(r.worst_contacts - g.positions, axis=1).max(), r.rho_s, rtol=1e-9)
