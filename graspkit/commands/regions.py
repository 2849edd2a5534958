"""``graspkit regions``: graspable edge candidates and exact finger position regions (paper 000).

::

    graspkit regions FILE [--fingers N] [--edges 1,2,4] [--mu MU] [--at l1,l2,...] [--json] [--plot PATH]

Needs only the file's polygon and a friction coefficient: ``--mu``, else the common ``mu`` of the
file's contacts.  Edges are numbered from 1 in the file's vertex order (edge ``i`` runs from vertex
``i`` to ``i + 1``), as in the paper; the polygon must be given counter-clockwise so that this
``l_i`` is measured from the start of edge ``i`` in the file's order.  graspkit stores polygons
counter-clockwise; for a clockwise file every output is converted back to the file's numbering and
distances (edge ``k`` of the file is graspkit's edge ``(n - 2 - (k - 1)) mod n`` traversed backwards,
so ``l_file = L - l``, the hyperplane ``c.l + d = 0`` becomes ``(-c).l_file + (d + c.L) = 0`` and the
two cone edges of each finger swap).  Finger forces are physical vectors and need no conversion.
"""

from __future__ import annotations

import argparse
from itertools import combinations
from typing import Any

import numpy as np

from ..cli import add_file_argument, add_json_flag, emit, load, subcommand
from ..errors import SpecError

#: Default number of fingers when neither --edges nor --fingers is given and the file has no contacts.
DEFAULT_FINGERS = 3


def _configure(p: argparse.ArgumentParser) -> None:
    add_file_argument(p)
    add_json_flag(p)
    p.add_argument("--fingers", type=int, default=None, metavar="N",
                   help="number of fingers (default: len(--edges), else the file's number of contacts, else 3)")
    p.add_argument("--edges", default=None, metavar="E1,E2,...", help="one combination of 1-based edges, e.g. 1,2,4")
    p.add_argument("--mu", type=float, default=None, metavar="MU", help="friction coefficient (default: the contacts' mu)")
    p.add_argument("--at", default=None, metavar="L1,L2,...",
                   help="finger position vector l (one distance per edge of --edges): graspable? force closure? force cone")
    p.add_argument("--plot", default=None, metavar="PATH", help="write a figure (needs the plot extra)")


def _numbers(text: str, name: str, kind: type) -> list[Any]:
    try:
        return [kind(x) for x in text.split(",") if x.strip() != ""]
    except ValueError:
        raise SpecError(f"{name}: must be comma-separated {'integers' if kind is int else 'numbers'}, got {text!r}") from None


def _mu(args: argparse.Namespace, gf: Any) -> float:
    if args.mu is not None:
        if not np.isfinite(args.mu) or args.mu <= 0:
            raise SpecError(f"--mu: must be > 0, got {args.mu!r}")
        return float(args.mu)
    if gf.grasp is None:
        raise SpecError(f"{gf.source}: --mu: needed, the file has no contacts to take mu from")
    mus = sorted({float(c.mu) for c in gf.grasp.contacts})
    if len(mus) != 1:
        raise SpecError(f"{gf.source}: contacts: friction coefficients differ ({mus}); give --mu")
    if mus[0] <= 0:
        raise SpecError(f"{gf.source}: contacts: mu is 0 (frictionless); give --mu > 0")
    return mus[0]


def _z(x: float) -> float:
    """``x`` with values that print as -0.0000 shown as 0 (text output only)."""
    return 0.0 if abs(x) < 5e-5 else float(x)


def _geom_edge(file_edge: int, n: int, flip: bool) -> int:
    """graspkit's 0-based edge of the file's 1-based edge number."""
    return file_edge - 1 if not flip else (n - 2 - (file_edge - 1)) % n


def _file_edge(edge: int, n: int, flip: bool) -> int:
    """The file's 1-based number of graspkit's 0-based edge."""
    return edge + 1 if not flip else (n - 2 - edge) % n + 1


def _swap_pairs(rows: Any) -> list[Any]:
    a = np.asarray(rows, dtype=float)
    if a.size == 0:
        return a.tolist()
    return a.reshape(*a.shape[:-1], -1, 2)[..., ::-1].reshape(a.shape).tolist()


def _file_frame(doc: dict[str, Any], reg: Any, n_edges: int, flip: bool) -> dict[str, Any]:
    """A region's ``to_dict`` in the file's edge numbering and distances (see the module docstring)."""
    if not flip:
        return doc
    L = reg.lengths
    doc["edges"] = [_file_edge(e, n_edges, True) for e in reg.edges]
    doc["pocket_edges"] = sorted(_file_edge(e, n_edges, True) for e in reg.pocket_edges)
    doc["span_vectors"] = _swap_pairs(doc["span_vectors"])
    doc["hyperplanes"] = [
        {"coefficients": (-np.asarray(h["coefficients"])).tolist(), "offset": h["offset"] + float(np.dot(h["coefficients"], L))}
        for h in doc["hyperplanes"]
    ]
    for key in ("excluded_positive", "excluded_negative"):
        p = doc.get(key)
        if p:
            A = np.asarray(p["A"])
            p["A"] = (-A).tolist()
            p["b"] = (np.asarray(p["b"]) - A @ L).tolist()
            p["vertices"] = [(L - np.asarray(v)).tolist() for v in p["vertices"]]
    for p in doc.get("polytopes", []):
        p["vertices"] = [(L - np.asarray(v)).tolist() for v in p["vertices"]]
    return doc


@subcommand("regions", "graspable edge candidates and exact finger position regions on a polygon", _configure)
def _regions(args: argparse.Namespace) -> int:
    from ..geometry import Polygon
    from ..planar import finger_forces, finger_position_region, finger_position_regions

    gf = load(args.file)
    poly = gf.object
    if not isinstance(poly, Polygon):
        raise SpecError(f"{gf.source}: object: regions needs a polygon, got {gf.object_kind or 'none'}")
    flip = bool(poly.reoriented)
    mu = _mu(args, gf)
    k = poly.n_edges
    edges = None
    if args.edges is not None:
        edges = _numbers(args.edges, "--edges", int)
        for e in edges:
            if not 1 <= e <= k:
                raise SpecError(f"--edges: must be in 1..{k} (1-based), got {e}")
        if len(set(edges)) != len(edges) or not edges:
            raise SpecError(f"--edges: must be distinct edges, got {args.edges!r}")
        if args.fingers is not None and args.fingers != len(edges):
            raise SpecError(f"--fingers: {args.fingers} disagrees with --edges ({len(edges)} edges)")
    if args.at is not None and edges is None:
        raise SpecError("--at: needs --edges (which edge each distance is on)")
    head: dict[str, Any] = {"source": gf.source, "units": gf.units, "mu": mu, "edge_numbering": "1-based, file order"}
    lines: list[str] = []
    if edges is not None:
        reg = finger_position_region(poly, [_geom_edge(e, k, flip) for e in edges], mu)
        regs = [reg]
    else:
        n = args.fingers if args.fingers is not None else (gf.n_contacts or DEFAULT_FINGERS)
        regs = list(finger_position_regions(poly, n, mu))  # validates n
        if flip:  # the same combinations, fingers in ascending file numbering
            regs = [finger_position_region(poly, [_geom_edge(e, k, True) for e in combo], mu)
                    for combo in combinations(range(1, k + 1), n)]
    n = regs[0].n_fingers
    head["n_fingers"] = n
    head["convex"] = poly.is_convex
    head["reachability_checked"] = False
    head["pocket_edges"] = sorted(_file_edge(e, k, flip) for e in regs[0].pocket_edges)
    if regs[0].pocket_edges:
        lines.append(
            "note: non-convex polygon; edges " + ", ".join(str(e) for e in head["pocket_edges"])
            + " are not on the convex hull and may be unreachable by a real finger (not checked)"
        )

    if args.at is not None:
        reg = regs[0]
        l = np.asarray(_numbers(args.at, "--at", float))
        if l.shape != (n,):
            raise SpecError(f"--at: needs {n} distances (one per edge of --edges), got {len(l)}")
        ff = finger_forces(reg, reg.lengths - l if flip else l)
        doc = dict(head)
        doc.update(edges=edges, volume=reg.volume, force_closure_volume=reg.force_closure_volume,
                   box_volume=reg.box_volume)
        doc.update(ff.to_dict())
        if flip:
            doc["l"] = l.tolist()  # the file's distances, as given
        lines.append(f"{gf.source}: edges {edges} at l = {l.tolist()}: {ff.classification.replace('_', ' ')}")
        if ff.graspable:
            lines.append(f"  force cone F_l: {len(ff.span_vectors)} span vectors (f1x f1y f2x ...):")
            lines += ["    " + " ".join(f"{_z(x):8.4f}" for x in f) for f in ff.span_vectors]
            lines.append(f"  representative forces (largest friction margin {ff.margin:.4g}):")
            lines += [f"    f{e} = [{_z(f[0]):.4f}, {_z(f[1]):.4f}]" for e, f in zip(edges, ff.representative)]
        emit(args, doc, lines)
        if args.plot:
            from ..plotting.regions import plot_forces

            plot_forces(reg, ff, polygon=poly).savefig(args.plot)
        return 0

    cands = [r for r in regs if r.is_candidate]
    doc = dict(head)
    doc["candidates"] = [_file_frame(r.to_dict(), r, k, flip) for r in cands]
    doc["excluded"] = [{"edges": [_file_edge(e, k, flip) for e in r.edges], "reason": r.candidate.reason}
                       for r in regs if not r.is_candidate]
    lines.insert(0, f"{gf.source}: {len(cands)} of {len(regs)} combination(s) of {n} edges are candidates, mu = {mu:g}")
    for r in cands:
        lines.append(
            f"  edges {[_file_edge(e, k, flip) for e in r.edges]}: {len(r.candidate.span_vectors)} span vectors, volume {r.volume:.6g} "
            f"of box {r.box_volume:.6g} ({r.volume / r.box_volume:.1%}), force closure {r.force_closure_volume:.6g}"
        )
    for r in regs:
        if not r.is_candidate:
            lines.append(f"  edges {[_file_edge(e, k, flip) for e in r.edges]}: excluded: {r.candidate.reason}")
    emit(args, doc, lines)
    if args.plot:
        from ..plotting import regions as pr

        if edges is not None and n in (2, 3):
            fig = pr.plot_region(regs[0])
        else:
            fig = pr.plot_polygon(poly, mu)
        fig.savefig(args.plot)
    return 0
