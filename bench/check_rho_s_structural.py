"""Audit of the structural direct rho^s on planar faces: is the returned value ever too high?

For each seeded grasp (:func:`graspkit.testing.seeded_planar_face_grasp`, a bare grasp: every contact on the
unbounded plane through it, ``upper = 10``) and kappa, printed as one JSON line:

* ``plain``: ``rho_s(g, kappa, upper=10, check=False)`` (the structural search alone) and its CPU time
  (``--samples N``: with ``sphere_samples=N`` instead of the default 1000, also for ``checked``);
* ``checked``: ``rho_s(g, kappa, upper=10)`` (the default: with the Algorithm 1 check at 0.999 rho^s on planar
  faces, ``RhoSResult.checked``), its time, ``check_zeta`` and ``check_rounds`` (absent on a checkout without it);
* ``alg1``: the independent check of the plain value: Algorithm 1 ``zeta_star(g, 0.999 * plain, kappa)``
  with the placement it returns re-evaluated by :func:`graspkit.testing.attained_zeta` (``alg1_attained``,
  the min over the contacts divided by the scale); ``alg1_attained >= 0`` is an explicit consistent motion
  and placement below the plain value: the plain value is too high (by at least 0.1%);
* ``dense`` (with ``--dense N``): ``rho_s(..., sphere_samples=N, check=False)``, a denser search;
* ``rotated`` (with ``--rotations K``): the plain search on K rotated copies of the grasp (rho^s is invariant,
  the sample is fixed in the grasp's frame: other samples of the same problem).

A final summary line counts the cases where the plain (and the checked) value is too high: Algorithm 1 finds
an attained consistent motion at 0.999 of it, or the dense search or a rotated copy is lower by more than ``1e-7``
relative.

Measured (fe90d9a + the check; CPU on a shared machine): seeded grasps 0-99, 42 with rho^s > 0 at kappa 1, 23 at
kappa 2.  Default search (1000 samples): too high in none, by Algorithm 1 at 0.999 rho^s or against 5000 samples
(equal to 1e-7 on all 65); the check passes in one round on all, values unchanged, at a median 1.8x (kappa 1,
+0.42 s, at most +0.90 s) and 1.3x (kappa 2) the search's CPU.  ``--rotations 3`` (kappa 1): no rotated copy lower.
Grasps 100-199 at kappa 1 (47 with rho^s > 0, ``--rotations 2``): none too high; the check passes in one round on
all, a median 2.1x (+0.49 s, at most +1.65 s).  With ``--samples 300``: grasp 59 too high (1.2291539; Algorithm 1
attains a consistent placement at 0.999 of it and still at 0.98, 1.2046); checked: 1.1916282 in 2 rounds.

Measured (2cc4ebd-19b4ce8, the checked value only, grasps 0-599 at kappa 1 and 2, 391 with rho^s > 0): the check failed on
3 (grasps 234, 415, 445 at kappa 1), each now answered by the branch and bound fallback of
graspkit.robustness._planar_check_fallback: 234 0.9733 -> 0.7255513 (three hard contacts on the rotation axis;
the search alone 2.044 at 1000 and at 5000 samples), 415 4.6004 -> 3.5784, 445 unchanged (certified >= 3.2299),
at 13-37 s each.  Default value against ``certify=1e-3`` on grasps 0-99 at kappa 1 (42 with rho^s > 0): equal
to 1e-6 on all (bracket closed on 39; on grasps 7, 68, 80 the budget of 60,000 SOCPs left it 0.1-0.6 % wide);
at kappa 2 (23 with rho^s > 0) equal on all, bracket closed on 22.
The search's step 6 (c) (graspkit._rho_s_structural: pair axes leaning far from their chord, three or more
hard contacts on the axis) answers all three itself, checked in one round: 234 0.7255513043 (1.5 s instead of
13.8 s), 415 3.5784110316 (1.8 s instead of 30.3 s), 445 3.2545458781 (2.2 s instead of 20.5 s; below the
search's 3.2545500730 that the fallback kept, above its certified 3.2299).  Every other value of grasps 0-199 at
kappa 1 and 2 and 200-449 at kappa 1 is the same to 1.2e-9 (bit for bit but two pair-axis minima, 150 and 183
at kappa 1, lower by 3e-10 and 1.1e-9).
300 samples against 1000 (checked): equal to 1e-7 on 599 of 600 cases of grasps 0-299, and 234 is equal with the
fallback; on grasps 300-599, 445 at kappa 1 is 6.9e-5 higher, 5 more cases take the fallbacks (Brent's method,
the branch and bound), and the total CPU is 9 % higher although the median case is 1.26x faster: the default
stays 1000.

Run:  PYTHONPATH=. /tmp/venv/bin/python bench/check_rho_s_structural.py [--grasps 0-99] [--kappa 1 2]
      [--dense 5000] [--no-checked] > audit.jsonl
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from graspkit._wrench_sets import wrench_terms
from graspkit.robustness import rho_s, zeta_star
from graspkit.testing import attained_zeta, random_rotation, seeded_planar_face_grasp

UPPER = 10.0


def _timed(f):
    """``f()`` and its CPU time (s; the machine may be shared, wall times are noisy)."""
    t = time.process_time()
    out = f()
    return out, time.process_time() - t


def _scale(g, kappa: float) -> float:
    """The scale of zeta (the largest contact normal wrench, :func:`graspkit.closure.wrench_terms`)."""
    return float(wrench_terms(g.reduced(kappa)).scale)


def audit_case(index: int, kappa: float, dense: int | None, checked: bool, samples: int = 1000,
               rotations: int = 0) -> dict:
    g = seeded_planar_face_grasp(index)
    row: dict = {"grasp": index, "kappa": kappa}
    plain, row["plain_s"] = _timed(lambda: rho_s(g, kappa, upper=UPPER, check=False, sphere_samples=samples))
    row["plain"] = plain.rho_s
    row["plain_note"] = plain.note
    if checked:
        chk, row["checked_s"] = _timed(lambda: rho_s(g, kappa, upper=UPPER, sphere_samples=samples))
        row["checked"] = chk.rho_s
        for name in ("checked", "check_zeta", "check_rounds"):
            if hasattr(chk, name):
                row["flag" if name == "checked" else name] = getattr(chk, name)
        if chk.motion is not None:
            row["checked_attained"] = float(attained_zeta(g, chk.motion, chk.worst_contacts, kappa).min()
                                            / _scale(g, kappa))
    if 0.0 < plain.rho_s < UPPER and math.isfinite(plain.rho_s):
        z, row["alg1_s"] = _timed(lambda: zeta_star(g, 0.999 * plain.rho_s, kappa))
        row["alg1"] = z.zeta_star / _scale(g, kappa)
        row["alg1_attained"] = float(attained_zeta(g, z.motion, z.worst_contacts, kappa).min() / _scale(g, kappa))
        if z.zeta_star >= 0.0:  # how far down a consistent motion exists: Algorithm 1 at lower radii
            lo = 0.999 * plain.rho_s
            for f in (0.99, 0.98, 0.95, 0.9, 0.8):
                zz = zeta_star(g, f * plain.rho_s, kappa)
                if zz.zeta_star < 0.0:
                    break
                lo = f * plain.rho_s
            row["consistent_at"] = lo
    if dense:
        d, row["dense_s"] = _timed(lambda: rho_s(g, kappa, upper=UPPER, sphere_samples=dense, check=False))
        row["dense"] = d.rho_s
    if rotations and plain.rho_s > 0.0:
        # rho^s is invariant under rigid motions, the search's sample is not (it lives in the grasp's frame)
        rng = np.random.default_rng(1000 + index)
        row["rotated"] = [rho_s(g.moved(random_rotation(rng), np.zeros(3)), kappa, upper=UPPER,
                                sphere_samples=samples, check=False).rho_s for _ in range(rotations)]
    return row


def _indices(spec: str) -> list[int]:
    out: list[int] = []
    for part in spec.split(","):
        a, _, b = part.partition("-")
        out += list(range(int(a), int(b or a) + 1))
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--grasps", default="0-99", help="indices, e.g. 0-99 or 3,17,59")
    ap.add_argument("--kappa", type=float, nargs="+", default=[1.0])
    ap.add_argument("--dense", type=int, default=None, help="also a search with this many sphere samples")
    ap.add_argument("--no-checked", action="store_true", help="skip the default (checked) rho_s")
    ap.add_argument("--samples", type=int, default=1000, help="sphere_samples of the plain and checked searches")
    ap.add_argument("--rotations", type=int, default=0, help="also the plain search on this many rotated copies")
    args = ap.parse_args()
    high_plain, high_checked, dense_lower, rotated_lower, n = [], [], [], [], 0
    for kappa in args.kappa:
        for i in _indices(args.grasps):
            row = audit_case(i, kappa, args.dense, not args.no_checked, args.samples, args.rotations)
            print(json.dumps(row), flush=True)
            n += 1
            if row.get("alg1_attained", -1.0) >= 0.0:
                high_plain.append((i, kappa, row["plain"], row.get("consistent_at")))
                if "checked" in row and row["checked"] > row["consistent_at"] * (1 + 1e-9):
                    high_checked.append((i, kappa, row["checked"]))
            if "dense" in row and row["dense"] < row["plain"] * (1 - 1e-7):
                dense_lower.append((i, kappa, row["plain"], row["dense"]))
            if row.get("rotated") and min(row["rotated"]) < row["plain"] * (1 - 1e-7):
                rotated_lower.append((i, kappa, row["plain"], min(row["rotated"])))
    print(json.dumps({"cases": n, "plain_too_high_alg1": high_plain, "checked_too_high": high_checked,
                      "dense_lower": dense_lower, "rotated_lower": rotated_lower}))


if __name__ == "__main__":
    main()
