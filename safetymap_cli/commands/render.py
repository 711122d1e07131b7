"""``safetymap render FILE --out DIR [--frames N] [--width W --height H] [--seed S]``:
record a drive through a scene as a sequence folder (SPEC §6, §11)."""

from __future__ import annotations

from pathlib import Path

from safetygrid.errors import InputError


def register(sub) -> None:
    p = sub.add_parser(
        "render",
        help="render the robot's drive through a scene and record it as a sequence folder",
        description="Render the drive through a scene (a scene file or a library scene name) "
                    "as rectified stereo frames with exact depth and write meta.json plus "
                    "frame_NNNNNN.npz files (SPEC §6).")
    p.add_argument("scene", metavar="FILE", help="scene file (YAML/JSON) or library scene name")
    p.add_argument("--out", required=True, metavar="DIR", help="output sequence folder")
    p.add_argument("--frames", type=int, metavar="N", help="N frames (default: the whole drive; past its end the robot waits, stationary)")
    p.add_argument("--width", type=int, metavar="W", help="image width in pixels (default: scene's)")
    p.add_argument("--height", type=int, metavar="H", help="image height in pixels (default: scene's)")
    p.add_argument("--seed", type=int, metavar="S", help="image-noise seed (default: scene's seed)")
    p.add_argument("--dwell", type=int, default=0, metavar="K",
                   help="stationary frames at the start before the robot sets off (default 0)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_run)


def resolve_scene(name_or_path: str):
    """A scene from a file path, or from the library by name."""
    import scenes

    path = Path(name_or_path)
    if path.exists():
        return scenes.load_scene(path)
    names = list(scenes.library.names())
    if name_or_path in names:
        return scenes.library.load(name_or_path)
    raise InputError(f"FILE {name_or_path}: no such file or library scene "
                     f"(library: {', '.join(names)})")


def _run(args) -> int:
    for key in ("frames", "width", "height"):
        v = getattr(args, key)
        if v is not None and v < 1:
            raise InputError(f"--{key}: must be >= 1, got {v}")
    if (args.width is None) != (args.height is None):
        raise InputError("--width/--height: give both or neither")
    if args.dwell < 0:
        raise InputError(f"--dwell: must be >= 0, got {args.dwell}")
    scene = resolve_scene(args.scene)
    from sim import load_sequence, record

    out = record(scene, args.out, frames=args.frames, seed=args.seed, width=args.width,
                 height=args.height, dwell_frames=args.dwell, progress=not args.no_progress)
    seq = load_sequence(out)
    m = seq.meta
    print(f"wrote {len(seq)} frames ({m['width']}x{m['height']}, "
          f"{len(m['stationary_frames'])} stationary) of {scene.name} to {out}")
    return 0
