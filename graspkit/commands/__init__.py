"""Subcommands of the ``graspkit`` command line, one module per analysis.

:func:`graspkit.cli.build_parser` imports every module here; each registers its commands with
:func:`graspkit.cli.subcommand`.  (``validate`` and ``closure`` live in :mod:`graspkit.cli` itself.)
"""
