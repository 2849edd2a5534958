"""``graspkit forces``: JSON and text output, no-grasp results, bad input (exit 2), the figure."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from graspkit import cli
from graspkit.forces import three_finger_forces, three_finger_spatial
from graspkit.spec import load_grasp_file

ROOT = Path(__file__).resolve().parents[1]
EX = ROOT / "examples"


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "graspkit", *map(str, args)], capture_output=True, text=True, timeout=60)


def main_json(capsys, *args) -> dict:
    assert cli.main(["forces", *map(str, args), "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_quadrilateral_json(capsys):
    # paper 000's quadrilateral, inward normals (1,0), (0,1), (0,-1): the optimum is the two-finger
    # grasp between the contacts on the parallel edges 2 and 4, tan = (8.191 - 6.7) / (7 - 2)
    doc = main_json(capsys, EX / "quadrilateral.yaml")
    assert doc["mu_star"] == pytest.approx(1.491 / 5, rel=1e-12)
    assert doc["case"] == "pair" and doc["holds"] is True and doc["point"] is None
    f = np.array(doc["forces"])
    assert f.shape == (3, 2) and np.allclose(f[0], 0) and np.linalg.norm(f.sum(0)) < 1e-12
    d = np.array(doc["direction"])
    assert abs(abs(d @ [1.491, -5.0]) / np.hypot(1.491, 5.0) - 1) < 1e-12


def test_per_contact_and_grip(capsys):
    doc = main_json(capsys, EX / "quadrilateral.yaml", "--per-contact", "--grip", "10")
    assert doc["mu_star"] == pytest.approx(1.491 / 5 / 0.5, rel=1e-12)  # k = mu* / beta, beta = 0.5
    assert doc["holds"] is True  # k = 0.5964 <= 1
    assert np.sum(np.linalg.norm(doc["grip_forces"], axis=1)) == pytest.approx(10.0)


def _write(tmp_path, name, contacts):
    import yaml

    path = tmp_path / name
    path.write_text(yaml.safe_dump({"contacts": contacts}))
    return path


def test_no_grasp_is_null_not_an_error(tmp_path, capsys):
    # appendix A case 4: all inward normals (0, -1); no equilibrium at any friction
    path = _write(tmp_path, "case4.yaml", [
        {"model": "hard", "position": [0, 0], "normal": [0, -1], "mu": 0.5},
        {"model": "hard", "position": [-1, 0], "normal": [0, -1], "mu": 0.5},
        {"model": "hard", "position": [0, -1], "normal": [0, -1], "mu": 0.5},
    ])
    doc = main_json(capsys, path)
    assert doc["mu_star"] is None and doc["exists"] is False and doc["case"] == "none" and doc["forces"] is None
    r = run("forces", path)
    assert r.returncode == 0 and "no equilibrium grasp exists" in r.stdout and "inf" not in r.stdout


def test_spatial_file_uses_plane_reduction(capsys):
    doc = main_json(capsys, EX / "pipe.yaml")
    g = load_grasp_file(EX / "pipe.yaml").grasp
    ref = three_finger_spatial(g.positions, g.normals)
    assert doc["mu_star"] == pytest.approx(ref.mu_star, rel=1e-9)
    f = np.array(doc["forces"])
    assert np.linalg.norm(f.sum(0)) < 1e-9


def test_bad_input_exit_2(tmp_path):
    r = run("forces", EX / "quadrilateral.yaml", "--grip", "-1")
    assert r.returncode == 2 and r.stderr.strip() == "graspkit: error: --grip: must be > 0, got -1.0"
    r = run("forces", EX / "pipe.yaml", "--plot", tmp_path / "x.png")
    assert r.returncode == 2 and "planar only" in r.stderr and "Traceback" not in r.stderr
    r = run("forces", tmp_path / "missing.yaml")
    assert r.returncode == 2 and "cannot read" in r.stderr


def test_plot(tmp_path, capsys):
    import matplotlib  # noqa: F401 -- the plot extra is part of the test environment
    out = tmp_path / "forces.png"
    doc = main_json(capsys, EX / "quadrilateral.yaml", "--plot", out)
    assert doc["plot"] == str(out) and out.stat().st_size > 5000
    # a concurrent optimum draws its concurrency point
    from graspkit.plotting.forces import plot_forces

    p = np.array([[0.0, 0.0], [2.0, 0.0], [0.0, 2.0]])
    n = np.array([[0.6, 0.8], [-1.0, 0.2], [0.3, -1.0]])
    res = three_finger_forces(p, n)
    ax = plot_forces(res, p, n, path=str(tmp_path / "c.png"))
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert ("concurrency point" in labels) == (res.point is not None)
