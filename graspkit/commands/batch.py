"""``graspkit batch GRASPS --metrics force_closure,epsilon,mu_min --out RESULTS``: many grasps at once.

GRASPS formats (by extension):

``.jsonl`` / ``.ndjson``
    One JSON object per line, either arrays ``{"positions": [[x, y, z], ...], "normals": [...],
    "models": "hard" | [...], "mu": 0.5 | [...], "mu_spin": ... }`` or a grasp-file document
    ``{"contacts": [...]}`` (the schema of ``graspkit validate``).  Blank lines are skipped.
``.npz``
    ``positions`` and ``normals`` of shape (N, m, d); optional ``models`` (a string or m strings),
    ``mu`` and ``mu_spin`` (a number, shape (m,) or (N, m)).

Grasps with the same number of contacts, dimension and models are evaluated together
(:func:`graspkit.batch.batch_force_closure`, :func:`graspkit.metrics.epsilon`,
:func:`graspkit.metrics.mu_min`).  RESULTS gets one row per grasp, in input order: ``.jsonl``,
``.csv`` or ``.npz`` (by extension).  A progress bar goes to stderr (``--quiet`` silences it).
"""

from __future__ import annotations

import csv
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..cli import jsonable, subcommand
from ..errors import SpecError

METRICS = ("force_closure", "epsilon", "mu_min")


class Progress:
    """A one-line text progress bar on stderr."""

    def __init__(self, total: int, enabled: bool, width: int = 30) -> None:
        self.total, self.enabled, self.width = max(int(total), 1), enabled, width
        self.done = 0
        self.t0 = time.perf_counter()
        self.label = ""

    def advance(self, k: int, label: str | None = None) -> None:
        self.done += int(k)
        if label is not None:
            self.label = label
        if not self.enabled:
            return
        frac = min(self.done / self.total, 1.0)
        bar = "#" * int(round(frac * self.width))
        sys.stderr.write(f"\rgraspkit batch [{bar:<{self.width}}] {100 * frac:5.1f}% "
                         f"{self.done}/{self.total} {self.label:<14} {time.perf_counter() - self.t0:6.1f}s")
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")
            sys.stderr.flush()


def _configure(p) -> None:
    p.add_argument("grasps", metavar="GRASPS", help="grasps: .jsonl (one grasp per line) or .npz arrays")
    p.add_argument("--metrics", default="force_closure", metavar="LIST",
                   help="comma-separated: force_closure, epsilon, mu_min (default force_closure)")
    p.add_argument("--out", required=True, metavar="RESULTS", help="results: .jsonl, .csv or .npz")
    p.add_argument("--num-edges", type=int, default=8, metavar="K", help="friction-cone edges for epsilon (default 8)")
    p.add_argument("--gws", choices=("L1", "Linf"), default="L1", help="grasp wrench space for epsilon (default L1)")
    p.add_argument("--torque-scale", type=float, default=None, metavar="S",
                   help="epsilon torque scale, 1/length (default 1 / max distance of a contact from the contacts' centroid)")
    p.add_argument("--marginal-tol", type=float, default=1e-9, metavar="T", help="marginal band of the margin (default 1e-9)")
    p.add_argument("--exact-margin", action="store_true",
                   help="margin = s* itself for grasps of >= 4 hard contacts (default: a certified bound on s*, "
                        "same verdicts, several times faster)")
    p.add_argument("--chunk", type=int, default=5000, metavar="C", help="grasps per progress step (default 5000)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


# ----------------------------------------------------------------------------- reading


def _row_arrays(doc: Any, where: str, base_dir: Path = Path(".")) -> tuple[np.ndarray, np.ndarray, tuple[str, ...], list[float], list[float]]:
    if not isinstance(doc, dict):
        raise SpecError(f"{where}: must be a JSON object, got {type(doc).__name__}")
    if "contacts" in doc:
        from ..spec import parse_grasp

        try:
            g = parse_grasp(doc, base_dir=base_dir).require_grasp("batch")  # a mesh path: relative to GRASPS
        except SpecError as exc:
            raise SpecError(f"{where}: {exc}") from None
        return (g.positions, g.normals, tuple(c.model.value for c in g.contacts),
                [c.mu for c in g.contacts], [c.mu_spin for c in g.contacts])
    unknown = set(doc) - {"positions", "normals", "models", "mu", "mu_spin", "id"}
    if unknown:
        raise SpecError(f"{where}: unknown key {sorted(unknown)[0]!r} (expected positions, normals, models, mu, mu_spin)")
    for key in ("positions", "normals"):
        if key not in doc:
            raise SpecError(f"{where}.{key}: required")
    try:
        pos = np.asarray(doc["positions"], dtype=float)
        nrm = np.asarray(doc["normals"], dtype=float)
    except (TypeError, ValueError):
        raise SpecError(f"{where}.positions: must be a list of points (numbers)") from None
    if pos.ndim != 2 or pos.shape[1] not in (2, 3) or nrm.shape != pos.shape:
        raise SpecError(f"{where}.positions: must be m points of 2 or 3 numbers with as many normals, got shapes {pos.shape} and {nrm.shape}")
    m = pos.shape[0]
    models = doc.get("models", "hard")
    models = (models,) * m if isinstance(models, str) else tuple(models)
    if len(models) != m or not all(isinstance(x, str) for x in models):
        raise SpecError(f"{where}.models: must be a model name or {m} model names, got {doc.get('models')!r}")

    def per(key: str) -> list[float]:
        v = doc.get(key)
        if v is None:
            return [0.0] * m
        vals = [v] * m if isinstance(v, (int, float)) and not isinstance(v, bool) else v
        if not isinstance(vals, list) or len(vals) != m or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in vals):
            raise SpecError(f"{where}.{key}: must be a number or {m} numbers, got {v!r}")
        return [float(x) for x in vals]

    return pos, nrm, models, per("mu"), per("mu_spin")


def read_grasps(path: str) -> list[tuple[np.ndarray, Any, tuple[str, ...], np.ndarray, np.ndarray, np.ndarray]]:
    """Groups ``(indices, (positions, normals), models, mu, mu_spin)`` of same-shaped grasps."""
    p = Path(path)
    suffix = p.suffix.lower()
    try:
        if suffix in (".jsonl", ".ndjson"):
            rows = []
            with p.open(encoding="utf-8") as fh:
                for lineno, line in enumerate(fh, 1):
                    if not line.strip():
                        continue
                    try:
                        doc = json.loads(line)
                    except json.JSONDecodeError as exc:
                        raise SpecError(f"{path}:{lineno}: not valid JSON: {exc.msg}") from None
                    rows.append(_row_arrays(doc, f"{path}:{lineno}", p.parent))
            if not rows:
                raise SpecError(f"{path}: contains no grasps")
            groups: dict[Any, list[int]] = {}
            for k, (pos, _, models, _, _) in enumerate(rows):
                groups.setdefault((pos.shape, models), []).append(k)
            out = []
            for (shape, models), idx in groups.items():
                out.append((np.array(idx), np.array([rows[k][0] for k in idx]), np.array([rows[k][1] for k in idx]),
                            models, np.array([rows[k][3] for k in idx]), np.array([rows[k][4] for k in idx])))
            return out
        if suffix == ".npz":
            try:
                data = np.load(p, allow_pickle=False)
            except ValueError as exc:
                raise SpecError(f"{path}: not a NumPy .npz archive: {exc}") from None
            for key in ("positions", "normals"):
                if key not in data:
                    raise SpecError(f"{path}: array {key!r} missing (has {', '.join(data.files) or 'none'})")
            pos = np.asarray(data["positions"], dtype=float)
            if pos.ndim != 3:
                raise SpecError(f"{path}: positions must have shape (N, m, d), got {pos.shape}")
            m = pos.shape[1]
            models = tuple(str(x) for x in np.atleast_1d(data["models"])) if "models" in data else ("hard",)
            models = models * m if len(models) == 1 else models
            mu = data["mu"] if "mu" in data else None
            spin = data["mu_spin"] if "mu_spin" in data else None
            return [(np.arange(pos.shape[0]), pos, np.asarray(data["normals"], dtype=float), models, mu, spin)]
    except OSError as exc:
        raise SpecError(f"{path}: cannot read the file: {exc.strerror or exc}") from None
    raise SpecError(f"{path}: GRASPS must be .jsonl, .ndjson or .npz, got {suffix or 'no extension'!r}")


# ----------------------------------------------------------------------------- writing


def write_results(path: str, columns: dict[str, np.ndarray]) -> None:
    p = Path(path)
    suffix = p.suffix.lower()
    n = len(next(iter(columns.values())))
    try:
        if suffix in (".jsonl", ".ndjson"):
            with p.open("w", encoding="utf-8") as fh:
                for k in range(n):
                    fh.write(json.dumps(jsonable({c: v[k] for c, v in columns.items()}), allow_nan=False) + "\n")
        elif suffix == ".csv":
            with p.open("w", newline="", encoding="utf-8") as fh:
                w = csv.writer(fh)
                w.writerow(list(columns))
                for k in range(n):
                    w.writerow([_csv(v[k]) for v in columns.values()])
        elif suffix == ".npz":
            np.savez(p, **{c: np.asarray(v) if v.dtype != object else np.asarray(v, dtype=str) for c, v in columns.items()})
        else:
            raise SpecError(f"--out: RESULTS must be .jsonl, .csv or .npz, got {suffix or 'no extension'!r}")
    except OSError as exc:
        raise SpecError(f"{path}: cannot write the file: {exc.strerror or exc}") from None


def _csv(v: Any) -> Any:
    if isinstance(v, (bool, np.bool_)):
        return "true" if v else "false"
    if isinstance(v, (float, np.floating)):
        return repr(float(v)) if math.isfinite(v) else ("inf" if v > 0 else "-inf" if v < 0 else "nan")
    return v


# ----------------------------------------------------------------------------- run


def parse_metrics(text: str) -> list[str]:
    names = [x.strip() for x in text.split(",") if x.strip()]
    bad = [x for x in names if x not in METRICS]
    if bad or not names:
        raise SpecError(f"--metrics: must be a comma-separated list of {', '.join(METRICS)}, got {text!r}")
    return list(dict.fromkeys(names))


@subcommand("batch", "force closure, epsilon and mu_min of many grasps (.jsonl or .npz), one row per grasp", _configure)
def _batch(args) -> int:
    from ..batch import as_batch, batch_force_closure
    from ..metrics import epsilon, mu_min

    metrics = parse_metrics(args.metrics)
    out_suffix = Path(args.out).suffix.lower()
    if out_suffix not in (".jsonl", ".ndjson", ".csv", ".npz"):
        raise SpecError(f"--out: RESULTS must be .jsonl, .csv or .npz, got {out_suffix or 'no extension'!r}")
    if args.chunk < 1:
        raise SpecError(f"--chunk: must be >= 1, got {args.chunk}")
    groups = read_grasps(args.grasps)
    total = sum(len(g[0]) for g in groups)
    cols: dict[str, np.ndarray] = {"index": np.arange(total)}
    if "force_closure" in metrics:
        for c, dt in (("force_closure", bool), ("margin", float), ("marginal", bool), ("method", object)):
            cols[c] = np.zeros(total, dtype=dt)
    if "epsilon" in metrics:
        cols["epsilon"] = np.full(total, np.nan)
        cols["epsilon_degenerate"] = np.zeros(total, dtype=bool)
    if "mu_min" in metrics:
        cols["mu_min"] = np.full(total, np.nan)
    bar = Progress(total * len(metrics), enabled=not args.quiet)
    for idx, pos, nrm, models, mu, spin in groups:
        batch = as_batch(pos, nrm, list(models), mu, spin)
        for s in range(0, len(idx), args.chunk):
            sl = slice(s, s + args.chunk)
            part = batch.subset(np.arange(len(idx))[sl])
            rows = idx[sl]
            if "force_closure" in metrics:
                r = batch_force_closure(part, marginal_tol=args.marginal_tol, exact_margin=args.exact_margin)
                cols["force_closure"][rows] = r.force_closure
                cols["margin"][rows] = r.margin
                cols["marginal"][rows] = r.marginal
                cols["method"][rows] = r.method
                bar.advance(len(rows), "force_closure")
            if "epsilon" in metrics:
                e = epsilon(part.positions, part.normals, [mo.value for mo in part.models], part.mu, part.mu_spin,
                            num_edges=args.num_edges, gws=args.gws, torque_scale=args.torque_scale)
                cols["epsilon"][rows] = e.epsilon
                cols["epsilon_degenerate"][rows] = e.degenerate
                bar.advance(len(rows), "epsilon")
            if "mu_min" in metrics:
                cols["mu_min"][rows] = mu_min(part).mu_min
                bar.advance(len(rows), "mu_min")
    bar.close()
    write_results(args.out, cols)
    if not args.quiet:
        summary = f"graspkit batch: {total} grasps -> {args.out}"
        if "force_closure" in metrics:
            summary += f" (force-closure {int(cols['force_closure'].sum())}, marginal {int(cols['marginal'].sum())})"
        print(summary, file=sys.stderr)
    return 0
