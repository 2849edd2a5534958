"""Algorithm 1 on planar faces computes the structural seed (graspkit.robustness._structural_seed, a whole
structural rho^s search) only where no screened candidate is clearly positive (``lazy_structural`` of
graspkit.robustness._zeta): elsewhere the answer is attained above the tolerance, so the verdict the seed
protects is proven without it, and its value did not need it (on the 786-case set of seeded grasps 0-259
at rho 0.5, 1.5, 2.5 and the wedge, run without the seed, no positive value fell by more than 2.5e-12).
"""

from pathlib import Path

import numpy as np
import pytest

from graspkit import robustness as R
from graspkit.robustness import zeta_star
from graspkit.spec import load_grasp_file
from graspkit.testing import attained_zeta, seeded_planar_face_grasp

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _counting(monkeypatch):
    calls = []
    real = R._structural_seed

    def counted(P, rho):
        calls.append(rho)
        return real(P, rho)

    monkeypatch.setattr(R, "_structural_seed", counted)
    return calls


def _eager(monkeypatch):
    real = R._zeta

    def eager(*a, **k):
        k["lazy_structural"] = False
        return real(*a, **k)

    monkeypatch.setattr(R, "_zeta", eager)


def test_a_clearly_positive_screen_skips_the_structural_search(monkeypatch):
    # the wedge at rho = 4 (zeta* = 5.66e-2 > 0, paper 003 section 6): no structural search; at rho = 2
    # (force-closure) and at 2.5 (zeta* = 0 exactly) it runs
    g = load_grasp_file(EXAMPLES / "wedge.yaml")
    calls = _counting(monkeypatch)
    R._SEED_CACHE.clear()
    z4 = zeta_star(g, 4.0)
    assert z4.zeta_star == pytest.approx(5.6618e-2, abs=5e-6) and calls == []
    zeta_star(g, 2.0)
    assert calls == [2.0]
    R._SEED_CACHE.clear()
    z25 = zeta_star(g, 2.5)
    assert calls == [2.0, 2.5] and abs(z25.zeta_star) < 1e-11
    R._SEED_CACHE.clear()


@pytest.mark.parametrize("index, rho", [(9, 2.5), (28, 2.5), (73, 2.5), (109, 2.5), (58, 1.5)])
def test_positive_answers_without_the_seed_equal_those_with_it(monkeypatch, index, rho):
    # the same value (to rounding: the sample's batches change) and an attained one
    g = seeded_planar_face_grasp(index)
    R._SEED_CACHE.clear()
    lazy = zeta_star(g, rho)
    assert lazy.zeta_star > 0
    z = attained_zeta(g, lazy.motion, lazy.worst_contacts)
    assert z.min() == pytest.approx(lazy.zeta_star, abs=1e-9)
    _eager(monkeypatch)
    R._SEED_CACHE.clear()
    eager = zeta_star(g, rho)
    assert lazy.zeta_star == pytest.approx(eager.zeta_star, rel=1e-10, abs=1e-11)
    R._SEED_CACHE.clear()


@pytest.mark.parametrize("index, rho", [(35, 2.5), (181, 1.5), (60, 1.5)])
def test_force_closure_answers_keep_the_seed(monkeypatch, index, rho):
    # where the seed is what reaches the maximum (without it: 35 at 2.5 gives -0.0735084, 181 at 1.5
    # -0.2349579, 60 at 1.5 -0.5534631), a negative screen brings it in: the value of the eager run
    g = seeded_planar_face_grasp(index)
    R._SEED_CACHE.clear()
    lazy = zeta_star(g, rho).zeta_star
    monkeypatch.setattr(R, "_structural_seed", lambda P, rho: np.zeros((0, 6)))
    R._SEED_CACHE.clear()
    without = zeta_star(g, rho).zeta_star
    monkeypatch.undo()
    _eager(monkeypatch)
    R._SEED_CACHE.clear()
    eager = zeta_star(g, rho).zeta_star
    assert lazy == eager
    assert lazy > without + 5e-4
    R._SEED_CACHE.clear()


def test_the_probe_values_are_the_screenings_first_ones():
    # _clearly_positive's upper bounds and probe values, given to _screen (pre), change nothing of its choice
    g = load_grasp_file(EXAMPLES / "wedge.yaml")
    grasp, regs = R._resolve(g)
    for rho in (4.0, 2.0):
        P = R._problem(grasp, regs, 1.0, rho)
        U = np.vstack([R._deterministic_sample(1500), R._planar_nominal_seed(P).motion[None]])
        positive, pre = R._clearly_positive(P, U, rho, 1e-9 * P.scale)
        assert positive == (rho == 4.0)
        assert len(pre[1]) == R._POSITIVE_PROBES and pre[1].max() <= zeta_star(g, rho).zeta_star
        assert R._screen(P, U, rho, 6, spares=3, pre=pre) == R._screen(P, U, rho, 6, spares=3)
