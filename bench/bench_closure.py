"""Force-closure test on paper 003's examples: graspkit against a local-NLP baseline, same process.

The baseline is what paper 003 did (a local nonlinear-programming solve of eq. 40, here scipy's SLSQP
on the epigraph form from a random unit start).  It reports, per example:

* the fraction of single SLSQP starts that reach graspkit's global zeta* (to 1e-6),
* the time of one graspkit call and of one SLSQP start, and their ratio,
* graspkit's spread of zeta* over 20 seeds.

Run:  .venv/bin/python bench/bench_closure.py   (about 10 s)
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
from scipy.optimize import minimize

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from conftest import pipe_grasp, wedge_grasp  # noqa: E402

from graspkit._wrench_sets import wrench_terms  # noqa: E402
from graspkit.closure import force_closure  # noqa: E402


def slsqp_once(terms, rng):
    w = terms.c.shape[1]
    u0 = rng.normal(size=w)
    u0 /= np.linalg.norm(u0)
    x0 = np.r_[u0, terms.h(u0)]
    r = minimize(
        lambda x: -x[-1],
        x0,
        jac=lambda x: np.r_[np.zeros(w), -1.0],
        method="SLSQP",
        constraints=[
            {"type": "ineq", "fun": lambda x: terms.margins(x[:-1]) - x[-1]},
            {"type": "eq", "fun": lambda x: x[:-1] @ x[:-1] - 1.0},
        ],
        options={"ftol": 1e-15, "maxiter": 500},
    )
    u = r.x[:-1] / np.linalg.norm(r.x[:-1])
    return float(terms.h(u))


def main(repeats: int = 20) -> None:
    for name, grasp in (("wedge (Example 1)", wedge_grasp()), ("pipe (Example 2)", pipe_grasp())):
        force_closure(grasp)  # warm up
        t0 = time.perf_counter()
        for _ in range(repeats):
            res = force_closure(grasp)
        t_gk = (time.perf_counter() - t0) / repeats
        spread = np.ptp([force_closure(grasp, seed=s).zeta_star for s in range(20)])
        terms = wrench_terms(grasp)
        rng = np.random.default_rng(0)
        t0 = time.perf_counter()
        vals = np.array([slsqp_once(terms, rng) for _ in range(repeats)])
        t_nlp = (time.perf_counter() - t0) / repeats
        hit = np.mean(vals >= res.zeta_star - 1e-6)
        print(f"{name}: zeta* = {res.zeta_star:.10f}  bracket = [{res.bracket[0]:.6g}, {res.bracket[1]:.6g}]")
        print(f"  graspkit: {1e3 * t_gk:.1f} ms per call, spread over 20 seeds {spread:.1e}")
        print(f"  SLSQP single start: {1e3 * t_nlp:.1f} ms, reaches the global maximum in {100 * hit:.0f}% of starts,"
              f" best {vals.max():.10f}, worst {vals.min():.6f}")
        print(f"  ratio graspkit / one SLSQP start: {t_gk / t_nlp:.2f}")


if __name__ == "__main__":
    main()
