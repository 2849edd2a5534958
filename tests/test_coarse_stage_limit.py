"""The coarse stage of the structural rho^s search stops centring a phase-2 stage after ``stage_limit`` Newton
steps (graspkit._rho_s_structural.solve_v / search ``coarse_stage_limit``, default 30).

On seeded grasp 59 at kappa 1 a few relaxed (empty-interior) problems, at 4-5 times the smallest value,
crawled with full Newton steps at a constant squared decrement of ~3 for ~200 iterations: the coarse batch
took 277 iterations, 108 with the limit.  Their values only rank the sample, so the search must not
change.  Independent reference: the same search without the limit (the former solver)."""

from __future__ import annotations

import numpy as np
import pytest

import graspkit._rho_s_structural as st
from graspkit.testing import screened_sample, seeded_planar_face_grasp, structural_problem


@pytest.fixture(scope="module")
def g59():
    D = structural_problem(seeded_planar_face_grasp(59), 1.0)
    cap = 1.05 * 10.0 / D.L  # rho_s(..., upper=10)
    S, _ = screened_sample(D, cap)
    return D, cap, S


def test_stage_limit_cuts_the_crawl_and_keeps_the_ranking(g59):
    D, cap, S = g59
    free = st.solve_v(D, S, cap, tau_min=1e-4, tau0=0.01)
    lim = st.solve_v(D, S, cap, tau_min=1e-4, tau0=0.01, stage_limit=30)
    assert free.iterations > 2 * lim.iterations  # 277 and 108
    forced = ~lim.converged & np.isfinite(lim.v)
    assert forced.any() and free.converged[forced].all()
    # the forced problems are the crawling ones: far above the smallest value (2.9-5.6x), relaxed (empty interior)
    assert (lim.v[forced] > 2 * np.nanmin(lim.v)).all() and (lim.relax[forced] > 0).all()
    # every other value is the same to rounding; the forced ones stopped up to 9 % above where the crawl
    # ended (0.4175 against 0.3824 at most): attained values still, far above the best, so they rank the same
    same = ~forced
    np.testing.assert_allclose(lim.v[same], free.v[same], rtol=1e-12)
    assert (lim.v[forced] >= free.v[forced] * (1 - 1e-9)).all() and (lim.v[forced] <= 1.1 * free.v[forced]).all()
    # the ranking the search takes its candidates from is unchanged
    a, b = st._neighbour_minima(S, free.v, 8), st._neighbour_minima(S, lim.v, 8)
    assert list(a[np.argsort(free.v[a])][:4]) == list(b[np.argsort(lim.v[b])][:4])


def test_search_value_unchanged(g59):
    D, cap, _ = g59
    tau_min = min(1e-6, max(1e-13, 1e-8 / (2.0 * D.nu * D.L)))  # as rho_s(upper=10)
    new = st.search(D, cap, samples=1000, tau_min=tau_min)
    old = st.search(D, cap, samples=1000, tau_min=tau_min, coarse_stage_limit=None)
    assert new.value == old.value and np.array_equal(new.phi, old.phi)
    assert new.newton_iterations < old.newton_iterations
