"""``python -m graspkit``: the command line (see :mod:`graspkit.cli`)."""

from .cli import main

if __name__ == "__main__":
    raise SystemExit(main())
