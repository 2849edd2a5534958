"""The joint Newton step of Algorithm 1 on curved regions (graspkit.robustness._newton_step, on
graspkit._curved_margins.kkt_newton) on Example 2 of paper 003 (the L-shaped pipe, rho = 3).

From motions near the optimum (its worst positions recomputed by the exact inner maximisation), one
Newton step must land on the optimum that the full Algorithm 1 returns (value 0.1403208023235903, the
figure asserted by tests/test_robustness_pipe.py against the paper's Table 2 and an independent
certification), settled (the fixed-contact problem at the new worst positions has its optimum there),
with the 1e-3 band of active contacts tried first: the 1e-6 band's model (fewer contacts) does not fit.
"""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from graspkit import _curved_margins as cm
from graspkit import robustness as rb
from graspkit.spec import load_grasp_file

PIPE = Path(__file__).resolve().parent.parent / "examples" / "pipe.yaml"
RHO = 3.0
Z3 = 0.1403208023235903


MIRROR = np.array([-1, 1, 1, 1, -1, -1])  # the pipe's symmetry x -> -x on u = [eps; phi] (eps polar, phi axial)


@pytest.fixture(scope="module")
def pipe():
    """The problem and zeta*(3), its motion taken as the image with eps_x < 0: the optimum and its mirror
    image have the same value, and which one Algorithm 1 returns is decided by rounding (the lanes
    ending on them agree to ~1e-16); the perturbed starts below were chosen about this image (from
    about the other one, the start (1e-2, 3) ends where the Newton step finds no KKT point)."""
    g = load_grasp_file(PIPE)
    grasp, regs = rb._resolve(g, None)
    P = rb._problem(grasp, regs, 1.0, RHO)
    z = rb.zeta_star(g, RHO)
    if z.motion[0] > 0:
        z = dataclasses.replace(z, motion=z.motion * MIRROR)
    return P, z


def _after_alternation(P, u):
    """One alternation of the ascent from u (worst positions, then the fixed-contact optimum) and the
    exact inner maxima there: (u1, G, X)."""
    G, X = rb._margins(P, u[None], RHO)
    terms = rb.wrench_terms(rb._grasp_at(P, rb._positions(P, X[0]), rb._normals(P, X[0])))
    u1, _ = rb.maximize_on_sphere(terms, u)
    G, X = rb._margins(P, u1[None], RHO)
    return u1, G, X


@pytest.mark.parametrize("size,k", [(3e-3, 0), (3e-3, 1), (3e-3, 3), (1e-2, 0), (1e-2, 3), (3e-2, 3)])
def test_newton_step_lands_on_the_optimum(pipe, size, k, monkeypatch):
    """From the first fixed-contact optimum of an ascent started near the optimum, the Newton step
    reaches the optimum to rounding; with the bands in the order of the planar code (1e-6 first) the
    same point (the reordering only skips a failing attempt)."""
    P, z = pipe
    assert abs(z.zeta_star - Z3) <= 1e-12
    rng = np.random.default_rng(k)
    u = z.motion + size * rng.standard_normal(6)
    u1, G, X = _after_alternation(P, u / np.linalg.norm(u))
    val = float(G[0].min())
    assert val < Z3 - 1e-6  # a real step is needed
    got = rb._newton_step(P, u1, val, G[0], X[0], RHO)
    assert got is not None
    un, vn, _, _, settled = got
    assert settled
    assert abs(vn - Z3) <= 1e-13
    assert np.linalg.norm(un - z.motion) <= 1e-11
    monkeypatch.setattr(rb, "_BANDS_CURVED", (1e-6, 1e-3))
    old = rb._newton_step(P, u1, val, G[0], X[0], RHO)
    assert old is not None and old[4] and abs(old[1] - vn) <= 1e-13 and np.linalg.norm(old[0] - un) <= 1e-11


def test_narrow_band_model_does_not_fit(pipe):
    """At the optimum all three contacts are active; C1 alone (the narrowest band) has no KKT point
    nearby: kkt_newton returns None, as the bands tried first would have wasted."""
    P, z = pipe
    geoms = [("curved", rb._patch(P, i, RHO)) for i in range(3)]
    G, X = rb._margins(P, z.motion[None], RHO)
    assert np.all(G[0] - G[0].min() <= 1e-9 * P.scale)
    kinks = cm.apex_flags(z.motion, X[0], (0,), geoms, P.code, RHO, 1e-2)
    assert kinks == (True,)  # C1's worst position is at the apex of its cone (see kkt_newton)
    u = z.motion + 3e-3 * np.random.default_rng(0).standard_normal(6)
    u, G, X = _after_alternation(P, u / np.linalg.norm(u))
    info: dict = {}
    un = cm.kkt_newton(u, X[0], (0, 1, 2), geoms, P.code, P.mu, P.mu_s, RHO,
                       kinks=cm.apex_flags(u, X[0], (0, 1, 2), geoms, P.code, RHO, 1e-2), info=info)
    assert un is not None and abs(info["t"] - Z3) <= 1e-9
    assert np.linalg.norm(un - z.motion) <= 1e-11
    assert cm.kkt_newton(u, X[0], (0,), geoms, P.code, P.mu, P.mu_s, RHO, kinks=(True,)) is None
