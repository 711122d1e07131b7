"""``python -m safetymap``: the ``safetymap`` command line (SPEC §11).

An entry shim, the one import of this package that points up: the command line
(:mod:`safetymap_cli`) sits on top of every package, and this module only hands over to
it. Nothing imports this module; the import-linter contracts name the one import it
makes as their only exception (``pyproject.toml``).
"""

import sys

from safetymap_cli import main

sys.exit(main())
