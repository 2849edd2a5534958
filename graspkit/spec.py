r"""Grasp files: reading and validating them (YAML or JSON, one schema).

A grasp file names an optional object and a list of contacts::

    units: mm                    # optional, informative string
    name: wedge                  # optional string
    description: ...             # optional string
    object:                      # optional; exactly one of polygon | polyhedron | surfaces | mesh
      polyhedron:
        vertices: [[x, y, z], ...]
        faces: [[0, 1, 2, 3], ...]          # 0-based vertex indices, counter-clockwise from outside
    contacts:                    # optional list
      - model: soft_elliptic     # frictionless | hard | soft_linear | soft_elliptic
        position: [-25, 25, 15]
        mu: 0.2                  # friction models only, > 0
        mu_spin: 0.2             # soft models only, > 0, length units
      - model: hard
        position: [25, 25, 25]
        normal: [-1, 0, 0]       # inward; required without an object, checked with one
        mu: 0.2

The objects are

``polygon: {vertices: [[x, y], ...]}``
    A planar polygon (:class:`graspkit.geometry.Polygon`); contacts are 2-D.  Either orientation is
    accepted (clockwise input is reoriented by the geometry).
``polyhedron: {vertices: [[x, y, z], ...], faces: [[i, j, k, ...], ...]}``
    A closed polyhedron with planar faces (:class:`graspkit.geometry.Polyhedron`).
``surfaces: [...]``
    A list of primitive surface patches, each a mapping with a ``type``:
    ``{type: plane, vertices: [[x, y, z], ...]}``;
    ``{type: cylinder, center, axis, radius, axial_range: [lo, hi], x_axis, y_axis (optional),
    angle_range: [lo, hi] (optional, default [-pi, pi])}`` with parameters ``(theta, s)``;
    ``{type: torus, center, axis, major_radius, minor_radius, major_range: [lo, hi],
    minor_range: [lo, hi] (optional, default [-pi, pi]), x_axis, y_axis (optional)}`` with parameters
    ``(minor_angle, major_angle)``.  See :mod:`graspkit.geometry` for the parametrisations.
``mesh: {path: box.stl, scale: 0.001}``
    A closed triangle mesh read from an STL, OBJ or PLY file (:func:`graspkit.geometry.mesh.load_mesh`;
    needs the ``mesh`` extra, trimesh).  ``path`` is relative to the grasp file's directory (for
    :func:`parse_grasp`, to its ``base_dir``, default the current directory) or absolute; the optional
    ``scale`` (> 0, default 1) multiplies the file's vertex coordinates (about the mesh file's origin),
    e.g. 0.001 for a mesh in mm and contacts in m.  The mesh must be watertight (every edge shared by
    two consistently oriented faces) with a non-zero volume, so that *inward* is defined; faces of zero
    area are dropped, and an inside-out mesh is reoriented.  Contacts give a ``position`` (no ``on:``);
    it lies on face ``index`` of :attr:`TriangleMesh.faces <graspkit.geometry.mesh.TriangleMesh>`.
    :meth:`GraspFile.to_dict` writes the resolved absolute path.

A contact gives exactly one of

``position: [x, y(, z)]``
    A point in the file's frame.  With an object the point must lie on its surface within the
    position tolerance (below); the face, edge or surface it lies on supplies the inward normal.
``on: {edge: k, distance: l}`` (polygon)
    On edge ``k`` numbered **from 1** as in the papers: edge ``k`` runs from vertex ``k`` to vertex
    ``k + 1`` of the file's vertex list (the last edge closes the polygon), and ``l`` is the distance
    from vertex ``k``, ``0 <= l <= L_k`` (Yu, Li & Tsuji, eq. 9).  The numbering follows the file
    even when the geometry reorients a clockwise polygon.
``on: {surface: k, params: [a, b]}`` (surfaces)
    On surface ``k`` numbered **from 0** (the index in the ``surfaces`` list), at its parameters.

Conventions
-----------
* Lengths are in the file's unit (``units`` is informative only), angles in radians, ``mu_spin`` in
  length units.  Positions are used as written, in the file's frame; torques are about that frame's
  origin.
* Normals point into the object.  Without an object every contact needs a ``normal``; a non-unit
  normal is normalised and a zero one is an error.  With an object the surface supplies the normal;
  a ``normal`` in the file is then optional and only checked: it must agree with the surface normal
  to within ``normal_tol`` radians (default :data:`NORMAL_TOL` = 1e-4 rad, which accepts normals
  written to four or more significant digits).  Where a point lies on several faces, edges or
  surfaces (an edge of a polyhedron, a vertex of a polygon, a seam between two surfaces) the given
  normal chooses among them; without one the first (lowest index) wins.
* A position must lie within ``position_rtol`` times the object's size of its surface (default
  :data:`POSITION_RTOL` = 1e-6; the size is the bounding-box diagonal of the vertices of a polygon,
  polyhedron, plane patch or (scaled) mesh, ``hypot(axial length, 2 radius)`` for a cylinder,
  ``2 (R + r)`` for a torus, and the largest of these for a list of surfaces), so positions written to
  about six significant digits are accepted whatever the unit.  On a mesh the faces within the
  tolerance are found by closest-point queries (:meth:`TriangleMesh.faces_near
  <graspkit.geometry.mesh.TriangleMesh.faces_near>`); a position farther than the tolerance from every
  face is an error that says how far it is and where the nearest surface point is.  As on every
  object, the position itself is used as written.
* YAML is read with YAML 1.2 scalars: ``on``, ``off``, ``yes`` and ``no`` are strings (so the key
  ``on:`` needs no quotes) and ``1e-3`` is a number.  Duplicate keys are an error in YAML and JSON.

Every error is a :class:`~graspkit.errors.SpecError` (or, for unusable geometry,
:class:`~graspkit.errors.DegenerateGeometryError`) whose one-line message starts with the field path
and ends with the bad value: ``contacts[2].mu: must be > 0, got -0.1``.  :func:`load_grasp_file`
prefixes the file name.

The same schema is published as JSON Schema (draft 2020-12) in ``graspkit/schema/grasp.schema.json``
(:func:`grasp_schema`).  The validator here is the reference: it also checks what JSON Schema cannot
express (positions on the surface, normals against the surface, coincident contacts, index ranges,
geometry).

References
----------
Y. Zheng and W.-H. Qian, IJRR 24(4), 2005, section 6 (the wedge and pipe examples);
Y. Yu, Y. Li and S. Tsuji, "A Novel Analytical Method for Finger Position Regions on Grasped Object",
eq. (9) and section 5 (the quadrilateral).
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Callable

import numpy as np

from .contacts import MODEL_NAMES, ContactModel, make_contact
from .errors import DegenerateGeometryError, GraspkitError, MissingExtraError, SpecError
from .grasp import Grasp

__all__ = [
    "GraspFile",
    "ContactLocation",
    "load_grasp_file",
    "parse_grasp",
    "grasp_schema",
    "POSITION_RTOL",
    "NORMAL_TOL",
]

#: Default relative position tolerance (times the object's size) for a contact on the surface.
POSITION_RTOL = 1e-6
#: Default angle tolerance (radians) between a normal given in the file and the surface's normal.
NORMAL_TOL = 1e-4

TOP_KEYS = ("units", "name", "description", "object", "contacts")
OBJECT_KINDS = ("polygon", "polyhedron", "surfaces", "mesh")
MESH_KEYS = ("path", "scale")
MESH_SUFFIXES = (".stl", ".obj", ".ply")
#: A watertight mesh whose volume is below this times the cube of its bounding-box diagonal is flat:
#: its inward normals are not defined.
MESH_VOLUME_RTOL = 1e-9
CONTACT_KEYS = ("model", "position", "normal", "mu", "mu_spin", "on")
SURFACE_KEYS = {
    "plane": ("type", "vertices"),
    "cylinder": ("type", "center", "axis", "radius", "axial_range", "x_axis", "y_axis", "angle_range"),
    "torus": (
        "type", "center", "axis", "major_radius", "minor_radius", "major_range", "minor_range", "x_axis", "y_axis",
    ),
}
SURFACE_REQUIRED = {
    "plane": ("vertices",),
    "cylinder": ("center", "axis", "radius", "axial_range", "x_axis"),
    "torus": ("center", "axis", "major_radius", "minor_radius", "major_range", "x_axis"),
}
SUFFIXES = {".yaml": "yaml", ".yml": "yaml", ".json": "json"}

_MISSING = object()


# ----------------------------------------------------------------------------- results


@dataclass(frozen=True)
class ContactLocation:
    """Where a contact lies on the file's object.

    Attributes
    ----------
    kind : str
        ``"edge"`` (polygon), ``"face"`` (polyhedron or mesh) or ``"surface"`` (list of surfaces).
    index : int
        0-based index in the geometry object's own numbering: the edge of the (counter-clockwise)
        :class:`~graspkit.geometry.Polygon`, the face of the polyhedron or of the
        :class:`~graspkit.geometry.mesh.TriangleMesh` (after its zero-area faces are dropped), the
        surface in the list.
        (Grasp files number polygon edges from 1; ``index`` is that number minus one unless the
        polygon was given clockwise.)
    params : tuple of float
        ``(distance,)`` along the edge from its start for an edge, ``()`` for a face, the surface
        parameters for a surface.
    """

    kind: str
    index: int
    params: tuple[float, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "index": self.index, "params": list(self.params)}


@dataclass(frozen=True, eq=False)
class GraspFile:
    """A validated grasp file.

    Attributes
    ----------
    units : str or None
        The file's length unit (informative).
    object : Polygon, Polyhedron, tuple of surfaces, TriangleMesh, or None
    grasp : Grasp or None
        The contacts, or None when the file has none (valid, e.g. a polygon for finger-position
        regions).
    source : str
        The file name, or ``"<dict>"`` for :func:`parse_grasp` without a source.
    name, description : str or None
    locations : tuple of (ContactLocation or None)
        One per contact: where it lies on the object (None without an object).
    object_spec : dict or None
        The object as validated, in file form (lists of floats); :meth:`to_dict` writes it back.
    """

    units: str | None
    object: Any
    grasp: Grasp | None
    source: str = "<dict>"
    name: str | None = None
    description: str | None = None
    locations: tuple[ContactLocation | None, ...] = ()
    object_spec: dict[str, Any] | None = field(default=None, repr=False)

    @property
    def object_kind(self) -> str | None:
        """``"polygon"``, ``"polyhedron"``, ``"surfaces"``, ``"mesh"`` or None."""
        return None if self.object_spec is None else next(iter(self.object_spec))

    @property
    def n_contacts(self) -> int:
        return 0 if self.grasp is None else len(self.grasp)

    def require_grasp(self, purpose: str = "this analysis") -> Grasp:
        """The grasp, or :class:`SpecError` naming ``contacts`` when the file has none."""
        if self.grasp is None:
            where = "" if self.source == "<dict>" else f"{self.source}: "
            raise SpecError(f"{where}contacts: {purpose} needs at least one contact, got none")
        return self.grasp

    def summary(self) -> str:
        """One line: object kind, number of contacts and their models, units."""
        if self.object_spec is None:
            obj = "no object"
        else:
            kind = self.object_kind
            spec = self.object_spec[kind]
            if kind == "polygon":
                obj = f"polygon ({len(spec['vertices'])} vertices)"
            elif kind == "polyhedron":
                obj = f"polyhedron ({len(spec['vertices'])} vertices, {len(spec['faces'])} faces)"
            elif kind == "mesh":
                mesh = self.object
                scale = f", scale {spec['scale']:g}" if "scale" in spec else ""
                obj = f"mesh {Path(spec['path']).name} ({len(mesh.vertices)} vertices, {len(mesh.faces)} faces{scale})"
            else:
                types = ", ".join(s["type"] for s in spec)
                obj = f"{len(spec)} surfaces ({types})"
        n = self.n_contacts
        if n:
            counts: dict[str, int] = {}
            for c in self.grasp.contacts:  # type: ignore[union-attr]
                counts[c.model.value] = counts.get(c.model.value, 0) + 1
            models = ", ".join(f"{k} {v}" for k, v in counts.items())
            dim = "planar" if self.grasp.dim == 2 else "spatial"  # type: ignore[union-attr]
            cts = f"{n} {dim} contact{'s' if n != 1 else ''} ({models})"
        else:
            cts = "0 contacts"
        units = f", units {self.units}" if self.units else ""
        return f"{obj}, {cts}{units}"

    def to_dict(self) -> dict[str, Any]:
        """The file in its own format (resolved positions and inward normals; accepted by
        :func:`parse_grasp` and by the JSON Schema)."""
        out: dict[str, Any] = {}
        for key in ("units", "name", "description"):
            if getattr(self, key) is not None:
                out[key] = getattr(self, key)
        if self.object_spec is not None:
            out["object"] = json.loads(json.dumps(self.object_spec))
        if self.grasp is not None:
            out["contacts"] = [c.to_dict() for c in self.grasp.contacts]
        return out


def grasp_schema() -> dict[str, Any]:
    """The grasp-file JSON Schema (draft 2020-12) shipped in ``graspkit/schema/grasp.schema.json``."""
    text = resources.files("graspkit").joinpath("schema/grasp.schema.json").read_text(encoding="utf-8")
    return json.loads(text)


# ----------------------------------------------------------------------------- reading files


def load_grasp_file(path: str | Path, *, position_rtol: float = POSITION_RTOL, normal_tol: float = NORMAL_TOL) -> GraspFile:
    """Read and validate a grasp file (``.yaml``/``.yml`` needs PyYAML, ``.json`` does not).

    Parameters
    ----------
    path : str or Path
    position_rtol, normal_tol : float
        See :func:`parse_grasp`.

    Returns
    -------
    GraspFile

    Raises
    ------
    SpecError, DegenerateGeometryError
        Malformed file or invalid content; the message starts with the file name, then the field
        path (or the line and column of a syntax error).
    MissingExtraError
        A YAML file without PyYAML installed (``pip install graspkit[yaml]``), or a mesh object
        without trimesh (``pip install graspkit[mesh]``).
    OSError
        The file cannot be read (missing, a directory, no permission).
    """
    p = Path(path)
    kind = SUFFIXES.get(p.suffix.lower())
    if kind is None:
        raise SpecError(f"{p}: unknown file type {p.suffix or '(none)'!r}, expected .yaml, .yml or .json")
    raw = p.read_bytes()
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise SpecError(f"{p}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    data = _load_yaml(text, str(p)) if kind == "yaml" else _load_json(text, str(p))
    try:
        return parse_grasp(data, source=str(p), position_rtol=position_rtol, normal_tol=normal_tol,
                           base_dir=p.parent)
    except (GraspkitError, MissingExtraError) as exc:
        raise type(exc)(f"{p}: {exc}") from exc


def _load_json(text: str, source: str) -> Any:
    def pairs(items: list[tuple[str, Any]]) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for k, v in items:
            if k in out:
                raise SpecError(f"{source}: invalid JSON: duplicate key {k!r}")
            out[k] = v
        return out

    try:
        return json.loads(text, object_pairs_hook=pairs)
    except json.JSONDecodeError as exc:
        raise SpecError(f"{source}: invalid JSON at line {exc.lineno}, column {exc.colno}: {exc.msg}") from None
    except RecursionError:
        raise SpecError(f"{source}: invalid JSON: nested too deeply") from None


_YAML_LOADER: Any = None


def _yaml_loader() -> Any:
    """A SafeLoader with YAML 1.2 booleans and floats and an error on duplicate keys (built lazily)."""
    global _YAML_LOADER
    if _YAML_LOADER is not None:
        return _YAML_LOADER
    try:
        import yaml
    except ImportError:
        raise MissingExtraError(
            "reading YAML grasp files needs PyYAML: install graspkit[yaml] (or write the file as .json)"
        ) from None

    class Loader(yaml.SafeLoader):
        def construct_mapping(self, node: Any, deep: bool = False) -> Any:
            if isinstance(node, yaml.MappingNode):
                seen = set()
                for key_node, _ in node.value:  # explicit keys only (before merging `<<` keys in)
                    if key_node.tag == "tag:yaml.org,2002:merge":
                        continue
                    key = self.construct_object(key_node, deep=deep)
                    try:
                        if key in seen:
                            raise yaml.constructor.ConstructorError(
                                "while constructing a mapping", node.start_mark, f"duplicate key {key!r}", key_node.start_mark
                            )
                        seen.add(key)
                    except TypeError:  # unhashable key: the base class reports it
                        pass
            return super().construct_mapping(node, deep=deep)

    bool_tag = "tag:yaml.org,2002:bool"
    float_tag = "tag:yaml.org,2002:float"
    Loader.yaml_implicit_resolvers = {
        ch: [(tag, rx) for tag, rx in resolvers if tag not in (bool_tag, float_tag)]
        for ch, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
    }
    Loader.add_implicit_resolver(bool_tag, re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"), list("tTfF"))
    Loader.add_implicit_resolver(
        float_tag,
        re.compile(
            r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
                |[-+]?\.[0-9_]+(?:[eE][-+]?[0-9]+)?
                |[-+]?\.(?:inf|Inf|INF)
                |\.(?:nan|NaN|NAN))$""",
            re.X,
        ),
        list("-+0123456789."),
    )
    _YAML_LOADER = (yaml, Loader)
    return _YAML_LOADER


def _load_yaml(text: str, source: str) -> Any:
    yaml, loader = _yaml_loader()
    try:
        return yaml.load(text, Loader=loader)  # noqa: S506 -- a SafeLoader subclass
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = " ".join(str(x) for x in (exc.context, exc.problem) if x)
        raise SpecError(f"{source}: invalid YAML{where}: {problem}") from None
    except yaml.YAMLError as exc:
        raise SpecError(f"{source}: invalid YAML: {' '.join(str(exc).split())}") from None
    except RecursionError:
        raise SpecError(f"{source}: invalid YAML: nested too deeply") from None


# ----------------------------------------------------------------------------- field helpers


def _show(value: Any, limit: int = 80) -> str:
    """A short one-line rendering of a value from the file."""
    if isinstance(value, (list, tuple)):
        try:
            text = json.dumps(value, allow_nan=True, default=repr)
        except (TypeError, ValueError):
            text = repr(value)
    elif isinstance(value, dict):
        text = "a mapping with keys " + ", ".join(str(k) for k in value) if value else "an empty mapping"
    elif isinstance(value, np.ndarray):
        text = json.dumps(value.tolist())
    else:
        text = repr(value)
    text = " ".join(text.split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _fail(path: str, problem: str, value: Any = _MISSING) -> None:
    got = "" if value is _MISSING else f", got {_show(value)}"
    raise SpecError(f"{path}: {problem}{got}")


def _join(path: str, key: str) -> str:
    return key if not path else f"{path}.{key}"


def _mapping(value: Any, path: str, allowed: tuple[str, ...], required: tuple[str, ...] = ()) -> dict[str, Any]:
    if not isinstance(value, dict):
        _fail(path, "must be a mapping", value)
    for key in value:
        if key not in allowed:
            hint = ""
            if key is True or key is False:
                hint = " -- YAML 1.1 reads a bare on/yes/off/no key as a boolean; quote it"
            _fail(_join(path, str(key)), f"unknown key (allowed: {', '.join(allowed)}){hint}")
    for key in required:
        if key not in value:
            _fail(_join(path, key), "missing (required)")
    return value


def _number(value: Any, path: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        _fail(path, "must be a number", value)
    v = float(value)
    if not math.isfinite(v):
        _fail(path, "must be finite", value)
    return v


def _positive(value: Any, path: str) -> float:
    v = _number(value, path)
    if v <= 0:
        _fail(path, "must be > 0", value)
    return v


def _integer(value: Any, path: str, lo: int, hi: int, what: str = "") -> int:
    """An integer in ``[lo, hi]`` (an integral float such as 2.0 is accepted, as in JSON Schema)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or (
        isinstance(value, float) and not (math.isfinite(value) and value.is_integer())
    ):
        _fail(path, f"must be an integer{what}", value)
    v = int(value)
    if not lo <= v <= hi:
        _fail(path, f"must be from {lo} to {hi}{what}", value)
    return v


def _string(value: Any, path: str) -> str:
    if not isinstance(value, str):
        _fail(path, "must be a string", value)
    return value


def _vector(value: Any, path: str, dims: tuple[int, ...], why: str = "") -> list[float]:
    want = " or ".join(str(d) for d in dims)
    if not isinstance(value, (list, tuple)) or len(value) not in dims:
        _fail(path, f"must be a list of {want} numbers{why}", value)
    return [_number(x, f"{path}[{j}]") for j, x in enumerate(value)]


def _direction(value: Any, path: str, dims: tuple[int, ...], why: str = "") -> list[float]:
    vec = _vector(value, path, dims, why)
    if not any(vec):
        _fail(path, "must be a non-zero vector", value)
    return vec


def _range(value: Any, path: str) -> list[float]:
    lo, hi = _vector(value, path, (2,))
    if not lo < hi:
        _fail(path, "must be [lo, hi] with lo < hi", value)
    return [lo, hi]


def _list(value: Any, path: str, min_len: int, what: str) -> list[Any]:
    if not isinstance(value, (list, tuple)):
        _fail(path, f"must be a list of {what}", value)
    if len(value) < min_len:
        _fail(path, f"must have at least {min_len} {what}", value)
    return list(value)


def _wrap(path: str, build: Callable[[], Any]) -> Any:
    """Run a geometry constructor, prefixing the field path to its error message."""
    try:
        return build()
    except GraspkitError as exc:
        msg = str(exc)
        m = re.match(r"^([A-Za-z_][\w.\[\]]*): ", msg)
        raise type(exc)(f"{path}.{msg}" if m else f"{path}: {msg}") from exc


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    """Angle (radians) between two non-zero vectors of the same dimension, accurate near 0 and pi."""
    a = a / np.linalg.norm(a)
    b = b / np.linalg.norm(b)
    if a.shape[0] == 2:
        cross = abs(a[0] * b[1] - a[1] * b[0])
    else:
        cross = float(np.linalg.norm(np.cross(a, b)))
    return float(math.atan2(cross, float(a @ b)))


def _fmt_vec(v: Any) -> str:
    arr = np.asarray(v, dtype=float)
    arr = np.where(np.abs(arr) <= 1e-12 * np.max(np.abs(arr)), 0.0, arr)  # rounding noise of unit vectors
    return "[" + ", ".join(f"{float(x):.6g}" for x in arr) + "]"


# ----------------------------------------------------------------------------- objects


@dataclass
class _Object:
    """The parsed object with what the contact parser needs."""

    kind: str
    geometry: Any
    spec: dict[str, Any]
    dim: int
    size: float
    file_vertices: np.ndarray | None = None  # polygon: the vertices in file order


def _bbox_diag(points: Any) -> float:
    pts = np.asarray(points, dtype=float)
    return float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0)))


def _parse_mesh(body: Any, base_dir: Path) -> _Object:
    """``object.mesh: {path, scale}``: read, scale and check the mesh (trimesh, the ``mesh`` extra)."""
    path = "object.mesh"
    _mapping(body, path, MESH_KEYS, ("path",))
    raw = body["path"]
    if not isinstance(raw, str) or not raw.strip():
        _fail(f"{path}.path", "must be a non-empty string (a mesh file, relative to the grasp file)", raw)
    scale = _positive(body["scale"], f"{path}.scale") if "scale" in body else None
    file = Path(raw)
    if not file.is_absolute():
        file = base_dir / file
    file = file.resolve()  # absolute, also for a missing file (named so in the message)
    if file.suffix.lower() not in MESH_SUFFIXES:
        _fail(f"{path}.path", f"must name an .stl, .obj or .ply file, not {file.suffix or 'no extension'!r}", raw)
    if not file.exists():
        _fail(f"{path}.path", f"no such file {str(file)!r}", raw)
    if not file.is_file():
        _fail(f"{path}.path", f"not a file: {str(file)!r}", raw)
    from .geometry import mesh as meshmod

    try:
        mesh = meshmod.load_mesh(file)
    except MissingExtraError:
        raise MissingExtraError(
            f"{path}: a mesh object needs trimesh: install graspkit[mesh] (pip install 'graspkit[mesh]')"
        ) from None
    except GraspkitError as exc:
        why = str(exc)
        why = why[len(str(file)) + 2:] if why.startswith(f"{file}: ") else why
        raise type(exc)(f"{path}.path: {why}, got {_show(raw)}") from None
    except OSError as exc:
        _fail(f"{path}.path", f"cannot read the file: {exc.strerror or exc}", raw)
    if scale is not None:
        mesh = meshmod.TriangleMesh.from_arrays(scale * mesh.vertices, mesh.faces, source=mesh.source)
    if not mesh.watertight:
        edges = np.sort(np.concatenate([mesh.faces[:, [0, 1]], mesh.faces[:, [1, 2]], mesh.faces[:, [2, 0]]]), axis=1)
        _, counts = np.unique(edges, axis=0, return_counts=True)
        bad = int(np.sum(counts != 2))
        what = f"{bad} open or non-manifold edges" if bad else "inconsistently oriented faces"
        raise DegenerateGeometryError(
            f"{path}.path: the mesh is not watertight ({what}), so inward normals are undefined, got {_show(raw)}")
    size = mesh.size
    vol = mesh.volume
    if not vol > MESH_VOLUME_RTOL * size**3:
        raise DegenerateGeometryError(
            f"{path}.path: the mesh encloses no volume ({vol:.3g} for a bounding-box diagonal of {size:.3g}), "
            f"so inward normals are undefined, got {_show(raw)}")
    spec: dict[str, Any] = {"path": str(file)}
    if scale is not None:
        spec["scale"] = scale
    return _Object("mesh", mesh, {"mesh": spec}, 3, size)


def _parse_object(value: Any, base_dir: Path = Path(".")) -> _Object:
    from . import geometry  # the geometry layer (numpy/scipy only)

    path = "object"
    if not isinstance(value, dict):
        _fail(path, f"must be a mapping with one of {', '.join(OBJECT_KINDS)}", value)
    for key in value:
        if key not in OBJECT_KINDS:
            _fail(_join(path, str(key)), f"unknown key (allowed: {', '.join(OBJECT_KINDS)})")
    given = [k for k in OBJECT_KINDS if k in value]
    if len(given) != 1:
        _fail(path, f"exactly one of {', '.join(OBJECT_KINDS)}, got {', '.join(given) if given else 'none'}")
    kind = given[0]
    body = value[kind]
    path = f"object.{kind}"
    if kind == "mesh":
        return _parse_mesh(body, base_dir)

    if kind == "polygon":
        _mapping(body, path, ("vertices",), ("vertices",))
        verts = [_vector(v, f"{path}.vertices[{j}]", (2,)) for j, v in enumerate(_list(body["vertices"], f"{path}.vertices", 3, "vertices"))]
        poly = _wrap(path, lambda: geometry.Polygon.from_vertices(verts))
        return _Object(kind, poly, {kind: {"vertices": verts}}, 2, _bbox_diag(verts), np.asarray(verts, dtype=float))

    if kind == "polyhedron":
        _mapping(body, path, ("vertices", "faces"), ("vertices", "faces"))
        verts = [_vector(v, f"{path}.vertices[{j}]", (3,)) for j, v in enumerate(_list(body["vertices"], f"{path}.vertices", 4, "vertices"))]
        faces = []
        for j, face in enumerate(_list(body["faces"], f"{path}.faces", 4, "faces")):
            fpath = f"{path}.faces[{j}]"
            idx = [
                _integer(x, f"{fpath}[{k}]", 0, len(verts) - 1, " (a 0-based vertex index)")
                for k, x in enumerate(_list(face, fpath, 3, "vertex indices"))
            ]
            if len(set(idx)) != len(idx):
                _fail(fpath, "repeats a vertex index", face)
            faces.append(idx)
        poly = _wrap(path, lambda: geometry.Polyhedron.from_faces(verts, faces))
        return _Object(kind, poly, {kind: {"vertices": verts, "faces": faces}}, 3, _bbox_diag(verts))

    surfaces = []
    specs = []
    sizes = []
    for k, item in enumerate(_list(body, path, 1, "surfaces")):
        spath = f"{path}[{k}]"
        if not isinstance(item, dict):
            _fail(spath, "must be a mapping with a type", item)
        if "type" not in item:
            _fail(f"{spath}.type", f"missing (required: one of {', '.join(SURFACE_KEYS)})")
        stype = item["type"]
        if stype not in SURFACE_KEYS:
            _fail(f"{spath}.type", f"must be one of {', '.join(SURFACE_KEYS)}", stype)
        _mapping(item, spath, SURFACE_KEYS[stype], SURFACE_REQUIRED[stype])
        spec: dict[str, Any] = {"type": stype}
        if stype == "plane":
            verts = [_vector(v, f"{spath}.vertices[{j}]", (3,)) for j, v in enumerate(_list(item["vertices"], f"{spath}.vertices", 3, "vertices"))]
            spec["vertices"] = verts
            surf = _wrap(spath, lambda: geometry.PlanePatch.from_vertices(verts))
            sizes.append(_bbox_diag(verts))
        elif stype == "cylinder":
            spec["center"] = _vector(item["center"], f"{spath}.center", (3,))
            spec["axis"] = _direction(item["axis"], f"{spath}.axis", (3,))
            spec["radius"] = _positive(item["radius"], f"{spath}.radius")
            spec["axial_range"] = _range(item["axial_range"], f"{spath}.axial_range")
            spec["x_axis"] = _direction(item["x_axis"], f"{spath}.x_axis", (3,))
            if "y_axis" in item:
                spec["y_axis"] = _direction(item["y_axis"], f"{spath}.y_axis", (3,))
            if "angle_range" in item:
                spec["angle_range"] = _range(item["angle_range"], f"{spath}.angle_range")
            s = dict(spec)
            surf = _wrap(spath, lambda: geometry.Cylinder.create(
                s["center"], s["axis"], s["radius"], s["axial_range"], s["x_axis"], s.get("y_axis"),
                angle_range=s.get("angle_range")))
            sizes.append(math.hypot(spec["axial_range"][1] - spec["axial_range"][0], 2 * spec["radius"]))
        else:
            spec["center"] = _vector(item["center"], f"{spath}.center", (3,))
            spec["axis"] = _direction(item["axis"], f"{spath}.axis", (3,))
            spec["major_radius"] = _positive(item["major_radius"], f"{spath}.major_radius")
            spec["minor_radius"] = _positive(item["minor_radius"], f"{spath}.minor_radius")
            spec["major_range"] = _range(item["major_range"], f"{spath}.major_range")
            if "minor_range" in item:
                spec["minor_range"] = _range(item["minor_range"], f"{spath}.minor_range")
            spec["x_axis"] = _direction(item["x_axis"], f"{spath}.x_axis", (3,))
            if "y_axis" in item:
                spec["y_axis"] = _direction(item["y_axis"], f"{spath}.y_axis", (3,))
            s = dict(spec)
            kwargs = {"minor_range": tuple(s["minor_range"])} if "minor_range" in s else {}
            surf = _wrap(spath, lambda: geometry.TorusSection.create(
                s["center"], s["axis"], s["major_radius"], s["minor_radius"], s["major_range"], s["x_axis"],
                s.get("y_axis"), **kwargs))
            sizes.append(2 * (spec["major_radius"] + spec["minor_radius"]))
        surfaces.append(surf)
        specs.append(spec)
    return _Object(kind, tuple(surfaces), {kind: specs}, 3, max(sizes))


# ----------------------------------------------------------------------------- contacts


@dataclass
class _Candidate:
    location: ContactLocation
    point: np.ndarray
    normal: np.ndarray
    label: str  # "edge 2", "face 3", "surfaces[1]"


def _choose(cands: list[_Candidate], given_normal: np.ndarray | None, path: str, tol: float) -> _Candidate:
    """The first candidate whose normal agrees with the given one (or the first, without one)."""
    if given_normal is None:
        return cands[0]
    for c in cands:
        if _angle(given_normal, c.normal) <= tol:
            return c
    c = cands[0]
    ang = _angle(given_normal, c.normal)
    others = f" (nor with any of {', '.join(x.label for x in cands[1:])})" if len(cands) > 1 else ""
    _fail(
        f"{path}.normal",
        f"disagrees with the inward normal {_fmt_vec(c.normal)} of {c.label} by {ang:.3g} rad{others} "
        f"(tolerance {tol:.3g} rad)",
        list(map(float, given_normal)),
    )
    raise AssertionError  # unreachable


def _off(exc: SpecError, path: str, raw: Any) -> SpecError:
    """``point [..] is off the surface by D (tolerance T)`` -> ``path.position: off ..., got [..]``."""
    msg = re.sub(r"^point \[[^\]]*\] (is )?", "", str(exc))
    return SpecError(f"{path}.position: {msg}, got {_show(raw)}")


def _locate_polygon(obj: _Object, p: np.ndarray, tol: float, path: str, raw: Any) -> list[_Candidate]:
    poly = obj.geometry
    try:
        hits = poly.locate_all(p, tol=tol)
    except SpecError as exc:
        raise _off(exc, path, raw) from None
    return [
        _Candidate(ContactLocation("edge", i, (float(l),)), p, np.asarray(poly.inward_normals[i], dtype=float),
                   f"edge {_file_edge(obj, i)}")
        for i, l in hits
    ]


def _file_edge(obj: _Object, i: int) -> int:
    """The file's 1-based number of the geometry polygon's edge ``i``."""
    n = obj.geometry.n_edges
    return i + 1 if not obj.geometry.reoriented else (n - 2 - i) % n + 1


def _locate_polyhedron(obj: _Object, p: np.ndarray, tol: float, path: str, raw: Any) -> list[_Candidate]:
    poly = obj.geometry
    try:
        faces = poly.locate_all(p, tol=tol)
    except SpecError as exc:
        raise _off(exc, path, raw) from None
    normals = np.asarray(poly.face_normals, dtype=float)
    return [_Candidate(ContactLocation("face", int(f), ()), p, normals[int(f)], f"face {int(f)}") for f in faces]


def _locate_mesh(obj: _Object, p: np.ndarray, tol: float, path: str, raw: Any) -> list[_Candidate]:
    """Every mesh face within ``tol`` of the point (in face order), each with the closest point on it."""
    mesh = obj.geometry
    faces, _ = mesh.faces_near(p, tol)
    if faces.size == 0:
        snap = mesh.snap(p)
        _fail(f"{path}.position",
              f"off the mesh surface by {float(snap.distances):.6g} (nearest point {_fmt_vec(snap.positions)} on face "
              f"{int(snap.faces)}; tolerance {tol:.3g})", raw)
    # the position is used as written (within the tolerance of the surface), as on a polyhedron
    return [_Candidate(ContactLocation("face", int(f), ()), p, np.asarray(mesh.normals[int(f)], dtype=float),
                       f"mesh face {int(f)}") for f in faces]


def _locate_surfaces(obj: _Object, p: np.ndarray, tol: float, path: str, raw: Any) -> list[_Candidate]:
    """Every surface the point lies on, in list order."""
    cands = []
    errors = []
    for k, surf in enumerate(obj.geometry):
        try:
            params = np.asarray(surf.locate(p, tol=tol), dtype=float)
        except SpecError as exc:
            why = re.sub(r"^point \[[^\]]*\] (is )?", "", str(exc))
            errors.append(f"surfaces[{k}]: {re.sub(r' [(]tolerance [^)]*[)]$', '', why)}")
            continue
        cands.append(_Candidate(
            ContactLocation("surface", k, tuple(float(x) for x in params)), p,
            np.asarray(surf.normal(params), dtype=float), f"surfaces[{k}]"))
    if not cands:
        raise SpecError(
            f"{path}.position: not on any of the {len(obj.geometry)} surfaces within the tolerance {tol:.3g} "
            f"({'; '.join(errors)}), got {_show(raw)}"
        )
    return cands


def _contact_on(obj: _Object | None, on: Any, path: str, tol: float) -> _Candidate:
    opath = f"{path}.on"
    if obj is None:
        _fail(opath, "needs an object (polygon edges or surfaces); without one give position and normal")
    if obj.kind in ("polyhedron", "mesh"):
        _fail(opath, f"not available on a {obj.kind}: give the contact's position")
    if obj.kind == "polygon":
        _mapping(on, opath, ("edge", "distance"), ("edge", "distance"))
        poly = obj.geometry
        n = poly.n_edges
        k = _integer(on["edge"], f"{opath}.edge", 1, n, " (polygon edges are numbered from 1)")
        l = _number(on["distance"], f"{opath}.distance")
        fv = obj.file_vertices
        length = float(np.linalg.norm(fv[k % n] - fv[k - 1]))
        if not -tol <= l <= length + tol:
            _fail(f"{opath}.distance", f"must be in [0, {length:.6g}] (the length of edge {k})", on["distance"])
        l = min(max(l, 0.0), length)
        if poly.reoriented:  # geometry edge i is file edge k traversed backwards
            i, along = (n - 1 - k) % n, length - l
        else:
            i, along = k - 1, l
        point = np.asarray(poly.point_on_edge(i, along), dtype=float)
        return _Candidate(ContactLocation("edge", i, (float(along),)), point,
                          np.asarray(poly.inward_normals[i], dtype=float), f"edge {k}")
    _mapping(on, opath, ("surface", "params"), ("surface", "params"))
    surfaces = obj.geometry
    k = _integer(on["surface"], f"{opath}.surface", 0, len(surfaces) - 1, " (surfaces are numbered from 0)")
    params = _vector(on["params"], f"{opath}.params", (2,))
    surf = surfaces[k]

    def build() -> tuple[np.ndarray, np.ndarray]:
        pt = np.asarray(surf.point(params), dtype=float)
        surf.locate(pt, tol=tol)  # the point must lie on the patch (within its parameter ranges)
        return pt, np.asarray(surf.normal(params), dtype=float)

    try:
        point, normal = build()
    except SpecError as exc:
        raise SpecError(f"{opath}.params: not on surfaces[{k}] ({exc}), got {_show(on['params'])}") from None
    return _Candidate(ContactLocation("surface", k, tuple(params)), point, normal, f"surfaces[{k}]")


def _parse_contact(
    item: Any, i: int, obj: _Object | None, first_dim: int | None, position_tol: float, normal_tol: float
) -> tuple[Any, ContactLocation | None]:
    path = f"contacts[{i}]"
    if not isinstance(item, dict):
        _fail(path, "must be a mapping", item)
    _mapping(item, path, CONTACT_KEYS)
    if "model" not in item:
        _fail(f"{path}.model", f"missing (required: one of {', '.join(MODEL_NAMES)})")
    model_raw = item["model"]
    if not isinstance(model_raw, str) or model_raw not in MODEL_NAMES:
        _fail(f"{path}.model", f"must be one of {', '.join(MODEL_NAMES)}", model_raw)
    model = ContactModel(model_raw)

    # friction coefficients
    mu = item.get("mu")
    spin = item.get("mu_spin")
    if model.has_friction:
        if "mu" not in item:
            _fail(f"{path}.mu", f"missing (required for a {model.value} contact)")
        mu = _positive(mu, f"{path}.mu")
    elif "mu" in item:
        _fail(f"{path}.mu", "a frictionless contact takes no friction coefficient", mu)
    if model.is_soft:
        if "mu_spin" not in item:
            _fail(f"{path}.mu_spin", f"missing (required for a {model.value} contact)")
        spin = _positive(spin, f"{path}.mu_spin")
    elif "mu_spin" in item:
        _fail(f"{path}.mu_spin", f"only soft contacts take a torsional coefficient ({model.value} given)", spin)

    # where
    has_pos, has_on = "position" in item, "on" in item
    if has_pos and has_on:
        _fail(path, "give either position or on, not both")
    if not has_pos and not has_on:
        _fail(f"{path}.position", "missing (give position, or on: for a contact on an object's edge or surface)")
    dims: tuple[int, ...]
    if obj is not None:
        dims, why = (obj.dim,), f" (the object is a {obj.kind if obj.kind != 'surfaces' else 'list of surfaces'})"
    elif first_dim is not None:
        dims, why = (first_dim,), " (like contacts[0])"
    else:
        dims, why = (2, 3), ""
    position = None
    if has_pos:
        position = np.asarray(_vector(item["position"], f"{path}.position", dims, why), dtype=float)
        if obj is None and first_dim is None:
            dims, why = (position.shape[0],), " (like the position)"
    normal = None
    if "normal" in item:
        normal = np.asarray(_direction(item["normal"], f"{path}.normal", dims, why), dtype=float)

    if obj is None:
        if has_on:
            _contact_on(None, item["on"], path, position_tol)
        if normal is None:
            _fail(f"{path}.normal", "missing (required when the file has no object)")
        location = None
    else:
        if has_on:
            cand = _contact_on(obj, item["on"], path, position_tol)
            if normal is not None:
                _choose([cand], normal, path, normal_tol)
        else:
            locate = {"polygon": _locate_polygon, "polyhedron": _locate_polyhedron, "surfaces": _locate_surfaces,
                      "mesh": _locate_mesh}[obj.kind]
            cand = _choose(locate(obj, position, position_tol, path, item["position"]), normal, path, normal_tol)
        position, normal, location = cand.point + 0.0, cand.normal + 0.0, cand.location  # + 0.0: no -0.0

    if position.shape[0] == 2 and model.is_soft:
        _fail(f"{path}.model", "soft contacts have no planar version (use frictionless or hard)", model.value)
    contact = make_contact(position, normal, model, mu, spin, name=path)
    return contact, location


# ----------------------------------------------------------------------------- parse_grasp


def parse_grasp(
    data: Any,
    source: str = "<dict>",
    *,
    position_rtol: float = POSITION_RTOL,
    normal_tol: float = NORMAL_TOL,
    base_dir: str | Path | None = None,
) -> GraspFile:
    """Validate a grasp-file document (already parsed from YAML or JSON) and build its grasp.

    Parameters
    ----------
    data : dict
        The document; see the module docstring for the format.
    source : str
        Recorded in :attr:`GraspFile.source` (error messages do not include it; see
        :func:`load_grasp_file`).
    position_rtol : float, default :data:`POSITION_RTOL` (1e-6)
        How far a position may be from the object's surface, relative to the object's size.
    normal_tol : float, default :data:`NORMAL_TOL` (1e-4 rad)
        Largest angle between a normal given in the file and the surface's inward normal.
    base_dir : str or Path, optional
        Directory a relative ``object.mesh.path`` is read from (default: the current directory;
        :func:`load_grasp_file` passes the grasp file's directory).

    Returns
    -------
    GraspFile

    Raises
    ------
    SpecError, DegenerateGeometryError
        With a one-line message ``path: problem, got value``.
    MissingExtraError
        A mesh object without trimesh installed.

    Examples
    --------
    >>> gf = parse_grasp({"contacts": [
    ...     {"model": "hard", "position": [1, 0], "normal": [-1, 0], "mu": 0.5},
    ...     {"model": "hard", "position": [-1, 0], "normal": [2, 0], "mu": 0.5}]})
    >>> gf.grasp.normals.tolist()
    [[-1.0, 0.0], [1.0, 0.0]]
    """
    rtol = _positive(position_rtol, "position_rtol")
    ntol = _positive(normal_tol, "normal_tol")
    if not isinstance(data, dict):
        _fail("top level", f"must be a mapping with keys {', '.join(TOP_KEYS)}", data)
    _mapping(data, "", TOP_KEYS)
    meta = {k: (_string(data[k], k) if k in data else None) for k in ("units", "name", "description")}
    base = Path(base_dir) if base_dir is not None else Path(".")
    obj = _parse_object(data["object"], base) if "object" in data else None
    contacts_raw = data.get("contacts")
    contacts = []
    locations: list[ContactLocation | None] = []
    if "contacts" in data:
        if not isinstance(contacts_raw, (list, tuple)):
            _fail("contacts", "must be a list of contacts", contacts_raw)
        position_tol = rtol * obj.size if obj is not None else 0.0
        first_dim = None
        for i, item in enumerate(contacts_raw):
            contact, loc = _parse_contact(item, i, obj, first_dim, position_tol, ntol)
            first_dim = contact.dim if first_dim is None else first_dim
            contacts.append(contact)
            locations.append(loc)
    grasp = Grasp(contacts) if contacts else None
    return GraspFile(
        units=meta["units"],
        object=None if obj is None else obj.geometry,
        grasp=grasp,
        source=str(source),
        name=meta["name"],
        description=meta["description"],
        locations=tuple(locations),
        object_spec=None if obj is None else obj.spec,
    )
