"""Algorithm 1 on planar faces (graspkit.robustness.zeta_star): the default, faster path gives the same
zeta* as a much denser and slower run, and the value is attained.

The faster path (a coarser circle search when screening the sphere sample, the SQP of
graspkit._alg1_planar polishing all candidates at once and dropping the clearly beaten ones, the
joint solver of graspkit._alg1_joint only where the SQP does not converge, the later fixed-contact barrier solves of an
ascent started at a small barrier weight, and the rho-independent seeds shared by calls on the same
grasp) must not change the answer: it is compared to 1e-9 with a run of 6000 sample directions and 12
polished candidates, on the wedge of paper 003 (several rho and kappa) and on seeded random planar
grasps, and the value is recomputed from the definitions (grasp matrix blocks and ``contacts.zeta``) at
the returned motion and worst-case contacts, which must lie in the regions.

Former limit: ``_seeded_grasp(7)`` at rho = 1.5 missed the basin of a maximum about 9e-3 higher that a
dense run found (-0.191029 against -0.200266): the optimum is non-smooth (a hard or soft-linear contact
at the apex of its cone on its region's boundary), where the SQP does not converge and the alternating
ascent, the polish there, crawled.  The joint solver of graspkit._alg1_joint that replaced it reaches
-0.1893647 by default and densely (tests/test_alg1_joint.py).  (``_seeded_grasp(3)`` at rho = 1.5
reaches 0.271554 by default, above both runs of the previous implementation, 0.247073 and 0.266543.)
Algorithm 1 is not certified globally optimal at rho > 0.
"""

from pathlib import Path

import numpy as np
import pytest

from graspkit import robustness
from graspkit.testing import attained_zeta, seeded_planar_face_grasp
from graspkit.robustness import zeta_star
from graspkit.spec import load_grasp_file

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


_seeded_grasp = seeded_planar_face_grasp  # graspkit.testing: the seeded stream of random planar-face grasps


attained = attained_zeta  # graspkit.testing: zeta_i recomputed at (u*, r_i*) from the grasp-matrix blocks


def _check(source, grasp, rho, kappa):
    fast = zeta_star(source, rho, kappa)
    robustness._SEED_CACHE.clear()  # the reference computes its own seeds
    ref = zeta_star(source, rho, kappa, samples=6000, n_polish=12)
    assert fast.zeta_star == pytest.approx(ref.zeta_star, abs=1e-9)
    vals = attained(grasp, fast.motion, fast.worst_contacts, kappa)
    assert vals.min() == pytest.approx(fast.zeta_star, abs=1e-9)
    assert np.linalg.norm(fast.motion) == pytest.approx(1.0, abs=1e-12)
    d = np.linalg.norm(fast.worst_contacts - np.array([c.position for c in grasp.contacts]), axis=1)
    assert d.max() <= rho * (1 + 1e-12) + 1e-12


@pytest.fixture(scope="module")
def wedge_file():
    return load_grasp_file(EXAMPLES / "wedge.yaml")


@pytest.mark.parametrize("rho", [1.0, 2.5, 4.0])
@pytest.mark.parametrize("kappa", [1.0, 2.0])
def test_wedge_same_as_dense(wedge_file, rho, kappa):
    _check(wedge_file, wedge_file.grasp, rho, kappa)


# (0, 1.5), (6, 1.5), (9, 1.5): the alternation alone stalled 1e-4 to 1.4e-3 below the dense run; the
# joint Newton step of _ascend (now on planar faces too) reaches it
# (10, 0.5): the SQP's model Hessian was singular to rounding there (numpy raised LinAlgError)
# (3, 1.5): the alternating ascent alone (before the SQP) missed this maximum by 2.4e-2, even densely
@pytest.mark.parametrize("index, rho", [(0, 0.5), (2, 1.5), (4, 1.5), (5, 1.5), (7, 0.5), (9, 0.5), (0, 1.5), (6, 1.5), (9, 1.5), (10, 0.5),
                                        (3, 1.5)])
def test_seeded_random_grasps_same_as_dense(index, rho):
    g = _seeded_grasp(index)
    _check(g, g, rho, 1.0)


def test_seed_cache_does_not_change_the_answer(wedge_file):
    # a call with the rho-independent seeds computed afresh and one reusing them give the same result
    robustness._SEED_CACHE.clear()
    cold = zeta_star(wedge_file, 3.0)
    warm = zeta_star(wedge_file, 3.0)
    assert warm.zeta_star == cold.zeta_star
    assert np.array_equal(warm.motion, cold.motion)
    # a different kappa (reduced friction) is a different problem: no stale seeds
    assert zeta_star(wedge_file, 3.0, 2.0).zeta_star > cold.zeta_star + 1e-6  # zeta* grows with kappa


# the previous implementation's dense run (6000 samples, 12 polished: -0.0542050, 1.0083657, 1.1425292)
# stayed below the maxima the default reaches now (the ascent also ran from the SQP's end point; since the
# joint solver of graspkit._alg1_joint replaced the ascent, 7 at 2.5 and 15 at 0.5 rose again, by 5.2e-4
# and 8.1e-6, from -0.053341687996538 and 1.008760597109194)
@pytest.mark.parametrize("index, rho, previous_dense, now", [(7, 2.5, -0.054205041142664, -0.052821926032823),
                                                             (15, 0.5, 1.008365659258941, 1.008768672875581),
                                                             (9, 2.5, 1.142529248921349, 1.151028307852532)])
def test_seeded_random_grasps_above_previous_dense(index, rho, previous_dense, now):
    g = _seeded_grasp(index)
    res = zeta_star(g, rho)
    assert res.zeta_star == pytest.approx(now, abs=1e-9)
    assert res.zeta_star > previous_dense + 3e-4
    vals = attained(g, res.motion, res.worst_contacts, 1.0)
    assert vals.min() == pytest.approx(res.zeta_star, abs=1e-9)


def test_regions_built_once_per_source(wedge_file):
    # the contact regions of a source are built once (a cache keyed by the source object); another
    # object with the same contacts gets its own, and both give the same answer
    a = robustness._resolve(wedge_file)[1]
    assert robustness._resolve(wedge_file)[1] is a
    other = load_grasp_file(EXAMPLES / "wedge.yaml")
    b = robustness._resolve(other)[1]
    assert b is not a and len(b) == len(a)
    assert zeta_star(other, 2.0).zeta_star == zeta_star(wedge_file, 2.0).zeta_star


@pytest.mark.parametrize("name", ["wedge.yaml", "pipe.yaml", 3, 7])
def test_rho_zero_is_the_certified_force_closure_quality(name):
    # at rho = 0 the contacts are fixed: zeta*(0) is force_closure's zeta*, inside its certified
    # bracket, and above every motion of a sample of the sphere (the former sampled ascent's answer
    # on these grasps agreed to 3e-16)
    from graspkit.closure import force_closure

    src = load_grasp_file(EXAMPLES / name) if isinstance(name, str) else _seeded_grasp(name)
    grasp = src.grasp if isinstance(name, str) else src
    for kappa in (1.0, 2.0):
        res = zeta_star(src, 0.0, kappa)
        fc = force_closure(grasp, kappa)
        assert res.method == "force-closure"
        assert res.zeta_star == pytest.approx(fc.zeta_star, abs=1e-12)
        assert fc.bracket[0] - 1e-12 <= res.zeta_star <= fc.bracket[1] + 1e-12
        U = robustness._sphere_sample(2000, np.random.default_rng(1))
        vals = np.array([attained(grasp, u, np.array([c.position for c in grasp.contacts]), kappa).min() for u in U[::20]])
        assert vals.max() <= res.zeta_star + 1e-12
        assert attained(grasp, res.motion, res.worst_contacts, kappa).min() == pytest.approx(res.zeta_star, abs=1e-12)


@pytest.mark.parametrize("dim", [3, 2])
def test_normal_wrench_scale_is_that_of_the_wrench_terms(dim):
    # robustness._problem's tolerance unit without forming every wrench basis: bit for bit the scale of
    # graspkit._wrench_sets.wrench_terms (every contact model, reduced friction; planar contacts fall back)
    from graspkit._wrench_sets import wrench_terms
    from graspkit.testing import random_grasp

    rng = np.random.default_rng(41)
    for _ in range(60):
        g = random_grasp(rng, dim=dim).reduced(1.7)
        assert robustness._normal_wrench_scale(g) == wrench_terms(g).scale


def test_deterministic_sample_is_formed_once_and_read_only():
    a = robustness._deterministic_sample(1500)
    assert np.array_equal(a, robustness._sphere_sample(1500, np.random.default_rng(20050404)))
    assert robustness._deterministic_sample(1500) is a and not a.flags.writeable
