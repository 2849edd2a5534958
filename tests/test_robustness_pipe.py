"""Paper 003 (Zheng & Qian, IJRR 24(4), 2005), section 6, Example 2: the L-shaped pipe (cylinder, torus
section, cylinder; three hard fingers, mu0 = 0.4) under contact-position uncertainty on CURVED regions,
checked value by value against the printed numbers; where a printed number is not what the paper's
own definitions give, the test asserts the right value and says why.

"Right values" are certified independently of the optimiser: returned motions and worst-case contacts
are fed back through the surfaces' own ``locate``/``normal``/``frame``, graspkit's grasp-matrix blocks
and ``contacts.zeta`` (eqs. 3-5, 14, Algorithm 1 step 2) -- an attained value of eq. (40) is a lower
bound of zeta*, so a printed maximum below an attained one is a maximum found short.  The inner
maximisation on a curved region is checked against a dense grid of the surface parameters plus an
independent constrained polish (scipy SLSQP) of its best point.
"""

from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq, minimize

from graspkit.contact_regions import contact_regions, region_outline
from graspkit.contacts import zeta as contact_zeta
from graspkit.grasp import Grasp
from graspkit.robustness import _margins, _positions, _problem, _zeta, rho_s, rho_s_curve, zeta_star
from graspkit.spec import load_grasp_file

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
U_PAPER = np.array([9.9371, -0.5496, -0.4416, 0.0267, -0.5870, -0.6413]) * 1e-1
R_PAPER = np.array([[-2.9235, 30.5122, 49.5631], [2.9659, -21.5549, 21.5078], [-2.9058, -49.5685, -40.6085]])
PARAMS_PAPER = np.array([[1.8675, 30.5122], [2.8405, 2.3573], [-1.8656, -40.6085]])
ZKW = dict(seed=0, samples=1500, random_starts=200, n_polish=4, max_iter=200, marginal_tol=1e-9)


def mirror(u):
    """The pipe is symmetric under x -> -x: a polar vector eps -> (-ex, ey, ez), an axial phi -> (px, -py, -pz)."""
    return u * np.array([-1, 1, 1, 1, -1, -1])


@pytest.fixture(scope="module")
def pipe_file():
    return load_grasp_file(EXAMPLES / "pipe.yaml")


@pytest.fixture(scope="module")
def regions(pipe_file):
    return contact_regions(pipe_file)


@pytest.fixture(scope="module")
def at3(pipe_file):
    return zeta_star(pipe_file, 3.0)


def attained(pipe_file, regions, u, positions, kappa=1.0, tol=1e-9):
    """zeta_i(u, r_i) from the surfaces (locate -> normal) and the grasp-matrix blocks; checks r_i is on
    its surface (to ``tol``; the point is then projected onto it) and returns (zeta (m,), distances
    |r_i - r0_i| (m,))."""
    out, dist = [], []
    for c, reg, r in zip(pipe_file.grasp.reduced(kappa).contacts, regions, positions):
        p = reg.surface.locate(r, tol=tol)
        n = reg.surface.normal(p)
        r = reg.surface.point(p)
        moved = Grasp.from_arrays([r], [n], [c.model.value], mu=c.mu or None)
        d = moved.contacts[0].wrench_basis().T @ u
        out.append(float(contact_zeta(c.model, d, c.mu, c.mu_spin)))
        dist.append(float(np.linalg.norm(r - reg.center)))
    return np.array(out), np.array(dist)


# ----------------------------------------------------------------------------- the inner maximisation


def _independent_inner(reg, u, rho, mu, n=401):
    """max over S ∩ ball(r0, rho) of the hard-contact zeta_i, from the surface's own point/frame: a dense
    grid over a box of the parameters that contains the region, then SLSQP from the best point."""
    surf, p0, r0 = reg.surface, reg.params0, reg.center
    a = surf.minor_radius if hasattr(surf, "minor_radius") else surf.radius
    ext = np.array([1.1 * rho / a, 1.1 * rho]) if hasattr(surf, "axial_range") else \
        np.array([1.1 * rho / a, 1.1 * rho / (surf.major_radius - surf.minor_radius)])

    def zeta_at(p):
        fr = surf.frame(p)
        r = surf.point(p)
        d = np.einsum("...ki,...k->...i", fr, u[:3] + np.cross(u[3:], r))
        return d[..., 0] - mu * np.hypot(d[..., 1], d[..., 2])

    g = np.linspace(-1, 1, n)
    A, B = np.meshgrid(p0[0] + ext[0] * g, p0[1] + ext[1] * g, indexing="ij")
    P = np.stack([A, B], axis=-1).reshape(-1, 2)
    inside = np.linalg.norm(surf.point(P) - r0, axis=1) <= rho
    V = np.where(inside, zeta_at(P), -np.inf)
    k = int(np.argmax(V))
    cons = [{"type": "ineq", "fun": lambda p: rho**2 - float(np.sum((surf.point(p) - r0) ** 2))}]
    res = minimize(lambda p: -float(zeta_at(p)), P[k], constraints=cons, method="SLSQP",
                   options={"ftol": 1e-15, "maxiter": 300})
    ok = np.linalg.norm(surf.point(res.x) - r0) <= rho * (1 + 1e-12)
    return max(float(V[k]), -float(res.fun) if ok else -np.inf), float(V[k])


def test_inner_max_on_curved_regions_against_brute_force(pipe_file, regions):
    # g_i(u) = max over R_i of zeta_i(u, r) on the cylinders and the torus at rho = 3: seeded random
    # motions (maxima on the boundary circle) and motions built to put the zero-slip point inside the
    # region (interior maxima at the kink of the friction cone).
    rho = 3.0
    P = _problem(pipe_file.grasp, regions, 1.0, rho)
    rng = np.random.default_rng(3)
    U = rng.normal(size=(4, 6))
    for reg in regions:
        for _ in range(2):
            p = reg.params0 + rng.uniform(-0.5, 0.5, 2) * [0.2, 1.5 if hasattr(reg.surface, "axial_range") else 0.05]
            rc, nc = reg.surface.point(p), reg.surface.normal(p)
            phi = 0.3 * rng.normal() * nc + 0.05 * rng.normal(size=3)
            U = np.vstack([U, np.r_[nc * rng.uniform(0.5, 1.5) - np.cross(phi, rc), phi]])
    U /= np.linalg.norm(U, axis=1, keepdims=True)
    G, X = _margins(P, U, rho)
    interior = 0
    for k, u in enumerate(U):
        pos = _positions(P, X[k])
        vals, dist = attained(pipe_file, regions, u, pos)
        assert np.all(dist <= rho * (1 + 1e-12))  # the maximisers are region points ...
        assert np.allclose(vals, G[k], rtol=0, atol=1e-12)  # ... attaining the values returned
        interior += int(np.sum(dist < rho - 1e-6))
        for i, reg in enumerate(regions):
            best, grid = _independent_inner(reg, u, rho, 0.4)
            assert G[k, i] >= grid - 1e-12
            assert G[k, i] >= best - 1e-10 * max(1.0, abs(best)), (k, i, G[k, i], best)
    assert interior >= 3  # the kink case is exercised


# ----------------------------------------------------------------------------- Algorithm 1 at rho = 3


def test_zeta_star_rho3_value_and_motion(pipe_file, regions, at3):
    # Printed zeta*(3) = 1.4032e-1 > 0 (not force-closure with rho = 3): reproduced, 0.1403208023.
    assert at3.zeta_star == pytest.approx(0.1403208023236, abs=1e-11)
    assert round(at3.zeta_star, 5) == 0.14032
    assert not at3.force_closure
    # Printed u* = [9.9371 -0.5496 -0.4416 0.0267 -0.5870 -0.6413]e-1 (or its mirror image): graspkit's
    # u* = [9.93708 -0.54960 -0.44180 0.02674 -0.58724 -0.64152]e-1 agrees to 2.4e-5.  The last digits
    # of components 3, 5, 6 differ by 2: zeta* is very sensitive to u (rounding graspkit's own u* to
    # the paper's 4 digits already lowers min_i g_i from 0.140321 to 0.139709), and the printed u*
    # attains 0.140234, within that rounding effect, so this is not evidence of a wrong value.
    u = at3.motion
    assert np.allclose(u, U_PAPER, atol=3e-5) or np.allclose(u, mirror(U_PAPER), atol=3e-5)
    # attained: recomputed independently at (u*, r*), with |u*| = 1, r* on the surfaces, |r* - r0| <= 3
    vals, dist = attained(pipe_file, regions, u, at3.worst_contacts)
    assert vals.min() == pytest.approx(at3.zeta_star, abs=1e-12)
    assert np.linalg.norm(u) == pytest.approx(1.0, abs=1e-12)
    assert np.all(dist <= 3.0 * (1 + 1e-12))
    assert at3.binding == (0, 1, 2)
    assert np.allclose(at3.worst_normals, [reg.surface.normal(reg.surface.locate(r)) for reg, r in zip(regions, at3.worst_contacts)], atol=1e-12)


def test_worst_contacts_rho3(pipe_file, regions, at3):
    # Printed r_i* and surface parameters (phi_i*, varphi_i*).  graspkit's (in the paper's orientation;
    # the mirror optimum is x -> -x):
    #   r1* = (-2.9223, 30.5190, 49.5635), (1.86736, 30.5190)   printed (-2.9235, 30.5122, 49.5631), (1.8675, 30.5122)
    #   r2* = ( 2.9659,-21.5547, 21.5080), (2.84047, 2.35728)   printed ( 2.9659,-21.5549, 21.5078), (2.8405, 2.3573)
    #   r3* = (-2.9056,-49.5686,-40.6094), (-1.86561,-40.6094)  printed (-2.9058,-49.5685,-40.6085), (-1.8656,-40.6085)
    # All on the boundary |r - r0| = 3.  r2*, r3* agree to 1e-3; C1's axial coordinate differs by 6.8e-3:
    # C1's worst position is where its slip vanishes (n x delta = 0: the apex of its friction cone),
    # a point that moves fast with u.  At the PRINTED u* the maximiser of zeta_1 over R1 is within
    # 1e-3 of the printed r1*: the printed r1* is consistent with the printed u* (the difference is
    # the 2e-5 in u*, see the previous test), not a separate error.
    r = at3.worst_contacts.copy()
    if r[0, 0] > 0:  # the mirror optimum
        r[:, 0] *= -1
    assert np.allclose(np.linalg.norm(at3.worst_contacts - [reg.center for reg in regions], axis=1), 3.0, atol=1e-9)
    assert np.allclose(r[1:], R_PAPER[1:], atol=1e-3)
    assert np.allclose(r[0], R_PAPER[0], atol=7e-3) and not np.allclose(r[0], R_PAPER[0], atol=1e-3)
    params = np.array([reg.surface.locate(p, tol=1e-9) for reg, p in zip(regions, r)])
    assert np.allclose(params, PARAMS_PAPER, atol=[[2e-4, 7e-3], [1e-4, 1e-4], [1e-4, 1e-3]])
    u = at3.motion if at3.worst_contacts[0, 0] < 0 else mirror(at3.motion)
    d1 = u[:3] + np.cross(u[3:], r[0])
    n1 = regions[0].surface.normal(params[0])
    assert np.linalg.norm(np.cross(n1, d1)) < 1e-8 * np.linalg.norm(d1)  # zero slip at r1*
    P = _problem(pipe_file.grasp, regions, 1.0, 3.0)
    up = U_PAPER / np.linalg.norm(U_PAPER)
    G, X = _margins(P, up[None], 3.0)
    assert np.allclose(_positions(P, X[0])[0], R_PAPER[0], atol=1e-3)
    # the printed point itself is feasible and attains min_i zeta_i = 0.140235 (within the rounding
    # effect of u* above of the printed zeta*)
    vals, dist = attained(pipe_file, regions, up, R_PAPER, tol=1e-4)  # printed to 4 decimals
    assert np.all(dist <= 3.0 + 1e-4) and abs(vals.min() - 0.14032) < 1e-4


def test_global_optimum_from_20_seeds(pipe_file, regions, at3):
    grasp = pipe_file.grasp
    vals = []
    for seed in range(1, 20):
        r = zeta_star(grasp, 3.0, regions=regions, seed=seed)
        vals.append(r.zeta_star)
        assert np.allclose(r.motion, at3.motion, atol=1e-6) or np.allclose(r.motion, mirror(at3.motion), atol=1e-6)
    assert max(vals) - min(vals) <= 1e-8 and abs(vals[0] - at3.zeta_star) <= 1e-8


# ----------------------------------------------------------------------------- Algorithm 2 (Table 2)

# Table 2 (rho^U = 3, eps_rho = 1e-4), zeta* in units of 1e-1.
TABLE2 = [
    (1, 0, 3, 1.5000, -0.4673), (2, 1.5000, 3, 2.2500, 0.4778), (3, 1.5000, 2.2500, 1.8750, -0.0214),
    (4, 1.8750, 2.2500, 2.0625, 0.2344), (5, 1.8750, 2.0625, 1.9688, 0.1096), (6, 1.8750, 1.9688, 1.9219, 0.0463),
    (7, 1.8750, 1.9219, 1.8984, 0.0144), (8, 1.8750, 1.8984, 1.8867, -0.0020), (9, 1.8867, 1.8984, 1.8926, 0.0063),
    (10, 1.8867, 1.8926, 1.8896, 0.0023), (11, 1.8867, 1.8896, 1.8882, 0.0003), (12, 1.8867, 1.8882, 1.8875, -0.0008),
    (13, 1.8875, 1.8882, 1.8878, -0.0003), (14, 1.8878, 1.8882, 1.8880, 0.0001), (15, 1.8878, 1.8880, 1.8879, -0.0001),
]
# Loop 13 prints -0.0003e-1; the maximum is -0.000218e-1 (attained, see test_table2): the paper's
# optimiser stopped short there (zeta* is nearly linear here, slope 0.163 per mm: -0.000826e-1 at
# 1.887451 and +0.000071e-1 at 1.888000 put 1.887817 at -0.00023e-1, not -0.0003e-1).
SHORT2 = {13: -0.000218}


@pytest.fixture(scope="module")
def bisection(pipe_file):
    """The paper's bisection, recording every run of Algorithm 1 (problem, radius, result): the runs share
    one problem, and each polishes the optima of the earlier ones again (a continuation in rho that
    finds the narrow basin of the optimum near rho^s; see the robustness module's Scope)."""
    import graspkit.robustness as rob

    runs = []
    inner = rob._zeta

    def recording(P, rho, **kw):
        res = inner(P, rho, **kw)
        runs.append((P, rho, res))
        return res

    mp = pytest.MonkeyPatch()
    mp.setattr(rob, "_zeta", recording)
    try:
        res = rho_s(pipe_file, method="bisection", upper=3.0)
    finally:
        mp.undo()
    return res, runs


def test_table2(pipe_file, regions, bisection):
    bisection, runs = bisection
    rows = bisection.table
    assert len(rows) == 15
    for (loop, r1, r2, r, z), row in zip(TABLE2, rows):
        assert row["loop"] == loop
        assert row["rho1"] == pytest.approx(r1, abs=5.01e-5)  # printed to 4 decimals (1.96875 as 1.9688)
        assert row["rho2"] == pytest.approx(r2, abs=5.01e-5)
        assert row["rho"] == pytest.approx(r, abs=5.01e-5)
        if loop in SHORT2:
            assert row["zeta"] * 10 > z + 5e-5  # larger than any value printed as -0.0003
            assert row["zeta"] * 10 == pytest.approx(SHORT2[loop], abs=1e-6)
        else:
            assert row["zeta"] * 10 == pytest.approx(z, abs=5e-5), loop
    # every value of the table is attained: recomputed independently at the run's (u*, r*)
    assert [r for _, r, _ in runs] == [0.0, 3.0] + [row["rho"] for row in rows]
    for _, rho, res in runs[1:]:
        vals, dist = attained(pipe_file, regions, res.motion, res.worst_contacts)
        assert vals.min() == pytest.approx(res.zeta_star, abs=1e-12), rho
        assert np.all(dist <= rho * (1 + 1e-12))


def test_rho_s_and_the_sign_at_rho_s(pipe_file, regions, bisection):
    bisection, runs = bisection
    # "Algorithm 2 terminates at rho_1 = 1.8879 and rho_2 = 1.8880. Then rho^S = 1.8880": reproduced
    # (rho_1 = 1.887909, rho_2 = 1.888000, rho^s = 1.887955).  rho^s itself is 1.8879486 (the curved
    # direct method, tests/test_rho_s_curved.py: an attained placement; Brent's root of Algorithm 1's
    # zeta*(rho), 1.8879510, is 2.4e-6 high because Algorithm 1 falls ~2e-6 short near rho^s).
    r1, r2 = bisection.bracket
    assert r1 == pytest.approx(1.8879, abs=5e-5) and r2 == pytest.approx(1.8880, abs=5e-5)
    assert round(bisection.rho_s, 4) == 1.8880
    # "... for which -0.0001e-1 < zeta* < 0": not so -- the bisection's midpoint 1.8879547 lies above
    # rho^s = 1.8879486, and a motion attaining zeta = +6e-7 > 0 there is found (and recomputed
    # independently), so zeta*(rho^s) >= 6e-7 > 0.  (The paper's own bisection values near the root
    # were found short, loop 13 above, which moves its root up.)
    P = runs[-1][0]  # the bisection's problem: continuation from its runs
    res = _zeta(P, bisection.rho_s, **ZKW)
    vals, dist = attained(pipe_file, regions, res.motion, res.worst_contacts)
    assert np.all(dist <= bisection.rho_s * (1 + 1e-12))
    assert vals.min() > 3e-7 and vals.min() == pytest.approx(res.zeta_star, abs=1e-12)


# ----------------------------------------------------------------------------- Algorithm 3 (Fig. 13)


def test_rho_s_kappa_curve_reaches_zero(pipe_file, regions):
    # "As kappa increases to 13, rho^S decreases to 0; hence the grasp G0 is not form-closure."
    # rho^s(kappa) = 0 exactly when the nominal grasp is not force-closure, zeta*(0, kappa) >= 0; that
    # happens from kappa0 = 11.3083 on (mu = 0.4 / kappa0 = 0.03537).  The statement holds for a grid
    # of kappa that steps from below 11.31 to 13 (Fig. 13's points); the curve itself reaches 0 at 11.31.
    grasp = pipe_file.grasp
    k0 = brentq(lambda k: zeta_star(grasp, 0.0, k, regions=regions).zeta_star, 10.0, 14.0, xtol=1e-6)
    assert k0 == pytest.approx(11.3083, abs=1e-4)
    # at kappa = 12 a consistent motion of the nominal grasp exists (recomputed independently) ...
    z12 = zeta_star(grasp, 0.0, 12.0, regions=regions)
    vals, _ = attained(pipe_file, regions, z12.motion, z12.worst_contacts, kappa=12.0)
    assert vals.min() > 0
    # ... so rho^s = 0 for kappa = 12, 13; at kappa = 11 the grasp still tolerates rho = 0.01
    curve = rho_s_curve(pipe_file, kappas=[12.0, 13.0], upper=3.0)
    assert np.all(curve.rho_s == 0.0)
    assert zeta_star(grasp, 0.01, 11.0, regions=regions).zeta_star < 0
    # kappa -> infinity: three frictionless contacts are never form-closure (rho^s limit 0)
    assert not curve.form_closure and curve.rho_s_limit == 0.0


def test_region_outlines_and_refusals(pipe_file, regions):
    for reg in regions:  # outlines for the 3-D plot: on the surfaces, at distance rho from r0
        ring = region_outline(reg, 3.0)
        assert np.allclose(np.linalg.norm(ring - reg.center, axis=1), 3.0, atol=1e-9)
    with pytest.raises(ValueError, match="rho_U"):
        zeta_star(pipe_file, 10.5)  # C1 and C3 are 10 from the open ends of their cylinders
