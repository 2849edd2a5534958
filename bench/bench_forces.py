"""Least-friction forces of three planar contacts (paper 002): the vectorised batch against baselines.

In one process, on the same seeded random grasps (contacts and inward normals drawn at random in a
unit box, so every configuration family appears):

* the batch call :func:`graspkit.forces.batch_three_finger` on N grasps (grasps per second);
* a Python loop of single calls :func:`graspkit.forces.three_finger_forces` (the section-6 Procedure
  with scipy's QZ) on a subset;
* the LP-bisection baseline (bisection on mu with a HiGHS feasibility LP per step, 40 steps) on a
  smaller subset;

and prints the per-grasp ratios, plus the agreement of the batch with both baselines.

Run:  /tmp/venv/bin/python bench/bench_forces.py [N]      (default N = 200000; about 15 s)
Thread pools are limited to one thread so the figure is per core.
"""

from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
from scipy.optimize import linprog  # noqa: E402

from graspkit.forces import batch_three_finger, three_finger_forces  # noqa: E402


def lp_feasible(p, n, mu):
    t = np.stack([-n[:, 1], n[:, 0]], axis=1)
    Aeq = np.zeros((4, 6))
    for i in range(3):
        for k, e in enumerate((n[i], t[i])):
            Aeq[:, 2 * i + k] = [e[0], e[1], p[i, 0] * e[1] - p[i, 1] * e[0], 1.0 if k == 0 else 0.0]
    Aub = np.zeros((6, 6))
    for i in range(3):
        Aub[2 * i, 2 * i : 2 * i + 2] = [-mu, 1.0]
        Aub[2 * i + 1, 2 * i : 2 * i + 2] = [-mu, -1.0]
    bounds = [(0, None), (None, None)] * 3
    r = linprog(np.zeros(6), A_ub=Aub, b_ub=np.zeros(6), A_eq=Aeq, b_eq=[0, 0, 0, 1], bounds=bounds,
                method="highs", options={"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10})
    return r.status == 0


def lp_bisection(p, n, iters=40, mu_max=1e6):
    p = (p - p.mean(0)) / np.max(np.linalg.norm(p - p.mean(0), axis=1))
    if not lp_feasible(p, n, mu_max):
        return math.nan
    lo, hi = 0.0, math.atan(mu_max)
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        if lp_feasible(p, n, math.tan(mid)):
            hi = mid
        else:
            lo = mid
    return math.tan(hi)


def main(N=200_000):
    rng = np.random.default_rng(2026)
    P = rng.uniform(-1, 1, (N, 3, 2))
    Nn = rng.standard_normal((N, 3, 2))
    Nn /= np.linalg.norm(Nn, axis=-1, keepdims=True)

    batch_three_finger(P[:2000], Nn[:2000])  # warm-up
    best = math.inf
    for _ in range(3):
        t0 = time.perf_counter()
        res = batch_three_finger(P, Nn)
        best = min(best, time.perf_counter() - t0)
    per_batch = best / N

    n_loop = 2000
    t0 = time.perf_counter()
    loop = [three_finger_forces(P[i], Nn[i]).mu_star for i in range(n_loop)]
    per_loop = (time.perf_counter() - t0) / n_loop

    n_lp = 100
    t0 = time.perf_counter()
    lp = [lp_bisection(P[i], Nn[i]) for i in range(n_lp)]
    per_lp = (time.perf_counter() - t0) / n_lp

    def agree(a, b):
        if a is None or (isinstance(a, float) and math.isnan(a)):
            return b is None or math.isnan(b)
        return b is not None and not math.isnan(b) and abs(a - b) <= 1e-8 + 1e-6 * max(abs(a), abs(b))

    mm_loop = sum(not agree(res.mu_star[i] if res.exists[i] else None, loop[i]) for i in range(n_loop))
    mm_lp = sum(not agree(res.mu_star[i] if res.exists[i] else None, None if math.isnan(lp[i]) else lp[i]) for i in range(n_lp))
    print(f"three-finger planar least friction, N = {N} random grasps ({np.mean(res.exists):.1%} hold at some mu, "
          f"{int(res.fallback.sum())} sent to the single routine)")
    print(f"  batch call          : {1 / per_batch:12,.0f} grasps/s   ({per_batch * 1e6:8.2f} us/grasp)")
    print(f"  loop of single calls: {1 / per_loop:12,.0f} grasps/s   ratio batch/loop speed = {per_loop / per_batch:8.1f}x")
    print(f"  LP bisection (40 LP): {1 / per_lp:12,.0f} grasps/s   ratio batch/LP   speed = {per_lp / per_batch:8.1f}x")
    print(f"  mismatches (1e-6 rel): batch vs loop {mm_loop}/{n_loop}, batch vs LP {mm_lp}/{n_lp}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 200_000)
