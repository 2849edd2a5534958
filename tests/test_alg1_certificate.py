"""Algorithm 1 with a proven verdict on planar faces (graspkit._alg1_certificate; paper 003, eq. 40).

A force-closure verdict at rho is the statement rho < rho^s: it is proven by the nominal grasp's
certified bracket (motions without rotation) and a certified lower bound of rho^s >= rho from the
branch and bound over rotation directions; a not-force-closure verdict by the attained point."""

import json
from pathlib import Path

import numpy as np
import pytest

from graspkit import robustness as rb
from graspkit.cli import main
from graspkit.errors import SpecError
from graspkit.spec import load_grasp_file
from graspkit.testing import attained_zeta, seeded_planar_face_grasp

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
WEDGE = load_grasp_file(EXAMPLES / "wedge.yaml")
RHO_S_WEDGE = 2.5  # Example 1: rho^s = 2.5000 (zeta*(2.5) = 0 in exact arithmetic)


@pytest.mark.parametrize("rho", [1.0, 2.0])
def test_wedge_force_closure_proven(rho):
    plain = rb.zeta_star(WEDGE, rho)
    res = rb.zeta_star(WEDGE, rho, certify=1e-3)
    assert res.force_closure and res.verdict_certified is True
    # the certificate is a lower bound of rho^s: at least rho, at most the true 2.5
    assert rho <= res.rho_s_lower <= RHO_S_WEDGE + 1e-9
    assert "rho^s >=" in res.certificate
    # proving the verdict does not change the answer
    assert res.zeta_star == plain.zeta_star and np.array_equal(res.motion, plain.motion)


def test_wedge_not_force_closure_attained():
    res = rb.zeta_star(WEDGE, 4.0, certify=1e-3)
    assert not res.force_closure and res.verdict_certified is True
    assert np.isnan(res.rho_s_lower) and res.certificate.startswith("attained")
    # independent re-evaluation of the attained point (graspkit.testing's own contact margins)
    z = attained_zeta(WEDGE.grasp, res.motion, res.worst_contacts)
    assert z.min() == pytest.approx(res.zeta_star, abs=1e-12) and res.zeta_star > 0


def test_rho_zero_uses_the_nominal_bracket():
    res = rb.zeta_star(WEDGE, 0.0, certify=1e-3)
    assert res.force_closure and res.verdict_certified is True and "bracket" in res.certificate


def test_kappa_two_lower_bound_below_its_rho_s():
    rs = rb.rho_s(WEDGE, 2.0).rho_s
    res = rb.zeta_star(WEDGE, 0.5 * rs, 2.0, certify=1e-3)
    assert res.force_closure and res.verdict_certified is True
    assert 0.5 * rs <= res.rho_s_lower <= rs + 1e-8


def test_budget_reached_is_reported_not_proven():
    # just below rho^s the caps' bounds need deep subdivision: 40 solves are not enough
    res = rb.zeta_star(WEDGE, 2.49, certify=1e-3, certify_budget=40)
    assert res.force_closure and res.verdict_certified is False
    assert res.rho_s_lower < 2.49 and res.certificate.startswith("not proven")


def test_missed_consistent_motion_is_corrected(monkeypatch):
    # a deliberately weakened Algorithm 1 (5 samples, 1 start, no structural seed) on seeded grasp 7
    # at rho = 2.92 > rho^s = 2.8959 (tests/test_rho_s_structural.py) returns -0.071: the wrong verdict
    g = seeded_planar_face_grasp(7)
    monkeypatch.setattr(rb, "_structural_seed", lambda P, rho: np.zeros((0, 6)))
    weak = dict(samples=5, random_starts=0, n_polish=1)
    wrong = rb.zeta_star(g, 2.92, **weak)
    assert wrong.force_closure
    res = rb.zeta_star(g, 2.92, certify=1e-3, **weak)
    assert not res.force_closure and res.verdict_certified is True
    assert res.method.endswith("+certify") and res.certificate.startswith("corrected")
    # the new answer is attained: its contacts are within rho and every contact is consistent
    assert np.hypot(*res.offsets.T).max() <= 2.92 * (1 + 1e-12)
    z = attained_zeta(g, res.motion, res.worst_contacts)
    assert z.min() == pytest.approx(res.zeta_star, abs=1e-12) and z.min() >= 0.0


@pytest.mark.parametrize("bad, msg", [(0.0, "certify: must be > 0"), (1.5, "certify: a relative tolerance must be < 1"),
                                      (float("nan"), "certify")])
def test_bad_certify(bad, msg):
    with pytest.raises(SpecError, match=msg):
        rb.zeta_star(WEDGE, 1.0, certify=bad)


def test_curved_regions_refuse():
    pipe = load_grasp_file(EXAMPLES / "pipe.yaml")
    with pytest.raises(SpecError, match=r"certify: a certified verdict needs every region on a planar face; contacts\[0\]"):
        rb.zeta_star(pipe, 1.0, certify=1e-3)


def test_cli(capsys):
    assert main(["robustness", str(EXAMPLES / "wedge.yaml"), "--rho", "2", "--certify", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["force_closure"] is True and doc["verdict_certified"] is True
    assert 2.0 <= doc["rho_s_lower"] <= RHO_S_WEDGE + 1e-9
    assert main(["robustness", str(EXAMPLES / "wedge.yaml"), "--rho", "4", "--certify"]) == 0
    out = capsys.readouterr().out
    assert "verdict proven: attained" in out
    # without certify the fields say it was not asked
    assert main(["robustness", str(EXAMPLES / "wedge.yaml"), "--rho", "4", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["verdict_certified"] is None and doc["rho_s_lower"] is None
