"""``graspkit robustness`` (paper 003, Algorithms 1-3) on the shipped wedge, and the figures."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from graspkit.cli import main

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
WEDGE = str(EXAMPLES / "wedge.yaml")


def run_json(capsys, *argv):
    assert main(["robustness", *argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_rho(capsys):
    doc = run_json(capsys, WEDGE, "--rho", "4")
    # Example 1: zeta*(4) = 5.6618e-2, not force-closure, u* as printed
    assert doc["zeta_star"] == pytest.approx(5.6618e-2, abs=5e-7)
    assert doc["force_closure"] is False
    assert np.allclose(doc["motion"], np.array([9.9138, 0.6496, 1.0336, 0.0, -0.4674, 0.0834]) * 0.1, atol=6e-5)
    assert np.array(doc["worst_contacts"]).shape == (7, 3)
    assert doc["rho_U"] == pytest.approx(5.310889, abs=1e-6)


def test_rho_s_and_text(capsys):
    # --upper 2: zeta*(2) = -1.1853e-2 < 0 (Table 1, loop 1), so Algorithm 2 stops at step 2 with
    # rho^s = the upper end and says so (rho^s = 2.5 itself is checked through --curve below)
    doc = run_json(capsys, WEDGE, "--rho-s", "--upper", "2")
    assert doc["rho_s"] == 2.0 and doc["limited_by_rho_U"] is True
    # the structural direct method runs only the nominal force-closure test (Brent's and the
    # bisection run Algorithm 1 at rho = 0 and at the upper end: 2)
    assert doc["evaluations"] == 1 and doc["method"] == "direct"
    assert main(["robustness", WEDGE, "--rho", "0"]) == 0
    out = capsys.readouterr().out
    assert "force-closure" in out and "-6.169787e-02" in out


def test_curve_progress(capsys):
    assert main(["robustness", WEDGE, "--curve", "--kappa-max", "1", "--points", "1", "--json"]) == 0
    cap = capsys.readouterr()
    doc = json.loads(cap.out)
    assert doc["kappa"] == [1.0]
    assert doc["rho_s"][0] == pytest.approx(2.5, abs=1e-6)  # Example 1
    assert doc["form_closure"] is True  # Example 1: "not only force-closure but also form-closure"
    assert doc["rho_s_limit"] == pytest.approx(1.317353, abs=1e-5)  # see test_robustness_crosscheck (LP)
    assert "rho_s curve 1/1" in cap.err  # progress on stderr, stdout stays pure JSON


def test_bad_input_exit_2(capsys):
    for argv in (["--rho", "9"], ["--rho", "-1"], ["--rho", "1", "--kappa", "0.5"], ["--curve", "--points", "0"]):
        assert main(["robustness", WEDGE, *argv]) == 2, argv
        err = capsys.readouterr().err
        assert err.startswith("graspkit: error:") and len(err.strip().splitlines()) == 1, err
    # curved regions: rho beyond the pipe's rho_U (10, the distance to the cylinders' ends) is refused
    assert main(["robustness", str(EXAMPLES / "pipe.yaml"), "--rho", "11"]) == 2
    assert "rho: must be <= rho_U" in capsys.readouterr().err
    # the whole program (console entry, no traceback)
    p = subprocess.run([sys.executable, "-m", "graspkit", "robustness", WEDGE, "--rho", "9"], capture_output=True, text=True)
    assert p.returncode == 2 and "Traceback" not in p.stderr


def test_plots(wedge):
    pytest.importorskip("matplotlib")
    from graspkit.contact_regions import contact_regions
    from graspkit.plotting.robustness import plot_regions, plot_rho_kappa, plot_zeta_rho
    from graspkit.robustness import RhoSCurve, rho_s, zeta_rho_curve, zeta_star
    from graspkit.spec import load_grasp_file

    gf = load_grasp_file(WEDGE)
    curve = zeta_rho_curve(gf, [0.0, 2.0, 4.0], samples=300, random_starts=50)
    assert curve.zeta_star[1] == pytest.approx(-1.1853e-2, abs=5e-7)  # Table 1, loop 1
    bis = rho_s(gf, method="bisection", upper=4.0, tol_rho=0.6, samples=300, random_starts=50)
    fig = plot_zeta_rho(curve, bis)
    lines = fig.axes[0].get_lines()
    assert np.allclose(lines[0].get_ydata(), curve.zeta_star)
    assert np.allclose(lines[1].get_xdata(), [r["rho"] for r in bis.table])
    rc = RhoSCurve(np.array([1.0, 2.0]), np.array([2.5, 2.0]), True, 1.3, False, np.array([False, False]), 4.0)
    fig2 = plot_rho_kappa(rc)
    assert np.allclose(fig2.axes[0].get_lines()[0].get_ydata(), [2.5, 2.0])
    res = zeta_star(gf, 4.0, samples=300, random_starts=50)
    fig3 = plot_regions(res, contact_regions(gf), gf.object)
    assert len(fig3.axes[0].get_lines()) == 7  # one region outline per contact
