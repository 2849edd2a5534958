"""The ``graspkit`` command line: ``graspkit <command> FILE [options]``.

Thin by design: every subcommand reads the file with :func:`graspkit.spec.load_grasp_file`, calls one
library function and formats its result (text by default, one JSON object with ``--json``).

Exit status: 0 on success; 2 on bad input (an invalid or unreadable grasp file, bad arguments, a
missing optional dependency), with the one-line message ``graspkit: error: <message>`` on stderr and
no traceback; 1 on an internal error (a bug: ``graspkit: internal error: ...``; run again with
``--debug`` to see the traceback -- ``--debug`` re-raises every error).

Adding a subcommand: in a new module ``graspkit/commands/<name>.py`` (imported automatically), write
``run(args) -> int`` and, if it takes options, ``configure(parser)``, and register them with
:func:`subcommand` (``from graspkit.cli import subcommand, add_file_argument, add_json_flag, load, emit``)::

    def _configure_forces(p):
        add_file_argument(p)
        add_json_flag(p)

    @subcommand("forces", "least-friction equilibrium forces", _configure_forces)
    def _forces(args):
        gf = load(args.file)
        result = ...library call...
        emit(args, result.to_dict(), text_lines)
        return 0
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np

from ._version import __version__
from .errors import GraspkitError, MissingExtraError, SpecError

__all__ = ["main", "build_parser", "subcommand", "SUBCOMMANDS", "Subcommand"]


# ----------------------------------------------------------------------------- registry


@dataclass(frozen=True)
class Subcommand:
    """One ``graspkit`` subcommand: its name, one-line help, argument set-up and action."""

    name: str
    help: str
    configure: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]


#: Registered subcommands, in the order ``graspkit --help`` lists them.
SUBCOMMANDS: dict[str, Subcommand] = {}


def subcommand(
    name: str, help: str, configure: Callable[[argparse.ArgumentParser], None] | None = None
) -> Callable[[Callable[[argparse.Namespace], int]], Callable[[argparse.Namespace], int]]:
    """Decorator registering ``run(args) -> exit status`` as the subcommand ``name``."""

    def register(run: Callable[[argparse.Namespace], int]) -> Callable[[argparse.Namespace], int]:
        if name in SUBCOMMANDS:
            raise ValueError(f"subcommand {name!r} registered twice")
        SUBCOMMANDS[name] = Subcommand(name, help, configure or (lambda parser: None), run)
        return run

    return register


# ----------------------------------------------------------------------------- shared helpers


def add_file_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", metavar="FILE", help="grasp file (.yaml, .yml or .json)")


def add_json_flag(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of text")


def load(path: str) -> Any:
    """Read and validate a grasp file; an unreadable file is bad input (:class:`SpecError`)."""
    from .spec import load_grasp_file

    try:
        return load_grasp_file(path)
    except OSError as exc:
        raise SpecError(f"{path}: cannot read the file: {exc.strerror or exc}") from exc


def jsonable(value: Any) -> Any:
    """``value`` with numpy scalars and arrays as Python numbers and lists, tuples as lists and
    non-finite floats as None (so the output is strict JSON)."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        v = float(value)
        return v if math.isfinite(v) else None
    return value


def emit(args: argparse.Namespace, doc: dict[str, Any], lines: Sequence[str]) -> None:
    """Print ``doc`` as one JSON object when ``--json`` was given, else the text ``lines``."""
    if getattr(args, "json", False):
        print(json.dumps(jsonable(doc), indent=2, allow_nan=False))
    else:
        for line in lines:
            print(line)


def _vec(v: Any, fmt: str = "{:.6g}") -> str:
    return "[" + ", ".join(fmt.format(float(x)) for x in np.asarray(v, dtype=float)) + "]"


# ----------------------------------------------------------------------------- validate


def _configure_validate(parser: argparse.ArgumentParser) -> None:
    add_file_argument(parser)
    add_json_flag(parser)


@subcommand("validate", "check a grasp file and print a one-line summary", _configure_validate)
def _validate(args: argparse.Namespace) -> int:
    gf = load(args.file)
    models = [c.model.value for c in gf.grasp.contacts] if gf.grasp is not None else []
    doc = {
        "valid": True,
        "source": gf.source,
        "units": gf.units,
        "object": gf.object_kind,
        "n_contacts": gf.n_contacts,
        "models": models,
        "dimension": None if gf.grasp is None else gf.grasp.dim,
    }
    emit(args, doc, [f"{gf.source}: valid: {gf.summary()}"])
    return 0


# ----------------------------------------------------------------------------- closure


def _configure_closure(parser: argparse.ArgumentParser) -> None:
    add_file_argument(parser)
    add_json_flag(parser)
    parser.add_argument(
        "--kappa", type=float, default=1.0, metavar="K",
        help="friction reduction rate >= 1: every friction coefficient is divided by K (default 1)",
    )
    parser.add_argument("--seed", type=int, default=0, metavar="S", help="seed of the random local searches (default 0)")


@subcommand("closure", "exact force-closure test: verdict, zeta* and the motion u*", _configure_closure)
def _closure(args: argparse.Namespace) -> int:
    from .closure import force_closure

    gf = load(args.file)
    grasp = gf.require_grasp("closure")
    res = force_closure(grasp, args.kappa, seed=args.seed)
    doc: dict[str, Any] = {"source": gf.source, "units": gf.units, "kappa": args.kappa}
    doc.update(res.to_dict())
    doc.update(
        force_closure=bool(res.force_closure),
        zeta_star=float(res.zeta_star),
        motion=[float(x) for x in res.motion],
        bracket=[float(res.bracket[0]), float(res.bracket[1])],
        marginal=bool(res.marginal),
    )
    if res.marginal:
        verdict = "marginal: on the boundary of force closure within rounding (not force-closure)"
    elif res.force_closure:
        verdict = "force-closure"
    else:
        verdict = "not force-closure"
    length = gf.units or "length units"
    half = len(res.motion) // 2
    kind = "[epsilon; phi]" if half == 3 else "[epsilon_x, epsilon_y, phi_z]"
    lines = [
        f"{gf.source}: {verdict}",
        f"  zeta*   = {res.zeta_star:.6e}   (force-closure iff < 0; the value depends on the frame origin and unit)",
        f"  u*      = {_vec(res.motion)}   {kind}, epsilon in {length}, phi in rad",
        f"  bracket = [{res.bracket[0]:.6e}, {res.bracket[1]:.6e}]",
        f"  kappa   = {args.kappa:g}",
    ]
    emit(args, doc, lines)
    return 0


# ----------------------------------------------------------------------------- main


def _load_command_modules() -> None:
    """Import every module of :mod:`graspkit.commands`: each registers its subcommands on import.

    One module per analysis keeps this file untouched when an analysis adds a command.
    """
    import importlib
    import pkgutil

    from . import commands

    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        importlib.import_module(f"{commands.__name__}.{info.name}")


def build_parser() -> argparse.ArgumentParser:
    _load_command_modules()
    parser = argparse.ArgumentParser(
        prog="graspkit",
        description="Analytic robotic grasp analysis on grasp files (YAML or JSON).",
        epilog="Exit status: 0 success, 2 bad input (one-line message on stderr), 1 internal error.",
    )
    parser.add_argument("--version", action="version", version=f"graspkit {__version__}")
    parser.add_argument("--debug", action="store_true", help="on any error, show the full traceback")
    # --debug is also accepted after the subcommand; SUPPRESS keeps the main parser's value otherwise.
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help="on any error, show the traceback")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for cmd in SUBCOMMANDS.values():
        p = sub.add_parser(cmd.name, help=cmd.help, description=cmd.help, parents=[common])
        cmd.configure(p)
        p.set_defaults(_run=cmd.run)
    return parser


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status (the console script exits with it)."""
    parser = build_parser()
    args = parser.parse_args(argv)  # bad arguments: argparse prints usage and exits 2
    debug = bool(getattr(args, "debug", False))
    try:
        return int(args._run(args) or 0)
    except (GraspkitError, MissingExtraError) as exc:
        if debug:
            raise
        print(f"graspkit: error: {_one_line(str(exc))}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # e.g. `graspkit closure f | head -1`
        try:
            sys.stdout = open(__import__("os").devnull, "w")  # noqa: SIM115 -- silence the flush at exit
        except OSError:
            pass
        return 1
    except KeyboardInterrupt:
        if debug:
            raise
        print("graspkit: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # noqa: BLE001 -- the last line of defence: one line, no traceback
        if debug:
            raise
        print(
            f"graspkit: internal error: {type(exc).__name__}: {_one_line(str(exc))} "
            "(run again with --debug for the traceback)",
            file=sys.stderr,
        )
        return 1


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
