"""The one exception type for bad user input.

Anything a user can get wrong (a scene field, a file, a CLI argument, a missing GL
library) raises a subclass of :class:`InputError` with a one-line message naming what
is wrong. The CLI turns it into that line on stderr and exit code 2, no traceback.
"""

from __future__ import annotations


class InputError(ValueError):
    """Bad user input; ``str(err)`` is a single line that names the problem."""
