"""The analytic Jacobians of the SLSQP constraints of step 6 of the structural rho^s search.

graspkit._rho_s_structural._smooth_cones (``polish``), ``_axis_constraints`` (``polish_axis``, two hard contacts
held on the axis) and graspkit._rho_s_line._line_constraints (``polish_line``, three or more held) pass their
Jacobians to SLSQP.  Independent reference: a central finite difference of the constraint rows themselves at
random points (step 1e-6: truncation and rounding errors near 1e-10 of the largest entry), on seeded grasps
that mix the four contact models (frictionless, hard, soft elliptic, soft linear).  Also checked: the rows of
``_smooth_cones`` against the smooth cone and disc forms written out directly, and the convergence test
``_slsqp_converged`` on a small problem whose end point is known.
"""

from __future__ import annotations

import numpy as np
import pytest

from graspkit import _rho_s_line as ln
from graspkit import _rho_s_structural as st
from graspkit import robustness
from graspkit.testing import seeded_planar_face_grasp

GRASPS = range(0, 24)
#: seeded grasps with at least two (three) hard contacts, found by st._hard
PAIR_GRASPS = [3, 4, 7, 8, 9, 11, 12, 16, 17, 20, 21, 22, 23, 25, 27, 28]
LINE_GRASPS = [8, 12, 16, 17, 20, 21, 23, 28, 29, 30, 31, 37]
REL = 1e-6


def _data(index: int, kappa: float = 1.0) -> st.StructuralData:
    grasp, regs = robustness._resolve(seeded_planar_face_grasp(index))
    P = robustness._problem(grasp, regs, kappa, 1.5)
    return st.structural_data(P.r0, P.n, P.o, P.t, P.code, P.mu, P.mu_s)


def _central_difference(fun, z: np.ndarray, h: float = 1e-6) -> np.ndarray:
    rows = len(fun(z))
    J = np.zeros((rows, len(z)))
    for a in range(len(z)):
        e = np.zeros_like(z)
        e[a] = h
        J[:, a] = (fun(z + e) - fun(z - e)) / (2 * h)
    return J


def _assert_jacobian(cons, jac, z: np.ndarray):
    J = jac(z)
    assert J.shape == (len(cons(z)), len(z))
    ref = _central_difference(cons, z)
    scale = np.abs(ref).max()
    assert np.abs(J - ref).max() <= REL * scale


def _models_seen() -> set:
    seen = set()
    for k in GRASPS:
        D = _data(k)
        seen |= {"frictionless"} if (D.mu == 0).any() else set()
        seen |= {"hard"} if st._hard(D).any() else set()
        seen |= {"elliptic"} if (D.soc_mu_s > 0).any() else set()
        seen |= {"linear"} if D.spin_lin.any() else set()
    return seen


def test_the_grasps_cover_the_four_models():
    assert _models_seen() == {"frictionless", "hard", "elliptic", "linear"}


@pytest.mark.parametrize("k", GRASPS)
def test_full_problem_jacobian(k):
    D = _data(k)
    rng = np.random.default_rng(100 + k)
    for _ in range(3):
        phi = rng.normal(size=3)
        phi /= np.linalg.norm(phi)
        B = st.tangent_basis(phi[None])[0]
        cons, jac = st._smooth_cones(D, phi, B)
        _assert_jacobian(cons, jac, 0.3 * rng.normal(size=6 + 2 * D.m))


def _held(D, idx):
    """The mask of the contacts held on the rotation axis."""
    S = np.zeros(D.m, dtype=bool)
    S[idx] = True
    return S


@pytest.mark.parametrize("k", PAIR_GRASPS)
def test_axis_jacobian(k):
    D = _data(k)
    H = np.flatnonzero(st._hard(D))
    assert len(H) >= 2
    rng = np.random.default_rng(200 + k)
    for a, b in [(H[0], H[1]), (H[-2], H[-1])]:
        S = _held(D, [a, b])
        for sense in (1.0, -1.0):
            motion, cons, jac = st._axis_constraints(D, S, sense)
            z = 0.3 * rng.normal(size=1 + 2 * D.m)
            _assert_jacobian(cons, jac, z)
            # the rotation is the chord of the two moved held contacts, and they do not move
            x = z[1:].reshape(D.m, 2)
            r = D.R0 + x[:, 0:1] * D.o + x[:, 1:2] * D.t
            assert np.allclose(motion(z), sense * (r[a] - r[b]), rtol=0, atol=1e-14)


@pytest.mark.parametrize("k", LINE_GRASPS)
def test_line_jacobian(k):
    D = _data(k)
    H = np.flatnonzero(st._hard(D))
    assert len(H) >= 3
    rng = np.random.default_rng(300 + k)
    for held in [H[:3], H[-3:], H]:
        S = _held(D, held)
        phi0 = rng.normal(size=3)
        phi0 /= np.linalg.norm(phi0)
        p0 = 0.2 * rng.normal(size=3)
        p0 -= (p0 @ phi0) * phi0
        unpack, cons, jac = ln._line_constraints(D, S, phi0, p0)
        _assert_jacobian(cons, jac, 0.2 * rng.normal(size=5 + 2 * int((~S).sum())))


@pytest.mark.parametrize("k", [3, 7, 28, 33])
def test_full_problem_rows_written_out(k):
    """The rows of _smooth_cones against the cone and disc forms written out contact by contact."""
    D = _data(k)
    rng = np.random.default_rng(400 + k)
    phi0 = rng.normal(size=3)
    phi0 /= np.linalg.norm(phi0)
    B = st.tangent_basis(phi0[None])[0]
    cons, _ = st._smooth_cones(D, phi0, B)
    z = 0.3 * rng.normal(size=6 + 2 * D.m)
    eps, phi, t, x = z[0:3], phi0 + B @ z[3:5], z[5], z[6:].reshape(D.m, 2)
    zeta, disc, lin = [], [], []
    for i in range(D.m):
        r = D.R0[i] + x[i, 0] * D.o[i] + x[i, 1] * D.t[i]
        delta = eps + np.cross(phi, r)
        dn, do, dt, ds = delta @ D.n[i], delta @ D.o[i], delta @ D.t[i], D.n[i] @ phi
        zeta.append(dn - np.sqrt(D.mu[i] ** 2 * (do**2 + dt**2) + (D.soc_mu_s[i] * ds) ** 2))
        disc.append(t * t - x[i] @ x[i])
        if D.spin_lin[i]:
            lin.append((dn - D.lin_mu_s[i] * ds, dn + D.lin_mu_s[i] * ds))
    ref = np.concatenate([zeta, disc, [a for a, _ in lin], [b for _, b in lin]])
    assert np.allclose(cons(z), ref, rtol=0, atol=1e-13)


def test_converged_on_a_kkt_point():
    """min z0 s.t. z0 >= z1^2 and z0 >= -z1: the minimum 0 at z = 0 (both rows active: multipliers (1, 0) and
    any split with stationarity); an end point away from it is not converged, whatever SLSQP says."""
    from types import SimpleNamespace

    cons = lambda z: np.array([z[0] - z[1] ** 2, z[0] + z[1]])  # noqa: E731
    jac = lambda z: np.array([[1.0, -2 * z[1]], [1.0, 1.0]])  # noqa: E731
    grad = np.array([1.0, 0.0])
    at_min = SimpleNamespace(success=False, status=8, x=np.array([0.0, 0.0]), multipliers=np.array([1.0, 0.0]))
    assert st._slsqp_converged(at_min, cons, jac, grad)
    off = SimpleNamespace(success=False, status=8, x=np.array([0.25, 0.5]), multipliers=np.array([1.0, 0.0]))
    assert not st._slsqp_converged(off, cons, jac, grad)
    infeasible = SimpleNamespace(success=False, status=8, x=np.array([-1e-9, 0.0]), multipliers=np.array([1.0, 0.0]))
    assert not st._slsqp_converged(infeasible, cons, jac, grad)
    limit = SimpleNamespace(success=False, status=9, x=np.array([0.0, 0.0]), multipliers=np.array([1.0, 0.0]))
    assert not st._slsqp_converged(limit, cons, jac, grad)
    assert st._slsqp_converged(SimpleNamespace(success=True, status=0), cons, jac, grad)
