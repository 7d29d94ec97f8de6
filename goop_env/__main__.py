"""``python -m goop_env`` runs the ``goop`` command."""

import sys

from goop_env.cli import main

sys.exit(main())
