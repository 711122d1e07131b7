"""The scene error type and the number formatting of its messages (below everything
else in :mod:`scenes`, so the limits, the primitives and the spec all raise it)."""

from __future__ import annotations

from safetygrid.errors import InputError


class SceneError(InputError):
    """A scene file or scene value is invalid; the message names the field path."""


def fmt_number(v) -> str:
    """Short text of a number for messages (huge integers do not overflow ``%g``)."""
    if isinstance(v, int) and abs(v) > 10**15:
        return f"an integer of {len(str(abs(v)))} digits"
    try:
        return f"{float(v):g}"
    except (OverflowError, ValueError, TypeError):  # pragma: no cover - defensive
        return repr(v)[:40]
