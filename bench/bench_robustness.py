"""Robustness analysis of paper 003 (Algorithms 1-3) on Example 1: ratios against the paper's bisection.

Everything is measured in this one process; the baseline is the paper-style bisection of Algorithm 2
(rho^U = 4, eps_rho = 1e-4, Table 1) run with graspkit's own Algorithm 1.  Printed:

* Algorithm 1 (zeta*(4)): time per call, ratio to one bisection run, ratio to the issue's 20 ms target;
  and at rho = 4 and 2 cold (the rho-independent seeds computed in the call) and warm (reused);
* rho^s by the structural direct method (``method="direct"``, barrier gap <= 4e-9, no bisection):
  value, error against the exact 2.5, time (best and median of --repeat runs), the ratio
  bisection / direct, ratio to the 100 ms target; without --quick, the bisection to 4e-9 (equal
  accuracy: the issue's ">= 10x faster than bisection" is read there), timed in ``--equal-rounds``
  alternating rounds against the direct method with a cold seed cache (CPU time: the ratio of the
  bests and the median ratio of the rounds; the bisection both cold, its seeds computed in the call as
  the direct method's are, and warm, its seeds cached), and Brent's root finding on zeta* (the former
  direct method) for reference;
* the rho^s-kappa curve of N points (default 40; --points N) plus its kappa -> inf limit, ratio to
  the 3 s target; and the same points as independent ``rho_s`` calls (no continuation across kappa),
  the time ratio and the largest value difference;
* zeta*(3), zeta*(4) and rho^s from 20 seeds: the spreads (must be <= 1e-8);
* with ``--baseline PATH``: Algorithm 1 (zeta*(4) and zeta*(2), warm and cold) also timed with the
  graspkit found at PATH (another checkout, e.g. the code before a change), in a subprocess started
  right after this process's own measurement, and the ratios old / new.

Timings are wall-clock on a possibly shared machine; CPU times are printed beside them.

Run:  /tmp/venv/bin/python bench/bench_robustness.py [--points N] [--repeat R] [--quick] [--baseline PATH]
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
from graspkit.robustness import rho_s, rho_s_curve, zeta_star
from graspkit.spec import load_grasp_file

EX = Path(__file__).resolve().parents[1] / "examples"


def timed(f, repeat=1):
    walls, cpus = [], []
    out = None
    for _ in range(repeat):
        t, c = time.perf_counter(), time.process_time()
        out = f()
        walls.append(time.perf_counter() - t)
        cpus.append(time.process_time() - c)
    return out, min(walls), float(np.median(walls)), min(cpus)


def alg1_times(gf, repeat: int) -> dict:
    """Algorithm 1 on the wedge: best CPU times (ms) of zeta*(4) and zeta*(2), warm and cold, and values."""
    zeta_star(gf, 4.0)
    out = {}
    for rho in (4.0, 2.0):
        def cold(rho=rho):
            getattr(robustness, "_SEED_CACHE", {}).clear()
            return zeta_star(gf, rho)

        zc, _, _, cc = timed(cold, repeat=repeat)
        zw, _, _, cw = timed(lambda rho=rho: zeta_star(gf, rho), repeat=repeat)
        out[f"{rho:g}"] = {"cold_cpu_ms": cc * 1e3, "warm_cpu_ms": cw * 1e3, "zeta": zw.zeta_star}
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--points", type=int, default=40)
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--quick", action="store_true", help="skip the equal-accuracy bisection and Brent")
    ap.add_argument("--equal-rounds", type=int, default=5,
                    help="alternating rounds of the direct method and the bisection to 4e-9 (default 5)")
    ap.add_argument("--baseline", help="a checkout whose graspkit Algorithm 1 is timed for comparison")
    ap.add_argument("--alg1-json", action="store_true", help=argparse.SUPPRESS)  # the baseline subprocess
    args = ap.parse_args()
    gf = load_grasp_file(EX / "wedge.yaml")
    if args.alg1_json:
        print(json.dumps(alg1_times(gf, args.repeat)))
        return
    if args.baseline:
        new = alg1_times(gf, args.repeat)
        env = dict(os.environ, PYTHONPATH=str(Path(args.baseline).resolve()))
        run = subprocess.run([sys.executable, __file__, "--alg1-json", "--repeat", str(args.repeat)], env=env,
                             capture_output=True, text=True, check=True)
        old = json.loads(run.stdout.strip().splitlines()[-1])
        for rho in ("4", "2"):
            o, n = old[rho], new[rho]
            print(f"baseline  Alg. 1 zeta*({rho}): {args.baseline}: cold {o['cold_cpu_ms']:.1f} ms, warm "
                  f"{o['warm_cpu_ms']:.1f} ms cpu; this: cold {n['cold_cpu_ms']:.1f} ms, warm {n['warm_cpu_ms']:.1f} ms   "
                  f"old/new: cold {o['cold_cpu_ms'] / n['cold_cpu_ms']:.2f}, warm {o['warm_cpu_ms'] / n['warm_cpu_ms']:.2f}   "
                  f"|value difference| {abs(o['zeta'] - n['zeta']):.1e}")

    bis, t_bis, _, c_bis = timed(lambda: rho_s(gf, method="bisection", upper=4.0))
    print(f"baseline  bisection rho^s (eps_rho = 1e-4): {bis.rho_s:.6f}  {bis.evaluations} runs of Alg. 1  "
          f"{t_bis:.3f} s (cpu {c_bis:.3f} s)")

    z, t1, _, c1 = timed(lambda: zeta_star(gf, 4.0), repeat=3)
    print(f"Alg. 1    zeta*(4) = {z.zeta_star:.6e}  {t1 * 1e3:.1f} ms (cpu {c1 * 1e3:.1f})   ratio to bisection "
          f"{t1 / t_bis:.4f}   ratio to 20 ms target {t1 / 0.020:.2f}  (paper 1.02 s)")
    for rho in (4.0, 2.0):
        # cold: the rho-independent seeds (nominal fixed-contact optimum, structural motion) computed
        # in the call, as a first call on a grasp pays them; warm: reused from an earlier call
        def cold(rho=rho):
            getattr(robustness, "_SEED_CACHE", {}).clear()
            return zeta_star(gf, rho)

        zc, tc, mc, cc = timed(cold, repeat=args.repeat)
        zw, tw, mw, cw = timed(lambda rho=rho: zeta_star(gf, rho), repeat=args.repeat)
        print(f"Alg. 1    zeta*({rho:g}) = {zw.zeta_star:.10e}: cold best {tc * 1e3:.1f} ms (median {mc * 1e3:.1f}, "
              f"cpu {cc * 1e3:.1f}), warm best {tw * 1e3:.1f} ms (median {mw * 1e3:.1f}, cpu {cw * 1e3:.1f})   "
              f"ratio to 20 ms target: cold {tc / 0.020:.2f}, warm {tw / 0.020:.2f}")

    d, t_d, m_d, c_d = timed(lambda: rho_s(gf, method="direct", upper=4.0), repeat=args.repeat)
    print(f"direct    rho^s = {d.rho_s:.10f}  |rho^s - 2.5| = {abs(d.rho_s - 2.5):.1e}  gap {d.gap:.1e}  "
          f"certificate min zeta/scale = {d.certificate:.1e}  ({d.method}, {d.solves} SOCPs)")
    print(f"          time best {t_d * 1e3:.1f} ms, median {m_d * 1e3:.1f} ms (cpu {c_d * 1e3:.1f} ms)   "
          f"bisection (eps_rho 1e-4, 3e4 x less accurate)/direct time ratio {t_bis / t_d:.1f} (median {t_bis / m_d:.1f})   "
          f"ratio to 100 ms target {t_d / 0.1:.2f}  (paper 13.84 s)")
    print(f"          agreement with the bisection: |direct - bisection| = {abs(d.rho_s - bis.rho_s):.1e} "
          f"(bisection tolerance 1e-4)")
    if not args.quick:
        # alternating runs of both (a shared machine's load drifts), CPU time (one thread): best and median
        # ratio.  Each run of the direct method starts from a cold seed cache, as a first call on a grasp.
        # The bisection is timed both ways: cold (the cache cleared: it computes Algorithm 1's seeds, the
        # nominal test and a 300-sample structural search, once, as a first call on a grasp pays them:
        # equal standing) and warm (the seeds cached by an earlier zeta_star call: its 32 runs of
        # Algorithm 1 alone, the ratio least favourable to the direct method)
        def direct_cold():
            getattr(robustness, "_SEED_CACHE", {}).clear()
            return rho_s(gf, method="direct", upper=4.0)

        def bisection_cold():
            getattr(robustness, "_SEED_CACHE", {}).clear()
            return rho_s(gf, method="bisection", upper=4.0, tol_rho=4e-9)

        cd_, cb_, cw_ = [], [], []
        for k in range(args.equal_rounds):
            for which in ((0, 1, 2) if k % 2 == 0 else (2, 1, 0)):
                if which == 0:
                    _, _, _, c = timed(direct_cold)
                    cd_.append(c)
                elif which == 1:
                    be, _, _, c = timed(bisection_cold)
                    cb_.append(c)
                else:
                    zeta_star(gf, 4.0)  # the seeds cached (not timed)
                    bw, _, _, c = timed(lambda: rho_s(gf, method="bisection", upper=4.0, tol_rho=4e-9))
                    cw_.append(c)
        assert bw.rho_s == be.rho_s
        print(f"equal accuracy: bisection to 4e-9: rho^s = {be.rho_s:.10f}  {be.evaluations} runs; "
              f"{args.equal_rounds} alternating rounds, cpu: direct (cold) best {min(cd_) * 1e3:.1f} ms "
              f"(median {np.median(cd_) * 1e3:.1f}); the issue's target at equal accuracy: bisection/direct >= 10")
        for name, cx in (("cold (equal standing)", cb_), ("warm (its seeds cached)", cw_)):
            pair = [b_ / d_ for b_, d_ in zip(cx, cd_)]
            print(f"          bisection {name}: best {min(cx):.3f} s (median {np.median(cx):.3f})   bisection/direct: "
                  f"of the bests {min(cx) / min(cd_):.1f}, median of the rounds {np.median(pair):.1f} "
                  f"(range {min(pair):.1f}-{max(pair):.1f})")
        br, t_br, _, _ = timed(lambda: rho_s(gf, method="brent", upper=4.0))
        print(f"brent     rho^s = {br.rho_s:.10f}  {br.evaluations} runs  {t_br:.3f} s   brent/direct {t_br / t_d:.1f}")

    c, t_c, _, c_c = timed(lambda: rho_s_curve(gf, 20.0, args.points, upper=4.0))
    mono = bool(np.all(np.diff(c.rho_s) <= 1e-8))
    print(f"curve     {args.points} points + limit: {t_c:.2f} s (cpu {c_c:.2f} s)   ratio to bisection {t_c / t_bis:.2f}   "
          f"ratio to 3 s target {t_c / 3.0:.2f}   limit {c.rho_s_limit:.6f} (form closure {c.form_closure}), "
          f"non-increasing {mono}")

    # the same curve as independent rho_s calls (no continuation across kappa): what rho_s_curve did before
    def independent():
        grid = np.linspace(1.0, 20.0, args.points)
        vals = np.minimum.accumulate([rho_s(gf, float(k), upper=4.0, check=False).rho_s for k in grid])
        grasp, regs = robustness._resolve(gf)
        return vals, rho_s(robustness.frictionless_grasp(grasp), 1.0, regions=regs, upper=4.0, check=False).rho_s

    (iv, il), t_i, _, c_i = timed(independent)
    print(f"          independent points (no continuation): {t_i:.2f} s (cpu {c_i:.2f} s)   independent/curve {t_i / t_c:.2f}   "
          f"max |difference| {max(np.abs(c.rho_s - iv).max(), abs(c.rho_s_limit - il)):.1e} (points and limit)")

    for rho in (3.0, 4.0):
        vals = [zeta_star(gf, rho, seed=s).zeta_star for s in range(20)]
        print(f"20 seeds  zeta*({rho:g}): spread {max(vals) - min(vals):.2e} (must be <= 1e-8), value {vals[0]:.8e}")
    rs = [rho_s(gf, upper=4.0, seed=s).rho_s for s in range(20)]
    print(f"20 seeds  rho^s (direct): spread {max(rs) - min(rs):.2e} (deterministic sample), value {rs[0]:.10f}")
    print("Example 2 (pipe, curved surfaces): bench/bench_robustness_pipe.py (Algorithm 1, bisection and the direct method there)")


if __name__ == "__main__":
    main()
