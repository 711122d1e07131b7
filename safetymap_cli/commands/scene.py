"""``safetymap scene validate|gt|export`` (SPEC §11): check a scene file, write its
analytic ground truth, export it as MJCF or a mesh.

Every FILE argument also accepts a library scene name (``aces-ramp``, see
``scenes.library.names()``).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path


def register(sub) -> None:
    p = sub.add_parser("scene", help="validate a scene, write its ground truth, export it",
                       description=__doc__)
    ss = p.add_subparsers(dest="scene_command", metavar="ACTION", parser_class=type(p))
    ss.required = True

    v = ss.add_parser("validate", help="check a scene file (exit 2 with the field path on error)")
    v.add_argument("file", metavar="FILE", help="scene file (.yaml/.json) or library name")
    v.set_defaults(func=_validate)

    g = ss.add_parser("gt", help="analytic ground-truth safety map as F.npz and F.png")
    g.add_argument("file", metavar="FILE", help="scene file or library name")
    g.add_argument("--center", nargs=2, type=float, metavar=("X", "Y"),
                   help="robot position (m); default robot.start")
    g.add_argument("--radius", type=float, help="flood-fill / examination radius (m)")
    g.add_argument("--resolution", type=float, default=0.1, help="cell size (m), default 0.1")
    g.add_argument("--supersample", type=int, default=4,
                   help="samples per cell edge, default 4")
    g.add_argument("--out", required=True, metavar="F", help="output stem (F.npz, F.png)")
    g.set_defaults(func=_gt)

    e = ss.add_parser("export", help="MJCF (.xml, textures in <stem>_assets/) or mesh "
                                     "(.glb +Y up as glTF requires, .obj world z up); "
                                     "prints every file written")
    e.add_argument("file", metavar="FILE", help="scene file or library name")
    e.add_argument("--out", required=True, metavar="F", help="F.xml, F.glb or F.obj")
    e.set_defaults(func=_export)


def resolve_scene(arg: str):
    """Load a scene from a file path or a library name (raises ``SceneError``)."""
    from scenes import SceneError, library, load_scene

    p = Path(arg)
    if p.exists():
        return load_scene(p)
    if arg in library.names():
        return library.load(arg)
    raise SceneError(f"{arg}: no such scene file or library scene "
                     f"(library: {', '.join(library.names())})")


def _validate(args: argparse.Namespace) -> int:
    s = resolve_scene(args.file)
    print(f"{args.file}: ok ({s.name}: {len(s.objects)} objects, bounds {list(s.bounds)})")
    return 0


def _gt(args: argparse.Namespace) -> int:
    from safetygrid import INCLINED, LEVEL, NON_GROUND, InputError
    from scenes import ground_truth

    if not (args.resolution > 0 and math.isfinite(args.resolution)):
        raise InputError("--resolution: must be > 0")
    if args.radius is not None and not (args.radius > 0 and math.isfinite(args.radius)):
        raise InputError("--radius: must be > 0")
    if args.supersample < 1 or args.supersample > 16:
        raise InputError("--supersample: must be in 1..16")
    if args.center is not None and not all(math.isfinite(c) for c in args.center):
        raise InputError("--center: must be finite")
    s = resolve_scene(args.file)
    if args.center is not None:
        xmin, ymin, xmax, ymax = s.bounds
        if not (xmin <= args.center[0] <= xmax and ymin <= args.center[1] <= ymax):
            raise InputError(f"--center: ({args.center[0]:g}, {args.center[1]:g}) is outside "
                             f"the scene bounds {list(s.bounds)}")
    try:
        gt = ground_truth(s, resolution=args.resolution, center=args.center,
                          radius=args.radius, supersample=args.supersample)
    except ValueError as exc:  # e.g. too many samples for the resolution asked
        raise InputError(f"--resolution/--supersample: {exc}") from None
    out = Path(args.out)
    if out.suffix in (".npz", ".png"):
        out = out.with_suffix("")
    npz = gt.save_npz(out.with_name(out.name + ".npz"))
    png = gt.save_png(out.with_name(out.name + ".png"))
    b = gt.labels & 0x0F
    print(f"{npz} {png}: {int((b == LEVEL).sum())} level, {int((b == INCLINED).sum())} "
          f"inclined, {int((b == NON_GROUND).sum())} non-ground cells, "
          f"{int(((gt.labels & 16) != 0).sum())} drop-off cells, {len(gt.planes)} planes")
    return 0


def _export(args: argparse.Namespace) -> int:
    from safetygrid import InputError

    out = Path(args.out)
    suffix = out.suffix.lower()
    if suffix not in (".xml", ".glb", ".obj"):
        raise InputError(f"--out: {out}: suffix must be .xml, .glb or .obj")
    s = resolve_scene(args.file)
    if suffix == ".xml":
        from scenes import to_mjcf

        # the XML, and its textures in <stem>_assets/ beside it (<compiler texturedir>)
        written = to_mjcf(s).save_files(out.parent if str(out.parent) else ".", out.name)
    else:
        from safetygrid.gltf import glb_bytes
        from safetygrid.io import atomic_write
        from scenes import to_trimesh

        mesh = to_trimesh(s)
        if suffix == ".glb":
            data = glb_bytes(mesh)          # glTF is +Y up; the world is z up
        else:
            data = mesh.export(file_type="obj")
            if isinstance(data, str):
                data = data.encode("utf-8")
        written = [atomic_write(out, lambda f: f.write(data))]
    for path in written:
        print(path)
    return 0
