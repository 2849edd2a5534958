"""How far Algorithm 1 (graspkit.robustness.zeta_star, defaults) falls short of a stronger search on
planar faces: graspkit.testing.strong_planar_zeta_star (the SQP from 440 starts abandoning none, the
joint solver from the 8 best unconverged ends) on seeded grasps at several radii, plus the wedge.

Prints every case where the stronger search is higher by more than 1e-7, the count of such cases, the
largest gap, the cases where zeta_star is higher, and the CPU time of zeta_star over all cases, each
call cold (the seed cache cleared; with ``--n-polish N`` also that of zeta_star(n_polish=N), to compare
start counts in one run).

Run:  OMP_NUM_THREADS=1 .venv/bin/python bench/check_alg1_global.py [--grasps 0-59] [--radii 0.5,1.5,2.5] [--n-polish 4]
(188 cases: ~5 min on one core; the stronger search is ~1 s a case).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from graspkit import robustness
from graspkit.robustness import zeta_star
from graspkit.spec import load_grasp_file
from graspkit.testing import seeded_planar_face_grasp, strong_planar_zeta_star

EX = Path(__file__).resolve().parents[1] / "examples"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grasps", default="0-59", help="a range a-b of seeded_planar_face_grasp indices")
    ap.add_argument("--radii", default="0.5,1.5,2.5")
    ap.add_argument("--n-polish", type=int, help="also time and compare zeta_star(n_polish=N)")
    a = ap.parse_args()
    lo, hi = (int(v) for v in a.grasps.split("-"))
    radii = [float(v) for v in a.radii.split(",")]
    wedge = load_grasp_file(EX / "wedge.yaml")
    cases = [("wedge", wedge, r) for r in (0.5, 1.0, 2.0, 2.5, 3.0, 4.0)]
    cases += [(str(i), seeded_planar_face_grasp(i), r) for i in range(lo, hi + 1) for r in radii]
    short, above, worst = 0, 0, 0.0
    t_def = t_alt = 0.0
    short_alt = 0
    for name, g, rho in cases:
        robustness._SEED_CACHE.clear()  # both timings cold: the seeds computed in the call
        t = time.process_time()
        z = zeta_star(g, rho).zeta_star
        t_def += time.process_time() - t
        strong, _ = strong_planar_zeta_star(g, rho)
        gap = strong - z
        line = f"{name}@{rho:g}: zeta_star {z:.9f}  stronger {strong:.9f}  gap {gap:+.2e}"
        if a.n_polish:
            robustness._SEED_CACHE.clear()
            t = time.process_time()
            za = zeta_star(g, rho, n_polish=a.n_polish).zeta_star
            t_alt += time.process_time() - t
            short_alt += strong - za > 1e-7
            line += f"  n_polish={a.n_polish}: {za:.9f}"
        if gap > 1e-7:
            short += 1
            worst = max(worst, gap)
            print(line, flush=True)
        elif gap < -1e-7:
            above += 1
            print(line + "  (zeta_star higher)", flush=True)
    print(f"{len(cases)} cases: zeta_star short of the stronger search by > 1e-7 on {short} (largest {worst:.2e}), "
          f"higher on {above}; zeta_star CPU {t_def:.1f} s")
    if a.n_polish:
        print(f"n_polish={a.n_polish}: short on {short_alt}, CPU {t_alt:.1f} s")


if __name__ == "__main__":
    main()
