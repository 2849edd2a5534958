"""``graspkit forces``: least-friction equilibrium forces (Demmel & Lafferriere 1989, paper 002).

::

    graspkit forces FILE [--per-contact] [--grip G] [--json] [--plot PATH]

Three planar contacts: the section-6 Procedure (generalized eigenvalue problem, eqs. 8, 10, 11).
Three spatial non-collinear contacts: the plane reduction of section 7.1.  Any other number of
contacts: bisection on mu with linear programs (:func:`graspkit.forces.least_friction`).
``--per-contact`` uses each contact's ``mu`` as its coefficient beta_i (section 7.2, eq. 15): the
result is the least common factor k and the grasp holds iff k <= 1.  Without it the result is the
least common friction coefficient mu*, and the grasp holds iff mu* <= the smallest contact mu.
Frictionless contacts keep zero friction (their forces along the normal); mu* is then the least
friction of the others.  ``mu_star`` is null (JSON) / "none" (text) when no equilibrium exists at
any friction.
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from ..cli import add_file_argument, add_json_flag, emit, load, subcommand
from ..errors import SpecError


def _configure(p: argparse.ArgumentParser) -> None:
    add_file_argument(p)
    add_json_flag(p)
    p.add_argument("--per-contact", action="store_true",
                   help="use each contact's mu as its own coefficient (section 7.2): report the least common factor k")
    p.add_argument("--grip", type=float, default=1.0, metavar="G", help="grip strength: force magnitudes sum to G (default 1)")
    p.add_argument("--plot", default=None, metavar="PATH", help="write a figure (planar grasps; needs the plot extra)")


def _fmt(v: Any) -> str:
    return "[" + ", ".join(f"{0.0 if abs(x) < 5e-13 else x:.6g}" for x in np.asarray(v, dtype=float)) + "]"


@subcommand("forces", "least-friction equilibrium forces (Demmel & Lafferriere): mu*, forces, concurrency point", _configure)
def _forces(args: argparse.Namespace) -> int:
    from ..forces import least_friction, three_finger_forces, three_finger_spatial

    if not np.isfinite(args.grip) or args.grip <= 0:
        raise SpecError(f"--grip: must be > 0, got {args.grip!r}")
    gf = load(args.file)
    grasp = gf.require_grasp("forces")
    P, N = grasp.positions, grasp.normals
    mus = np.array([c.mu for c in grasp.contacts], dtype=float)
    weights = None
    if args.per_contact:
        bad = np.nonzero(mus <= 0)[0]
        if len(bad):
            raise SpecError(f"{gf.source}: contacts[{int(bad[0])}].mu: --per-contact needs mu > 0 at every contact, got 0")
        weights = mus
    frictionless = np.array([not c.model.has_friction for c in grasp.contacts])
    if frictionless.any() and weights is None:
        weights = np.where(frictionless, 0.0, 1.0)  # frictionless contacts push along the normal
    m, dim = P.shape
    point = direction = None
    case = None
    if dim == 2 and m == 3 and not frictionless.any():
        res = three_finger_forces(P, N, weights=weights, grip=args.grip)
        method = "section 6 Procedure (eigenvalue problem eq. 8)"
        point, direction, case = res.point, res.direction, res.case
    elif dim == 3 and m == 3 and weights is None and not frictionless.any() and np.linalg.norm(np.cross(P[1] - P[0], P[2] - P[0])) > 1e-9 * np.ptp(P) ** 2:
        res = three_finger_spatial(P, N, grip=args.grip)
        method = "section 7.1 plane reduction, bisection with exact planar LPs"
        case = "floor" if res.exists and res.detail.get("floor_contacts") else ("spatial" if res.exists else "none")
    else:
        res = least_friction(P, N, weights=weights, grip=args.grip)
        method = res.method
        case = ("lp" if res.exists else "none")
    mu = res.mu_star
    if args.per_contact:
        holds = mu is not None and mu <= 1.0 + 1e-9
    else:
        fr = mus[~frictionless]
        holds = mu is not None and (len(fr) == 0 or mu <= float(np.min(fr)) * (1 + 1e-9))
    doc: dict[str, Any] = {
        "source": gf.source,
        "units": gf.units,
        "mu_star": mu,
        "exists": mu is not None,
        "quantity": "least common factor k (friction beta_i k)" if args.per_contact else "least friction coefficient",
        "holds": bool(holds),
        "case": case,
        "forces": None if res.forces is None else res.forces.tolist(),
        "grip": args.grip,
        "grip_forces": None if res.forces is None else res.grip_forces.tolist(),
        "point": None if point is None else list(map(float, point)),
        "direction": None if direction is None else list(map(float, direction)),
        "contact_mu": mus.tolist(),
        "method": method,
    }
    what = "k" if args.per_contact else "mu*"
    if mu is None:
        lines = [f"{gf.source}: no equilibrium grasp exists at any friction (mu_star: none)"]
    else:
        lines = [f"{gf.source}: {what} = {mu:.9g}   ({'holds' if holds else 'does not hold'} with the contacts' mu {_fmt(mus)})",
                 f"  case      = {case}"]
        if point is not None:
            lines.append(f"  point     = {_fmt(point)}   (concurrency point of the lines of action)")
        if direction is not None and point is None:
            lines.append(f"  direction = {_fmt(direction)}   (common direction of the forces)")
        for i, f in enumerate(res.grip_forces):
            lines.append(f"  force[{i + 1}]  = {_fmt(f)}")
        lines.append(f"  method    = {method}")
    if args.plot:
        if dim != 2:
            raise SpecError(f"--plot: the forces figure is planar only, got {dim}-D contacts")
        from ..plotting.forces import plot_forces

        polygon = gf.object if gf.object_kind == "polygon" else None
        plot_forces(res, P, N, polygon=polygon, path=args.plot)
        doc["plot"] = args.plot
        lines.append(f"  figure    = {args.plot}")
    emit(args, doc, lines)
    return 0
