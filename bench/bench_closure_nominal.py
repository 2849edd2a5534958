"""The nominal force-closure test ``force_closure(grasp, 1.0, random_starts=0)``, timed against a baseline.

This is the first step of rho^s and of a cold Algorithm 1 (graspkit.robustness calls it at the
nominal contacts).  Cases: the wedge and the pipe at their nominal contacts (paper 003, Examples 1
and 2, as graspkit.robustness builds them from examples/*.yaml) and ``--grasps`` seeded random
spatial grasps of mixed models (graspkit.testing.seeded_planar_face_grasp 0..N-1).

CPU time (time.process_time), best of ``--repeat`` passes, one BLAS thread.  With ``--baseline PATH``
the same cases are timed with the graspkit found at PATH (another checkout, e.g. the code before a
change) in a subprocess started by this command, ``--rounds`` times alternating with this checkout
(best per case over the rounds: the cores are shared), and the ratios new / baseline are printed with the
largest differences of zeta*, relative to the grasp's scale, and of the motion (the answers must not
move: the verdicts equal, zeta* to about 1e-12 relative, the motions to about 1e-8).

Run:  OMP_NUM_THREADS=1 /tmp/venv/bin/python bench/bench_closure_nominal.py [--grasps 50] [--repeat 5]
      [--rounds 3] [--baseline /tmp/base_s7]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def cases(n_random: int):
    """``[(name, grasp)]``: the wedge and pipe at their nominal contacts, then the random grasps."""
    from graspkit import robustness
    from graspkit.spec import load_grasp_file
    from graspkit.testing import seeded_planar_face_grasp

    out = []
    for name in ("wedge", "pipe"):
        gf = load_grasp_file(ROOT / "examples" / f"{name}.yaml")
        grasp, regions = robustness._resolve(gf, None)
        P = robustness._problem(grasp, regions, 1.0)
        out.append((name, robustness._grasp_at(P, P.r0)))
    out += [(f"grasp {k}", seeded_planar_face_grasp(k)) for k in range(n_random)]
    return out


def measure(n_random: int, repeat: int) -> dict:
    """Per case: best CPU seconds of one call, and the answer (verdict, zeta*, motion, scale)."""
    from graspkit.closure import force_closure

    out = {}
    for name, grasp in cases(n_random):
        best = float("inf")
        for _ in range(repeat):
            t = time.process_time()
            res = force_closure(grasp, 1.0, random_starts=0)
            best = min(best, time.process_time() - t)
        out[name] = {"seconds": best, "force_closure": bool(res.force_closure), "marginal": bool(res.marginal),
                     "zeta_star": res.zeta_star, "motion": [float(x) for x in res.motion],
                     "scale": res.tolerance / 1e-9, "method": res.method}
    return out


def best_of(old: dict | None, run: dict) -> dict:
    """Per case the faster of two measurements (answers are deterministic: kept from the first)."""
    if old is None:
        return run
    for name, rec in old.items():
        rec["seconds"] = min(rec["seconds"], run[name]["seconds"])
    return old


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--grasps", type=int, default=50, help="number of seeded random grasps")
    ap.add_argument("--repeat", type=int, default=5, help="passes per case and round (best taken)")
    ap.add_argument("--rounds", type=int, default=3,
                    help="rounds alternating this checkout and the baseline (best over rounds: load is shared)")
    ap.add_argument("--baseline", help="a checkout whose graspkit is timed for comparison, in a subprocess")
    ap.add_argument("--json", action="store_true", help=argparse.SUPPRESS)  # the baseline subprocess
    args = ap.parse_args()
    if args.json:
        print(json.dumps(measure(args.grasps, args.repeat)))
        return
    import graspkit

    new = base = None
    for _ in range(args.rounds if args.baseline else 1):
        new = best_of(new, measure(args.grasps, args.repeat))
        if args.baseline:
            env = dict(os.environ, PYTHONPATH=str(Path(args.baseline).resolve()), OMP_NUM_THREADS="1")
            run = subprocess.run([sys.executable, __file__, "--json", "--grasps", str(args.grasps), "--repeat",
                                  str(args.repeat)], env=env, capture_output=True, text=True, check=True)
            base = best_of(base, json.loads(run.stdout))
    print(f"graspkit: {Path(graspkit.__file__).parent}" + (f"   baseline: {args.baseline}" if base else ""))
    random_names = [k for k in new if k.startswith("grasp ")]
    for name in ("wedge", "pipe"):
        line = f"{name:6s} {new[name]['seconds'] * 1e3:7.2f} ms  zeta* = {new[name]['zeta_star']:.12f}"
        if base:
            line += f"   baseline {base[name]['seconds'] * 1e3:7.2f} ms   ratio {new[name]['seconds'] / base[name]['seconds']:.3f}"
        print(line)
    if not random_names:
        return
    tot = sum(new[k]["seconds"] for k in random_names)
    line = f"{len(random_names)} random grasps: {tot * 1e3:.1f} ms in all"
    if base:
        btot = sum(base[k]["seconds"] for k in random_names)
        ratios = sorted(new[k]["seconds"] / base[k]["seconds"] for k in random_names)
        line += (f"   baseline {btot * 1e3:.1f} ms   ratio of totals {tot / btot:.3f}   per-grasp ratios: "
                 f"median {ratios[len(ratios) // 2]:.3f}, worst {ratios[-1]:.3f}")
    print(line)
    if base:
        import numpy as np

        verdicts = [k for k in new if (new[k]["force_closure"], new[k]["marginal"]) != (base[k]["force_closure"], base[k]["marginal"])]
        dz = max(abs(new[k]["zeta_star"] - base[k]["zeta_star"]) / new[k]["scale"] for k in new)
        du = max(float(np.abs(np.subtract(new[k]["motion"], base[k]["motion"])).max()) for k in new)
        print(f"answers: verdicts differ on {len(verdicts)} cases {verdicts[:5]}; max |d zeta*| / scale {dz:.1e}; "
              f"max |d motion| {du:.1e}")


if __name__ == "__main__":
    main()
