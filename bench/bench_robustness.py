"""Robustness analysis of paper 003 (Algorithms 1-3) on Example 1: ratios against the paper's bisection.

Everything is measured in this one process; the baseline is the paper-style bisection of Algorithm 2
(rho^U = 4, eps_rho = 1e-4, Table 1) run with graspkit's own Algorithm 1.  Printed:

* Algorithm 1 (zeta*(4)): time per call, ratio to one bisection run, ratio to the issue's 20 ms target;
* rho^s: direct (Brent, to 1e-9 relative) and bisection (to 1e-4, and to 1e-9: equal accuracy),
  their evaluations of Algorithm 1 and time ratios; ratio to the 100 ms target;
* the rho^s-kappa curve of N points (default 40; --points N), ratio to the 3 s target;
* zeta*(3) from 20 seeds: the spread (the global optimum must be the same to 1e-8).

Example 2 (the pipe, curved surfaces) is not supported for rho > 0 yet and is reported as such.

Run:  /tmp/venv/bin/python bench/bench_robustness.py [--points N]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from graspkit.robustness import rho_s, rho_s_curve, zeta_star
from graspkit.spec import load_grasp_file

EX = Path(__file__).resolve().parents[1] / "examples"


def timed(f, repeat=1):
    best = np.inf
    out = None
    for _ in range(repeat):
        t = time.perf_counter()
        out = f()
        best = min(best, time.perf_counter() - t)
    return out, best


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--points", type=int, default=40)
    args = ap.parse_args()
    gf = load_grasp_file(EX / "wedge.yaml")

    bis, t_bis = timed(lambda: rho_s(gf, method="bisection", upper=4.0))
    print(f"baseline  bisection rho^s (eps_rho = 1e-4): {bis.rho_s:.6f}  {bis.evaluations} runs of Alg. 1  {t_bis:.3f} s")

    z, t1 = timed(lambda: zeta_star(gf, 4.0), repeat=3)
    print(f"Alg. 1    zeta*(4) = {z.zeta_star:.6e}  {t1 * 1e3:.1f} ms   ratio to bisection {t1 / t_bis:.4f}   "
          f"ratio to 20 ms target {t1 / 0.020:.1f}  (paper 1.02 s)")

    d, t_d = timed(lambda: rho_s(gf, method="direct", upper=4.0))
    print(f"direct    rho^s = {d.rho_s:.10f}  {d.evaluations} runs  {t_d:.3f} s   "
          f"bisection/direct time ratio {t_bis / t_d:.2f}   ratio to 100 ms target {t_d / 0.1:.1f}  (paper 13.84 s)")
    be, t_be = timed(lambda: rho_s(gf, method="bisection", upper=4.0, tol_rho=4e-9))
    print(f"equal accuracy: bisection to 4e-9: rho^s = {be.rho_s:.10f}  {be.evaluations} runs  {t_be:.3f} s   "
          f"bisection/direct time ratio {t_be / t_d:.2f}  (target >= 10)")

    c, t_c = timed(lambda: rho_s_curve(gf, 20.0, args.points, upper=4.0))
    print(f"curve     {args.points} points + limit: {t_c:.2f} s   ratio to bisection {t_c / t_bis:.2f}   "
          f"ratio to 3 s target {t_c / 3.0:.1f}   limit {c.rho_s_limit:.6f} (form closure {c.form_closure})")

    vals = [zeta_star(gf, 3.0, seed=s).zeta_star for s in range(20)]
    print(f"20 seeds  zeta*(3): spread {max(vals) - min(vals):.2e} (must be <= 1e-8), value {vals[0]:.8e}")
    print("Example 2 (pipe): curved-surface regions not supported for rho > 0 -- no timing")


if __name__ == "__main__":
    main()
