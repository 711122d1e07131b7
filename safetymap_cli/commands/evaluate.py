"""``safetymap evaluate SCENE_OR_DIR [--method M] [--param k=v ...] [--frames N] [--json]``
(SPEC §11): run a method over a drive and print the metrics of SPEC §8."""

from __future__ import annotations

from typing import Any

from safetygrid import InputError


class ParamError(InputError):
    """A ``--param`` that is not ``key=value``."""


def parse_params(items: list[str] | None) -> dict[str, Any]:
    """``["decr=-3", "cmin=5"]`` -> ``{"decr": -3, "cmin": 5}``; values are read as YAML
    scalars (ints, floats, booleans, null), anything else stays a string."""
    import yaml

    out: dict[str, Any] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ParamError(f"--param {item!r}: expected key=value")
        try:
            v = yaml.safe_load(value)
        except yaml.YAMLError:
            v = value
        if isinstance(v, (dict, list)):
            v = value
        out[key] = v
    return out


def register(sub) -> None:
    p = sub.add_parser(
        "evaluate", help="run a method over a drive and print the error rates of SPEC §8",
        description="Run a method over a drive (a library scene, a scene file rendered on "
                    "the fly, or a recorded sequence folder) and score every frame against "
                    "the analytic ground truth.")
    p.add_argument("source", metavar="SCENE_OR_DIR",
                   help="library scene name, scene file, or recorded sequence folder")
    p.add_argument("--method", default="cs+og+pf",
                   help="STEREO+MODEL+ANALYSIS[@PRESET] (default cs+og+pf; e.g. cs+og+pf@paper)")
    p.add_argument("--param", action="append", metavar="K=V", default=[],
                   help="method parameter, repeatable (e.g. --param decr=-3)")
    p.add_argument("--frames", type=int, default=None, help="at most N frames")
    p.add_argument("--size", default=None, metavar="WxH",
                   help="render scenes at this image size (same field of view), e.g. 320x240")
    p.add_argument("--seed", type=int, default=None, help="image-noise seed of rendered scenes")
    p.add_argument("--radius", type=float, default=4.0, help="planning radius, m (default 4)")
    p.add_argument("--exact-disparity", action="store_true",
                   help="use the renderer's exact disparity instead of stereo")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_run)


def _run(args) -> int:
    from safetymap.evaluation.report import human_table, to_json
    from safetymap.presets import build_pipeline
    from testbed.evaluate import evaluate, open_source, parse_size

    params = parse_params(args.param)
    width, height = parse_size(args.size)
    src = open_source(args.source, frames=args.frames, width=width, height=height,
                      seed=args.seed)
    if args.exact_disparity:
        params["disparity_source"] = "exact"
    pipe = build_pipeline(args.method, scene=src.scene, params=params)
    result = evaluate(src.scene, src.frames, pipeline=pipe, radius=args.radius,
                      progress=not (args.json or args.no_progress))
    summary = result.summary
    summary["source"] = {"kind": src.kind, "name": src.name}
    print(to_json(summary) if args.json else human_table(summary))
    return 0
