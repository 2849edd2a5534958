"""How much Algorithm 1's value (graspkit.robustness.zeta_star, planar faces) depends on rounding and on its
sample: each seeded grasp against the same grasp given otherwise, at several radii, each call cold (the seed
cache cleared):

* ``--perturb reverse`` (default): its contacts listed in reverse order (``Grasp.permuted``).  Each contact's
  margins are computed alike, so only the sums over contacts (the SQP's subproblems, the joint solver) round
  differently;
* ``--perturb rotate``: the whole grasp rotated about the origin by a fixed generic rotation
  (``Grasp.moved``).  zeta* is invariant under it (the motion rotates with the grasp, torques about the same
  origin).  Not rounding alone: every number rounds differently, and Algorithm 1's deterministic sphere
  sample of motions (fixed in the frame) lies otherwise relative to the grasp, so its screening picks other
  starts: this measures the dependence on the sample too.

Prints every case whose two values differ by more than ``--tol`` (default 1e-7; both are attained values,
so the larger is the better lower bound of the maximum), their count, and the largest difference of all.  A local
method that ends where it is started ends at rounding-equal points from rounding-equal starts; a count above
0 with ``reverse`` measures where its decisions (which starts it abandons, which it flags stalled, which the
joint solver takes) turn on rounding.  Inside the SQP such decisions exist: a 1.5e-13 relative change of one derivative
(graspkit._alg1_planar.margin_derivatives) moved the SQP's best value on 4 of 12 captured calls (session 9,
which is why its speed-ups were kept bit for bit).

Measured (72aa95c, seeded grasps 0-59 and 100-159 at rho 0.5, 1.5, 2.5: 360 cases): reversed, every value
the same to 5.8e-12 (rounding turns no decision end to end there); rotated, the same to 3.7e-12 on 0-59 and
to 1e-7 on 100-159 except seeded grasp 157 at 2.5, where the rotated grasp reaches 1.671058693 (the stronger
search's value, bench/check_alg1_global.py) and the given one stops at 1.619800081: the rotated sample's
screening picks other starts (none the same), and one of them converges to the better maximum.

Run:  OMP_NUM_THREADS=1 .venv/bin/python bench/check_alg1_rounding.py [--grasps 0-59] [--radii 0.5,1.5,2.5]
      [--perturb reverse|rotate]
(180 cases: ~2 min on one core).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from graspkit import robustness
from graspkit.robustness import zeta_star
from graspkit.testing import seeded_planar_face_grasp



def _rotation(axis, angle: float) -> np.ndarray:
    """The rotation by ``angle`` about the unit vector along ``axis`` (Rodrigues' formula)."""
    k = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * (K @ K)


_ROTATION = _rotation([1.0, 2.0, 3.0], 0.7)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grasps", default="0-59", help="a range a-b of seeded_planar_face_grasp indices")
    ap.add_argument("--radii", default="0.5,1.5,2.5")
    ap.add_argument("--tol", type=float, default=1e-7)
    ap.add_argument("--perturb", choices=("reverse", "rotate"), default="reverse")
    a = ap.parse_args()
    lo, hi = (int(v) for v in a.grasps.split("-"))
    radii = [float(v) for v in a.radii.split(",")]
    differ, worst, n, cpu = 0, 0.0, 0, 0.0
    for i in range(lo, hi + 1):
        g = seeded_planar_face_grasp(i)
        rev = g.permuted(tuple(range(len(g.contacts)))[::-1]) if a.perturb == "reverse" else \
            g.moved(_ROTATION, np.zeros(3))
        for rho in radii:
            vals = []
            for grasp in (g, rev):
                robustness._SEED_CACHE.clear()
                t = time.process_time()
                vals.append(zeta_star(grasp, rho).zeta_star)
                cpu += time.process_time() - t
            n += 1
            d = abs(vals[0] - vals[1])
            worst = max(worst, d)
            if d > a.tol:
                differ += 1
                print(f"{i}@{rho:g}: given {vals[0]:.9f}  {a.perturb}d {vals[1]:.9f}  difference {vals[1] - vals[0]:+.2e}",
                      flush=True)
    print(f"{n} cases: the two differ by > {a.tol:g} on {differ} (largest {worst:.2e}); zeta_star CPU {cpu:.1f} s")


if __name__ == "__main__":
    main()
