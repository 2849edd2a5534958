"""How precisely ``_rho_s_structural.search`` determines its answer: the same problem with the contacts listed
in reverse order (mathematically identical, only the rounding changes), with whichever graspkit is on
PYTHONPATH.  Printed per case of bench/bench_seeds.py: the relative changes of value, eps and phi.

At a smooth minimum of v(phi) the value is quadratic in phi, so a change of rounding moves phi and eps by
about sqrt(machine epsilon) times the scale while the value stays to ~1e-16: this is the floor for
comparing two implementations (bench_seeds.py --baseline) on eps and phi.

Run:  PYTHONPATH=/tmp/old_main /tmp/venv/bin/python bench/check_search_rounding.py
"""

from __future__ import annotations

import dataclasses
import importlib.util
from pathlib import Path

import numpy as np


def main() -> None:
    spec = importlib.util.spec_from_file_location("bench_seeds", Path(__file__).with_name("bench_seeds.py"))
    bs = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bs)
    from graspkit import _rho_s_structural as st

    for name, D, cap, kw, _ in bs._cases():
        r = st.search(D, cap, **kw)
        p = np.arange(D.m)[::-1]  # its own inverse
        fields = {f: getattr(D, f)[p] for f in ("n", "o", "t", "R0", "mu", "soc_mu_s", "lin_mu_s", "spin_lin")}
        if D.rays is not None:
            fields["rays"] = D.rays[:, p]
        if getattr(D, "frow", None) is not None:  # the friction screen's rows name their contacts
            fields["frow"] = p[D.frow]
        r2 = st.search(dataclasses.replace(D, **fields), cap, **kw)
        print(f"{name:12s} value {abs(r.value - r2.value) / r.value:.1e}  "
              f"eps {np.abs(r.eps - r2.eps).max() / np.abs(r.eps).max():.1e}  phi {np.abs(r.phi - r2.phi).max():.1e}")


if __name__ == "__main__":
    main()
