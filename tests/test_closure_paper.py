"""The force-closure test against paper 003's published numbers and exact small cases."""

import numpy as np
import pytest

from graspkit.closure import force_closure
from graspkit.contacts import zeta
from graspkit.grasp import Grasp


def recomputed_margins(grasp: Grasp, u: np.ndarray) -> np.ndarray:
    """min_i zeta_i(G_i^T u) straight from eqs. (3)-(5), (13) and Algorithm 1 step 2."""
    out = []
    for c, G in zip(grasp.contacts, grasp.blocks()):
        out.append(float(zeta(c.model, G.T @ u, c.mu, c.mu_spin)))
    return np.array(out)


def test_wedge_zeta_star_matches_section_6(wedge):
    # Paper 003, section 6, Example 1: "For rho = 0 ... zeta* = -6.1697e-2".  The paper truncates
    # (ours is -6.16979e-2, which rounds to -6.1698e-2 but truncates to -6.1697e-2; its digits are
    # bounded below by -6.1698e-2 because a maximum cannot be undercut by a value it attains).
    res = force_closure(wedge)
    assert res.force_closure and not res.marginal
    assert -6.1698e-2 < res.zeta_star <= -6.1697e-2
    assert res.zeta_star == pytest.approx(-0.0616978705, abs=2e-11)


def test_pipe_zeta_star_matches_section_6(pipe):
    # Paper 003, section 6, Example 2: "Running Algorithm 1 with kappa = 1 and rho = 0 yields
    # zeta* = -1.4525e-1 < 0".
    res = force_closure(pipe)
    assert res.force_closure and not res.marginal
    assert -1.4526e-1 < res.zeta_star <= -1.4525e-1
    assert res.zeta_star == pytest.approx(-0.1452510544, abs=2e-11)


@pytest.mark.parametrize("name", ["wedge", "pipe"])
def test_global_maximum_is_seed_independent(name, request):
    # The issue asks: from 20 different seeds, zeta* agrees to 1e-8.  We ask for 1e-10, and also
    # check that many more random starts (a brute-force multistart) never beat the answer.
    grasp = request.getfixturevalue(name)
    values = [force_closure(grasp, seed=s, random_starts=2).zeta_star for s in range(20)]
    assert np.ptp(values) < 1e-10
    crowd = force_closure(grasp, seed=123, random_starts=30, max_polish=10)
    assert crowd.zeta_star <= max(values) + 1e-10


@pytest.mark.parametrize("name", ["wedge", "pipe"])
def test_motion_attains_zeta_star_and_bracket_contains_it(name, request):
    grasp = request.getfixturevalue(name)
    res = force_closure(grasp)
    assert np.linalg.norm(res.motion) == pytest.approx(1.0, abs=1e-12)
    assert recomputed_margins(grasp, res.motion).min() == pytest.approx(res.zeta_star, abs=1e-13)
    lo, hi = res.bracket
    assert lo <= res.zeta_star <= hi < 0
    # the inner polytope's bound is a real bound, refined until it is within bracket_rtol (5%)
    # of a true supporting plane of K; asking for 1e-6 squeezes the certified interval to that width
    assert hi - lo <= 0.05 * abs(res.zeta_star)
    tight = force_closure(grasp, bracket_rtol=1e-6)
    assert tight.zeta_star == pytest.approx(res.zeta_star, abs=1e-10)
    assert tight.bracket[0] <= tight.zeta_star <= tight.bracket[1]
    assert tight.bracket[1] - tight.bracket[0] <= 2e-6 * abs(res.zeta_star)


def test_wedge_binding_contacts(wedge):
    # At the optimum every contact but C3 binds (zeta_i = zeta*): C3 (hard, at (25, 50, 15)) is slack.
    res = force_closure(wedge)
    margins = recomputed_margins(wedge, res.motion)
    binding = np.flatnonzero(margins < res.zeta_star + 1e-8)
    assert binding.tolist() == [0, 1, 3, 4, 5, 6]


def test_planar_two_fingers_exact_tetrahedron():
    # Planar square, fingers at (+-1, 0), mu = 0.5.  K = conv{(-1, -.5, -.5), (-1, .5, .5),
    # (1, .5, -.5), (1, -.5, .5)} (wrenches [fx, fy, tau]); its nearest facet, through the first three
    # points, has normal (-1, 2, -2)/3 and offset 1/3: zeta* = -1/3 exactly, u* = (1, -2, 2)/3.
    g = Grasp.from_arrays([[1, 0], [-1, 0]], [[-1, 0], [1, 0]], "hard", mu=0.5)
    res = force_closure(g)
    assert res.force_closure and res.method == "polytope"
    assert res.zeta_star == pytest.approx(-1.0 / 3.0, abs=1e-14)
    assert res.bracket[0] == res.bracket[1]
    assert abs(abs(res.motion @ np.array([1, -2, 2]) / 3.0) - 1.0) < 1e-12


def test_planar_friction_too_small_is_not_closure():
    # The same fingers with mu -> the cones no longer contain the line between them? They always
    # do (antipodal), so instead tilt the normals by 40 deg with mu = tan(30 deg): not force-closure,
    # and zeta* > 0 is the distance from the origin to K, certified by the convex problem.
    a = np.deg2rad(40)
    g = Grasp.from_arrays(
        [[1, 0], [-1, 0]], [[-np.cos(a), np.sin(a)], [np.cos(a), np.sin(a)]], "hard", mu=np.tan(np.deg2rad(30))
    )
    res = force_closure(g)
    assert not res.force_closure and not res.marginal
    assert res.zeta_star > 0.05
    assert recomputed_margins(g, res.motion).min() == pytest.approx(res.zeta_star, abs=1e-12)


def test_frictionless_seven_contacts_form_closure_is_exact():
    # Frictionless contacts make K a polytope: zeta* comes straight from qhull's facets, no polish.
    g = Grasp.from_arrays(
        [[1, 0, 0], [-1, 0.2, 0], [0, 1, 0.1], [0, -1, 0], [0.1, 0, 1], [0, 0.3, -1], [0.5, 0.5, 0.5]],
        [[-1, 0, 0], [1, 0, 0], [0, -1, 0], [0, 1, 0], [0, 0, -1], [0, 0, 1], [-1, -1, -1]],
        "frictionless",
    )
    res = force_closure(g)
    assert res.method in ("polytope", "convex", "rank")
    # brute force: no random direction beats zeta*
    rng = np.random.default_rng(7)
    u = rng.normal(size=(20000, 6))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    G = g.grasp_matrix()
    assert (u @ G).min(axis=1).max() <= res.zeta_star + 1e-12


def test_antipodal_hard_pair_is_rank_deficient_and_not_marginal():
    # Two hard fingers cannot resist a torque about the line joining them: rank(G) = 5, the rotation
    # about that line (through (1, 2, 3)) moves neither contact point, so zeta = 0 exactly.
    g = Grasp.from_arrays([[1, 2, 4], [1, 2, 2]], [[0, 0, -1], [0, 0, 1]], "hard", mu=0.5)
    res = force_closure(g)
    assert res.rank == 5 and res.method == "rank"
    assert not res.force_closure and not res.marginal
    assert abs(res.zeta_star) < 1e-12


def test_antipodal_soft_pair_is_force_closure():
    # Soft fingers add a spin moment about the normal: the same pair becomes force-closure.
    g = Grasp.from_arrays([[0, 0, 1], [0, 0, -1]], [[0, 0, -1], [0, 0, 1]], "soft_elliptic", mu=0.5, mu_spin=0.1)
    res = force_closure(g)
    assert res.force_closure
    # the weakest motion is the spin about the axis: d_s = +-1, zeta = -mu_spin = -0.1
    assert res.zeta_star == pytest.approx(-0.1, abs=1e-9)
    assert abs(abs(res.motion[5]) - 1.0) < 1e-6


def test_kappa_reduces_friction_and_raises_zeta(pipe):
    z1 = force_closure(pipe).zeta_star
    z2 = force_closure(pipe, kappa=2.0).zeta_star
    z13 = force_closure(pipe, kappa=13.5).zeta_star
    assert z1 < z2 < z13
    # at kappa = 13.5 mu = 0.4/13.5 ~ 0.03: paper 003 Fig. 13 says rho^s reaches 0 near kappa = 13,
    # so the grasp is no longer force-closure there
    assert not force_closure(pipe, kappa=13.5).force_closure


@pytest.mark.parametrize("bad", [0.5, 0.0, -1.0, float("nan")])
def test_bad_kappa_is_rejected(pipe, bad):
    with pytest.raises(ValueError, match="kappa"):
        force_closure(pipe, kappa=bad)


def test_result_to_dict_is_json_ready(wedge):
    import json

    d = force_closure(wedge).to_dict()
    assert set(["force_closure", "zeta_star", "motion", "bracket", "marginal"]) <= d.keys()
    assert len(d["motion"]) == 6
    json.dumps(d)


@pytest.mark.parametrize("name", ["wedge", "pipe"])
def test_global_optimum_is_certified_to_1e_10(name, request):
    # Refining the inner polytope until its nearest facet is within 1e-10 of a supporting plane of K
    # proves (up to floating point) that no direction beats zeta*: the bracket [attained, bound]
    # closes to about 1e-11, far inside the 1e-8 the issue asks of 20 seeds.
    grasp = request.getfixturevalue(name)
    res = force_closure(grasp, bracket_rtol=1e-10)
    lo, hi = res.bracket
    assert lo == res.zeta_star
    assert hi - lo < 1e-10
