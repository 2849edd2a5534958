"""``graspkit regions``: JSON and text output, mu from the file or --mu, bad input -> exit 2."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from graspkit import cli
from graspkit.geometry import Polygon
from graspkit.planar import finger_position_regions

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_regions_paper import L_A, PAPER_F  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
QUAD = ROOT / "examples" / "quadrilateral.yaml"


def run_main(capsys, *args):
    code = cli.main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return p


POLY_ONLY = """
object:
  polygon:
    vertices: [[0, 0], [4, 0], [4, 2], [0, 2]]
"""


def test_listing_json_matches_library(capsys):
    code, out, _ = run_main(capsys, "regions", QUAD, "--json")
    assert code == 0
    doc = json.loads(out)
    assert doc["mu"] == 0.5 and doc["n_fingers"] == 3  # mu and n from the file's three contacts
    assert [c["edges"] for c in doc["candidates"]] == [[1, 2, 3], [1, 2, 4], [1, 3, 4], [2, 3, 4]]
    assert doc["excluded"] == []
    lib = finger_position_regions(Polygon.from_vertices([(2, 7), (2, 2), (13, 2), (8, 7)]), 3, 0.5)
    for c, r in zip(doc["candidates"], lib):
        for key in ("edges", "span_vectors", "hyperplanes", "volume", "force_closure_volume", "box_volume", "polytopes"):
            assert key in c
        assert c["volume"] == pytest.approx(r.volume, rel=1e-12)
        assert len(c["hyperplanes"]) == len(c["span_vectors"])
        assert set(c["hyperplanes"][0]) == {"coefficients", "offset"}
        assert all("vertices" in p for p in c["polytopes"])
    assert doc["candidates"][1]["box_volume"] == pytest.approx(5 * 11 * 6)


def test_at_la_json_subprocess():
    res = subprocess.run(
        [sys.executable, "-m", "graspkit", "regions", str(QUAD), "--edges", "1,2,4", "--at", "2.016,6.191,1.300", "--json"],
        capture_output=True, text=True, timeout=60,
    )
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)
    assert doc["graspable"] is True and doc["force_closure"] is True
    F = np.array(doc["force_cone"])
    assert F.shape == (4, 6)
    want = PAPER_F.copy()
    want[5, 3] = -0.678  # see test_regions_paper.test_force_cone_eq69: the paper's -0.675 is unbalanced
    for j in range(4):
        assert np.abs(F - want[:, j]).max(axis=1).min() <= 1.5e-3
    assert np.allclose(doc["l"], L_A)


def test_polygon_only_file_with_mu(tmp_path, capsys):
    p = write(tmp_path, "rect.yaml", POLY_ONLY)
    code, out, _ = run_main(capsys, "regions", p, "--fingers", "2", "--mu", "0.5", "--json")
    assert code == 0
    doc = json.loads(out)
    cands = {tuple(c["edges"]): c for c in doc["candidates"]}
    assert set(cands) == {(1, 3), (2, 4)}  # opposite sides only
    assert cands[(1, 3)]["volume"] == pytest.approx(7.0)  # 16 - 2 * (3 * 3 / 2), see crosscheck test
    assert len(doc["excluded"]) == 4
    assert all("is {0}" in e["reason"] for e in doc["excluded"])
    code, out, _ = run_main(capsys, "regions", p, "--fingers", "2", "--mu", "0.5")
    assert code == 0 and "excluded" in out and "edges [1, 3]" in out


def test_at_outside_region_is_not_graspable(tmp_path, capsys):
    p = write(tmp_path, "rect.yaml", POLY_ONLY)
    code, out, _ = run_main(capsys, "regions", p, "--edges", "1,3", "--mu", "0.5", "--at", "0.5,0.5", "--json")
    assert code == 0
    doc = json.loads(out)
    assert doc["graspable"] is False and doc["force_cone"] == []


def test_mu_override_and_text(capsys):
    code, out, _ = run_main(capsys, "regions", QUAD, "--edges", "1,2,4", "--mu", "0.2", "--json")
    assert code == 0
    doc = json.loads(out)
    assert doc["mu"] == 0.2
    code2, out2, _ = run_main(capsys, "regions", QUAD, "--edges", "1,2,4", "--json")
    assert json.loads(out2)["candidates"][0]["volume"] > doc["candidates"][0]["volume"]  # more friction, more region


def test_plot(tmp_path, capsys):
    for extra in ([], ["--at", "2.016,6.191,1.300"]):
        path = tmp_path / f"fig{len(extra)}.png"
        code, _, err = run_main(capsys, "regions", QUAD, "--edges", "1,2,4", *extra, "--plot", path)
        assert code == 0, err
        assert path.stat().st_size > 1000


CLOCKWISE = """
object:
  polygon:
    vertices: [[0, 0], [0, 2], [4, 2], [4, 0]]
"""


@pytest.mark.parametrize(
    "args,needle",
    [
        (["--edges", "1,1"], "--edges"),
        (["--edges", "5"], "--edges"),
        (["--edges", "1,x"], "--edges"),
        (["--edges", "1,2,4", "--at", "1,2"], "--at"),
        (["--at", "1,2,3"], "--at: needs --edges"),
        (["--edges", "1,2,4", "--at", "9,1,1"], "l: must satisfy"),
        (["--mu", "-1"], "--mu"),
        (["--fingers", "0"], "n_fingers"),
        (["--fingers", "2", "--edges", "1,2,4"], "--fingers"),
    ],
)
def test_bad_arguments_exit_2(capsys, args, needle):
    code, out, err = run_main(capsys, "regions", QUAD, *args)
    assert code == 2
    assert needle in err and err.count("\n") == 1 and "Traceback" not in err


def test_bad_files_exit_2(tmp_path, capsys):
    p = write(tmp_path, "rect.yaml", POLY_ONLY)
    code, _, err = run_main(capsys, "regions", p)
    assert code == 2 and "--mu" in err
    code, _, err = run_main(capsys, "regions", ROOT / "examples" / "wedge.yaml")
    assert code == 2 and "needs a polygon" in err


def test_plot_functions_from_results():
    """The library's figure functions on results (matplotlib is in the test extra)."""
    from graspkit.planar import finger_forces, finger_position_region
    from graspkit.plotting.regions import plot_forces, plot_polygon, plot_region

    quad = Polygon.from_vertices([(2, 7), (2, 2), (13, 2), (8, 7)])
    rect = Polygon.from_vertices([(0, 0), (4, 0), (4, 2), (0, 2)])
    r3 = finger_position_region(quad, [0, 1, 3], 0.5)
    r2 = finger_position_region(rect, [0, 2], 0.5)
    ff = finger_forces(r3, L_A)
    assert len(plot_polygon(quad, 0.5).axes) == 1
    assert plot_region(r2).axes[0].get_xlabel().startswith("l1")
    assert plot_region(r3).axes[0].name == "3d"
    assert len(plot_forces(r3, ff).axes) == 5  # four span vectors (Fig. 8 a-d) + the representative
    with pytest.raises(ValueError, match="2 or 3 fingers"):
        plot_region(finger_position_region(quad, [0, 1, 2, 3], 0.5))


def test_clockwise_file_uses_file_numbering(tmp_path, capsys):
    """File edges of the clockwise rectangle: 1 left (0,0)->(0,2), 2 top (0,2)->(4,2), 3 right,
    4 bottom (4,0)->(0,0).  Fingers on 2 and 4 at x_top = l2, x_bottom = 4 - l4 hold the part
    exactly when |x_top - x_bottom| <= mu * height = 1, i.e. 3 <= l2 + l4 <= 5 (file distances)."""
    cw = write(tmp_path, "cw.yaml", CLOCKWISE)
    code, out, _ = run_main(capsys, "regions", cw, "--fingers", "2", "--mu", "0.5", "--json")
    assert code == 0
    doc = json.loads(out)
    cands = {tuple(c["edges"]) for c in doc["candidates"]}
    assert cands == {(1, 3), (2, 4)}
    code, out, _ = run_main(capsys, "regions", cw, "--edges", "2,4", "--mu", "0.5", "--json")
    c = json.loads(out)["candidates"][0]
    assert c["edges"] == [2, 4] and c["volume"] == pytest.approx(7.0)
    for h in c["hyperplanes"]:
        a, b = h["coefficients"]
        assert a == pytest.approx(b)
        assert -h["offset"] / a in (pytest.approx(3.0), pytest.approx(5.0))
    for p in c["polytopes"]:
        for v in p["vertices"]:
            assert 3 - 1e-9 <= v[0] + v[1] <= 5 + 1e-9
    for at, ok in (("1,3", True), ("0.5,0.5", False), ("3.9,0.2", True), ("4,2", False)):
        code, out, _ = run_main(capsys, "regions", cw, "--edges", "2,4", "--mu", "0.5", "--at", at, "--json")
        d = json.loads(out)
        assert d["graspable"] is ok, at
        assert d["l"] == [float(x) for x in at.split(",")]


def test_lshape_example_non_convex(capsys):
    """examples/regions_lshape.yaml: pocket edges reported; fingers on the bottom (edge 1, x = l1)
    and on the foot's top (edge 3, x = 4 - l3, 1 above) hold when |l1 - (4 - l3)| <= mu * 1 = 0.4;
    the area of that strip in [0, 4] x [0, 3] is 2.6 * 0.8 + 0.24 = 2.32."""
    path = ROOT / "examples" / "regions_lshape.yaml"
    code, out, _ = run_main(capsys, "regions", path, "--edges", "1,3", "--mu", "0.4", "--json")
    assert code == 0
    doc = json.loads(out)
    assert doc["convex"] is False and doc["pocket_edges"] == [3, 4] and doc["reachability_checked"] is False
    assert doc["candidates"][0]["volume"] == pytest.approx(2.32, rel=1e-12)
    code, out, _ = run_main(capsys, "regions", path, "--fingers", "2", "--mu", "0.4")
    assert code == 0 and "may be unreachable" in out
