"""Robustness of planar grasps on polygon edges (graspkit._robust_polygon): the exact methods against
the paper's procedures run on them, in one process.

* zeta*(rho): the exact two-sided fixed-contact form against a dense sample of the motion sphere
  (20,000 motions, each contact's margin maximised over 21 points of its segment) -- what one would run
  without the closed form; the sample's value is printed beside the exact one (it must be below).
* rho^s: the exact pure-torque reach against the paper's bisection (Algorithm 2) on the exact zeta*,
  to 1e-4 and to 1e-9.

Cases: examples/quadrilateral.yaml and seeded random polygon grasps (tests/test_robust_polygon.py).
Best CPU time of --repeat runs.

Run:  .venv/bin/python bench/bench_robust_polygon.py [--repeat R]   (it reuses the brute force and the random
grasps of tests/test_robust_polygon.py, so it needs the test extra: ``bash scripts/setup.sh test``)
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from _timing import best_cpu

ROOT = Path(__file__).resolve().parents[1]


def _bisection(gf, upper: float, tol: float):
    from graspkit import robustness as rb

    lo, hi = 0.0, upper
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if rb.zeta_star(gf, mid).zeta_star < -1e-12:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    sys.path.insert(0, str(ROOT / "tests"))
    from test_robust_polygon import _margins_brute, random_polygon_grasp  # the test's brute force

    import numpy as np

    from graspkit import robustness as rb
    from graspkit.contact_regions import contact_regions, rho_upper
    from graspkit.spec import load_grasp_file

    n = 20000
    k = np.arange(n) + 0.5
    z = 1 - 2 * k / n
    ph = np.pi * (1 + 5**0.5) * k
    U = np.column_stack([np.sqrt(1 - z**2) * np.cos(ph), np.sqrt(1 - z**2) * np.sin(ph), z])
    cases = [("quadrilateral", load_grasp_file(ROOT / "examples" / "quadrilateral.yaml"))]
    cases += [(f"random {s}", random_polygon_grasp(s)) for s in (1, 2, 3, 5)]
    print(f"{'case':>14} {'zeta* exact':>12} {'ms':>6} {'sample':>12} {'ms':>7} {'ratio':>6} | "
          f"{'rho^s exact':>12} {'ms':>6} {'bis 1e-4 ms':>11} {'ratio':>6} {'bis 1e-9 ms':>11} {'ratio':>6}")
    for name, gf in cases:
        rU = rho_upper(contact_regions(gf))
        rho = 0.3 * rU
        ex, t_ex = best_cpu(lambda: rb.zeta_star(gf, rho), args.repeat)
        smp, t_smp = best_cpu(lambda: float(_margins_brute(gf, U, rho).max()), args.repeat)
        rs, t_rs = best_cpu(lambda: rb.rho_s(gf), args.repeat)
        if rs.rho_s > 0 and not rs.limited_by_rho_U:
            b4, t_b4 = best_cpu(lambda: _bisection(gf, rU, 1e-4), 1)
            b9, t_b9 = best_cpu(lambda: _bisection(gf, rU, 1e-9), 1)
            assert abs(b9 - rs.rho_s) < 1e-8, (b9, rs.rho_s)
            bis = f"{t_b4 * 1e3:11.1f} {t_b4 / t_rs:6.0f} {t_b9 * 1e3:11.1f} {t_b9 / t_rs:6.0f}"
        else:
            bis = f"{'-':>11} {'-':>6} {'-':>11} {'-':>6}"
        print(f"{name:>14} {ex.zeta_star:12.6e} {t_ex * 1e3:6.1f} {smp:12.6e} {t_smp * 1e3:7.1f} {t_smp / t_ex:6.1f} | "
              f"{rs.rho_s:12.8f} {t_rs * 1e3:6.1f} {bis}")


if __name__ == "__main__":
    main()
