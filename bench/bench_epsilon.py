"""Ferrari-Canny epsilon (graspkit.metrics.epsilon) against a bare scipy ConvexHull in the same run.

Grasps: the peer benchmark's recipe (``../shared/peers/dexnet_bench.py``: seeded 3- and 4-contact
grasps on a unit sphere and a box, inward normals, mu = 0.5), loaded as in ``bench_batch.py``.

For each grasp both sides use the same linearised wrenches (8-edge cones, graspkit's default torque
centre and scale, :func:`graspkit.metrics.primitive_wrenches`):

* ``graspkit``: :func:`graspkit.metrics.epsilon` on the whole batch (wrenches built inside the timed
  call; signed: minus the exact distance when the origin is outside);
* ``scipy ConvexHull``: one ``ConvexHull(W)`` per grasp with scipy's default options, epsilon =
  ``-max(b)`` over the facets (the peer README's "bare qhull epsilon"; wrench building not timed).

The ratio against Dex-Net's ``ferrari_canny_L1`` uses the 209 ms/grasp of the peers' README (measured
on a machine of this kind, NOT in this run: the peer needs numpy < 2 and its own environment).

Agreement: on every grasp where the bare hull puts the origin inside (or on the boundary), graspkit's
epsilon must equal ``-max(b)`` to 1e-9; where it is outside, graspkit's epsilon is minus the Euclidean
distance, which is at most minus the baseline's (its nearest separating facet plane is closer).

Run:  /tmp/venv/bin/python bench/bench_epsilon.py [--n 2000] [--gws L1] [--repeats 3]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from graspkit.batch import as_batch
from graspkit.metrics import HULL_TOL, epsilon, primitive_wrenches

MU = 0.5
K = 8
DEXNET_README_MS = 209.0
PEERS = Path(__file__).resolve().parents[2] / "shared" / "peers"


def load_recipe():
    if not (PEERS / "dexnet_bench.py").exists():
        raise SystemExit(f"{PEERS / 'dexnet_bench.py'} not found: this benchmark uses its grasp recipe")
    sys.path.insert(0, str(PEERS))
    import dexnet_bench as db  # only numpy/scipy at import time

    return db.build_grasps


def wrenches(P: np.ndarray, N: np.ndarray) -> list[np.ndarray]:
    """graspkit's L1 wrench sets of every grasp (default centre and torque scale)."""
    b = as_batch(P, N, "hard", MU)
    out = []
    for k in range(b.n):
        c = b.positions[k].mean(axis=0)
        ts = 1.0 / np.linalg.norm(b.positions[k] - c, axis=1).max()
        out.append(np.vstack(primitive_wrenches(b.positions[k], b.normals[k], b.models, b.mu[k], b.mu_spin[k],
                                                K, c, ts)))
    return out


def best_of(fn, repeats: int) -> tuple[float, object]:
    """Shortest wall time of ``repeats`` calls (seconds) and the last result."""
    best, out = np.inf, None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def bare_hull(W: np.ndarray) -> float:
    try:
        return float(-ConvexHull(W).equations[:, -1].max())
    except QhullError:  # flat wrench set: no hull (graspkit reports it as degenerate)
        return float("nan")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=2000, help="grasps of the peer recipe")
    ap.add_argument("--repeats", type=int, default=3, help="timed runs (the best is reported)")
    ap.add_argument("--gws", choices=("L1", "Linf"), default="L1")
    args = ap.parse_args()
    grasps, _ = load_recipe()(args.n)
    print(f"grasps: {len(grasps)} from dexnet_bench.py (seeded), mu = {MU}, {K}-edge cones, gws {args.gws}")
    print("peer Dex-Net ferrari_canny_L1: not run here (needs numpy < 2); its README figure is 209 ms/grasp")
    for m in (3, 4):
        sel = [g for g in grasps if g["n_contacts"] == m]
        if args.gws == "Linf":
            sel = sel[:40]
        P = np.array([g["points"] for g in sel])
        N = np.array([g["normals_in"] for g in sel])
        t, res = best_of(lambda: epsilon(P, N, "hard", MU, num_edges=K, gws=args.gws), args.repeats)
        ours = t / len(sel) * 1e3
        if args.gws == "Linf":
            print(f"\n{m} contacts, {len(sel)} grasps: graspkit epsilon Linf {ours:.3f} ms/grasp "
                  f"(no baseline for Linf here)")
            continue
        Ws = wrenches(P, N)
        t, base = best_of(lambda: np.array([bare_hull(W) for W in Ws]), args.repeats)
        bare = t / len(sel) * 1e3
        fast_rejected = 0
        for W in Ws:
            try:
                eq = ConvexHull(W, qhull_options="Q0").equations
                viol = ((eq[:, :-1] @ W.T).max(axis=1) + eq[:, -1]).max()
                fast_rejected += int(viol > HULL_TOL * max(1.0, np.abs(W).max()))
            except QhullError:
                fast_rejected += 1
        flat = np.isnan(base)
        inside = ~flat & (base >= -1e-9)
        outside = ~flat & ~inside
        diff = np.abs(res.epsilon[inside] - base[inside])
        outside_ok = bool(np.all(res.epsilon[outside] <= base[outside] + 1e-12))
        fc = np.flatnonzero(res.epsilon > 0)  # force-closure (origin interior): every one needs a hull
        t, _ = best_of(lambda: epsilon(P[fc], N[fc], "hard", MU, num_edges=K), args.repeats)
        ours_fc = t / max(len(fc), 1) * 1e3
        t, _ = best_of(lambda: [bare_hull(Ws[i]) for i in fc], args.repeats)
        bare_fc = t / max(len(fc), 1) * 1e3
        print(f"\n{m} contacts, {len(sel)} grasps:")
        print(f"  graspkit epsilon      {ours:8.3f} ms/grasp  (best of {args.repeats}, batch call)")
        print(f"  scipy ConvexHull      {bare:8.3f} ms/grasp  (best of {args.repeats}; same run, same wrenches, default options)")
        print(f"  ratio                 {bare / ours:8.2f}x faster than the bare hull")
        print(f"  vs Dex-Net 209 ms     {DEXNET_README_MS / ours:8.0f}x  (README figure, not measured in this run)")
        print(f"  force-closure only    {ours_fc:8.3f} ms/grasp graspkit, {bare_fc:.3f} bare hull ({len(fc)} grasps; "
              f"{DEXNET_README_MS / ours_fc:.0f}x vs the 209 ms README figure, "
              f"{438 / ours_fc:.0f}x vs its README 438 ms on force-closure grasps)")
        print(f"  agreement: {int(inside.sum())} inside/boundary grasps, max |diff| {diff.max() if diff.size else 0:.2e}"
              f" (required <= 1e-9); {int(outside.sum())} outside, signed distance <= -facet distance: "
              f"{'yes' if outside_ok else 'NO'}; unmerged hull rejected (fallback to merging) on {fast_rejected}; "
              f"{int(flat.sum())} flat (qhull fails; graspkit degenerate: {int(res.degenerate[flat].sum())})")


if __name__ == "__main__":
    main()
