"""Figure of least-friction forces (paper 002): object, contacts, friction cones at mu*, lines of
action and the concurrency point.  Draws a result; computes nothing."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import SpecError
from . import pyplot

__all__ = ["plot_forces"]


def plot_forces(result: Any, positions: Any, normals: Any, *, polygon: Any = None, ax: Any = None, path: str | None = None,
                cone_scale: float = 0.25) -> Any:
    """Draw a planar least-friction result.

    Parameters
    ----------
    result : ThreeFingerResult or LeastFrictionResult (planar)
    positions, normals : array_like, shape (m, 2)
        The contacts the result was computed for (inward normals).
    polygon : Polygon or array_like (k, 2), optional
        The object's outline.
    ax : matplotlib Axes, optional
    path : str, optional
        Write the figure there.
    cone_scale : float
        Length of the drawn friction-cone edges relative to the grasp size.

    Returns
    -------
    matplotlib Axes
    """
    p = np.asarray(positions, dtype=float)
    n = np.asarray(normals, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2:
        raise SpecError(f"positions: the forces plot draws planar grasps only, got shape {p.shape}")
    n = n / np.linalg.norm(n, axis=1, keepdims=True)
    plt = pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 6))
    size = max(float(np.max(np.ptp(p, axis=0))), 1e-12)
    if polygon is not None:
        V = np.asarray(getattr(polygon, "vertices", polygon), dtype=float)
        V = np.vstack([V, V[:1]])
        ax.fill(V[:, 0], V[:, 1], color="0.9", zorder=0)
        ax.plot(V[:, 0], V[:, 1], color="0.3", lw=1)
        size = max(size, float(np.max(np.ptp(V, axis=0))))
    L = cone_scale * size
    mu = getattr(result, "mu_star", None)
    weights = getattr(result, "weights", None)
    ax.plot(p[:, 0], p[:, 1], "ko", ms=6, zorder=5, label="contacts")
    for i, (pi, ni) in enumerate(zip(p, n)):
        ax.annotate(str(i + 1), pi, textcoords="offset points", xytext=(6, 6))
        ti = np.array([-ni[1], ni[0]])
        if mu is not None:
            m = mu * (1.0 if weights is None else float(weights[i]))
            for s in (1, -1):
                e = (ni + s * m * ti) / np.hypot(1.0, m)
                ax.plot([pi[0], pi[0] + L * e[0]], [pi[1], pi[1] + L * e[1]], color="tab:orange", lw=1)
        ax.arrow(pi[0], pi[1], 0.5 * L * ni[0], 0.5 * L * ni[1], color="0.5", width=0.002 * size, length_includes_head=True)
    if mu is not None and getattr(result, "forces", None) is not None:
        f = np.asarray(result.forces)
        point = getattr(result, "point", None)
        fmax = max(float(np.max(np.linalg.norm(f, axis=1))), 1e-300)
        for pi, fi in zip(p, f):
            nf = np.linalg.norm(fi)
            if nf <= 1e-12 * fmax:
                continue
            u = fi / nf
            if point is not None:
                q = np.asarray(point)
                ax.plot([pi[0], q[0]], [pi[1], q[1]], color="tab:blue", lw=0.8, ls="--")
            else:
                ax.plot([pi[0] - 2 * size * u[0], pi[0] + 2 * size * u[0]], [pi[1] - 2 * size * u[1], pi[1] + 2 * size * u[1]],
                        color="tab:blue", lw=0.8, ls="--")
            ax.arrow(pi[0], pi[1], L * fi[0] / fmax, L * fi[1] / fmax, color="tab:blue", width=0.004 * size, length_includes_head=True)
        if point is not None:
            ax.plot([point[0]], [point[1]], "r*", ms=12, zorder=6, label="concurrency point")
        case = getattr(result, "case", "")
        what = "least friction mu*" if weights is None else "least common friction factor k"
        ax.set_title(f"{what} = {mu:.6g}" + (f" ({case})" if case else ""))
    else:
        ax.set_title("no equilibrium grasp at any friction")
    ax.set_aspect("equal")
    lo = p.min(axis=0) - 0.4 * size
    hi = p.max(axis=0) + 0.4 * size
    if polygon is not None:
        lo = np.minimum(lo, V.min(axis=0) - 0.1 * size)
        hi = np.maximum(hi, V.max(axis=0) + 0.1 * size)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.legend(loc="best", fontsize=8)
    if path is not None:
        ax.figure.savefig(path, dpi=120, bbox_inches="tight")
    return ax
