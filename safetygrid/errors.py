"""The one exception type for bad user input.

Anything a user can get wrong (a scene field, a file, a CLI argument, a missing GL
library) raises a subclass of :class:`InputError` with a one-line message naming what
is wrong. The CLI turns it into that line on stderr and exit code 2, no traceback.
"""

from __future__ import annotations

import math
import numbers
from typing import Any


class InputError(ValueError):
    """Bad user input; ``str(err)`` is a single line that names the problem."""


def check_positive(name: str, value: Any, *, allow_zero: bool = False,
                   error: type[InputError] = InputError) -> float:
    """``value`` as a finite float that is > 0 (or >= 0 with ``allow_zero``); otherwise
    ``error`` (an :class:`InputError` subclass) naming ``name``."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise error(f"{name}: must be a number, got {value!r}") from None
    if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        raise error(f"{name}: must be {'>= 0' if allow_zero else '> 0'}, got {value!r}")
    return v


def check_count(name: str, value: Any, *, minimum: int = 1,
                error: type[InputError] = InputError) -> int:
    """``value`` as an int that is a whole number ``>= minimum`` (bools refused);
    otherwise ``error`` (an :class:`InputError` subclass) naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < minimum:
        raise error(f"{name}: must be a whole number >= {minimum}, got {value!r}")
    return int(value)
