"""The cheaper forms of the structural search's per-batch and per-step quantities equal their reference forms
bit for bit (and in the sign of every zero): the Hessian blocks of :func:`_hess_blocks` against the split of the
full (N, m, 6, 6) Hessians of :meth:`_Fixed.hessians`, the data of :class:`_Fixed` against its dot products over
a last axis, the contact-major contact sums, the 4-row cone generators against their cross-product form, the
parts of a stacked pair of points against one point, and the searches with the column-wise blocks, the reused
step parts and the line-search chunks switched off (no timing here; bench/bench_structural_search.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import graspkit._rho_s_structural as st
from graspkit import robustness
from graspkit.spec import load_grasp_file
from graspkit.testing import seeded_planar_face_grasp

WEDGE = Path(__file__).resolve().parents[1] / "examples" / "wedge.yaml"


def _data(g, kappa=1.0):
    grasp, regs = robustness._resolve(g, None)
    P = robustness._problem(grasp, regs, kappa)
    return st.structural_data(P.r0, P.n, P.o, P.t, P.code, P.mu, P.mu_s), P


def _same(x, y):
    x, y = np.asarray(x), np.asarray(y)
    return x.shape == y.shape and np.array_equal(x, y) and np.array_equal(np.signbit(x), np.signbit(y))


@pytest.fixture(scope="module")
def datas():
    out = [_data(load_grasp_file(str(WEDGE)))[0]]
    for k in range(30):
        try:
            out.append(_data(seeded_planar_face_grasp(k), 1.0 + k % 2)[0])
        except Exception:  # noqa: BLE001 (a grasp the resolver rejects: not a case)
            continue
    assert any(D.spin_lin.any() for D in out) and any(not D.spin_lin.any() for D in out)
    return out


def _directions(rng, n):
    phi = rng.standard_normal((n, 3))
    return phi / np.linalg.norm(phi, axis=1, keepdims=True)


def _split(H):
    N, m = H.shape[:2]
    return (np.ascontiguousarray(H[..., :4, :4]).reshape(N, m, 16), H[..., :4, 4].copy(), H[..., :4, 5].copy(),
            np.stack([H[..., 4, 4], H[..., 4, 5], H[..., 5, 5]], axis=-1))


def test_hessian_blocks_equal_the_split_full_hessians(datas):
    rng = np.random.default_rng(0)
    for D in datas:
        F = st._Fixed(D, _directions(rng, 23))
        for gamma in (1.0, 0.0, None):  # phase 1, warm phase 2, mixed
            F.gamma[:] = rng.integers(0, 2, len(F.gamma)) if gamma is None else gamma
            Hs, GaGa = F.hessians(D)
            ref = _split(Hs) + (_split(GaGa) if D.spin_lin.any() else (None,) * 4)
            for h, r in zip(st._hess_blocks(F, D), ref):
                assert (h is None) == (r is None)
                assert h is None or (_same(h, r) and h.flags.c_contiguous)


def test_fixed_data_equal_dot_products_over_a_last_axis(datas):
    rng = np.random.default_rng(1)
    for D in datas:
        phi = _directions(rng, 17)
        F = st._Fixed(D, phi)
        pr = st._cross(phi[:, None, :], D.R0[None])
        assert _same(F.a0, (pr * D.n[None]).sum(-1))
        assert _same(F.y00, D.mu[None] * (pr * D.o[None]).sum(-1))
        assert _same(F.y01, D.mu[None] * (pr * D.t[None]).sum(-1))


def test_contact_major_sums_equal_middle_axis_sums():
    rng = np.random.default_rng(2)
    for m in list(range(1, 21)) + [33]:
        for N in (1, 9, 80):
            q = rng.standard_normal((N, m, 6)) * np.exp(20 * rng.standard_normal((N, m, 6)))
            q[rng.random(q.shape) < 0.1] = -0.0
            assert _same(st._contact_sum(q[..., :4]), q[..., :4].sum(1)), (m, N)


def _generators_reference(N, tol=1e-10):
    """The 4-row generators by (u * (v x w)).sum(-1) minors and gathered row scales (the former form)."""
    J = len(N)
    out = [st._cone_generators_k(N, k, tol) for k in (2, 3)]
    subs = st._subsets(J, 4)
    a, b, c, d = (N[subs[:, k]] for k in range(4))

    def det3(u, v, w):
        return (u * st._cross(v, w)).sum(-1)

    minors = np.stack([det3(b, c, d), -det3(a, c, d), det3(a, b, d), -det3(a, b, c)], axis=1)
    total = minors.sum(1)
    scale = np.prod(np.sqrt(1.0 + (N[subs] ** 2).sum(-1)), axis=1)
    ok = np.abs(total) > 1e-9 * scale
    y = minors[ok] / total[ok, None]
    good = y.min(1) > tol
    full = np.zeros((int(good.sum()), J))
    np.put_along_axis(full, subs[ok][good], y[good], axis=1)
    out.append(full)
    return np.vstack(out)


def test_cone_generators_equal_the_cross_product_form(datas):
    rng = np.random.default_rng(3)
    for D in datas:
        if D.frays is not None:
            N = D.n[D.frow] - D.mu[D.frow, None] * (D.fxi[:, 0:1] * D.o[D.frow] + D.fxi[:, 1:2] * D.t[D.frow])
            assert _same(st._cone_generators(N), _generators_reference(N))
    for J in range(4, 15):
        N = rng.standard_normal((J, 3))
        assert _same(st._cone_generators(N), _generators_reference(N))


def test_stacked_parts_equal_one_point(datas):
    rng = np.random.default_rng(4)
    for D in datas[:12]:
        for N in (1, 4):
            bt = st._Batch(D, _directions(rng, N), joint=True)
            bt.shift = rng.random(N) * 1e-9
            g, x = rng.standard_normal((N, 6)), rng.standard_normal((N, D.m, 2))
            dg, dx = 1e-3 * rng.standard_normal((N, 6)), 1e-3 * rng.standard_normal((N, D.m, 2))
            both = bt._parts(np.array([g + dg, g - dg]), np.array([x + dx, x - dx]))
            one = bt._parts(g + 1.0 * dg, x + 1.0 * dx)
            for p, q in zip(both, one):
                assert _same(p[0], q)


def _result(r):
    return (r.value, r.phi.tolist(), r.eps.tolist(), r.x.tolist(), r.gap, [c[1] for c in r.candidates],
            r.newton_iterations, r.solves)


@pytest.mark.parametrize("k", [None, 7, 17])
def test_search_same_with_the_shortcuts_off(k, monkeypatch):
    """Column-wise blocks from 1 or from no batch size on, the step parts recomputed at every step, and the
    fixed solve's line search 4 + 4 trials per call: the same search bit for bit."""
    g = load_grasp_file(str(WEDGE)) if k is None else seeded_planar_face_grasp(k)
    D, P = _data(g)
    cap = 1.05 * robustness.rho_upper(P.regions) / D.L
    ref = _result(st.search(D, cap, samples=300))
    for wide in (1, 10**9):
        monkeypatch.setattr(st, "WIDE_BATCH", wide)
        assert _result(st.search(D, cap, samples=300)) == ref
    monkeypatch.undo()
    orig_step, orig_bt = st._Batch.step, st._backtrack_trials

    def step(self, *a, **kw):
        self.next_parts = None
        return orig_step(self, *a, **kw)

    def four(fun, dec, todo, first=4, chunk=4, **kw):
        return orig_bt(fun, dec, todo, **kw)

    monkeypatch.setattr(st._Batch, "step", step)
    monkeypatch.setattr(st, "_backtrack_trials", four)
    assert _result(st.search(D, cap, samples=300)) == ref
