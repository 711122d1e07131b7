"""Stereo evidence where the hazards are (issue 22): per hazard instance, how much of
its visible surface gets a disparity, how good it is, and how much of it reaches the
occupancy grid; the same for the ground around it.

Inputs are plain arrays: the method's disparity, the exact disparity and depth of the
frame, and the pixel attribution of :class:`scenes.surfaces.SurfaceLabeller` (for each
hazard instance the pixels that see it and the face kind of each, and the pixels that
see the ground of its zone), plus, for a voxel model, a snapshot of its occupancy
(:class:`VoxelSnapshot`). Nothing here renders or reads scenes.

Definitions, per frame, instance and **part** (``top``, ``side``, ``bottom`` faces of
the hazard, or its ``ground``), per **distance bin** of the pixel's depth along the
optical axis (:data:`DISTANCE_EDGES`, metres):

* ``pixels``: visible surface pixels (the rendered depth sees the part there);
* ``valid``: of those, pixels with a reading (finite disparity > 0);
* ``abs_err``: sum over the valid pixels of ``|d - d_exact|`` (pixels); **EPE** =
  ``abs_err / valid``; ``bad1``: valid pixels with ``|d - d_exact| > 1`` px;
* ``voxels``: distinct voxels of the model's grid holding the part's visible surface
  points (from the exact depth), each in the bin of its nearest pixel;
  ``occupied``: of those, the voxels the model counts occupied after the frame
  (:meth:`~safetymap.model.occupancy.OccupancyGrid.occupied_mask`, so the
  occupancy rule in force, e.g. ``split_surfaces``, decides).

Shares are pooled over frames (sums of counts), and also averaged per frame
(``frame_valid_share``, ``frame_voxel_share``: the mean over frames in which the
instance shows at least :data:`MIN_FRAME_PIXELS` pixels).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

#: Upper edges (m) of the distance bins of the pixel depth: <2, 2-3, 3-4, 4-5, >=5 m.
DISTANCE_EDGES: tuple[float, ...] = (2.0, 3.0, 4.0, 5.0)
#: Parts of an instance: faces of the hazard (``scenes.surfaces.FACE_NAMES[1:]``) and
#: the ground around it.
PARTS: tuple[str, ...] = ("top", "side", "bottom", "ground")
#: Counts kept per part and bin.
FIELDS: tuple[str, ...] = ("pixels", "valid", "abs_err", "bad1", "voxels", "occupied")
#: A frame counts in the per-frame means when the instance has this many pixels in it.
MIN_FRAME_PIXELS = 10

__all__ = ["DISTANCE_EDGES", "FIELDS", "MIN_FRAME_PIXELS", "PARTS", "EvidenceScorer",
           "VoxelSnapshot", "bin_labels", "evidence_markdown", "evidence_table",
           "part_counts", "rates"]


def bin_labels(edges: Sequence[float] = DISTANCE_EDGES) -> list[str]:
    """``["<2", "2-3", ..., ">=5"]`` for the bins of ``edges`` (metres)."""
    e = [f"{v:g}" for v in edges]
    return [f"<{e[0]}"] + [f"{a}-{b}" for a, b in zip(e[:-1], e[1:], strict=True)] + [f">={e[-1]}"]


@dataclass(frozen=True)
class VoxelSnapshot:
    """The occupancy of a voxel model after a frame.

    Attributes
    ----------
    origin : (3,) float ndarray, metres, world
        Minimum corner of voxel ``(0, 0, 0)``.
    resolution : float, metres
    mask : (nx, ny, nz) bool ndarray
        Occupied voxels (the model's own rule).
    """

    origin: np.ndarray
    resolution: float
    mask: np.ndarray

    @classmethod
    def of(cls, model) -> VoxelSnapshot | None:
        """The snapshot of a model with ``occupied_mask()``, ``origin`` and
        ``resolution`` (OG); None for other models (DA)."""
        fn = getattr(model, "occupied_mask", None)
        if not callable(fn) or not hasattr(model, "origin"):
            return None
        return cls(np.asarray(model.origin, dtype=np.float64), float(model.resolution), fn())

    def lookup(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(ids, occupied)`` of world points ``(N, 3)`` (m): linear voxel index
        (-1 outside the grid or for NaN points) and whether that voxel is occupied."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        shape = np.array(self.mask.shape)
        with np.errstate(invalid="ignore"):
            u = np.floor((p - self.origin) / self.resolution)
        ok = np.all(np.isfinite(u), axis=1)
        ok[ok] = np.all((u[ok] >= 0) & (u[ok] < shape), axis=1)
        iu = np.where(ok[:, None], u, 0).astype(np.int64)
        ids = np.where(ok, (iu[:, 0] * shape[1] + iu[:, 1]) * shape[2] + iu[:, 2], -1)
        occ = np.zeros(len(p), dtype=bool)
        occ[ok] = self.mask.reshape(-1)[ids[ok]]
        return ids, occ


def part_counts(disparity: np.ndarray, exact: np.ndarray, depth: np.ndarray,
                pixels: np.ndarray, points: np.ndarray | None = None,
                voxels: VoxelSnapshot | None = None,
                edges: Sequence[float] = DISTANCE_EDGES) -> np.ndarray:
    """The :data:`FIELDS` counts of one set of pixels, per distance bin.

    Parameters
    ----------
    disparity, exact : (H, W) float ndarrays, pixels
        The method's disparity (NaN / <= 0: no reading) and the exact one.
    depth : (H, W) float ndarray, metres along the optical axis
    pixels : (K,) int ndarray
        Row-major pixel indices.
    points : (H*W, 3) float ndarray, metres, world; optional
        Surface point of every pixel (for the voxel counts).
    voxels : VoxelSnapshot, optional
        Without it (or ``points``) the voxel counts stay 0.
    edges : sequence of float, metres
        Upper edges of the distance bins.

    Returns
    -------
    (len(edges) + 1, len(FIELDS)) float64 ndarray
    """
    nb = len(edges) + 1
    out = np.zeros((nb, len(FIELDS)))
    px = np.asarray(pixels, dtype=np.int64)
    if px.size == 0:
        return out
    dep = np.asarray(depth, dtype=np.float64).reshape(-1)[px]
    b = np.searchsorted(np.asarray(edges, dtype=np.float64), dep, side="right")
    d = np.asarray(disparity, dtype=np.float64).reshape(-1)[px]
    e = np.asarray(exact, dtype=np.float64).reshape(-1)[px]
    with np.errstate(invalid="ignore"):
        valid = np.isfinite(d) & (d > 0)
    err = np.where(valid, np.abs(np.where(valid, d, 0.0) - e), 0.0)
    out[:, 0] = np.bincount(b, minlength=nb)
    out[:, 1] = np.bincount(b, weights=valid.astype(np.float64), minlength=nb)
    out[:, 2] = np.bincount(b, weights=err, minlength=nb)
    out[:, 3] = np.bincount(b, weights=(valid & (err > 1.0)).astype(np.float64), minlength=nb)
    if voxels is not None and points is not None:
        order = np.argsort(dep, kind="stable")
        ids, occ = voxels.lookup(np.asarray(points)[px[order]])
        inside = ids >= 0
        ids, occ, bo = ids[inside], occ[inside], b[order][inside]
        _, first = np.unique(ids, return_index=True)        # nearest pixel of each voxel
        out[:, 4] = np.bincount(bo[first], minlength=nb)
        out[:, 5] = np.bincount(bo[first], weights=occ[first].astype(np.float64), minlength=nb)
    return out


class EvidenceScorer:
    """Accumulates the evidence counts of the hazard instances of one drive.

    Parameters
    ----------
    instances : sequence
        Anything with ``id``, ``cls``, ``variant``, ``appearance`` per instance
        (:class:`scenes.hazards.HazardInstance`), in the labeller's order.
    edges : sequence of float, metres
        Distance bins (:data:`DISTANCE_EDGES`).
    """

    def __init__(self, instances: Sequence[Any], edges: Sequence[float] = DISTANCE_EDGES) -> None:
        self.meta = [{"id": h.id, "cls": h.cls, "variant": h.variant,
                      "appearance": h.appearance} for h in instances]
        self.edges = tuple(float(v) for v in edges)
        nb = len(self.edges) + 1
        self.counts = [{p: np.zeros((nb, len(FIELDS))) for p in PARTS} for _ in self.meta]
        #: per instance, one row per frame it shows >= MIN_FRAME_PIXELS hazard pixels:
        #: (frame index, pixels, valid, voxels, occupied) over its faces
        self.frames: list[list[list[float]]] = [[] for _ in self.meta]

    def add(self, index: int, disparity, exact, depth, hazard: Sequence[np.ndarray],
            face: Sequence[np.ndarray], ground: Sequence[np.ndarray],
            points: np.ndarray | None = None, voxels: VoxelSnapshot | None = None) -> None:
        """Count one frame.

        Parameters
        ----------
        index : int
            Frame index (kept in the per-frame rows).
        disparity, exact, depth : (H, W) float ndarrays
            See :func:`part_counts`.
        hazard, face, ground : per instance, pixel indices, their face kinds (1 top,
            2 side, 3 bottom) and the ground pixels (:class:`scenes.surfaces.FramePixels`).
        points : (H*W, 3) float ndarray, optional
            Surface point of every pixel (world, metres).
        voxels : VoxelSnapshot, optional
            The model after this frame.
        """
        for i in range(len(self.meta)):
            px = np.asarray(hazard[i], dtype=np.int64)
            fk = np.asarray(face[i])
            for k, part in enumerate(PARTS[:3], start=1):
                sel = px[fk == k]
                if sel.size:
                    c = part_counts(disparity, exact, depth, sel, points, voxels, self.edges)
                    self.counts[i][part] += c
            if px.size >= MIN_FRAME_PIXELS:
                # per-frame row over all faces (voxels counted once across faces)
                total = part_counts(disparity, exact, depth, px, points, voxels, self.edges)
                s = total.sum(axis=0)
                self.frames[i].append([int(index), float(s[0]), float(s[1]), float(s[4]),
                                       float(s[5])])
            g = np.asarray(ground[i], dtype=np.int64)
            if g.size:
                self.counts[i]["ground"] += part_counts(disparity, exact, depth, g, points,
                                                        voxels, self.edges)

    def summaries(self) -> list[dict[str, Any]]:
        """One JSON-ready dict per instance: its ``id, cls, variant, appearance``,
        ``edges``, ``parts`` (part -> per bin the :data:`FIELDS` counts) and ``frames``
        (the per-frame rows)."""
        out = []
        for m, c, f in zip(self.meta, self.counts, self.frames, strict=True):
            out.append({**m, "edges": list(self.edges),
                        "parts": {p: np.round(c[p], 4).tolist() for p in PARTS},
                        "frames": f})
        return out


def rates(counts) -> dict[str, float | None]:
    """Shares of summed :data:`FIELDS` counts ``(len(FIELDS),)``: ``pixels``,
    ``valid_share``, ``epe_px``, ``bad1``, ``voxels``, ``voxel_share`` (None where the
    denominator is 0)."""
    c = np.asarray(counts, dtype=np.float64)

    def div(a, b):
        return float(a / b) if b > 0 else None

    return {"pixels": int(round(c[0])), "valid_share": div(c[1], c[0]),
            "epe_px": div(c[2], c[1]), "bad1": div(c[3], c[1]), "voxels": int(round(c[4])),
            "voxel_share": div(c[5], c[4])}


def evidence_table(instances: Sequence[dict[str, Any]], by: str = "cls") -> dict[str, Any]:
    """Pool instance summaries (:meth:`EvidenceScorer.summaries`) by ``by`` (``cls``,
    ``variant``, ``appearance``), plus ``all``.

    Returns
    -------
    dict
        group -> ``{"instances", "parts": {part: rates + "by_distance": [rates per
        bin]}, "hazard": rates over the three faces (+ by_distance),
        "frame_valid_share", "frame_voxel_share", "frames"}``.
    """
    groups: dict[str, list[dict[str, Any]]] = {"all": []}
    for h in instances:
        groups["all"].append(h)
        groups.setdefault(str(h.get(by)), []).append(h)
    out: dict[str, Any] = {}
    for g in ["all"] + sorted(k for k in groups if k != "all"):
        hs = groups[g]
        if not hs:
            continue
        nb = len(hs[0]["edges"]) + 1
        parts = {p: np.zeros((nb, len(FIELDS))) for p in PARTS}
        fv, fo = [], []
        for h in hs:
            for p in PARTS:
                parts[p] += np.asarray(h["parts"][p], dtype=np.float64).reshape(nb, len(FIELDS))
            for row in h["frames"]:
                fv.append(row[2] / row[1] if row[1] > 0 else math.nan)
                if row[3] > 0:
                    fo.append(row[4] / row[3])
        entry: dict[str, Any] = {"instances": len(hs), "parts": {}}
        for p in PARTS:
            entry["parts"][p] = {**rates(parts[p].sum(axis=0)),
                                 "by_distance": [rates(row) for row in parts[p]]}
        haz = parts["top"] + parts["side"] + parts["bottom"]
        entry["hazard"] = {**rates(haz.sum(axis=0)), "by_distance": [rates(r) for r in haz]}
        fv = [v for v in fv if math.isfinite(v)]
        entry["frames"] = len(fv)
        entry["frame_valid_share"] = float(np.mean(fv)) if fv else None
        entry["frame_voxel_share"] = float(np.mean(fo)) if fo else None
        out[g] = entry
    return out


def _pct(v) -> str:
    return "–" if v is None else f"{100 * v:.1f}"


def _px(v) -> str:
    return "–" if v is None else f"{v:.2f}"


def evidence_markdown(table: dict[str, Any], edges: Sequence[float] = DISTANCE_EDGES,
                      title: str = "") -> str:
    """Markdown of :func:`evidence_table`: per group and part the valid share, EPE,
    bad-1 and occupied-voxel share; then per group the hazard's valid and occupied
    shares by distance."""
    cols = ["group", "part", "pixels", "valid %", "EPE px", "bad-1 %", "voxels",
            "occupied voxels %"]
    lines = [title, "", "| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for g, e in table.items():
        rows = [("hazard", e["hazard"])] + [(p, e["parts"][p]) for p in PARTS]
        for name, r in rows:
            if r["pixels"] == 0 and name != "hazard":
                continue
            lines.append("| " + " | ".join([g, name, str(r["pixels"]), _pct(r["valid_share"]),
                                            _px(r["epe_px"]), _pct(r["bad1"]), str(r["voxels"]),
                                            _pct(r["voxel_share"])]) + " |")
    bl = bin_labels(edges)
    lines += ["", "Hazard surface by depth (m): valid % / occupied voxels %; per frame "
              f"(mean over frames with >= {MIN_FRAME_PIXELS} hazard pixels): valid % / "
              "occupied %.", "",
              "| group | " + " | ".join(bl) + " | per frame |",
              "|" + "---|" * (len(bl) + 2)]
    for g, e in table.items():
        cells = [f"{_pct(r['valid_share'])} / {_pct(r['voxel_share'])}"
                 for r in e["hazard"]["by_distance"]]
        lines.append(f"| {g} | " + " | ".join(cells)
                     + f" | {_pct(e['frame_valid_share'])} / {_pct(e['frame_voxel_share'])} |")
    return "\n".join(lines).strip() + "\n"
