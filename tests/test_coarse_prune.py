"""The coarse stage of the structural rho^s search stops solving a sampled direction once a valid lower
bound of its v exceeds what a refined candidate can have (graspkit._rho_s_structural.search
``coarse_slack``, default 0.2).

The rule: only local minima with a coarse value at most ``a * vmin + b`` are refined (``a = 1 +
coarse_slack``, ``b = 2 nu coarse_tau``, vmin the least coarse value; the refinement abandons those far above
the best after its first step anyway, ``travel_rtol`` 5 %).  Then a direction whose lower bound
(:func:`graspkit._rho_s_structural.friction_lower_bound`, <= v) exceeds ``a * ub + b``, with ``ub`` the least
value of a finished problem (>= vmin), cannot be refined nor change whether a neighbour is a local minimum
that can be: it is set to v = inf.  On the wedge the bound is within 1 % of v on most directions, and the
coarse batch takes 23 iterations instead of 35.

Independent reference: the same search without the pruning (``coarse_slack=None``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import graspkit._rho_s_structural as st
from graspkit.spec import load_grasp_file
from graspkit.testing import screened_sample, seeded_planar_face_grasp, structural_problem

WEDGE = Path(__file__).resolve().parents[1] / "examples" / "wedge.yaml"


@pytest.mark.parametrize("case", ["wedge", "23", "59"])
def test_pruned_directions_are_above_every_refined_candidate(case):
    D = structural_problem(load_grasp_file(str(WEDGE)), 1.0) if case == "wedge" else structural_problem(seeded_planar_face_grasp(int(case)), 1.0)
    cap = 1.05 * (4.0 if case == "wedge" else 10.0) / D.L
    S, lb = screened_sample(D, cap)
    a, b = 1.2, 2 * D.nu * 1e-4
    free = st.solve_v(D, S, cap, tau_min=1e-4, tau0=0.01, stage_limit=30)
    cut = st.solve_v(D, S, cap, tau_min=1e-4, tau0=0.01, stage_limit=30, prune=(lb, a, b))
    pruned = np.isfinite(free.v) & ~np.isfinite(cut.v)
    assert pruned.any()
    vmin = free.v[np.isfinite(free.v)].min()
    # the bound is valid (<= the attained coarse value) and every pruned direction is above the threshold
    fin = np.isfinite(free.v)
    assert (lb[fin] <= free.v[fin] * (1 + 1e-12)).all()
    assert (free.v[pruned] > a * vmin + b).all()
    # the others keep their values, except relaxed ones (an empty interior, relax > 0: solved relaxed by
    # ~3e-10 after phase 1 stalls), whose coarse values depend on rounding -- a batch of other composition
    # takes other least-squares steps when one of its Schur complements is singular; on grasp 59 they moved
    # by up to 230 %, all at 1.6-5.6 times the least value, far above what is refined
    keep = np.isfinite(cut.v) & (free.relax == 0) & (cut.relax == 0)
    np.testing.assert_allclose(cut.v[keep], free.v[keep], rtol=1e-9)
    # the refined candidates are the same
    def chosen(v):
        loc = st._neighbour_minima(S, v, 8)
        loc = loc[v[loc] <= a * v[np.isfinite(v)].min() + b]
        return list(loc[np.argsort(v[loc])][:4])
    assert chosen(cut.v) == chosen(free.v)
    assert cut.iterations <= free.iterations


def test_wedge_search_value_and_iterations():
    D = structural_problem(load_grasp_file(str(WEDGE)), 1.0)
    cap = 1.05 * 4.0 / D.L
    tau_min = min(1e-6, max(1e-13, 1e-9 * 4.0 / (2.0 * D.nu * D.L)))  # as rho_s: tol_rho = 1e-9 * rho_U
    new = st.search(D, cap, samples=1000, tau_min=tau_min)
    old = st.search(D, cap, samples=1000, tau_min=tau_min, coarse_slack=None)
    # paper 003, Example 1: rho^s = 2.5 (exact); both within the barrier gap 4e-9 (scaled: / L)
    assert abs(new.value - 2.5) <= 5e-9 and abs(old.value - 2.5) <= 5e-9
    assert new.value == pytest.approx(old.value, rel=1e-12)
    assert new.newton_iterations < old.newton_iterations
