"""CPU time of the structural rho^s search (graspkit._rho_s_structural.search) against a baseline checkout.

Cases: Example 1 (the wedge) searched as ``rho_s`` does (1000 samples) and as the cold seed of Algorithm 1
does (``robustness._structural_seed``: 300 samples), the whole ``rho_s(wedge)`` (seed cache cleared), and
``--grasps`` seeded planar-face grasps (:func:`graspkit.testing.seeded_planar_face_grasp`, kappa 1, those whose
nominal grasp is force-closure: the search's data and cap captured from ``rho_s(g, 1, upper=10,
check=False)``) at 1000 and 300 samples.  Each case is timed in a subprocess per checkout (this one and
``--baseline PATH``), alternately for ``--rounds`` rounds, best of ``--repeat`` calls each (CPU time, one BLAS
thread), and the values are compared (the largest relative difference of the value and of the candidates).

Measured (aeea629 and a957e7e against 4e62191, a shared 2-core machine under heavy load, so old/new ratios swing by +-0.25
from one run to the next; about 7 minutes): the values equal bit for bit on every case, and the candidates on
all but grasp 17 s300 (its two non-best candidates, where the joint local solve abandoned them, moved by 4e-2:
a coarse batch compacted at other steps rounds the last bits of its remaining problems otherwise); two runs:
the wedge at 1000 samples 45.1 -> 32.2 and 40.2 -> 35.7 ms, at 300 35.1 -> 25.0 and 31.0 -> 26.9 ms,
rho_s(wedge) 78.9 -> 67.1 and 77.8 -> 69.5 ms, seeded grasps in total 9.87 -> 6.44 and 8.01 -> 6.43 s (old/new
1.53 and 1.24; 0.86-3.2 per case, the cases near 1 dominated by step 6's SLSQP polish, unchanged).
Alternating single runs of the wedge alone (best of 15, best of 7 runs): search(1000) 39.5 -> 30.9 ms,
search(300) 29.9 -> 23.2 ms.  (Before, 393aba9 against e68bc3a: the wedge at 1000 samples 60.2 -> 52.2 ms.)

Run:  OMP_NUM_THREADS=1 /tmp/venv/bin/python bench/bench_structural_search.py --baseline /tmp/base_s9
      [--grasps 20] [--repeat 3] [--rounds 2]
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


def _cases(n_grasps: int):
    """``(name, D, cap, kw)`` of the searches to time (kw: the keyword arguments of ``search``)."""
    import graspkit._rho_s_structural as st
    from graspkit import robustness
    from graspkit.spec import load_grasp_file
    from graspkit.testing import seeded_planar_face_grasp

    gf = load_grasp_file(str(ROOT / "examples" / "wedge.yaml"))
    grasp, regs = robustness._resolve(gf, None)
    P = robustness._problem(grasp, regs, 1.0)
    D = st.structural_data(P.r0, P.n, P.o, P.t, P.code, P.mu, P.mu_s)
    cap = 1.05 * robustness.rho_upper(P.regions) / D.L
    out = [("wedge s1000", D, cap, {"samples": 1000}), ("wedge s300", D, cap, {"samples": 300})]
    seen = []
    orig = st.search

    def grab(D_, cap_, **kw):
        seen.append((D_, cap_, kw))
        return orig(D_, cap_, **kw)

    k = 0
    st.search = grab
    try:
        while sum(1 for c in out if c[0].startswith("grasp")) < 2 * n_grasps and k < 400:
            seen.clear()
            robustness.rho_s(seeded_planar_face_grasp(k), 1.0, upper=10.0, check=False, sphere_samples=20)
            if seen:
                D_, cap_, kw = seen[0]
                for s in (1000, 300):
                    out.append((f"grasp {k} s{s}", D_, cap_, dict(kw, samples=s)))
            k += 1
    finally:
        st.search = orig
    return out, gf


def _best(f, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t = time.process_time()
        f()
        best = min(best, time.process_time() - t)
    return best


def worker(n_grasps: int, repeat: int) -> dict:
    """Times and results of every case with the graspkit on ``sys.path``."""
    import graspkit
    import graspkit._rho_s_structural as st
    from graspkit import robustness

    cases, gf = _cases(n_grasps)
    rows = {}
    for name, D, cap, kw in cases:
        res = st.search(D, cap, **kw)
        rows[name] = {"ms": 1e3 * _best(lambda: st.search(D, cap, **kw), repeat), "value": res.value,
                      "cands": [c[1] for c in res.candidates], "phi": res.phi.tolist()}

    def rho_s():
        robustness._SEED_CACHE.clear()
        return robustness.rho_s(gf)

    rows["rho_s(wedge)"] = {"ms": 1e3 * _best(rho_s, repeat), "value": rho_s().rho_s, "cands": [], "phi": []}
    return {"file": graspkit.__file__, "rows": rows}


def _run(path: Path, a) -> dict:
    env = dict(os.environ, PYTHONPATH=str(path), OMP_NUM_THREADS=os.environ.get("OMP_NUM_THREADS", "1"))
    cmd = [sys.executable, __file__, "--worker", "--grasps", str(a.grasps), "--repeat", str(a.repeat)]
    return json.loads(subprocess.run(cmd, env=env, capture_output=True, text=True, check=True, cwd="/").stdout)


def _rel(a: float, b: float) -> float:
    return 0.0 if a == b else abs(a - b) / max(abs(a), abs(b))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", required=False, help="a checkout whose graspkit is the baseline")
    ap.add_argument("--grasps", type=int, default=20, help="seeded grasps (force-closure ones, from index 0)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--rounds", type=int, default=2, help="alternate runs of each checkout")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.worker:
        print(json.dumps(worker(a.grasps, a.repeat)))
        return
    paths = {"new": ROOT} if not a.baseline else {"new": ROOT, "old": Path(a.baseline).resolve()}
    runs: dict[str, dict] = {}
    for _ in range(a.rounds):
        for key, path in paths.items():
            r = _run(path, a)
            if key not in runs:
                runs[key] = r
            else:
                for name, row in r["rows"].items():
                    runs[key]["rows"][name]["ms"] = min(runs[key]["rows"][name]["ms"], row["ms"])
    new = runs["new"]["rows"]
    old = runs["old"]["rows"] if "old" in runs else None
    print(f"new: {runs['new']['file']}" + (f"\nold: {runs['old']['file']}" if old else ""))
    dv = dc = 0.0
    tot_new = tot_old = 0.0
    for name, r in new.items():
        line = f"{name:16s} {r['ms']:8.1f} ms  value {r['value']:.12g}"
        if old is not None:
            o = old[name]
            d = _rel(r["value"], o["value"])
            c = max([_rel(x, y) for x, y in zip(r["cands"], o["cands"])] + [0.0 if len(r["cands"]) == len(o["cands"])
                                                                           else float("inf")])
            dv, dc = max(dv, d), max(dc, c)
            line += f"  | old {o['ms']:8.1f} ms  old/new {o['ms'] / r['ms']:5.2f}  value diff {d:.1e}  cands diff {c:.1e}"
            if name.startswith("grasp"):
                tot_new, tot_old = tot_new + r["ms"], tot_old + o["ms"]
        print(line)
    if old is not None:
        print(f"seeded grasps total: new {tot_new:.0f} ms, old {tot_old:.0f} ms, old/new {tot_old / tot_new:.2f}; "
              f"largest relative difference: value {dv:.1e}, candidates {dc:.1e}")


if __name__ == "__main__":
    main()
