"""Contact models (paper 003 eqs. 6-9, 36-39) and grasp matrices (eqs. 3-5, 12-14)."""

import numpy as np
import pytest

from graspkit.contacts import ContactModel, in_dual_cone, in_force_cone, make_contact, tangent_frame, zeta
from graspkit.errors import SpecError
from graspkit.grasp import Grasp

RNG_SEED = 20261214


def boundary_forces(model, mu, mu_s, n=4000, seed=0):
    """Feasible contact forces with f_n = 1 on the boundary of the friction set (eqs. 17-19)."""
    rng = np.random.default_rng(seed)
    if model == "hard":
        a = rng.uniform(0, 2 * np.pi, n)
        return np.column_stack([np.ones(n), mu * np.cos(a), mu * np.sin(a)])
    a = rng.uniform(0, 2 * np.pi, n)
    if model == "soft_elliptic":
        v = rng.normal(size=(n, 3))
        v /= np.linalg.norm(v, axis=1, keepdims=True)
        return np.column_stack([np.ones(n), mu * v[:, 0], mu * v[:, 1], mu_s * v[:, 2]])
    # soft linear: ||f_t||/mu + |f_s|/mu_s = 1
    lam = rng.uniform(0, 1, n)
    sgn = rng.choice([-1, 1], n)
    return np.column_stack([np.ones(n), mu * lam * np.cos(a), mu * lam * np.sin(a), sgn * mu_s * (1 - lam)])


@pytest.mark.parametrize("model", ["hard", "soft_linear", "soft_elliptic"])
def test_zeta_is_the_least_work_of_a_unit_normal_force(model):
    # zeta_i(d) = min { f^T d : f feasible, f_n = 1 } (the dual-cone margin, eq. 23 with eqs. 36-39).
    # Dense sampling of the friction set's boundary gives an upper bound that converges to zeta.
    mu, mu_s = 0.3, 0.7
    rng = np.random.default_rng(RNG_SEED)
    q = 3 if model == "hard" else 4
    d = rng.normal(size=(200, q))
    F = boundary_forces(model, mu, mu_s, n=200000)
    sampled = (d @ F.T).min(axis=1)
    exact = zeta(model, d, mu, mu_s)
    assert np.all(sampled >= exact - 1e-12)
    assert np.max(sampled - exact) < 2e-3 * np.max(np.abs(d))


def test_zeta_formulas_at_hand_values():
    # Algorithm 1, step 2, and eq. (38) for SFCl
    d = np.array([1.0, 0.3, 0.4, 0.5])
    assert zeta("frictionless", d[:1]) == pytest.approx(1.0)
    assert zeta("hard", d[:3], mu=0.2) == pytest.approx(1.0 - 0.2 * 0.5)
    assert zeta("soft_elliptic", d, mu=0.2, mu_spin=0.4) == pytest.approx(1.0 - np.hypot(0.2 * 0.5, 0.4 * 0.5))
    assert zeta("soft_linear", d, mu=0.2, mu_spin=0.4) == pytest.approx(1.0 - max(0.1, 0.2))
    assert zeta("hard", [1.0, -0.5], mu=0.5) == pytest.approx(0.75)  # planar


@pytest.mark.parametrize("model", ["hard", "soft_linear", "soft_elliptic"])
def test_dual_cone_membership_matches_definition(model):
    # d in {d_i} iff f^T d >= 0 for all feasible f (eq. 23); compare with eqs. (37)-(39).
    mu, mu_s = 0.5, 0.2
    rng = np.random.default_rng(RNG_SEED + 1)
    q = 3 if model == "hard" else 4
    d = rng.normal(size=(3000, q))
    d[:, 0] = np.abs(d[:, 0]) * 2
    F = boundary_forces(model, mu, mu_s, n=20000, seed=3)
    by_definition = (d @ F.T).min(axis=1) >= 0
    formula = in_dual_cone(model, d, mu, mu_s)
    z = zeta(model, d, mu, mu_s)
    clear = np.abs(z) > 1e-2  # away from the cone boundary, where sampling is exact enough
    assert np.array_equal(by_definition[clear], formula[clear])
    assert clear.sum() > 2500


def test_force_cones_eqs_6_to_9():
    assert in_force_cone("frictionless", [0.0])
    assert not in_force_cone("frictionless", [-1e-3])
    assert in_force_cone("hard", [1.0, 0.3, 0.4], mu=0.5)
    assert not in_force_cone("hard", [1.0, 0.3, 0.41], mu=0.5)
    assert in_force_cone("soft_linear", [1.0, 0.3, 0.4, 0.1], mu=1.0, mu_spin=0.2)  # 0.5 + 0.5 <= 1
    assert not in_force_cone("soft_linear", [1.0, 0.3, 0.4, 0.11], mu=1.0, mu_spin=0.2)
    assert in_force_cone("soft_elliptic", [1.0, 0.6, 0.0, 0.16], mu=1.0, mu_spin=0.2)  # .36 + .64 = 1
    assert not in_force_cone("soft_elliptic", [1.0, 0.6, 0.0, 0.17], mu=1.0, mu_spin=0.2)


@pytest.mark.parametrize("normal", [[0, 0, 1], [1, 0, 0], [0.3, -0.4, 0.866], [-1, 1e-9, 0]])
def test_tangent_frame_is_right_handed(normal):
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    F = tangent_frame(n)
    assert np.allclose(F.T @ F, np.eye(3), atol=1e-14)
    assert np.allclose(F[:, 0], n)
    assert np.allclose(np.cross(F[:, 1], F[:, 2]), F[:, 0])  # n = o x t


def test_grasp_matrix_transpose_gives_functional_movements():
    # d = G^T u (eq. 14) with delta_i = eps + phi x r_i (eq. 12) and d_in = n.delta, ..., d_is = n.phi (eq. 13)
    rng = np.random.default_rng(RNG_SEED + 2)
    pos = rng.normal(size=(4, 3))
    nrm = rng.normal(size=(4, 3))
    g = Grasp.from_arrays(pos, nrm, ["frictionless", "hard", "soft_linear", "soft_elliptic"], mu=0.4, mu_spin=0.1)
    G = g.grasp_matrix()
    assert G.shape == (6, 1 + 3 + 4 + 4)
    u = rng.normal(size=6)
    eps, phi = u[:3], u[3:]
    d = G.T @ u
    k = 0
    for c in g.contacts:
        n, o, t = c.frame().T
        delta = eps + np.cross(phi, c.position)
        expect = [n @ delta, o @ delta, t @ delta, n @ phi][: c.q]
        assert np.allclose(d[k : k + c.q], expect, atol=1e-12)
        k += c.q


def test_planar_grasp_matrix():
    g = Grasp.from_arrays([[2.0, 1.0]], [[0.0, -1.0]], "hard", mu=0.3)
    G = g.grasp_matrix()
    # n = (0, -1), t = (1, 0); torque r x f = x fy - y fx
    assert np.allclose(G, [[0, 1], [-1, 0], [-2, -1]])


def test_kappa_divides_every_coefficient():
    c = make_contact([0, 0, 0], [0, 0, 2], "soft_elliptic", mu=0.6, mu_spin=0.3)
    r = c.reduced(3.0)
    assert (r.mu, r.mu_spin) == pytest.approx((0.2, 0.1))
    assert np.allclose(c.normal, [0, 0, 1])  # non-unit normal normalised


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(position=[0, 0, 0], normal=[0, 0, 0], model="hard", mu=0.5), r"contact\.normal: must be a non-zero vector"),
        (dict(position=[0, 0, np.nan], normal=[0, 0, 1], model="hard", mu=0.5), r"contact\.position: must be finite"),
        (dict(position=[0, 0, 0], normal=[0, 0, 1], model="hard", mu=-0.1), r"contact\.mu: must be > 0, got -0\.1"),
        (dict(position=[0, 0, 0], normal=[0, 0, 1], model="hard", mu=0.0), r"contact\.mu: must be > 0, got 0\.0"),
        (dict(position=[0, 0, 0], normal=[0, 0, 1], model="hard"), r"contact\.mu: required"),
        (dict(position=[0, 0, 0], normal=[0, 0, 1], model="soft_linear", mu=0.5), r"contact\.mu_spin: required"),
        (dict(position=[0, 0, 0], normal=[0, 0, 1], model="sticky", mu=0.5), r"contact\.model: must be one of"),
        (dict(position=[0, 0, 0], normal=[0, 1], model="hard", mu=0.5), r"contact\.normal: must have 3 components"),
        (dict(position=[0, 0], normal=[0, 1], model="soft_elliptic", mu=0.5, mu_spin=1), r"no planar version"),
        (dict(position=[0, 0, 0], normal=[0, 0, 1], model="frictionless", mu=0.5), r"contact\.mu: a frictionless"),
    ],
)
def test_make_contact_rejects_bad_input(kwargs, message):
    with pytest.raises(SpecError, match=message):
        make_contact(**kwargs)


def test_coincident_contacts_rejected():
    with pytest.raises(SpecError, match=r"contacts\[1\]\.position: coincides with contacts\[0\]"):
        Grasp.from_arrays([[0, 0, 0], [0, 0, 0]], [[0, 0, 1], [0, 0, -1]], "hard", mu=0.5)


def test_mixed_dimensions_rejected():
    with pytest.raises(SpecError, match="planar or all spatial"):
        Grasp([make_contact([0, 0], [0, 1], "hard", 0.5), make_contact([0, 0, 1], [0, 0, 1], "hard", 0.5)])


def test_model_enum_roundtrip():
    assert [m.value for m in ContactModel] == ["frictionless", "hard", "soft_linear", "soft_elliptic"]
    assert ContactModel("hard").force_dim(2) == 2 and ContactModel("soft_linear").force_dim(3) == 4


def test_cross3_and_the_wrench_basis_are_numpys_cross_bit_for_bit():
    # contacts._cross3 replaces np.cross in tangent_frame and wrench_basis for speed: the same values,
    # signed zeros included (integer-valued inputs give exact zeros of either sign)
    from graspkit.contacts import Contact, ContactModel, _cross3

    rng = np.random.default_rng(3)
    for _ in range(2000):
        a = rng.integers(-2, 3, size=3) * rng.choice([1.0, -1.0, 0.5])
        b = rng.normal(size=3) * 10.0 ** rng.integers(-6, 6)
        for x, y in ((a, b), (b, a), (a, np.round(b))):
            got, ref = _cross3(x, y), np.cross(x, y)
            assert np.array_equal(got, ref) and np.array_equal(np.signbit(got), np.signbit(ref))
    models = list(ContactModel)
    for _ in range(300):
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        c = Contact(rng.normal(size=3) * 30, n, models[int(rng.integers(len(models)))], 0.3, 0.1)
        frame = c.frame()
        forces = frame[:, : min(c.q, 3)]
        ref = np.vstack([forces, np.cross(c.position, forces.T).T])
        if c.q == 4:
            ref = np.column_stack([ref, np.r_[0.0, 0.0, 0.0, c.normal]])
        assert np.array_equal(c.wrench_basis(), ref)
