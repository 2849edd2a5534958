"""The direct method for rho^s with curved contact regions (graspkit._rho_s_curved; rho_s(method="direct")).

Every value the method returns is attained: a unit motion and contact positions on the surfaces at
which every zeta_i >= 0 (to rounding) and ||r_i - r0_i|| <= rho_s.  The tests recompute that
independently of the method (the surfaces' own locate/normal, the grasp-matrix blocks of a moved
contact and graspkit.contacts.zeta), compare with Brent's method on zeta*(rho) (Algorithm 1), and
check invariants: a rigid motion and a scaling of the whole grasp, and rho^s non-increasing in kappa.

Brent's method finds the root of Algorithm 1's zeta*, which is attained (a lower bound of the
maximum), so its root can only be too high where Algorithm 1 falls short: the direct value must never
exceed it by more than the tolerances, and it is smaller where Algorithm 1 misses the maximum (on the
pipe by 2.4e-6, see test_pipe_rho_s).
"""

from pathlib import Path

import numpy as np
import pytest

from graspkit.closure import force_closure
from graspkit.contact_regions import PlanarRegion, SurfaceRegion, _surface_rho_U, contact_regions
from graspkit.contacts import zeta as contact_zeta
from graspkit.geometry.surfaces import Cylinder, TorusSection
from graspkit.grasp import Grasp
from graspkit.robustness import rho_s, zeta_star
from graspkit.spec import load_grasp_file

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
#: rho^s of the pipe (Example 2): C1 and C3 at rest (the motion is the rotation about the line
#: through them), C2 slipping; all three on the boundary of their regions.
PIPE_RHO_S = 1.8879486


@pytest.fixture(scope="module")
def pipe():
    f = load_grasp_file(EXAMPLES / "pipe.yaml")
    return f.grasp, contact_regions(f)


@pytest.fixture(scope="module")
def pipe_direct(pipe):
    grasp, regs = pipe
    return rho_s(grasp, regions=regs, upper=3.0)


def attained(grasp, regions, u, positions, kappa=1.0, tol=1e-9):
    """zeta_i(u, r_i) recomputed from the surfaces (locate -> point, normal) and the grasp-matrix block
    of the moved contact; returns (zeta (m,), distances ||r_i - r0_i|| (m,))."""
    out, dist = [], []
    for c, reg, r in zip(grasp.reduced(kappa).contacts, regions, positions):
        if isinstance(reg, PlanarRegion):  # on the plane through the nominal point
            n = reg.frame[:, 0]
            assert abs(float(n @ (r - reg.center))) <= tol * max(1.0, float(np.linalg.norm(reg.center)))
        else:
            p = reg.surface.locate(r, tol=tol)
            n = reg.surface.normal(p)
            r = reg.surface.point(p)
        moved = Grasp.from_arrays([r], [n], [c.model.value], mu=c.mu or None, mu_spin=c.mu_spin or None)
        d = moved.contacts[0].wrench_basis().T @ np.asarray(u)
        out.append(float(contact_zeta(c.model, d, c.mu, c.mu_spin)))
        dist.append(float(np.linalg.norm(r - reg.center)))
    return np.array(out), np.array(dist)


def assert_consistent(grasp, regions, res, kappa=1.0):
    """The returned motion and positions are a consistent placement within rho_s (every zeta_i >= 0 to
    rounding, recomputed independently): res.rho_s is attained, an upper bound of rho^s."""
    assert res.motion is not None and np.linalg.norm(res.motion) == pytest.approx(1.0, abs=1e-12)
    vals, dist = attained(grasp, regions, res.motion, res.worst_contacts, kappa)
    scale = max(float(np.linalg.norm(reg.center)) for reg in regions) + 1.0
    assert vals.min() >= -1e-12 * scale, vals
    assert np.all(dist <= res.rho_s * (1 + 1e-12))
    assert dist.max() == pytest.approx(res.rho_s, rel=1e-12)
    assert res.certificate >= -1e-12


def random_grasp(seed):
    """3-4 hard contacts with friction on random cylinders and torus sections (tube radius 5-15)."""
    rng = np.random.default_rng(seed)
    m = 3 if rng.random() < 0.7 else 4
    surfs, params = [], []
    for _ in range(m):
        kind = rng.choice(["cyl", "tor", "cyl"])
        R = rng.uniform(5, 15)
        c = rng.normal(size=3) * 20
        A = rng.normal(size=3)
        A /= np.linalg.norm(A)
        X = np.cross(A, rng.normal(size=3))
        X /= np.linalg.norm(X)
        if kind == "cyl":
            s = Cylinder.create(c, A, R, (-40, 40), X)
            p = np.array([rng.uniform(-np.pi, np.pi), rng.uniform(-5, 5)])
        else:
            s = TorusSection.create(c, A, 4 * R, R, (-np.pi, np.pi), X)
            p = np.array([rng.uniform(-np.pi, np.pi), rng.uniform(-np.pi, np.pi)])
        surfs.append(s)
        params.append(p)
    pos = np.array([s.point(p) for s, p in zip(surfs, params)])
    nrm = np.array([s.normal(p) for s, p in zip(surfs, params)])
    grasp = Grasp.from_arrays(pos, nrm, "hard", mu=list(rng.uniform(0.3, 0.9, m)))
    regs = tuple(SurfaceRegion(s, p, s.point(p), _surface_rho_U(s, p), i) for i, (s, p) in enumerate(zip(surfs, params)))
    return grasp, regs


# ----------------------------------------------------------------------------- Example 2


def test_pipe_rho_s(pipe, pipe_direct):
    # rho^s = 1.8879486 (attained to rounding, recomputed below).  This is 2.4e-6 BELOW the Brent root
    # 1.8879510 of tests/test_robustness_pipe.py: that root is where Algorithm 1's zeta* changes sign,
    # and Algorithm 1 falls short of the maximum near rho^s by up to about 2e-6 (robustness module,
    # Scope), which at the slope 0.163 per mm of zeta*(rho) moves its root up by about 1e-5.  A
    # motion consistent at 1.8879486 (below) proves zeta*(1.8879486) >= 0, so rho^s <= 1.8879486 and
    # the Brent root is too high.  Tolerance 1e-7: the local solve converges to ~1e-12; 1e-7 is the
    # digit printed here.  The paper prints 1.8880 (its bisection's midpoint to 1e-4): consistent.
    grasp, regs = pipe
    res = pipe_direct
    assert res.method == "direct" and not res.note and not res.limited_by_rho_U
    assert res.rho_s == pytest.approx(PIPE_RHO_S, abs=1e-7)
    assert res.rho_s < 1.8879510 - 2e-6
    assert abs(res.rho_s - 1.8880) <= 1e-4  # the paper's bisection tolerance
    assert_consistent(grasp, regs, res)
    # the structure: C1 and C3 at rest (delta = 0), the motion a pure rotation about the line through
    # them; all three contacts on the boundary of their regions
    assert res.rest == (0, 2)
    u = res.motion
    for i in (0, 2):
        assert np.linalg.norm(u[:3] + np.cross(u[3:], res.worst_contacts[i])) < 1e-12
    assert abs(u[:3] @ u[3:]) < 1e-12
    _, dist = attained(grasp, regs, u, res.worst_contacts)
    assert np.allclose(dist, res.rho_s, rtol=1e-9)
    # a local minimum: the polish with the rest contacts released finds nothing smaller
    released = [c["rho"] for c in res.candidates if c["mode"] == "release"]
    assert released and min(released) >= res.rho_s * (1 - 1e-9)
    # Algorithm 1 just below finds no consistent motion (its zeta* is attained, a lower bound of the
    # maximum: a value >= 0 there would prove the direct value not minimal; < 0 is only consistent)
    below = zeta_star(grasp, res.rho_s * (1 - 1e-6), regions=regs)
    assert below.zeta_star < 0


def test_pipe_default_upper_and_json(pipe, pipe_direct):
    grasp, regs = pipe
    res = rho_s(grasp, regions=regs)  # upper = rho_U = 10
    assert res.upper == pytest.approx(10.0) and res.rho_s == pytest.approx(pipe_direct.rho_s, abs=1e-9)
    d = res.to_dict()
    assert d["method"] == "direct" and d["rest"] == [0, 2] and len(d["worst_contacts"]) == 3
    import json

    json.dumps(d)


# ----------------------------------------------------------------------------- random grasps


# Brent's method on zeta* (Algorithm 1, default settings, tol_rho = 1e-7) for the random grasps below;
# the first two are also recomputed live (test_random_equals_brent).  On seeds 22 and 23 the direct
# value is smaller by 6.8e-4 and 2.7e-5: attained placements (checked) that Algorithm 1 misses.
BRENT = {7: 0.793124330, 37: 2.209680510, 46: 0.836392552, 22: 1.372212728, 23: 0.951846905}


@pytest.mark.parametrize("seed", [7, 37, 46, 22, 23])
def test_random_grasps_consistent_and_not_above_brent(seed):
    grasp, regs = random_grasp(seed)
    assert force_closure(grasp).force_closure
    up = min(4.0, min(r.rho_U for r in regs))
    res = rho_s(grasp, regions=regs, upper=up)
    assert res.method == "direct" and not res.note
    assert_consistent(grasp, regs, res)
    assert res.rho_s <= BRENT[seed] + 2e-7
    if seed in (7, 37, 46):
        assert res.rho_s == pytest.approx(BRENT[seed], abs=2e-7)


@pytest.mark.parametrize("seed", [7, 37])
def test_random_equals_brent(seed):
    # a live Brent run (reduced Algorithm 1 settings to stay fast; tol_rho = 1e-6)
    grasp, regs = random_grasp(seed)
    up = min(4.0, min(r.rho_U for r in regs))
    d = rho_s(grasp, regions=regs, upper=up)
    b = rho_s(grasp, regions=regs, upper=up, method="brent", tol_rho=1e-6, samples=300, random_starts=0, n_polish=2)
    assert b.method == "brent"
    assert d.rho_s == pytest.approx(b.rho_s, abs=2e-6)


# ----------------------------------------------------------------------------- invariants


def test_rigid_motion_and_scaling(pipe, pipe_direct):
    grasp, regs = pipe
    rng = np.random.default_rng(5)
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    Q *= np.sign(np.linalg.det(Q))
    p, k = rng.normal(size=3) * 50, 2.5
    new_regs, pos, nrm = [], [], []
    for reg in regs:
        s = reg.surface.moved(Q, p, k)
        q = s.locate(k * (Q @ reg.center) + p)
        new_regs.append(SurfaceRegion(s, q, s.point(q), _surface_rho_U(s, q), reg.index))
        pos.append(s.point(q))
        nrm.append(s.normal(q))
    g2 = Grasp.from_arrays(pos, nrm, "hard", mu=[c.mu for c in grasp.contacts])
    res = rho_s(g2, regions=new_regs, upper=3.0 * k)
    assert res.rho_s == pytest.approx(k * pipe_direct.rho_s, rel=1e-9)
    assert_consistent(g2, new_regs, res)


def test_kappa_monotone(pipe, pipe_direct):
    # friction divided by kappa: fewer consistent motions are excluded, rho^s cannot grow
    grasp, regs = pipe
    vals, modes = [pipe_direct.rho_s], [pipe_direct.rest]
    for kappa in (1.25, 1.6, 2.5, 4.0):
        res = rho_s(grasp, kappa, regions=regs, upper=3.0)
        assert res.method == "direct" and not res.note
        assert_consistent(grasp, regs, res, kappa)
        vals.append(res.rho_s)
        modes.append(res.rest)
    assert all(b <= a * (1 + 1e-9) for a, b in zip(vals, vals[1:])), vals
    assert vals[-1] < vals[0]
    # Brent's method on zeta* (default settings, tol_rho = 1e-8, run once): kappa = 2.5 -> 0.7785990572
    # (the direct value 0.7785986 is attained, 4.5e-7 lower: Algorithm 1 falls short again);
    # kappa = 4 -> 0.4865356027, where the optimum has no contact at rest: the rotation about the line
    # through C1 and C3 only reaches 0.4884333, the release polish finds the lower optimum.
    assert vals[3] <= 0.7785990572 and vals[3] == pytest.approx(0.7785990572, abs=1e-6)
    assert vals[4] == pytest.approx(0.4865356027, abs=1e-8)
    assert modes[4] == () and modes[0] == (0, 2)


def test_mixed_planar_and_curved(pipe):
    # C2 on the (unbounded) tangent plane of the torus at its nominal point instead of the torus:
    # planar and curved regions in one grasp
    grasp, regs = pipe
    c = grasp.contacts[1]
    mixed = (regs[0], PlanarRegion(c.position.copy(), c.frame(), np.inf), regs[2])
    res = rho_s(grasp, regions=mixed, upper=3.0)
    assert res.method == "direct" and not res.note
    assert_consistent(grasp, mixed, res)
    # Brent's method on zeta* (default settings, tol_rho = 1e-8, run once) gives 2.1737959; the
    # attained 2.1736544 (C1 and C2 at rest) is 1.4e-4 lower: Algorithm 1 falls short near the root
    assert res.rho_s <= 2.1737958604 and res.rho_s == pytest.approx(2.1736544, abs=1e-7)
    assert res.rest == (0, 1)


def test_falls_back_to_brent_when_its_checks_fail(monkeypatch):
    # random grasp 4 is force-closure up to upper = 4 (Brent needs only steps 1-2 there: fast)
    import graspkit._rho_s_curved as cv
    from graspkit.errors import SpecError

    grasp, regs = random_grasp(4)
    up = min(4.0, min(r.rho_U for r in regs))
    res = rho_s(grasp, regions=regs, upper=up)
    assert res.method == "direct" and res.limited_by_rho_U and res.rho_s == up  # confirmed by Algorithm 1

    def broken(*a, **k):
        raise SpecError("regions: not supported")

    monkeypatch.setattr(cv, "direct_rho_s", broken)
    res = rho_s(grasp, regions=regs, upper=up)
    assert res.method == "brent" and res.limited_by_rho_U and "Brent's method used" in res.note


def test_curve_is_non_increasing_and_carries_lower_values(pipe):
    # Algorithm 3 on the pipe, 8 points in [1, 13]: non-increasing; a point carried over from a smaller
    # kappa (rho^s is non-increasing in kappa) is attained there by a placement that is checked here,
    # independently, to stay consistent with the larger kappa.  (Before the check by Algorithm 1, the
    # direct method returned 0.3610 at kappa = 7.857, above the 0.2901 found at 6.143: carried.)
    from graspkit.robustness import rho_s_curve

    grasp, regs = pipe
    grid = np.linspace(1.0, 13.0, 8)
    c = rho_s_curve(grasp, kappas=grid, upper=3.0, regions=regs)
    assert np.all(np.diff(c.rho_s) <= 1e-9 * c.rho_s[:-1])
    assert c.rho_s[0] == pytest.approx(PIPE_RHO_S, abs=1e-7) and c.rho_s[-1] == 0.0  # kappa0 = 11.3083 < 13
    for k in np.flatnonzero(c.carried):
        j = int(np.flatnonzero(~c.carried[:k])[-1])  # the smaller kappa it came from
        assert c.rho_s[k] == c.rho_s[j]
        res = rho_s(grasp, grid[j], regions=regs, upper=3.0)
        assert res.rho_s == c.rho_s[j]
        assert_consistent(grasp, regs, res, kappa=grid[k])  # the placement still holds at kappa_k
    assert c.to_dict()["carried"] == [bool(v) for v in c.carried]


def test_curve_carry_rule(monkeypatch):
    # the carry rule alone, on made-up answers (sorted by kappa whatever the grid's order)
    import graspkit.robustness as rb

    answers = {1.0: 1.0, 2.0: 1.2, 3.0: 0.5, 4.0: 0.7}

    def fake(grasp, kappa, **kw):
        return rb.RhoSResult(answers[kappa], kappa, "direct", 3.0, False, (), 1, (0.0, 0.0), 10.0)

    monkeypatch.setattr(rb, "rho_s", fake)
    f = load_grasp_file(EXAMPLES / "wedge.yaml")
    c = rb.rho_s_curve(f.grasp, kappas=[3.0, 1.0, 4.0, 2.0], upper=3.0)
    assert c.rho_s.tolist() == [0.5, 1.0, 0.5, 1.0] and c.carried.tolist() == [False, False, True, True]


def test_check_by_algorithm1_finds_the_missed_basin(pipe):
    # kappa = 7.857, upper = rho_U = 10 (the screening grid spans (0, upper]): the screening's best basin gives 0.3610 (check=False); Algorithm 1 at 0.999 x 0.3610
    # finds a consistent motion (zeta* = +1.7e-2), whose local solve reaches 0.1949298 -- Brent's method
    # on zeta* (run once: 0.1949298107) agrees; the answer is attained
    grasp, regs = pipe
    kappa = 7.857142857142857
    d = rho_s(grasp, kappa, regions=regs, upper=10.0)
    assert d.method == "direct" and not d.note and d.evaluations >= 3
    assert d.rho_s == pytest.approx(0.1949298107, abs=2e-7)
    assert_consistent(grasp, regs, d, kappa)
    d0 = rho_s(grasp, kappa, regions=regs, upper=10.0, check=False)
    assert d0.evaluations == 1 and d0.rho_s > d.rho_s + 0.1
    assert zeta_star(grasp, 0.999 * d.rho_s, kappa, regions=regs).zeta_star < 0  # the check passes at the end


def test_lane_barrier_keeps_a_point_that_leaves_the_domain_on_recomputation():
    """Seeded random grasp 39 at rho = 3: a lane's barrier point, accepted inside the domain in a batch of
    trial steps, has s = a^2 - |y|^2 = 0 when recomputed alone at the next barrier weight
    (graspkit._curved_margins.maximize_on_sphere_many); zeta_star raised LinAlgError ("Eigenvalues did not
    converge").  Now that lane stays at its point: the answer is attained (zeta_i recomputed from the
    surfaces), within rho of the nominal points, and not below the value at the smaller radius 2.9."""
    grasp, regs = random_grasp(39)
    res = zeta_star(grasp, 3.0, regions=regs)
    vals, dist = attained(grasp, regs, res.motion, res.worst_contacts)
    assert np.all(dist <= 3.0 * (1 + 1e-12))
    assert vals.min() == pytest.approx(res.zeta_star, abs=1e-9)
    assert res.zeta_star >= zeta_star(grasp, 2.9, regions=regs).zeta_star - 1e-9
