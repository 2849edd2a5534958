"""The cheaper forms of the planar SQP's (graspkit._alg1_planar.sqp) linear algebra and inner loops equal
their reference forms bit for bit (and in the sign of every zero): the LAPACK drivers called directly
against numpy.linalg's wrappers, the norms against numpy.linalg.norm, the simplex QP's support systems
formed in buffers against forming them anew at every step, and the inner maxima, their derivatives, the
simplex QP, the model Hessian and the SQP itself against the frozen copy of the module before these forms
(tests/_alg1_planar_reference.py), on random inputs and on the wedge and seeded grasps, and zeta_star on
planar faces with both frozen modules (that and tests/_alg1_joint_reference.py) in place of the current
ones (no timing here; bench/bench_alg1_planar_warm.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import importlib.util
import sys

import graspkit._alg1_planar as fa
from graspkit import robustness
from graspkit.spec import load_grasp_file
from graspkit.testing import seeded_planar_face_grasp

WEDGE = Path(__file__).resolve().parents[1] / "examples" / "wedge.yaml"


def _frozen(name):
    spec = importlib.util.spec_from_file_location(name, Path(__file__).with_name(name + ".py"))
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod  # (dataclasses look their module up)
    spec.loader.exec_module(mod)
    return mod


ref = _frozen("_alg1_planar_reference")
ref_joint = _frozen("_alg1_joint_reference")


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


def test_lapack_drivers_through_np_errstate_too(monkeypatch):
    """Without numpy's private error-state variable, the drivers run under ``np.errstate``: the same."""
    rng = np.random.default_rng(9)
    M = rng.standard_normal((5, 4, 4))
    R = rng.standard_normal((5, 4, 3))
    S = _spd(rng, 5, 4)
    fast = (fa._solve(M, R), fa._eigh(S), fa._eigvalsh(S))
    monkeypatch.setattr(fa, "_ERRSTATE", None)
    assert _same(fa._solve(M, R), fast[0]) and _same(fa._eigvalsh(S), fast[2])
    assert all(_same(a, b) for a, b in zip(fa._eigh(S), fast[1]))
    M[2, 3] = 0.0  # singular
    with pytest.raises(np.linalg.LinAlgError):
        fa._lapack("solve", M, R)
    assert np.geterr()["invalid"] == "warn"  # the error state restored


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


# ----------------------------------------------------------------------------- against the frozen module


@pytest.fixture(scope="module")
def problems():
    out = []
    for k, g in [(None, load_grasp_file(str(WEDGE)))] + [(k, seeded_planar_face_grasp(k)) for k in range(16)]:
        try:
            grasp, regs = robustness._resolve(g, None)
            P = robustness._problem(grasp, regs, 1.0)
        except Exception:  # noqa: BLE001 (a grasp the resolver rejects: not a case)
            continue
        if not P.curved:
            out.append(P)
    codes = np.concatenate([robustness._face_data(P).code for P in out])
    assert {0, 1, 2, 3} <= set(codes.tolist())  # every contact model met
    return out


def _motions(rng, n):
    U = rng.standard_normal((n, 6))
    return U / np.linalg.norm(U, axis=1, keepdims=True)


def test_margins_and_derivatives_equal_the_frozen_forms(problems):
    rng = np.random.default_rng(7)
    for P in problems:
        D = robustness._face_data(P)
        for rho in (0.0, 0.3, 1.5, 4.0):
            for n, split, grid, iters in ((9, 6, 48, 16), (64, None, 16, 3), (3, 2, 48, 16), (1, 0, 48, 16)):
                U = _motions(rng, n)
                G, X = fa.margins(D, U, rho, grid, iters, split=split)
                G0, X0 = ref.margins(D, U, rho, grid, iters, split=split)
                assert _same(G, G0) and _same(X, X0)
                for a, b in zip(fa.margin_derivatives(D, U, X, rho, split=split),
                                ref.margin_derivatives(D, U, X0, rho, split=split)):
                    assert _same(a, b)
                Xr = X * rng.random(X.shape[:-1] + (1,))  # points inside the disc too
                for a, b in zip(fa.margin_derivatives(D, U, Xr, rho, split=split),
                                ref.margin_derivatives(D, U, Xr, rho, split=split)):
                    assert _same(a, b)
            assert _same(fa.margin_upper_bounds(D, U, rho), ref.margin_upper_bounds(D, U, rho))


def test_simplex_qp_and_model_hessian_equal_the_frozen_forms():
    rng = np.random.default_rng(8)
    for g, K, guess, split in _qp_cases(rng):
        for a, b in zip(fa._simplex_qp(g, K, guess, split=split), ref._simplex_qp(g, K, guess, split=split)):
            assert _same(a, b)
    for c in range(200):
        n, k = int(rng.integers(1, 10)), int(rng.integers(1, 9))
        Wi = rng.standard_normal((n, k, 5, 5))
        p = rng.standard_normal((n, k, 5))
        if c % 4 == 0:
            p[:, 1:] = p[:, :1]  # one active gradient: an empty span
        w = rng.random((n, k)) * (rng.random((n, k)) < 0.6)
        assert _same(fa._model_hessian(Wi, p, w, w > 1e-9, 10.0), ref._model_hessian(Wi, p, w, w > 1e-9, 10.0))
        U = _motions(rng, n)
        Q, Q0 = fa._tangent_bases(U), ref._tangent_bases(U)
        assert _same(Q, Q0) and Q.strides == Q0.strides  # (the layout: einsum sums by the strides)


def test_sqp_equals_the_frozen_sqp(problems):
    rng = np.random.default_rng(6)
    for P in problems:
        D = robustness._face_data(P)
        U0 = rng.standard_normal((9, 6))
        for rho in (0.5, 2.5):
            r = fa.sqp(D, U0, rho, P.scale, meet=0.1, spare_from=6, merge=0.1)
            r0 = ref.sqp(D, U0, rho, P.scale, meet=0.1, spare_from=6, merge=0.1)
            for f in ("u", "value", "g", "x", "converged", "iterations", "abandoned", "stalled"):
                assert _same(getattr(r, f), getattr(r0, f)), f


def test_zeta_star_equals_the_frozen_modules(monkeypatch):
    """Algorithm 1 on planar faces end to end (screen, SQP with spares, joint solves where the SQP does not
    converge), cold: the same value and method with the frozen modules (without the auditions of the
    look-ahead spares, which the frozen SQP does not have)."""
    monkeypatch.setattr(robustness, "_LOOKAHEAD_SPARES", 0)
    cases = [(load_grasp_file(str(WEDGE)), 4.0), (load_grasp_file(str(WEDGE)), 0.5)]
    cases += [(seeded_planar_face_grasp(k), rho) for k, rho in ((0, 1.5), (1, 0.5), (9, 2.5), (36, 0.5))]
    new = []
    for g, rho in cases:
        robustness._SEED_CACHE.clear()
        r = robustness.zeta_star(g, rho)
        new.append((r.zeta_star, r.method))
    monkeypatch.setattr(robustness, "_faces", ref)
    monkeypatch.setattr(robustness, "_alg1_joint", ref_joint)
    for (g, rho), (z, method) in zip(cases, new):
        robustness._SEED_CACHE.clear()
        r0 = robustness.zeta_star(g, rho)
        assert repr(z) == repr(r0.zeta_star) and method == r0.method, (rho, z, r0.zeta_star)
    assert any("joint" in m for _, m in new)  # the joint solver ran
    robustness._SEED_CACHE.clear()


def test_vector_norm_and_cached_forms_of_the_joint_solver():
    """The joint solver's unit step ``u / sqrt(u.u)``: numpy.linalg.norm's formula for a vector; its cached
    identities and block indices: those it formed in every call."""
    import graspkit._alg1_joint as jn

    rng = np.random.default_rng(10)
    for n in (6, 9, 17):
        x = rng.standard_normal(n)
        assert _same(np.sqrt(x.dot(x)), np.linalg.norm(x))
    for m in (1, 3, 7):
        blk = 6 + 2 * np.arange(m)[:, None, None]
        rb, cb = jn._blocks(m)
        assert _same(rb, blk + jn._I2R) and _same(cb, blk + jn._I2C)
        assert _same(fa._eye(m), np.eye(m))
