"""Peer driver for ``bench/bench_batch.py``: runs INSIDE the peer interpreter (numpy < 2).

Not part of graspkit and not imported by it.  It imports the peers (Klampt's ``force_closure``,
Dex-Net's ``PointGraspMetrics3D`` from PyPI ``graspnetapi``) through the loaders of
``../shared/peers/dexnet_bench.py`` (path given by ``--peers``), times them on the grasps of a JSON
file written by ``bench_batch.py`` (the very same arrays graspkit is timed on) and writes per-grasp
verdicts and timings as JSON to stdout.  One section per process, so that a crash of one peer
(native code) cannot take the other peer's results with it.

    PEER_PYTHON bench/bench_batch_peers.py --peers DIR --grasps IN.json --section klampt|dexnet_fc|dexnet_eps
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import sys
import time

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--peers", required=True, help="directory holding dexnet_bench.py")
    ap.add_argument("--grasps", required=True, help="JSON list of {id, object, n_contacts, points, normals_in}")
    ap.add_argument("--section", required=True, choices=("klampt", "dexnet_fc", "dexnet_eps"))
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    sys.path.insert(0, args.peers)
    import dexnet_bench as db

    with open(args.grasps) as fh:
        data = json.load(fh)
    grasps = [dict(g, points=np.array(g["points"], float), normals_in=np.array(g["normals_in"], float))
              for g in data["grasps"]]
    mu = float(data["mu"])
    if mu != db.MU:
        raise SystemExit(f"mu {mu} differs from the peer recipe's {db.MU}")
    out = dict(section=args.section, numpy=np.__version__, repeats=args.repeats, n=len(grasps))
    if args.section == "klampt":
        kl = db.load_klampt()
        if kl is None:
            raise SystemExit("klampt is not importable in this interpreter")
        rows = [db.klampt_rows(g) for g in grasps]
        calls = [lambda r=r: kl.force_closure(r) for r in rows]
        out["edges"] = db.NUM_EDGES
        out["version"] = db._ver("klampt")
    else:
        peer = db.load_peer()
        if args.section == "dexnet_eps":
            out["pyhull_selftest"] = db.pyhull_selftest(peer)
        AdapterObject, _ = db.make_adapters(peer)
        meshes = {"sphere": db._Mesh([0, 0, 0], [-db.SPHERE_R] * 3, [db.SPHERE_R] * 3),
                  "box": db._Mesh([0, 0, 0], -db.BOX_HALF, db.BOX_HALF)}
        arrays = [db.peer_arrays(peer, AdapterObject, meshes[g["object"]], g)[:3] for g in grasps]
        if args.section == "dexnet_fc":
            calls = [lambda a=a: peer.PGM.force_closure_qp(*a, params=db._Params(1.0)) for a in arrays]
        else:
            ts = {"sphere": db.dexnet_default_torque_scaling([db.SPHERE_R] * 3),
                  "box": db.dexnet_default_torque_scaling(db.BOX_HALF)}
            calls = [lambda a=a, g=g: peer.PGM.ferrari_canny_L1(*a, params=db._Params(ts[g["object"]]))
                     for a, g in zip(arrays, grasps)]
        out["version"] = db._ver("graspnetAPI")
    times = np.empty((args.repeats, len(calls)))
    cpu = np.empty((args.repeats, len(calls)))
    values = [None] * len(calls)
    with contextlib.redirect_stdout(io.StringIO()), db._silence_fd(1), db._silence_fd(2):
        for rep in range(args.repeats):
            for i, call in enumerate(calls):
                c0, t0 = time.process_time(), time.perf_counter()
                v = call()
                times[rep, i] = time.perf_counter() - t0
                cpu[rep, i] = time.process_time() - c0
                values[i] = v
    out["ids"] = [g["id"] for g in grasps]
    out["values"] = [float(v) for v in values]
    out["seconds_per_grasp"] = np.median(times, axis=0).tolist()  # per grasp: median over repeats (wall)
    out["cpu_seconds_per_grasp"] = np.median(cpu, axis=0).tolist()  # the same in process CPU time
    out["mean_ms_per_repeat"] = (1e3 * times.mean(axis=1)).tolist()
    json.dump(out, sys.stdout)


if __name__ == "__main__":
    main()
