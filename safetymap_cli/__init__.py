"""The ``safetymap`` command line (SPEC §11).

Subcommands live one per module in :mod:`safetymap_cli.commands`; each module defines
``register(subparsers)`` that adds its parser and sets ``func`` (``args -> int`` exit
code). Modules are discovered, so a new command is a new file.

Bad input raises :class:`safetygrid.InputError` (or any subclass); it is printed as one
line ``safetymap: error: ...`` on stderr and the exit code is 2, with no traceback.
Argument errors from argparse are reported the same way, and so is an ``OSError`` on a
file or folder (an output path inside a file, a read-only folder, a full disk):
``safetymap: error: PATH: reason``.

The command line is the top layer of the project (``pyproject.toml``'s import-linter
contracts): it may import every package; ``python -m safetymap`` reaches it through
the entry shim ``safetymap/__main__.py``.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

from safetygrid.errors import InputError


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit 2 (argparse prints usage too)
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    from safetymap_cli import commands

    parser = _Parser(
        prog="safetymap",
        description="Safety maps from stereo vision on simulated urban scenes.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{commands.__name__}.{info.name}")
        module.register(sub)
    return parser


def version() -> str:
    """The installed distribution's version (``pyproject.toml``), else the package's."""
    from importlib import metadata

    try:
        return metadata.version("safetymap")
    except metadata.PackageNotFoundError:  # pragma: no cover - running from a bare checkout
        import safetymap

        return safetymap.__version__


def os_error_line(exc: OSError) -> str:
    """``PATH: reason`` of an ``OSError`` (both paths of a rename / link)."""
    reason = exc.strerror or str(exc)
    if exc.filename is None:
        return reason
    path = str(exc.filename)
    if getattr(exc, "filename2", None) is not None:
        path = f"{path} -> {exc.filename2}"
    return f"{path}: {reason}"


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``safetymap`` console script; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except InputError as exc:
        msg = " ".join(str(exc).split("\n"))
        print(f"safetymap: error: {msg}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"safetymap: error: {os_error_line(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("safetymap: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
