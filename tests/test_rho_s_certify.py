"""rho_s(..., certify=RTOL): the certified bracket of the structural rho^s (graspkit._rho_s_bound) through
the public API and the command line.

The bracket's own soundness (cap bounds against brute force and Clarabel) is tested in
tests/test_rho_s_bound.py; here: the wedge's exact rho^s = 2.5 (paper 003, Example 1, Table 1) lies in
the certified bracket; on a degenerate grasp (seeded grasp 17: the minimum keeps two hard contacts on
the rotation axis) the bracket holds the attained value; errors.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from graspkit.cli import main
from graspkit.errors import SpecError
from graspkit.robustness import rho_s
from graspkit.spec import load_grasp_file
from graspkit.testing import attained_zeta, seeded_planar_face_grasp

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _check_attained(grasp, res):
    d = np.linalg.norm(res.worst_contacts - np.array([c.position for c in grasp.contacts]), axis=1)
    assert d.max() <= res.rho_s * (1 + 1e-9)
    scale = max(np.abs(res.motion).max(), 1.0)
    assert attained_zeta(grasp, res.motion, res.worst_contacts).min() >= -1e-9 * scale


def test_wedge_bracket_contains_the_exact_value():
    gf = load_grasp_file(EXAMPLES / "wedge.yaml")
    res = rho_s(gf, certify=1e-2)
    # rho^s = 2.5 exactly (Example 1; the structural value 2.5000000013 is within its barrier gap)
    assert res.rho_s == pytest.approx(2.5, abs=1e-8)
    assert res.certified and res.lower_bound <= 2.5 <= res.rho_s + 1e-8
    assert res.rho_s - res.lower_bound <= 1e-2 * res.rho_s
    assert res.bracket == (res.lower_bound, res.rho_s)
    d = res.to_dict()
    assert d["lower_bound"] == res.lower_bound and d["certified"] is True
    # without certify: no lower bound is claimed
    plain = rho_s(gf)
    assert np.isnan(plain.lower_bound) and not plain.certified and "lower_bound" not in plain.to_dict()


def test_degenerate_minimum_certified():
    # seeded grasp 17: the minimum is a rotation about an axis through two moved hard contacts (zeta_i = 0
    # there, no strictly feasible point), bracketed in [0.74776, 0.74783] by tests/test_rho_s_bound.py at
    # rtol 1e-4 (the structural search without its pair-axis step returns 1.598, a 10x denser one 1.3885)
    g = seeded_planar_face_grasp(17)
    res = rho_s(g, upper=10.0, certify=5e-2)
    assert res.certified and res.lower_bound <= 0.74783 and 0.74776 - 1e-6 <= res.rho_s <= 0.7593
    assert res.rho_s - res.lower_bound <= 5e-2 * res.rho_s
    _check_attained(g, res)


def test_budget_reached_is_reported_and_still_valid():
    gf = load_grasp_file(EXAMPLES / "wedge.yaml")
    res = rho_s(gf, certify=1e-4, certify_budget=300)
    assert not res.certified and res.lower_bound <= 2.5 <= res.rho_s + 1e-8


def test_nominal_not_force_closure_is_certified_zero():
    # the wedge's four frictionless fingers alone: fewer than 7 frictionless contacts are never
    # force-closure in space, so rho^s = 0 exactly (certified by the nominal force-closure test)
    from graspkit.grasp import Grasp

    gf = load_grasp_file(EXAMPLES / "wedge.yaml")
    g = Grasp(list(gf.grasp.contacts[3:]))
    res = rho_s(g, upper=1.0, certify=1e-2)
    assert res.rho_s == 0.0 and res.certified and res.lower_bound == 0.0


@pytest.mark.parametrize("kw, msg", [
    (dict(certify=0.0), "certify: must be > 0"),
    (dict(certify=1.5), "certify: a relative tolerance must be < 1"),
    (dict(certify=float("nan")), "certify: must be finite"),
    (dict(certify=1e-2, method="bisection"), "certify: needs method='direct'"),
    (dict(certify=1e-2, certify_budget=0), "certify_budget: must be > 0"),
])
def test_bad_certify_arguments(kw, msg):
    gf = load_grasp_file(EXAMPLES / "wedge.yaml")
    with pytest.raises(SpecError, match=msg):
        rho_s(gf, **kw)


def test_curved_regions_refuse_certify():
    gf = load_grasp_file(EXAMPLES / "pipe.yaml")
    with pytest.raises(SpecError, match=r"certify: .*contacts\[0\] is on a curved surface"):
        rho_s(gf, certify=1e-2)


def test_cli(capsys):
    assert main(["robustness", str(EXAMPLES / "wedge.yaml"), "--rho-s", "--certify", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["certified"] and doc["lower_bound"] <= 2.5 <= doc["rho_s"] + 1e-8
    for argv in (["--curve", "--certify"], ["--rho-s", "--certify", "2"], ["--rho-s", "--method", "brent", "--certify"]):
        assert main(["robustness", str(EXAMPLES / "wedge.yaml"), *argv]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("graspkit: error: certify")
