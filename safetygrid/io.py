"""Small file helpers shared by every package: atomic writes and JSON lines.

Long runs write results as they go; each write goes to a temporary file in the target
folder and is renamed over the destination, so a crash never leaves a half-written
file and an interrupted experiment resumes from what is on disk.
"""

from __future__ import annotations

import errno
import json
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any


def make_folder(folder: str | os.PathLike) -> Path:
    """Create ``folder`` and its parents when missing.

    Raises
    ------
    NotADirectoryError
        A file stands where the folder or one of its parents should be; the error names
        that file (``exc.filename``), so the CLI reports ``PATH: reason`` in one line.
    OSError
        Any other reason the folder cannot be made (permissions, a full disk).
    """
    folder = Path(folder)
    for p in (folder, *folder.parents):
        if p.exists() or p.is_symlink():
            if not p.is_dir():
                raise NotADirectoryError(errno.ENOTDIR, "is a file, not a folder", str(p))
            break
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def atomic_write(path: str | os.PathLike, write: Callable[[IO[bytes]], Any]) -> Path:
    """Call ``write(f)`` on a temporary binary file beside ``path``, then rename it to
    ``path``. The folder is created when missing (:func:`make_folder`)."""
    path = Path(path)
    make_folder(path.parent)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
        # mkstemp creates 0600; give the file the permissions a plain open() would
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    return atomic_write(path, lambda f: f.write(text.encode("utf-8")))


def atomic_write_json(path: str | os.PathLike, obj: Any) -> Path:
    """Write ``obj`` as indented JSON to ``path`` atomically."""
    return atomic_write_text(path, json.dumps(obj, indent=2, sort_keys=True) + "\n")


def append_jsonl(path: str | os.PathLike, record: dict[str, Any]) -> None:
    """Append one JSON line to ``path`` so that a crash never leaves a partial line.

    The whole file is rewritten through :func:`atomic_write` (results files are small:
    one line per finished task), so readers see either the old or the new file.
    """
    path = Path(path)
    old = path.read_bytes() if path.exists() else b""
    if old and not old.endswith(b"\n"):
        old += b"\n"
    line = (json.dumps(record, sort_keys=True) + "\n").encode("utf-8")
    atomic_write(path, lambda f: f.write(old + line))


def read_jsonl(path: str | os.PathLike) -> list[dict[str, Any]]:
    """All records of a JSON-lines file (missing file: empty list)."""
    path = Path(path)
    if not path.exists():
        return []
    out = []
    for line in path.read_text().splitlines():
        line = line.strip()
        if line:
            out.append(json.loads(line))
    return out
