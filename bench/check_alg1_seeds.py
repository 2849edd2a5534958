"""Algorithm 1 (zeta_star) with cold seeds on the cases of the robustness tests, this checkout against another
one (``--baseline PATH``, a subprocess), optionally with a variant of the nominal seed:

* ``--nominal-random-starts 0``: the nominal seed of ``robustness._zeta`` computed by
  ``force_closure(..., random_starts=0)`` (the deterministic polytope starts only, as ``rho_s`` already
  does) instead of the default one extra seeded random start.

Cases: Example 1 (wedge) at rho = 0, 0.5, ..., 4 and kappa = 1, 2; the seeded random grasps of
tests/test_robustness_speedpath.py (0..10 at rho = 0.5 and 1.5) and of tests/test_rho_s_structural.py
(7 at rho = 2.85, 2.92).  Printed: the largest |zeta* difference|, verdict changes, and the summed CPU
time of the cold calls (the rho-independent seed cache cleared before each).

Run:  PYTHONPATH=. /tmp/venv/bin/python bench/check_alg1_seeds.py --baseline /tmp/old_main [--nominal-random-starts 0]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

EX = Path(__file__).resolve().parents[1] / "examples"


def run(nominal_random_starts: int | None) -> dict:
    from graspkit import robustness
    from graspkit.closure import force_closure
    from graspkit.spec import load_grasp_file
    from graspkit.testing import seeded_planar_face_grasp

    if nominal_random_starts is not None:
        def nominal(grasp, kappa=1.0, **kw):
            kw.setdefault("random_starts", nominal_random_starts)
            return force_closure(grasp, kappa, **kw)

        robustness.force_closure = nominal
    gf = load_grasp_file(EX / "wedge.yaml")
    cases = [(f"wedge k{k:g} r{r:g}", gf, r, k) for k in (1.0, 2.0) for r in [0.5 * i for i in range(9)]]
    for i in range(11):
        g = seeded_planar_face_grasp(i)
        cases += [(f"grasp{i} r{r:g}", g, r, 1.0) for r in (0.5, 1.5)]
    g7 = seeded_planar_face_grasp(7)
    cases += [(f"grasp7 r{r:g}", g7, r, 1.0) for r in (2.85, 2.92)]
    out, total = {}, 0.0
    for name, src, rho, kappa in cases:
        robustness._SEED_CACHE.clear()
        c = time.process_time()
        z = robustness.zeta_star(src, rho, kappa)
        total += time.process_time() - c
        out[name] = (float(z.zeta_star), bool(z.force_closure))
    return {"cases": out, "cpu_s": total}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--baseline", required=True)
    ap.add_argument("--nominal-random-starts", type=int, default=None)
    ap.add_argument("--json", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.json:
        print(json.dumps(run(args.nominal_random_starts)))
        return
    new = run(args.nominal_random_starts)
    env = dict(os.environ, PYTHONPATH=str(Path(args.baseline).resolve()))
    p = subprocess.run([sys.executable, __file__, "--json", "--baseline", args.baseline], env=env,
                       capture_output=True, text=True, check=True)
    old = json.loads(p.stdout.strip().splitlines()[-1])
    worst, flips = 0.0, []
    for name, (z, fc) in new["cases"].items():
        zo, fco = old["cases"][name]
        d = abs(z - zo)
        worst = max(worst, d)
        if fc != fco:
            flips.append(name)
        if d > 1e-12:
            print(f"{name:18s} zeta* {z:.12f} baseline {zo:.12f}  diff {d:.1e}")
    print(f"{len(new['cases'])} cold zeta_star calls; largest |zeta* - baseline| = {worst:.1e}; verdict changes: {flips or 'none'}")
    print(f"cpu: this {new['cpu_s']:.2f} s, baseline {old['cpu_s']:.2f} s, baseline/this {old['cpu_s'] / new['cpu_s']:.2f}")


if __name__ == "__main__":
    main()
