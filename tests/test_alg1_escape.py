"""Algorithm 1 (paper 003, eq. 40) near zero on planar faces: the escape from the zero plateau
(graspkit.robustness._small_value_escape).

Seeded grasp 104 at rho = 1.5 (rho^s = 0.695) has a plateau of value 0: rotations about an axis through the
regions of its hard contacts 1 and 4 leave both at rest (g_1 = g_4 = 0) over an open set of motions.  Its
positive maximum sits in a narrow basin beside it.  Before the escape, 19 of 20 seeds gave 0 ("marginal")
and seed 5 gave 1.1445e-3; the maximum is 1.3595813e-3.  The independent check is
graspkit.testing.reference_fixed_rotation_zeta: eq. (40) with the rotation direction fixed is one convex
program (clarabel, own frames); maximised over the direction by Nelder-Mead it gives the same value."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import minimize

from graspkit import robustness as R
from graspkit.spec import load_grasp_file
from graspkit.testing import reference_fixed_rotation_zeta, seeded_planar_face_grasp

EX = Path(__file__).resolve().parents[1] / "examples"

#: the maximum of grasp 104 at rho 1.5: what zeta_star now returns (seed 0); the clarabel check below
#: reaches it to its solver tolerance (1e-11) and no direction near it does better
Z104 = 1.3595812914919e-3


def _direction(u):
    return u[3:] / np.linalg.norm(u[3:])


@pytest.fixture(scope="module")
def g104():
    return seeded_planar_face_grasp(104)


@pytest.fixture(scope="module")
def runs(g104):
    out = {}
    for seed in (0, 1, 5):
        R._SEED_CACHE.clear()
        out[seed] = R.zeta_star(g104, 1.5, seed=seed)
    return out


def test_grasp_104_same_maximum_from_every_seed(runs):
    for seed, z in runs.items():
        assert z.zeta_star == pytest.approx(Z104, abs=1e-12), seed
        assert not z.force_closure and not z.marginal
        assert z.method.endswith("+escape")


def test_grasp_104_maximum_against_the_fixed_rotation_program(g104, runs):
    z = runs[0]
    p0 = _direction(z.motion)
    w0, u0 = reference_fixed_rotation_zeta(g104, 1.5, p0)
    # at the returned rotation direction the convex program attains the same value (optimal in the translation
    # and the contact points; clarabel's tolerance 1e-11)
    assert w0 == pytest.approx(z.zeta_star, abs=2e-11)
    assert np.linalg.norm(u0) == pytest.approx(1.0, abs=1e-8)
    # and no direction nearby does better: Nelder-Mead over the direction, in a tangent chart
    a = np.cross(p0, [1.0, 0.0, 0.0] if abs(p0[0]) < 0.8 else [0.0, 1.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(p0, a)

    def neg(y):
        p = p0 + y[0] * a + y[1] * b
        return -reference_fixed_rotation_zeta(g104, 1.5, p)[0]

    r = minimize(neg, [0.0, 0.0], method="Nelder-Mead",
                 options=dict(xatol=1e-8, fatol=1e-14, initial_simplex=[[0, 0], [0.02, 0], [0, 0.02]]))
    assert -r.fun <= z.zeta_star + 2e-11


def test_grasp_104_without_the_escape_stays_on_the_plateau(g104, monkeypatch):
    monkeypatch.setattr(R, "_ESCAPE_BAND", -1.0)  # the band [-tol, -scale] is empty: no escape
    R._SEED_CACHE.clear()
    z = R.zeta_star(g104, 1.5, seed=0)
    assert abs(z.zeta_star) <= z.tolerance and z.marginal
    assert sorted(z.binding) == [1, 4]  # the two hard contacts at rest
    # the plateau is flat in the rotation direction too: the convex program at its direction gives 0, while
    # the maximum's direction, 10 degrees away, gives Z104
    assert reference_fixed_rotation_zeta(g104, 1.5, _direction(z.motion))[0] <= 1e-10


def test_escape_probe_finds_a_positive_motion_on_grasp_104(g104):
    grasp, regs = R._resolve(g104)
    P = R._problem(grasp, regs, 1.0, 1.5)
    U = R._escape_probe(P, 1.5)
    G, _ = R._margins(P, U, 1.5)
    h = G.min(axis=1)
    assert np.allclose(np.linalg.norm(U, axis=1), 1.0)
    assert (h > 1e-9 * P.scale).sum() >= 1
    assert np.all(h >= -1e-9)  # each is consistent within a radius below rho: never much below zero


def test_joint_starting_weight_decides_the_basin(g104, runs):
    """From seed 5's SQP answer before the escape (1.1445e-3, inside the basin; here re-created as the
    maximum's motion turned 0.7 degrees), the joint solver at its default starting weight (_JOINT_TAU0) descends
    to the plateau, at _ESCAPE_TAU0 it stays in the basin."""
    from graspkit import _alg1_joint as J

    grasp, regs = R._resolve(g104)
    P = R._problem(grasp, regs, 1.0, 1.5)
    u = runs[0].motion.copy()
    u[0] += 0.012  # 0.7 degrees off the maximum
    u /= np.linalg.norm(u)
    X = R._margins(P, u[None], 1.5)[1]
    vals = {}
    for tau0 in (R._JOINT_TAU0[0], R._ESCAPE_TAU0):
        r = J.joint_maximize_many(R._joint(P), u[None], X, 1.5, P.scale, tau0=tau0)[0]
        vals[tau0] = float(R._margins(P, r.u[None], 1.5)[0].min())
    assert vals[R._ESCAPE_TAU0] == pytest.approx(Z104, abs=1e-10)
    assert vals[R._JOINT_TAU0[0]] < 1e-10


def test_escape_leaves_the_exact_zero_of_example_1():
    """The wedge at rho = 2.5 = rho^s: zeta* is 0 in exact arithmetic (paper 003, Example 1, Table 1): the
    escape runs (a value within the tolerance) and finds nothing above it."""
    gf = load_grasp_file(EX / "wedge.yaml")
    R._SEED_CACHE.clear()
    z = R.zeta_star(gf, 2.5)
    assert z.marginal and abs(z.zeta_star) <= z.tolerance
    assert "escape" not in z.method


def test_small_positive_value_against_the_fixed_rotation_program():
    """Seeded grasp 216 at rho 0.5 (5.2e-3, inside the band: scale 8.3; the escape runs and keeps the value):
    within 1e-8 of the convex program's value maximised over rotation directions near the answer's (that
    maximum is 3.0e-9 higher: the SQP's converged value, not an escape miss)."""
    g = seeded_planar_face_grasp(216)
    R._SEED_CACHE.clear()
    z = R.zeta_star(g, 0.5)
    p0 = _direction(z.motion)
    a = np.cross(p0, [1.0, 0.0, 0.0] if abs(p0[0]) < 0.8 else [0.0, 1.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(p0, a)

    def neg(y):
        return -reference_fixed_rotation_zeta(g, 0.5, p0 + y[0] * a + y[1] * b)[0]

    r = minimize(neg, [0.0, 0.0], method="Nelder-Mead",
                 options=dict(xatol=1e-9, fatol=1e-14, initial_simplex=[[0, 0], [0.01, 0], [0, 0.01]]))
    assert -2e-11 <= -r.fun - z.zeta_star < 1e-8
