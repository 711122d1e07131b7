"""Safety-map error rates against analytic ground truth (SPEC §8; dissertation §8.2, §8.4).

A frame's estimated map is compared with the ground-truth (GT) map cell by cell on the
scene's shared lattice, inside the *horizon*: the cells whose centres lie within
``radius`` (the planning radius, 4 m) of the robot. LEVEL / INCLINED are *safe*,
NON_GROUND is *unsafe*, UNKNOWN / UNEXAMINED are *unclassified* and play no role in the
error rates (§8.2).

Counts, not rates, are kept per frame (:class:`FrameScore`) so that the dataset rates are
the sums over frames of Eq. 8.1 / 8.2 (:func:`aggregate`), and the per-dataset rates are
then averaged with a standard deviation over datasets (:func:`mean_std`).

Denominators (§8.2, "of all classified cells in a constructed safety map, we find the
total number of true safe cells present N_safe^k (the cells have to be classified by the
ground truth map as well)"):

* ``fp_rate = sum_k N_fp^k / sum_k N_safe^k`` where ``N_safe^k`` counts the cells that
  both maps classify and that GT labels safe (``n_gt_safe``);
* ``fn_rate = sum_k N_fn^k / sum_k N_unsafe^k`` with ``N_unsafe^k`` the cells both maps
  classify and GT labels unsafe (``n_gt_unsafe``).

So ``fp_rate = FP / (FP + TN)`` and ``fn_rate = FN / (FN + TP)`` over the cells both maps
classify; a map that classifies nothing has no error rate (NaN), and its low coverage is
reported separately.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from safetygrid import DROP_OFF, POTENTIAL_DROP_OFF, SafetyMap
from safetygrid.labels import LABEL_MASK, NAMES, NON_GROUND, UNEXAMINED

#: Distance bands (m) from the robot in which every count is also kept (§8.4's question
#: of how errors fall as the robot approaches). A band is ``[lo, hi)``, the last one
#: closed so that it reaches the planning radius.
DEFAULT_BANDS: tuple[tuple[float, float], ...] = ((0.0, 1.0), (1.0, 2.0), (2.0, 3.0), (3.0, 4.0))

#: Count names kept per frame and per band.
COUNT_KEYS: tuple[str, ...] = (
    "n_fp", "n_fn", "n_tp", "n_tn", "n_gt_safe", "n_gt_unsafe",
    "n_fpb", "n_fnb", "n_gt_safe_b", "n_gt_unsafe_b",
    "n_dropoff_gt", "n_dropoff_hit", "n_horizon", "n_classified",
)

#: Number of base label codes (UNKNOWN..UNEXAMINED) in the confusion matrix.
N_LABELS = 5


@dataclass
class FrameScore:
    """Per-frame counts of one estimated map against GT.

    Attributes
    ----------
    counts : dict of str -> int
        Over the whole horizon. ``n_fp`` est unsafe & GT safe; ``n_fn`` est safe & GT
        unsafe; ``n_tp`` both unsafe; ``n_tn`` both safe; ``n_gt_safe`` / ``n_gt_unsafe``
        cells classified by both maps whose GT is safe / unsafe (Eq. 8.1/8.2
        denominators); ``n_fpb``, ``n_fnb``, ``n_gt_safe_b``, ``n_gt_unsafe_b`` the same
        restricted to GT boundary cells (§8.4); ``n_dropoff_gt`` GT ``DROP_OFF`` cells in
        the horizon, ``n_dropoff_hit`` those the estimate marks DROP_OFF,
        POTENTIAL_DROP_OFF or NON_GROUND; ``n_horizon`` GT-classified cells within the
        radius, ``n_classified`` those the estimate classifies.
    bands : list of dict
        The same counts per distance band (see ``band_edges``).
    band_edges : list of (float, float)
        ``(lo, hi)`` metres of each band.
    confusion : (5, 5) int64 ndarray
        Rows GT base label, columns estimated base label (UNKNOWN, LEVEL, INCLINED,
        NON_GROUND, UNEXAMINED), over all cells within the radius inside the GT grid.
    index : int
        Frame index (-1 when unknown).
    """

    counts: dict[str, int]
    bands: list[dict[str, int]]
    band_edges: list[tuple[float, float]]
    confusion: np.ndarray
    index: int = -1
    extra: dict[str, Any] = field(default_factory=dict)

    def rates(self) -> dict[str, float]:
        """Rates of this frame alone (see :func:`rates_from_counts`)."""
        return rates_from_counts(self.counts)


def _ratio(num: float, den: float) -> float:
    return float(num) / float(den) if den > 0 else float("nan")


def rates_from_counts(c: dict[str, int]) -> dict[str, float]:
    """Rates (fractions in [0, 1], NaN where the denominator is 0) from summed counts.

    ``fn_rate`` Eq. 8.2, ``fp_rate`` Eq. 8.1, ``fnb_rate`` / ``fpb_rate`` the boundary
    rates of §8.4 (Table 8.4), ``dropoff_recall``, ``coverage``.
    """
    return {
        "fn_rate": _ratio(c["n_fn"], c["n_gt_unsafe"]),
        "fp_rate": _ratio(c["n_fp"], c["n_gt_safe"]),
        "fnb_rate": _ratio(c["n_fnb"], c["n_gt_unsafe_b"]),
        "fpb_rate": _ratio(c["n_fpb"], c["n_gt_safe_b"]),
        "dropoff_recall": _ratio(c["n_dropoff_hit"], c["n_dropoff_gt"]),
        "coverage": _ratio(c["n_classified"], c["n_horizon"]),
    }


def boundary_mask(gt_safe: np.ndarray, gt_unsafe: np.ndarray) -> np.ndarray:
    """Cells within one cell of a GT safe/unsafe boundary (§8.4).

    Parameters
    ----------
    gt_safe, gt_unsafe : (ny, nx) bool ndarrays
        GT safe and unsafe cells (disjoint; unclassified cells are in neither).

    Returns
    -------
    (ny, nx) bool ndarray
        True on a safe cell with an unsafe 8-neighbour or an unsafe cell with a safe
        8-neighbour: the cells on both sides of every safe/unsafe edge or corner.

    Notes
    -----
    "Within one cell" is read as Chebyshev distance 1 (8-neighbourhood); cells outside
    the grid and unclassified cells never make a boundary.
    """
    def dilate(m: np.ndarray) -> np.ndarray:
        p = np.pad(m, 1)
        out = np.zeros_like(m)
        ny, nx = m.shape
        for dy in (0, 1, 2):
            for dx in (0, 1, 2):
                out |= p[dy:dy + ny, dx:dx + nx]
        return out

    return (gt_safe & dilate(gt_unsafe)) | (gt_unsafe & dilate(gt_safe))


def _band_index(dist: np.ndarray, edges: Sequence[tuple[float, float]]) -> np.ndarray:
    """Band number of each distance (-1 outside every band)."""
    idx = np.full(dist.shape, -1, dtype=np.int64)
    for k, (lo, hi) in enumerate(edges):
        last = k == len(edges) - 1
        inside = (dist >= lo) & ((dist <= hi) if last else (dist < hi))
        idx[inside & (idx < 0)] = k
    return idx


def score_frame(est: SafetyMap, gt: SafetyMap, *, center=None, radius: float = 4.0,
                bands: Sequence[tuple[float, float]] = DEFAULT_BANDS,
                index: int = -1) -> FrameScore:
    """Score one estimated safety map against ground truth (SPEC §8, §8.2 and §8.4).

    Parameters
    ----------
    est : SafetyMap
        The estimate, on the scene lattice (any window of it). Cells outside the GT
        grid are ignored; GT cells the estimate does not cover count as unclassified
        by the estimate.
    gt : SafetyMap
        Ground truth on the same lattice (``scenes.GroundTruthModel(...).map``).
    center : (2,) float, metres, world frame, optional
        Robot position; default ``est.pose[:2]`` (then ``gt.pose[:2]``).
    radius : float, metres
        Horizon: only cells whose centre is within ``radius`` of ``center`` count (the
        planning radius, §6.1, 4 m).
    bands : sequence of (lo, hi), metres
        Distance bands for the per-band counts.
    index : int
        Frame index stored in the result.

    Returns
    -------
    FrameScore

    Raises
    ------
    ValueError
        The two maps are not on the same lattice, or no centre is known.

    References
    ----------
    Murarka 2009, §8.2 (FP / FN cells, Eq. 8.1, 8.2), §8.4 (boundary rates FNB / FPB).

    Notes
    -----
    ``N_safe^k`` / ``N_unsafe^k`` of Eq. 8.1/8.2 are ``n_gt_safe`` / ``n_gt_unsafe``:
    cells classified by both maps (see the module docstring). The horizon for coverage
    is the GT-classified cells within ``radius``. A drop-off cell counts as detected
    when the estimate flags it DROP_OFF or POTENTIAL_DROP_OFF or calls it NON_GROUND
    (all keep the robot off it); its denominator is every GT drop-off cell in the
    horizon, classified by the estimate or not.
    """
    if center is None:
        if est.pose is not None:
            center = est.pose[:2]
        elif gt.pose is not None:
            center = gt.pose[:2]
        else:
            raise ValueError("score_frame: no center given and neither map has a pose")
    center = np.asarray(center, dtype=np.float64)[:2]
    edges = [(float(lo), float(hi)) for lo, hi in bands]

    ggrid = gt.grid
    e = est.crop_to(ggrid, fill=UNEXAMINED).labels  # est on the GT grid
    g = gt.labels
    eb = e & LABEL_MASK
    gb = g & LABEL_MASK

    dist = ggrid.distance_from(center)
    horizon_any = dist <= radius + 1e-9
    e_safe = (eb == 1) | (eb == 2)
    e_unsafe = eb == NON_GROUND
    g_safe = (gb == 1) | (gb == 2)
    g_unsafe = gb == NON_GROUND
    g_cls = g_safe | g_unsafe
    e_cls = e_safe | e_unsafe
    both = e_cls & g_cls & horizon_any
    bnd = boundary_mask(g_safe, g_unsafe) & both
    g_drop = ((g & DROP_OFF) != 0) & g_safe & horizon_any
    e_drop_hit = ((e & (DROP_OFF | POTENTIAL_DROP_OFF)) != 0) | e_unsafe

    masks = {
        "n_fp": both & e_unsafe & g_safe,
        "n_fn": both & e_safe & g_unsafe,
        "n_tp": both & e_unsafe & g_unsafe,
        "n_tn": both & e_safe & g_safe,
        "n_gt_safe": both & g_safe,
        "n_gt_unsafe": both & g_unsafe,
        "n_fpb": bnd & e_unsafe & g_safe,
        "n_fnb": bnd & e_safe & g_unsafe,
        "n_gt_safe_b": bnd & g_safe,
        "n_gt_unsafe_b": bnd & g_unsafe,
        "n_dropoff_gt": g_drop,
        "n_dropoff_hit": g_drop & e_drop_hit,
        "n_horizon": g_cls & horizon_any,
        "n_classified": g_cls & horizon_any & e_cls,
    }
    band = _band_index(dist, edges)
    nb = len(edges)
    counts = {k: int(np.count_nonzero(m)) for k, m in masks.items()}
    band_counts = [dict.fromkeys(COUNT_KEYS, 0) for _ in range(nb)]
    in_band = band >= 0
    for k, m in masks.items():
        per = np.bincount(band[m & in_band], minlength=nb)
        for b in range(nb):
            band_counts[b][k] = int(per[b])

    sel = horizon_any
    gi = np.minimum(gb[sel], N_LABELS - 1).astype(np.int64)
    ei = np.minimum(eb[sel], N_LABELS - 1).astype(np.int64)
    confusion = np.bincount(gi * N_LABELS + ei, minlength=N_LABELS * N_LABELS)
    return FrameScore(counts=counts, bands=band_counts, band_edges=edges,
                      confusion=confusion.reshape(N_LABELS, N_LABELS).astype(np.int64),
                      index=int(index))


def _sum_counts(dicts: Iterable[dict[str, int]]) -> dict[str, int]:
    out = dict.fromkeys(COUNT_KEYS, 0)
    for d in dicts:
        for k in COUNT_KEYS:
            out[k] += int(d.get(k, 0))
    return out


def aggregate(scores: Sequence[FrameScore]) -> dict[str, Any]:
    """Dataset-level metrics: counts summed over frames, then rates (Eq. 8.1, 8.2).

    Parameters
    ----------
    scores : sequence of FrameScore
        One per scored frame of one dataset (all with the same bands).

    Returns
    -------
    dict
        ``fn_rate, fp_rate, fnb_rate, fpb_rate, dropoff_recall, coverage`` (fractions,
        NaN where undefined), ``frames`` (number of scores), ``counts`` (the sums),
        ``bands`` (a list of ``{"lo", "hi", <rates>, "counts"}``), ``confusion``
        (``{"labels": [...], "matrix": 5x5 list}``, rows GT, columns estimate).

    References
    ----------
    Murarka 2009, Eq. 8.1 and 8.2 (sums over all frames k of a dataset).
    """
    scores = list(scores)
    counts = _sum_counts(s.counts for s in scores)
    out: dict[str, Any] = dict(rates_from_counts(counts))
    out["frames"] = len(scores)
    out["counts"] = counts
    edges = scores[0].band_edges if scores else [tuple(b) for b in DEFAULT_BANDS]
    bands = []
    for b, (lo, hi) in enumerate(edges):
        bc = _sum_counts(s.bands[b] for s in scores)
        bands.append({"lo": lo, "hi": hi, **rates_from_counts(bc), "counts": bc})
    out["bands"] = bands
    conf = np.zeros((N_LABELS, N_LABELS), dtype=np.int64)
    for s in scores:
        conf += s.confusion
    out["confusion"] = {"labels": [NAMES[i] for i in range(N_LABELS)],
                        "matrix": conf.tolist()}
    return out


RATE_KEYS: tuple[str, ...] = ("fn_rate", "fp_rate", "fnb_rate", "fpb_rate",
                              "dropoff_recall", "coverage")


def mean_std(per_dataset: Sequence[dict[str, Any]],
             keys: Sequence[str] = RATE_KEYS) -> dict[str, dict[str, float]]:
    """Mean and standard deviation over datasets of each rate (§8.2: "averaged across
    all five datasets ... the standard deviations are also computed").

    Parameters
    ----------
    per_dataset : sequence of dict
        :func:`aggregate` results, one per dataset.
    keys : sequence of str
        Rates to summarise.

    Returns
    -------
    dict
        ``{key: {"mean": m, "std": s, "n": n}}``; datasets where a rate is NaN (or
        ``None``) are left out of that rate; ``std`` is the population standard
        deviation (``ddof=0``), NaN when no dataset has the rate.

    Notes
    -----
    The dissertation does not say which standard deviation it uses; ``ddof=0`` is chosen.
    """
    out = {}
    for k in keys:
        vals = np.array([np.nan if d.get(k) is None else float(d[k]) for d in per_dataset],
                        dtype=np.float64)
        vals = vals[np.isfinite(vals)]
        if len(vals):
            out[k] = {"mean": float(vals.mean()), "std": float(vals.std()), "n": int(len(vals))}
        else:
            out[k] = {"mean": float("nan"), "std": float("nan"), "n": 0}
    return out


def jsonable(obj: Any) -> Any:
    """``obj`` with NaN / inf floats replaced by ``None`` and numpy scalars and arrays
    turned into Python types, so that ``json.dumps`` writes strict JSON."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        return v if np.isfinite(v) else None
    return obj
