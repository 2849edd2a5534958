"""The direct rho^s against the paper's bisection at equal accuracy, beyond Example 1: seeded random grasps.

``bench/bench_robustness.py`` measures the issue's "direct rho^s at least 10x faster than the bisection at
equal accuracy" on the wedge.  This script measures it on the grasps a user brings: seeded planar-face grasps
(:func:`graspkit.testing.seeded_planar_face_grasp`, every contact on the unbounded plane through it) with
rho^s > 0, ``upper = 10``.  For each grasp, in one process, alternating which runs first:

* ``direct``: ``rho_s(g, kappa, upper=10)`` (the structural method and its Algorithm 1 check; certified
  barrier gap <= tol_rho = 1e-8);
* ``bisection``: ``rho_s(g, kappa, method="bisection", upper=10, tol_rho=1e-8)`` (the paper's Algorithm 2,
  each step a run of graspkit's Algorithm 1), to the same accuracy,

both with a cold seed cache (a first call on the grasp), CPU time.  Printed per grasp: both values, whether
the direct value lies in the bisection's bracket widened by 1e-8 (agreement at that accuracy), both times and
their ratio; then the median and range of the ratios and the ratio of the totals.

Run:  OMP_NUM_THREADS=1 .venv/bin/python bench/bench_rho_s_seeded.py [--grasps 0-39] [--kappa 1] [--max-cases 8]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from graspkit import robustness
from graspkit.robustness import rho_s
from graspkit.testing import seeded_planar_face_grasp

UPPER, TOL = 10.0, 1e-8


def cold_cpu(f):
    robustness._SEED_CACHE.clear()
    t = time.process_time()
    out = f()
    return out, time.process_time() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grasps", default="0-39", help="a range a-b of seeded_planar_face_grasp indices")
    ap.add_argument("--kappa", type=float, default=1.0)
    ap.add_argument("--max-cases", type=int, default=8, help="stop after this many grasps with rho^s > 0")
    a = ap.parse_args()
    lo, hi = (int(v) for v in a.grasps.split("-"))
    ratios, td, tb, agree = [], 0.0, 0.0, 0
    for k in range(lo, hi + 1):
        g = seeded_planar_face_grasp(k)
        first, t0 = cold_cpu(lambda: rho_s(g, a.kappa, upper=UPPER))
        if not first.rho_s > 0.0:
            continue  # not force-closure: both methods stop at the nominal test
        runs = {}
        for which in (("d", "b") if len(ratios) % 2 == 0 else ("b", "d")):
            if which == "d":
                runs["d"] = cold_cpu(lambda: rho_s(g, a.kappa, upper=UPPER))
            else:
                runs["b"] = cold_cpu(lambda: rho_s(g, a.kappa, method="bisection", upper=UPPER, tol_rho=TOL))
        (d, cd), (b, cb) = runs["d"], runs["b"]
        ok = b.bracket[0] - TOL <= d.rho_s <= b.bracket[1] + TOL
        agree += ok
        ratios.append(cb / cd)
        td, tb = td + cd, tb + cb
        print(f"grasp {k:3d}: direct {d.rho_s:.10f} ({cd * 1e3:6.0f} ms)  bisection {b.rho_s:.10f} "
              f"[{b.bracket[0]:.10f}, {b.bracket[1]:.10f}] ({b.evaluations} runs, {cb:5.2f} s)  "
              f"agree {ok}  bisection/direct {cb / cd:5.1f}", flush=True)
        if len(ratios) >= a.max_cases:
            break
    if ratios:
        print(f"{len(ratios)} grasps (kappa {a.kappa:g}): agree {agree}/{len(ratios)}; bisection/direct median "
              f"{np.median(ratios):.1f} (range {min(ratios):.1f}-{max(ratios):.1f}), of the totals {tb / td:.1f} "
              f"({tb:.1f} s / {td:.2f} s cpu)")


if __name__ == "__main__":
    main()
