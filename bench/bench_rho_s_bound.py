"""Certified bracket of the structural rho^s (graspkit._rho_s_bound.certify) against the structural search.

For Example 1 (the wedge) and the seeded random planar-face grasps of tests/test_rho_s_structural.py, in
this one process: the structural search (the baseline: st.search at its defaults, uncertified), then the
branch and bound at several relative tolerances (seeded with the search's direction, as the caller would
run it), each with its bracket, SOCPs solved, time and the time ratio to the search.  A run that hits
its budget (--max-solves) prints converged = False and its honest bracket.

With --step6 it times instead, in this one process, the search without and with its step 6 (the
degenerate pair-axis candidates and the polish, ``polish_starts``), best of --repeat, with both values
and the time ratio (the wedge must keep its value and about its time).

Run:  /tmp/venv/bin/python bench/bench_rho_s_bound.py [--rtols 1e-2,1e-3,1e-4] [--grasps 7,12,17,23]
      [--max-solves 40000] [--repeat 1] [--step6]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from graspkit import _rho_s_bound as bd
from graspkit import _rho_s_structural as st
from graspkit.contact_regions import contact_regions
from graspkit.robustness import _problem
from graspkit.spec import load_grasp_file
from graspkit.testing import seeded_planar_face_grasp

from _timing import best_cpu

EX = Path(__file__).resolve().parents[1] / "examples"


def best_of(f, repeat):
    """Best wall time of ``repeat`` calls (see ``_timing.best_cpu``)."""
    return best_cpu(f, repeat, clock=time.perf_counter)


def cases(indices):
    gf = load_grasp_file(EX / "wedge.yaml")
    yield "wedge", gf.require_grasp("robustness"), contact_regions(gf), 4.0
    for k in indices:
        g = seeded_planar_face_grasp(k)
        yield f"grasp {k}", g, contact_regions(g), 10.0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rtols", default="1e-2,1e-3,1e-4")
    ap.add_argument("--grasps", default="7,12,17,23", help="indices of graspkit.testing.seeded_planar_face_grasp")
    ap.add_argument("--max-solves", type=int, default=40000)
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--step6", action="store_true", help="time the search without / with its step 6")
    args = ap.parse_args()
    if args.step6:
        return step6(args)
    rtols = [float(r) for r in args.rtols.split(",")]
    idx = [int(k) for k in args.grasps.split(",")] if args.grasps else []
    for name, g, regions, upper in cases(idx):
        P = _problem(g, regions, 1.0)
        D = st.structural_data(P.r0, P.n, P.o, P.t, P.code, P.mu, P.mu_s)
        cap = 1.05 * upper / D.L
        base, t0 = best_of(lambda: st.search(D, cap), args.repeat)
        print(f"{name} (m = {D.m}): search {base.value:.7f}  {base.solves} SOCPs  {t0 * 1e3:.1f} ms (baseline)")
        for rtol in rtols:
            res, t1 = best_of(lambda: bd.certify(D, cap, rtol=rtol, max_solves=args.max_solves, seeds=base.phi[None]),
                              args.repeat)
            print(f"   rtol {rtol:7.0e}: [{res.lower:.7f}, {res.upper:.7f}]  rel. gap {res.gap / res.upper:.1e}  "
                  f"converged {res.converged!s:5}  {res.solves:6d} SOCPs  depth {res.levels:2d}  {t1:7.2f} s  "
                  f"ratio {t1 / t0:7.1f}")


def step6(args) -> None:
    idx = [int(k) for k in args.grasps.split(",")] if args.grasps else []
    for name, g, regions, upper in cases(idx):
        P = _problem(g, regions, 1.0)
        D = st.structural_data(P.r0, P.n, P.o, P.t, P.code, P.mu, P.mu_s)
        cap = 1.05 * upper / D.L
        a, ta = best_of(lambda: st.search(D, cap, polish_starts=False), args.repeat)
        b, tb = best_of(lambda: st.search(D, cap), args.repeat)
        print(f"{name:9} (m = {D.m}): without step 6 {a.value:.10f} {ta * 1e3:7.1f} ms   with {b.value:.10f} "
              f"{tb * 1e3:7.1f} ms   ratio {tb / ta:5.2f}")


if __name__ == "__main__":
    main()
