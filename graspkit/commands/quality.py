"""``graspkit quality FILE [--json]``: force closure (with margin and marginal flag), epsilon and mu_min
of the grasp in one grasp file."""

from __future__ import annotations

from typing import Any

from ..cli import add_file_argument, add_json_flag, emit, load, subcommand


def _configure(p) -> None:
    add_file_argument(p)
    add_json_flag(p)
    p.add_argument("--num-edges", type=int, default=8, metavar="K", help="friction-cone edges for epsilon (default 8)")
    p.add_argument("--gws", choices=("L1", "Linf"), default="L1", help="grasp wrench space for epsilon (default L1)")
    p.add_argument("--torque-scale", type=float, default=None, metavar="S",
                   help="epsilon torque scale, 1/length (default 1 / max distance of a contact from the contacts' centroid)")


def grasp_quality(grasp, *, num_edges: int = 8, gws: str = "L1", torque_scale: float | None = None) -> dict[str, Any]:
    """The quality document of one :class:`graspkit.Grasp` (force closure, epsilon, mu_min)."""
    from ..batch import as_batch, batch_force_closure
    from ..contacts import ContactModel
    from ..metrics import epsilon, mu_min, soft_elliptic_directions, soft_elliptic_inradius

    models = [c.model.value for c in grasp.contacts]
    mu = [c.mu for c in grasp.contacts]
    spin = [c.mu_spin for c in grasp.contacts]
    batch = as_batch(grasp.positions, grasp.normals, models, mu, spin)
    fc = batch_force_closure(batch, exact_margin=True)  # one grasp: the margin itself, not a bound
    doc: dict[str, Any] = {
        "force_closure": bool(fc.force_closure[0]),
        "margin": float(fc.margin[0]),
        "marginal": bool(fc.marginal[0]),
        "method": str(fc.method[0]),
        "marginal_tol": fc.marginal_tol,
    }
    e = epsilon(grasp.positions, grasp.normals, models, mu, spin, num_edges=num_edges, gws=gws,
                torque_scale=torque_scale)
    doc.update(epsilon=float(e.epsilon[0]), epsilon_degenerate=bool(e.degenerate[0]), gws=gws,
               num_edges=num_edges, torque_scale=float(e.torque_scale[0]), torque_center=e.center[0].tolist())
    if any(c.model is ContactModel.SOFT_ELLIPTIC for c in grasp.contacts):
        doc["epsilon_note"] = (f"soft_elliptic cones linearised by {len(soft_elliptic_directions(num_edges))} points "
                               f"(inscribed; they contain the exact cones with mu and mu_spin times {soft_elliptic_inradius(num_edges):.4f})")
    if any(c.model.has_friction for c in grasp.contacts):
        r = mu_min(batch)
        doc.update(mu_min=float(r.mu_min[0]), friction_scale=float(r.friction_scale[0]),
                   mu_min_bracket=[float(x) for x in r.bracket[0]], mu_min_method=str(r.method[0]))
    else:
        doc.update(mu_min=None, mu_min_note="no contact has friction")
    return doc


@subcommand("quality", "force closure with margin, Ferrari-Canny epsilon and least friction mu_min", _configure)
def _quality(args) -> int:
    gf = load(args.file)
    grasp = gf.require_grasp("quality")
    doc = {"source": gf.source, "units": gf.units}
    doc.update(grasp_quality(grasp, num_edges=args.num_edges, gws=args.gws, torque_scale=args.torque_scale))
    if doc["marginal"]:
        verdict = "marginal (on the boundary of force closure within rounding; not force-closure)"
    else:
        verdict = "force-closure" if doc["force_closure"] else "not force-closure"
    lines = [f"{gf.source}: {verdict}", f"  margin  = {doc['margin']:.6e}   ({doc['method']} route, dimensionless)"]
    if doc.get("epsilon") is not None:
        lines.append(f"  epsilon = {doc['epsilon']:.6e}   ({doc['gws']}, {doc['num_edges']}-edge cones, torque scale "
                     f"{doc['torque_scale']:.6g}{'; flat wrench space' if doc['epsilon_degenerate'] else ''})")
        if doc.get("epsilon_note"):
            lines.append(f"            ({doc['epsilon_note']})")
    else:
        lines.append(f"  epsilon = n/a ({doc.get('epsilon_note')})")
    if doc.get("mu_min") is not None:
        lines.append(f"  mu_min  = {doc['mu_min']:.6g}   (least common friction coefficient for force closure)")
    else:
        lines.append(f"  mu_min  = n/a ({doc.get('mu_min_note')})")
    emit(args, doc, lines)
    return 0
