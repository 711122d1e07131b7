"""Eq. 4.12-4.14 data term, segment adjacency and alpha-expansion (§4.3.1 vi)."""

import itertools

import numpy as np
import pytest

from safetymap.stereo.graph_cuts import (
    SegmentGraph,
    SparseCosts,
    alpha_expansion,
    energy,
    matching_costs,
    segment_adjacency,
)


def test_segment_adjacency_hand_checked():
    seg = np.array([[0, 0, 1, 1],
                    [0, 0, 1, 1],
                    [2, 2, 2, 2]])
    g = segment_adjacency(seg)
    pairs = {(int(i), int(j)): float(L) for i, j, L in zip(g.i, g.j, g.length, strict=True)}
    # 0 -> 1: pixels (0,1), (1,1) ; 1 -> 0: (0,2), (1,2)      => mean 2
    # 0 -> 2: (1,0), (1,1) ; 2 -> 0: (2,0), (2,1), (2,2)       => mean 2.5
    # 1 -> 2: (1,2), (1,3) ; 2 -> 1: (2,1), (2,2), (2,3)       => mean 2.5
    assert pairs == {(0, 1): 2.0, (0, 2): 2.5, (1, 2): 2.5}
    assert g.n == 3
    indptr, nb = g.neighbours()
    assert sorted(nb[indptr[0]:indptr[1]].tolist()) == [1, 2]
    one = segment_adjacency(np.zeros((3, 3), np.int64))
    assert one.i.size == 0


def _sparse(n, m, rng, density=0.7):
    rows, labs, costs = [], [], []
    for s in range(n):
        ls = np.flatnonzero(rng.random(m) < density)
        if ls.size == 0:
            ls = np.array([rng.integers(m)])
        rows += [s] * ls.size
        labs += ls.tolist()
        costs += rng.uniform(0, 100, ls.size).tolist()
    rows = np.array(rows)
    indptr = np.concatenate([[0], np.cumsum(np.bincount(rows, minlength=n))])
    return SparseCosts(indptr, np.array(labs), np.array(costs))


def _grid_graph(ny, nx, rng):
    i, j = [], []
    for y in range(ny):
        for x in range(nx):
            s = y * nx + x
            if x + 1 < nx:
                i.append(s)
                j.append(s + 1)
            if y + 1 < ny:
                i.append(s)
                j.append(s + nx)
    return SegmentGraph(np.array(i), np.array(j), rng.uniform(0.5, 3, len(i)), ny * nx)


@pytest.mark.parametrize("seed", range(5))
def test_alpha_expansion_never_raises_the_energy(seed):
    rng = np.random.default_rng(seed)
    costs = _sparse(30, 6, rng)
    graph = _grid_graph(5, 6, rng)
    f0 = costs.argmin()
    e0 = energy(f0, costs, graph, 30.0)
    exact = [e0]

    def check(alpha, f, e):            # after every expansion move: recompute Eq. 4.13
        exact.append(energy(f, costs, graph, 30.0))
        assert exact[-1] == pytest.approx(e, rel=1e-12, abs=1e-9)

    res = alpha_expansion(costs, graph, smoothness=30.0, callback=check)
    assert len(exact) == len(res.history) > 6
    assert np.all(np.diff(exact) <= 1e-9)                   # never up, move by move
    h = np.array(res.history)
    assert h[0] == pytest.approx(e0)
    assert np.all(np.diff(h) <= 1e-9 * max(1.0, abs(e0)))   # per move: never up
    assert res.energy < e0                                   # and it does go down
    assert res.energy == pytest.approx(energy(res.labelling, costs, graph, 30.0))
    assert h[-1] == pytest.approx(res.energy)
    # a local minimum: no single expansion of any label improves (checked by brute
    # force on the labels of each segment one at a time is weaker; rerun instead)
    again = alpha_expansion(costs, graph, smoothness=30.0, init=res.labelling)
    assert again.energy == pytest.approx(res.energy)
    # every segment keeps a listed candidate
    assert np.isfinite(costs.cost_of(res.labelling)).all()


def test_alpha_expansion_reaches_brute_force_optimum_on_a_tiny_problem():
    rng = np.random.default_rng(7)
    costs = _sparse(6, 3, rng, density=1.0)
    graph = _grid_graph(2, 3, rng)
    best = min(energy(np.array(f), costs, graph, 30.0)
               for f in itertools.product(range(3), repeat=6))
    res = alpha_expansion(costs, graph, smoothness=30.0)
    # alpha-expansion is within 2x of the optimum for Potts; on 6 nodes it finds it
    assert res.energy <= 2 * best + 1e-9
    assert res.energy == pytest.approx(best)


def test_strong_smoothness_gives_one_label_zero_gives_argmin():
    rng = np.random.default_rng(2)
    costs = _sparse(12, 4, rng, density=1.0)
    graph = _grid_graph(3, 4, rng)
    res0 = alpha_expansion(costs, graph, smoothness=0.0)
    np.testing.assert_array_equal(res0.labelling, costs.argmin())
    res = alpha_expansion(costs, graph, smoothness=1e6)
    assert np.unique(res.labelling).size == 1


def test_argmin_is_eq_4_14():
    c = SparseCosts(np.array([0, 2, 3, 3]), np.array([0, 2, 1]), np.array([5.0, 1.0, 9.0]))
    np.testing.assert_array_equal(c.argmin(), [2, 1, -1])
    np.testing.assert_array_equal(c.cost_of(np.array([0, 1, 0])), [5.0, 9.0, np.inf])


def test_matching_costs_against_direct_sum():
    rng = np.random.default_rng(4)
    h, w = 6, 20
    left = rng.integers(0, 256, (h, w, 3)).astype(np.uint8)
    right = rng.integers(0, 256, (h, w, 3)).astype(np.uint8)
    seg = np.zeros((h, w), np.int64)
    seg[:, 10:] = 1
    planes = np.array([[0.0, 0.0, 2.0], [0.0, 0.0, 3.5], [0.1, 0.0, 1.0]])
    indptr = np.array([0, 2, 3])
    labels = np.array([0, 1, 2])
    trunc = 200.0
    sc = matching_costs(seg, left, right, planes, indptr, labels, truncation=trunc)

    def direct(s, p):
        tot = 0.0
        for r in range(h):
            for c in range(w):
                if seg[r, c] != s:
                    continue
                d = planes[p, 0] * c + planes[p, 1] * r + planes[p, 2]
                x = c - d
                if d < 0 or x < 0 or x > w - 1:
                    tot += trunc
                    continue
                x0 = min(int(np.floor(x)), w - 2)
                t = x - x0
                v = (1 - t) * right[r, x0].astype(float) + t * right[r, x0 + 1]
                tot += min(np.abs(left[r, c].astype(float) - v).sum(), trunc)
        return tot

    expect = [direct(0, 0), direct(0, 1), direct(1, 2)]
    np.testing.assert_allclose(sc.costs, expect, rtol=1e-5)


# ------------------------------------------------------------------ bit-exact references
# The compiled kernels visit pixels by segment runs and keep sums in registers; these
# plain-Python references do the per-pixel loop in raster order, so equality (not
# closeness) shows the reorganisation changed no floating-point result.
def _reference_costs(seg, left, right, planes, indptr, labels, trunc, oov):
    L = np.asarray(left, dtype=np.float64).reshape(*seg.shape, -1)
    R = np.asarray(right, dtype=np.float64).reshape(*seg.shape, -1)
    h, w = seg.shape
    out = [0.0] * len(labels)
    for r in range(h):
        for c in range(w):
            s = int(seg[r, c])
            if s < 0:
                continue
            for k in range(indptr[s], indptr[s + 1]):
                a1, a2, a3 = (float(v) for v in planes[labels[k]])
                d = a1 * c + a2 * r + a3
                x = c - d
                if not (d >= 0.0) or x < 0.0 or x > w - 1:
                    out[k] += oov
                    continue
                x0 = min(int(x), w - 2)
                t = x - x0
                diff = 0.0
                for ch in range(L.shape[2]):
                    diff += abs(L[r, c, ch] - ((1.0 - t) * R[r, x0, ch] + t * R[r, x0 + 1, ch]))
                out[k] += diff if diff < trunc else trunc
    return np.array(out)


@pytest.mark.parametrize("channels", [3, 1])
def test_matching_costs_bit_identical_to_per_pixel_loop(channels):
    rng = np.random.default_rng(11)
    h, w = 14, 37
    shape = (h, w, 3) if channels == 3 else (h, w)
    left = rng.integers(0, 256, shape).astype(np.uint8)
    right = rng.integers(0, 256, shape).astype(np.uint8)
    seg = (np.arange(w)[None, :] // 6 + 3 * (np.arange(h)[:, None] // 5)).astype(np.int64)
    seg[2, 3] = -1                                   # an ignored pixel
    n = int(seg.max()) + 1
    planes = np.column_stack([rng.uniform(-0.2, 0.2, 9), rng.uniform(-0.1, 0.1, 9),
                              rng.uniform(-3, 25, 9)])
    rows = [np.sort(rng.choice(9, rng.integers(1, 5), replace=False)) for _ in range(n)]
    indptr = np.concatenate([[0], np.cumsum([len(x) for x in rows])])
    labels = np.concatenate(rows)
    sc = matching_costs(seg, left, right, planes, indptr, labels, truncation=60.0,
                        out_of_view_cost=20.0)
    ref = _reference_costs(seg, left, right, planes, indptr, labels, 60.0, 20.0)
    assert np.array_equal(sc.costs, ref)


def test_matching_costs_in_view_runs_bit_identical_at_the_limits():
    """Long runs whose ends sit exactly on the view limits (match at column 0 or
    W - 1, disparity 0) and runs just inside them: the in-view shortcut must give the
    per-pixel loop's sums."""
    rng = np.random.default_rng(12)
    h, w = 9, 60
    left = rng.integers(0, 256, (h, w, 3)).astype(np.uint8)
    right = rng.integers(0, 256, (h, w, 3)).astype(np.uint8)
    # two runs per row: columns 0-19 and 20-59
    seg = (np.arange(w)[None, :] >= 20).astype(np.int64) + 2 * np.arange(h)[:, None]
    n = int(seg.max()) + 1
    planes = np.array([[0.0, 0.0, 0.0],          # d = 0 everywhere (in view, d on the limit)
                       [0.0, 0.0, 20.0],         # x = 0 at the first column of the 2nd run
                       [0.0, 0.0, -1e-13],       # d just below 0
                       [0.5, 0.0, 0.0],          # x = c / 2
                       [0.0, 0.0, 1e-10],        # d just above 0
                       [0.0, 0.1, 3.0],          # depends on the row
                       [-1.0, 0.0, -59.0],       # d < 0 everywhere
                       [1.0 - 1e-9, 0.0, 0.0]])  # x ~ 1e-9 c, just inside at c > 0
    labels = np.tile(np.arange(len(planes)), n)
    indptr = np.arange(n + 1) * len(planes)
    sc = matching_costs(seg, left, right, planes, indptr, labels, truncation=60.0,
                        out_of_view_cost=20.0)
    ref = _reference_costs(seg, left, right, planes, indptr, labels, 60.0, 20.0)
    assert np.array_equal(sc.costs, ref)
    # the in-view shortcut decides from the two ends only when they are inside by the margin
    from safetymap.stereo.graph_cuts import _run_in_view

    assert _run_in_view(0.0, 0.0, 5.0, 0, 10, 40, w, h)
    assert not _run_in_view(0.0, 0.0, 20.0, 0, 20, 40, w, h)     # x = 0 at the start
    assert not _run_in_view(0.0, 0.0, 0.0, 0, 0, 40, w, h)       # d = 0


def test_segment_adjacency_equals_unique_count_reference():
    rng = np.random.default_rng(3)
    seg = rng.integers(0, 7, (9, 11)).astype(np.int64)
    seg = np.unique(seg, return_inverse=True)[1].reshape(seg.shape)
    g = segment_adjacency(seg)
    h, w = seg.shape
    pairs = {}
    for r in range(h):
        for c in range(w):
            seen = set()
            for dr in (-1, 0, 1):
                for dc in (-1, 0, 1):
                    r2, c2 = r + dr, c + dc
                    if (dr or dc) and 0 <= r2 < h and 0 <= c2 < w and seg[r2, c2] != seg[r, c]:
                        seen.add(int(seg[r2, c2]))
            for t in seen:
                key = (min(int(seg[r, c]), t), max(int(seg[r, c]), t))
                pairs[key] = pairs.get(key, 0) + 1
    keys = sorted(pairs)
    np.testing.assert_array_equal(g.i, [k[0] for k in keys])
    np.testing.assert_array_equal(g.j, [k[1] for k in keys])
    assert np.array_equal(g.length, np.array([pairs[k] / 2.0 for k in keys]))


def test_argmin_ties_go_to_the_first_listed_plane():
    c = SparseCosts(np.array([0, 3]), np.array([1, 4, 6]), np.array([2.0, 1.0, 1.0]))
    np.testing.assert_array_equal(c.argmin(), [4])


def test_callback_and_compiled_sweeps_give_the_same_result():
    rng = np.random.default_rng(5)
    costs = _sparse(40, 7, rng)
    graph = _grid_graph(5, 8, rng)
    fast = alpha_expansion(costs, graph, smoothness=30.0, max_sweeps=4)
    seen = []
    slow = alpha_expansion(costs, graph, smoothness=30.0, max_sweeps=4,
                           callback=lambda a, f, e: seen.append(e))
    np.testing.assert_array_equal(fast.labelling, slow.labelling)
    assert fast.history == slow.history and fast.sweeps == slow.sweeps
    assert seen == slow.history[1:]


def test_stable_counting_argsort_equals_numpy_stable_argsort():
    """The counting sort used for the expansion's label and edge groupings is
    np.argsort(kind="stable"), with CSR pointers of each key's run."""
    from safetymap.stereo.graph_cuts import _group_by_key, _stable_argsort

    rng = np.random.default_rng(13)
    for size, nkeys in ((0, 3), (1, 1), (500, 4), (3000, 700), (20000, 64)):
        keys = rng.integers(0, nkeys, size)
        order, ptr = _stable_argsort(keys, nkeys)
        assert np.array_equal(order, np.argsort(keys, kind="stable"))
        assert np.array_equal(ptr, np.concatenate([[0], np.cumsum(np.bincount(keys, minlength=nkeys))]))
    # the checked wrapper: runs for keys above nkeys too (as bincount's minlength)
    keys = rng.integers(0, 50, 300)
    order, ptr = _group_by_key(keys, 10)
    assert np.array_equal(order, np.argsort(keys, kind="stable"))
    assert np.array_equal(ptr, np.concatenate([[0], np.cumsum(np.bincount(keys, minlength=10))]))
    with pytest.raises(ValueError):
        _group_by_key(np.array([3, -1]), 5)
