"""The check of the structural direct rho^s on planar faces (``rho_s(..., check=True)``, the default).

The structural search (graspkit._rho_s_structural) is a sampled search over rotation directions: it can miss
the basin of the minimum and return a value that is too high (unsafe: the grasp is declared robust to radii
where it is not).  The check runs Algorithm 1 at 0.999 rho^s; a consistent motion found there seeds a local
solve from its rotation.  Checked here:

* seeded grasp 59 with 300 sphere samples: the search alone returns 1.2291539, yet Algorithm 1 finds an explicit
  consistent motion and placement at rho = 1.2 (re-evaluated by :func:`graspkit.testing.attained_zeta`, independent
  of the solver): the checked value is not above 1.2 and equals the one of the denser default search;
* where the search was right (grasp 59 with the default sample, Example 1) the check passes in one round and
  leaves the value unchanged; at the upper end (Example 1, upper = 2) it confirms ``limited_by_rho_U``;
* the flag and its fields, the seeded search (``search(seeds=...)``) alone, and the seed cache of Algorithm 1
  left as it was.
"""

from pathlib import Path

import numpy as np
import pytest

from graspkit import _rho_s_structural as st
from graspkit import robustness
from graspkit.robustness import _problem, rho_s, zeta_star
from graspkit.spec import load_grasp_file
from graspkit.testing import attained_zeta, seeded_planar_face_grasp

WEDGE = Path(__file__).resolve().parents[1] / "examples" / "wedge.yaml"
G59_RHO_S = 1.1916281598  # the default search (1000 samples) and 5000 samples agree to 1e-9


@pytest.fixture(scope="module")
def g59():
    return seeded_planar_face_grasp(59)


@pytest.fixture(scope="module")
def wedge():
    return load_grasp_file(WEDGE)


def _scale(g) -> float:
    return _problem(g, robustness._resolve(g)[1], 1.0).scale


def assert_attained(g, r_motion, positions, radius):
    """An explicit consistent motion: every zeta_i >= 0 (to rounding) with every contact moved on its face
    within ``radius`` of its nominal point."""
    nominal = np.array([c.position for c in g.contacts])
    normals = np.array([c.normal for c in g.contacts])
    assert np.linalg.norm(positions - nominal, axis=1).max() <= radius * (1 + 1e-12)
    assert np.abs(((positions - nominal) * normals).sum(1)).max() < 1e-9
    return attained_zeta(g, r_motion, positions).min() / _scale(g)


def test_grasp59_sparse_search_too_high_is_corrected(g59):
    plain = rho_s(g59, upper=10.0, sphere_samples=300, check=False)
    assert plain.rho_s == pytest.approx(1.2291539034, abs=1e-8)
    assert not plain.checked and np.isnan(plain.check_zeta) and plain.check_rounds == 0
    assert "checked" not in plain.to_dict()
    # independent: Algorithm 1 at 1.2 returns a motion and placement, re-evaluated from the grasp-matrix blocks
    z = zeta_star(g59, 1.2)
    assert z.zeta_star > 0.0 and assert_attained(g59, z.motion, z.worst_contacts, 1.2) > 5e-5
    # so 1.2292 was too high; the check finds a consistent motion at 0.999 x 1.2292, re-solves from its rotation,
    # and passes at the new value
    r = rho_s(g59, upper=10.0, sphere_samples=300)
    assert r.rho_s <= 1.2 and r.rho_s == pytest.approx(G59_RHO_S, abs=1e-8)
    assert r.checked and r.check_rounds == 2 and r.check_zeta < 0.0 and r.note == ""
    assert any(c.get("check") for c in r.candidates)
    assert assert_attained(g59, r.motion, r.worst_contacts, r.rho_s) >= -1e-9 and r.certificate >= -1e-9
    d = r.to_dict()
    assert d["checked"] is True and d["check_rounds"] == 2 and d["check_zeta"] == r.check_zeta


def test_grasp59_default_search_right_check_passes(g59):
    r = rho_s(g59, upper=10.0)
    plain = rho_s(g59, upper=10.0, check=False)
    assert r.rho_s == plain.rho_s == pytest.approx(G59_RHO_S, abs=1e-8)  # unchanged where it was right
    assert r.checked and r.check_rounds == 1 and r.check_zeta < 0.0
    assert assert_attained(g59, r.motion, r.worst_contacts, r.rho_s) >= -1e-9


def test_example1_check_and_upper_end(wedge):
    r = rho_s(wedge, upper=4.0)
    assert r.rho_s == pytest.approx(2.5, abs=1e-8) and r.checked and r.check_rounds == 1 and r.check_zeta < 0.0
    # still force-closure at 2 (Table 1, loop 1): the check runs Algorithm 1 at the upper end and confirms it
    lim = rho_s(wedge, upper=2.0)
    assert lim.limited_by_rho_U and lim.rho_s == 2.0 and lim.checked and lim.check_zeta < 0.0
    off = rho_s(wedge, upper=4.0, check=False)
    assert off.rho_s == r.rho_s and not off.checked and off.check_rounds == 0


def test_seeded_search_alone_reaches_the_minimum(wedge):
    # as in the check: the rotation of a consistent motion of Algorithm 1 (here at rho = 3 > rho^s = 2.5) seeds
    # the search alone (no sample); v there is at most 3, and the local solve lands on rho^s
    z = zeta_star(wedge, 3.0)
    assert z.zeta_star > 0.0
    g = wedge.require_grasp("robustness")
    P = _problem(g, robustness._resolve(wedge)[1], 1.0)
    D = st.structural_data(P.r0, P.n, P.o, P.t, P.code, P.mu, P.mu_s)
    s = st.search(D, 1.05 * 4.0 / D.L, samples=0, circle_points=0, seeds=z.motion[None, 3:], tau_min=1e-10)
    assert s.value == pytest.approx(2.5, abs=1e-7) and s.solves < 20


def test_check_leaves_alg1_seed_cache(wedge):
    # the check gives Algorithm 1 two seeds of its own: the search's motion as the structural seed and the
    # motion of the direct method's cheaper nominal test (robustness._nominal_verdict) as the nominal one;
    # the global cache keeps neither (later zeta_star calls do not depend on an earlier rho_s)
    robustness._SEED_CACHE.clear()
    alone = zeta_star(wedge, 2.0)
    robustness._SEED_CACHE.clear()
    rho_s(wedge, upper=4.0)
    assert robustness._SEED_CACHE  # Algorithm 1 ran (the check) ...
    for entry in robustness._SEED_CACHE.values():
        assert entry == {}  # ... and left no seed behind
    after = zeta_star(wedge, 2.0)
    assert after.zeta_star == alone.zeta_star and np.array_equal(after.motion, alone.motion)


def test_nominal_verdict_is_the_nominal_closure_verdict():
    # the direct method's nominal test stops refining the inner polytope once the verdict is certified and
    # polishes nothing: the verdict (and whether the grasp is marginal) is that of the full test, and its
    # zeta*(0) is attained (a value of h at its motion, the best facet's), so at most the full test's
    seen = set()
    for k in range(0, 60, 3):
        g = seeded_planar_face_grasp(k)
        for kappa in (1.0, 2.0):
            P = _problem(*robustness._resolve(g), kappa)
            fast, full = robustness._nominal_verdict(P), robustness._nominal_closure(P)
            assert (fast.force_closure, fast.marginal) == (full.force_closure, full.marginal), (k, kappa)
            assert fast.zeta_star <= full.zeta_star + 1e-12 * P.scale
            assert fast.zeta_star == pytest.approx(np.min(fast.contact_margins), abs=1e-12 * P.scale)
            seen.add(bool(full.force_closure))
    assert seen == {True, False}


# Algorithm 1's settings of rho_s's check (rho_s defaults, max_iter capped as _planar_check caps it)
CHECK_ZKW = dict(seed=0, samples=1500, random_starts=200, n_polish=4, max_iter=robustness._PLANAR_CHECK_MAX_ITER,
                 marginal_tol=1e-9)


@pytest.mark.parametrize("k, kappa", [(7, 1.0), (155, 1.0), (199, 2.0)])
def test_check_floor_keeps_the_verdict_and_attains_its_value(k, kappa):
    # the check's Algorithm 1 stops its joint lanes once they cannot reach its zero test (floor) and its SQP
    # after _PLANAR_CHECK_SQP_ITER iterations: on these grasps (where its reported value moved) the verdict is
    # that of the run without either, just below and just above rho^s, and the value is attained
    # (re-evaluated independently by attained_zeta)
    g = seeded_planar_face_grasp(k)
    rs = rho_s(g, kappa, upper=10.0)
    assert rs.checked
    grasp, regs = robustness._resolve(g)
    for at in (0.999 * rs.rho_s, 1.01 * rs.rho_s):
        full = robustness._zeta(_problem(grasp, regs, kappa), at, **CHECK_ZKW, joint_band=False)
        P = _problem(grasp, regs, kappa)
        cut = robustness._zeta(P, at, **CHECK_ZKW, joint_band=False, floor=-1e-12 * P.scale,
                               sqp_iter=robustness._PLANAR_CHECK_SQP_ITER)
        assert (cut.zeta_star >= -1e-12 * P.scale) == (full.zeta_star >= -1e-12 * P.scale) == (at > rs.rho_s)
        z = attained_zeta(grasp, cut.motion, cut.worst_contacts, kappa)
        assert z.min() == pytest.approx(cut.zeta_star, abs=1e-9 * P.scale)


def test_a_floor_above_every_value_returns_an_attained_value(wedge):
    # every joint lane is dropped below an unreachable floor: the result is still attained (the SQP's best,
    # no exception), a lower bound of zeta*
    grasp, regs = robustness._resolve(wedge)
    P = _problem(grasp, regs, 1.0)
    cut = robustness._zeta(P, 2.0, **CHECK_ZKW, joint_band=False, floor=10.0 * P.scale)
    full = zeta_star(wedge, 2.0)
    z = attained_zeta(grasp, cut.motion, cut.worst_contacts)
    assert z.min() == pytest.approx(cut.zeta_star, abs=1e-9 * P.scale)
    assert cut.zeta_star <= full.zeta_star + 1e-12 * P.scale
