"""Does Algorithm 1 (graspkit.robustness.zeta_star) give the same zeta* from 20 seeds of its random starts on
random grasps, as the issue asks of the examples (the same to 1e-8)?

For each seeded grasp (graspkit.testing.seeded_planar_face_grasp) and radius, zeta_star with ``seed`` = 0..19
(the default 200 random starts beside the deterministic 1500-point sample and the seeds); printed: every case
whose spread (max - min over the seeds) exceeds 1e-8, with the seeds that give the lower values, and a
summary.  The seeds' values are all attained (lower bounds of the maximum), so a spread says that some seeds
miss the maximum the others reach.

Measured (2026-12-15; 20 seeds each; grasps 0-59 and 100-259 at 1.5, 0-259 at 2.5: 480 cases):

* before the random spares (robustness._RANDOM_SPARES; a0d0b38: the random points screened together with
  the deterministic candidates), two spreads: grasp 215 at 1.5 reached -0.3704337 (the stronger search's
  value, bench/check_alg1_global.py) from seeds 0, 1, 12 and 19 only, the others -0.3791587 (its maximum
  comes from a spare whose basin seed 0's random points supply: without random starts, or with the nominal
  seed changed in its last digits, it is missed); grasp 157 at 2.5 gave 1.6198001 from seed 2 against
  1.6710587 from the other 19 (without random starts: 1.6710587);
* with them (the starts and spares from the deterministic candidates alone, 2 random spares beside), two
  spreads (the values of seed 0 on the 786-case set unchanged): 157 at 2.5 reaches 1.6710587 from all 20 seeds; 215 at
  1.5 from 9 (0, 4, 5, 7, 9, 11, 12, 17, 19); 104 at 1.5 gives 9.676e-4 from seed 5, above the stronger
  search's 8.50e-4 (the others 0: a flat ridge);
* with the look-ahead spares too (robustness._LOOKAHEAD_SPARES; 277b98f, with the structural seed only where
  no probed candidate is clearly positive and the cheaper planar nominal seed), one spread: 215 at 1.5 reaches -0.3704337 from all
  20 seeds (and without random starts); 104 at 1.5 gives 1.1445e-3 from seed 5 and 0 from the other 19 (its
  positive maximum lies in a narrow basin beside a ridge of value 0 where two hard contacts are at rest: the
  sample points within 0.27-0.5 rad of seed 5's answer all ascend to the ridge).  CPU of the 480 cases with
  20 seeds: about 1,350 s on one core;
* with the escape from the zero plateau (robustness._small_value_escape; this session), no spread: 104 at 1.5
  gives 1.3595813e-3 from all 20 seeds (above seed 5's former 1.1445e-3: the maximum, checked against the
  fixed-rotation convex program by clarabel, tests/test_alg1_escape.py); 1,379 s of CPU (a loaded machine).

Run:  OMP_NUM_THREADS=1 PYTHONPATH=. python bench/check_alg1_seed_spread.py --grasps 100-159 --rho 2.5
"""

from __future__ import annotations

import argparse
import time

from graspkit.robustness import zeta_star
from graspkit.testing import seeded_planar_face_grasp


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--grasps", default="100-159", help="a range a-b of seeded_planar_face_grasp indices")
    ap.add_argument("--rho", type=float, default=2.5)
    ap.add_argument("--seeds", type=int, default=20)
    args = ap.parse_args()
    lo, hi = map(int, args.grasps.split("-"))
    spread, cpu = [], time.process_time()
    for k in range(lo, hi + 1):
        g = seeded_planar_face_grasp(k)
        v = [zeta_star(g, args.rho, seed=s).zeta_star for s in range(args.seeds)]
        if max(v) - min(v) > 1e-8:
            low = [s for s, x in enumerate(v) if x < max(v) - 1e-8]
            spread.append(k)
            print(f"grasp {k} at rho {args.rho}: spread {max(v) - min(v):.3e} (max {max(v):.10f}); lower from seeds {low}")
    print(f"{hi - lo + 1} grasps at rho {args.rho}, {args.seeds} seeds each: {len(spread)} with a spread > 1e-8 "
          f"{spread}; {time.process_time() - cpu:.1f} s of CPU")


if __name__ == "__main__":
    main()
