"""The continuation of the rho^s-kappa curve on planar faces (Algorithm 3, ``rho_s_curve``).

Each point of the curve runs the structural search below 1.05 times the least value at a smaller kappa
(rho^s is non-increasing in kappa), seeded with that point's rotation, and skips the nominal force-closure
test when the frictionless grasp (the limit kappa -> inf) is force-closure.  Checked against the independent
path: one ``rho_s(..., check=False)`` per kappa (with the curve's monotone carry-over applied to it) and
``rho_s`` of the frictionless grasp for the limit:

* Example 1 (the wedge), 8 points: equal to 1e-9, the limit too;
* seeded grasps 7, 17, 20, 24 (rho^s falling to 0 along the curve, a degenerate minimum on grasp 17),
  a kappa grid given out of order: equal within the search's accuracy (``tol_rho = 1e-9 upper``);
* a grasp that is force-closure only with friction (its limit is 0): its zero points stay 0;
* the nominal test runs once (for the limit) when the frictionless grasp is force-closure.
"""

from pathlib import Path

import numpy as np
import pytest

from graspkit import robustness
from graspkit.robustness import frictionless_grasp, rho_s, rho_s_curve
from graspkit.spec import load_grasp_file
from graspkit.testing import seeded_planar_face_grasp

WEDGE = Path(__file__).resolve().parents[1] / "examples" / "wedge.yaml"


def independent(source, kappas, upper):
    """One rho_s per kappa (no continuation), the curve's carry-over applied in increasing kappa."""
    vals = np.array([rho_s(source, float(k), upper=upper, check=False).rho_s for k in kappas])
    order = np.argsort(kappas, kind="stable")
    vals[order] = np.minimum.accumulate(vals[order])
    return vals


def test_wedge_curve_equals_independent_points():
    gf = load_grasp_file(WEDGE)
    c = rho_s_curve(gf, 20.0, 8, upper=4.0)
    ref = independent(gf, c.kappa, 4.0)
    assert np.abs(c.rho_s - ref).max() <= 1e-9
    assert c.rho_s[0] == pytest.approx(2.5, abs=1e-8)  # Table 1
    grasp, regions = robustness._resolve(gf)
    lim = rho_s(frictionless_grasp(grasp), 1.0, regions=regions, upper=4.0, check=False).rho_s
    assert abs(c.rho_s_limit - lim) <= 1e-9
    assert c.form_closure


@pytest.mark.parametrize("index", [7, 17, 20, 24])
def test_seeded_curves_equal_independent_points(index):
    g = seeded_planar_face_grasp(index)
    kappas = [1.0, 3.0, 1.5, 2.0, 5.0]  # out of order: the cap comes from the smaller kappas done
    c = rho_s_curve(g, kappas=kappas, upper=10.0)
    ref = independent(g, np.array(kappas), 10.0)
    assert np.abs(c.rho_s - ref).max() <= 1e-8  # tol_rho = 1e-9 * upper
    assert ref[0] > 0.5
    lim = rho_s(frictionless_grasp(g), 1.0, upper=10.0, check=False).rho_s
    assert abs(c.rho_s_limit - lim) <= 1e-8


def test_force_closure_only_with_friction_keeps_its_zeros():
    g = seeded_planar_face_grasp(7)  # rho^s 2.90 at kappa 1, 0 at kappa 8; frictionless: not force-closure
    c = rho_s_curve(g, kappas=[1.0, 8.0], upper=10.0)
    assert not c.form_closure and c.rho_s_limit == 0.0
    assert c.rho_s[0] > 2.8 and c.rho_s[1] == 0.0
    assert rho_s(g, 8.0, upper=10.0, check=False).rho_s == 0.0


def test_nominal_test_once_when_form_closure(monkeypatch):
    gf = load_grasp_file(WEDGE)
    calls = []
    real = robustness.force_closure

    def counting(*a, **k):
        calls.append(1)
        return real(*a, **k)

    monkeypatch.setattr(robustness, "force_closure", counting)
    c = rho_s_curve(gf, 20.0, 4, upper=4.0)
    assert c.form_closure
    assert len(calls) == 1  # the frictionless grasp's (the limit); every kappa is then force-closure


def test_repeated_kappas_are_solved_once(monkeypatch):
    """A grid linspace(1, 1, N) (``--kappa-max 1``) or a kappa listed twice: one rho_s per distinct kappa
    (besides the limit's), and equal kappas get equal answers, that of an independent call."""
    gf = load_grasp_file(WEDGE)
    calls = []
    real = robustness.rho_s

    def counting(*a, **k):
        calls.append(a[1])
        return real(*a, **k)

    monkeypatch.setattr(robustness, "rho_s", counting)
    c = rho_s_curve(gf, 1.0, 5, upper=4.0)
    assert c.kappa.tolist() == [1.0] * 5
    assert calls == [1.0, 1.0]  # the frictionless limit (at kappa 1), then kappa 1 once
    assert np.all(c.rho_s == c.rho_s[0])
    assert abs(c.rho_s[0] - real(gf, 1.0, upper=4.0, check=False).rho_s) <= 1e-9 * 4.0
    calls.clear()
    c2 = rho_s_curve(gf, kappas=[2.0, 1.0, 2.0], upper=4.0)
    assert calls == [1.0, 2.0, 1.0]  # the limit, then 2 and 1; the second 2 is reused
    assert c2.rho_s[0] == c2.rho_s[2] and c2.rho_s[1] >= c2.rho_s[0]
