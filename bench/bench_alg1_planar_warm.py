"""CPU time of warm Algorithm 1 on planar faces (``zeta_star`` called again on the same grasp: the seeds cached,
so ``_screen``, ``_planar_polish`` and its SQP, graspkit._alg1_planar.sqp) against a baseline checkout.

Cases: Example 1 (the wedge) at rho = 4 (the issue's benchmark) and 2.5, and ``--grasps`` seeded planar-face
grasps (:func:`graspkit.testing.seeded_planar_face_grasp`) at rho 0.5, 1.5, 2.5.  Each checkout (this one and
``--baseline PATH``) runs in a subprocess, alternately for ``--rounds`` rounds, one BLAS thread; each case is
the best of ``--repeat`` warm calls (CPU time), and the values of zeta* must be equal bit for bit.

Measured (c240022 against 75eecd1, a shared 2-core machine; --grasps 2 --repeat 15 --rounds 2, 1 minute): the
values equal bit for bit on every case; the wedge at rho 4 15.67 -> 13.56 ms (1.16), at 2.5 13.29 -> 11.46 ms
(1.16), seeded grasps 0-1 at 0.5, 1.5, 2.5 1.12-1.20 (the joint solver's share too), in total 981 -> 859 ms
(1.14).  Alternating runs of the wedge's zeta*(4) alone (best of 80, 5 rounds): 14.8-15.7 -> 12.5-13.4 ms
(1.14-1.18).

Run:  OMP_NUM_THREADS=1 /tmp/venv/bin/python bench/bench_alg1_planar_warm.py --baseline /tmp/base_s11
      [--grasps 6] [--repeat 30] [--rounds 3]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

_CHILD = r"""
import json, sys, time
from graspkit import robustness as R
from graspkit.spec import load_grasp_file
from graspkit.testing import seeded_planar_face_grasp
wedge, n_grasps, repeat = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
cases = [("wedge", load_grasp_file(wedge), r) for r in (4.0, 2.5)]
cases += [(f"grasp {k}", seeded_planar_face_grasp(k), r) for k in range(n_grasps) for r in (0.5, 1.5, 2.5)]
out = {}
for name, g, rho in cases:
    try:
        z = R.zeta_star(g, rho).zeta_star  # cold: the seeds cached
    except Exception as e:  # noqa: BLE001 (a grasp the resolver rejects: not a case)
        continue
    best = float("inf")
    for _ in range(repeat):
        t = time.process_time()
        R.zeta_star(g, rho)
        best = min(best, time.process_time() - t)
    out[f"{name} rho {rho}"] = (repr(z), best)
print(json.dumps({"file": R.__file__, "cases": out}))
"""


def _run(path: str, n_grasps: int, repeat: int) -> dict:
    env = dict(os.environ, PYTHONPATH=path, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    wedge = str(ROOT / "examples" / "wedge.yaml")
    # (run in the checkout: ``python -c`` puts the working directory first on sys.path)
    res = subprocess.run([sys.executable, "-c", _CHILD, wedge, str(n_grasps), str(repeat)], env=env, cwd=path,
                         capture_output=True, text=True, check=True)
    out = json.loads(res.stdout.strip().splitlines()[-1])
    assert Path(out["file"]).resolve().is_relative_to(Path(path).resolve()), (out["file"], path)
    return out["cases"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--baseline", required=True, help="a checkout (its root, for PYTHONPATH) to compare with")
    ap.add_argument("--grasps", type=int, default=6)
    ap.add_argument("--repeat", type=int, default=30)
    ap.add_argument("--rounds", type=int, default=3)
    a = ap.parse_args()
    best: dict[str, dict[str, float]] = {"old": {}, "new": {}}
    vals: dict[str, dict[str, str]] = {"old": {}, "new": {}}
    for _ in range(a.rounds):
        for tag, path in (("old", a.baseline), ("new", str(ROOT))):
            for name, (z, t) in _run(path, a.grasps, a.repeat).items():
                best[tag][name] = min(t, best[tag].get(name, float("inf")))
                vals[tag][name] = z
    tot_old = tot_new = 0.0
    for name in best["old"]:
        o, n = best["old"][name], best["new"][name]
        tot_old, tot_new = tot_old + o, tot_new + n
        same = "same" if vals["old"][name] == vals["new"][name] else f"DIFFERENT {vals['old'][name]} {vals['new'][name]}"
        print(f"{name:22s} {1e3 * o:8.2f} -> {1e3 * n:8.2f} ms  old/new {o / n:5.2f}  zeta* {same}")
    print(f"{'total':22s} {1e3 * tot_old:8.2f} -> {1e3 * tot_new:8.2f} ms  old/new {tot_old / tot_new:5.2f}")


if __name__ == "__main__":
    main()
