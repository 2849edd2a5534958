"""Batched force closure (and epsilon, mu_min) against baselines and the peers, in the same run.

Grasps: the peer benchmark's recipe (``../shared/peers/dexnet_bench.py``: seeded 3- and 4-contact grasps
on a unit sphere and a 1.0 x 0.6 x 0.4 box, inward normals, mu = 0.5), plus a larger seeded batch of
4-contact grasps from the same generators (another seed) and a 100,000-grasp three-contact batch.

Baselines and peers, all timed in this run:

* ``force_closure loop``: :func:`graspkit.closure.force_closure` on one grasp at a time (exact);
* ``scipy HiGHS LP``: the peer benchmark's independent check (8-edge cones, strict-interior LP);
* the peers -- Klampt ``force_closure`` (8-edge cones), Dex-Net ``force_closure_qp`` and
  ``ferrari_canny_L1`` (PyPI graspnetapi) -- which need numpy < 2 and so cannot share this interpreter:
  ``bench/bench_batch_peers.py`` is run by the PEER interpreter (``--peer-python``, env
  ``GRASPKIT_PEER_PYTHON``, default ``/tmp/peer-venv/bin/python``; set up as in
  ``../shared/peers/README.md``) on a JSON file of the very grasps graspkit is timed on here, one
  subprocess per peer.  A missing interpreter or peer is reported and skipped.  The peer part uses
  ``--peer-n`` grasps (default 400, evenly spread over the four grasp kinds; the README's full
  2,000-grasp peer run takes ~12 minutes) and ``--peer-eps-n`` for ferrari_canny_L1 (~0.2-0.4 s each).

Agreement: graspkit's exact verdict against every peer verdict one by one, graspkit-marginal grasps
excluded.  A disagreement is explained when it can be: the peers' 8-edge cones are inscribed in the
exact cone and contain the exact cone of friction ``mu cos(pi/8)``, so a grasp that is force-closure at
``mu`` but not at ``mu cos(pi/8)`` may lose its verdict to the linearisation ("linearised cone"); a peer
that calls force closure where the exact cone does not cannot be explained by an inscribed cone: it
comes from the peer's threshold (Dex-Net: QP residual below an absolute 1e-3; Klampt: its LP tolerance)
or, if the peer's cone were circumscribed rather than inscribed, from a grasp force-closure at
``mu / cos(pi/8)``; each such case is labelled, with whether the conic reference puts the origin on the
boundary of the wrench space (|margin| <= 1e-6).

Run:  /tmp/venv/bin/python bench/bench_batch.py [--n 2000] [--random 20000] [--big 100000] [--peer-n 400]
(about a minute and a half with the peers)
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from graspkit.batch import STAGE_ORDER, STAGES, _hard_screened, as_batch, batch_force_closure
from graspkit.closure import force_closure
from graspkit.grasp import Grasp
from graspkit.metrics import epsilon, mu_min

MU = 0.5
EDGES = 8
HERE = Path(__file__).resolve().parent
PEERS = HERE.parents[1] / "shared" / "peers"
DRIVER = HERE / "bench_batch_peers.py"
README_KLAMPT_MS = 0.145


def load_recipe():
    if not (PEERS / "dexnet_bench.py").exists():
        raise SystemExit(f"{PEERS / 'dexnet_bench.py'} not found: this benchmark uses its grasp recipe")
    sys.path.insert(0, str(PEERS))
    import dexnet_bench as db  # only numpy/scipy at import time

    return db


CPU = {}  # label -> best process CPU time of the last timed() call with that label


def timed(fn, repeats=3, label=None):
    """Best wall time of ``repeats`` calls (the machine is shared: the minimum is the least disturbed);
    the best process CPU time goes to ``CPU[label]`` (less sensitive to other processes' load)."""
    best, best_cpu, out = np.inf, np.inf, None
    for _ in range(repeats):
        c0, t0 = time.process_time(), time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
        best_cpu = min(best_cpu, time.process_time() - c0)
    if label is not None:
        CPU[label] = best_cpu
    return best, out


def arrays(gs):
    return np.array([g["points"] for g in gs]), np.array([g["normals_in"] for g in gs])


def stage_report(P, N):
    b = as_batch(P, N, "hard", MU)
    _, st = _hard_screened(b.positions, b.normals, b.mu)
    cnt = np.bincount(st, minlength=len(STAGES))
    return ", ".join(f"{STAGES[i]} {100 * cnt[i] / len(st):.1f}%" for i in STAGE_ORDER + (0,) if cnt[i] or i == 0)


def run_peer(py, section, path, repeats):
    cmd = [py, str(DRIVER), "--peers", str(PEERS), "--grasps", path, "--section", section, "--repeats", str(repeats)]
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        tail = (p.stderr.strip().splitlines() or ["(no message)"])[-1]
        return None, f"{section}: FAILED (exit {p.returncode}): {tail}"
    out = json.loads(p.stdout)
    return out, f"{section}: ran in {time.perf_counter() - t0:.1f} s (peer numpy {out['numpy']}, {out.get('version')})"


def sphere_and_box(db, rng, size, m):
    """``size`` grasps of ``m`` contacts: half on the unit sphere (inward normals), half on the box of
    the peer recipe ``db`` (its sample_box)."""
    half = size // 2
    p = rng.normal(size=(half, m, 3))
    p /= np.linalg.norm(p, axis=2, keepdims=True)
    bp, bn = zip(*(db.sample_box(rng, m) for _ in range(size - half)))
    return np.concatenate([p, np.array(bp)]), np.concatenate([-p, np.array(bn)])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=2000, help="grasps of the peer recipe")
    ap.add_argument("--random", type=int, default=20000, help="size of the seeded random 4-contact batch")
    ap.add_argument("--big", type=int, default=100000, help="size of the 3-contact throughput batch")
    ap.add_argument("--loop", type=int, default=100, help="grasps for the per-grasp baselines")
    ap.add_argument("--peer-n", type=int, default=400, help="grasps for the peers (0: skip the peers)")
    ap.add_argument("--peer-eps-n", type=int, default=16, help="grasps for Dex-Net's ferrari_canny_L1")
    ap.add_argument("--peer-repeats", type=int, default=3)
    ap.add_argument("--peer-python", default=os.environ.get("GRASPKIT_PEER_PYTHON", "/tmp/peer-venv/bin/python"))
    ap.add_argument("--no-reference", action="store_true", help="skip the clarabel agreement check")
    args = ap.parse_args()
    db = load_recipe()
    global DB
    DB = db
    grasps, objects = db.build_grasps(args.n)
    print(f"grasps: {len(grasps)} from {PEERS / 'dexnet_bench.py'} (seeded), mu = {MU}; wall times, best of repeats")

    # ---------------------------------------------------------------- graspkit on the recipe
    by_m = {m: [g for g in grasps if g["n_contacts"] == m] for m in (3, 4)}
    per = {}
    for m, gs in by_m.items():
        P, N = arrays(gs)
        t_b, res = timed(lambda: batch_force_closure(P, N, "hard", MU), 5, label=m)
        per[m] = t_b / len(gs) * 1e3
        per[("cpu", m)] = CPU[m] / len(gs)
        print(f"\n{m}-contact grasps: {len(gs)}  routes {dict(zip(*np.unique(res.method, return_counts=True)))}")
        print(f"  batch_force_closure            {per[m] * 1e3:9.2f} us/grasp  (CPU {CPU[m] / len(gs) * 1e6:.2f})  "
              f"force-closure {int(res.force_closure.sum())}, marginal {int(res.marginal.sum())}")
        if m == 4:
            t_x, rx = timed(lambda: batch_force_closure(P, N, "hard", MU, exact_margin=True), 1)
            same = bool((rx.force_closure == res.force_closure).all() and (rx.marginal == res.marginal).all())
            print(f"  ... exact_margin=True (socp)   {t_x / len(gs) * 1e6:9.2f} us/grasp  same verdicts and marginal flags: {same}")
            print(f"  screen stages: {stage_report(P, N)}")
        k = min(args.loop, len(gs))
        t_fc, fcs = timed(lambda: [force_closure(Grasp.from_arrays(P[i], N[i], "hard", mu=MU)) for i in range(k)], 1)
        t_lp, lps = timed(lambda: [db.lp_strict_interior(db.own_wrenches(gs[i], 1.0))[0] for i in range(k)], 1)
        ag_fc = sum(bool(res.force_closure[i]) == f.force_closure for i, f in zip(range(k), fcs))
        ag_lp = sum(bool(res.force_closure[i]) == bool(v) for i, v in zip(range(k), lps))
        print(f"  force_closure loop (exact)     {t_fc / k * 1e6:9.2f} us/grasp  ratio {t_fc / k / (per[m] / 1e3):7.1f}x  "
              f"same verdict {ag_fc}/{k}")
        print(f"  scipy HiGHS LP (8 edges)       {t_lp / k * 1e6:9.2f} us/grasp  ratio {t_lp / k / (per[m] / 1e3):7.1f}x  "
              f"same verdict {ag_lp}/{k} (linearised cone)")

    # ---------------------------------------------------------------- a larger seeded 4-contact batch
    if args.random:
        P, N = sphere_and_box(db, np.random.default_rng(7), args.random, 4)
        t_r, res = timed(lambda: batch_force_closure(P, N, "hard", MU), 3, label="random")
        per["random"] = t_r / len(P) * 1e3
        print(f"\nseeded random batch, {len(P)} 4-contact grasps (half sphere, half box, seed 7): "
              f"{per['random'] * 1e3:.2f} us/grasp (CPU {CPU['random'] / len(P) * 1e6:.2f}); "
              f"force-closure {int(res.force_closure.sum())}, "
              f"marginal {int(res.marginal.sum())}, routes {dict(zip(*np.unique(res.method, return_counts=True)))}")
        print(f"  screen stages: {stage_report(P, N)}")

    # ---------------------------------------------------------------- 100k three-contact throughput
    if args.big:
        P, N = sphere_and_box(db, np.random.default_rng(1), args.big, 3)
        t_big, res = timed(lambda: batch_force_closure(P, N, "hard", MU), 3, label="big")
        print(f"\n{args.big} three-contact grasps (half sphere, half box): {t_big:.3f} s (CPU {CPU['big']:.3f} s)  "
              f"(target < 2 s: {'met' if t_big < 2 else 'NOT met'}; {t_big / args.big * 1e6:.2f} us/grasp)")

    # ---------------------------------------------------------------- the peers, same grasps
    if args.peer_n:
        run_peers(args, db, grasps, objects, per)

    # ---------------------------------------------------------------- agreement with the conic reference
    if not args.no_reference:
        try:
            from graspkit.testing import reference_force_closure

            t0 = time.perf_counter()
            for m, gs in by_m.items():
                P, N = arrays(gs)
                res = batch_force_closure(P, N, "hard", MU)
                cmp = dis = ref_marg = 0
                for i in range(len(gs)):
                    ref = reference_force_closure(Grasp.from_arrays(P[i], N[i], "hard", mu=MU))
                    ref_marg += ref.marginal
                    if ref.marginal or res.marginal[i]:
                        continue
                    cmp += 1
                    dis += bool(res.force_closure[i]) != ref.force_closure
                print(f"\nagreement with the exact-cone conic reference (clarabel), {m} contacts: {dis} disagreements "
                      f"in {cmp} grasps outside both marginal bands (marginal: reference {ref_marg}, graspkit "
                      f"{int(res.marginal.sum())})")
            print(f"  (reference solves: {time.perf_counter() - t0:.1f} s)")
        except ImportError as exc:  # clarabel is in the test extra
            print(f"\nagreement check SKIPPED: {exc}")

    # ---------------------------------------------------------------- mu_min
    P, N = arrays(by_m[3])
    t_mu, r = timed(lambda: mu_min(P, N, "hard", 1.0), 1)
    fin = np.isfinite(r.mu_min)
    print(f"\nmu_min, 3 contacts, {len(P)} grasps: {t_mu / len(P) * 1e3:.3f} ms/grasp "
          f"(finite {int(fin.sum())}, median {np.median(r.mu_min[fin]):.4f})")


def run_peers(args, db, grasps, objects, per):
    print(f"\npeers (same grasps, peer interpreter {args.peer_python}):")
    if not Path(args.peer_python).exists():
        print(f"  SKIPPED: {args.peer_python} not found (set up the peer venv as in {PEERS / 'README.md'}, "
              f"or pass --peer-python / GRASPKIT_PEER_PYTHON); Klampt's README figure {README_KLAMPT_MS} ms/grasp "
              f"would give {README_KLAMPT_MS / per[4]:.1f}x on the 4-contact grasps (NOT measured in this run)")
        return
    n = min(args.peer_n, len(grasps))
    ids = np.unique(np.linspace(0, len(grasps) - 1, n).round().astype(int))  # all four kinds of grasp
    sub = [grasps[i] for i in ids]
    ne = min(args.peer_eps_n, len(sub))
    eps_sub = [sub[i] for i in np.unique(np.linspace(0, len(sub) - 1, ne).round().astype(int))]
    doc = lambda gs: dict(mu=MU, grasps=[dict(id=g["id"], object=g["object"], n_contacts=g["n_contacts"],
                                              points=g["points"].tolist(), normals_in=g["normals_in"].tolist())
                                         for g in gs])
    with tempfile.TemporaryDirectory() as tmp:
        f_all, f_eps = os.path.join(tmp, "grasps.json"), os.path.join(tmp, "eps.json")
        with open(f_all, "w") as fh:
            json.dump(doc(sub), fh)
        with open(f_eps, "w") as fh:
            json.dump(doc(eps_sub), fh)
        outs = {}
        for section, path, rep in (("klampt", f_all, args.peer_repeats), ("dexnet_fc", f_all, args.peer_repeats),
                                   ("dexnet_eps", f_eps, 1)):
            outs[section], msg = run_peer(args.peer_python, section, path, rep)
            print("  " + msg)

    # graspkit on exactly these grasps (one batch per contact count), verdicts at mu and mu cos(pi/8)
    gk = {}
    for m in (3, 4):
        idx = [j for j, g in enumerate(sub) if g["n_contacts"] == m]
        P, N = arrays([sub[j] for j in idx])
        t, res = timed(lambda: batch_force_closure(P, N, "hard", MU), 5, label=("sub", m))
        inner = batch_force_closure(P, N, "hard", MU * np.cos(np.pi / EDGES))
        outer = batch_force_closure(P, N, "hard", MU / np.cos(np.pi / EDGES))
        gk[m] = dict(idx=np.array(idx), t=t / len(idx), cpu=CPU[("sub", m)] / len(idx), res=res, inner=inner,
                     outer=outer, P=P, N=N)
    n_c = {m: len(gk[m]["idx"]) for m in gk}
    print(f"  {len(sub)} grasps ({n_c[3]} with 3 contacts, {n_c[4]} with 4); graspkit on the same batches: "
          f"3 contacts {gk[3]['t'] * 1e6:.2f} us/grasp, 4 contacts {gk[4]['t'] * 1e6:.2f} us/grasp "
          f"(the full recipe batches above: {per[3] * 1e3:.2f} and {per[4] * 1e3:.2f})")

    for section, label in (("klampt", "Klampt force_closure (8 edges)"), ("dexnet_fc", "Dex-Net force_closure_qp")):
        out = outs.get(section)
        if out is None:
            continue
        sec = np.array(out["seconds_per_grasp"])
        cpu = np.array(out["cpu_seconds_per_grasp"])
        verdict = np.array(out["values"]) > 0.5
        for m in (3, 4):
            t_peer, c_peer = sec[gk[m]["idx"]].mean(), cpu[gk[m]["idx"]].mean()
            full = per[m] / 1e3
            print(f"  {label:32s} {m} contacts: {t_peer * 1e3:.4f} ms/grasp (CPU {c_peer * 1e3:.4f}) -> graspkit "
                  f"{t_peer / full:.1f}x faster on the full {m}-contact recipe batch (CPU {c_peer / per[('cpu', m)]:.1f}x), "
                  f"{t_peer / gk[m]['t']:.1f}x on a batch of just these {len(gk[m]['idx'])} (CPU {c_peer / gk[m]['cpu']:.1f}x)")
        agreement(label, verdict, gk)

    out = outs.get("dexnet_eps")
    if out is not None:
        t_peer = np.array(out["seconds_per_grasp"]).mean()
        ts = []
        for g in eps_sub:  # graspkit epsilon, one call per grasp (batches of one: the worst case)
            t, _ = timed(lambda: epsilon(g["points"][None], g["normals_in"][None], "hard", MU, num_edges=EDGES), 3)
            ts.append(t)
        t_one = float(np.mean(ts))
        t_bat = 0.0
        for m in (3, 4):  # and as batches (one per contact count)
            sel = [g for g in eps_sub if g["n_contacts"] == m]
            if sel:
                P, N = arrays(sel)
                t, _ = timed(lambda: epsilon(P, N, "hard", MU, num_edges=EDGES), 3)
                t_bat += t
        t_bat /= len(eps_sub)
        print(f"  Dex-Net ferrari_canny_L1 ({len(eps_sub)} grasps, {EDGES} edges): {t_peer * 1e3:.1f} ms/grasp; graspkit "
              f"epsilon {t_one * 1e3:.3f} ms/grasp one per call -> {t_peer / t_one:.0f}x, {t_bat * 1e3:.3f} ms/grasp "
              f"batched -> {t_peer / t_bat:.0f}x (pyhull self-test: {out.get('pyhull_selftest')})")


DB = None  # the peer recipe module (dexnet_bench), set by main()
REF_MARGINS: list[float] = []  # conic-reference margins of the grasps a peer wrongly calls force-closure


def _why_peer_fc(P, N):
    """A peer calls force closure where the exact cone does not: inscribed cones cannot do that, so it is
    the peer's threshold; say whether the origin lies on the wrench space's boundary (reference ~0)."""
    try:
        from graspkit.testing import reference_force_closure
    except ImportError:
        return "peer FC, exact not FC (clarabel missing: no further diagnosis)"
    ref = reference_force_closure(Grasp.from_arrays(P, N, "hard", mu=MU))
    REF_MARGINS.append(ref.margin)
    if abs(ref.margin) <= 1e-6:
        return "peer threshold on a boundary grasp (peer FC; exact: not FC, conic reference margin ~0)"
    lp_fc = DB.lp_strict_interior(DB.own_wrenches(dict(points=P, normals_in=N), 1.0))[0]
    return ("unexplained: peer FC, exact not FC off the boundary, scipy 8-edge LP "
            + ("FC" if lp_fc else "not FC either") + " (a peer tolerance or defect)")


def agreement(label, verdict, gk):
    """One-by-one agreement of a peer's verdicts with graspkit's exact ones, with reasons."""
    agree = total = 0
    reasons = collections.Counter({"linearised cone (FC at mu, not at mu cos(pi/8))": 0,
               "peer threshold/tolerance (FC even at mu cos(pi/8))": 0,
               "peer FC within the band of a circumscribed cone (FC at mu/cos(pi/8))": 0,
               "peer threshold on a boundary grasp (peer FC; exact: not FC, conic reference margin ~0)": 0,
               })
    for m, d in gk.items():
        res, inner, outer = d["res"], d["inner"], d["outer"]
        for j, i in enumerate(d["idx"]):
            if res.marginal[j]:
                continue
            total += 1
            ours, theirs = bool(res.force_closure[j]), bool(verdict[i])
            if ours == theirs:
                agree += 1
            elif ours:
                key = ("peer threshold/tolerance (FC even at mu cos(pi/8))" if inner.force_closure[j]
                       else "linearised cone (FC at mu, not at mu cos(pi/8))")
                reasons[key] += 1
            elif outer.force_closure[j]:
                reasons["peer FC within the band of a circumscribed cone (FC at mu/cos(pi/8))"] += 1
            else:
                reasons[_why_peer_fc(d["P"][j], d["N"][j])] += 1
    n_marg = sum(int(d["res"].marginal.sum()) for d in gk.values())
    if REF_MARGINS:
        ms = ", ".join(f"{x:.2e}" for x in REF_MARGINS)
        reasons[f"(reference margins s* of the peer-FC/exact-not-FC grasps: {ms})"] = len(REF_MARGINS)
        REF_MARGINS.clear()
    why = "; ".join(f"{k}: {v}" for k, v in reasons.items() if v) or "none"
    print(f"    agreement with graspkit's exact verdict: {agree}/{total} (graspkit-marginal excluded: {n_marg}); "
          f"disagreements: {why}")


if __name__ == "__main__":
    main()
