"""The cost of a proven verdict (``zeta_star(..., certify=)``, graspkit._alg1_certificate) against
Algorithm 1 alone, in one process.

For Example 1 (the wedge, rho^s = 2.5) at radii from far below rho^s to just below and above it, and
for seeded random planar grasps at 0.5, 0.9 and 1.1 times their rho^s: the best CPU time of
``--repeat`` runs of ``zeta_star`` (warm: the seeds cached) and of ``zeta_star(certify=1e-3)``, their
ratio, the verdict, whether it is proven, the branch and bound's solves and its lower bound of rho^s.

Run:  .venv/bin/python bench/bench_verdict_certify.py [--repeat R] [--grasps 7 12 ...]
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

from _timing import best_cpu

EX = Path(__file__).resolve().parents[1] / "examples"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--grasps", type=int, nargs="*", default=[7, 12, 17])
    args = ap.parse_args()
    from graspkit import robustness as rb
    from graspkit.spec import load_grasp_file
    from graspkit.testing import seeded_planar_face_grasp

    cases = [("wedge", load_grasp_file(EX / "wedge.yaml"), r) for r in (1.0, 2.0, 2.4, 2.6, 4.0)]
    for i in args.grasps:
        g = seeded_planar_face_grasp(i)
        rs = rb.rho_s(g, upper=10.0).rho_s
        cases += [(f"grasp {i}", g, f * rs) for f in (0.5, 0.9, 1.1)]
    print(f"{'case':>9} {'rho':>7} {'alone ms':>9} {'certify ms':>11} {'ratio':>7}  verdict            proven  solves  rho^s >=")
    for name, src, rho in cases:
        rb.zeta_star(src, rho)  # warm the seeds
        plain, t0 = best_cpu(lambda: rb.zeta_star(src, rho), args.repeat)
        res, t1 = best_cpu(lambda: rb.zeta_star(src, rho, certify=1e-3), args.repeat)
        m = re.search(r"(\d+) solves", res.certificate)
        verdict = "force-closure" if res.force_closure else "not force-closure"
        print(f"{name:>9} {rho:7.4f} {t0 * 1e3:9.1f} {t1 * 1e3:11.1f} {t1 / t0:7.1f}  {verdict:<18} {str(res.verdict_certified):<7}"
              f" {m.group(1) if m else '-':>6}  {res.rho_s_lower:.6g}")


if __name__ == "__main__":
    main()
