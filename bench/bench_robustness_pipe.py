"""Algorithm 1 (and 2) of paper 003 on Example 2, the L-shaped pipe (curved contact regions).

Everything is measured in this one process; ratios are against baselines run here:

* baseline A: the force-closure test of the pipe at its nominal contacts (``closure.force_closure``:
  zeta*(0), the fixed-contact problem, certified);
* baseline B: zeta*(4) of Example 1 (the wedge, planar faces).

Printed: Algorithm 1 at rho = 3 (ms per call, best of --repeat), warm (its rho-independent nominal seed
cached by an earlier call on the pipe) and cold (the seed cache cleared: computed in the call, as a first
call on a grasp pays it), their ratios to A and B and to the issue's 60 ms target (the paper took 1.52 s); with --baseline, also ``rho_s(pipe)`` with its defaults (the direct
method, upper = rho_U, checked by Algorithm 1); the spread of zeta*(3) over 20 seeds; with --bisection, the
paper's bisection (rho^U = 3, eps_rho = 1e-4, Table 2; the paper took 24.81 s) and the direct method
(graspkit._rho_s_curved: no bisection; by default checked by one run of Algorithm 1 at 0.999 rho^s,
and without that check; best of --repeat), their times, the ratio bisection/direct (the issue's target: >= 10, and direct <= 300 ms) and the values; with --brent
also Brent's method on zeta*(rho) (method="brent").

With ``--baseline PATH`` the same measurements (Algorithm 1 at rho = 3, and with --bisection the direct
rho^s with and without its check) are also made with the graspkit found at PATH (another checkout, e.g.
the code before a change) in a subprocess started right after this process's own, and the ratios
old / new and the value differences are printed (CPU times beside wall-clock: the machine may be shared).

Run:  /tmp/venv/bin/python bench/bench_robustness_pipe.py [--repeat N] [--bisection] [--brent] [--baseline PATH]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from graspkit import robustness
from graspkit.closure import force_closure
from graspkit.robustness import rho_s, zeta_star
from graspkit.spec import load_grasp_file

EX = Path(__file__).resolve().parents[1] / "examples"


def timed(f, repeat=1):
    best, out = np.inf, None
    for _ in range(repeat):
        t = time.perf_counter()
        out = f()
        best = min(best, time.perf_counter() - t)
    return out, best


def timed_cpu(f, repeat=1):
    """(result, best wall-clock s, best CPU s) over ``repeat`` runs."""
    best, cpu, out = np.inf, np.inf, None
    for _ in range(repeat):
        t, c = time.perf_counter(), time.process_time()
        out = f()
        best, cpu = min(best, time.perf_counter() - t), min(cpu, time.process_time() - c)
    return out, best, cpu


def cold_zeta_star(grasp, rho):
    """zeta_star with the rho-independent seed cache cleared (the seeds computed in the call)."""
    getattr(robustness, "_SEED_CACHE", {}).clear()
    return zeta_star(grasp, rho)


def compared_times(pipe, repeat: int, bisection: bool) -> dict:
    """The measurements compared with --baseline: {name: (value, wall ms, cpu ms)}."""
    zeta_star(pipe, 3.0)  # warm up imports and caches
    out = {}
    z, t, c = timed_cpu(lambda: zeta_star(pipe, 3.0), repeat)
    out["zeta*(3)"] = (z.zeta_star, t * 1e3, c * 1e3)
    z, t, c = timed_cpu(lambda: cold_zeta_star(pipe, 3.0), repeat)
    out["zeta*(3), cold"] = (z.zeta_star, t * 1e3, c * 1e3)
    # the standalone direct rho^s, the target (<= 300 ms; this session's goal <= 200 ms): the
    # defaults (upper = rho_U, Algorithm 1's check on), and at upper = 3 with and without the check
    d, t, c = timed_cpu(lambda: rho_s(pipe), repeat)
    out["rho_s(pipe)"] = (d.rho_s, t * 1e3, c * 1e3)
    if bisection:
        d, t, c = timed_cpu(lambda: rho_s(pipe, method="direct", upper=3.0), repeat)
        out["direct rho^s"] = (d.rho_s, t * 1e3, c * 1e3)
        d, t, c = timed_cpu(lambda: rho_s(pipe, method="direct", upper=3.0, check=False), repeat)
        out["direct rho^s, no check"] = (d.rho_s, t * 1e3, c * 1e3)
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--bisection", action="store_true")
    ap.add_argument("--brent", action="store_true")
    ap.add_argument("--baseline", help="a checkout whose graspkit is timed for comparison")
    ap.add_argument("--compared-json", action="store_true", help=argparse.SUPPRESS)  # the baseline subprocess
    args = ap.parse_args()
    pipe = load_grasp_file(EX / "pipe.yaml")
    if args.compared_json:
        print(json.dumps(compared_times(pipe, args.repeat, args.bisection)))
        return
    if args.baseline:
        new = compared_times(pipe, args.repeat, args.bisection)
        env = dict(os.environ, PYTHONPATH=str(Path(args.baseline).resolve()))
        cmd = [sys.executable, __file__, "--compared-json", "--repeat", str(args.repeat)] + (["--bisection"] if args.bisection else [])
        run = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True, cwd="/")
        old = json.loads(run.stdout.strip().splitlines()[-1])
        for name, (vn, tn, cn) in new.items():
            vo, to, co = old[name]
            print(f"baseline    {name:24s} {args.baseline}: {to:8.1f} ms (cpu {co:8.1f})   this: {tn:8.1f} ms "
                  f"(cpu {cn:8.1f})   old/new {to / tn:5.2f} (cpu {co / cn:5.2f})   |value difference| {abs(vo - vn):.1e}")
    wedge = load_grasp_file(EX / "wedge.yaml")
    zeta_star(pipe, 3.0)  # warm up imports and caches

    _, tA = timed(lambda: force_closure(pipe.grasp), args.repeat)
    _, tB = timed(lambda: zeta_star(wedge, 4.0), args.repeat)
    print(f"baseline A  pipe force_closure (zeta*(0)): {tA * 1e3:7.1f} ms")
    print(f"baseline B  wedge zeta*(4): {tB * 1e3:7.1f} ms")
    z, t1 = timed(lambda: zeta_star(pipe, 3.0), args.repeat)
    print(f"Alg. 1      pipe zeta*(3) = {z.zeta_star:.10f}: warm {t1 * 1e3:7.1f} ms   ratio to A {t1 / tA:.2f}   "
          f"to B {t1 / tB:.2f}   to the 60 ms target {t1 / 0.060:.2f}   (paper 1.52 s)")
    zc, tc = timed(lambda: cold_zeta_star(pipe, 3.0), args.repeat)
    print(f"Alg. 1      pipe zeta*(3) = {zc.zeta_star:.10f}: cold {tc * 1e3:7.1f} ms   ratio to A {tc / tA:.2f}   "
          f"to B {tc / tB:.2f}   to the 60 ms target {tc / 0.060:.2f}")
    vals = [zeta_star(pipe, 3.0, seed=s).zeta_star for s in range(20)]
    print(f"20 seeds    zeta*(3): spread {max(vals) - min(vals):.2e} (must be <= 1e-8)")
    if args.bisection:
        b, tb = timed(lambda: rho_s(pipe, method="bisection", upper=3.0))
        print(f"bisection   rho^s = {b.rho_s:.6f}  bracket ({b.bracket[0]:.6f}, {b.bracket[1]:.6f})  "
              f"{b.evaluations} runs of Alg. 1  {tb:.2f} s   ratio to A {tb / tA:.0f}   (paper 24.81 s)")
        d, td = timed(lambda: rho_s(pipe, method="direct", upper=3.0), args.repeat)
        print(f"direct      rho^s = {d.rho_s:.10f}  ({d.method}; contacts at rest {list(d.rest)}; "
              f"{d.solves} local solves)  {td * 1e3:.0f} ms (best of {args.repeat})   "
              f"bisection/direct {tb / td:.0f}   to the 300 ms target {td / 0.300:.2f}")
        d0, td0 = timed(lambda: rho_s(pipe, method="direct", upper=3.0, check=False), args.repeat)
        print(f"direct, no Algorithm 1 check: rho^s = {d0.rho_s:.10f}  {td0 * 1e3:.0f} ms   bisection/direct {tb / td0:.0f}   "
              f"to the 300 ms target {td0 / 0.300:.2f}")
        print(f"            direct - bisection midpoint = {d.rho_s - b.rho_s:+.2e} (bisection tolerance 1e-4); "
              f"attained: min zeta_i / scale = {d.certificate:.1e}")
    if args.brent:
        r, tr = timed(lambda: rho_s(pipe, method="brent", upper=3.0))
        print(f"brent       rho^s = {r.rho_s:.10f}  {r.evaluations} runs of Alg. 1  {tr:.2f} s   "
              f"(Alg. 1 falls short near rho^s, so its root is high by {r.rho_s - d.rho_s:.1e})"
              if args.bisection else f"brent       rho^s = {r.rho_s:.10f}  {tr:.2f} s")

if __name__ == "__main__":
    main()
