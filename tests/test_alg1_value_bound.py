"""The certified upper bound of a positive zeta* (graspkit._alg1_value_bound; zeta_star(..., certify=rtol)).

Independent checks: each cap's bound against graspkit.testing.reference_fixed_rotation_zeta (eq. 40 with the
rotation direction fixed, clarabel, the library's contact code not used): above it at every direction of the
cap, and equal to it at the centre as the cap shrinks.  Then the brackets: the wedge of Example 1 (paper 003,
section 6) at rho = 4 is bracketed to 1e-6, which proves graspkit's zeta*(4) = 0.0566176 the global maximum
to that resolution (the paper's own optimiser is local)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from graspkit import _alg1_certificate as cert
from graspkit import _alg1_value_bound as vb
from graspkit import _rho_s_bound as bd
from graspkit import robustness as R
from graspkit.cli import main
from graspkit.spec import load_grasp_file
from graspkit.testing import reference_fixed_rotation_zeta, seeded_planar_face_grasp

EX = Path(__file__).resolve().parents[1] / "examples"


@pytest.fixture(scope="module")
def wedge():
    return load_grasp_file(EX / "wedge.yaml")


def _problem(source, rho):
    grasp, regs = R._resolve(source)
    return grasp, R._problem(grasp, regs, 1.0, rho)


def _data(P):
    return P.r0, P.n, P.o, P.t, P.code, P.mu, P.mu_s


@pytest.mark.parametrize("k,rho", [(0, 1.5), (36, 0.5), (104, 1.5)])
def test_cap_bounds_hold_over_the_cap_against_clarabel(k, rho):
    """Seeded grasps of every contact model: the bound of a cap is at least the convex program's value at
    directions inside it (its centre and 4 points near its rim), to the solvers' tolerances."""
    g = seeded_planar_face_grasp(k)
    grasp, P = _problem(g, rho)
    T = bd.split_triangles(bd.icosahedron())  # 80 caps of ~20 degrees
    c, al = bd.triangle_caps(T)
    ub, U, _ = vb.cap_upper_bounds(*_data(P), rho, c, al)
    rng = np.random.default_rng(k)
    for j in rng.choice(len(c), 6, replace=False):
        B = np.linalg.svd(np.eye(3) - np.outer(c[j], c[j]))[0][:, :2]
        dirs = [c[j]] + [np.cos(0.9 * al[j]) * c[j] + np.sin(0.9 * al[j]) * (B @ [np.cos(a), np.sin(a)])
                         for a in rng.uniform(0, 2 * np.pi, 4)]
        for d in dirs:
            assert reference_fixed_rotation_zeta(grasp, rho, d)[0] <= ub[j] + 1e-8


def test_cap_bound_tends_to_the_fixed_rotation_value(wedge):
    """As the cap shrinks to its centre the relaxation's loss (tan(alpha) s rho per contact) vanishes: the bound
    meets eq. (40) at the centre's direction (clarabel) within a multiple of alpha."""
    grasp, P = _problem(wedge, 4.0)
    c = np.array([[0.2, -0.9, 0.3], [0.05, -0.98, 0.15], [1.0, 0.1, 0.0]])
    c /= np.linalg.norm(c, axis=1, keepdims=True)
    for alpha in (1e-3, 1e-5):
        ub, _, _ = vb.cap_upper_bounds(*_data(P), 4.0, c, np.full(len(c), alpha))
        for j in range(len(c)):
            ref = reference_fixed_rotation_zeta(grasp, 4.0, c[j])[0]
            assert ref - 1e-8 <= ub[j] <= ref + 1e3 * alpha + 1e-8


def test_wedge_zeta_4_is_the_global_maximum_to_1e6(wedge):
    """Paper 003, Example 1: zeta*(4).  The bracket [attained, certified] has relative width <= 1e-6, so the
    value of Algorithm 1 (test_robustness_paper.py) is the global maximum, not a local one."""
    z = R.zeta_star(wedge, 4.0, certify=1e-6)
    assert z.value_certified and z.verdict_certified
    assert z.zeta_star == pytest.approx(0.0566175932, abs=1e-10)
    assert z.zeta_star <= z.zeta_upper <= z.zeta_star * (1 + 1e-6)
    assert "+certify" not in z.method
    assert "branch and bound over rotation directions" in z.certificate


def test_random_grasp_bracket(wedge):
    z = R.zeta_star(seeded_planar_face_grasp(0), 1.5, certify=1e-3)
    assert z.value_certified
    assert z.zeta_star <= z.zeta_upper <= z.zeta_star * (1 + 1e-3)


def test_budget_reached_is_reported():
    """Seeded grasp 104 at 1.5: a small positive maximum (1.36e-3) beside a zero plateau; the relaxation's loss
    needs tiny caps over the whole plateau, and a budget of 200 programs leaves a wide, valid bracket."""
    z = R.zeta_star(seeded_planar_face_grasp(104), 1.5, certify=1e-3, certify_budget=200)
    assert z.value_certified is False
    assert z.zeta_upper > z.zeta_star * (1 + 1e-3)
    assert "budget reached" in z.certificate


def test_a_missed_maximum_is_corrected(wedge):
    """The certificate of a positive answer that is not the maximum (here the wedge's maximum at rho = 4 moved
    by 0.02 in its first component: 0.0359 against 0.0566, passed as if Algorithm 1 had returned it): the
    branch and bound attains more, and the polished motion becomes the answer ("+certify")."""
    grasp, P = _problem(wedge, 4.0)
    u = R.zeta_star(wedge, 4.0).motion.copy()
    u[0] += 0.02
    u /= np.linalg.norm(u)
    G, X = R._margins(P, u[None], 4.0)
    assert 0.035 < G.min() < 0.037
    fake = R._result(P, 4.0, 1e-9 * P.scale, u, float(G.min()), G[0], X[0], "sample")
    out = cert.certified(P, 4.0, fake, 1e-3, 50_000)
    assert out.method == "sample+certify"
    assert out.zeta_star == pytest.approx(0.0566175932, abs=1e-9)
    assert out.value_certified and out.zeta_star <= out.zeta_upper <= out.zeta_star * (1 + 1e-3)


def test_negative_and_zero_values_get_no_value_bound(wedge):
    z = R.zeta_star(wedge, 1.0, certify=1e-2)
    assert z.force_closure and z.verdict_certified
    assert z.value_certified is None and np.isnan(z.zeta_upper)
    assert z.to_dict()["zeta_upper"] is None


def test_cli_certify_reports_the_bracket(wedge, capsys):
    assert main(["robustness", str(EX / "wedge.yaml"), "--rho", "4", "--certify", "1e-3", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["value_certified"] is True
    assert doc["zeta_star"] <= doc["zeta_upper"] <= doc["zeta_star"] * (1 + 1e-3)
    assert main(["robustness", str(EX / "wedge.yaml"), "--rho", "4", "--certify", "1e-3"]) == 0
    assert "<= zeta* <=" in capsys.readouterr().out


def test_bracket_with_reduced_friction_and_after_a_rotation():
    """kappa = 2 (friction halved, eq. 10) on seeded grasp 36 at rho 0.5, and the same grasp rotated about the
    origin (zeta* depends on the frame's origin through the norm of u = (epsilon, phi), not on its orientation):
    the brackets agree with each other to their widths, and each holds Algorithm 1's attained value."""
    from graspkit.testing import random_rotation

    g = seeded_planar_face_grasp(36)
    rng = np.random.default_rng(3)
    moved = g.moved(random_rotation(rng), np.zeros(3))
    out = []
    for grasp in (g, moved):
        R._SEED_CACHE.clear()
        z = R.zeta_star(grasp, 0.5, 2.0, certify=1e-3)
        assert z.value_certified and z.zeta_star <= z.zeta_upper <= z.zeta_star * (1 + 1e-3)
        out.append(z)
    # zeta* is non-decreasing in kappa (less friction, more consistent motions): above kappa = 1's bracket
    assert out[0].zeta_star > R.zeta_star(g, 0.5, certify=1e-3).zeta_upper
    lo = max(z.zeta_star for z in out)
    hi = min(z.zeta_upper for z in out)
    assert lo <= hi * (1 + 1e-9)


def test_fixed_rotation_reference_attains_the_wedge_maximum(wedge):
    """graspkit.testing.reference_fixed_rotation_zeta at the rotation direction of the wedge's u* (rho = 4)
    gives zeta*(4) itself (an independent evaluation of Algorithm 1's answer) and a unit motion."""
    z = R.zeta_star(wedge, 4.0)
    w, u = reference_fixed_rotation_zeta(wedge.grasp, 4.0, z.motion[3:])
    assert w == pytest.approx(z.zeta_star, abs=1e-9)
    assert np.linalg.norm(u) == pytest.approx(1.0, abs=1e-8)
    assert np.degrees(np.arccos(min(1.0, float(u @ z.motion)))) < 0.01


@pytest.mark.parametrize("which", ["wedge", "seeded 214"])
def test_rho_zero_bracket_of_either_sign(wedge, which):
    """rho = 0: zeta* is the nominal grasp's force-closure quality (negative on the wedge, paper 003 Example 1's
    zeta*(0); zero or positive on seeded grasp 214, whose rho^s is 0); certify brackets it with the certified
    bracket of graspkit.closure.force_closure refined to the tolerance."""
    from graspkit.closure import force_closure

    g = wedge if which == "wedge" else seeded_planar_face_grasp(214)
    z = R.zeta_star(g, 0.0, certify=1e-3)
    assert z.zeta_star <= z.zeta_upper
    assert z.value_certified == (z.zeta_upper - z.zeta_star <= 1e-3 * abs(z.zeta_star))
    fc = force_closure(wedge.grasp if which == "wedge" else g)
    assert fc.bracket[0] - 1e-12 <= z.zeta_upper and z.zeta_star <= fc.bracket[1] + 1e-12
    if which == "wedge":
        assert z.force_closure and z.verdict_certified and z.value_certified and z.zeta_upper < 0
