"""Invariances of the force-closure test (graspkit.closure) that follow from its definition.

Force closure is a property of the object and its contacts, not of the coordinates: the verdict is
unchanged by any rigid motion of the whole grasp, by a change of the length unit, and by reordering
the contacts.  The magnitude zeta* = max_{|u|=1} min_i zeta_i(G_i^T u) is *not* frame-free: torques are
taken about the frame origin and u = [epsilon; phi] mixes a translation with a rotation, so

* a rotation R about the origin maps every consistent motion u to (R epsilon, R phi), of the same norm,
  and every G_i^T u is unchanged: zeta* is invariant (to 1e-8);
* a translation p of the grasp changes the torques (tau -> tau + p x f) and so the unit sphere of u
  that zeta* is maximised over: only the verdict (the sign) is invariant, zeta* is not;
* a change of length unit x -> s x (mu_spin -> s mu_spin) rescales the rotational part of u
  relative to the translational one: again only the verdict is invariant;
* a permutation of the contacts permutes the terms of min_i: zeta* is invariant (to 1e-9).

Also: zeta* is non-decreasing in the friction reduction rate kappa (each zeta_i decreases as mu, mu_s
grow, eqs. 36-39), force_closure(g, kappa) equals force_closure(g.reduced(kappa)), and zeta* does not
depend on the seed of the random starts.  The force-space reference margin s* of graspkit.testing is
invariant under all of rigid motions, scaling and permutations, which is checked alongside.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from graspkit.grasp import Grasp
from graspkit.testing import motion_margin, random_grasp, random_rotation, reference_force_closure

MARGIN_TOL = 1e-6  # reference |s*| at or below this: verdict not decidable, comparison skipped


def _closure():
    try:
        from graspkit import closure
    except ModuleNotFoundError as exc:
        if exc.name == "graspkit.closure":
            pytest.skip("graspkit.closure is not written yet")
        raise
    return closure


def fc(grasp, kappa=1.0, **kw):
    return _closure().force_closure(grasp, kappa, **kw)


@functools.lru_cache(maxsize=None)
def grasps() -> tuple[tuple[Grasp, float], ...]:
    """36 seeded grasps: spatial (all four models) and planar, 2 to 7 contacts, some with kappa > 1."""
    rng = np.random.default_rng(2024)
    out = []
    for i in range(36):
        dim = 2 if i % 3 == 0 else 3
        kappa = 1.0 if i % 4 else float(rng.uniform(1.0, 2.5))
        out.append((random_grasp(rng, dim=dim), kappa))
    return tuple(out)


def describe(grasp: Grasp, kappa: float) -> str:
    arr = lambda a: np.array2string(np.asarray(a), separator=", ", precision=17, floatmode="unique", max_line_width=200)
    return (
        f"kappa={kappa!r}\nGrasp.from_arrays({arr(grasp.positions)}, {arr(grasp.normals)}, "
        f"{[c.model.value for c in grasp.contacts]!r}, mu={[c.mu for c in grasp.contacts]!r}, "
        f"mu_spin={[c.mu_spin for c in grasp.contacts]!r})"
    )


def decisive(ref) -> bool:
    return not ref.marginal


def _check_same_verdict(g, g2, kappa, what):
    """Lead's verdict on g and on g2 agree (and match the reference) when the reference is decisive."""
    ref, ref2 = reference_force_closure(g, kappa, margin_tol=MARGIN_TOL), reference_force_closure(g2, kappa, margin_tol=MARGIN_TOL)
    # the reference margin s* is frame-free
    if np.isfinite(ref.margin):
        assert ref2.margin == pytest.approx(ref.margin, abs=1e-7), (what, describe(g, kappa))
    else:
        assert ref2.margin == -np.inf
    assert ref2.rank == ref.rank and ref2.force_closure == ref.force_closure
    r, r2 = fc(g, kappa), fc(g2, kappa)
    if not decisive(ref):
        return r, r2, False
    assert (r.force_closure, r.marginal) == (r2.force_closure, r2.marginal), (
        what, (r.force_closure, r.marginal, r.zeta_star), (r2.force_closure, r2.marginal, r2.zeta_star), describe(g, kappa))
    assert r.force_closure == ref.force_closure, (what, r.zeta_star, ref.to_dict(), describe(g, kappa))
    return r, r2, True


def test_rigid_motion_keeps_the_verdict_not_zeta_star():
    rng = np.random.default_rng(1)
    changed, compared = 0, 0
    for g, kappa in grasps():
        R = random_rotation(rng, g.dim)
        p = rng.uniform(-3.0, 3.0, g.dim)
        r, r2, ok = _check_same_verdict(g, g.moved(R, p), kappa, "rigid motion")
        compared += ok
        # zeta* depends on the frame origin (documented): it does change under translations
        if abs(r.zeta_star - r2.zeta_star) > 1e-3:
            changed += 1
    assert compared >= 30
    assert changed >= 10  # the magnitude is frame dependent, as the docs say


def test_rotation_about_the_origin_keeps_zeta_star():
    rng = np.random.default_rng(2)
    for g, kappa in grasps():
        R = random_rotation(rng, g.dim)
        g2 = g.moved(R, np.zeros(g.dim))
        r, r2, _ = _check_same_verdict(g, g2, kappa, "rotation")
        assert r2.zeta_star == pytest.approx(r.zeta_star, abs=1e-8), describe(g, kappa)
        assert r2.force_closure == r.force_closure and r2.marginal == r.marginal
        # the rotated optimal motion attains the same value on the rotated grasp
        u = np.asarray(r.motion)
        Ru = np.r_[R @ u[: g.dim], R @ u[g.dim :]] if g.dim == 3 else np.r_[R @ u[:2], u[2]]
        assert float(motion_margin(g2, Ru, kappa)) == pytest.approx(r.zeta_star, abs=1e-9)


def test_change_of_length_unit_keeps_the_verdict():
    rng = np.random.default_rng(3)
    compared = 0
    for g, kappa in grasps():
        s = float(10.0 ** rng.uniform(-2, 3))  # e.g. metres -> millimetres
        g2 = g.moved(np.eye(g.dim), np.zeros(g.dim), scale=s)
        for c, c2 in zip(g.contacts, g2.contacts):
            assert c2.mu == c.mu and c2.mu_spin == pytest.approx(s * c.mu_spin, rel=1e-15)
        _, _, ok = _check_same_verdict(g, g2, kappa, f"scale {s}")
        compared += ok
    assert compared >= 30


def test_permutation_keeps_zeta_star():
    rng = np.random.default_rng(4)
    for g, kappa in grasps():
        order = rng.permutation(len(g))
        g2 = g.permuted(order)
        r, r2, _ = _check_same_verdict(g, g2, kappa, f"permutation {order.tolist()}")
        assert r2.zeta_star == pytest.approx(r.zeta_star, abs=1e-9), (order.tolist(), describe(g, kappa))


def test_zeta_star_is_non_decreasing_in_kappa():
    kappas = [1.0, 1.25, 1.6, 2.0, 3.0, 5.0]
    rng = np.random.default_rng(5)
    for j in range(12):
        g = random_grasp(rng, dim=2 if j % 3 == 0 else 3, models=None if j % 2 else "hard")
        values, margins, verdicts = [], [], []
        for k in kappas:
            r = fc(g, k)
            r_red = fc(g.reduced(k))
            assert r_red.zeta_star == pytest.approx(r.zeta_star, abs=1e-9), (k, describe(g, 1.0))
            values.append(r.zeta_star)
            verdicts.append(r.force_closure)
            margins.append(reference_force_closure(g, k).margin)
        assert all(b >= a - 1e-9 for a, b in zip(values, values[1:])), (values, describe(g, 1.0))
        assert all(b <= a + 1e-9 for a, b in zip(margins, margins[1:])), margins  # s* shrinks too
        # force closure can only be lost as friction drops
        assert all(not (b and not a) for a, b in zip(verdicts, verdicts[1:])), verdicts


def test_zeta_star_does_not_depend_on_the_seed():
    # three force-closure grasps (where the non-convex search over the sphere actually runs, with
    # seeded random starts) and one that is not
    rng = np.random.default_rng(6)
    chosen, want_fc = [], [True, True, True, False]
    while len(chosen) < len(want_fc):
        g = random_grasp(rng, m=int(rng.integers(3, 6)), dim=3)
        if reference_force_closure(g).force_closure == want_fc[len(chosen)]:
            chosen.append(g)
    for g in chosen:
        values = [fc(g, seed=s).zeta_star for s in range(20)]
        assert np.ptp(values) <= 1e-8, (values, describe(g, 1.0))
        many = fc(g, seed=99, random_starts=8).zeta_star
        assert many == pytest.approx(values[0], abs=1e-8), (many, values[0], describe(g, 1.0))
