"""Work beside the caller's thread (issue 20): the pipeline's own compiled kernels release
the GIL (numba ``nogil``), so independent kernels of one frame can run at once on a
second core. Every use here writes separate outputs from shared, read-only inputs, so
the results do not depend on whether (or how) the work was split."""

from __future__ import annotations

import threading
from typing import Any

__all__ = ["Job"]


class Job:
    """``fn(*args, **kwargs)`` on a thread of its own (``background=True``) or right
    away on the caller's thread; :meth:`wait` returns its result or raises its
    exception in the caller's thread.

    Examples
    --------
    >>> job = Job(sum, [1, 2, 3])
    >>> job.wait()
    6
    """

    def __init__(self, fn, *args, background: bool = True, **kwargs) -> None:
        self._result: Any = None
        self._error: BaseException | None = None
        self._thread: threading.Thread | None = None
        if background:
            self._thread = threading.Thread(target=self._run, args=(fn, args, kwargs),
                                            name=f"safetymap-{getattr(fn, '__name__', 'job')}",
                                            daemon=True)
            self._thread.start()
        else:
            self._run(fn, args, kwargs)

    def _run(self, fn, args, kwargs) -> None:
        try:
            self._result = fn(*args, **kwargs)
        except BaseException as e:  # re-raised in the caller's thread by wait()
            self._error = e

    def wait(self) -> Any:
        """Block until the work is done; its return value (or its exception, raised)."""
        if self._thread is not None:
            self._thread.join()
        if self._error is not None:
            raise self._error
        return self._result
