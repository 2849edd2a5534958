"""The structural direct rho^s of Algorithm 2 on planar faces (graspkit._rho_s_structural).

* Example 1 (paper 003, section 6): rho^s = 2.5 exactly (zeta*(2.5) = 0), with the consistent motion
  and the contact positions that attain it, checked from the definitions (eqs. 12-14);
* agreement with the paper's bisection (to its own 1e-4) and with Brent's root finding on zeta*
  (to 1e-7) at several kappa, and with the frictionless limit 1.317353 (an LP in
  test_robustness_crosscheck);
* v(phi) -- the second-order-cone program for one rotation direction -- against Clarabel, written
  from the definitions, for all four contact models on random planar-face grasps;
* seed independence, invariance under rigid motions, scaling with the length unit, monotonicity in
  kappa, the fallback to Brent on curved regions.
"""

from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp

from graspkit import _rho_s_structural as st
from graspkit.contact_regions import contact_regions
from graspkit.contacts import ContactModel
from graspkit.grasp import Grasp
from graspkit.testing import seeded_planar_face_grasp
from graspkit.robustness import _problem, frictionless_grasp, rho_s, rho_s_curve, zeta_star

clarabel = pytest.importorskip("clarabel", reason="clarabel is in the test extra")

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def zeta_definition(grasp, u, positions):
    """zeta_i of eqs. (12)-(14) at the given contact positions, from the definitions (mu, mu_s of ``grasp``)."""
    eps, phi = u[:3], u[3:]
    out = []
    for c, r in zip(grasp.contacts, positions):
        fr = c.frame()
        n, o, t = fr[:, 0], fr[:, 1], fr[:, 2]
        delta = eps + np.cross(phi, r)  # eq. (12)
        dn, q, ds = delta @ n, np.hypot(delta @ o, delta @ t), phi @ n
        if c.model is ContactModel.FRICTIONLESS:
            z = dn
        elif c.model is ContactModel.HARD:
            z = dn - c.mu * q
        elif c.model is ContactModel.SOFT_ELLIPTIC:
            z = dn - np.hypot(c.mu * q, c.mu_spin * ds)
        else:
            z = dn - max(c.mu * q, c.mu_spin * abs(ds))
        out.append(z)
    return np.array(out)


def v_clarabel(grasp, phi, cap):
    """min t s.t. ||x_i|| <= t <= cap and zeta_i(eps, phi, r0_i + x_i1 o_i + x_i2 t_i) >= 0: an SOCP in
    (eps, x_1..x_m, t), written from the definitions for Clarabel; inf when infeasible."""
    m = len(grasp.contacts)
    nz = 3 + 2 * m + 1
    A_rows, b_rows, cones = [], [], []

    def cone(exprs, kind):  # each expr (const, row) is an affine c0 + row.z that must lie in the cone
        for c0, row in exprs:
            A_rows.append(-row)
            b_rows.append(c0)
        cones.append(kind)

    for i, c in enumerate(grasp.contacts):
        fr = c.frame()
        n, o, t = fr[:, 0], fr[:, 1], fr[:, 2]

        def lin(f):  # f . (eps + phi x (r0 + x1 o + x2 t))
            row = np.zeros(nz)
            row[0:3] = f
            row[3 + 2 * i] = f @ np.cross(phi, o)
            row[4 + 2 * i] = f @ np.cross(phi, t)
            return f @ np.cross(phi, c.position), row

        dn, do, dt = lin(n), lin(o), lin(t)
        ds = float(phi @ n)
        mu, ms = c.mu, c.mu_spin
        if c.model is ContactModel.FRICTIONLESS:
            cone([dn], clarabel.NonnegativeConeT(1))
        elif c.model is ContactModel.SOFT_ELLIPTIC:
            cone([dn, (mu * do[0], mu * do[1]), (mu * dt[0], mu * dt[1]), (ms * ds, np.zeros(nz))], clarabel.SecondOrderConeT(4))
        else:
            cone([dn, (mu * do[0], mu * do[1]), (mu * dt[0], mu * dt[1])], clarabel.SecondOrderConeT(3))
            if c.model is ContactModel.SOFT_LINEAR:
                cone([(dn[0] - ms * abs(ds), dn[1])], clarabel.NonnegativeConeT(1))
        e = np.eye(nz)
        cone([(0.0, e[-1]), (0.0, e[3 + 2 * i]), (0.0, e[4 + 2 * i])], clarabel.SecondOrderConeT(3))
    cone([(cap, -np.eye(nz)[-1])], clarabel.NonnegativeConeT(1))
    q = np.zeros(nz)
    q[-1] = 1.0
    s = clarabel.DefaultSettings()
    s.verbose = False
    s.tol_gap_abs = s.tol_gap_rel = s.tol_feas = 1e-10
    sol = clarabel.DefaultSolver(sp.csc_matrix((nz, nz)), q, sp.csc_matrix(np.array(A_rows)), np.array(b_rows), cones, s).solve()
    if "Infeasible" in str(sol.status):
        return np.inf
    assert str(sol.status).endswith("Solved"), sol.status
    return float(sol.x[-1])


@pytest.fixture(scope="module")
def wedge_file():
    from graspkit.spec import load_grasp_file

    return load_grasp_file(EXAMPLES / "wedge.yaml")


@pytest.fixture(scope="module")
def example1(wedge_file):
    return rho_s(wedge_file, upper=4.0)


def test_example1_exact(example1, wedge_file):
    r = example1
    assert r.method == "direct" and not r.limited_by_rho_U
    assert r.rho_s == pytest.approx(2.5, abs=1e-8)  # exact: zeta*(2.5) = 0 (Table 1, loop 3)
    assert r.bracket[0] <= r.rho_s <= r.bracket[1] and r.gap <= 1e-8
    assert r.evaluations == 1  # only the nominal force-closure test
    # and the check: one run of Algorithm 1 at 0.999 rho^s, which finds the grasp force-closure there
    assert r.checked and r.check_rounds == 1 and r.check_zeta < 0.0
    # the certificate: a unit motion consistent with the contacts placed within rho^s of the nominal
    # ones, on their faces -- so the grasp is not force-closure at radius rho^s
    g = wedge_file.require_grasp("robustness")
    assert np.linalg.norm(r.motion) == pytest.approx(1.0)
    d = np.linalg.norm(r.worst_contacts - np.array([c.position for c in g.contacts]), axis=1)
    assert d.max() <= r.rho_s * (1 + 1e-12)
    for c, p in zip(g.contacts, r.worst_contacts):  # on the face through the nominal point
        assert abs((p - c.position) @ c.normal) < 1e-9
    z = zeta_definition(g, r.motion, r.worst_contacts)
    assert z.min() >= -1e-10 and r.certificate >= -1e-12
    # the rotation attaining 2.5 has phi_x = 0, and the four frictionless fingers (nominal x = -5,
    # -5, 0, 0) all land on the plane x = -2.5, where the rotation axis lies (2.5 = half the gap)
    assert abs(r.motion[3]) < 1e-8
    assert np.allclose(r.worst_contacts[3:, 0], -2.5, atol=1e-7)
    assert r.to_dict()["certificate"] == r.certificate


@pytest.mark.parametrize("kappa", [1.0, 2.0, 5.0])
def test_agrees_with_brent(wedge_file, kappa):
    d = rho_s(wedge_file, kappa, upper=4.0)
    b = rho_s(wedge_file, kappa, upper=4.0, method="brent", samples=600, random_starts=100, n_polish=3)
    assert b.method == "brent"
    assert d.rho_s == pytest.approx(b.rho_s, abs=1e-7)


@pytest.mark.parametrize("kappa", [1.0, 5.0])
def test_agrees_with_bisection(wedge_file, kappa):
    d = rho_s(wedge_file, kappa, upper=4.0)
    b = rho_s(wedge_file, kappa, upper=4.0, method="bisection", samples=600, random_starts=100, n_polish=3)
    assert abs(d.rho_s - b.rho_s) <= 1e-4  # the bisection's own tolerance
    assert b.bracket[0] <= d.rho_s and d.rho_s - d.gap <= b.bracket[1]  # within the barrier gap


def test_frictionless_limit(wedge_file):
    # the kappa -> infinity limit through the same path: 1.317353 (LP, test_robustness_crosscheck)
    g = wedge_file.require_grasp("robustness")
    r = rho_s(frictionless_grasp(g), regions=contact_regions(wedge_file), upper=4.0)
    assert r.method == "direct"
    assert r.rho_s == pytest.approx(1.317353, abs=1e-6)
    assert zeta_definition(frictionless_grasp(g), r.motion, r.worst_contacts).min() >= -1e-10


def _random_grasp(rng, m):
    pos = rng.uniform(-1, 1, size=(m, 3))
    inward = -pos + 0.6 * rng.normal(size=(m, 3))
    models = [["frictionless", "hard", "soft_elliptic", "soft_linear"][k % 4] for k in range(m)]
    rng.shuffle(models)
    mu = rng.uniform(0.2, 0.9, size=m)
    ms = rng.uniform(0.05, 0.5, size=m)
    return Grasp.from_arrays(pos * 10.0, inward, models, mu=list(mu), mu_spin=list(ms * 10.0))


def test_v_against_clarabel():
    rng = np.random.default_rng(3)
    count = {k: 0 for k in ContactModel}
    finite = 0
    for trial in range(6):
        g = _random_grasp(rng, 4 + trial % 3)
        P = _problem(g, contact_regions(g), 1.0)
        D = st.structural_data(P.r0, P.n, P.o, P.t, P.code, P.mu, P.mu_s)
        cap = 8.0
        phis = rng.normal(size=(8, 3))
        phis /= np.linalg.norm(phis, axis=1, keepdims=True)
        sol = st.solve_v(D, phis, cap / D.L)
        for k in range(len(phis)):
            ref = v_clarabel(g, phis[k], cap)
            got = sol.v[k] * D.L
            if np.isfinite(ref) and ref > cap * (1 - 1e-6):
                continue  # at the cap itself either answer is right
            if np.isinf(ref):
                assert np.isinf(got), (trial, k, got)
                continue
            finite += 1
            assert got == pytest.approx(ref, abs=1e-6 * cap), (trial, k)
            assert got - ref <= sol.gap[k] * D.L + 1e-7  # returned value is an attained upper bound
            # the solver's point attains it: zeta_i >= 0 at offsets of norm <= v
            x = sol.x[k] * D.L
            assert np.hypot(x[:, 0], x[:, 1]).max() <= got * (1 + 1e-9)
            eps = sol.eps[k] * D.L - np.cross(phis[k], D.c)
            pts = P.r0 + x[:, 0:1] * P.o + x[:, 1:2] * P.t
            assert zeta_definition(g, np.concatenate([eps, phis[k]]), pts).min() >= -1e-9
        for c in g.contacts:
            count[c.model] += 1
    assert finite >= 30
    assert min(count.values()) > 0


def test_seed_independence(wedge_file):
    vals = {rho_s(wedge_file, upper=4.0, seed=s).rho_s for s in range(20)}
    assert len(vals) == 1  # deterministic: the sphere sample is a Fibonacci lattice


def test_rigid_motion_and_units(wedge):
    th = 0.7
    R = np.array([[np.cos(th), -np.sin(th), 0], [np.sin(th), np.cos(th), 0], [0, 0, 1]]) @ np.array(
        [[1, 0, 0], [0, np.cos(0.3), -np.sin(0.3)], [0, np.sin(0.3), np.cos(0.3)]]
    )
    p = np.array([12.0, -40.0, 7.0])
    moved = rho_s(wedge.moved(R, p), upper=4.0)
    scaled = rho_s(wedge.moved(np.eye(3), np.zeros(3), scale=10.0), upper=40.0)  # mm -> 0.1 mm
    assert moved.rho_s == pytest.approx(2.5, abs=1e-8)
    assert scaled.rho_s == pytest.approx(25.0, abs=1e-7)


def test_non_increasing_in_kappa(wedge):
    c = rho_s_curve(wedge, kappas=[1.0, 1.5, 2.0, 3.0, 5.0, 10.0, 20.0, 1e4], upper=4.0)
    assert c.rho_s[0] == pytest.approx(2.5, abs=1e-8)
    assert np.all(np.diff(c.rho_s) <= 1e-8)
    assert c.rho_s[-1] >= c.rho_s_limit - 1e-8 and c.form_closure
    assert c.rho_s_limit == pytest.approx(1.317353, abs=1e-6)


def test_not_force_closure_and_rho_U(wedge):
    g = Grasp.from_arrays([(0, 0, 1), (0, 0, -1)], [(0, 0, -1), (0, 0, 1)], "hard", mu=0.2)
    r = rho_s(g, upper=1.0)
    assert r.rho_s == 0.0 and r.method == "direct" and r.motion is None
    r = rho_s(wedge, upper=2.0)  # still force-closure at 2 (zeta*(2) < 0, Table 1)
    assert r.rho_s == 2.0 and r.limited_by_rho_U


def test_curved_regions_use_the_curved_direct_method():
    # the pipe's regions are curved: "direct" is the curved direct method (graspkit._rho_s_curved), not
    # the structural one; below rho^s = 1.8879486 nothing is consistent, so with upper = 0.5 the answer
    # is the cap, reported as limited by it
    from graspkit.spec import load_grasp_file

    gf = load_grasp_file(EXAMPLES / "pipe.yaml")
    assert any(getattr(reg, "kind", "") == "surface" for reg in contact_regions(gf))
    r = rho_s(gf, upper=0.5, method="direct", samples=300, random_starts=20, n_polish=2)
    assert r.method == "direct" and r.limited_by_rho_U and r.rho_s == 0.5


_seeded_grasp = seeded_planar_face_grasp  # graspkit.testing: the seeded stream of random planar-face grasps


def test_random_grasp_attained():
    # a random grasp of 3 soft-linear and 2 hard contacts: rho^s = 2.895851 (a search 10 times denser
    # agrees).  The answer is attained: contacts within 2.895851 of the nominal ones and a motion
    # consistent with all of them.  (Brent's method on Algorithm 1 returns 2.951746 here: Algorithm 1
    # reports zeta*(2.92) = -3.5e-3 < 0, force-closure, although this very motion and placement,
    # inside the regions of radius 2.92, has every zeta_i >= 0 -- its search misses the maximum.)
    g = _seeded_grasp(7)
    r = rho_s(g, upper=10.0)
    assert r.method == "direct" and not r.note
    assert r.rho_s == pytest.approx(2.895851, abs=1e-6)
    d = np.linalg.norm(r.worst_contacts - np.array([c.position for c in g.contacts]), axis=1)
    assert d.max() <= r.rho_s * (1 + 1e-12)
    assert zeta_definition(g, r.motion, r.worst_contacts).min() >= -1e-9


def test_algorithm1_seeded_by_structural_motion_on_the_same_grasp():
    # The same grasp: above rho^s = 2.895851 Algorithm 1 must find zeta* >= 0 (not force-closure).
    # Its sphere sample alone missed the maximum at rho = 2.92 (zeta* = -3.5e-3, "force-closure"); the
    # structural motion is now one of its candidates.  The value is attained (recomputed from the
    # definitions at the returned motion and contacts, inside the regions).
    g = _seeded_grasp(7)
    z = zeta_star(g, 2.92)
    assert not z.force_closure and z.zeta_star > 1e-3
    assert zeta_definition(g, z.motion, z.worst_contacts).min() == pytest.approx(z.zeta_star, abs=1e-9)
    d = np.linalg.norm(z.worst_contacts - np.array([c.position for c in g.contacts]), axis=1)
    assert d.max() <= 2.92 * (1 + 1e-12)
    # and below rho^s it is force-closure
    assert zeta_star(g, 2.85).force_closure


def test_degenerate_minimum_found_by_the_default_search():
    # Seeded grasp 17 (a frictionless and three hard contacts): the minimum keeps two moved hard contacts
    # on the rotation axis (delta_i = 0, the apex of their cones), where the barrier has no strictly
    # feasible point; the branch and bound of graspkit._rho_s_bound brackets it in [0.747759, 0.747827]
    # (tests/test_rho_s_bound.py).  The direct method now lands there (before: 1.598), attained.
    g = _seeded_grasp(17)
    r = rho_s(g, upper=10.0)
    assert r.method == "direct" and not r.note
    assert 0.747759 - 1e-4 <= r.rho_s <= 0.747827 + 1e-4
    d = np.linalg.norm(r.worst_contacts - np.array([c.position for c in g.contacts]), axis=1)
    assert d.max() <= r.rho_s * (1 + 1e-12)
    assert zeta_definition(g, r.motion, r.worst_contacts).min() >= -1e-9


# rho^s of seeded planar-face grasps (graspkit.testing), as in test_random_grasp_attained and
# tests/test_rho_s_bound.py; 17 and 23 have degenerate minima (a rotation about an axis through two
# moved hard contacts)
_SEEDED_RHO_S = {12: 0.7415184895, 17: 0.7478208916, 23: 0.7169723592, 24: 1.5956647383}


@pytest.mark.parametrize("index", sorted(_SEEDED_RHO_S))
def test_rigid_motion_and_units_seeded(index):
    # the issue: rho^s unchanged by a rigid motion of the whole grasp, scaled by a change of length unit
    # (x -> s x, mu_spin -> s mu_spin); here on random grasps, where the world-frame sample of the
    # sphere of rotation directions lands elsewhere relative to the grasp
    from graspkit.testing import random_rotation

    g = _seeded_grasp(index)
    base = rho_s(g, upper=10.0).rho_s
    assert base == pytest.approx(_SEEDED_RHO_S[index], abs=2e-9)
    rng = np.random.default_rng(40 + index)
    for s in (1.0, 0.001, 25.4):  # mm -> m, mm -> in^-1 ...
        R, p = random_rotation(rng, 3), rng.uniform(-50, 50, 3) * s
        got = rho_s(g.moved(R, p, scale=s), upper=10.0 * s).rho_s
        assert got == pytest.approx(s * base, rel=1e-7), (s, R.tolist(), p.tolist())


# rho_s raised LinAlgError 'Eigenvalues did not converge' on these rotated copies (grasp 7 rotated:
# rho^s = 2.8958509649 unrotated; grasp 23 rotated, scale 25.4): in the search's retry branch a finished
# candidate sat exactly on a cone's boundary (s = a^2 - |y|^2 = 0 in _Batch.derivatives) and its nan
# Newton system reached np.linalg.eigh for the whole batch; such rows now get no step
@pytest.mark.parametrize("index, R, p, s", [
    (7, [[-0.007128138028424935, 0.9983046474110461, 0.05776695080887663],
         [0.7559145390821468, 0.04319738863136599, -0.6532435956208499],
         [-0.6546314988239366, 0.03901046747910328, -0.7549409143599175]], [0.0, 0.0, 0.0], 1.0),
    (23, [[0.28459618701904454, 0.6251258160960201, 0.7267893259979163],
          [0.6845895234918019, 0.39818737845618796, -0.6105603950171155],
          [-0.6710754016200328, 0.6713155187305544, -0.31463197493585776]],
     [-25.56198502900484, 48.686952555748746, 11.03502329252207], 25.4),
])
def test_rigid_motion_seeded_does_not_raise(index, R, p, s):
    base = {7: 2.8958509649, 23: 0.7169723592}[index]
    got = rho_s(_seeded_grasp(index).moved(np.array(R), np.array(p), scale=s), upper=10.0 * s).rho_s
    assert got == pytest.approx(s * base, rel=1e-7)
