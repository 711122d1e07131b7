"""Plane-based safety map (dissertation §6.3-6.4, Algorithm 2): the method ``pf``.

1. Height map (§6.1) and the traversable segments of Algorithm 1 (§6.2).
2. A least-squares plane ``z = b1 x + b2 y + b3`` per segment, fitted to the points of
   the segment's voxel columns (§6.3, Eq. 6.1; :mod:`safetymap.analysis.plane_fit`).
3. Algorithm 2 (:func:`label_segments`): steep planes NON_GROUND, small and thin
   segments UNKNOWN, then reachability from the robot's segment: a neighbouring
   segment is reachable when its plane and the current one agree within ``h_T`` at
   ``num_T`` or more boundary cells; reachable segments are LEVEL or INCLINED by
   slope, unreachable ones NON_GROUND.
4. Drop-off edges (criterion 1) and potential drop-off edges (modified criterion 2)
   on the boundary cells of safe segments (:mod:`safetymap.analysis.dropoffs`).
5. Optional island removal (§8.5).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from safetygrid import (
    DROP_OFF,
    INCLINED,
    LEVEL,
    NON_GROUND,
    POTENTIAL_DROP_OFF,
    UNEXAMINED,
    UNKNOWN,
    GridSpec,
    Plane,
    SafetyMap,
)
from safetymap.analysis.base import RobotLimits
from safetymap.analysis.common import (
    HALF_OFFSETS_4,
    OFFSETS_8,
    AnalysisInputError,
    check_angle,
    check_bool,
    check_count,
    check_pose,
    check_positive,
    clean_voxels,
    connected_labels,
    examined_mask,
    jsonable,
    pad,
    shifted_pairs,
)
from safetymap.analysis.dropoffs import drop_off_flags
from safetymap.analysis.edge_cells import edge_cells, points_below
from safetymap.analysis.edge_support import point_offsets, unsupported_edge_cells
from safetymap.analysis.free_space_edges import free_space_flags
from safetymap.analysis.frontier import apply_far_frontier, far_frontier, lower_ground_near
from safetymap.analysis.height_map import height_map
from safetymap.analysis.islands import remove_islands as _remove_islands
from safetymap.analysis.overhangs import overhang_cells
from safetymap.analysis.plane_fit import PlaneFits, fit_planes
from safetymap.analysis.segments import traversable_segments
from safetymap.analysis.steep_cells import steep_cells as _steep_cells
from safetymap.analysis.steep_cells import steep_edge_drop_offs
from safetymap.analysis.traversability import traversability_labels
from safetymap.model.base import OccupiedVoxels

#: Internal segment status "Safe" of Algorithm 2 (before LEVEL / INCLINED).
_SAFE = 15


@dataclass
class SegmentStats:
    """Per-segment cell counts of §6.4: ``size``, ``interior`` (all 8 neighbours in the
    grid and in the segment) and ``boundary`` (the rest), each ``(S,)`` int64."""

    size: np.ndarray
    interior: np.ndarray
    boundary: np.ndarray


def segment_stats(seg: np.ndarray, n_segments: int) -> SegmentStats:
    """Size, interior and boundary cell counts of every segment of ``seg`` ((ny, nx)
    int, -1 none). A cell next to the grid border is a boundary cell (it has fewer than
    8 neighbours)."""
    ny, nx = seg.shape
    padded = pad(seg, 1, -2)
    interior = seg >= 0
    for dy, dx in OFFSETS_8:
        interior &= padded[1 + dy:1 + dy + ny, 1 + dx:1 + dx + nx] == seg
    size = np.bincount(seg[seg >= 0], minlength=n_segments).astype(np.int64)
    inner = np.bincount(seg[interior], minlength=n_segments).astype(np.int64)
    return SegmentStats(size=size, interior=inner, boundary=size - inner)


def boundary_agreement(seg: np.ndarray, fits: PlaneFits, grid: GridSpec, *,
                       h_T: float, measured: np.ndarray | None = None,
                       local: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``num_RS`` of Algorithm 2 for every pair of neighbouring segments.

    Parameters
    ----------
    seg : (ny, nx) int ndarray
        Segment ids, -1 none.
    fits : PlaneFits
        One plane per segment.
    grid : GridSpec
    h_T : float, m
    measured : (ny, nx) float ndarray, m, optional
        Measured surface height per cell (NaN none). When given, a boundary cell of S
        compares R's plane with its *measured* height instead of S's plane height
        (where the measurement exists).
    local : bool
        With ``measured``: a boundary cell agrees when its measured surface and that of
        a 4-neighbour in the other segment differ by less than ``h_T`` (no planes,
        except where a measurement is missing).

    Returns
    -------
    a, b : (P,) int64 ndarrays
        Segment pairs (``a < b``), each once.
    num : (P,) int64 ndarray
        ``num_RS``: number of boundary cells whose heights agree within ``h_T`` (the
        larger side's count, see Notes).

    Notes
    -----
    Choice (the text leaves "neighbouring boundary cells ``c_RS``" open): the boundary
    cells of S that have a 4-neighbour in R, and those of R with a 4-neighbour in S;
    ``num_RS`` is the larger of the two sides' agreeing counts. Each side's count is
    about the width of the passage in cells (``num_T`` is the robot's width in cells),
    the result is symmetric, and taking the larger side tolerates a plane that is
    biased along its own edge (a floor segment that also holds the foot of a ramp
    disagrees with the ramp's plane on the ramp's side of the boundary).
    The heights are compared at each cell's centre (steps 14-16): with ``measured``
    None exactly as the text says (both planes); with ``measured`` the cell's own
    plane is replaced by its measured surface, which is what the planes should
    agree with. That variant is robust to a segment whose plane is a compromise of two
    surfaces (a floor segment holding the top 5 cm of a ramp is tilted) and to the
    distance-dependent bias of stereo readings, both of which make two well-connected
    planes differ by more than ``h_T`` along their boundary. With ``local`` no plane is
    used where both cells of an adjacent pair have measurements: a boundary cell agrees
    when the step to some 4-neighbour across the boundary is below ``h_T``.
    """
    S = int(len(fits))
    flat = seg.ravel()
    a, b = shifted_pairs(seg.shape, HALF_OFFSETS_4)
    la, lb = flat[a], flat[b]
    m = (la >= 0) & (lb >= 0) & (la != lb)
    a, b, la, lb = a[m], b[m], la[m], lb[m]
    cell = np.concatenate([a, b])
    own = np.concatenate([la, lb])
    other = np.concatenate([lb, la])
    if local:
        # compare the measured surfaces of the two cells of each 4-adjacent pair (the
        # planes only where a cell has no measurement)
        nbr = np.concatenate([b, a])
        mflat = np.asarray(measured, dtype=np.float64).ravel()
        xy_c = grid.cell_to_world(cell // grid.nx, cell % grid.nx)
        xy_n = grid.cell_to_world(nbr // grid.nx, nbr % grid.nx)
        hc = mflat[cell]
        hn = mflat[nbr]
        hc = np.where(np.isfinite(hc), hc, fits.height_at(own, xy_c[:, 0], xy_c[:, 1]))
        hn = np.where(np.isfinite(hn), hn, fits.height_at(other, xy_n[:, 0], xy_n[:, 1]))
        with np.errstate(invalid="ignore"):
            pair_ok = np.abs(hc - hn) < h_T
        key, inv = np.unique(cell * S + other, return_inverse=True)
        agree = np.bincount(inv.reshape(-1), weights=pair_ok, minlength=len(key)) > 0
        cell, other = key // S, key % S
        own = flat[cell]
    else:
        key = np.unique(cell * S + other)
        cell, other = key // S, key % S
        own = flat[cell]
        xy = grid.cell_to_world(cell // grid.nx, cell % grid.nx)
        h_own = fits.height_at(own, xy[:, 0], xy[:, 1])
        if measured is not None:
            hm = np.asarray(measured, dtype=np.float64).ravel()[cell]
            h_own = np.where(np.isfinite(hm), hm, h_own)
        h_other = fits.height_at(other, xy[:, 0], xy[:, 1])
        with np.errstate(invalid="ignore"):
            agree = np.abs(h_own - h_other) < h_T
    dkey = own * S + other
    all_keys = np.unique(dkey)
    good_keys, good_counts = np.unique(dkey[agree], return_counts=True)
    cnt = np.zeros(len(all_keys), dtype=np.int64)
    cnt[np.searchsorted(all_keys, good_keys)] = good_counts
    sa, sb = all_keys // S, all_keys % S
    rev = np.searchsorted(all_keys, sb * S + sa)
    rev = np.clip(rev, 0, max(len(all_keys) - 1, 0))
    has_rev = all_keys[rev] == sb * S + sa if len(all_keys) else np.zeros(0, dtype=bool)
    num = np.maximum(cnt, np.where(has_rev, cnt[rev], 0))
    once = sa < sb
    return sa[once], sb[once], num[once]


def label_segments(seg: np.ndarray, fits: PlaneFits, grid: GridSpec, robot_xy, robot_z: float,
                   *, theta_max: float, n_small: int = 6, r_thin: float = 0.1,
                   h_T: float = 0.05, num_T: int = 5,
                   theta_T: float = np.radians(3.0),
                   measured: np.ndarray | None = None,
                   local: bool = False, seeds=()) -> tuple[np.ndarray, int]:
    """Algorithm 2: label segments and their planes for connectivity and safety.

    Parameters
    ----------
    seg : (ny, nx) int ndarray
        Segment ids (Algorithm 1), -1 none.
    fits : PlaneFits
        One plane per segment.
    grid : GridSpec
    robot_xy : (2,) float, m
    robot_z : float, m
        z of the robot's ground contact.
    theta_max, theta_T : float, rad
    n_small, num_T : int
    r_thin, h_T : float (h_T in m)
    measured : (ny, nx) float ndarray, m, optional
        Measured surface heights for the boundary test (:func:`boundary_agreement`);
        None compares the two planes as the text does.
    local : bool
        With ``measured``: compare the measured surfaces of adjacent cells across the
        boundary (:func:`boundary_agreement` ``local``).
    seeds : sequence of (iy, ix)
        Further cells whose segments reachability also starts from (Algorithm 1's
        :attr:`~safetymap.analysis.segments.Segmentation.seed_cells`), if examinable
        and if their plane, extended to the robot's xy, is within ``h_T`` of the
        robot's z (the test of the nearest-segment rule below).

    Returns
    -------
    status : (S,) uint8 ndarray
        LEVEL, INCLINED, NON_GROUND or UNKNOWN per segment.
    start : int
        The segment reachability started from (-1: none found; then every segment
        that is neither small, thin nor steep is NON_GROUND).

    References
    ----------
    Murarka 2009, §6.4, Algorithm 2.

    Notes
    -----
    Steps 2-4 in the text's order (a small steep segment ends UNKNOWN); a segment whose
    plane could not be fitted is UNKNOWN too. Reachability only enters segments still
    "Unexamined" after steps 2-4. Start segment (step 6; a forward camera never sees
    the robot's own cell): the segment holding the robot's cell if it is examinable,
    else the nearest examinable segment whose plane, extended to the robot's xy, is
    within ``h_T`` of the robot's z. Reachability is solved as connected components of
    the graph "num_RS >= num_T", which is what the recursive list L_S computes.
    """
    S = len(fits)
    status = np.full(S, UNEXAMINED, dtype=np.uint8)
    if S == 0:
        return status, -1
    stats = segment_stats(seg, S)
    slope = fits.slope
    status[fits.ok & (slope > theta_max)] = NON_GROUND                 # step 2
    status[stats.size < n_small] = UNKNOWN                             # step 3
    status[stats.interior < r_thin * stats.boundary] = UNKNOWN         # step 4
    status[~fits.ok] = UNKNOWN
    valid = status == UNEXAMINED

    # Step 6: the start segment. ``under``: each plane's height gap to the robot's
    # contact point, extended to the robot's xy.
    c = np.where(fits.ok[:, None], fits.coeffs, 0.0)
    under = np.abs(c[:, 0] * robot_xy[0] + c[:, 1] * robot_xy[1] + c[:, 2] - robot_z)
    start = -1
    iy, ix = grid.world_to_cell(np.asarray(robot_xy, dtype=np.float64))
    if grid.contains_cell(iy, ix) and seg[int(iy), int(ix)] >= 0 and valid[seg[int(iy), int(ix)]]:
        start = int(seg[int(iy), int(ix)])
    else:
        d = grid.distance_from(robot_xy).ravel()
        flat = seg.ravel()
        inseg = flat >= 0
        dmin = np.full(S, np.inf)
        np.minimum.at(dmin, flat[inseg], d[inseg])
        cand = valid & (under <= h_T)
        if cand.any():
            start = int(np.flatnonzero(cand)[np.argmin(dmin[cand])])

    starts = [start] if start >= 0 else []
    for cy, cx in seeds:
        sid = int(seg[cy, cx])
        if sid >= 0 and valid[sid] and under[sid] <= h_T and sid not in starts:
            starts.append(sid)
    if start < 0 and starts:
        start = starts[0]

    # Steps 7-26: reachability over the boundary-agreement graph of examinable segments.
    if starts:
        a, b, num = boundary_agreement(seg, fits, grid, h_T=h_T, measured=measured,
                                       local=local and measured is not None)
        e = (num >= num_T) & valid[a] & valid[b]
        comp = connected_labels(S, a[e], b[e])
        status[valid & np.isin(comp, comp[starts])] = _SAFE
    status[status == UNEXAMINED] = NON_GROUND                          # step 27
    safe = status == _SAFE                                             # step 28
    status[safe & (slope > theta_T)] = INCLINED
    status[safe & ~(slope > theta_T)] = LEVEL
    return status, start


class PlaneAnalysis:
    """Safety analysis based on 3D planes (§6.3-6.4, Algorithm 2), ``"pf"``.

    Parameters
    ----------
    planning_radius : float, m
        ``R_plan``: cells farther from the robot are UNEXAMINED (default 4 m).
    w_T : int, voxels
        ``w_T`` of Algorithm 1 (default 1).
    theta_max : float, rad, optional
        ``theta_max``: steeper planes are NON_GROUND; default ``limits.max_slope``
        (10 deg).
    n_small : int
        ``n_small``: segments with fewer cells are UNKNOWN (default 6).
    r_thin : float
        ``r_thin``: segments with ``#interior < r_thin * #boundary`` are UNKNOWN (0.1).
    h_T : float, m, optional
        ``h_T``: largest traversable height step between planes; default
        ``limits.max_step`` (0.05 m).
    num_T : int
        ``num_T``: boundary cells that must agree for a segment to be reachable (5,
        the robot's width in cells).
    theta_T : float, rad, optional
        ``theta_T``: safe planes steeper than this are INCLINED, flatter LEVEL; default
        ``limits.level_slope`` (3 deg).
    mean_height : bool
        Mean-height variant of Algorithm 1 (§6.2).
    remove_islands : bool
        Island removal (§8.5).
    island_max_cells : int
        Largest island removed.
    robust_fit : bool
        Fit planes by Huber IRLS instead of plain least squares (extension).
    potential_drop_offs : bool
        Flag potential drop-off edges (modified criterion 2, §6.4). The dissertation
        omits them from Chapter 8's maps "to avoid cluttering"; here on by default.
    potential_radius : float, m
        How close lower cells must be for criterion 2 (default 1 m).
    boundary_heights : {"local", "measured", "planes"}
        Algorithm 2's boundary test (steps 13-19). ``"planes"``: the planes of S and R
        compared at each boundary cell, as the text says. ``"measured"``: R's plane
        against the boundary cell's measured surface. ``"local"`` (default): the
        measured surfaces of the two cells of each 4-adjacent pair across the
        boundary (see :func:`boundary_agreement`). With CS stereo the planes are biased
        by a few cm along their edges (a segment holding the top of a ramp with the
        floor tilts; stereo readings flatten a ramp with distance): ``"planes"`` then
        cut the floor-to-ramp link on aces-ramp (the ramp went NON_GROUND) and
        ``"measured"`` joined the floor beside nano-ramp's ramp to the ramp's side;
        ``"local"`` got both right.
    frontier_margin : int, cells
        Extension: safe cells within this many cells of the *far* frontier of the
        observed ground (an UNKNOWN neighbour farther from the robot) become
        NON_GROUND (:mod:`safetymap.analysis.frontier`), against stereo smearing the
        upper floor over a drop-off edge (default 2; 0 turns it off).
    frontier_radius : float, m
        With ``frontier_evidence``: how far lower ground is searched for.
    frontier_evidence : bool
        Only mark frontier cells that have lower ground (more than ``h_T + d
        tan(theta_max)`` lower, ``d`` the distance) measured within
        ``frontier_radius`` anywhere in the model, including beyond the planning
        radius: the frontier of a drop-off, not of the field of view.
    frontier_cone : float, rad
        Half-angle around the direction from the robot through the frontier cell in
        which that lower ground must lie (default pi/3, 60 deg; pi: any direction).
    frontier_inclined : bool
        Also apply the margin to INCLINED cells (default: LEVEL cells only; a ramp
        running down away from the robot beside lower ground kept losing its far
        end).
    edge_support : bool
        Extension: safe cells on the edge of the observed ground whose surface points
        crowd against one side, leaving most of the cell unsupported (a surface
        ending inside the cell, its last readings carried past its edge by range
        noise), become UNKNOWN (:mod:`safetymap.analysis.edge_support`).
    edge_min_offset : float, cells
        Mean offset of the surface points from the cell centre, away from an UNKNOWN
        neighbour, above which the cell is unsupported (0.25: covered less than half).
    edge_passes : int
        Peeling passes of the edge-support test.
    gap_seeds : bool
        Extension (on by default): Algorithm 1's second start cell beyond the camera's
        blind zone when the robot's own cell has data (docs/analysis.md "Footprint
        and the blind zone"); False: the dissertation's single start segment.
    gap_seed_evidence : bool
        Extension (on by default; issue 17): with ``gap_seeds`` and the pipeline's
        free-space record, the second start cell is never one whose straight line from
        the robot crosses a cell without data that rays passed through below the
        robot's ground minus ``h_T`` (within ``free_depth``, in ``free_min_frames``
        frames): such a gap was observed and holds no ground (a ditch seen on the
        approach), so the seed bridges only the unobserved blind zone
        (``traversable_segments(..., gap_blocked=)``). Needs the free-space record
        (``needs`` then holds ``"free_space"``); without it the seed is as before.
    free_space_edges : bool
        Extension: drop-off edges from free-space evidence
        (:mod:`safetymap.analysis.free_space_edges`): a safe cell whose surface has
        rays passing below it minus ``h_T`` in its own column or in non-ground cells
        within ``free_reach`` is a DROP_OFF edge. Needs the pipeline's free-space
        record (``needs`` then holds ``"free_space"``). On by default (``False`` is
        the dissertation's; off in ``paper``), chosen on ``urban-hazards-v1`` /
        ``mini-tune`` (20 scenes), cs+og+pf default, 320x240, exact poses, stride 1,
        code of commit 6af3bb6: misses per instance 0.481 -> 0.385 (within 1 cell:
        0.288 -> 0.212), hazard FN 26.0 -> 23.0 %, hazard FP 15.7 -> 18.4 %,
        drop-off recall within 3 m 37.0 -> 44.8 %; cell-level §8 FN / FP unchanged
        (31.9 / 6.7 %: the rule only adds flags).
    free_min_frames : int
        Frames with such a ray for a column to count.
    free_depth : float, m
        How far below ``h - h_T`` rays are looked for.
    free_reach : float, m
        Radius around a safe cell searched for non-ground cells with such rays.
    free_potential : bool
        With ``free_space_edges``: occlusion edges (rays grazing past a frontier cell
        through the band just below its surface) are POTENTIAL_DROP_OFF.
    free_safe_neighbours : bool
        With ``free_space_edges``: such rays in a *safe* 8-neighbour's column count
        too (an edge running through the neighbour cell).
    edge_cells : bool
        Extension (off by default: on ``urban-hazards-v1`` / ``mini-tune``, 320x240,
        exact poses, commit 6af3bb6, it left the misses per instance unchanged,
        0.481 / 0.288 within 1 cell alone and 0.385 / 0.212 with the free-space rule,
        while raising hazard FP 15.7 -> 16.3 % and 18.4 -> 19.0 %): cells a drop-off
        edge runs through (:mod:`safetymap.analysis.edge_cells`):
        a safe cell whose column also holds a lower surface (``edge_cell_points``
        points lower than its top by more than ``h_T``, or free-space rays below that)
        is NON_GROUND when its top surface covers less than half of it (offset above
        ``edge_cell_offset`` cells; its safe neighbours at the top's level get
        DROP_OFF), else DROP_OFF.
    edge_cell_points : int
        Lower points that show a lower surface in the column.
    edge_cell_offset : float, cells
        Top-surface offset above which the top covers less than half the cell.
    edge_cell_share : float
        Share of the column's points the lower points must be too.
    edge_cell_depth : float, m
        Lower points lie below the cell's surface by more than this (and ``h_T``):
        CS's vertical range noise at 3-4 m is about ``h_T``.
    overhang_evidence : bool
        Extension: overhangs from thin evidence (:mod:`safetymap.analysis.overhangs`):
        a safe cell with at least ``overhang_min_voxels`` model voxels of log-odds
        ``>= overhang_log_odds`` (below the occupancy threshold too) between
        ``overhang_min_height`` and the robot's height above its surface is
        NON_GROUND. Needs the model's weak evidence (``needs`` then holds
        ``"weak_voxels"``; OG only). On by default with ``overhang_free_check``
        (h11-overhang: mini-tune as below, main eadeff9: misses per instance 0.385 ->
        0.365, within 1 cell 0.212 -> 0.192, hazard FP 18.4 -> 18.6 %; the aces-ramp
        test passes, INCLINED share 0.802; docs/analysis.md); off in ``paper``.
        Earlier, without the check: on ``urban-hazards-v1`` /
        ``mini-tune`` (20 scenes), cs+og+pf default, 320x240, exact poses, stride 1,
        it lowered the misses (commit 6af3bb6, free-space rule off in both runs:
        misses per instance 0.481 -> 0.462, within 1 cell 0.288 -> 0.269, hazard FN
        26.0 -> 25.5 %, FP 15.7 -> 15.9 %; commit d240b24, free-space rule on:
        0.385 -> 0.365, 0.212 -> 0.192, FP 18.4 -> 18.6 %), but on by default it
        breaks the issue-5 acceptance test on aces-ramp (CS: INCLINED share of the
        classified ramp cells 0.802 -> 0.781, below the test's 0.8; 8 ramp cells under
        stray weak voxels; ``overhang_min_voxels=2`` 0.799, log-odds 20 0.792), so it
        stayed off (the test is not loosened). Those stray voxels are gross CS
        mismatches that rays pass through in ~30 frames: ``overhang_free_check``.
    overhang_free_check : bool
        With ``overhang_evidence``: a weak voxel counts only if some height bin of
        its column within 2 cm of its readings' mean height was passed through by
        rays in at most as many frames as the voxel has readings (the free-space
        record, extended up to the robot's height by the pipeline; needs then holds
        ``"free_space"``; :mod:`safetymap.analysis.overhangs`). True by default;
        False is the rule as first measured.
    overhang_log_odds : float
        Log-odds of weak evidence (10: one frame's ``incr1``; on ``mini-tune`` as
        above, with the free-space rule on, commit d240b24: misses per instance 0.365
        / 0.192 within 1 cell at 10, 0.385 / 0.192 at 20, 0.385 / 0.212 with the rule
        off).
    overhang_min_height : float, m
        Bottom of the band above the cell's surface.
    overhang_min_voxels : int
        Weak voxels in the band that make the cell NON_GROUND.
    steep_cells : bool
        Extension (off by default; off in ``paper``): a local plane per segment cell
        over ``(2 steep_window + 1)^2`` cells of the model's surface points
        (:mod:`safetymap.analysis.steep_cells`); cells whose local slope exceeds
        ``theta_max + steep_margin`` with an RMS residual of at most ``steep_max_rms``
        (and, with ``steep_grow``, the cells of their window on that plane) leave their
        segments before the planes are fitted and are NON_GROUND, so a platform reached
        only over such a ramp becomes unreachable in Algorithm 2; safe cells above a
        steep region that reaches a drop-off keep ``DROP_OFF``
        (:func:`~safetymap.analysis.steep_cells.steep_edge_drop_offs`). Against §6.2's
        bands cutting a ramp so that no segment's plane sees its slope (docs/analysis.md
        "Steep cells"). Off by default: on ``urban-hazards-v1`` / ``mini-tune``,
        320x240, stride 1, exact poses, default preset plus the rule, commit 55cfa1d,
        cs+og+pf misses 19 (±1 cell 10) -> 18 (9) of 52, hazard FN 22.5 -> 6.7 %, FP
        18.6 -> 19.2 % with ``steep_margin`` 1 deg (18 (9), FN 4.0 %, FP 23.2 % with
        the default 0 at commit da373c5, before the region-size test; exact+og+pf
        with 1 deg, 55cfa1d: 16 (7) -> 16 (6), FN 8.4 -> 8.2 %, FP 11.8 -> 11.9 %,
        ramp FN 60.2 -> 57.4 %: a 10.6 deg ramp is under the 11 deg test with exact
        depth), yet on it
        still fails the CI baseline (nano-ramp cell FP 9.12 -> 10.61 %, sidewalk-cars
        boundary FP 0.661 -> 0.699 with the 1 deg margin).
    steep_window : int, cells
        ``k``: half-width of the window (2: 0.5 m at 10 cm cells).
    steep_margin : float, rad
        Added to ``theta_max`` for the local test.
    steep_depth : float, m
        Only points within this of their column's top surface enter the fit.
    steep_max_rms : float, m
        Largest RMS residual of a steep window's points about its local plane.
    steep_max_dev : float, m
        Largest gap of the step test (``steep_step_test``) between the window's
        profile (or, with ``"columns"``, a column's mean point) and the local plane;
        with ``steep_grow`` also the grown cells' gap.
    steep_min_cells : int
        Fewest columns with points in the window.
    steep_grow : bool
        Also the window cells on a steep cell's plane (the ramp's ends).
    steep_step_test : {"profile", "columns"}
        ``"profile"`` (default): the window's columns binned by their position along
        the fitted gradient; every bin's mean residual within ``steep_max_dev`` and the
        profile fitting the plane ``steep_step_ratio`` times better than the best step
        between two levels (stereo noise per column averages out over a bin, a step's
        bend does not). ``"columns"``: every column's mean point within
        ``steep_max_dev`` (h15's test; CS column noise of 5-6 cm failed it on a
        10.6 deg ramp).
    steep_step_ratio : float
        With ``"profile"``: how many times smaller the plane's squared profile
        residual must be than the best step's.

    References
    ----------
    Murarka 2009, §6.3 (Eq. 6.1), §6.4 (Algorithm 2, drop-off criteria), §8.5.

    Notes
    -----
    Dissertation symbols map one to one onto the parameter names (``theta_max``,
    ``n_small``, ``r_thin``, ``h_T``, ``num_T``, ``theta_T``, ``w_T``); ``R_plan`` is
    ``planning_radius`` in metres. Angles are radians (SPEC §3).
    """

    name = "pf"

    def __init__(self, *, planning_radius: float = 4.0, w_T: int = 1,
                 theta_max: float | None = None, n_small: int = 6, r_thin: float = 0.1,
                 h_T: float | None = None, num_T: int = 5, theta_T: float | None = None,
                 mean_height: bool = False, remove_islands: bool = False,
                 island_max_cells: int = 4, robust_fit: bool = False,
                 potential_drop_offs: bool = True, potential_radius: float = 1.0,
                 boundary_heights: str = "local", frontier_margin: int = 2,
                 frontier_radius: float = 2.0, frontier_evidence: bool = True,
                 frontier_cone: float = np.pi / 3, frontier_inclined: bool = False,
                 edge_support: bool = True, edge_min_offset: float = 0.25,
                 edge_passes: int = 2, gap_seeds: bool = True,
                 gap_seed_evidence: bool = True,
                 free_space_edges: bool = True, free_min_frames: int = 2,
                 free_depth: float = 0.3, free_reach: float = 0.3,
                 free_potential: bool = True, free_safe_neighbours: bool = True,
                 edge_cells: bool = False, edge_cell_points: int = 2,
                 edge_cell_offset: float = 0.25, edge_cell_share: float = 0.25,
                 edge_cell_depth: float = 0.1,
                 overhang_evidence: bool = True,
                 overhang_log_odds: float = 10.0, overhang_min_height: float = 0.2,
                 overhang_min_voxels: int = 1, overhang_free_check: bool = True,
                 steep_cells: bool = False, steep_window: int = 2,
                 steep_margin: float = 0.0, steep_depth: float = 0.05,
                 steep_max_rms: float = 0.03, steep_max_dev: float = 0.02,
                 steep_min_cells: int = 13,
                 steep_grow: bool = True, steep_step_test: str = "profile",
                 steep_step_ratio: float = 2.0) -> None:
        self.planning_radius = check_positive("planning_radius", planning_radius)
        self.w_T = check_count("w_T", w_T)
        self.theta_max = None if theta_max is None else check_angle("theta_max", theta_max)
        self.n_small = check_count("n_small", n_small)
        self.r_thin = check_positive("r_thin", r_thin, allow_zero=True)
        self.h_T = None if h_T is None else check_positive("h_T", h_T)
        self.num_T = check_count("num_T", num_T, minimum=1)
        self.theta_T = None if theta_T is None else check_angle("theta_T", theta_T)
        self.mean_height = check_bool("mean_height", mean_height)
        self.remove_islands = check_bool("remove_islands", remove_islands)
        self.island_max_cells = check_count("island_max_cells", island_max_cells, minimum=1)
        self.robust_fit = check_bool("robust_fit", robust_fit)
        self.potential_drop_offs = check_bool("potential_drop_offs", potential_drop_offs)
        self.potential_radius = check_positive("potential_radius", potential_radius, allow_zero=True)
        if boundary_heights not in ("measured", "planes", "local"):
            raise AnalysisInputError("boundary_heights: must be 'measured', 'planes' or "
                                     f"'local', got {boundary_heights!r}")
        self.boundary_heights = boundary_heights
        self.frontier_margin = check_count("frontier_margin", frontier_margin)
        self.frontier_radius = check_positive("frontier_radius", frontier_radius)
        self.frontier_evidence = check_bool("frontier_evidence", frontier_evidence)
        self.frontier_inclined = check_bool("frontier_inclined", frontier_inclined)
        self.frontier_cone = check_positive("frontier_cone", frontier_cone, allow_zero=True)
        self.gap_seeds = check_bool("gap_seeds", gap_seeds)
        self.gap_seed_evidence = check_bool("gap_seed_evidence", gap_seed_evidence)
        if self.frontier_cone > np.pi:
            raise AnalysisInputError(f"frontier_cone: must be in [0, pi] rad, got {frontier_cone!r}")
        self.edge_support = check_bool("edge_support", edge_support)
        self.edge_min_offset = check_positive("edge_min_offset", edge_min_offset)
        if self.edge_min_offset >= 0.5:
            raise AnalysisInputError(f"edge_min_offset: must be < 0.5 cell, got {edge_min_offset!r}")
        self.edge_passes = check_count("edge_passes", edge_passes, minimum=1)
        self.free_space_edges = check_bool("free_space_edges", free_space_edges)
        self.free_min_frames = check_count("free_min_frames", free_min_frames, minimum=1)
        self.free_depth = check_positive("free_depth", free_depth)
        self.free_reach = check_positive("free_reach", free_reach, allow_zero=True)
        self.free_potential = check_bool("free_potential", free_potential)
        self.free_safe_neighbours = check_bool("free_safe_neighbours", free_safe_neighbours)
        self.edge_cells = check_bool("edge_cells", edge_cells)
        self.edge_cell_points = check_count("edge_cell_points", edge_cell_points, minimum=1)
        self.edge_cell_offset = check_positive("edge_cell_offset", edge_cell_offset)
        self.edge_cell_share = check_positive("edge_cell_share", edge_cell_share)
        self.edge_cell_depth = check_positive("edge_cell_depth", edge_cell_depth)
        if self.edge_cell_share > 1:
            raise AnalysisInputError(f"edge_cell_share: must be <= 1, got {edge_cell_share!r}")
        if self.edge_cell_offset >= 0.5:
            raise AnalysisInputError(f"edge_cell_offset: must be < 0.5 cell, got {edge_cell_offset!r}")
        self.overhang_evidence = check_bool("overhang_evidence", overhang_evidence)
        self.overhang_free_check = check_bool("overhang_free_check", overhang_free_check)
        self.overhang_log_odds = check_positive("overhang_log_odds", overhang_log_odds)
        self.overhang_min_height = check_positive("overhang_min_height", overhang_min_height)
        self.overhang_min_voxels = check_count("overhang_min_voxels", overhang_min_voxels,
                                               minimum=1)
        self.steep_cells = check_bool("steep_cells", steep_cells)
        self.steep_window = check_count("steep_window", steep_window, minimum=1)
        self.steep_margin = check_angle("steep_margin", steep_margin)
        self.steep_depth = check_positive("steep_depth", steep_depth)
        self.steep_max_rms = check_positive("steep_max_rms", steep_max_rms)
        self.steep_max_dev = check_positive("steep_max_dev", steep_max_dev)
        self.steep_min_cells = check_count("steep_min_cells", steep_min_cells, minimum=3)
        if self.steep_min_cells > (2 * self.steep_window + 1) ** 2:
            raise AnalysisInputError(f"steep_min_cells: must be at most the window's "
                                     f"{(2 * self.steep_window + 1) ** 2} cells, got "
                                     f"{steep_min_cells!r}")
        self.steep_grow = check_bool("steep_grow", steep_grow)
        if steep_step_test not in ("profile", "columns"):
            raise AnalysisInputError("steep_step_test: must be 'profile' or 'columns', got "
                                     f"{steep_step_test!r}")
        self.steep_step_test = steep_step_test
        self.steep_step_ratio = check_positive("steep_step_ratio", steep_step_ratio)

    @property
    def needs(self) -> frozenset[str]:
        """``{"free_space"}`` when a free-space rule is on (:data:`safetymap.registry.NEEDS`)."""
        free = (self.free_space_edges or (self.gap_seeds and self.gap_seed_evidence)
                or (self.overhang_evidence and self.overhang_free_check))
        return frozenset({"free_space"} if free else ()) | frozenset(
            {"weak_voxels"} if self.overhang_evidence else ())

    @property
    def free_space_radius(self) -> float:
        """Metres around the robot whose columns the free-space rule reads (the
        planning radius, the reach and one cell's diagonal): the pipeline records
        free space only there."""
        return self.planning_radius + self.free_reach + 0.15

    def resolved(self, limits: RobotLimits) -> dict:
        """All parameters with the robot-limit defaults filled in (radians, metres)."""
        return jsonable({
            "planning_radius": self.planning_radius, "w_T": self.w_T,
            "theta_max": limits.max_slope if self.theta_max is None else self.theta_max,
            "n_small": self.n_small, "r_thin": self.r_thin,
            "h_T": limits.max_step if self.h_T is None else self.h_T,
            "num_T": self.num_T,
            "theta_T": limits.level_slope if self.theta_T is None else self.theta_T,
            "mean_height": self.mean_height, "remove_islands": self.remove_islands,
            "island_max_cells": self.island_max_cells, "robust_fit": self.robust_fit,
            "potential_drop_offs": self.potential_drop_offs,
            "potential_radius": self.potential_radius,
            "boundary_heights": self.boundary_heights,
            "frontier_margin": self.frontier_margin,
            "frontier_radius": self.frontier_radius,
            "frontier_evidence": self.frontier_evidence,
            "frontier_cone": self.frontier_cone,
            "frontier_inclined": self.frontier_inclined,
            "edge_support": self.edge_support, "edge_min_offset": self.edge_min_offset,
            "edge_passes": self.edge_passes, "gap_seeds": self.gap_seeds,
            "gap_seed_evidence": self.gap_seed_evidence,
            "free_space_edges": self.free_space_edges,
            "free_min_frames": self.free_min_frames, "free_depth": self.free_depth,
            "free_reach": self.free_reach, "free_potential": self.free_potential,
            "free_safe_neighbours": self.free_safe_neighbours,
            "edge_cells": self.edge_cells, "edge_cell_points": self.edge_cell_points,
            "edge_cell_offset": self.edge_cell_offset, "edge_cell_share": self.edge_cell_share,
            "edge_cell_depth": self.edge_cell_depth,
            "overhang_evidence": self.overhang_evidence,
            "overhang_log_odds": self.overhang_log_odds,
            "overhang_min_height": self.overhang_min_height,
            "overhang_min_voxels": self.overhang_min_voxels,
            "overhang_free_check": self.overhang_free_check,
            "steep_cells": self.steep_cells, "steep_window": self.steep_window,
            "steep_margin": self.steep_margin, "steep_depth": self.steep_depth,
            "steep_max_rms": self.steep_max_rms, "steep_max_dev": self.steep_max_dev,
            "steep_min_cells": self.steep_min_cells,
            "steep_grow": self.steep_grow, "steep_step_test": self.steep_step_test,
            "steep_step_ratio": self.steep_step_ratio,
        })

    def __call__(self, voxels: OccupiedVoxels, pose, grid: GridSpec,
                 limits: RobotLimits | None = None, *, free_space=None,
                 weak_voxels=None) -> SafetyMap:
        """Label ``grid`` from ``voxels`` for a robot at ``pose``.

        Parameters
        ----------
        voxels : OccupiedVoxels
            Model snapshot, metres, world frame.
        pose : (6,) float
            Robot pose ``(x, y, z, roll, pitch, yaw)``; z is the ground contact.
        grid : GridSpec
            Output grid (a window of the scene lattice).
        limits : RobotLimits, optional
            Robot height, ``max_step`` (h_T), ``max_slope`` (theta_max),
            ``level_slope`` (theta_T); defaults :class:`RobotLimits()`.
        free_space : safetymap.model.free_space.FreeSpaceMap, optional
            Free-space counts on ``grid`` (used by ``free_space_edges``; without it
            that rule does nothing).
        weak_voxels : (M, 3) float ndarray or tuple, optional, metres, world
            Centres of the model's voxels with weak evidence, or ``(centres,
            readings, reading_z)`` (:meth:`OccupancyGrid.evidence_readings`, for
            ``overhang_free_check``) (used by ``overhang_evidence``; without it that
            rule does nothing).

        Returns
        -------
        SafetyMap
            ``method="pf"``; ``height`` = plane height at the cell centre on segment
            cells, the measured top surface elsewhere (m, NaN none); ``slope`` = plane
            slope on segment cells (rad); ``segment`` = segment id (-1 none);
            ``planes`` = the fitted planes of the LEVEL / INCLINED / NON_GROUND
            segments (``name="segment_<id>"``).
        """
        limits = limits or RobotLimits()
        p = self.resolved(limits)
        pose = check_pose(pose)
        vox = clean_voxels(voxels)
        examined = examined_mask(grid, pose[:2], self.planning_radius)
        # the whole window's height map (the far-frontier evidence also looks beyond
        # the planning radius), and the examined part that the algorithms work on
        every = height_map(vox, grid, max_z=pose[2] + limits.height)
        hm = every.restricted(examined)
        w_g = int(hm.z_index(pose[2]))
        blocked = None
        if self.gap_seeds and self.gap_seed_evidence and free_space is not None:
            # cells without data that rays crossed below the robot's level: seen, no ground
            # (NaN on cells with data: passes_below skips them, the mask drops them)
            level = np.where(hm.has_data, np.nan, float(pose[2]) - p["h_T"])
            blocked = ~hm.has_data & (free_space.passes_below(level, self.free_depth)
                                      >= self.free_min_frames)
        segs = traversable_segments(hm, pose[:2], w_g, w_T=self.w_T,
                                    mean_height=self.mean_height, theta_max=p["theta_max"],
                                    seed_across_gaps=self.gap_seeds,
                                    min_seed_cells=self.n_small, gap_blocked=blocked)
        labels = traversability_labels(hm, segs, examined)
        S = segs.n_segments
        seg = segs.labels
        steep = None
        if self.steep_cells and S:
            # cells on surfaces steeper than theta_max, whatever band they fall in:
            # out of their segments before the planes and Algorithm 2
            steep, local = _steep_cells(
                vox.points, hm.point_cell, hm.surface_z, grid, candidates=seg >= 0,
                theta=p["theta_max"] + self.steep_margin, window=self.steep_window,
                depth=self.steep_depth, max_rms=self.steep_max_rms, max_dev=self.steep_max_dev,
                min_cells=self.steep_min_cells, grow=self.steep_grow,
                step_test=self.steep_step_test, min_step_ratio=self.steep_step_ratio)
            seg = np.where(steep, -1, seg)
            labels[steep] = NON_GROUND
        flat_seg = seg.ravel()
        point_seg = np.where(hm.point_cell >= 0, flat_seg[np.maximum(hm.point_cell, 0)], -1)
        fits = fit_planes(vox.points, point_seg, S, robust=self.robust_fit, reference=pose[:2])
        measured = np.where(hm.has_data, hm.surface_z, np.nan)
        status, _ = label_segments(
            seg, fits, grid, pose[:2], float(pose[2]), theta_max=p["theta_max"],
            n_small=self.n_small, r_thin=self.r_thin, h_T=p["h_T"], num_T=self.num_T,
            theta_T=p["theta_T"],
            measured=None if self.boundary_heights == "planes" else measured,
            local=self.boundary_heights == "local", seeds=segs.seed_cells)
        inseg = seg >= 0
        labels[inseg] = status[seg[inseg]]

        X, Y = grid.cell_centers()
        height = np.where(hm.has_data, hm.surface_z, np.nan)
        slope = np.full(grid.shape, np.nan)
        if S:
            sid = np.maximum(seg, 0)
            c = fits.coeffs[sid]
            plane_h = c[..., 0] * X + c[..., 1] * Y + c[..., 2]
            on_plane = inseg & fits.ok[sid]
            safe_cells = on_plane & ((labels == LEVEL) | (labels == INCLINED))
            height[safe_cells] = plane_h[safe_cells]
            slope[on_plane] = fits.slope[sid][on_plane]
        if steep is not None:
            slope[steep] = local.slope[steep]           # the local plane's (NaN: grown)

        if self.edge_support or self.edge_cells:
            dx, dy, _ = point_offsets(vox.points, hm.point_cell, hm.surface_z, grid,
                                      depth=hm.voxel_size)
        if self.edge_support:
            bare = unsupported_edge_cells(labels, dx, dy, min_offset=self.edge_min_offset,
                                          passes=self.edge_passes)
            labels[bare] = UNKNOWN
            height[bare] = np.nan
        if self.remove_islands:
            cleaned = _remove_islands(labels, max_cells=self.island_max_cells)
            height[cleaned != labels] = np.nan      # re-labelled cells carry no surface
            measured[cleaned != labels] = np.nan
            labels = cleaned
        if self.frontier_margin:
            band = far_frontier(labels, grid, pose[:2], margin=self.frontier_margin)
            if not self.frontier_inclined:
                band &= labels == LEVEL
            if self.frontier_evidence and band.any():
                # lower ground seen anywhere in the model's window, also beyond the
                # planning radius (evidence only; those cells stay UNEXAMINED)
                seen = np.where(every.has_data, every.surface_z, np.nan)
                band &= lower_ground_near(band, measured, seen, radius=self.frontier_radius,
                                          resolution=grid.resolution, h_T=p["h_T"],
                                          theta_max=p["theta_max"], grid=grid,
                                          robot_xy=pose[:2], cone=self.frontier_cone)
            labels = apply_far_frontier(labels, band)
            height[band] = np.nan
        edge_drop = None
        if self.edge_cells:
            fb = None
            if self.free_space_edges and free_space is not None:
                fb = free_space.passes_below(height - p["h_T"], self.free_depth)
            # lower than the cell's fitted surface (plane height on safe cells): a stray
            # reading above a floor cell makes its measured top, not a lower surface
            lower, edge_drop = edge_cells(
                labels, height, points_below(vox.points, hm.point_cell, height,
                                             h_T=max(p["h_T"], self.edge_cell_depth)),
                dx, dy, h_T=p["h_T"], min_points=self.edge_cell_points,
                min_offset=self.edge_cell_offset, free_below=fb,
                min_frames=self.free_min_frames, n_points=hm.n_points,
                min_share=self.edge_cell_share)
            labels[lower] = NON_GROUND
            height[lower] = np.nan
            edge_drop &= ~lower
        if self.overhang_evidence and weak_voxels is not None:
            # (M, 3) centres, or (centres, readings, reading_z) for the free-space check
            wv, nread, rz = (weak_voxels if isinstance(weak_voxels, tuple)
                             else (weak_voxels, None, None))
            over = overhang_cells(wv, grid, labels, measured,
                                  max_z=float(pose[2]) + limits.height,
                                  robot_height=limits.height,
                                  min_height=self.overhang_min_height,
                                  min_voxels=self.overhang_min_voxels,
                                  free_space=free_space if self.overhang_free_check else None,
                                  readings=nread, reading_z=rz)
            labels[over] = NON_GROUND
            height[over] = np.nan
            if edge_drop is not None:
                edge_drop &= ~over
        flags = drop_off_flags(labels, measured, seg, h_T=p["h_T"], resolution=grid.resolution,
                               potential=self.potential_drop_offs,
                               potential_radius=self.potential_radius, theta_max=p["theta_max"])
        if self.free_space_edges and free_space is not None:
            ff = free_space_flags(labels, measured, free_space, h_T=p["h_T"],
                                  min_frames=self.free_min_frames, depth=self.free_depth,
                                  reach=self.free_reach, potential=self.free_potential,
                                  safe_neighbours=self.free_safe_neighbours)
            # a free-space drop-off overrides a potential flag of criterion 2
            flags = np.where(ff & DROP_OFF, (flags & np.uint8(0xFF ^ POTENTIAL_DROP_OFF)) | DROP_OFF,
                             np.where(flags == 0, ff, flags)).astype(np.uint8)
        if edge_drop is not None:
            flags[edge_drop] = (flags[edge_drop] & np.uint8(0xFF ^ POTENTIAL_DROP_OFF)) | DROP_OFF
        if steep is not None and steep.any():
            # a drop-off edge smeared into a slope: the drop-off rules run once more with
            # the steep cells as safe ground; a safe cell above a flagged steep region
            # is the edge's higher side
            virtual = np.where(steep & (labels == NON_GROUND), LEVEL, labels).astype(np.uint8)
            vdrop = drop_off_flags(virtual, measured, seg, h_T=p["h_T"],
                                   resolution=grid.resolution, potential=False) & DROP_OFF
            if self.free_space_edges and free_space is not None:
                vdrop |= free_space_flags(virtual, measured, free_space, h_T=p["h_T"],
                                          min_frames=self.free_min_frames,
                                          depth=self.free_depth, reach=self.free_reach,
                                          potential=False,
                                          safe_neighbours=self.free_safe_neighbours) & DROP_OFF
            sd = steep_edge_drop_offs((labels == LEVEL) | (labels == INCLINED), measured,
                                      steep & (labels == NON_GROUND), vdrop > 0,
                                      h_T=p["h_T"])
            flags[sd] = (flags[sd] & np.uint8(0xFF ^ POTENTIAL_DROP_OFF)) | DROP_OFF
        labels = labels | flags

        planes = []
        if S:
            cells = np.flatnonzero(inseg)
            order = cells[np.argsort(flat_seg[cells], kind="stable")]
            counts = np.bincount(flat_seg[cells], minlength=S)
            for s, chunk in enumerate(np.split(order, np.cumsum(counts)[:-1])):
                if not fits.ok[s] or status[s] == UNKNOWN:
                    continue
                planes.append(Plane(coeffs=tuple(float(v) for v in fits.coeffs[s]),
                                    label=int(status[s]),
                                    cells=np.stack([chunk // grid.nx, chunk % grid.nx], axis=1),
                                    name=f"segment_{s}"))
        return SafetyMap(labels=labels, origin=grid.origin, resolution=grid.resolution,
                         pose=pose, method=self.name, params=p, height=height, slope=slope,
                         segment=seg.copy(), planes=planes)
