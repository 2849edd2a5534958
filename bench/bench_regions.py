"""Exact finger position regions (paper 000) against the sampling method the paper compares with.

Measured in one process:

* all four edge triples of the section-5 quadrilateral (mu = 0.5): span vectors, hyperplanes,
  the exact region (box minus two convex polytopes) and its volume;
* the same plus the paper's polytopes V_qr (all pairs), for comparison;
* all 1,140 triples of a seeded random 20-gon (star-shaped, non-convex);
* the baseline of section 3.4 (Omata's method, ref. [5]): N = 20 sample points per edge for the
  fixed fingers, and for each sample the range [min, max] of the moving finger's position by
  linear programming (finger 1's force split into two forces at its edge's end vertices, so the
  position is a linear function of the LP variables; two LPs per sample, scipy HiGHS).  Its
  region volume (sum of ranges times cell size) is compared with the exact volume.

Ratios are baseline time / graspkit time.

Run:  /tmp/venv/bin/python bench/bench_regions.py   (about 15 s)
"""

from __future__ import annotations

import itertools
import time

import numpy as np
from scipy.optimize import linprog

from graspkit.geometry import Polygon
from graspkit.planar import finger_position_regions

QUAD = Polygon.from_vertices([(2, 7), (2, 2), (13, 2), (8, 7)])
MU = 0.5


def best_time(fn, repeat=5, number=1):
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - t0) / number)
    return best


def sampled_volume(region, N):
    """Omata-style sampled region: fingers 2..n at N cell midpoints each, LP range of finger 1."""
    cand = region.candidate
    n = cand.n_fingers
    e = cand.cone_edges
    L = region.lengths
    r0, t = region.starts, region.directions
    c1 = np.sqrt(1 + cand.mu[0] ** 2)
    a_pt, b_pt = r0[0], r0[0] + L[0] * t[0]

    def cross_row(p, vecs):
        return p[0] * vecs[:, 1] - p[1] * vecs[:, 0]

    total = 0.0
    n_lp = 0
    cell = np.prod(L[1:] / N)
    grids = [(np.arange(N) + 0.5) * L[i] / N for i in range(1, n)]
    for ls in itertools.product(*grids):
        pts = r0[1:] + np.asarray(ls)[:, None] * t[1:]
        cols_f = [e[0].T, e[0].T] + [e[i].T for i in range(1, n)]  # 2 x 2 blocks
        F = np.hstack(cols_f)  # force rows
        M = np.concatenate([cross_row(a_pt, e[0]), cross_row(b_pt, e[0])]
                           + [cross_row(pts[i - 1], e[i]) for i in range(1, n)])
        norm_row = np.zeros(F.shape[1])
        norm_row[:4] = 1.0 / c1
        A_eq = np.vstack([F, M, norm_row])
        b_eq = np.array([0, 0, 0, 1.0])
        obj = np.zeros(F.shape[1])
        obj[2:4] = 1.0 / c1  # lambda = F_b . n1
        lo = linprog(obj, A_eq=A_eq, b_eq=b_eq, bounds=(0, None), method="highs")
        n_lp += 1
        if lo.status != 0:
            continue
        hi = linprog(-obj, A_eq=A_eq, b_eq=b_eq, bounds=(0, None), method="highs")
        n_lp += 1
        total += (-hi.fun - lo.fun) * L[0] * cell
    return total, n_lp


def main():
    t_quad = best_time(lambda: finger_position_regions(QUAD, 3, MU), repeat=20, number=5)
    regs = finger_position_regions(QUAD, 3, MU)
    t_quad_paper = best_time(lambda: [r.paper_polytopes for r in finger_position_regions(QUAD, 3, MU)], repeat=10)
    print(f"quadrilateral, all 4 triples (exact region + volume): {t_quad * 1e3:.3f} ms")
    print(f"  ... including the paper's polytopes V_qr:            {t_quad_paper * 1e3:.3f} ms")

    rng = np.random.default_rng(20)
    ang = np.sort(rng.uniform(0, 2 * np.pi, 20))
    rad = rng.uniform(1.0, 3.0, 20)
    poly20 = Polygon.from_vertices(np.column_stack([rad * np.cos(ang), rad * np.sin(ang)]))
    t20 = best_time(lambda: finger_position_regions(poly20, 3, MU), repeat=3)
    r20 = finger_position_regions(poly20, 3, MU)
    ncand = sum(r.is_candidate for r in r20)
    print(f"random 20-gon (non-convex: {not poly20.is_convex}), all {len(r20)} triples "
          f"({ncand} candidates): {t20:.3f} s  ({t20 / len(r20) * 1e6:.0f} us per triple)")

    N = 20
    t0 = time.perf_counter()
    sampled = [sampled_volume(r, N) for r in regs]
    t_samp = time.perf_counter() - t0
    n_lp = sum(s[1] for s in sampled)
    print(f"sampling baseline (section 3.4, N = {N}): {t_samp:.3f} s, {n_lp} LPs")
    print(f"  ratio baseline / exact (4 triples): {t_samp / t_quad:.0f}x")
    for r, (v, _) in zip(regs, sampled):
        err = (v - r.volume) / r.volume
        print(f"  edges {[e + 1 for e in r.edges]}: exact volume {r.volume:.4f}, sampled {v:.4f}, "
              f"relative error {err:+.2%}")


if __name__ == "__main__":
    main()
