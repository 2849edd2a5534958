"""The ``graspkit`` command line: exit status, one-line errors, text and JSON output.

Most tests run the real process (``python -m graspkit``); the full bad-input table of
``test_spec.py`` runs through :func:`graspkit.cli.main` in-process (the same code path, without a
process start per case) and a representative subset also as processes.
"""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from graspkit import __version__, cli

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_spec import BAD_CASES, BAD_IDS, EXAMPLES, write_case  # noqa: E402

EXAMPLE_NAMES = ["wedge", "pipe", "quadrilateral"]
#: Paper 003 section 6: zeta* at rho = 0, kappa = 1 (Example 1 wedge, Example 2 pipe), printed with
#: 5 significant digits. Compared to one unit of the last printed digit: graspkit's wedge value
#: -0.0616979 rounds to -6.1698e-2, so the paper appears to truncate (or differ in the 6th digit).
PAPER_ZETA = {"wedge": -6.1697e-2, "pipe": -1.4525e-1}


def printed_digits(ref: float, digits: int = 5) -> float:
    return 10.0 ** (math.floor(math.log10(abs(ref))) - (digits - 1))


def run(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "graspkit", *map(str, args)], capture_output=True, text=True, timeout=60, cwd=cwd
    )


def assert_bad_input(proc_or_pair, *fragments: str) -> str:
    """Exit status 2, exactly one stderr line ``graspkit: error: ...``, no traceback, no stdout."""
    code, out, err = proc_or_pair
    assert code == 2, (code, out, err)
    assert "Traceback" not in err
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("graspkit: error: "), err
    assert out == ""
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])
    return lines[0]


def triple(proc: subprocess.CompletedProcess) -> tuple[int, str, str]:
    return proc.returncode, proc.stdout, proc.stderr


def in_process(capsys, *args: str) -> tuple[int, str, str]:
    code = cli.main([str(a) for a in args])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


# ----------------------------------------------------------------------------- basics


def test_version():
    proc = run("--version")
    assert proc.returncode == 0
    assert proc.stdout.strip() == f"graspkit {__version__}"


def test_console_script_on_path():
    exe = shutil.which("graspkit") or str(Path(sys.executable).with_name("graspkit"))
    if not Path(exe).exists():
        pytest.skip("the graspkit console script is not installed")
    proc = subprocess.run([exe, "validate", str(EXAMPLES / "wedge.yaml")], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert "valid" in proc.stdout


@pytest.mark.parametrize("name", EXAMPLE_NAMES)
def test_validate_examples(name):
    proc = run("validate", EXAMPLES / f"{name}.yaml")
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""
    lines = proc.stdout.splitlines()
    assert len(lines) == 1
    line = lines[0]
    assert line.startswith(f"{EXAMPLES / name}.yaml: valid: ")
    expected = {
        "wedge": "polyhedron (6 vertices, 5 faces), 7 spatial contacts (soft_elliptic 1, hard 2, frictionless 4), units mm",
        "pipe": "3 surfaces (cylinder, torus, cylinder), 3 spatial contacts (hard 3), units mm",
        "quadrilateral": "polygon (4 vertices), 3 planar contacts (hard 3)",
    }[name]
    assert line.endswith(expected)


def test_validate_json_in_process(capsys):
    code, out, err = in_process(capsys, "validate", EXAMPLES / "wedge.yaml", "--json")
    assert code == 0 and err == ""
    doc = json.loads(out)
    assert doc["valid"] is True and doc["object"] == "polyhedron" and doc["n_contacts"] == 7
    assert doc["models"][0] == "soft_elliptic" and doc["units"] == "mm" and doc["dimension"] == 3


@pytest.mark.parametrize("name", EXAMPLE_NAMES)
def test_closure_text(name):
    proc = run("closure", EXAMPLES / f"{name}.yaml")
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""
    out = proc.stdout
    assert out.splitlines()[0] == f"{EXAMPLES / name}.yaml: force-closure"
    assert "zeta*   = " in out and "u*      = [" in out and "bracket = [" in out
    if name in PAPER_ZETA:
        zeta = float(out.split("zeta*   = ")[1].split()[0])
        assert zeta == pytest.approx(PAPER_ZETA[name], abs=printed_digits(PAPER_ZETA[name]))


@pytest.mark.parametrize("name", EXAMPLE_NAMES)
def test_closure_json(name):
    proc = run("closure", EXAMPLES / f"{name}.yaml", "--json")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)  # a single JSON object
    assert isinstance(doc, dict)
    assert isinstance(doc["force_closure"], bool) and doc["force_closure"] is True
    assert isinstance(doc["zeta_star"], float) and math.isfinite(doc["zeta_star"])
    width = 3 if name == "quadrilateral" else 6
    assert isinstance(doc["motion"], list) and len(doc["motion"]) == width
    assert all(isinstance(x, float) for x in doc["motion"])
    assert abs(sum(x * x for x in doc["motion"]) - 1) < 1e-9
    lo, hi = doc["bracket"]
    assert lo <= doc["zeta_star"] <= hi
    assert doc["marginal"] is False
    assert doc["kappa"] == 1.0
    assert doc["units"] == (None if name == "quadrilateral" else "mm")
    assert doc["source"] == str(EXAMPLES / f"{name}.yaml")
    if name in PAPER_ZETA:
        assert doc["zeta_star"] == pytest.approx(PAPER_ZETA[name], abs=printed_digits(PAPER_ZETA[name]))


def test_closure_options_in_process(capsys):
    code, out, err = in_process(capsys, "closure", EXAMPLES / "wedge.yaml", "--json", "--kappa", "2", "--seed", "7")
    assert code == 0, err
    doc = json.loads(out)
    assert doc["kappa"] == 2.0
    base = json.loads(in_process(capsys, "closure", EXAMPLES / "wedge.yaml", "--json")[1])
    assert doc["zeta_star"] > base["zeta_star"]  # less friction, smaller margin


def test_debug_after_subcommand_is_accepted(capsys):
    code, out, _ = in_process(capsys, "validate", EXAMPLES / "pipe.yaml", "--debug")
    assert code == 0 and "valid" in out


# ----------------------------------------------------------------------------- bad input


@pytest.mark.parametrize("case", BAD_CASES, ids=BAD_IDS)
def test_bad_input_exit_2_in_process(tmp_path, capsys, case):
    path = write_case(tmp_path, case)
    for command in ("validate", "closure"):
        line = assert_bad_input(in_process(capsys, command, path), *case[3])
        assert line.startswith(f"graspkit: error: {path}: ")


SUBPROCESS_CASES = [
    "malformed_yaml", "malformed_json", "unknown_contact_key", "nan_yaml", "nan_json", "zero_normal",
    "mu_negative", "coincident_contacts", "off_surface_polyhedron", "missing_model", "self_intersecting_polygon",
]


@pytest.mark.parametrize("name", SUBPROCESS_CASES)
def test_bad_input_exit_2_as_a_process(tmp_path, name):
    case = next(c for c in BAD_CASES if c[0] == name)
    path = write_case(tmp_path, case)
    assert_bad_input(triple(run("closure", path)), *case[3])


def test_missing_file(tmp_path):
    assert_bad_input(triple(run("closure", tmp_path / "nope.yaml")), "nope.yaml: cannot read the file: No such file or directory")


def test_directory_and_unreadable(tmp_path, capsys):
    d = tmp_path / "dir.yaml"
    d.mkdir()
    assert_bad_input(in_process(capsys, "validate", d), "dir.yaml: cannot read the file")


def test_closure_without_contacts_names_contacts(tmp_path, capsys):
    path = tmp_path / "polygon.yaml"
    path.write_text("object:\n  polygon:\n    vertices: [[0, 0], [1, 0], [0, 1]]\n", encoding="utf-8")
    code, out, err = in_process(capsys, "validate", path)
    assert code == 0 and out.strip().endswith("valid: polygon (3 vertices), 0 contacts")
    assert_bad_input(triple(run("closure", path)), f"{path}: contacts: closure needs at least one contact")


def test_bad_kappa_is_bad_input(capsys):
    assert_bad_input(in_process(capsys, "closure", EXAMPLES / "wedge.yaml", "--kappa", "0.5"), "kappa: must be >= 1, got 0.5")
    assert_bad_input(in_process(capsys, "closure", EXAMPLES / "wedge.yaml", "--kappa", "nan"), "kappa: must be finite")


@pytest.mark.parametrize("args", [[], ["closure"], ["frobnicate", "x.yaml"], ["closure", "x.yaml", "--kappa", "abc"], ["--bogus"]])
def test_bad_arguments_exit_2(capsys, args):
    with pytest.raises(SystemExit) as info:
        cli.main(args)
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and "error:" in err


def test_bad_arguments_as_a_process():
    proc = run("closure")
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "the following arguments are required: FILE" in proc.stderr


# ----------------------------------------------------------------------------- internal errors


@pytest.fixture
def broken_closure(monkeypatch):
    import graspkit.closure

    def boom(*args, **kwargs):
        raise ZeroDivisionError("simulated bug")

    monkeypatch.setattr(graspkit.closure, "force_closure", boom)


def test_internal_error_exit_1_one_line(capsys, broken_closure):
    code, out, err = in_process(capsys, "closure", EXAMPLES / "wedge.yaml")
    assert code == 1 and out == ""
    lines = err.splitlines()
    assert len(lines) == 1 and "Traceback" not in err
    assert lines[0].startswith("graspkit: internal error: ZeroDivisionError: simulated bug")
    assert "--debug" in lines[0]


def test_debug_reraises(capsys, broken_closure, tmp_path):
    with pytest.raises(ZeroDivisionError):
        cli.main(["--debug", "closure", str(EXAMPLES / "wedge.yaml")])
    with pytest.raises(ZeroDivisionError):
        cli.main(["closure", str(EXAMPLES / "wedge.yaml"), "--debug"])
    bad = tmp_path / "bad.json"
    bad.write_text("{", encoding="utf-8")
    from graspkit.errors import SpecError

    with pytest.raises(SpecError):
        cli.main(["--debug", "validate", str(bad)])


# ----------------------------------------------------------------------------- structure


def test_subcommands_are_registered_in_a_table():
    assert {"validate", "closure"} <= set(cli.SUBCOMMANDS)
    parser = cli.build_parser()
    assert parser.prog == "graspkit"


def test_new_subcommand_plugs_in(monkeypatch, capsys):
    monkeypatch.setattr(cli, "SUBCOMMANDS", dict(cli.SUBCOMMANDS))

    def configure(p):
        cli.add_file_argument(p)
        cli.add_json_flag(p)

    @cli.subcommand("echo", "print the number of contacts", configure)
    def _echo(args):
        gf = cli.load(args.file)
        cli.emit(args, {"n": gf.n_contacts}, [str(gf.n_contacts)])
        return 0

    code, out, _ = in_process(capsys, "echo", EXAMPLES / "pipe.yaml", "--json")
    assert code == 0 and json.loads(out) == {"n": 3}


def test_jsonable_is_strict_json():
    import numpy as np

    doc = cli.jsonable({"a": np.float64(1.5), "b": np.array([1, 2]), "c": float("inf"), "d": (np.bool_(True),)})
    assert json.dumps(doc, allow_nan=False) == '{"a": 1.5, "b": [1, 2], "c": null, "d": [true]}'
