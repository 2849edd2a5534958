"""Robustness of planar grasps on polygon edges (graspkit._robust_polygon; paper 003 eqs. 10-14, 40 and
Algorithms 1-3, in the plane).

Paper 003 gives no planar example, so every value here is checked against an independent computation:
a brute-force search over the unit motions (a dense sphere sample, then Nelder-Mead) with each contact's
margin maximised over a grid of its segment, recomputed from r x f; rho^s against a linear program
(scipy's HiGHS) for the pure-torque reach and against the sign change of the exact zeta*; invariants
(rigid motion, change of unit, monotonicity in rho and kappa)."""

import json
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import linprog, minimize

from graspkit import Grasp, force_closure, robustness as rb
from graspkit._robust_polygon import slide_factors
from graspkit.cli import main
from graspkit.contact_regions import contact_regions, rho_upper
from graspkit.errors import SpecError
from graspkit.spec import load_grasp_file, parse_grasp
from graspkit.testing import attained_zeta

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
QUAD = load_grasp_file(EXAMPLES / "quadrilateral.yaml")


def random_polygon_grasp(seed: int, m: int = 3):
    """A random convex polygon (hull of 7 points) with m contacts (hard, mu in [0.2, 0.8], or
    frictionless) on random edges, each well inside its edge."""
    rng = np.random.default_rng(seed)
    from scipy.spatial import ConvexHull

    pts = rng.uniform(-5, 5, size=(7, 2))
    V = pts[ConvexHull(pts).vertices]  # counter-clockwise
    L = np.linalg.norm(np.roll(V, -1, axis=0) - V, axis=1)
    contacts = []
    for k in rng.choice(len(V), size=m, replace=m > len(V)):
        c = {"model": "hard" if rng.random() < 0.75 else "frictionless",
             "on": {"edge": int(k) + 1, "distance": float(rng.uniform(0.3, 0.7) * L[k])}}
        if c["model"] == "hard":
            c["mu"] = float(rng.uniform(0.2, 0.8))
        contacts.append(c)
    return parse_grasp({"object": {"polygon": {"vertices": V.tolist()}}, "contacts": contacts})


def _margins_brute(gf, U, rho, kappa=1.0, grid=21):
    """min_i max over a grid of s in [-rho, rho] of zeta_i(u, r_i(s)), from the wrench r x f, for rows U."""
    regs = contact_regions(gf)
    out = np.full(len(U), np.inf)
    for c, reg in zip(gf.grasp.reduced(kappa).contacts, regs):
        best = np.full(len(U), -np.inf)
        for s in np.linspace(-rho, rho, grid):
            r = reg.center + s * reg.tangent
            n = c.normal
            t = np.array([-n[1], n[0]])
            wn = np.r_[n, r[0] * n[1] - r[1] * n[0]]
            wt = np.r_[t, r[0] * t[1] - r[1] * t[0]]
            z = U @ wn - c.mu * np.abs(U @ wt)
            best = np.maximum(best, z)
        out = np.minimum(out, best)
    return out


def brute_zeta_star(gf, rho, kappa=1.0):
    """A dense sample of the unit sphere of (eps_x, eps_y, omega), then Nelder-Mead on angles."""
    n = 20000
    k = np.arange(n) + 0.5
    z = 1 - 2 * k / n
    ph = np.pi * (1 + 5**0.5) * k
    U = np.column_stack([np.sqrt(1 - z**2) * np.cos(ph), np.sqrt(1 - z**2) * np.sin(ph), z])
    h = _margins_brute(gf, U, rho, kappa)
    u0 = U[np.argmax(h)]

    def f(a):
        u = np.array([np.cos(a[0]) * np.cos(a[1]), np.sin(a[0]) * np.cos(a[1]), np.sin(a[1])])
        return -_margins_brute(gf, u[None], rho, kappa)[0]

    a0 = [np.arctan2(u0[1], u0[0]), np.arcsin(np.clip(u0[2], -1, 1))]
    res = minimize(f, a0, method="Nelder-Mead", options={"xatol": 1e-11, "fatol": 1e-14, "maxiter": 4000})
    return max(-res.fun, float(h.max()))


@pytest.mark.parametrize("case", ["quad", 1, 2, 3, 4])
def test_inner_maximum_is_the_nominal_margin_plus_rho_omega(case):
    # module docstring: g_i(u) = zeta_i(u, 0) + rho |omega| for every contact
    gf = QUAD if case == "quad" else random_polygon_grasp(case)
    rng = np.random.default_rng(11)
    U = rng.normal(size=(50, 3))
    U /= np.linalg.norm(U, axis=1, keepdims=True)
    regs = contact_regions(gf)
    rho = 0.4 * rho_upper(regs)
    for c, reg in zip(gf.grasp.contacts, regs):
        one = Grasp([c])
        for u in U[:10]:
            vals = [attained_zeta(one, u, [reg.center + s * reg.tangent])[0] for s in np.linspace(-rho, rho, 9)]
            base = attained_zeta(one, u, [reg.center])[0]
            assert max(vals) == pytest.approx(base + rho * abs(u[2]), abs=1e-12)


@pytest.mark.parametrize("case, rhos", [("quad", (0.0, 0.25, 0.5, 0.9)), (1, (0.1, 0.5)), (2, (0.2, 0.6)),
                                        (3, (0.3,)), (5, (0.2, 0.8))])
def test_zeta_star_against_brute_force(case, rhos):
    gf = QUAD if case == "quad" else random_polygon_grasp(case)
    rU = rho_upper(contact_regions(gf))
    for f in rhos:
        rho = f if case == "quad" else f * rU
        res = rb.zeta_star(gf, rho)
        # attained: the returned motion and contacts give the value (independent margins)
        z = attained_zeta(gf.grasp, res.motion, res.worst_contacts)
        assert z.min() == pytest.approx(res.zeta_star, abs=1e-12)
        assert np.all(np.abs(res.offsets[:, 0]) <= rho + 1e-12)
        # global: no motion does better (dense sample + Nelder-Mead; its optimum to ~1e-9)
        bf = brute_zeta_star(gf, rho)
        assert bf <= res.zeta_star + 1e-10
        assert bf == pytest.approx(res.zeta_star, abs=1e-7)
        assert res.verdict_certified is True and res.method == "polygon-exact"


def _lp_torque_reach(gf, kappa, sense):
    """max t with sense * t * e_tau in the hull of the unit-normal-force cone-edge wrenches (HiGHS)."""
    W = []
    for c in gf.grasp.reduced(kappa).contacts:
        n, r = c.normal, c.position
        t = np.array([-n[1], n[0]])
        for f in ([n] if c.mu == 0 else [n + c.mu * t, n - c.mu * t]):
            W.append([f[0], f[1], r[0] * f[1] - r[1] * f[0]])
    W = np.array(W).T  # (3, k)
    k = W.shape[1]
    A_eq = np.vstack([np.hstack([W, np.array([[0], [0], [-sense]])]), np.r_[np.ones(k), 0.0][None]])
    b_eq = np.array([0, 0, 0, 1.0])
    res = linprog(np.r_[np.zeros(k), -1.0], A_eq=A_eq, b_eq=b_eq, bounds=[(0, None)] * (k + 1),
                  method="highs", options={"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10})
    assert res.status == 0
    return -res.fun


@pytest.mark.parametrize("case", ["quad", 1, 2, 3, 5, 6, 8])
@pytest.mark.parametrize("kappa", [1.0, 1.3])
def test_rho_s_against_a_linear_program_and_the_sign_change(case, kappa):
    gf = QUAD if case == "quad" else random_polygon_grasp(case, m=4 if case in (6, 8) else 3)
    fc0 = rb.zeta_star(gf, 0.0, kappa)
    res = rb.rho_s(gf, kappa)
    if not fc0.force_closure:
        assert res.rho_s == 0.0
        return
    reach = min(_lp_torque_reach(gf, kappa, +1), _lp_torque_reach(gf, kappa, -1))
    if res.limited_by_rho_U:
        assert reach >= res.upper - 1e-9
        assert rb.zeta_star(gf, res.upper, kappa).force_closure
        return
    assert res.rho_s == pytest.approx(reach, rel=1e-8, abs=1e-12)
    # Algorithm 2's definition: force-closure just below, not at or just above
    assert rb.zeta_star(gf, res.rho_s * (1 - 1e-6), kappa).force_closure
    assert not rb.zeta_star(gf, res.rho_s * (1 + 1e-6), kappa).force_closure
    assert rb.zeta_star(gf, res.rho_s, kappa).zeta_star == pytest.approx(0.0, abs=1e-9)
    # the motion returned is consistent at the returned placement (up to rounding)
    z = attained_zeta(gf.grasp, res.motion, res.worst_contacts, kappa)
    assert z.min() >= -1e-9 and res.certified and res.lower_bound == res.rho_s


def test_quadrilateral_values():
    # the shipped example (paper 000 section 5): three hard fingers, mu = 0.5; zeta*(0) is the
    # fixed-contact optimum of force_closure, rho^s the LP reach (checked above), the limit frictionless
    assert rb.zeta_star(QUAD, 0.0).zeta_star == pytest.approx(force_closure(QUAD.grasp).zeta_star, abs=1e-15)
    rs = rb.rho_s(QUAD)
    assert rs.rho_s == pytest.approx(min(_lp_torque_reach(QUAD, 1.0, 1), _lp_torque_reach(QUAD, 1.0, -1)), rel=1e-9)
    curve = rb.rho_s_curve(QUAD, 3.0, 5)
    assert curve.rho_s[0] == rs.rho_s and not curve.form_closure and curve.rho_s_limit == 0.0
    assert np.all(np.diff(curve.rho_s) <= 0)


def test_form_closure_limit_of_a_pinwheel():
    # four fingers on the square [-1, 1]^2, 0.4 off the side centres in a pinwheel: the frictionless
    # unit-normal-force wrenches are (0, 1, .4), (-1, 0, -.4), (0, -1, .4), (1, 0, -.4), a tetrahedron
    # about the origin (form closure) whose pure torques reach exactly [-0.4, 0.4] (the midpoints of
    # its two edges crossing the torque axis): the kappa -> inf limit rho^s = 0.4 (rho_U = 0.6)
    sq = [[-1, -1], [1, -1], [1, 1], [-1, 1]]
    contacts = [{"model": "hard", "mu": 0.3, "on": {"edge": k, "distance": d}}
                for k, d in ((1, 1.4), (2, 0.6), (3, 1.4), (4, 0.6))]
    gf = parse_grasp({"object": {"polygon": {"vertices": sq}}, "contacts": contacts})
    curve = rb.rho_s_curve(gf, 10.0, 4)
    fl = rb.rho_s(rb.frictionless_grasp(gf.grasp), regions=contact_regions(gf))
    assert curve.form_closure and fl.rho_s == pytest.approx(0.4, abs=1e-12)
    assert curve.rho_s_limit == fl.rho_s and curve.upper == pytest.approx(0.6, abs=1e-12)
    assert np.all(np.diff(curve.rho_s) <= 1e-15) and curve.rho_s[-1] >= curve.rho_s_limit - 1e-12


def test_monotone_in_rho_and_kappa():
    gf = random_polygon_grasp(2)
    rU = rho_upper(contact_regions(gf))
    rhos = np.linspace(0, rU, 9)
    for kappa in (1.0, 1.5):
        z = [rb.zeta_star(gf, r, kappa).zeta_star for r in rhos]
        assert np.all(np.diff(z) >= -1e-12)
    for r in rhos:
        assert rb.zeta_star(gf, r, 1.5).zeta_star >= rb.zeta_star(gf, r, 1.0).zeta_star - 1e-12
    rs = [rb.rho_s(gf, k).rho_s for k in (1.0, 1.2, 1.5, 2.0)]
    assert np.all(np.diff(rs) <= 1e-12)


def test_rigid_motion_and_unit_change():
    gf = random_polygon_grasp(3)
    base = rb.rho_s(gf).rho_s
    assert base > 0
    doc = gf.to_dict()
    th = 0.7
    R = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    for scale in (1.0, 25.4):
        d = json.loads(json.dumps(doc))
        V = np.array(d["object"]["polygon"]["vertices"], dtype=float)
        d["object"]["polygon"]["vertices"] = (scale * V @ R.T + [3.0, -2.0]).tolist()
        for c in d["contacts"]:
            c["position"] = (scale * R @ np.array(c["position"]) + [3.0, -2.0]).tolist()
            c.pop("normal", None)  # the edge supplies it
        moved = parse_grasp(d)
        assert rb.rho_s(moved).rho_s == pytest.approx(scale * base, rel=1e-9)


def test_slide_factors_are_unit_and_frame_tangent_on_lines():
    regs = contact_regions(QUAD)
    assert np.allclose(np.abs(slide_factors(regs)), 1.0)
    # a bare planar grasp: unbounded lines, rho_U = inf, rho^s still finite (no upper end needed)
    g = QUAD.grasp
    res = rb.rho_s(g)
    assert np.isinf(res.rho_U) and res.rho_s == pytest.approx(rb.rho_s(QUAD).rho_s, rel=1e-12)


def test_errors():
    with pytest.raises(SpecError, match=r"rho: must be <= rho_U"):
        rb.zeta_star(QUAD, 1.5)
    with pytest.raises(SpecError, match=r"method: a planar grasp has an exact rho\^s"):
        rb.rho_s(QUAD, method="bisection")
    with pytest.raises(SpecError, match="kappa: must be >= 1"):
        rb.rho_s(QUAD, 0.5)
    # a nominal grasp that is not force-closure: rho^s = 0
    two = parse_grasp({"object": {"polygon": {"vertices": [[0, 0], [4, 0], [4, 1], [0, 1]]}},
                       "contacts": [{"model": "frictionless", "on": {"edge": 1, "distance": 2}},
                                    {"model": "frictionless", "on": {"edge": 3, "distance": 2}}]})
    assert rb.rho_s(two).rho_s == 0.0 and not rb.zeta_star(two, 0.5).force_closure


def test_cli(capsys, tmp_path):
    f = str(EXAMPLES / "quadrilateral.yaml")
    assert main(["robustness", f, "--rho", "0.3", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["force_closure"] is True and len(doc["motion"]) == 3 and doc["verdict_certified"] is True
    assert np.array(doc["worst_contacts"]).shape == (3, 2)
    assert main(["robustness", f, "--rho-s", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["rho_s"] == pytest.approx(rb.rho_s(QUAD).rho_s, abs=1e-15)
    assert main(["robustness", f, "--curve", "--points", "3", "--kappa-max", "2", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert len(doc["rho_s"]) == 3 and doc["form_closure"] is False
    assert main(["robustness", f, "--rho", "0.3", "--plot", str(tmp_path / "r.png")]) == 0
    assert (tmp_path / "r.png").stat().st_size > 0
    assert main(["robustness", f, "--rho-s", "--method", "bisection"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[-1].startswith("graspkit: error: method")
