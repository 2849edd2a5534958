"""Figures of paper 003's robustness analysis (Figs. 8-13): nothing here computes an analysis.

* :func:`plot_zeta_rho` -- the zeta*-rho curve with the points of a bisection run (Figs. 8, 12);
* :func:`plot_rho_kappa` -- the rho^s-kappa curve and its kappa -> infinity limit (Figs. 10, 13);
* :func:`plot_regions` -- a 3-D view of the object, the nominal contacts, their regions and the
  worst-case contacts of a :class:`~graspkit.robustness.RobustnessResult` (a planar view for a
  planar grasp on polygon edges).
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from . import pyplot

__all__ = ["plot_zeta_rho", "plot_rho_kappa", "plot_regions"]


def plot_zeta_rho(curve: Any, bisection: Any = None, ax: Any = None) -> Any:
    """The zeta*-rho curve (a :class:`~graspkit.robustness.ZetaRhoCurve`), with the ``(rho, zeta*)``
    of every iteration of a :class:`~graspkit.robustness.RhoSResult` as plus signs. Returns the figure."""
    plt = pyplot()
    fig = ax.figure if ax is not None else plt.figure(figsize=(5, 3.6))
    ax = ax if ax is not None else fig.add_subplot(111)
    ax.plot(curve.rho, curve.zeta_star, "-", color="C0", label=r"$\zeta^*(\rho)$")
    if bisection is not None and bisection.table:
        ax.plot([r["rho"] for r in bisection.table], [r["zeta"] for r in bisection.table], "+", color="C3",
                markersize=9, label=f"{bisection.method} iterates")
        ax.axvline(bisection.rho_s, color="0.5", lw=0.8, ls="--")
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_xlabel(r"$\rho$")
    ax.set_ylabel(r"$\zeta^*$")
    ax.set_title(rf"$\kappa$ = {curve.kappa:g}")
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    return fig


def plot_rho_kappa(curve: Any, ax: Any = None) -> Any:
    """The rho^s-kappa curve of a :class:`~graspkit.robustness.RhoSCurve`, with its limit. Returns the figure."""
    plt = pyplot()
    fig = ax.figure if ax is not None else plt.figure(figsize=(5, 3.6))
    ax = ax if ax is not None else fig.add_subplot(111)
    ax.plot(curve.kappa, curve.rho_s, "o-", ms=3, label=r"$\rho^s(\kappa)$")
    lab = "form-closure" if curve.form_closure else "not form-closure"
    ax.axhline(curve.rho_s_limit, color="C3", ls="--", lw=0.9, label=rf"$\kappa\to\infty$: {curve.rho_s_limit:.4f} ({lab})")
    ax.set_xlabel(r"$\kappa$")
    ax.set_ylabel(r"$\rho^s$")
    ax.set_ylim(bottom=0)
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    return fig


def plot_regions(result: Any, regions: Sequence[Any], obj: Any = None, ax: Any = None) -> Any:
    """3-D view: the object's faces (a Polyhedron, optional), the nominal contacts, the region
    boundaries at ``result.rho`` and the worst-case contacts ``result.worst_contacts``.  For a planar
    grasp (regions on polygon edges) the same in the plane: the polygon, the segments, the contacts."""
    from ..contact_regions import region_outline

    if regions and getattr(regions[0], "kind", "") == "edge":
        return _plot_edge_regions(result, regions, obj, ax)
    plt = pyplot()
    fig = ax.figure if ax is not None else plt.figure(figsize=(6, 5))
    ax = ax if ax is not None else fig.add_subplot(111, projection="3d")
    if obj is not None and hasattr(obj, "face_polygons"):
        from mpl_toolkits.mplot3d.art3d import Poly3DCollection

        ax.add_collection3d(Poly3DCollection(obj.face_polygons, alpha=0.12, facecolor="C0", edgecolor="0.4", lw=0.6))
        v = np.asarray(obj.vertices)
        ax.auto_scale_xyz(v[:, 0], v[:, 1], v[:, 2])
    centers = np.array([r.center for r in regions])
    ax.scatter(*centers.T, color="k", s=12, label="nominal contacts")
    for i, reg in enumerate(regions):
        if result.rho > 0:
            ring = region_outline(reg, result.rho)
            ax.plot(*ring.T, color="C2", lw=1.0, label="regions" if i == 0 else None)
    w = np.asarray(result.worst_contacts)
    b = list(result.binding)
    ax.scatter(*w.T, color="C3", marker="x", s=30, label="worst-case contacts")
    if b:
        ax.scatter(*w[b].T, facecolors="none", edgecolors="C3", s=70, label="binding")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("z")
    ax.set_title(rf"$\rho$ = {result.rho:g}, $\kappa$ = {result.kappa:g}, $\zeta^*$ = {result.zeta_star:.4g}")
    ax.legend(loc="upper left", fontsize=7)
    return fig


def _plot_edge_regions(result: Any, regions: Sequence[Any], obj: Any = None, ax: Any = None) -> Any:
    """:func:`plot_regions` for a planar grasp: the polygon (optional), each contact's segment
    ``center +- rho * tangent`` on its edge, the nominal and the worst-case contacts."""
    plt = pyplot()
    fig = ax.figure if ax is not None else plt.figure(figsize=(5.5, 5))
    ax = ax if ax is not None else fig.add_subplot(111)
    if obj is not None and hasattr(obj, "vertices"):
        v = np.asarray(obj.vertices, dtype=float)
        ring = np.vstack([v, v[:1]])
        ax.fill(ring[:, 0], ring[:, 1], color="C0", alpha=0.12)
        ax.plot(ring[:, 0], ring[:, 1], color="0.4", lw=0.8)
    centers = np.array([r.center for r in regions])
    for i, reg in enumerate(regions):
        seg = np.array([reg.center - result.rho * reg.tangent, reg.center + result.rho * reg.tangent])
        ax.plot(seg[:, 0], seg[:, 1], color="C2", lw=3, alpha=0.8, label="regions" if i == 0 else None)
    ax.scatter(*centers.T, color="k", s=14, zorder=3, label="nominal contacts")
    w = np.asarray(result.worst_contacts)
    ax.scatter(*w.T, color="C3", marker="x", s=40, zorder=4, label="worst-case contacts")
    b = list(result.binding)
    if b:
        ax.scatter(*w[b].T, facecolors="none", edgecolors="C3", s=90, zorder=4, label="binding")
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_title(rf"$\rho$ = {result.rho:g}, $\kappa$ = {result.kappa:g}, $\zeta^*$ = {result.zeta_star:.4g}")
    ax.legend(loc="best", fontsize=7)
    fig.tight_layout()
    return fig
