"""``python -m goop`` runs the ``goop`` command."""

import sys

from goop.cli import main

sys.exit(main())
