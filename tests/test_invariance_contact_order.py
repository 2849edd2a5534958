"""Contact-order invariance of the robustness results (paper 003): zeta*, rho^s and the force-closure test
are properties of the grasp, not of the order its contacts are listed in.

Listing the contacts in another order permutes the terms of min_i in eq. (40) and of max_i in the
direct rho^s (the constraints of v(phi), Algorithm 2): every exact value is unchanged.  Checked here:

* graspkit.closure.force_closure on the seeded planar-face grasps (graspkit.testing): verdict, zeta*
  to 1e-9 (test_closure_invariants does the same on graspkit.testing.random_grasp);
* rho^s (direct, structural) on the seeded force-closure grasps, including the degenerate minima of
  grasps 17 and 23 (tests/test_rho_s_bound.py), to 1e-7;
* the wedge of Example 1 (examples/wedge.yaml, the contacts of the file permuted through
  graspkit.spec.parse_grasp, so that the regions follow them): the verdict and zeta*(0) to 1e-9,
  zeta* at rho in {0, 1, 2.5} to 1e-8, rho^s = 2.5 to 1e-7;
* the curved pipe of Example 2 (examples/pipe.yaml): all 6 orders, rho^s = 1.8879486 and zeta*(3);
* zeta* of Algorithm 1 on seeded random grasps: a sampled local method; grasp 7 at rho = 1 depended on
  the order by 7e-6 and grasp 40 at rho = 1 on the frame by 1.65e-3 with the former polish (see the
  comments): both now reach the same value.
"""

from __future__ import annotations

import functools
import itertools
from pathlib import Path

import numpy as np
import pytest
import yaml

from graspkit.closure import force_closure
from graspkit.contact_regions import contact_regions
from graspkit.robustness import rho_s, zeta_star
from graspkit.spec import load_grasp_file, parse_grasp
from graspkit.testing import seeded_planar_face_grasp

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

#: seeded planar-face grasps that are force-closure (rho^s > 0); 17 and 23 have degenerate minima
FC_SEEDED = (7, 12, 17, 20, 23, 24, 28)


def _orders(m: int, seed: int, k: int = 2) -> list[tuple[int, ...]]:
    """The reversed order and ``k - 1`` seeded random permutations of ``m`` contacts."""
    rng = np.random.default_rng(seed)
    return [tuple(range(m))[::-1]] + [tuple(int(i) for i in rng.permutation(m)) for _ in range(k - 1)]


@functools.lru_cache(maxsize=None)
def _rho_s_seeded(index: int, order: tuple[int, ...] | None = None) -> float:
    g = seeded_planar_face_grasp(index)
    return rho_s(g if order is None else g.permuted(order), upper=10.0).rho_s


# ----------------------------------------------------------------------------- force closure


def test_force_closure_does_not_depend_on_the_contact_order():
    for index in range(30):
        g = seeded_planar_face_grasp(index)
        r = force_closure(g)
        for order in _orders(len(g), index, 3):
            r2 = force_closure(g.permuted(order))
            assert (r2.force_closure, r2.marginal) == (r.force_closure, r.marginal), (index, order)
            assert r2.zeta_star == pytest.approx(r.zeta_star, abs=1e-9), (index, order)


# ----------------------------------------------------------------------------- rho^s, seeded grasps


@pytest.mark.parametrize("index", FC_SEEDED)
def test_rho_s_does_not_depend_on_the_contact_order(index):
    base = _rho_s_seeded(index)
    assert base > 0.5  # force-closure with a real margin: the search actually runs
    for order in _orders(len(seeded_planar_face_grasp(index)), 100 + index):
        assert _rho_s_seeded(index, order) == pytest.approx(base, abs=1e-7), order


# ----------------------------------------------------------------------------- the wedge (Example 1)


@functools.lru_cache(maxsize=None)
def _wedge_doc() -> dict:
    return yaml.safe_load((EXAMPLES / "wedge.yaml").read_text())


@functools.lru_cache(maxsize=None)
def _wedge_file(order: tuple[int, ...]):
    doc = dict(_wedge_doc())
    doc["contacts"] = [_wedge_doc()["contacts"][i] for i in order]
    return parse_grasp(doc)


WEDGE_ORDERS = [tuple(range(7)), tuple(range(7))[::-1], (5, 6, 2, 1, 4, 3, 0), (6, 0, 4, 1, 5, 2, 3)]


@pytest.mark.parametrize("order", WEDGE_ORDERS[1:])
def test_wedge_does_not_depend_on_the_contact_order(order):
    base, gf = _wedge_file(WEDGE_ORDERS[0]), _wedge_file(order)
    # the parsed file's contacts are the permuted ones (the regions follow them: rho_U from the faces)
    assert np.array_equal(gf.grasp.positions, base.grasp.positions[list(order)])
    f0, f1 = force_closure(base.grasp), force_closure(gf.grasp)
    assert f1.force_closure and f0.force_closure
    assert f1.zeta_star == pytest.approx(f0.zeta_star, abs=1e-9)
    assert f0.zeta_star == pytest.approx(-6.1697e-2, abs=1e-6)  # the paper's zeta*(0)
    for rho in (0.0, 1.0, 2.5):
        assert zeta_star(gf, rho).zeta_star == pytest.approx(zeta_star(base, rho).zeta_star, abs=1e-8), rho
    assert rho_s(gf, upper=4.0).rho_s == pytest.approx(2.5, abs=1e-7)


def test_wedge_regions_passed_explicitly_follow_the_order():
    # the same through a bare Grasp and regions= permuted alongside
    gf = _wedge_file(WEDGE_ORDERS[0])
    regs = contact_regions(gf)
    order = WEDGE_ORDERS[2]
    g2, r2 = gf.grasp.permuted(order), [regs[i] for i in order]
    assert rho_s(g2, regions=r2, upper=4.0).rho_s == pytest.approx(2.5, abs=1e-7)
    assert zeta_star(g2, 1.0, regions=r2).zeta_star == pytest.approx(zeta_star(gf, 1.0).zeta_star, abs=1e-8)


# ----------------------------------------------------------------------------- the pipe (Example 2)


@pytest.fixture(scope="module")
def pipe_results():
    f = load_grasp_file(EXAMPLES / "pipe.yaml")
    regs = contact_regions(f)
    out = {}
    for order in itertools.permutations(range(3)):
        g, r = f.grasp.permuted(order), [regs[i] for i in order]
        out[order] = (rho_s(g, regions=r, upper=3.0).rho_s, zeta_star(g, 3.0, regions=r).zeta_star)
    return out


def test_pipe_all_six_orders(pipe_results):
    rs = np.array([v[0] for v in pipe_results.values()])
    zs = np.array([v[1] for v in pipe_results.values()])
    assert rs == pytest.approx(1.8879486, abs=1e-7)  # tests/test_rho_s_curved.py PIPE_RHO_S
    assert np.ptp(rs) <= 1e-9, pipe_results
    assert np.ptp(zs) <= 1e-8, pipe_results
    assert zs[0] > 0  # rho = 3 > rho^s: not force-closure for some placement


# ----------------------------------------------------------------------------- zeta*, seeded grasps


@functools.lru_cache(maxsize=None)
def _zeta_seeded(index: int, rho: float, order: tuple[int, ...] | None = None) -> float:
    g = seeded_planar_face_grasp(index)
    return zeta_star(g if order is None else g.permuted(order), rho).zeta_star


@pytest.mark.parametrize("rho", [0.0, 1.0, 2.5])
def test_zeta_star_does_not_depend_on_the_contact_order(rho):
    # grasp 12 (7 contacts): zeta*(0) = -0.26617 (force-closure), zeta*(1) = 0.06344, zeta*(2.5) = 0.59023
    for order in _orders(7, 312, 3):
        assert _zeta_seeded(12, rho, order) == pytest.approx(_zeta_seeded(12, rho), abs=1e-8), order


# Algorithm 1 on seeded grasp 7 at rho = 1 stopped short of the maximum in some orders with the former
# polish (the alternating ascent; same basin): listed order -0.2414789739, (1, 4, 3, 0, 2) -0.2414863177,
# (3, 1, 2, 4, 0) -0.2414821205, (1, 4, 2, 3, 0) -0.2414788969.  The joint solver of graspkit._alg1_joint
# reaches -0.2414788572 in every order (above all of those: zeta* is a maximum)
def test_zeta_star_grasp_7_at_rho_1_does_not_depend_on_the_contact_order():
    base = _zeta_seeded(7, 1.0)
    assert base == pytest.approx(-0.2414788572, abs=1e-9)
    for order in [(1, 4, 3, 0, 2), (3, 1, 2, 4, 0), (1, 4, 2, 3, 0)]:
        assert _zeta_seeded(7, 1.0, order) == pytest.approx(base, abs=1e-9), order


# zeta_star(seeded grasp 17 permuted (2, 3, 1, 0), 2.5) raised LinAlgError 'Eigenvalues did not converge'
# (the 23 other orders gave 0.0518007599582): in the structural seed's search a finished candidate sat
# on the ball's boundary (sb = targ^2 - |x|^2 = 0), its nan Newton system reached np.linalg.eigh for the
# whole batch; such rows now get no step (_rho_s_structural._Batch.newton)
def test_zeta_star_grasp_17_in_every_order_does_not_raise():
    assert _zeta_seeded(17, 2.5) == pytest.approx(0.0518007599582, abs=1e-9)
    assert _zeta_seeded(17, 2.5, (2, 3, 1, 0)) == pytest.approx(0.0518007599582, abs=1e-8)


# ----------------------------------------------------------------------------- frame: attained values


def _attained_check(index, u, x, rho):
    """min_i zeta_i(u, x_i) recomputed from the definitions (graspkit.testing.attained_zeta), after
    checking every x_i is on contact i's plane within rho of it: a lower bound of zeta*(rho)."""
    from graspkit.testing import attained_zeta

    g = seeded_planar_face_grasp(index)
    x = np.asarray(x)
    assert np.linalg.norm(x - g.positions, axis=1).max() <= rho * (1 + 1e-12)
    assert np.abs(np.einsum("ij,ij->i", x - g.positions, g.normals)).max() <= 1e-9
    return float(attained_zeta(g, u, x).min())


# zeta_star(seeded grasp 40, 1.0) was -0.0966602093 in the listed frame (the SQP dropped the start in the
# higher maximum's basin, its quadratic model failing at a non-smooth point); the same grasp rotated about
# the origin (R from default_rng(540), zeta* is invariant under it) gave -0.0950110045, and that motion and
# placement mapped back attain -0.0950110045 on the unrotated grasp.  The joint solver from the dropped
# start (graspkit.robustness._JOINT_BAND) reaches it
def test_zeta_star_grasp_40_reaches_an_attained_value():
    u = [0.6571986887706214, -0.7296423440163377, -0.15877381401388976, -0.06906573799966396,
         -0.06493943863416861, 0.03893073881194694]
    x = [[2.676146661887415, -1.7061973175378427, -6.065805438785698],
         [-3.934296538121361, 8.002303968345757, -8.170840452141748],
         [-10.375804733496398, 8.653116567158158, 7.232695849217965],
         [3.2604264806048424, 0.27682964193173115, 9.35868424267907],
         [-1.5119424003968684, -10.373765894984317, -0.5553510211055616],
         [0.6032365633640466, 1.8702246509974174, 8.190132195810001],
         [-8.86472545271743, 6.846387942553467, -0.5005591537293149]]
    att = _attained_check(40, u, x, 1.0)
    assert att == pytest.approx(-0.0950110045, abs=1e-9)
    assert _zeta_seeded(40, 1.0) >= att - 1e-9
    assert _zeta_seeded(40, 1.0) == pytest.approx(-0.0950110045, abs=1e-9)


# rho_s(seeded grasp 59, upper=10) was 1.2291539034 with the former default sphere_samples=300 (the sample
# missed the minimum's basin; the grasp rotated, via a Brent fallback, gave 1.1916319901), but at rho = 1.2
# a motion and a placement within 1.2 attain min_i zeta_i = +8.46e-4 > 0 (not force-closure), so
# rho^s < 1.2: an answer too high.  The default is 1000 now: 1.1916281598
def test_rho_s_grasp_59_is_below_an_attained_consistent_radius():
    u = [-0.0923223556017398, 0.5888217442293813, 0.6857761108997721, 0.317185797230834,
         0.2260364530045047, -0.15092168116669347]
    x = [[-3.6650188810819877, 2.5819709440576126, -6.805621030357119],
         [-5.536767252901926, -6.107585551378939, 4.4888741597955475],
         [5.179506850311167, 0.753082775234984, -9.552605422495642],
         [9.599839285668502, 8.01872891260025, -3.340099411976839]]
    assert _attained_check(59, u, x, 1.2) > 8e-4
    assert _rho_s_seeded(59) == pytest.approx(1.1916281598, abs=1e-7)
