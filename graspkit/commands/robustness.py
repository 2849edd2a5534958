"""``graspkit robustness FILE``: force closure under friction and position uncertainty (paper 003).

* ``--rho R [--kappa K] [--certify]``: Algorithm 1, zeta*(rho, kappa), verdict, motion u*, worst contacts
  (``--certify``, planar faces: the verdict proven, see :mod:`graspkit._alg1_certificate`, and a positive
  zeta* bracketed, :mod:`graspkit._alg1_value_bound`);
* ``--rho-s [--kappa K] [--method direct|bisection|brent]``: Algorithm 2, rho^s (and the bisection table;
  ``direct`` is the structural method on planar faces, with the consistent motion and contacts at rho^s);
* ``--curve [--kappa-max K] [--points N]``: Algorithm 3, the rho^s-kappa curve and its kappa -> inf
  limit (form closure); progress on stderr.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from ..cli import add_file_argument, add_json_flag, emit, load, subcommand
from ..errors import SpecError


def _configure(p: argparse.ArgumentParser) -> None:
    add_file_argument(p)
    add_json_flag(p)
    mode = p.add_mutually_exclusive_group(required=True)
    mode.add_argument("--rho", type=float, metavar="R", help="radius of the contact regions (Algorithm 1)")
    mode.add_argument("--rho-s", action="store_true", help="the largest radius keeping force closure (Algorithm 2)")
    mode.add_argument("--curve", action="store_true", help="the rho^s-kappa curve (Algorithm 3)")
    p.add_argument("--kappa", type=float, default=1.0, metavar="K", help="friction reduction rate >= 1 (default 1)")
    p.add_argument("--method", choices=("direct", "bisection", "brent"), default="direct",
                   help="Algorithm 2 method (default direct; brent: root finding on zeta*, also the fallback on curved surfaces)")
    p.add_argument("--certify", type=float, nargs="?", const=1e-2, default=None, metavar="RTOL",
                   help="planar faces: with --rho-s a certified bracket of rho^s to this relative tolerance "
                        "(default 1e-2; branch and bound, seconds); with --rho a proven verdict (the branch and "
                        "bound at this resolution) and, where zeta* > 0, its value bracketed to it")
    p.add_argument("--upper", type=float, default=None, metavar="R", help="upper end of the rho^s search (default rho_U)")
    p.add_argument("--kappa-max", type=float, default=20.0, metavar="K", help="largest kappa of the curve (default 20)")
    p.add_argument("--points", type=int, default=40, metavar="N", help="points of the curve (default 40)")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="seed of the extra random starts (default 0)")
    p.add_argument("--plot", default=None, metavar="PATH", help="write a figure (needs the plot extra)")


@subcommand("robustness", "force closure under friction and contact-position uncertainty (paper 003)", _configure)
def _run(args: argparse.Namespace) -> int:
    from .. import robustness as rb
    from ..contact_regions import contact_regions, rho_upper

    gf = load(args.file)
    gf.require_grasp("robustness")
    units = gf.units or "length units"
    regs = contact_regions(gf)
    rU = rho_upper(regs)
    doc: dict[str, Any] = {"source": gf.source, "units": gf.units, "rho_U": rU}
    if args.certify is not None and args.curve:
        raise SpecError(f"certify: only with --rho or --rho-s, got --curve --certify {args.certify:g}")
    if args.rho is not None:
        res = rb.zeta_star(gf, args.rho, args.kappa, seed=args.seed, certify=args.certify)
        doc.update(res.to_dict())
        verdict = "marginal (not force-closure)" if res.marginal else ("force-closure" if res.force_closure else "not force-closure")
        lines = [
            f"{gf.source}: {verdict} for every placement within rho = {args.rho:g} {units} (kappa = {args.kappa:g})",
            f"  zeta*  = {res.zeta_star:.6e}   (force-closure iff < 0)",
            "  u*     = [" + ", ".join(f"{v:.6g}" for v in res.motion) + "]   [epsilon; phi]",
            f"  binding contacts: {list(res.binding)}",
        ]
        lines += [f"  r{i + 1}* = [" + ", ".join(f"{v:.4f}" for v in r) + "]" for i, r in enumerate(res.worst_contacts)]
        if args.certify is not None:
            lines.append(f"  verdict {'proven' if res.verdict_certified else 'NOT proven'}: {res.certificate}")
            if res.value_certified is not None:
                lines.append(f"  certified: {res.zeta_star:.9e} <= zeta* <= {res.zeta_upper:.9e}"
                             + ("" if res.value_certified else
                                f" (budget reached before the relative tolerance {args.certify:g})"))
        if args.plot:
            from ..plotting.robustness import plot_regions

            plot_regions(res, regs, gf.object).savefig(args.plot)
    elif args.rho_s:
        res = rb.rho_s(gf, args.kappa, method=args.method, upper=args.upper, seed=args.seed, certify=args.certify)
        doc.update(res.to_dict())
        curved = any(getattr(r, "kind", "") == "surface" for r in regs)
        if res.method != "direct":
            how = f"{res.evaluations} runs of Algorithm 1"
        elif any(getattr(r, "kind", "") == "edge" for r in regs):
            how = "exact: the pure torques the wrench polytope reaches"
        elif curved:
            how = f"{res.solves} local solves" + (f", contacts at rest {[i + 1 for i in res.rest]}" if res.rest else "")
        else:
            how = f"{res.solves} convex solves over rotation directions"
        lines = [f"{gf.source}: rho^s = {res.rho_s:.6f} {units} (kappa = {args.kappa:g}, {res.method}, {how})"]
        if res.motion is not None and not res.limited_by_rho_U:
            lines.append("  u at rho^s = [" + ", ".join(f"{v:.6g}" for v in res.motion) + "]   [epsilon; phi]")
            lines += [f"  r{i + 1} = [" + ", ".join(f"{v:.4f}" for v in r) + "]" for i, r in enumerate(res.worst_contacts)]
        if args.certify is not None:
            lines.append(f"  certified: {res.lower_bound:.6f} <= rho^s <= {res.rho_s:.6f} {units}"
                         + ("" if res.certified else f" (budget reached before the relative tolerance {args.certify:g})"))
        if res.limited_by_rho_U:
            lines.append(f"  limited by rho_U = {res.upper:.6g}: still force-closure there")
        if res.note:
            lines.append(f"  note: {res.note}")
        if args.plot:
            import numpy as np

            from ..plotting.robustness import plot_zeta_rho

            hi = res.upper if np.isfinite(res.upper) else 2.0 * max(res.rho_s, 1e-3)  # a planar grasp on lines
            curve = rb.zeta_rho_curve(gf, np.linspace(0.0, hi, 17), args.kappa, seed=args.seed)
            plot_zeta_rho(curve, res).savefig(args.plot)
    else:
        if args.points < 1:
            raise SpecError(f"--points: must be >= 1, got {args.points}")

        def progress(k: int, n: int, kappa: float, value: float) -> None:
            print(f"graspkit: rho_s curve {k}/{n}: kappa = {kappa:.4g}, rho_s = {value:.6g}", file=sys.stderr, flush=True)

        res = rb.rho_s_curve(gf, args.kappa_max, args.points, upper=args.upper, progress=progress,
                             method=args.method, seed=args.seed)
        doc.update(res.to_dict())
        lines = [f"{gf.source}: rho^s-kappa curve, {len(res.kappa)} points"]
        lines += [f"  kappa = {k:9.4g}   rho_s = {r:.6f}" + ("   (carried over from a smaller kappa: rho^s does not grow with kappa)" if c else "")
                  for k, r, c in zip(res.kappa, res.rho_s, res.carried)]
        lines.append(f"  kappa -> inf: rho_s = {res.rho_s_limit:.6f} ({'form-closure' if res.form_closure else 'not form-closure'})")
        if args.plot:
            from ..plotting.robustness import plot_rho_kappa

            plot_rho_kappa(res).savefig(args.plot)
    emit(args, doc, lines)
    return 0
