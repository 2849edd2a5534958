"""The certified bracket of a positive zeta* (zeta_star(..., certify=rtol); graspkit._alg1_value_bound) and the
escape from the zero plateau (graspkit.robustness._small_value_escape): cost against Algorithm 1 alone, in this
process.

Printed, per case: Algorithm 1's value and CPU time (cold: the seed cache cleared), then for each rtol the bracket
[zeta_star, zeta_upper], its relative width, the programs solved, whether it converged, its CPU time and the ratio
to Algorithm 1's; and the CPU of Algorithm 1 on the wedge at rho = 2.5 (a value within the tolerance: the escape
runs and finds nothing) with and without the escape.

Measured (2026-12-15, one BLAS thread): the wedge at rho = 4: rtol 1e-2 484 programs, 1e-3 740, 1e-6 1,500
(1.2, 1.8 and 4.1 s of CPU: 51-173x Algorithm 1's 24 ms); seeded grasp 0 at 1.5: 1e-3 in 756 (1.2 s), 1e-6 not
within the 50,000 (width 2.3e-5); seeded grasp 36 at 0.5: 1e-6 in 384; seeded grasp 104 at 1.5 (1.36e-3 beside a
zero plateau, not in this bench): not converged within 3,000 programs (the upper end 0.187).  The escape on the
wedge at 2.5: the probe is skipped there (rho is not above the structural search's rho^s), so the two times agree.

Run:  OMP_NUM_THREADS=1 PYTHONPATH=. python bench/bench_alg1_value_bound.py [--rtol 1e-2 1e-3 1e-6]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from graspkit import robustness as R
from graspkit.spec import load_grasp_file
from graspkit.testing import seeded_planar_face_grasp

EX = Path(__file__).resolve().parents[1] / "examples"


def cpu(f, repeat=1):
    best, out = float("inf"), None
    for _ in range(repeat):
        R._SEED_CACHE.clear()
        c = time.process_time()
        out = f()
        best = min(best, time.process_time() - c)
    return out, best


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rtol", type=float, nargs="+", default=[1e-2, 1e-3, 1e-6])
    ap.add_argument("--budget", type=int, default=50_000)
    args = ap.parse_args()
    wedge = load_grasp_file(EX / "wedge.yaml")
    cases = [("wedge", wedge, 4.0), ("seeded 0", seeded_planar_face_grasp(0), 1.5),
             ("seeded 36", seeded_planar_face_grasp(36), 0.5)]
    for name, g, rho in cases:
        z, t1 = cpu(lambda: R.zeta_star(g, rho), repeat=3)
        print(f"{name} at rho {rho:g}: Algorithm 1 zeta* = {z.zeta_star:.10e}, {t1 * 1e3:.1f} ms cpu (cold)")
        for rtol in args.rtol:
            c, tc = cpu(lambda: R.zeta_star(g, rho, certify=rtol, certify_budget=args.budget))
            width = (c.zeta_upper - c.zeta_star) / c.zeta_star
            n = c.certificate.split("rotation directions, ")[-1].split(" programs")[0]
            print(f"  rtol {rtol:g}: [{c.zeta_star:.10e}, {c.zeta_upper:.10e}] width {width:.2e}, {n} programs, "
                  f"converged {c.value_certified}, {tc:.2f} s cpu ({tc / t1:.0f}x Algorithm 1)")
    z, ton = cpu(lambda: R.zeta_star(wedge, 2.5), repeat=5)
    band = R._ESCAPE_BAND
    try:
        R._ESCAPE_BAND = -1.0
        z0, toff = cpu(lambda: R.zeta_star(wedge, 2.5), repeat=5)
    finally:
        R._ESCAPE_BAND = band
    print(f"wedge zeta*(2.5) = {z.zeta_star:.3e} (within the tolerance: the escape runs): {ton * 1e3:.1f} ms cpu with "
          f"the escape, {toff * 1e3:.1f} without ({ton / toff:.2f}x); values equal: {z.zeta_star == z0.zeta_star}")


if __name__ == "__main__":
    main()
