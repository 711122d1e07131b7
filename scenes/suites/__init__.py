"""Benchmark suites: named, versioned lists of generated scenes with disjoint splits
(issue 15; SPEC §13).

```python
import scenes
s = scenes.suite("urban-hazards-v1")
s.splits                       # ('tune', 'test', 'mini-tune', 'mini-test')
test = s.split("test")         # list of Scene (200)
s.seeds("mini-test")           # the seeds behind a split
s.scene(2000)                  # one scene by seed
s.class_counts("test")         # {class or appearance: scenes holding it}
```

Rules (docs/benchmark.md):

* **Tune on ``tune``, report on ``test``.** Parameters and rules are chosen on
  ``tune`` (or ``mini-tune``); ``test`` is only reported, never tuned on. The splits
  share no seed; ``mini-tune`` is a subset of ``tune`` and ``mini-test`` of ``test``
  (for CI).
* **Versions are frozen.** A suite version's scenes never change: each scene's
  generator attempt and the digest of its scene file are recorded in
  ``<suite>.json`` beside this module, and a test regenerates every scene and compares.
  A generator change that changes any scene is a new version (a new generator module
  and a new suite name); old versions stay loadable so old numbers can be reproduced.

The manifest is rebuilt (only when a new version is created) with
``python -m scenes.suites build urban-hazards-v1``.
"""

from __future__ import annotations

import hashlib
import importlib
import json
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

from scenes.primitives.base import SceneError

_DIR = Path(__file__).parent


@dataclass(frozen=True)
class SuiteSpec:
    """Definition of one suite version: its generator module (with ``generate(seed,
    attempt) -> dict`` and ``generate_checked(seed)``) and the seeds of each split."""

    name: str
    version: int
    generator: str
    splits: dict
    description: str


_TUNE = tuple(range(1000, 1120))
_TEST = tuple(range(2000, 2200))

SUITES: dict[str, SuiteSpec] = {
    "urban-hazards-v1": SuiteSpec(
        name="urban-hazards-v1", version=1, generator="scenes.suites.urban_v1",
        splits={"tune": _TUNE, "test": _TEST, "mini-tune": _TUNE[::5][:20],
                "mini-test": _TEST[::10]},
        description="urban hazards (drop-offs, stairs, curbs, pits, overhangs, thin "
                    "obstacles, ramps, cross-slopes; plain, no-contrast, dark, glass), "
                    "2-4 per scene, any yaw"),
}


class SuiteError(SceneError):
    """Unknown suite or split, or a scene that no longer matches its manifest."""


def names() -> list[str]:
    """Names of the registered suites."""
    return sorted(SUITES)


def suite(name: str) -> Suite:
    """The suite ``name`` (e.g. ``"urban-hazards-v1"``)."""
    if name not in SUITES:
        raise SuiteError(f"suite {name!r}: unknown (known: {', '.join(names())})")
    return Suite(SUITES[name])


def scene_digest(d: dict) -> str:
    """First 16 hex digits of the SHA-256 of a scene dict's canonical JSON."""
    text = json.dumps(d, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


class Suite:
    """One suite version (see the module docstring)."""

    def __init__(self, spec: SuiteSpec) -> None:
        self.spec = spec
        self.name = spec.name
        self.version = spec.version

    @property
    def splits(self) -> tuple[str, ...]:
        return tuple(self.spec.splits)

    @cached_property
    def generator(self):
        return importlib.import_module(self.spec.generator)

    @cached_property
    def manifest(self) -> dict[int, dict]:
        """``{seed: {"attempt": int, "digest": str}}`` from ``<name>.json`` (empty when
        the file does not exist yet)."""
        p = _DIR / f"{self.name}.json"
        if not p.is_file():
            return {}
        data = json.loads(p.read_text())
        return {int(k): v for k, v in data["scenes"].items()}

    def seeds(self, split: str) -> list[int]:
        """Seeds of ``split``, in order."""
        if split not in self.spec.splits:
            raise SuiteError(f"split {split!r}: unknown for {self.name} "
                             f"(one of {', '.join(self.splits)})")
        return list(self.spec.splits[split])

    def scene_dict(self, seed: int) -> dict:
        """The scene-file dict of ``seed`` (from its recorded attempt; checked against
        the recorded digest)."""
        entry = self.manifest.get(int(seed))
        if entry is None:
            _, attempt = self.generator.generate_checked(int(seed))
            return self.generator.generate(int(seed), attempt)
        d = self.generator.generate(int(seed), int(entry["attempt"]))
        if scene_digest(d) != entry["digest"]:
            raise SuiteError(f"{self.name}: seed {seed}: the generator no longer produces "
                             "the recorded scene (a generator change needs a new suite "
                             "version)")
        return d

    def scene(self, seed: int):
        """The :class:`~scenes.Scene` of ``seed``."""
        from scenes.spec import scene_from_dict

        return scene_from_dict(self.scene_dict(seed))

    def split(self, split: str) -> list:
        """The scenes of ``split`` (a list of :class:`~scenes.Scene`, in seed order)."""
        return [self.scene(s) for s in self.seeds(split)]

    def class_counts(self, split: str) -> dict[str, int]:
        """Scenes of ``split`` holding each hazard class and each appearance (keys
        ``class:<name>`` and ``appearance:<name>``), from the scene files."""
        out: dict[str, int] = {}
        for seed in self.seeds(split):
            d = self.scene_dict(seed)
            keys = set()
            for o in d["objects"]:
                h = o.get("hazard")
                if h:
                    keys.add(f"class:{h['class']}")
                    keys.add(f"appearance:{h.get('appearance', 'textured')}")
            for k in keys:
                out[k] = out.get(k, 0) + 1
        return dict(sorted(out.items()))


def build_manifest(name: str, *, progress: bool = True) -> Path:
    """Generate and check every scene of suite ``name`` and write ``<name>.json``
    (seed -> first passing attempt and the digest of its scene file). Only for a new
    suite version: rebuilding an existing version's manifest is refused when it would
    change a recorded scene."""
    from tqdm import tqdm

    from safetygrid.io import atomic_write_text

    s = suite(name)
    old = s.manifest
    seeds = sorted({x for sp in s.spec.splits.values() for x in sp})
    out = {}
    for seed in tqdm(seeds, desc=name, disable=not progress):
        _, attempt = s.generator.generate_checked(seed)
        dg = scene_digest(s.generator.generate(seed, attempt))
        if seed in old and old[seed] != {"attempt": attempt, "digest": dg}:
            raise SuiteError(f"{name}: seed {seed} would change; make a new suite version")
        out[str(seed)] = {"attempt": attempt, "digest": dg}
    p = _DIR / f"{name}.json"
    atomic_write_text(p, json.dumps({"suite": name, "version": s.version, "scenes": out},
                                    indent=1, sort_keys=True) + "\n")
    return p


__all__ = ["SUITES", "Suite", "SuiteError", "SuiteSpec", "build_manifest", "names",
           "scene_digest", "suite"]
