"""``python -m scenes.suites build NAME``: (re)build a suite version's manifest (only
when creating a new version; see :mod:`scenes.suites`)."""

from __future__ import annotations

import sys

from scenes.suites import build_manifest, names


def main(argv: list[str]) -> int:
    if len(argv) != 2 or argv[0] != "build" or argv[1] not in names():
        print(f"usage: python -m scenes.suites build NAME   (NAME: {', '.join(names())})",
              file=sys.stderr)
        return 2
    print(build_manifest(argv[1]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
