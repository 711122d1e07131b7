"""``safetymap experiment NAME [--backend local|process|ray] [--address ADDR] [--workers N]
[--out DIR] [--quick] [--param k=v ...]`` (SPEC §10, §11).

Experiments are discovered: every module ``experiments/<name>.py`` that defines ``NAME``
and ``run(out_dir, *, backend, quick, address)`` (docs/ARCHITECTURE.md).
"""

from __future__ import annotations

import importlib
import inspect
import json
import pkgutil
from pathlib import Path


def discover() -> dict[str, object]:
    """``{NAME: module}`` of the experiment modules."""
    import experiments

    found = {}
    for info in pkgutil.iter_modules(experiments.__path__):
        if info.name.startswith("_"):
            continue
        try:
            mod = importlib.import_module(f"experiments.{info.name}")
        except ImportError:   # a module whose optional dependency is missing
            continue
        name = getattr(mod, "NAME", None)
        if isinstance(name, str) and callable(getattr(mod, "run", None)):
            found[name] = mod
    return found


def register(sub) -> None:
    p = sub.add_parser("experiment", help="run an experiment of SPEC §10 (tables, plots)",
                       description="Run an experiment; writes results.jsonl (resumable), "
                                   "summary.json, Markdown tables and PNG plots into --out.")
    p.add_argument("name", metavar="NAME", help="experiment name (e.g. path-safety)")
    p.add_argument("--backend", default="local", choices=("local", "process", "ray"),
                   help="where tasks run (default local)")
    p.add_argument("--address", default=None, help="Ray cluster address (backend ray)")
    p.add_argument("--workers", type=int, default=None, help="processes / Ray CPUs")
    p.add_argument("--out", default=None, help="output folder (default experiments_out/NAME)")
    p.add_argument("--quick", action="store_true", help="CI-sized run")
    p.add_argument("--param", action="append", default=[], metavar="K=V",
                   help="extra keyword argument of the experiment's run() (JSON value or string)")
    p.set_defaults(func=_run)


def _parse_params(items: list[str]) -> dict:
    from experiments.runner import ExperimentInputError

    out = {}
    for item in items:
        if "=" not in item:
            raise ExperimentInputError(f"--param: expected K=V, got {item!r}")
        k, v = item.split("=", 1)
        try:
            out[k.strip()] = json.loads(v)
        except ValueError:
            out[k.strip()] = v
    return out


def _run(args) -> int:
    from experiments.runner import ExperimentInputError

    known = discover()
    if args.name not in known:
        raise ExperimentInputError(
            f"unknown experiment {args.name!r} (known: {', '.join(sorted(known)) or 'none'})")
    if args.workers is not None and args.workers < 1:
        raise ExperimentInputError(f"--workers: must be >= 1, got {args.workers}")
    mod = known[args.name]
    params = _parse_params(args.param)
    sig = inspect.signature(mod.run)
    accepts_any = any(p.kind is p.VAR_KEYWORD for p in sig.parameters.values())
    if args.workers is not None:
        params.setdefault("workers", args.workers)
    for k in params:
        if k not in sig.parameters and not accepts_any:
            raise ExperimentInputError(f"--param {k}: {args.name} does not take it "
                                       f"(takes: {', '.join(list(sig.parameters)[1:])})")
    out = Path(args.out or Path("experiments_out") / args.name)
    summary = mod.run(out, backend=args.backend, quick=args.quick, address=args.address, **params)
    print(f"{args.name}: wrote {out} ({len(summary) if isinstance(summary, dict) else 0} summary keys)")
    md = sorted(out.glob("*.md"))
    if md:
        print(md[0].read_text())
    return 0
