"""Algorithm 1's nominal seed on planar faces at rho > 0 (graspkit.robustness._planar_nominal_seed): the
fixed-contact optimum with the inner polytope refined only to the verdict and one polish, in place of the
strict force-closure test, whose value stays zeta*(0).
"""

from pathlib import Path

import pytest

from graspkit import robustness as R
from graspkit.closure import force_closure
from graspkit.robustness import zeta_star
from graspkit.spec import load_grasp_file
from graspkit.testing import seeded_planar_face_grasp, strong_planar_zeta_star

WEDGE = Path(__file__).resolve().parents[1] / "examples" / "wedge.yaml"


def test_the_seed_is_the_fixed_contact_optimum():
    # its value is the nominal grasp's zeta*(0) (the strict test's, to 1e-12 relative): a polished maximum,
    # not a facet of the inner polytope (whose value is lower)
    g = load_grasp_file(WEDGE)
    grasp, regs = R._resolve(g)
    P = R._problem(grasp, regs, 1.0, 4.0)
    seed = R._planar_nominal_seed(P)
    strict = force_closure(R._grasp_at(P, P.r0), 1.0, random_starts=0, _follow="strict")
    assert seed.zeta_star == pytest.approx(strict.zeta_star, rel=1e-12)
    assert R._nominal_verdict(P).zeta_star < strict.zeta_star - 1e-3
    assert zeta_star(g, 0.0).zeta_star == strict.zeta_star  # zeta*(0) keeps the strict test


def test_a_polished_seed_keeps_a_maximum_the_facet_motion_loses(monkeypatch):
    # seeded grasp 132 at rho 2.5: 0.1158212 (the stronger search's value) with this seed; with the unpolished
    # facet motion of _nominal_verdict as the seed, a lower local maximum 0.1150905
    g = seeded_planar_face_grasp(132)
    strong, _ = strong_planar_zeta_star(g, 2.5)
    R._SEED_CACHE.clear()
    assert zeta_star(g, 2.5).zeta_star >= strong - 1e-9
    monkeypatch.setattr(R, "_planar_nominal_seed", R._nominal_verdict)
    R._SEED_CACHE.clear()
    assert zeta_star(g, 2.5).zeta_star == pytest.approx(0.1150905, abs=1e-6)
    R._SEED_CACHE.clear()
