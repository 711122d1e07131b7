"""Tests of the data association 3D model (DA, dissertation §5.1)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from safetygrid import InputError
from safetygrid.camera import Intrinsics, mount_matrix, pose_to_matrix
from safetymap.geometry import frame_readings
from safetymap.model.base import FrameReadings, Model3D
from safetymap.model.data_association import (
    DataAssociation,
    kalman_update,
    mahalanobis_sq,
    sym3_inverse,
)


def _readings(points, sigma=0.01, colors=None, origin=(0.0, 0.0, 1.0), covs=None, **kw):
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if covs is None:
        covs = np.broadcast_to(np.eye(3) * sigma ** 2, (len(pts), 3, 3)).copy()
    col = None if colors is None else np.asarray(colors, dtype=np.uint8).reshape(-1, 3)
    return FrameReadings(points=pts, origin=np.asarray(origin, float), covariances=covs,
                         colors=col, **kw)


def _da(**kw) -> DataAssociation:
    kw.setdefault("stride", 1)
    return DataAssociation(**kw)


def floor_disparity(intr: Intrinsics, T: np.ndarray, floor_z: float = 0.0) -> np.ndarray:
    """Exact disparity (pixels) of the plane z = floor_z seen by the camera T_world_camera;
    0 where the ray misses it."""
    r, c = np.mgrid[0:intr.height, 0:intr.width].astype(np.float64)
    ray = np.stack([np.full_like(r, intr.fx), intr.cx - c, (intr.cy - r) * intr.fx / intr.fy], -1)
    dz = ray @ T[2, :3]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (floor_z - T[2, 3]) / dz
    ok = np.isfinite(t) & (t > 0)
    return np.where(ok, intr.bf / np.where(ok, t * intr.fx, 1.0), 0.0).astype(np.float32)


# ------------------------------------------------------------------ helpers
def test_protocol_and_name():
    da = _da()
    assert isinstance(da, Model3D)
    assert da.name == "da"
    assert da.fmax == da.cmin == 5 and da.m_max == 3.66


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-2, 2), min_size=9, max_size=9),
       st.lists(st.floats(-1, 1), min_size=3, max_size=3))
def test_sym3_inverse_and_mahalanobis_match_numpy(a, delta):
    A = np.array(a).reshape(3, 3)
    S = A @ A.T + 0.1 * np.eye(3)
    d = np.array(delta)
    inv = sym3_inverse(S[None])[0]
    np.testing.assert_allclose(inv, np.linalg.inv(S), rtol=1e-7, atol=1e-9)
    m2 = mahalanobis_sq(d[None], S[None])[0]
    assert m2 == pytest.approx(d @ np.linalg.solve(S, d), rel=1e-7, abs=1e-12)


def test_mahalanobis_of_singular_covariance_is_inf():
    assert np.isinf(mahalanobis_sq(np.ones((1, 3)), np.zeros((1, 3, 3)))[0])


# ------------------------------------------------------------------ Eq. 5.11
def _closed_form(x1, S1, x2, S2):
    info = np.linalg.inv(S1) + np.linalg.inv(S2)
    cov = np.linalg.inv(info)
    mu = cov @ (np.linalg.inv(S1) @ x1 + np.linalg.inv(S2) @ x2)
    return mu, cov


def test_kalman_update_function_matches_closed_form():
    rng = np.random.default_rng(3)
    A = rng.normal(size=(4, 3, 3))
    B = rng.normal(size=(4, 3, 3))
    S1 = A @ np.swapaxes(A, 1, 2) + 0.05 * np.eye(3)
    S2 = B @ np.swapaxes(B, 1, 2) + 0.05 * np.eye(3)
    x1, x2 = rng.normal(size=(4, 3)), rng.normal(size=(4, 3))
    mu, cov = kalman_update(x1, S1, x2, S2)
    for i in range(4):
        m_ref, c_ref = _closed_form(x1[i], S1[i], x2[i], S2[i])
        np.testing.assert_allclose(mu[i], m_ref, atol=1e-10)
        np.testing.assert_allclose(cov[i], c_ref, atol=1e-10)


def test_two_observations_give_the_closed_form_landmark():
    # one landmark, initialised by observation 1, updated by observation 2 (Eq. 5.11)
    x1 = np.array([1.0, 0.2, 0.3])
    x2 = np.array([1.01, 0.19, 0.31])
    S1 = np.array([[4e-4, 1e-4, 0], [1e-4, 2e-4, 0], [0, 0, 1e-4]])
    S2 = np.array([[1e-4, 0, 0], [0, 3e-4, -5e-5], [0, -5e-5, 2e-4]])
    da = _da(cmin=2, min_sigma=0.0)
    da.insert(_readings(x1, covs=S1[None]))
    da.insert(_readings(x2, covs=S2[None]))
    assert da.last_stats["matched"] == 1 and da.last_stats["new"] == 0
    mu, cov = da.landmarks()
    m_ref, c_ref = _closed_form(x1, S1, x2, S2)
    assert len(mu) == 1
    np.testing.assert_allclose(mu[0], m_ref, atol=1e-12)
    np.testing.assert_allclose(cov[0], c_ref, atol=1e-14)


# ------------------------------------------------------------------ §5.1.3
def test_landmark_seen_cmin_times_is_promoted_and_one_off_point_removed():
    rng = np.random.default_rng(0)
    true_pt = np.array([2.03, 0.52, 0.23])
    false_pt = np.array([3.0, -1.0, 0.8])
    da = _da(cmin=5)
    for f in range(5):
        pts = [true_pt + rng.normal(0, 0.005, 3)]
        if f == 0:
            pts.append(false_pt)
        da.insert(_readings(pts))
        if f < 4:
            assert da.n_permanent == 0
    assert da.n_permanent == 1
    assert da.n_temporary == 0          # the false point expired after fmax frames
    mu, _ = da.landmarks()
    assert np.linalg.norm(mu[0] - true_pt) < 0.01
    occ = da.occupied()
    assert len(occ) == 1 and len(occ.points) == 1
    # the voxel holds the landmark (floor lattice, 0.1 m)
    assert np.all(np.abs(occ.centers[0] - mu[0]) <= 0.05 + 1e-12)
    np.testing.assert_allclose(occ.centers[0], [2.05, 0.55, 0.2])   # z rounds (Eq. 5.12)
    assert occ.point_voxel.tolist() == [0]


def test_landmark_missing_matches_within_fmax_is_removed():
    da = _da(cmin=3, fmax=3)
    p = np.array([1.0, 0.0, 0.0])
    da.insert(_readings(p))
    da.insert(_readings(p + [0, 0, 0.001]))
    da.insert(_readings(np.zeros((0, 3))))   # unseen in the third frame
    assert len(da) == 0 and da.n_permanent == 0


def test_cmin_one_is_permanent_at_once():
    da = _da(cmin=1)
    da.insert(_readings([[1.0, 0, 0], [1.5, 0, 0]]))
    assert da.n_permanent == 2


# ------------------------------------------------------------------ §5.1.1
def test_gate_at_m_max():
    sigma = 0.01                     # both covariances sigma^2 I: sum 2 sigma^2 I
    base = np.array([1.0, 0.0, 0.0])
    for m, matched in ((3.5, True), (3.8, False)):
        da = _da(cmin=5, min_sigma=0.0)
        da.insert(_readings(base, sigma))
        off = m * sigma * math.sqrt(2.0)
        da.insert(_readings(base + [off, 0, 0], sigma))
        assert (da.last_stats["matched"] == 1) is matched
        assert len(da) == (1 if matched else 2)


def test_euclidean_gate_uses_its_radius():
    base = np.array([1.0, 0.0, 0.0])
    for off, matched in ((0.04, True), (0.06, False)):
        da = _da(gate="euclidean", euclidean_max=0.05)
        da.insert(_readings(base, 0.001))      # tiny covariances: Mahalanobis would reject
        da.insert(_readings(base + [off, 0, 0], 0.001))
        assert (da.last_stats["matched"] == 1) is matched


def test_best_of_two_points_wins_and_loser_starts_no_landmark():
    da = _da()
    da.insert(_readings([1.0, 0.0, 0.0]))
    # two readings inside the gate: the nearer is matched, the other is not a new landmark
    da.insert(_readings([[1.012, 0.0, 0.0], [1.004, 0.0, 0.0]]))
    assert da.last_stats == {"readings": 2, "matched": 1, "new": 0, "promoted": 0, "removed": 0}
    mu, _ = da.landmarks(permanent_only=False)
    assert mu[0, 0] == pytest.approx(1.002, abs=1e-9)   # equal covariances: midpoint


def test_conflict_resolved_by_lower_mahalanobis_distance():
    da = _da()
    # two landmarks 0.02 m apart (not within each other's gate at sigma 0.003)
    da.insert(_readings([[1.0, 0, 0], [1.02, 0, 0]], sigma=0.003))
    assert len(da) == 2
    # one reading between them, nearer to the second: the second landmark gets it
    da.insert(_readings([1.012, 0, 0], sigma=0.003))
    assert da.last_stats["matched"] == 1
    mu, _ = da.landmarks(permanent_only=False)
    assert mu[0, 0] == pytest.approx(1.0)             # untouched
    assert mu[1, 0] == pytest.approx(1.016)           # midpoint of 1.02 and 1.012


def test_colour_features_pick_the_matching_reading():
    da = _da(color_sigma=10.0)
    da.insert(_readings([1.0, 0, 0], colors=[200, 10, 10]))
    # two readings at the same distance; the red one must be chosen
    da.insert(_readings([[1.0, 0.01, 0], [1.0, -0.01, 0]], colors=[[10, 200, 10], [205, 12, 8]]))
    mu, _ = da.landmarks(permanent_only=False)
    assert mu[0, 1] < 0
    assert da._nfeat[0] == 2
    # without features the tie goes to the first reading
    db = _da(use_features=False)
    db.insert(_readings([1.0, 0, 0], colors=[200, 10, 10]))
    db.insert(_readings([[1.0, 0.01, 0], [1.0, -0.01, 0]], colors=[[10, 200, 10], [205, 12, 8]]))
    mu, _ = db.landmarks(permanent_only=False)
    assert mu[0, 1] > 0


def test_feature_database_uses_closest_viewing_direction():
    da = _da(n_features=2, color_sigma=5.0)
    p = np.array([2.0, 0.0, 0.0])
    # seen red from the -y side, then green from the +y side
    da.insert(_readings(p, colors=[255, 0, 0], origin=(0, -2.0, 0)))
    da.insert(_readings(p, colors=[0, 255, 0], origin=(0, 2.0, 0)))
    # now two candidate readings, one red, one green, from the -y side: red is chosen
    da.insert(_readings([[2.0, 0.003, 0], [2.0, -0.003, 0]], colors=[[0, 255, 0], [255, 0, 0]],
                        origin=(0, -2.0, 0)))
    mu, _ = da.landmarks(permanent_only=False)
    assert mu[0, 1] < 0


# ------------------------------------------------------------------ input, window
def test_bad_parameters_and_readings_raise_input_error():
    with pytest.raises(InputError, match="da.cmin"):
        DataAssociation(cmin=0)
    with pytest.raises(InputError, match="da.gate"):
        DataAssociation(gate="cosine")
    with pytest.raises(InputError, match="da.size"):
        DataAssociation(size=(10, 10))
    with pytest.raises(InputError, match="da.anchor"):
        DataAssociation(anchor=(0, np.nan))
    da = _da()
    with pytest.raises(InputError, match="readings.covariances"):
        da.insert(FrameReadings(points=np.zeros((2, 3)), origin=np.zeros(3)))
    with pytest.raises(InputError, match="readings.points"):
        da.insert(FrameReadings(points=np.zeros((2, 2)), origin=np.zeros(3),
                                covariances=np.zeros((2, 3, 3))))
    with pytest.raises(InputError, match="readings.covariances"):
        da.insert(FrameReadings(points=np.zeros((2, 3)), origin=np.zeros(3),
                                covariances=np.zeros((3, 3, 3))))


def test_nan_inf_and_empty_readings_are_ignored():
    da = _da(cmin=1)
    pts = np.array([[1.0, 0, 0], [np.nan, 0, 0], [np.inf, 1, 1], [1.5, 0, 0]])
    covs = np.broadcast_to(np.eye(3) * 1e-4, (4, 3, 3)).copy()
    covs[3, 0, 0] = np.nan
    da.insert(FrameReadings(points=pts, origin=np.zeros(3), covariances=covs))
    assert len(da) == 1
    da.insert(_readings(np.zeros((0, 3))))
    assert len(da) == 1
    assert len(DataAssociation().occupied()) == 0


def test_default_sigma_allows_readings_without_covariances():
    da = _da(cmin=1, default_sigma=0.02)
    da.insert(FrameReadings(points=np.array([[1.0, 0, 0]]), origin=np.zeros(3)))
    _, cov = da.landmarks()
    assert cov[0, 0, 0] == pytest.approx(0.02 ** 2 + 1e-6)


def test_stationary_frames_are_skipped():
    da = _da(cmin=2)
    da.insert(_readings([1.0, 0, 0]))
    da.insert(_readings([1.0, 0, 0], stationary=True))
    assert da.n_permanent == 0 and da.last_stats["readings"] == 0


def test_recenter_drops_landmarks_outside_window_and_reset_forgets():
    da = _da(cmin=1, size=(4.0, 4.0, 3.0))
    da.recenter((0.0, 0.0))
    da.insert(_readings([[1.0, 0, 0], [1.9, 1.9, 0], [2.5, 0, 0]]))   # 2.5 is outside
    assert da.n_permanent == 2
    da.recenter((3.0, 0.0))         # window now x in [1, 5)
    mu, _ = da.landmarks()
    assert sorted(mu[:, 0].tolist()) == [1.0, 1.9]
    da.recenter((5.0, 0.0))         # x in [3, 7)
    assert da.n_permanent == 0
    with pytest.raises(InputError, match="recenter"):
        da.recenter((np.nan, 0))
    da.insert(_readings([[4.0, 0, 0]]))
    da.reset()
    fixed = _da(cmin=1, size=(4.0, 4.0, 3.0), scroll=False)
    fixed.recenter((0.0, 0.0))
    fixed.recenter((3.0, 0.0))           # a fixed model stays where it was placed
    fixed.insert(_readings([[1.0, 0, 0], [2.5, 0, 0]]))
    assert fixed.n_permanent == 1
    assert len(da) == 0 and len(da.occupied()) == 0


def test_automatic_stride_targets_max_readings():
    pts = np.column_stack([np.linspace(1, 2, 400), np.zeros(400), np.zeros(400)])
    px = np.stack(np.divmod(np.arange(400), 20), 1)
    da = DataAssociation(cmin=1, max_readings=100, min_sigma=0.0)
    da.insert(_readings(pts, sigma=1e-4, pixels=px))
    assert da.last_stride == 2 and da.n_permanent == 100
    db = DataAssociation(cmin=1)
    db.insert(_readings(pts[:50], sigma=1e-4, pixels=px[:50]))
    assert db.last_stride == 1 and db.n_permanent == 50


def test_stride_uses_pixels():
    da = _da(cmin=1, stride=2)
    pts = np.array([[1.0, 0, 0], [1.2, 0, 0], [1.4, 0, 0], [1.6, 0, 0]])
    px = np.array([[0, 0], [0, 1], [1, 0], [2, 2]])
    da.insert(_readings(pts, pixels=px))
    mu, _ = da.landmarks()
    assert sorted(mu[:, 0].round(3).tolist()) == [1.0, 1.6]


# ------------------------------------------------------------------ on stereo geometry
INTR = Intrinsics.from_fov(45.0, 320, 240, 0.09)
T_RC = mount_matrix(1.2, math.radians(-20.0))


def _floor_sequence(n=10, seed=0, false_frac=0.25, step=0.1):
    """A camera 1.2 m up, pitched -20 deg, driving forward over a floor at z = 0:
    exact disparity + N(0, 0.25 px) noise, and ``false_frac`` of the pixels replaced by
    false readings (disparity error uniform in +-6 px), as frame_readings with Eq. 4.6
    covariances up to 6 m."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        T = pose_to_matrix((step * i, 0, 0, 0, 0, 0)) @ T_RC
        disp = floor_disparity(INTR, T)
        ok = disp > 0
        noisy = disp + rng.normal(0, 0.25, disp.shape)
        bad = rng.random(disp.shape) < false_frac
        noisy = np.where(bad, disp + rng.uniform(-6, 6, disp.shape), noisy)
        noisy = np.where(ok & (noisy > 0.5), noisy, 0).astype(np.float32)
        out.append(frame_readings(noisy, INTR, T, with_covariances=True, max_range=6.0,
                                  index=i))
    return out


@pytest.fixture(scope="module")
def floor_frames():
    return _floor_sequence()


def _run(frames, **kw):
    da = DataAssociation(stride=2, use_features=False, **kw)
    for r in frames:
        da.insert(r)
    mu, _ = da.landmarks()
    return da, mu, int((np.abs(mu[:, 2]) > 0.15).sum())


def test_floor_model_keeps_true_points_and_drops_false_ones(floor_frames):
    da, mu, n_false = _run(floor_frames)
    assert da.n_permanent > 1000
    # 25 % of the readings were false; under 2 % of the permanent landmarks are
    assert n_false < 0.02 * len(mu)
    occ = da.occupied()
    # the floor's voxels: the layer centred on z = 0 (Eq. 5.12 rounding), +- one layer
    zc = np.round(occ.centers[:, 2], 2)
    assert np.isin(zc, [-0.1, 0.0, 0.1]).mean() > 0.97 and (zc == 0.0).mean() > 0.6
    assert occ.point_voxel.max() == len(occ) - 1 and len(occ.points) == len(mu)


@pytest.mark.slow
def test_mahalanobis_gate_removes_more_false_points_than_euclidean(floor_frames):
    """Fig. 5.4: no Euclidean radius reaches the Mahalanobis model's landmark count, and
    at the radii that come within 20 % of it the Euclidean model keeps at least twice as
    many false points (landmarks more than 0.15 m off the floor)."""
    _, mu_m, false_m = _run(floor_frames)
    close = 0
    for radius in (0.03, 0.05, 0.08, 0.1, 0.2):
        _, mu_e, false_e = _run(floor_frames, gate="euclidean", euclidean_max=radius)
        assert len(mu_e) < len(mu_m)
        if len(mu_e) >= 0.8 * len(mu_m):
            close += 1
            assert false_e >= 2 * max(false_m, 1)
            assert false_e / len(mu_e) > 2 * false_m / len(mu_m)
    assert close >= 2
