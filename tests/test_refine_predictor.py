"""The tangent predictor of the structural search's joint refinement (graspkit._rho_s_structural.refine,
``predict=True``): the first Newton step of each barrier stage is scaled by tau_new / tau_old, the
first-order step along the central path z(tau) ~ z* + c tau (the plain Newton step at the new weight is
tau_old / tau_new = 30 times longer: the line search had to cut it and the stage then needed more
centring steps).

Independent references: the refinement without the predictor (``predict=False``, the former solver) for the
values, and, for seeded grasp 199 at kappa 2, the value the former code returned after Brent's fallback
(its refinement did not converge there), recomputed here as an attained consistent motion."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import graspkit._rho_s_structural as st
from graspkit._wrench_sets import wrench_terms
from graspkit.robustness import rho_s
from graspkit.spec import load_grasp_file
from graspkit.testing import attained_zeta, screened_sample, seeded_planar_face_grasp, structural_problem

WEDGE = Path(__file__).resolve().parents[1] / "examples" / "wedge.yaml"


def _coarse_and_candidates(D, cap):
    P, _ = screened_sample(D, cap)
    sol = st.solve_v(D, P, cap, tau_min=1e-4, tau0=0.01)
    loc = st._neighbour_minima(P, sol.v, 8)
    return sol, loc[np.argsort(sol.v[loc])][:4]


@pytest.fixture(scope="module")
def wedge():
    D = structural_problem(load_grasp_file(str(WEDGE)), 1.0)
    cap = 1.05 * 4.0 / D.L  # rho_U = 4 on the wedge (paper 003, section 6)
    sol, loc = _coarse_and_candidates(D, cap)
    return D, cap, sol, loc


def test_predictor_reaches_the_same_minimum_in_fewer_steps(wedge):
    D, cap, sol, loc = wedge
    with_p = st.refine(D, sol, loc, tau_min=1e-11, predict=True)
    without = st.refine(D, sol, loc, tau_min=1e-11, predict=False)
    for r in (with_p, without):
        assert r[1][np.argmin(r[2])]  # the best candidate finished, centred at every stage
    # the same minimum: t within the barrier bound 2 nu tau_min of each other (scaled units)
    assert abs(with_p[2].min() - without[2].min()) <= 2 * D.nu * 1e-11
    # the minimisers differ (by ~3e-3: the wedge's minimum is flat along a curve of rotations), but v at
    # both directions, re-solved by the convex problem, is the same minimum
    P = np.array([with_p[0][np.argmin(with_p[2])], without[0][np.argmin(without[2])]])
    v = st.solve_v(D, P, cap, tau_min=1e-12).v
    assert abs(v[0] - v[1]) <= 4 * D.nu * 1e-11
    # Newton steps: 22 without, 18 with (deterministic counts, not timings)
    assert with_p[4] < without[4]


def test_predictor_value_on_the_wedge_is_rho_s():
    # paper 003, Example 1: rho^s = 2.5000 (exactly 2.5, see tests/test_robustness_paper.py); the barrier gap
    # bound of the direct method is 4e-9 (tol_rho), so the value is within it
    r = rho_s(load_grasp_file(str(WEDGE)))
    assert abs(r.rho_s - 2.5) <= 5e-9
    assert r.note == ""


def test_grasp_199_kappa_2_refinement_converges(monkeypatch):
    # before, with one BLAS thread: the joint refinement of the best rotation did not converge, so rho_s ran
    # Brent's method on Algorithm 1 (18 s) and noted it; the value it kept was 2.3986093857929864, the
    # search's attained value.  (With threaded BLAS the former refinement converged: rounding decided it, so
    # the former failure is not asserted here.)
    g = seeded_planar_face_grasp(199)
    D = structural_problem(g, 2.0)
    cap = 1.05 * 10.0 / D.L
    tau_min = min(1e-6, max(1e-13, 1e-9 * 10.0 / (2.0 * D.nu * D.L)))  # as rho_s(upper=10): tol_rho 1e-9 * upper
    res = st.search(D, cap, samples=1000, tau_min=tau_min)
    assert res.refined
    monkeypatch.setitem(st.refine.__kwdefaults__, "predict", False)
    old = st.search(D, cap, samples=1000, tau_min=tau_min)
    monkeypatch.undo()
    assert res.value == pytest.approx(old.value, rel=1e-8)
    r = rho_s(g, 2.0, upper=10.0)
    assert r.note == "" and r.checked
    assert r.rho_s == pytest.approx(2.3986093857929864, rel=1e-8)
    # attained: the motion and the moved contacts give zeta_i >= 0 recomputed from the grasp matrices
    z = attained_zeta(g, r.motion, r.worst_contacts, kappa=2.0)
    assert z.min() >= -1e-9 * wrench_terms(g.reduced(2.0)).scale
    np.testing.assert_allclose(np.linalg.norm(r.worst_contacts - g.positions, axis=1).max(), r.rho_s, rtol=1e-9)
