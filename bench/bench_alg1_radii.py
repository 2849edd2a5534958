"""Algorithm 1 of paper 003 on Example 1 (the wedge) at every radius of a grid, not only at rho = 4.

bench/bench_robustness.py times zeta*(4) and zeta*(2), the radii of the paper's printed values.  The
cost of one run depends on the radius: where the SQP does not converge (a non-smooth optimum, or a
start it cannot abandon) the joint solver runs after it, and near rho^s the SQP can crawl (on the
wedge at rho 2.6: 52 iterations, the active set found one contact at a time).  This script prints, for every radius of ``--radii`` (default
0.1, 0.2, ..., 4.0), the best CPU time of ``--repeat`` warm calls (the rho-independent seeds reused,
as in a zeta*-rho curve) and of cold calls (``--cold``: the seeds computed in the call), the value and
the local solver used, then the median, the 90th percentile and the maximum over the grid and how many
radii are within the issue's 20 ms target.

With ``--baseline PATH`` the same grid is timed with the graspkit at PATH (another checkout) in a
subprocess started right after this process's own run, and the old / new ratios and the largest value
difference are printed.

Run:  OMP_NUM_THREADS=1 .venv/bin/python bench/bench_alg1_radii.py [--repeat R] [--cold] [--baseline PATH]
(one BLAS thread: with numpy's threads the CPU times of these small problems swing by +-30 %).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from _timing import best_cpu
from graspkit import robustness
from graspkit.robustness import zeta_star
from graspkit.spec import load_grasp_file

EX = Path(__file__).resolve().parents[1] / "examples"


def sweep(radii, repeat: int, cold: bool) -> list[dict]:
    """Per radius: best warm (and cold) CPU ms, value and method."""
    gf = load_grasp_file(EX / "wedge.yaml")
    zeta_star(gf, 1.0)  # the seeds, for the warm calls
    rows = []
    for rho in radii:
        res, warm = best_cpu(lambda: zeta_star(gf, rho), repeat)
        row = {"rho": rho, "warm_ms": warm * 1e3, "zeta": res.zeta_star, "method": res.method}
        if cold:
            def run_cold():
                getattr(robustness, "_SEED_CACHE", {}).clear()
                return zeta_star(gf, rho)

            row["cold_ms"] = best_cpu(run_cold, repeat)[1] * 1e3
        rows.append(row)
    return rows


def summary(rows: list[dict], key: str) -> str:
    t = np.array([r[key] for r in rows])
    return (f"{key}: median {np.median(t):.1f} ms, 90th percentile {np.percentile(t, 90):.1f}, max {t.max():.1f} "
            f"(rho = {rows[int(t.argmax())]['rho']:g}); within 20 ms at {int((t <= 20.0).sum())} of {len(t)} radii")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--radii", default="0.1:4.0:0.1", help="start:stop:step (inclusive) or a comma list")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--cold", action="store_true", help="also time cold calls (seeds computed in the call)")
    ap.add_argument("--baseline", help="a checkout whose graspkit is timed on the same grid")
    ap.add_argument("--json", action="store_true", help=argparse.SUPPRESS)  # the baseline subprocess
    a = ap.parse_args()
    if ":" in a.radii:
        lo, hi, step = (float(v) for v in a.radii.split(":"))
        radii = [round(float(r), 10) for r in np.arange(lo, hi + 0.5 * step, step)]
    else:
        radii = [float(v) for v in a.radii.split(",")]
    rows = sweep(radii, a.repeat, a.cold)
    if a.json:
        print(json.dumps(rows))
        return
    old = None
    if a.baseline:
        env = dict(os.environ, PYTHONPATH=str(Path(a.baseline).resolve()))
        cmd = [sys.executable, __file__, "--radii", a.radii, "--repeat", str(a.repeat), "--json"] + (["--cold"] if a.cold else [])
        old = json.loads(subprocess.run(cmd, env=env, capture_output=True, text=True, check=True).stdout)
    for k, r in enumerate(rows):
        line = f"rho {r['rho']:4.2f}  zeta* {r['zeta']:+.10f}  warm {r['warm_ms']:6.1f} ms"
        if "cold_ms" in r:
            line += f"  cold {r['cold_ms']:6.1f} ms"
        line += f"  {r['method']}"
        if old is not None:
            o = old[k]
            line += f"   | baseline warm {o['warm_ms']:6.1f} ms (old/new {o['warm_ms'] / r['warm_ms']:.2f})" \
                    f"  zeta* diff {r['zeta'] - o['zeta']:+.1e}"
        print(line)
    print(summary(rows, "warm_ms"))
    if a.cold:
        print(summary(rows, "cold_ms"))
    if old is not None:
        print("baseline " + summary(old, "warm_ms"))
        tot_new, tot_old = sum(r["warm_ms"] for r in rows), sum(o["warm_ms"] for o in old)
        print(f"total warm: {tot_new:.0f} ms, baseline {tot_old:.0f} ms, old/new {tot_old / tot_new:.2f}; "
              f"largest |zeta* diff| {max(abs(r['zeta'] - o['zeta']) for r, o in zip(rows, old)):.1e}")


if __name__ == "__main__":
    main()
