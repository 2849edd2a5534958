"""The cheaper forms of the planar SQP's (graspkit._alg1_planar.sqp) linear algebra and inner loops equal
their reference forms bit for bit (and in the sign of every zero): the LAPACK drivers called directly
against numpy.linalg's wrappers, the norms against numpy.linalg.norm, the simplex QP's support systems
formed in buffers against forming them anew at every step, and each rewritten function against a copy of its
former form kept here (no timing here; bench/bench_alg1_planar_warm.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import graspkit._alg1_planar as fa
from graspkit import robustness
from graspkit.spec import load_grasp_file
from graspkit.testing import seeded_planar_face_grasp

WEDGE = Path(__file__).resolve().parents[1] / "examples" / "wedge.yaml"


def _same(x, y):
    x, y = np.asarray(x), np.asarray(y)
    return x.shape == y.shape and x.dtype == y.dtype and np.array_equal(x, y, equal_nan=True) and \
        np.array_equal(np.signbit(x), np.signbit(y))


def _spd(rng, n, d):
    A = rng.standard_normal((n, d, d))
    return A @ np.swapaxes(A, 1, 2) + 1e-3 * np.eye(d)


# ----------------------------------------------------------------------------- reference forms


def _solve_ref(M, R, split=None):
    try:
        return np.linalg.solve(M, R)
    except np.linalg.LinAlgError:
        if split is None or not 0 < split < len(M):
            return np.linalg.pinv(M) @ R
        return np.concatenate([_solve_ref(M[:split], R[:split]), _solve_ref(M[split:], R[split:])])


def _support_kkt_ref(ng, Kb, W, split=None):
    N, k = ng.shape
    We = np.ones((N, k + 1))
    Wk = We[:, :k]
    Wk[...] = W
    M = Kb * (We[:, :, None] * We[:, None, :])
    M.reshape(N, -1)[:, :(k + 1) * k:k + 2] += 1.0 - Wk
    rhs = np.ones((N, k + 1, 1))
    np.multiply(ng, Wk, out=rhs[:, :k, 0])
    sol = _solve_ref(M, rhs, split)[..., 0]
    return sol[:, :k], sol[:, k]


class _EverySupport:
    """The former simplex QP's support systems: formed anew at every step."""

    def __init__(self, ng, Kb, split):
        self.ng, self.Kb, self.split = ng, Kb, split

    def __call__(self, W):
        return _support_kkt_ref(self.ng, self.Kb, W, self.split)


# ----------------------------------------------------------------------------- LAPACK drivers, norms


def test_lapack_drivers_equal_the_numpy_wrappers():
    rng = np.random.default_rng(1)
    for n, d, r in ((9, 8, 1), (1, 5, 7), (4, 3, 2), (7, 5, 5)):
        M = rng.standard_normal((n, d, d))
        R = rng.standard_normal((n, d, r))
        assert _same(fa._solve(M, R), np.linalg.solve(M, R))
        Rt = np.swapaxes(rng.standard_normal((n, r, d)), 1, 2)  # a strided right-hand side, as in sqp
        assert _same(fa._solve(M, Rt, 2), np.linalg.solve(M, Rt))
        S = _spd(rng, n, d)
        w, v = fa._eigh(S)
        w0, v0 = np.linalg.eigh(S)
        assert _same(w, w0) and _same(v, v0)
        assert _same(fa._eigvalsh(S), np.linalg.eigvalsh(S))


def test_singular_systems_fall_back_as_before():
    rng = np.random.default_rng(2)
    M = rng.standard_normal((6, 4, 4))
    M[4, 1] = M[4, 0]  # exactly singular
    R = rng.standard_normal((6, 4, 2))
    for split in (None, 3, 5, 0):
        assert _same(fa._solve(M, R, split), _solve_ref(M, R, split))
    with pytest.raises(np.linalg.LinAlgError):
        fa._lapack("solve", M, R)


def test_norms_equal_numpy_norm():
    rng = np.random.default_rng(3)
    for shape, axis in (((9, 6), 1), ((5, 1, 6), 2), ((3, 7, 6), 2), ((1, 5), 1)):
        V = rng.standard_normal(shape)
        V.flat[0] = -0.0
        assert _same(fa._norms(V, axis=axis), np.linalg.norm(V, axis=axis))
        assert _same(fa._norms(V, axis=axis, keepdims=True), np.linalg.norm(V, axis=axis, keepdims=True))
    U = rng.standard_normal((8, 6))
    assert _same(fa._norms(U[:, None] - U[None], axis=2), np.linalg.norm(U[:, None] - U[None], axis=2))


# ----------------------------------------------------------------------------- the simplex QP


def _qp_cases(rng, count=300):
    for c in range(count):
        n, k = int(rng.integers(1, 12)), int(rng.integers(1, 9))
        A = rng.standard_normal((n, k, int(rng.integers(1, 6))))
        K = A @ np.swapaxes(A, 1, 2)
        if c % 5 == 0:  # repeated gradients: rank-deficient K
            K[:, :, 0] = K[:, :, -1]
            K[:, 0, :] = K[:, -1, :]
        g = rng.standard_normal((n, k)) * (10.0 ** rng.integers(-3, 3))
        if c % 7 == 0:
            g[:, 0] = g[:, -1]
        guess = rng.random((n, k)) < 0.3
        yield g, 0.5 * (K + np.swapaxes(K, 1, 2)), guess, int(rng.integers(0, n + 1))


def test_simplex_qp_equals_forming_the_systems_anew(monkeypatch):
    rng = np.random.default_rng(4)
    cases = list(_qp_cases(rng))
    new = [fa._simplex_qp(g, K, guess, split=split) for g, K, guess, split in cases]
    monkeypatch.setattr(fa, "_SupportSystems", _EverySupport)
    for (g, K, guess, split), (lam, tau) in zip(cases, new):
        lam0, tau0 = fa._simplex_qp(g, K, guess, split=split)
        assert _same(lam, lam0) and _same(tau, tau0)


def test_support_systems_with_a_singular_support():
    rng = np.random.default_rng(5)
    N, k = 5, 4
    Kb = np.zeros((N, k + 1, k + 1))
    Kb[:, :k, :k] = 1.0  # rank one: a support of two or more is singular
    Kb[:, :k, k], Kb[:, k, :k] = -1.0, 1.0
    ng = rng.standard_normal((N, k))
    for split in (None, 2):
        S = fa._SupportSystems(ng, Kb, split)
        W = np.zeros((N, k), dtype=bool)
        W[:, 0] = True
        for step in range(4):
            if step:
                W[step, step] = True  # row `step` becomes singular
            lam, tau = S(W)
            lam0, tau0 = _support_kkt_ref(ng, Kb, W, split)
            assert _same(lam, lam0) and _same(tau, tau0)


# ----------------------------------------------------------------------------- the SQP end to end


@pytest.fixture(scope="module")
def problems():
    out = []
    for k, g in [(None, load_grasp_file(str(WEDGE)))] + [(k, seeded_planar_face_grasp(k)) for k in range(12)]:
        try:
            grasp, regs = robustness._resolve(g, None)
            P = robustness._problem(grasp, regs, 1.0)
        except Exception:  # noqa: BLE001 (a grasp the resolver rejects: not a case)
            continue
        if not P.curved:
            out.append(P)
    return out


def test_sqp_equals_the_former_support_systems(problems, monkeypatch):
    rng = np.random.default_rng(6)
    runs = []
    for P in problems:
        D = robustness._face_data(P)
        U0 = rng.standard_normal((9, 6))
        for rho in (0.5, 2.5):
            runs.append((D, U0, rho, P.scale, fa.sqp(D, U0, rho, P.scale, meet=0.1, spare_from=6, merge=0.1)))
    monkeypatch.setattr(fa, "_SupportSystems", _EverySupport)
    for D, U0, rho, scale, r in runs:
        r0 = fa.sqp(D, U0, rho, scale, meet=0.1, spare_from=6, merge=0.1)
        for f in ("u", "value", "g", "x", "converged", "iterations", "abandoned", "stalled"):
            assert _same(getattr(r, f), getattr(r0, f)), f
