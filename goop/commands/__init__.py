"""Subcommands of the ``goop`` CLI (see :mod:`goop.cli`)."""
