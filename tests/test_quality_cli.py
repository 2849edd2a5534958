"""``graspkit quality`` and ``graspkit batch``: output documents, one row per grasp, errors (exit 2).

Values are checked against independent computations: the verdict against graspkit.closure.force_closure
(the certified single-grasp test) and mu_min against force_closure at kappa = mu / mu_min (1 +- 1e-3).
"""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from graspkit import cli
from graspkit.closure import force_closure
from graspkit.grasp import Grasp
from graspkit.spec import load_grasp_file

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def run_main(capsys, *args):
    code = cli.main([str(a) for a in args])
    out = capsys.readouterr()
    return code, out.out, out.err


def test_quality_json_pipe_matches_certified_test(capsys):
    code, out, _ = run_main(capsys, "quality", EXAMPLES / "pipe.yaml", "--json")
    assert code == 0
    doc = json.loads(out)
    for key in ("force_closure", "epsilon", "mu_min", "marginal"):
        assert key in doc
    grasp = load_grasp_file(EXAMPLES / "pipe.yaml").grasp
    assert doc["force_closure"] is force_closure(grasp).force_closure is True
    assert doc["marginal"] is False and doc["epsilon"] > 0
    kstar = 0.4 / doc["mu_min"]  # paper 003 eq. 10: force closure at kappa iff kappa < mu / mu_min
    assert force_closure(grasp, kappa=kstar / 1.001).force_closure
    assert not force_closure(grasp, kappa=kstar * 1.001).force_closure


def test_quality_text_and_soft_contacts(capsys):
    # the wedge has a soft-elliptic contact: epsilon on its linearised cone, with a note saying so
    code, out, _ = run_main(capsys, "quality", EXAMPLES / "wedge.yaml")
    assert code == 0 and "force-closure" in out and "epsilon = n/a" not in out
    assert "soft_elliptic cones linearised by 26 points" in out
    code, out, _ = run_main(capsys, "quality", EXAMPLES / "wedge.yaml", "--json")
    doc = json.loads(out)
    assert doc["force_closure"] is True and doc["epsilon"] > 0  # epsilon > 0 implies force closure


def test_quality_no_contacts_is_bad_input(tmp_path, capsys):
    f = tmp_path / "empty.json"
    f.write_text(json.dumps({"object": {"polygon": {"vertices": [[0, 0], [1, 0], [0, 1]]}}}))
    code, _, err = run_main(capsys, "quality", f)
    assert code == 2 and err.count("\n") == 1 and "contacts" in err


def write_jsonl(path, rng):
    rows, truth = [], []
    for k in range(12):
        m = 3 if k % 3 else 4
        p = rng.normal(size=(m, 3))
        p /= np.linalg.norm(p, axis=1, keepdims=True)
        n = -p + 0.3 * rng.normal(size=p.shape)
        if k == 5:  # a grasp-file document instead of arrays
            rows.append({"contacts": [{"model": "hard", "position": a.tolist(), "normal": b.tolist(), "mu": 0.5}
                                      for a, b in zip(p, n)]})
        else:
            rows.append({"positions": p.tolist(), "normals": n.tolist(), "models": "hard", "mu": 0.5})
        truth.append(force_closure(Grasp.from_arrays(p, n, "hard", mu=0.5)))
    path.write_text("\n".join(json.dumps(r) for r in rows) + "\n\n")
    return truth


def test_batch_jsonl_one_row_per_grasp_in_order(tmp_path, capsys):
    truth = write_jsonl(tmp_path / "g.jsonl", np.random.default_rng(3))
    out = tmp_path / "r.jsonl"
    code, _, err = run_main(capsys, "batch", tmp_path / "g.jsonl", "--metrics", "force_closure,epsilon,mu_min", "--out", out)
    assert code == 0
    assert "graspkit batch [" in err and "100.0%" in err  # the progress bar
    rows = [json.loads(line) for line in out.read_text().splitlines()]
    assert [r["index"] for r in rows] == list(range(12))
    for r, t in zip(rows, truth):
        if not (t.marginal or r["marginal"]):
            assert r["force_closure"] == t.force_closure
        assert {"epsilon", "epsilon_degenerate", "mu_min", "margin", "method"} <= set(r)
        if r["force_closure"]:
            assert r["mu_min"] < 0.5 + 1e-9  # force-closure at mu = 0.5 => mu_min <= 0.5


def test_batch_npz_to_csv_and_npz(tmp_path, capsys):
    rng = np.random.default_rng(4)
    p = rng.normal(size=(30, 3, 3))
    p /= np.linalg.norm(p, axis=2, keepdims=True)
    n = -p + 0.3 * rng.normal(size=p.shape)
    np.savez(tmp_path / "g.npz", positions=p, normals=n, mu=np.float64(0.5))
    code, _, _ = run_main(capsys, "batch", tmp_path / "g.npz", "--out", tmp_path / "r.csv", "--quiet")
    assert code == 0
    rows = list(csv.DictReader((tmp_path / "r.csv").open()))
    assert len(rows) == 30
    want = [force_closure(Grasp.from_arrays(p[k], n[k], "hard", mu=0.5)) for k in range(30)]
    for r, t in zip(rows, want):
        if not t.marginal and r["marginal"] == "false":
            assert (r["force_closure"] == "true") == t.force_closure
    code, _, _ = run_main(capsys, "batch", tmp_path / "g.npz", "--metrics", "mu_min", "--out", tmp_path / "r.npz", "--quiet")
    assert code == 0
    res = np.load(tmp_path / "r.npz")
    assert res["mu_min"].shape == (30,) and np.all(res["mu_min"] > 0)


@pytest.mark.parametrize(
    "content, args, needle",
    [
        ('{"positions": [[0,0,1]], "normals": [[0,0,-1]], "mu": 0.5}\n', ["--metrics", "volume"], "--metrics"),
        ("{not json}\n", [], "g.jsonl:1: not valid JSON"),
        ('{"positions": [[0,0,1]]}\n', [], "g.jsonl:1.normals: required"),
        ('{"positions": [[0,0,1]], "normals": [[0,0,0]], "mu": 0.5}\n', [], "normals[0][0]: must be a non-zero vector"),
        ('{"positions": [[0,0,1]], "normals": [[0,0,-1]], "mu": -1}\n', [], "mu[0][0]: must be > 0"),
        ('{"positions": [[0,0,1]], "normals": [[0,0,-1]], "mu": 0.5, "colour": 1}\n', [], "unknown key 'colour'"),
    ],
)
def test_batch_bad_input_exit_2(tmp_path, capsys, content, args, needle):
    (tmp_path / "g.jsonl").write_text(content)
    code, _, err = run_main(capsys, "batch", tmp_path / "g.jsonl", "--out", tmp_path / "r.jsonl", *args)
    assert code == 2 and err.count("\n") == 1 and needle in err and "Traceback" not in err


def test_batch_bad_files_exit_2(tmp_path, capsys):
    np.savez(tmp_path / "g.npz", points=np.zeros((1, 3, 3)))
    code, _, err = run_main(capsys, "batch", tmp_path / "g.npz", "--out", tmp_path / "r.jsonl")
    assert code == 2 and "array 'positions' missing" in err
    code, _, err = run_main(capsys, "batch", tmp_path / "g.npz", "--out", tmp_path / "r.parquet")
    assert code == 2 and "--out" in err
    code, _, err = run_main(capsys, "batch", tmp_path / "missing.jsonl", "--out", tmp_path / "r.jsonl")
    assert code == 2 and "cannot read" in err


def test_batch_real_process(tmp_path):
    write_jsonl(tmp_path / "g.jsonl", np.random.default_rng(5))
    proc = subprocess.run([sys.executable, "-m", "graspkit", "batch", str(tmp_path / "g.jsonl"), "--out",
                           str(tmp_path / "r.jsonl")], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert len((tmp_path / "r.jsonl").read_text().splitlines()) == 12


def test_batch_row_naming_a_mesh_resolves_its_path_beside_grasps(tmp_path, capsys, monkeypatch):
    # A JSON Lines row may be a whole grasp file; a mesh path in it is relative to the GRASPS file's
    # directory (as a grasp file's is to its own), not to the working directory.
    pytest.importorskip("trimesh")
    import shutil
    import yaml

    (tmp_path / "data").mkdir()
    shutil.copy(EXAMPLES / "meshes" / "box.stl", tmp_path / "data" / "box.stl")
    doc = yaml.safe_load((EXAMPLES / "mesh_box.yaml").read_text())
    doc["object"]["mesh"]["path"] = "box.stl"
    (tmp_path / "data" / "g.jsonl").write_text(json.dumps(doc) + "\n")
    monkeypatch.chdir(tmp_path)  # elsewhere: box.stl is not in the working directory
    code, _, err = run_main(capsys, "batch", "data/g.jsonl", "--metrics", "force_closure", "--out", "r.jsonl", "--quiet")
    assert code == 0, err
    row = json.loads((tmp_path / "r.jsonl").read_text())
    expected = force_closure(load_grasp_file(EXAMPLES / "mesh_box.yaml").grasp)
    assert row["force_closure"] == expected.force_closure is True
