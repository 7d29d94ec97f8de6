"""Subcommands of the ``goop`` CLI (see :mod:`goop_env.cli`)."""
