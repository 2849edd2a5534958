"""Paper 003 (Zheng & Qian, IJRR 24(4), 2005), section 6: Example 1 (the wedge) under contact-position
uncertainty, checked value by value; where the printed value is not what the paper's own definitions
give, the test asserts the right value and says why.

Every "right value" below is certified independently of the optimiser: the returned motion ``u*`` and
worst-case positions ``r_i*`` are fed back through graspkit's grasp matrices and ``contacts.zeta``
(eqs. 3-5, 14, Algorithm 1 step 2), so the value is *attained* by a feasible point of eq. (40) -- a
larger printed maximum than the paper's is then proof that the paper's optimiser stopped short.
"""

from pathlib import Path

import numpy as np
import pytest

from graspkit.contact_regions import contact_regions, rho_upper
from graspkit.testing import attained_zeta
from graspkit.robustness import rho_s, zeta_star
from graspkit.spec import load_grasp_file

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
SQ3 = np.sqrt(3.0)


@pytest.fixture(scope="module")
def wedge_file():
    return load_grasp_file(EXAMPLES / "wedge.yaml")


attained = attained_zeta  # graspkit.testing: zeta_i recomputed at (u*, r_i*) from the grasp-matrix blocks


@pytest.fixture(scope="module")
def at4(wedge_file):
    return zeta_star(wedge_file, 4.0)


def test_regions_and_rho_U(wedge_file):
    # The regions of section 6 are discs on the faces x = -25, x = 25, y = 0, z = 0 and
    # y + sqrt3 z = 50 sqrt3.  The nearest face edge: C3 = (25, 50, 15) on the triangle x = 25 is
    # (50 sqrt3 - 50 - 15 sqrt3) / 2 = 5.3109 from the edge y + sqrt3 z = 50 sqrt3; the paper's
    # rho^U = 4 is below it, so every region point of the paper's runs is regular.
    regs = contact_regions(wedge_file)
    assert rho_upper(regs) == pytest.approx((50 * SQ3 - 50 - 15 * SQ3) / 2, abs=1e-12)
    with pytest.raises(ValueError, match="rho: must be <= rho_U"):
        zeta_star(wedge_file, 5.4)


def test_zeta_star_rho0(wedge_file):
    # Printed zeta*(0) = -6.1697e-2; the exact value is -6.16979e-2 (the paper truncates; the same
    # number as graspkit.closure at fixed contacts).
    res = zeta_star(wedge_file, 0.0)
    assert res.zeta_star == pytest.approx(-6.16979e-2, abs=5e-8)
    assert np.trunc(res.zeta_star * 1e6) == -61697  # the printed digits, truncated
    assert res.force_closure


def test_zeta_star_rho4_value_motion(wedge_file, at4):
    # Printed zeta*(4) = 5.6618e-2 > 0 (not force-closure with rho = 4), and
    # u* = [9.9138 0.6496 1.0336 0.0 -0.4674 0.0834]e-1: all reproduced to the printed digits.
    assert at4.zeta_star == pytest.approx(5.6618e-2, abs=5e-7)
    assert not at4.force_closure
    u_paper = np.array([9.9138, 0.6496, 1.0336, 0.0, -0.4674, 0.0834]) * 1e-1
    assert np.allclose(at4.motion, u_paper, atol=6e-5)
    # the value is attained: recomputed independently at (u*, r*), with |u*| = 1 and r* in the regions
    vals = attained(wedge_file.grasp, at4.motion, at4.worst_contacts)
    assert vals.min() == pytest.approx(at4.zeta_star, abs=1e-12)
    assert np.linalg.norm(at4.motion) == pytest.approx(1.0, abs=1e-12)
    assert np.all(np.linalg.norm(at4.worst_contacts - wedge_file.grasp.positions, axis=1) <= 4.0 + 1e-9)


def test_worst_contacts_rho4(wedge_file, at4):
    # The binding worst-case contacts reproduce the printed r_i* (4 decimals): C1, C3, C4, C5, C7.
    # C4 and C5 are frictionless: zeta_i is affine in r_i and its maximiser on the disc is unique,
    # r_0i + 4 a/|a| = (-1, 0, 15) and (-1, 25, 0) exactly; the printed 15.0003 and 25.0002 are
    # the paper's optimiser stopping 3e-4 short of them.
    paper = {
        0: [-25.0, 24.2974, 11.0622],
        2: [25.0, 50.7033, 18.9377],
        3: [-1.0, 0.0, 15.0003],
        4: [-1.0, 25.0002, 0.0],
        6: [-4.0, 60.6219, 14.9999],
    }
    assert set(at4.binding) == {0, 2, 3, 4, 5, 6}
    for i, r in paper.items():
        # 6e-4: C3's printed (50.7033, 18.9377) is 1.4e-4 rad round the circle |r - r03| = 4 from the
        # maximiser of zeta_3 (graspkit's, checked against Clarabel in test_robustness_crosscheck)
        assert np.allclose(at4.worst_contacts[i], r, rtol=0, atol=6e-4), i
    assert np.allclose(at4.worst_contacts[3], [-1, 0, 15], atol=1e-6)
    assert np.allclose(at4.worst_contacts[4], [-1, 25, 0], atol=1e-6)


def test_worst_contacts_rho4_misprints(wedge_file, at4):
    u_paper = np.array([9.9138, 0.6496, 1.0336, 0.0, -0.4674, 0.0834]) * 1e-1
    g = wedge_file.grasp
    # C6 (frictionless, binding): the printed r6* = (-2.5999, 25.9808, 35) is NOT a worst case: at the
    # printed u* it gives zeta_6 < 0 although the paper's zeta* = 5.66e-2 > 0 must be <= every zeta_i
    # at r*.  zeta_6 = n6 . (eps + phi x r) rises along -x with slope |n6 x phi| = 4.465e-2 per mm,
    # so its maximiser on the disc is r06 + 4 (-1, 0, 0) = (-4, 15 sqrt3, 35) (as graspkit finds).
    pos = at4.worst_contacts.copy()
    pos[5] = [-2.5999, 25.9808, 35.0]
    assert attained(g, u_paper, pos)[5] < 0
    assert np.allclose(at4.worst_contacts[5], [-4.0, 15 * SQ3, 35.0], atol=1e-6)
    # C2 is not binding: any point of R2 with zeta_2 >= zeta* serves; the printed
    # (25, 28.5222, 23.1580) is such a point (inside R2, zeta_2 above zeta*), graspkit reports
    # the maximiser of zeta_2 instead, which is at least as large.
    pos = at4.worst_contacts.copy()
    pos[1] = [25.0, 28.5222, 23.1580]
    assert np.linalg.norm(pos[1] - g.positions[1]) <= 4.0
    z2_paper = attained(g, at4.motion, pos)[1]
    assert z2_paper > at4.zeta_star
    assert at4.contact_margins[1] >= z2_paper - 1e-12


# Table 1 (bisection, rho^U = 4, eps_rho = 1e-4), zeta* in units of 1e-2.  Row 9 prints
# rho_1 = 2.8444: a misprint of 2.4844 (rho = (rho_1 + rho_2)/2 = 2.4922 needs rho_1 = 2.4844, the
# rho of loop 8).
TABLE1 = [
    (1, 0, 4, 2.0000, -1.1853), (2, 2.0000, 4, 3.0000, 1.8513), (3, 2.0000, 3.0000, 2.5000, 0.0000),
    (4, 2.0000, 2.5000, 2.2500, -0.5891), (5, 2.2500, 2.5000, 2.3750, -0.2936),
    (6, 2.3750, 2.5000, 2.4375, -0.1466), (7, 2.4375, 2.5000, 2.4688, -0.0776),
    (8, 2.4688, 2.5000, 2.4844, -0.0387), (9, 2.8444, 2.5000, 2.4922, -0.0184),
    (10, 2.4922, 2.5000, 2.4961, -0.0092), (11, 2.4961, 2.5000, 2.4980, -0.0049),
    (12, 2.4980, 2.5000, 2.4990, -0.0024), (13, 2.4990, 2.5000, 2.4995, -0.0012),
    (14, 2.4995, 2.5000, 2.4998, -0.0006), (15, 2.4998, 2.5000, 2.4999, -0.0003),
]
# Loops whose printed zeta* is below the true maximum by more than the print resolution (with 1e-5 of
# slack): the paper's local optimiser stopped short there.  graspkit's larger values are attained
# (test_table1 recomputes them at the returned u*, r*) and lie on the straight line that zeta* follows
# on [2, 2.5] (slope 2.37e-2 per mm: zeta*(2) = -1.1853e-2, zeta*(2.5) = 0; Fig. 8's "two line
# segments"), e.g. -0.0732e-2 at rho = 2.46875 where the paper prints -0.0776e-2.
SHORT = {7: -0.0732, 8: -0.0366, 9: -0.0183, 11: -0.0046, 12: -0.0023}


@pytest.fixture(scope="module")
def bisection(wedge_file):
    return rho_s(wedge_file, method="bisection", upper=4.0)


def test_table1(wedge_file, bisection):
    res = bisection
    assert res.rho_s == pytest.approx(2.5000, abs=5e-5)  # printed rho^s = 2.5000
    rows = res.table
    assert len(rows) >= 15
    for (loop, r1, r2, r, z), row in zip(TABLE1, rows):
        if loop == 9:
            r1 = 2.4844  # misprint, see TABLE1
        assert row["loop"] == loop
        assert row["rho1"] == pytest.approx(r1, abs=5e-5)
        assert row["rho2"] == pytest.approx(r2, abs=5e-5)
        assert row["rho"] == pytest.approx(r, abs=5e-5)
        if loop in SHORT:
            # the true zeta* is larger than printed (the maximum is attained: eq. 40 is a maximum,
            # any attained value is a lower bound) and agrees with graspkit's value to print resolution
            assert row["zeta"] * 1e2 > z + 1e-4
            assert row["zeta"] * 1e2 == pytest.approx(SHORT[loop], abs=5e-5)
        else:
            assert row["zeta"] * 1e2 == pytest.approx(z, abs=6e-5), loop
    # loop 3: zeta*(2.5) = 0 in exact arithmetic; it must count as "not force-closure" (rho_2 = 2.5)
    assert abs(rows[2]["zeta"]) < 1e-11
    assert rows[3]["rho2"] == 2.5
    # the attained values of the loops where the paper stopped short
    for loop in SHORT:
        zr = zeta_star(wedge_file, rows[loop - 1]["rho"])
        vals = attained(wedge_file.grasp, zr.motion, zr.worst_contacts)
        assert vals.min() == pytest.approx(rows[loop - 1]["zeta"], abs=1e-12)


def test_rho_s_direct_agrees(wedge_file, bisection):
    direct = rho_s(wedge_file, method="direct", upper=4.0)
    assert direct.rho_s == pytest.approx(2.5, abs=1e-8)  # exact value 2.5 (zeta*(2.5) = 0)
    assert abs(direct.rho_s - bisection.rho_s) <= 1e-4  # the bisection's own tolerance
    assert direct.evaluations < bisection.evaluations  # (and 1e4 times more accurate)


def test_paper_zeta_at_rho_s_and_bracket(wedge_file, bisection):
    # "The algorithm terminates at rho_1 = 2.4999 and rho_2 = 2.5000 ... rho^s = 2.5000, for which
    # zeta* = -0.0002e-2": rho_1, rho_2 reproduce; the zeta* there is -0.0000714e-2, not -0.0002e-2.
    # Independent check: zeta* is linear below 2.5 -- zeta*(2.5 - h) / h = -2.3474e-2 at h = 0.1, -2.3413e-2 from h = 1e-3
    # down to 3e-5 -- and the bisection's rho^s is 2.4999695, so zeta* = -2.3413e-2 x 3.05e-5 = -7.14e-7; the
    # printed -0.0002e-2 is again a maximum found short.  (graspkit's earlier Algorithm 1 stopped at
    # -7.7e-7 on this nearly flat ridge; the value now found is attained, recomputed below.)
    r1, r2 = bisection.bracket
    assert r1 == pytest.approx(2.4999, abs=5e-5) and r2 == pytest.approx(2.5000, abs=5e-5)
    res = zeta_star(wedge_file, bisection.rho_s)
    z = res.zeta_star
    slope = zeta_star(wedge_file, 2.499).zeta_star / 1e-3
    assert slope == pytest.approx(-2.3413e-2, abs=1e-6)
    assert z == pytest.approx(slope * (2.5 - bisection.rho_s), rel=1e-3)
    assert z * 1e2 == pytest.approx(-0.0000714, abs=1e-7)
    assert attained_zeta(wedge_file.grasp, res.motion, res.worst_contacts).min() == pytest.approx(z, abs=1e-12)


def test_example2_pipe_rho0_and_regions():
    # Example 2: zeta*(0) = -1.4525e-1 (force-closure) -- reproduced.
    gf = load_grasp_file(EXAMPLES / "pipe.yaml")
    res = zeta_star(gf, 0.0)
    assert res.zeta_star == pytest.approx(-1.4525e-1, abs=5e-6)
    assert res.force_closure
    # rho^U: C1 and C3 are 10 from the open ends of their cylinders (s = 40 and s = -50); C2, on
    # the inner side of the bend at (0, -21.2132, 21.2132), is sqrt(21.2132^2 + 8.7868^2) = 22.961
    # from the nearest seam circle (0, 0, 30) +- ...; the paper's runs use rho <= 3.
    from graspkit.contact_regions import region_outline

    regs = contact_regions(gf)
    r = 30 / np.sqrt(2)
    assert [x.rho_U for x in regs] == pytest.approx([10.0, np.hypot(r, 30 - r), 10.0], abs=1e-9)
    for reg in regs:  # region boundaries on the curved surfaces are at distance rho from r0
        ring = region_outline(reg, 3.0)
        assert np.allclose(np.linalg.norm(ring - reg.center, axis=1), 3.0, atol=1e-9)
    # rho > 0 on these curved regions: tests/test_robustness_pipe.py
