"""The coarse prune of the structural rho^s search also bounds the least final value by the attained ``t`` of an
unfinished problem plus its barrier bound (graspkit._rho_s_structural.COARSE_EARLY_PRUNE, solve_v's ``prune``),
so that most directions far above the least value stop within the first phase-2 stages instead of when the
first problem finishes.

Independent references: the coarse batch without any prune (the pruned directions are above what the search
refines, the same candidates are chosen) and with the finished values only (the rule before); a bound made too
low on purpose is caught by the check at the end, which solves the batch again without it (bit for bit the
result of the rule before)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import graspkit._rho_s_structural as st
from graspkit.spec import load_grasp_file
from graspkit.testing import screened_sample, seeded_planar_face_grasp, structural_problem

WEDGE = Path(__file__).resolve().parents[1] / "examples" / "wedge.yaml"


def _case(case):
    if case == "wedge":
        D = structural_problem(load_grasp_file(str(WEDGE)), 1.0)
        return D, 1.05 * 4.0 / D.L
    D = structural_problem(seeded_planar_face_grasp(int(case)), 1.0)
    return D, 1.05 * 10.0 / D.L


def _chosen(S, v, a, b):
    """The sample minima the search refines (its loc rule)."""
    loc = st._neighbour_minima(S, v, 8)
    loc = loc[v[loc] <= a * v[np.isfinite(v)].min() + b]
    return list(loc[np.argsort(v[loc])][:4])


@pytest.mark.parametrize("case", ["wedge", "23", "59"])
def test_early_cuts_choose_the_same_candidates(case, monkeypatch):
    D, cap = _case(case)
    S, lb = screened_sample(D, cap, samples=300)
    a, b = 1.2, 2 * D.nu * 1e-4
    kw = dict(tau_min=1e-4, tau0=0.01, stage_limit=30)
    free = st.solve_v(D, S, cap, **kw)
    early = st.solve_v(D, S, cap, prune=(lb, a, b), **kw)
    monkeypatch.setattr(st, "COARSE_EARLY_PRUNE", False)
    late = st.solve_v(D, S, cap, prune=(lb, a, b), **kw)
    vmin = free.v[np.isfinite(free.v)].min()
    cut = np.isfinite(free.v) & ~np.isfinite(early.v)
    assert cut.sum() >= (np.isfinite(free.v) & ~np.isfinite(late.v)).sum() > 0
    assert (free.v[cut] > a * vmin + b).all()  # above every refined candidate
    assert _chosen(S, early.v, a, b) == _chosen(S, late.v, a, b) == _chosen(S, free.v, a, b)
    keep = np.isfinite(early.v) & np.isfinite(late.v) & (early.relax == 0) & (late.relax == 0)
    np.testing.assert_allclose(early.v[keep], late.v[keep], rtol=1e-9)


def test_a_bound_below_the_least_value_is_caught(monkeypatch):
    D, cap = _case("wedge")
    S, lb = screened_sample(D, cap, samples=300)
    a, b = 1.2, 2 * D.nu * 1e-4
    kw = dict(tau_min=1e-4, tau0=0.01, stage_limit=30, prune=(lb, a, b))
    monkeypatch.setattr(st, "COARSE_EARLY_PRUNE", False)
    late = st.solve_v(D, S, cap, **kw)
    # t - 1e3 nu tau_min is below the least final value: the check solves again with the finished values only
    monkeypatch.setattr(st, "COARSE_EARLY_PRUNE", -1e3)
    again = st.solve_v(D, S, cap, **kw)
    for name in ("v", "eps", "x", "tau", "relax", "converged"):
        assert np.array_equal(getattr(again, name), getattr(late, name)), name
    assert again.iterations > late.iterations
