"""Figures for :mod:`graspkit.planar` (paper 000): the polygon with its friction cones, the finger
position region for two fingers (a planar set in the (l1, l2) rectangle) and three fingers (a 3-D
set in its box, like the paper's Fig. 7), and the finger forces at a chosen position (Fig. 8).

Nothing here computes an analysis: every function takes results (or the polygon) and draws them.
All return a ``matplotlib.figure.Figure``; matplotlib is the ``plot`` extra.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from . import pyplot

__all__ = ["plot_polygon", "plot_region", "plot_forces"]


def _draw_polygon(ax: Any, polygon: Any, mu: float | None, numbered: bool = True, cone_scale: float = 0.12) -> None:
    v = np.vstack([polygon.vertices, polygon.vertices[:1]])
    ax.plot(v[:, 0], v[:, 1], "k-", lw=1.5)
    size = polygon.bbox_diagonal
    for i in range(polygon.n_edges):
        mid = 0.5 * (polygon.vertices[i] + polygon.edge_ends[i])
        nrm, t = polygon.inward_normals[i], polygon.edge_directions[i]
        if numbered:
            ax.annotate(str(i + 1), mid - 0.04 * size * nrm, ha="center", va="center", color="C0", fontsize=10)
        if mu is not None:
            for s in (1, -1):
                e = (nrm + s * mu * t) / np.sqrt(1 + mu**2)
                p = mid + cone_scale * size * e
                ax.plot([mid[0], p[0]], [mid[1], p[1]], color="C1", lw=1)
    ax.margins(0.12)
    ax.set_aspect("equal")


def plot_polygon(polygon: Any, mu: float | None = None, *, ax: Any = None) -> Any:
    """The polygon with edges numbered from 1 (as in the paper) and, given ``mu``, the friction cone
    (its two edges e_i1, e_i2) at the middle of every edge (like the paper's Fig. 5)."""
    plt = pyplot()
    fig = ax.figure if ax is not None else plt.figure(figsize=(5, 4))
    ax = ax or fig.add_subplot(111)
    _draw_polygon(ax, polygon, mu)
    ax.set_title("polygon, edges 1.." + str(polygon.n_edges) + (f", mu = {mu:g}" if mu is not None else ""))
    return fig


def _hull_faces(vertices: np.ndarray) -> list[np.ndarray]:
    from scipy.spatial import ConvexHull

    hull = ConvexHull(vertices)
    return [vertices[s] for s in hull.simplices]


def plot_region(region: Any, *, ax: Any = None, alpha: float = 0.35) -> Any:
    """The finger position region V_l of a :class:`~graspkit.planar.FingerRegion` with 2 or 3 fingers.

    Two fingers: the (l1, l2) rectangle with the region's convex pieces V_qr filled and the
    hyperplanes P_j drawn.  Three fingers: the pieces V_qr as translucent polyhedra inside the box
    (like Fig. 7).  Lower-dimensional pieces are drawn as lines or points.
    """
    plt = pyplot()
    n = region.n_fingers
    if n not in (2, 3):
        raise ValueError(f"region: plot_region draws 2 or 3 fingers, got {n}")
    labels = [f"l{e + 1} (edge {e + 1})" for e in region.edges]
    L = region.lengths
    if n == 2:
        fig = ax.figure if ax is not None else plt.figure(figsize=(5, 4))
        ax = ax or fig.add_subplot(111)
        ax.plot([0, L[0], L[0], 0, 0], [0, 0, L[1], L[1], 0], "k-", lw=1)
        for k, p in enumerate(region.paper_polytopes):
            if p.is_empty:
                continue
            v = p.vertices
            if p.dimension == 2:
                c = v.mean(axis=0)
                order = np.argsort(np.arctan2(v[:, 1] - c[1], v[:, 0] - c[0]))
                ax.fill(v[order, 0], v[order, 1], alpha=alpha, color="C2", lw=0)
            else:
                ax.plot(v[:, 0], v[:, 1], "C2-", lw=2)
        xs = np.array([0, L[0]])
        for j, (c, d) in enumerate(zip(region.coefficients, region.offsets)):
            if abs(c[1]) > 1e-12:
                ax.plot(xs, -(d + c[0] * xs) / c[1], "--", lw=0.8, label=f"P{j + 1}")
            else:
                ax.axvline(-d / c[0], ls="--", lw=0.8, label=f"P{j + 1}")
        ax.set_xlim(-0.05 * L[0], 1.05 * L[0])
        ax.set_ylim(-0.05 * L[1], 1.05 * L[1])
        ax.set_xlabel(labels[0])
        ax.set_ylabel(labels[1])
        ax.legend(fontsize=7, loc="best")
    else:
        from mpl_toolkits.mplot3d.art3d import Poly3DCollection

        fig = ax.figure if ax is not None else plt.figure(figsize=(6, 5))
        ax = ax or fig.add_subplot(111, projection="3d")
        box = np.array([[x, y, z] for x in (0, L[0]) for y in (0, L[1]) for z in (0, L[2])])
        for a in range(8):
            for b in range(a + 1, 8):
                if np.count_nonzero(box[a] != box[b]) == 1:
                    ax.plot(*zip(box[a], box[b]), color="k", lw=0.5)
        for k, p in enumerate(region.paper_polytopes):
            if p.is_empty:
                continue
            if p.dimension == 3:
                ax.add_collection3d(Poly3DCollection(_hull_faces(p.vertices), alpha=alpha, facecolor=f"C{k % 10}", edgecolor="none"))
            else:
                ax.scatter(*p.vertices.T, s=4, color=f"C{k % 10}")
        ax.set_xlim(0, L[0])
        ax.set_ylim(0, L[1])
        ax.set_zlim(0, L[2])
        ax.set_xlabel(labels[0])
        ax.set_ylabel(labels[1])
        ax.set_zlabel(labels[2])
    ax.set_title(f"edges {[e + 1 for e in region.edges]}: volume {region.volume:.4g} of {region.box_volume:.4g}")
    return fig


def plot_forces(region: Any, forces: Any, *, polygon: Any = None, scale: float | None = None) -> Any:
    """The finger forces at one position (like Fig. 8): one panel per span vector of F_l and one
    for the representative force set, each with the polygon, contact points and friction cones."""
    plt = pyplot()
    poly = polygon if polygon is not None else region.polygon
    sets = [f.reshape(-1, 2) for f in forces.span_vectors]
    titles = [f"span vector {j + 1}" for j in range(len(sets))]
    if forces.representative is not None:
        sets.append(forces.representative / np.abs(forces.representative).max())
        titles.append(f"representative (margin {forces.margin:.3g})")
    cols = max(len(sets), 1)
    fig, axes = plt.subplots(1, cols, figsize=(3.2 * cols, 3.2), squeeze=False)
    size = poly.bbox_diagonal
    s = scale if scale is not None else 0.25 * size
    mu = float(region.candidate.mu[0])
    for ax, f, title in zip(axes[0], sets, titles):
        _draw_polygon(ax, poly, None, numbered=True)
        for i, e in enumerate(region.edges):
            r = forces.points[i]
            for cedge in region.candidate.cone_edges[i]:
                ax.plot([r[0], r[0] + 0.15 * size * cedge[0]], [r[1], r[1] + 0.15 * size * cedge[1]], color="C1", lw=0.8)
            ax.annotate("", xy=r, xytext=r - s * f[i], arrowprops=dict(arrowstyle="->", color="C3"))
            ax.plot(*r, "ko", ms=3)
        ax.set_title(title, fontsize=8)
    if not sets:
        _draw_polygon(axes[0][0], poly, mu)
        axes[0][0].set_title(f"not graspable at l = {np.round(forces.l, 3).tolist()}", fontsize=8)
    fig.tight_layout()
    return fig
