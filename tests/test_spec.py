"""Grasp files: the shipped examples against the papers, the format's conventions, and every kind of
bad input (with the message it must produce), cross-checked against the published JSON Schema.

The bad-input table ``BAD_CASES`` is also run through the command line in ``test_cli.py``.
"""

from __future__ import annotations

import copy
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from graspkit import spec
from graspkit.errors import DegenerateGeometryError, GraspkitError, MissingExtraError, SpecError
from graspkit.spec import GraspFile, grasp_schema, load_grasp_file, parse_grasp

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
SQRT3 = math.sqrt(3.0)


def raw_example(name: str) -> dict:
    """An example file as the document it contains (before validation)."""
    return spec._load_yaml((EXAMPLES / f"{name}.yaml").read_text(encoding="utf-8"), name)


def mutated(name: str, change) -> dict:
    doc = copy.deepcopy(raw_example(name))
    change(doc)
    return doc


def _set(path: list, value):
    def change(doc):
        node = doc
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value

    return change


def _delete(path: list):
    def change(doc):
        node = doc
        for key in path[:-1]:
            node = node[key]
        del node[path[-1]]

    return change


def _rename(path: list, new: str):
    def change(doc):
        node = doc
        for key in path[:-1]:
            node = node[key]
        node[new] = node.pop(path[-1])

    return change


def _no_object(*contacts) -> dict:
    return {"contacts": list(contacts)}


HARD3 = {"model": "hard", "position": [0, 0, 0], "normal": [1, 0, 0], "mu": 0.5}

# ----------------------------------------------------------------------------- bad inputs
# (id, file suffix, payload, expected message fragments, schema)
#   payload: a dict/list (written as JSON), a str (written as is) or bytes.
#   schema:  True  -> the JSON Schema rejects it too;
#            False -> the schema accepts it: a check JSON Schema cannot express (the validator is
#                     the reference, see the schema's description);
#            "nan" -> not representable as JSON at all (NaN / infinity are not JSON numbers);
#            None  -> not a document (syntax error, encoding, file name).
BAD_CASES = [
    ("malformed_yaml", ".yaml", "contacts:\n  - model: hard\n    position: [1, 2\n", ["invalid YAML at line 4"], None),
    ("malformed_yaml_indent", ".yaml", "units: mm\n  name: x\n", ["invalid YAML at line 2"], None),
    ("malformed_json", ".json", '{"contacts": [}', ["invalid JSON at line 1, column 15"], None),
    ("duplicate_key_yaml", ".yaml", "units: mm\nunits: cm\n", ["invalid YAML at line 2", "duplicate key 'units'"], None),
    ("duplicate_key_json", ".json", '{"units": "mm", "units": "cm"}', ["invalid JSON: duplicate key 'units'"], None),
    ("unknown_file_type", ".txt", "units: mm\n", ["unknown file type '.txt'"], None),
    ("not_utf8", ".yaml", b"units: \xff\xfe\n", ["not UTF-8 text"], None),
    ("top_level_list", ".yaml", "- 1\n- 2\n", ["top level: must be a mapping", "got [1, 2]"], True),
    ("top_level_empty", ".yaml", "", ["top level: must be a mapping", "got None"], True),
    ("unknown_top_key", ".json", {"contact": []}, ["contact: unknown key (allowed: units, name, description, object, contacts)"], True),
    ("unknown_contact_key", ".json", mutated("wedge", _rename(["contacts", 0, "normal"], "nromal")),
     ["contacts[0].nromal: unknown key (allowed: model, position, normal, mu, mu_spin, on)"], True),
    ("unknown_object_key", ".json", mutated("quadrilateral", _rename(["object", "polygon", "vertices"], "vertex")),
     ["object.polygon.vertex: unknown key (allowed: vertices)"], True),
    ("unknown_object_kind", ".json", mutated("quadrilateral", _rename(["object", "polygon"], "polygn")),
     ["object.polygn: unknown key (allowed: polygon, polyhedron, surfaces, mesh)"], True),
    ("unknown_surface_key", ".json", mutated("pipe", _set(["object", "surfaces", 1, "radius"], 10)),
     ["object.surfaces[1].radius: unknown key (allowed: type, center, axis, major_radius"], True),
    ("unknown_on_key", ".json", mutated("pipe", _rename(["contacts", 0, "on", "params"], "param")),
     ["contacts[0].on.param: unknown key (allowed: surface, params)"], True),
    ("two_objects", ".json", mutated("wedge", _set(["object", "polygon"], {"vertices": [[0, 0], [1, 0], [0, 1]]})),
     ["object: exactly one of polygon, polyhedron, surfaces, mesh, got polygon, polyhedron"], True),
    ("empty_object", ".json", {"object": {}}, ["object: exactly one of polygon, polyhedron, surfaces, mesh, got none"], True),
    ("missing_model", ".json", mutated("wedge", _delete(["contacts", 1, "model"])), ["contacts[1].model: missing"], True),
    ("missing_mu", ".json", mutated("wedge", _delete(["contacts", 1, "mu"])),
     ["contacts[1].mu: missing (required for a hard contact)"], True),
    ("missing_mu_spin", ".json", mutated("wedge", _delete(["contacts", 0, "mu_spin"])),
     ["contacts[0].mu_spin: missing (required for a soft_elliptic contact)"], True),
    ("missing_faces", ".json", mutated("wedge", _delete(["object", "polyhedron", "faces"])),
     ["object.polyhedron.faces: missing (required)"], True),
    ("missing_normal_without_object", ".json", _no_object({"model": "hard", "position": [0, 0, 0], "mu": 0.5}),
     ["contacts[0].normal: missing (required when the file has no object)"], True),
    ("missing_position_and_on", ".json", mutated("wedge", _delete(["contacts", 0, "position"])),
     ["contacts[0].position: missing (give position, or on:"], True),
    ("position_and_on", ".json", mutated("pipe", _set(["contacts", 0, "position"], [0, 30, 50])),
     ["contacts[0]: give either position or on, not both"], True),
    ("bad_model", ".json", mutated("wedge", _set(["contacts", 0, "model"], "soft")),
     ["contacts[0].model: must be one of frictionless, hard, soft_linear, soft_elliptic, got 'soft'"], True),
    ("position_not_list", ".json", mutated("wedge", _set(["contacts", 0, "position"], "abc")),
     ["contacts[0].position: must be a list of 3 numbers (the object is a polyhedron), got 'abc'"], True),
    ("mu_string", ".json", mutated("wedge", _set(["contacts", 2, "mu"], "0.2")), ["contacts[2].mu: must be a number, got '0.2'"], True),
    ("mu_bool", ".json", mutated("wedge", _set(["contacts", 2, "mu"], True)), ["contacts[2].mu: must be a number, got True"], True),
    ("contacts_not_list", ".json", {"contacts": {"model": "hard"}}, ["contacts: must be a list of contacts"], True),
    ("contact_not_mapping", ".json", {"contacts": [[0, 0, 0]]}, ["contacts[0]: must be a mapping"], True),
    ("vertex_wrong_length", ".json", mutated("quadrilateral", _set(["object", "polygon", "vertices", 0], [2, 7, 0])),
     ["object.polygon.vertices[0]: must be a list of 2 numbers, got [2, 7, 0]"], True),
    ("face_index_not_integer", ".json", mutated("wedge", _set(["object", "polyhedron", "faces", 0, 0], 0.5)),
     ["object.polyhedron.faces[0][0]: must be an integer (a 0-based vertex index), got 0.5"], True),
    ("face_index_out_of_range", ".json", mutated("wedge", _set(["object", "polyhedron", "faces", 0, 0], 6)),
     ["object.polyhedron.faces[0][0]: must be from 0 to 5 (a 0-based vertex index), got 6"], False),
    ("name_not_string", ".json", {"name": 5}, ["name: must be a string"], True),
    ("units_null", ".yaml", "units:\ncontacts: []\n", ["units: must be a string, got None"], True),
    ("object_null", ".yaml", "object:\n", ["object: must be a mapping with one of polygon, polyhedron, surfaces"], True),
    ("contacts_null", ".yaml", "contacts:\n", ["contacts: must be a list of contacts, got None"], True),
    ("nan_yaml", ".yaml", "contacts:\n  - {model: hard, position: [0, .nan, 0], normal: [1, 0, 0], mu: 0.5}\n",
     ["contacts[0].position[1]: must be finite, got nan"], "nan"),
    ("nan_json", ".json", '{"contacts": [{"model": "hard", "position": [0, 0, 0], "normal": [1, 0, 0], "mu": NaN}]}',
     ["contacts[0].mu: must be finite, got nan"], "nan"),
    ("inf_yaml", ".yaml", "contacts:\n  - {model: hard, position: [0, 0, 0], normal: [1, 0, 0], mu: .inf}\n",
     ["contacts[0].mu: must be finite, got inf"], "nan"),
    ("inf_json_vertex", ".json", '{"object": {"polygon": {"vertices": [[0, 0], [1, 0], [0, -Infinity]]}}}',
     ["object.polygon.vertices[2][1]: must be finite, got -inf"], "nan"),
    ("zero_normal", ".json", mutated("wedge", _set(["contacts", 3, "normal"], [0, 0, 0])),
     ["contacts[3].normal: must be a non-zero vector, got [0, 0, 0]"], True),
    ("zero_normal_without_object", ".json", _no_object(dict(HARD3, normal=[0.0, 0.0, 0.0])),
     ["contacts[0].normal: must be a non-zero vector"], True),
    ("mu_negative", ".json", mutated("wedge", _set(["contacts", 2, "mu"], -0.1)), ["contacts[2].mu: must be > 0, got -0.1"], True),
    ("mu_zero", ".json", mutated("wedge", _set(["contacts", 1, "mu"], 0)), ["contacts[1].mu: must be > 0, got 0"], True),
    ("mu_spin_negative", ".json", mutated("wedge", _set(["contacts", 0, "mu_spin"], -2)),
     ["contacts[0].mu_spin: must be > 0, got -2"], True),
    ("mu_on_frictionless", ".json", mutated("wedge", _set(["contacts", 3, "mu"], 0.2)),
     ["contacts[3].mu: a frictionless contact takes no friction coefficient, got 0.2"], True),
    ("mu_zero_on_frictionless", ".json", mutated("wedge", _set(["contacts", 3, "mu"], 0)),
     ["contacts[3].mu: a frictionless contact takes no friction coefficient, got 0"], True),
    ("mu_spin_on_hard", ".json", mutated("wedge", _set(["contacts", 1, "mu_spin"], 0.2)),
     ["contacts[1].mu_spin: only soft contacts take a torsional coefficient (hard given), got 0.2"], True),
    ("coincident_contacts", ".json", mutated("wedge", _set(["contacts", 2, "position"], [25, 25, 25])),
     ["contacts[2].position: coincides with contacts[1].position"], False),
    ("coincident_without_object", ".json", _no_object(HARD3, dict(HARD3, normal=[-1, 0, 0])),
     ["contacts[1].position: coincides with contacts[0].position"], False),
    ("off_surface_polyhedron", ".json", mutated("wedge", _set(["contacts", 0, "position"], [-24, 25, 15])),
     ["contacts[0].position: off the surface by 1 (tolerance 0.000112)", "got [-24, 25, 15]"], False),
    ("off_surface_surfaces", ".json", mutated("pipe", lambda d: d["contacts"].append({"model": "hard", "position": [0, 30, 50.01], "mu": 0.4})),
     ["contacts[3].position: not on any of the 3 surfaces within the tolerance 0.0001", "surfaces[0]: off the surface by 0.01"], False),
    ("off_polygon", ".json", mutated("quadrilateral", lambda d: d["contacts"].append({"model": "hard", "position": [5, 5], "mu": 0.5})),
     ["contacts[3].position: off the polygon boundary by 2 (tolerance 1.21e-05), got [5, 5]"], False),
    ("normal_disagrees", ".json", mutated("wedge", _set(["contacts", 1, "normal"], [1, 0, 0])),
     ["contacts[1].normal: disagrees with the inward normal [-1, 0, 0] of face 1 by 3.14 rad (tolerance 0.0001 rad), got [1.0, 0.0, 0.0]"], False),
    ("normal_disagrees_slightly", ".json", mutated("wedge", _set(["contacts", 5, "normal"], [0, -0.5, -0.87])),
     ["contacts[5].normal: disagrees with the inward normal [0, -0.5, -0.866025] of face 4 by 0.00198 rad"], False),
    ("normal_disagrees_on_surface", ".json", mutated("pipe", _set(["contacts", 1, "normal"], [0, 1, -1])),
     ["contacts[1].normal: disagrees with the inward normal [0, -0.707107, 0.707107] of surfaces[1] by 3.14 rad"], False),
    ("dimension_2d_on_polyhedron", ".json", mutated("wedge", _set(["contacts", 0, "position"], [-25, 25])),
     ["contacts[0].position: must be a list of 3 numbers (the object is a polyhedron), got [-25, 25]"], True),
    ("dimension_3d_on_polygon", ".json", mutated("quadrilateral", lambda d: d["contacts"].append({"model": "hard", "position": [2, 5, 0], "mu": 0.5})),
     ["contacts[3].position: must be a list of 2 numbers (the object is a polygon), got [2, 5, 0]"], True),
    ("dimension_normal_on_polygon", ".json", mutated("quadrilateral", _set(["contacts", 0, "normal"], [1, 0, 0])),
     ["contacts[0].normal: must be a list of 2 numbers (the object is a polygon), got [1, 0, 0]"], True),
    ("dimension_mixed_without_object", ".json", _no_object(HARD3, {"model": "hard", "position": [1, 0], "normal": [-1, 0], "mu": 0.5}),
     ["contacts[1].position: must be a list of 3 numbers (like contacts[0]), got [1, 0]"], False),
    ("soft_on_polygon", ".json", mutated("quadrilateral", lambda d: d["contacts"][0].update(model="soft_linear", mu_spin=0.1)),
     ["contacts[0].model: soft contacts have no planar version"], True),
    ("on_without_object", ".json", _no_object({"model": "hard", "on": {"edge": 1, "distance": 0.5}, "normal": [1, 0], "mu": 0.5}),
     ["contacts[0].on: needs an object"], True),
    ("on_polyhedron", ".json", mutated("wedge", lambda d: d["contacts"][0].update(on={"surface": 0, "params": [0, 0]}) or d["contacts"][0].pop("position")),
     ["contacts[0].on: not available on a polyhedron"], True),
    ("edge_zero", ".json", mutated("quadrilateral", _set(["contacts", 0, "on", "edge"], 0)),
     ["contacts[0].on.edge: must be from 1 to 4 (polygon edges are numbered from 1), got 0"], True),
    ("edge_too_large", ".json", mutated("quadrilateral", _set(["contacts", 0, "on", "edge"], 5)),
     ["contacts[0].on.edge: must be from 1 to 4"], False),
    ("distance_beyond_edge", ".json", mutated("quadrilateral", _set(["contacts", 0, "on", "distance"], 6)),
     ["contacts[0].on.distance: must be in [0, 5] (the length of edge 1), got 6"], False),
    ("distance_negative", ".json", mutated("quadrilateral", _set(["contacts", 0, "on", "distance"], -1)),
     ["contacts[0].on.distance: must be in [0, 5]"], True),
    ("surface_index_out_of_range", ".json", mutated("pipe", _set(["contacts", 0, "on", "surface"], 3)),
     ["contacts[0].on.surface: must be from 0 to 2 (surfaces are numbered from 0), got 3"], False),
    ("params_outside_torus", ".json", mutated("pipe", _set(["contacts", 1, "on", "params"], [3.14159, 0.5])),
     ["contacts[1].on.params: not on surfaces[1]", "psi = 0.5 not in [1.5708, 3.14159]"], False),
    ("params_outside_cylinder", ".json", mutated("pipe", _set(["contacts", 0, "on", "params"], [1.5, 41])),
     ["contacts[0].on.params: not on surfaces[0]"], False),
    ("bad_surface_type", ".json", mutated("pipe", _set(["object", "surfaces", 0, "type"], "sphere")),
     ["object.surfaces[0].type: must be one of plane, cylinder, torus, got 'sphere'"], True),
    ("range_reversed", ".json", mutated("pipe", _set(["object", "surfaces", 0, "axial_range"], [40, 0])),
     ["object.surfaces[0].axial_range: must be [lo, hi] with lo < hi, got [40, 0]"], False),
    ("zero_axis", ".json", mutated("pipe", _set(["object", "surfaces", 0, "axis"], [0, 0, 0])),
     ["object.surfaces[0].axis: must be a non-zero vector"], True),
    ("axes_not_perpendicular", ".json", mutated("pipe", _set(["object", "surfaces", 0, "x_axis"], [0, 1, 0])),
     ["object.surfaces[0].x_axis: must be perpendicular to axis"], False),
    ("self_intersecting_polygon", ".json", {"object": {"polygon": {"vertices": [[0, 0], [1, 1], [1, 0], [0, 1]]}}},
     ["object.polygon.vertices: self-intersecting"], False),
    ("open_polyhedron", ".json", mutated("wedge", lambda d: d["object"]["polyhedron"]["faces"].pop()),
     ["object.polyhedron.faces: surface is open"], False),
    ("nonplanar_face", ".json", mutated("wedge", _set(["object", "polyhedron", "vertices", 2], [-25, 0, 50.5])),
     ["object.polyhedron.faces", "not planar"], False),
]
BAD_IDS = [c[0] for c in BAD_CASES]


def write_case(tmp_path: Path, case) -> Path:
    name, suffix, payload, _, _ = case
    path = tmp_path / f"{name}{suffix}"
    if isinstance(payload, bytes):
        path.write_bytes(payload)
    elif isinstance(payload, str):
        path.write_text(payload, encoding="utf-8")
    else:
        path.write_text(json.dumps(payload), encoding="utf-8")
    return path


@pytest.mark.parametrize("case", BAD_CASES, ids=BAD_IDS)
def test_bad_input_raises_one_line_error_naming_field(tmp_path, case):
    path = write_case(tmp_path, case)
    with pytest.raises(GraspkitError) as info:
        load_grasp_file(path)
    msg = str(info.value)
    assert "\n" not in msg
    assert msg.startswith(f"{path}: "), msg
    for fragment in case[3]:
        assert fragment in msg, f"{fragment!r} not in {msg!r}"


def test_error_types():
    with pytest.raises(DegenerateGeometryError):
        parse_grasp({"object": {"polygon": {"vertices": [[0, 0], [1, 1], [1, 0], [0, 1]]}}})
    with pytest.raises(SpecError, match=r"^contacts\[2\]\.mu: must be > 0, got -0\.1$"):
        parse_grasp(mutated("wedge", _set(["contacts", 2, "mu"], -0.1)))
    assert issubclass(SpecError, ValueError)


# ----------------------------------------------------------------------------- the JSON Schema


@pytest.fixture(scope="module")
def validator():
    jsonschema = pytest.importorskip("jsonschema")
    schema = grasp_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    return jsonschema.Draft202012Validator(schema)


def test_schema_is_package_data():
    from importlib import resources

    text = resources.files("graspkit").joinpath("schema/grasp.schema.json").read_text(encoding="utf-8")
    assert json.loads(text) == grasp_schema()


@pytest.mark.parametrize("name", ["wedge", "pipe", "quadrilateral", "mesh_box"])
def test_schema_accepts_examples_and_their_round_trip(validator, name):
    assert list(validator.iter_errors(raw_example(name))) == []
    gf = load_grasp_file(EXAMPLES / f"{name}.yaml")
    assert list(validator.iter_errors(gf.to_dict())) == []


def _document(case):
    _, suffix, payload, _, _ = case
    if isinstance(payload, str):
        return spec._load_yaml(payload, "x") if suffix == ".yaml" else json.loads(payload)
    return payload


@pytest.mark.parametrize("case", [c for c in BAD_CASES if c[4] is not None], ids=[c[0] for c in BAD_CASES if c[4] is not None])
def test_schema_agrees_with_validator_on_bad_input(validator, case):
    doc = _document(case)
    expect = case[4]
    if expect == "nan":
        # NaN and infinity are not JSON numbers: no JSON document can carry them.
        with pytest.raises(ValueError):
            json.dumps(doc, allow_nan=False)
        return
    errors = list(validator.iter_errors(doc))
    if expect is True:
        assert errors, f"the schema accepts {case[0]}"
    else:
        # Documented limit: JSON Schema cannot express this check; the validator catches it.
        assert errors == [], [e.message for e in errors]


# ----------------------------------------------------------------------------- the examples


def test_wedge_reproduces_paper_003_example_1():
    """Paper 003 section 6, Example 1: contact positions r_0i and inward face normals."""
    gf = load_grasp_file(EXAMPLES / "wedge.yaml")
    assert gf.units == "mm" and gf.object_kind == "polyhedron" and gf.grasp.dim == 3
    expected_r = [
        [-25, 25, 15], [25, 25, 25], [25, 50, 15], [-5, 0, 15], [-5, 25, 0],
        [0, 15 * SQRT3, 35], [0, 35 * SQRT3, 15],
    ]
    slope = [0, -0.5, -SQRT3 / 2]
    expected_n = [[1, 0, 0], [-1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, 0, 1], slope, slope]
    np.testing.assert_allclose(gf.grasp.positions, expected_r, rtol=0, atol=1e-12)
    np.testing.assert_allclose(gf.grasp.normals, expected_n, rtol=0, atol=1e-12)
    models = [c.model.value for c in gf.grasp.contacts]
    assert models == ["soft_elliptic", "hard", "hard"] + ["frictionless"] * 4
    assert [c.mu for c in gf.grasp.contacts] == [0.2, 0.2, 0.2, 0, 0, 0, 0]
    assert gf.grasp.contacts[0].mu_spin == 0.2
    # the vertices V1..V6 and the slanted face r2 + sqrt3 r3 = 50 sqrt3
    verts = np.array(gf.object_spec["polyhedron"]["vertices"])
    np.testing.assert_allclose(verts[0], [25, 50 * SQRT3, 0], atol=1e-12)
    for i in (5, 6):
        r = gf.grasp.positions[i]
        assert abs(r[1] + SQRT3 * r[2] - 50 * SQRT3) < 1e-12
    assert [loc.index for loc in gf.locations] == [0, 1, 1, 2, 3, 4, 4]


def test_pipe_reproduces_paper_003_example_2():
    """Paper 003 section 6, Example 2: r01 = (0, 30, 50), r02 = (0, -21.2132, 21.2132),
    r03 = (0, -50, -40), from the surface parameters (with S2's angles in the corrected order)."""
    gf = load_grasp_file(EXAMPLES / "pipe.yaml")
    assert gf.object_kind == "surfaces" and len(gf.object) == 3
    r = gf.grasp.positions
    np.testing.assert_allclose(r[0], [0, 30, 50], atol=1e-12)
    np.testing.assert_allclose(r[1], [0, -21.2132, 21.2132], atol=5e-5)
    np.testing.assert_allclose(r[1], [0, -15 * math.sqrt(2), 15 * math.sqrt(2)], atol=1e-12)
    np.testing.assert_allclose(r[2], [0, -50, -40], atol=1e-12)
    n = gf.grasp.normals
    np.testing.assert_allclose(n[0], [0, 0, -1], atol=1e-12)
    np.testing.assert_allclose(n[1], np.array([0, -1, 1]) / math.sqrt(2), atol=1e-12)
    np.testing.assert_allclose(n[2], [0, 1, 0], atol=1e-12)
    assert all(c.model.value == "hard" and c.mu == 0.4 for c in gf.grasp.contacts)


def test_pipe_positions_written_to_four_decimals_are_on_the_surface():
    """The paper's printed r02 (4 decimals) is within the default position tolerance."""
    doc = raw_example("pipe")
    doc["contacts"][1] = {"model": "hard", "position": [0.0, -21.2132, 21.2132], "mu": 0.4}
    gf = parse_grasp(doc)
    np.testing.assert_allclose(gf.grasp.normals[1], np.array([0, -1, 1]) / math.sqrt(2), atol=1e-12)
    assert gf.locations[1].kind == "surface" and gf.locations[1].index == 1


def test_quadrilateral_reproduces_paper_000_section_5():
    """Paper 000 section 5: vertices r_01..r_04, fingers on edges 1, 2, 4 at l_a = (2.016, 6.191, 1.300)."""
    gf = load_grasp_file(EXAMPLES / "quadrilateral.yaml")
    poly = gf.object
    assert gf.object_kind == "polygon" and not poly.reoriented
    np.testing.assert_allclose(poly.edge_lengths, [5, 11, 5 * math.sqrt(2), 6], atol=1e-12)
    np.testing.assert_allclose(poly.edge_directions[2], [-math.sqrt(0.5), math.sqrt(0.5)], atol=1e-12)
    np.testing.assert_allclose(gf.grasp.positions, [[2, 7 - 2.016], [2 + 6.191, 2], [8 - 1.3, 7]], atol=1e-12)
    np.testing.assert_allclose(gf.grasp.normals, [[1, 0], [0, 1], [0, -1]], atol=1e-12)
    assert all(c.model.value == "hard" and c.mu == 0.5 for c in gf.grasp.contacts)
    assert [(loc.index, loc.params) for loc in gf.locations] == [(0, (2.016,)), (1, (6.191,)), (3, (1.3,))]


@pytest.mark.parametrize("name", ["wedge", "pipe", "quadrilateral", "mesh_box"])
def test_round_trip_through_json(tmp_path, name):
    gf = load_grasp_file(EXAMPLES / f"{name}.yaml")
    path = tmp_path / f"{name}.json"
    path.write_text(json.dumps(gf.to_dict()), encoding="utf-8")
    back = load_grasp_file(path)
    np.testing.assert_array_equal(back.grasp.positions, gf.grasp.positions)
    np.testing.assert_allclose(back.grasp.normals, gf.grasp.normals, rtol=0, atol=1e-15)
    assert [c.model for c in back.grasp.contacts] == [c.model for c in gf.grasp.contacts]
    assert back.units == gf.units and back.name == gf.name and back.object_kind == gf.object_kind
    assert back.source == str(path)


# ----------------------------------------------------------------------------- conventions


def test_grasp_without_object_normalises_normals():
    gf = parse_grasp(_no_object(
        {"model": "hard", "position": [1, 0], "normal": [-3, 0], "mu": 0.5},
        {"model": "frictionless", "position": [-1, 0], "normal": [2, 0]},
    ))
    assert isinstance(gf, GraspFile) and gf.object is None and gf.units is None
    np.testing.assert_array_equal(gf.grasp.normals, [[-1, 0], [1, 0]])
    assert gf.grasp.dim == 2 and gf.locations == (None, None) and gf.source == "<dict>"
    assert gf.summary() == "no object, 2 planar contacts (hard 1, frictionless 1)"


def test_polygon_without_contacts_is_valid():
    gf = parse_grasp({"units": "cm", "object": raw_example("quadrilateral")["object"]})
    assert gf.grasp is None and gf.n_contacts == 0 and gf.object_kind == "polygon"
    with pytest.raises(SpecError, match=r"^contacts: closure needs at least one contact"):
        gf.require_grasp("closure")
    assert parse_grasp({"object": raw_example("quadrilateral")["object"], "contacts": []}).grasp is None
    assert parse_grasp({}).grasp is None


def test_clockwise_polygon_keeps_the_files_edge_numbering():
    doc = raw_example("quadrilateral")
    ccw = parse_grasp(doc)
    verts = doc["object"]["polygon"]["vertices"]
    # reversed order: file edge k of the reversed list runs between the same two points backwards
    rev = [verts[0], verts[3], verts[2], verts[1]]  # edges: 1: r01->r04, 2: r04->r03, 3: r03->r02, 4: r02->r01
    cw = {"object": {"polygon": {"vertices": rev}}, "contacts": [
        {"model": "hard", "on": {"edge": 4, "distance": 5 - 2.016}, "mu": 0.5},  # = old edge 1 at 2.016
        {"model": "hard", "on": {"edge": 3, "distance": 11 - 6.191}, "mu": 0.5},  # = old edge 2 at 6.191
        {"model": "hard", "on": {"edge": 1, "distance": 6 - 1.3}, "mu": 0.5},  # = old edge 4 at 1.3
    ]}
    got = parse_grasp(cw)
    assert got.object.reoriented
    np.testing.assert_allclose(got.grasp.positions, ccw.grasp.positions, atol=1e-12)
    np.testing.assert_allclose(got.grasp.normals, ccw.grasp.normals, atol=1e-12)


def test_position_on_polygon_finds_edge_and_normal():
    doc = raw_example("quadrilateral")
    doc["contacts"] = [{"model": "hard", "position": [2, 4.984], "mu": 0.5},
                       {"model": "frictionless", "position": [10.5, 4.5], "normal": [-1, -1]}]
    gf = parse_grasp(doc)
    np.testing.assert_allclose(gf.grasp.normals, [[1, 0], [-math.sqrt(0.5), -math.sqrt(0.5)]], atol=1e-12)
    assert gf.locations[0].kind == "edge" and gf.locations[0].index == 0
    assert gf.locations[0].params[0] == pytest.approx(2.016, abs=1e-12)


def test_normal_chooses_among_faces_at_an_edge():
    doc = raw_example("wedge")
    # (25, 0, 25) lies on face 1 (x = 25) and face 2 (y = 0)
    doc["contacts"] = [{"model": "hard", "position": [25, 0, 25], "mu": 0.2}]
    assert parse_grasp(doc).locations[0].index == 1  # lowest index without a normal
    doc["contacts"][0]["normal"] = [0, 2, 0]
    gf = parse_grasp(doc)
    assert gf.locations[0].index == 2
    np.testing.assert_array_equal(gf.grasp.normals[0], [0, 1, 0])
    doc["contacts"][0]["normal"] = [0, 0, 1]
    with pytest.raises(SpecError, match=r"disagrees with the inward normal \[-1, 0, 0\] of face 1 .* \(nor with any of face 2\)"):
        parse_grasp(doc)


def test_tolerances_are_keyword_arguments():
    doc = raw_example("wedge")
    doc["contacts"][0]["position"] = [-25.00005, 25, 15]  # 5e-5 off: inside 1e-6 * 111.8
    assert parse_grasp(doc).grasp.positions[0][0] == -25.00005  # positions are kept as written
    with pytest.raises(SpecError, match="off the surface by 5e-05"):
        parse_grasp(doc, position_rtol=1e-7)
    doc["contacts"][5]["normal"] = [0, -0.5, -0.866]  # 3 decimals: 1.3e-5 rad off
    parse_grasp(doc)
    with pytest.raises(SpecError, match=r"contacts\[5\]\.normal: disagrees"):
        parse_grasp(doc, normal_tol=1e-6)
    with pytest.raises(SpecError, match="position_rtol: must be > 0"):
        parse_grasp(doc, position_rtol=0)


def test_yaml_reads_on_key_and_exponent_floats(tmp_path):
    path = tmp_path / "g.yml"
    path.write_text(
        "object:\n  polygon:\n    vertices: [[0, 0], [1, 0], [1, 1], [0, 1]]\n"
        "contacts:\n  - {model: hard, on: {edge: 1, distance: 5e-1}, mu: 1e-1}\n"
        "  - model: hard\n    on: {edge: 3, distance: 0.5}\n    mu: 1E-1\n", encoding="utf-8")
    gf = load_grasp_file(path)
    assert [c.mu for c in gf.grasp.contacts] == [0.1, 0.1]
    np.testing.assert_allclose(gf.grasp.positions, [[0.5, 0], [0.5, 1]], atol=1e-15)


def test_yaml_1_1_boolean_key_gets_a_hint():
    doc = raw_example("pipe")
    doc["contacts"][0][True] = doc["contacts"][0].pop("on")  # what yaml.safe_load makes of `on:`
    with pytest.raises(SpecError, match=r"contacts\[0\]\.True: unknown key .* quote it"):
        parse_grasp(doc)


def test_json_and_yaml_give_the_same_grasp(tmp_path):
    doc = raw_example("pipe")
    (tmp_path / "p.json").write_text(json.dumps(doc), encoding="utf-8")
    a = load_grasp_file(tmp_path / "p.json")
    b = load_grasp_file(EXAMPLES / "pipe.yaml")
    np.testing.assert_array_equal(a.grasp.positions, b.grasp.positions)


def test_yaml_needs_the_extra_json_does_not(monkeypatch, tmp_path):
    doc = raw_example("wedge")
    monkeypatch.setattr(spec, "_YAML_LOADER", None)
    monkeypatch.setitem(sys.modules, "yaml", None)  # import yaml -> ImportError
    with pytest.raises(MissingExtraError, match=r"install graspkit\[yaml\]"):
        load_grasp_file(EXAMPLES / "wedge.yaml")
    (tmp_path / "w.json").write_text(json.dumps(doc), encoding="utf-8")
    assert load_grasp_file(tmp_path / "w.json").n_contacts == 7


def test_missing_file_is_an_oserror(tmp_path):
    with pytest.raises(FileNotFoundError):
        load_grasp_file(tmp_path / "missing.yaml")


def test_summary_and_to_dict():
    gf = load_grasp_file(EXAMPLES / "wedge.yaml")
    assert gf.summary() == (
        "polyhedron (6 vertices, 5 faces), 7 spatial contacts (soft_elliptic 1, hard 2, frictionless 4), units mm"
    )
    d = gf.to_dict()
    assert set(d) == {"units", "name", "description", "object", "contacts"}
    assert d["contacts"][3] == {"model": "frictionless", "position": [-5.0, 0.0, 15.0], "normal": [0.0, 1.0, 0.0]}
    assert json.loads(json.dumps(d)) == d
