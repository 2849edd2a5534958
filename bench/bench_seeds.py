"""The rho-independent seeds of Algorithm 1 on planar faces, old code against new in one run.

Times (best CPU of --repeat) and results of

* ``_rho_s_structural.search`` (the structural seed and the core of the direct rho^s) on Example 1
  (the wedge, with the cap of ``robustness._structural_seed``, and with the cap and tau_min of
  ``rho_s(upper=4)`` at its default tolerance 4e-9 and at 1e-10) and on the seeded random grasps of
  tests/test_rho_s_bound.py (DENSE, caps 1.05 * 10 / L); and the whole ``rho_s(wedge, upper=4)``
  ("rho_s-direct": its value and unit motion);
* ``closure.force_closure`` (the nominal seed) on the same grasps;

with ``--baseline PATH`` the same measurements are made with the graspkit at PATH in a subprocess
started right after this one's, and printed side by side: time ratios old / new and the largest
relative differences of value, eps, phi (search) and of zeta*, the margins and the verdict
(force_closure).

Run:  PYTHONPATH=. /tmp/venv/bin/python bench/bench_seeds.py [--repeat R] [--baseline PATH] [--cases NAME ...]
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

EX = Path(__file__).resolve().parents[1] / "examples"
GRASPS = (7, 12, 17, 20, 22, 23, 24, 28, 29, 30, 31, 33, 35, 37, 39)


def _cases():
    from graspkit import robustness as R
    from graspkit import _rho_s_structural as st
    from graspkit.contact_regions import contact_regions
    from graspkit.spec import load_grasp_file
    from graspkit.testing import seeded_planar_face_grasp

    gr, regs = R._resolve(load_grasp_file(EX / "wedge.yaml"))
    P = R._problem(gr, regs, 1.0)
    D = st.structural_data(P.r0, P.n, P.o, P.t, P.code, P.mu, P.mu_s)
    rho_U = R.rho_upper(P.regions)
    def tau_rho(tol):  # the barrier weight rho_s(..., tol_rho=tol) asks of the search
        return min(1e-6, max(1e-13, tol / (2.0 * D.nu * D.L)))

    out = [("wedge-seed", D, 1.05 * rho_U / D.L, {}, R._grasp_at(P, P.r0)),
           ("wedge-rho_s", D, 1.05 * 4.0 / D.L, {"tau_min": tau_rho(4e-9)}, None),  # rho_s(upper=4) default
           ("wedge-tight", D, 1.05 * 4.0 / D.L, {"tau_min": tau_rho(1e-10)}, None)]
    for i in GRASPS:
        g = seeded_planar_face_grasp(i)
        P = R._problem(g, contact_regions(g), 1.0)
        D = st.structural_data(P.r0, P.n, P.o, P.t, P.code, P.mu, P.mu_s)
        out.append((f"grasp{i}", D, 1.05 * 10.0 / D.L, {}, R._grasp_at(P, P.r0)))
    return out


def measure(repeat: int, only: list[str] | None = None) -> dict:
    from graspkit import _rho_s_structural as st
    from graspkit.closure import force_closure

    res = {}
    for name, D, cap, kw, grasp in _cases():
        if only and name not in only:
            continue
        best = np.inf
        for _ in range(repeat):
            c = time.process_time()
            r = st.search(D, cap, **kw)
            best = min(best, time.process_time() - c)
        row = {"search_ms": best * 1e3, "value": r.value, "eps": list(map(float, r.eps)),
               "phi": list(map(float, r.phi)), "refined": bool(r.refined)}
        if grasp is not None:
            best = np.inf
            for _ in range(repeat):
                c = time.process_time()
                f = force_closure(grasp, 1.0)
                best = min(best, time.process_time() - c)
            row.update(fc_ms=best * 1e3, fc=bool(f.force_closure), zeta=float(f.zeta_star),
                       margins=list(map(float, f.contact_margins)), motion=list(map(float, f.motion)))
        res[name] = row
    if not only or "rho_s-direct" in only:  # the whole direct rho^s on the wedge (upper = 4, default tolerance)
        from graspkit.robustness import rho_s
        from graspkit.spec import load_grasp_file

        gf = load_grasp_file(EX / "wedge.yaml")
        best = np.inf
        for _ in range(repeat):
            c = time.process_time()
            r = rho_s(gf, upper=4.0)
            best = min(best, time.process_time() - c)
        res["rho_s-direct"] = {"search_ms": best * 1e3, "value": r.rho_s, "eps": list(map(float, r.motion[:3])),
                               "phi": list(map(float, r.motion[3:])), "refined": not r.note}
    return res


def _rel(a, b) -> float:
    a, b = np.atleast_1d(np.asarray(a, float)), np.atleast_1d(np.asarray(b, float))
    if not (np.isfinite(a).all() and np.isfinite(b).all()):
        return 0.0 if np.array_equal(a, b) else np.inf
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--baseline", help="a checkout whose graspkit is measured too (subprocess)")
    ap.add_argument("--cases", nargs="*", help="only these cases (wedge-seed, wedge-rho_s, grasp7, ...)")
    ap.add_argument("--json", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.json:
        print(json.dumps(measure(args.repeat, args.cases)))
        return
    new = measure(args.repeat, args.cases)
    old = None
    if args.baseline:
        env = dict(os.environ, PYTHONPATH=str(Path(args.baseline).resolve()))
        run = subprocess.run([sys.executable, __file__, "--json", "--repeat", str(args.repeat)] +
                             (["--cases", *args.cases] if args.cases else []), env=env,
                             capture_output=True, text=True, check=True)
        old = json.loads(run.stdout.strip().splitlines()[-1])
    tot = {"so": 0.0, "sn": 0.0, "fo": 0.0, "fn": 0.0}
    worst = {"search": 0.0, "fc": 0.0}
    for name, n in new.items():
        line = f"{name:12s} search {n['search_ms']:7.1f} ms  value {n['value']:.12g}"
        if "fc_ms" in n:
            line += f"  | force_closure {n['fc_ms']:6.1f} ms zeta* {n['zeta']:.12g}"
        if old is not None:
            o = old[name]
            ds = max(_rel(n["value"], o["value"]), _rel(n["eps"], o["eps"]), _rel(n["phi"], o["phi"]))
            worst["search"] = max(worst["search"], ds)
            tot["so"] += o["search_ms"]
            tot["sn"] += n["search_ms"]
            line += f"\n{'':12s} old {o['search_ms']:7.1f} ms  old/new {o['search_ms'] / n['search_ms']:.2f}  rel diff {ds:.1e}"
            if "fc_ms" in n:
                df = max(_rel(n["zeta"], o["zeta"]), _rel(n["margins"], o["margins"]))
                if n["fc"] != o["fc"]:
                    df = np.inf
                worst["fc"] = max(worst["fc"], df)
                tot["fo"] += o["fc_ms"]
                tot["fn"] += n["fc_ms"]
                line += f"  | fc old {o['fc_ms']:6.1f} ms old/new {o['fc_ms'] / n['fc_ms']:.2f} rel diff {df:.1e}"
        print(line)
    if old is not None:
        print(f"total search old {tot['so']:.1f} ms new {tot['sn']:.1f} ms old/new {tot['so'] / tot['sn']:.2f};  "
              f"force_closure old {tot['fo']:.1f} ms new {tot['fn']:.1f} ms old/new {tot['fo'] / tot['fn']:.2f}")
        print(f"largest relative difference: search (value, eps, phi) {worst['search']:.1e}, "
              f"force_closure (zeta*, margins; inf = verdict changed) {worst['fc']:.1e}")


if __name__ == "__main__":
    main()
