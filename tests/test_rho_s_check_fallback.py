"""The direct rho^s on planar faces when its check fails: the branch and bound replaces the search.

Seeded grasp 234 (graspkit.testing.seeded_planar_face_grasp: four hard contacts, a bare grasp, upper = 10) at
kappa = 1 has its least consistent motion rotating about a line through three moved contacts (0, 1 and 3,
each at the apex of its cone, delta_i = 0).  No strictly feasible point attains it, so the structural search
misses it: 2.044 from 1000 samples and from 5000 (1.687 from 2000).  Its check (Algorithm 1 at 0.999 of the
value) finds marginal motions (zeta* = 0 to rounding: the rotation about such a line) and its local solve
from their rotations reached 0.9733 and stopped; before the fallback that value was returned, with a note
(Brent's method on Algorithm 1 gave 2.465, since zeta* is exactly 0 between the two radii).

The search's own axis steps (graspkit._rho_s_structural.line_axis_starts, wide_pair_starts: step 6 (c)) now
find this minimum themselves (tests/test_rho_s_axis_triples.py), so these tests run with them disabled
(``search(..., more_axis_starts=False)``, the search before them): the fallback is what they exercise.

Independent reference: graspkit._rho_s_bound.certify at rtol 1e-6 brackets the minimum in
[0.725550583, 0.725551306] (195,097 SOCPs, 221 s of CPU: run once, not here;
``rho_s(g, 1.0, upper=10.0, certify=1e-6, certify_budget=400_000)``).
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from graspkit import _rho_s_structural as st

from graspkit._wrench_sets import wrench_terms
from graspkit.robustness import rho_s
from graspkit.testing import attained_zeta, seeded_planar_face_grasp

LOWER_1E6, UPPER_1E6 = 0.725550583, 0.725551306  # certify at rtol 1e-6 (module docstring)


def _without_axis_steps(mp):
    """The structural search without its step 6 (c) (the search these tests were written for)."""
    mp.setattr(st, "search", functools.partial(st.search, more_axis_starts=False))


@pytest.fixture(scope="module")
def g234():
    g = seeded_planar_face_grasp(234)
    with pytest.MonkeyPatch.context() as mp:
        _without_axis_steps(mp)
        return g, rho_s(g, 1.0, upper=10.0)


def test_value_within_the_certified_bracket(g234):
    _, r = g234
    # attained, so an upper bound: at least the certified lower end; the local solve over the rotations
    # about the line reaches 0.7255513043, below the rtol-1e-6 branch and bound's attained 0.725551306
    assert LOWER_1E6 <= r.rho_s <= UPPER_1E6 * (1 + 1e-9)
    assert r.lower_bound <= LOWER_1E6  # the fallback's own certified lower bound (rtol 1e-2)
    assert r.lower_bound >= r.rho_s * (1 - 1e-2) * (1 - 1e-12)
    assert r.certified
    assert r.checked  # Algorithm 1 at 0.999 of the value finds no consistent motion
    assert "branch and bound" in r.note


def test_returned_motion_is_consistent_and_rotates_about_three_contacts(g234):
    g, r = g234
    z = attained_zeta(g, r.motion, r.worst_contacts)
    scale = wrench_terms(g.reduced(1.0)).scale
    assert z.min() >= -1e-9 * scale
    np.testing.assert_allclose(np.linalg.norm(r.worst_contacts - g.positions, axis=1).max(), r.rho_s, rtol=1e-9)
    eps, phi = r.motion[:3], r.motion[3:]
    delta = eps[None] + np.cross(phi[None], r.worst_contacts)
    still = np.linalg.norm(delta, axis=1) <= 1e-7 * np.linalg.norm(r.motion)
    assert list(np.flatnonzero(still)) == [0, 1, 3]


def test_certify_polishes_the_branch_and_bounds_point_on_the_axis(monkeypatch):
    # certify=1e-2 alone attained 0.7256481 (its best point, 1.3e-4 above the minimum); the local solve over
    # the rotations about the line through the three contacts on its axis lowers it to the fallback's value
    _without_axis_steps(monkeypatch)
    g = seeded_planar_face_grasp(234)
    r = rho_s(g, 1.0, upper=10.0, certify=1e-2)
    assert r.certified
    assert LOWER_1E6 <= r.rho_s <= UPPER_1E6 * (1 + 1e-9)
    assert r.lower_bound <= LOWER_1E6
    z = attained_zeta(g, r.motion, r.worst_contacts)
    assert z.min() >= -1e-9 * wrench_terms(g.reduced(1.0)).scale
