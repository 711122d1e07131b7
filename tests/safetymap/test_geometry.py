"""Eq. 4.1-4.6: disparity -> map-frame points and covariances (safetymap.geometry)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from safetygrid import InputError
from safetygrid.camera import (
    Intrinsics,
    camera_to_image,
    disparity_to_camera_points,
    image_to_camera,
    mount_matrix,
    points_to_camera,
    points_to_world,
    pose_to_matrix,
)
from safetymap.geometry import camera_covariances, frame_readings, map_covariances

INTR = Intrinsics.from_fov(45.0, 160, 120, 0.09)


def _pose(x=1.0, y=-2.0, z=0.1, roll=0.05, pitch=0.1, yaw=0.7, cam_pitch=-20.0):
    return pose_to_matrix((x, y, z, roll, pitch, yaw)) @ mount_matrix(1.2, math.radians(cam_pitch))


def test_round_trip_disparity_point_pixel_is_exact():
    rng = np.random.default_rng(0)
    disp = rng.uniform(0.5, 40.0, size=(INTR.height, INTR.width)).astype(np.float32)
    T = _pose()
    fr = frame_readings(disp, INTR, T)
    assert len(fr.points) == disp.size
    r, c, d = camera_to_image(points_to_camera(fr.points, T), INTR)
    np.testing.assert_allclose(r, fr.pixels[:, 0], atol=1e-9)
    np.testing.assert_allclose(c, fr.pixels[:, 1], atol=1e-9)
    np.testing.assert_allclose(d, disp[fr.pixels[:, 0], fr.pixels[:, 1]], rtol=1e-12)
    np.testing.assert_allclose(fr.origin, T[:3, 3])


@settings(max_examples=50, deadline=None, derandomize=True)
@given(r=st.integers(0, INTR.height - 1), c=st.integers(0, INTR.width - 1),
       d=st.floats(0.05, 100.0), yaw=st.floats(-math.pi, math.pi),
       pitch=st.floats(-0.5, 0.5), roll=st.floats(-0.5, 0.5))
def test_round_trip_single_pixel_any_pose(r, c, d, yaw, pitch, roll):
    disp = np.full((INTR.height, INTR.width), np.nan)
    disp[r, c] = d
    T = _pose(yaw=yaw, pitch=pitch, roll=roll)
    fr = frame_readings(disp, INTR, T)
    assert fr.points.shape == (1, 3)
    assert tuple(fr.pixels[0]) == (r, c)
    rr, cc, dd = camera_to_image(points_to_camera(fr.points, T), INTR)
    assert rr[0] == pytest.approx(r, abs=1e-7)
    assert cc[0] == pytest.approx(c, abs=1e-7)
    assert dd[0] == pytest.approx(d, rel=1e-9)


def test_invalid_disparities_produce_no_point():
    disp = np.full((INTR.height, INTR.width), 10.0)
    disp[0, 0] = 0.0
    disp[0, 1] = -3.0
    disp[0, 2] = np.nan
    disp[0, 3] = np.inf
    disp[0, 4] = -np.inf
    fr = frame_readings(disp, INTR, np.eye(4))
    assert len(fr.points) == disp.size - 5
    bad = {(0, 0), (0, 1), (0, 2), (0, 3), (0, 4)}
    assert not bad & {tuple(p) for p in fr.pixels.tolist()}
    assert np.all(np.isfinite(fr.points))


def test_empty_and_all_invalid_images():
    disp = np.full((INTR.height, INTR.width), np.nan, dtype=np.float32)
    fr = frame_readings(disp, INTR, np.eye(4), left_rgb=np.zeros((120, 160, 3), np.uint8),
                        with_covariances=True)
    assert fr.points.shape == (0, 3)
    assert fr.covariances.shape == (0, 3, 3)
    assert fr.colors.shape == (0, 3)
    assert fr.pixels.shape == (0, 2)


def test_range_std_grows_as_sigma_d_z2_over_bf():
    # Eq. 4.5 along the optical axis: sigma_x = sigma_d x^2 / (b f).
    xs = np.array([1.0, 2.0, 4.0, 8.0, 16.0])
    d = INTR.bf / xs
    r = np.full_like(xs, INTR.cy)
    c = np.full_like(xs, INTR.cx)
    cov = camera_covariances(r, c, d, INTR, sigma_r=1.0, sigma_c=1.0, sigma_d=0.5)
    np.testing.assert_allclose(np.sqrt(cov[:, 0, 0]), 0.5 * xs ** 2 / INTR.bf, rtol=1e-12)
    # quadrupling with each doubling of range
    np.testing.assert_allclose(cov[1:, 0, 0] / cov[:-1, 0, 0], 16.0, rtol=1e-12)
    # lateral std at the image centre: sigma_c b / d = sigma_c x / f
    np.testing.assert_allclose(np.sqrt(cov[:, 1, 1]), 1.0 * xs / INTR.fx, rtol=1e-12)


def test_covariance_matches_numerical_jacobian():
    rng = np.random.default_rng(1)
    n = 20
    r = rng.uniform(0, INTR.height - 1, n)
    c = rng.uniform(0, INTR.width - 1, n)
    d = rng.uniform(1, 50, n)
    sig = np.array([1.0, 0.7, 0.5])
    cov = camera_covariances(r, c, d, INTR, *sig)
    h = 1e-6
    z = np.stack([r, c, d], axis=1)
    J = np.zeros((n, 3, 3))
    for k in range(3):
        zp, zm = z.copy(), z.copy()
        zp[:, k] += h
        zm[:, k] -= h
        J[:, :, k] = (image_to_camera(*zp.T, INTR) - image_to_camera(*zm.T, INTR)) / (2 * h)
    expect = np.einsum("nik,k,njk->nij", J, sig ** 2, J)
    np.testing.assert_allclose(cov, expect, rtol=1e-5, atol=1e-14)


def test_map_covariance_is_rotated_camera_covariance():
    T = _pose()
    disp = np.full((INTR.height, INTR.width), np.nan)
    disp[60, 80] = 5.0
    disp[10, 20] = 12.0
    fr = frame_readings(disp, INTR, T, with_covariances=True)
    cov_cam = camera_covariances(fr.pixels[:, 0], fr.pixels[:, 1],
                                 disp[fr.pixels[:, 0], fr.pixels[:, 1]], INTR)
    R = T[:3, :3]
    for k in range(2):
        np.testing.assert_allclose(fr.covariances[k], R @ cov_cam[k] @ R.T, rtol=1e-12)
        # symmetric positive definite, eigenvalues (and trace) kept by the rotation
        np.testing.assert_allclose(np.trace(fr.covariances[k]), np.trace(cov_cam[k]))
        assert np.all(np.linalg.eigvalsh(fr.covariances[k]) > 0)
    np.testing.assert_allclose(map_covariances(cov_cam, T), fr.covariances)


def test_colors_and_max_range():
    disp = np.full((INTR.height, INTR.width), np.nan)
    disp[5, 6] = INTR.bf / 2.0   # 2 m on the axis-ish
    disp[7, 8] = INTR.bf / 20.0  # 20 m
    rgb = np.zeros((INTR.height, INTR.width, 3), np.uint8)
    rgb[5, 6] = (10, 20, 30)
    rgb[7, 8] = (40, 50, 60)
    fr = frame_readings(disp, INTR, np.eye(4), left_rgb=rgb)
    assert fr.colors.tolist() == [[10, 20, 30], [40, 50, 60]]
    near = frame_readings(disp, INTR, np.eye(4), left_rgb=rgb, max_range=10.0)
    assert near.pixels.tolist() == [[5, 6]]
    assert near.colors.tolist() == [[10, 20, 30]]
    grey = frame_readings(disp, INTR, np.eye(4), left_rgb=rgb[..., 0])
    assert grey.colors.tolist() == [[10, 10, 10], [40, 40, 40]]
    # without pixel coordinates: the same points, no pixels (also after max_range)
    for kw in ({}, {"max_range": 10.0}):
        a = frame_readings(disp, INTR, np.eye(4), **kw)
        b = frame_readings(disp, INTR, np.eye(4), with_pixels=False, **kw)
        assert b.pixels is None and np.array_equal(a.points, b.points)


@pytest.mark.parametrize("threads", [2, 3, 7, 500])
def test_row_bands_give_the_same_readings_in_the_same_order(threads, monkeypatch):
    """Triangulating in row bands on several threads (issue 20) changes nothing: points,
    pixels, colours and covariances equal the one-band result, also when ``max_range``
    drops readings in some bands and bands have no valid pixel."""
    import safetymap.geometry as geometry

    monkeypatch.setattr(geometry, "BAND_PIXELS", 100)   # bands on a 160x120 image
    rng = np.random.default_rng(3)
    disp = rng.uniform(0.5, 40.0, (INTR.height, INTR.width))
    disp[rng.random(disp.shape) < 0.3] = np.nan
    disp[40:70] = np.nan                                  # whole bands without readings
    rgb = rng.integers(0, 256, (INTR.height, INTR.width, 3), dtype=np.uint8)
    for kw in ({}, {"max_range": 5.0}, {"left_rgb": rgb, "with_covariances": True},
               {"max_range": 5.0, "left_rgb": rgb, "with_covariances": True}):
        one = frame_readings(disp, INTR, _pose(), **kw)
        many = frame_readings(disp, INTR, _pose(), threads=threads, **kw)
        assert len(one.points) > 100
        for name in ("points", "pixels", "colors", "covariances"):
            a, b = getattr(one, name), getattr(many, name)
            assert (a is None) == (b is None)
            if a is not None:
                assert np.array_equal(a, b), name


def test_flags_pass_through():
    disp = np.full((INTR.height, INTR.width), 3.0)
    fr = frame_readings(disp, INTR, np.eye(4), stationary=True, index=7)
    assert fr.stationary is True and fr.index == 7
    assert fr.covariances is None and fr.colors is None


@pytest.mark.parametrize("kwargs, field", [
    ({"disparity": np.zeros((10, 10))}, "disparity"),
    ({"disparity": np.zeros(5)}, "disparity"),
    ({"T_world_camera": np.eye(3)}, "T_world_camera"),
    ({"T_world_camera": np.full((4, 4), np.nan)}, "T_world_camera"),
    ({"left_rgb": np.zeros((10, 10, 3), np.uint8)}, "left_rgb"),
    ({"max_range": -1.0}, "max_range"),
    ({"threads": 0}, "threads"),
    ({"threads": 1.5}, "threads"),
])
def test_bad_input_names_the_field(kwargs, field):
    args = {"disparity": np.ones((INTR.height, INTR.width)), "intr": INTR,
            "T_world_camera": np.eye(4)}
    args.update(kwargs)
    with pytest.raises(InputError, match=field):
        frame_readings(**args)


def test_camera_covariances_rejects_invalid_disparity():
    with pytest.raises(InputError, match="d:"):
        camera_covariances([1.0, 2.0], [3.0, 4.0], [5.0, 0.0], INTR)
    with pytest.raises(InputError, match="sigma_d"):
        camera_covariances([1.0], [3.0], [5.0], INTR, sigma_d=-1.0)


# ---------------------------------------------------------------------------------------
# The fused compiled pass against safetygrid.camera, the definition of Eq. 4.1 and the frame chain.
def _reference_readings(disp, intr, T, max_range=None):
    """frame_readings as the composition of safetygrid.camera's functions (the reference)."""
    pts_cam, rows, cols = disparity_to_camera_points(disp, intr)
    if max_range is not None:
        keep = np.einsum("ij,ij->i", pts_cam, pts_cam) <= max_range * max_range
        pts_cam, rows, cols = pts_cam[keep], rows[keep], cols[keep]
    return pts_cam, points_to_world(pts_cam, T), rows, cols


@pytest.mark.parametrize("dtype", [np.float32, np.float64, np.int16])
def test_eq_4_1_is_bit_for_bit_sim_camera(dtype):
    # identity pose: the map-frame point *is* the camera-frame point, so the kernel's
    # Eq. 4.1 must equal safetygrid.camera.image_to_camera exactly, for every input dtype
    rng = np.random.default_rng(3)
    disp = rng.uniform(-5.0, 70.0, size=(INTR.height, INTR.width)).astype(dtype)
    if np.issubdtype(dtype, np.floating):
        disp[rng.random(disp.shape) < 0.2] = np.nan
    fr = frame_readings(disp, INTR, np.eye(4))
    pts_cam, _, rows, cols = _reference_readings(disp, INTR, np.eye(4))
    assert len(fr.points) == len(pts_cam) > 0
    np.testing.assert_array_equal(fr.points, pts_cam)
    np.testing.assert_array_equal(fr.pixels, np.stack([rows, cols], axis=1))
    ref = image_to_camera(rows, cols, disp[rows, cols], INTR)
    np.testing.assert_array_equal(fr.points, ref)


@settings(max_examples=25, deadline=None, derandomize=True)
@given(seed=st.integers(0, 2 ** 32 - 1), yaw=st.floats(-math.pi, math.pi),
       pitch=st.floats(-0.5, 0.5), roll=st.floats(-0.5, 0.5),
       x=st.floats(-50.0, 50.0), y=st.floats(-50.0, 50.0),
       invalid=st.floats(0.0, 1.0),
       max_range=st.one_of(st.none(), st.floats(0.5, 40.0)))
def test_fused_pass_equals_sim_camera_composition(seed, yaw, pitch, roll, x, y, invalid,
                                                  max_range):
    rng = np.random.default_rng(seed)
    disp = rng.uniform(0.05, 60.0, size=(INTR.height, INTR.width))
    disp[rng.random(disp.shape) < invalid] = rng.choice([np.nan, np.inf, -1.0, 0.0])
    T = _pose(x=x, y=y, yaw=yaw, pitch=pitch, roll=roll)
    fr = frame_readings(disp, INTR, T, max_range=max_range)
    _, pts, rows, cols = _reference_readings(disp, INTR, T, max_range)
    np.testing.assert_array_equal(fr.pixels, np.stack([rows, cols], axis=1))
    # the frame change R p + t may round differently from numpy's einsum in the last bit
    np.testing.assert_allclose(fr.points, pts, rtol=0, atol=1e-12 * max(1.0, np.abs(pts).max(
        initial=0.0)))


def test_fused_colors_and_covariances_equal_the_separate_functions():
    rng = np.random.default_rng(4)
    disp = rng.uniform(0.5, 40.0, size=(INTR.height, INTR.width)).astype(np.float32)
    disp[rng.random(disp.shape) < 0.3] = np.nan
    rgb = rng.integers(0, 256, size=(INTR.height, INTR.width, 3), dtype=np.uint8)
    T = _pose()
    fr = frame_readings(disp, INTR, T, left_rgb=rgb, with_covariances=True, max_range=15.0,
                        sigma_r=0.8, sigma_c=1.3, sigma_d=0.4)
    _, pts, rows, cols = _reference_readings(disp, INTR, T, 15.0)
    assert 0 < len(rows) < np.count_nonzero(np.isfinite(disp))  # max_range dropped some
    np.testing.assert_array_equal(fr.colors, rgb[rows, cols])
    cov = map_covariances(camera_covariances(rows, cols, disp[rows, cols].astype(np.float64),
                                             INTR, 0.8, 1.3, 0.4), T)
    np.testing.assert_array_equal(fr.covariances, cov)
    grey = frame_readings(disp, INTR, T, left_rgb=rgb[..., 1])
    g = rgb[..., 1][grey.pixels[:, 0], grey.pixels[:, 1]]
    np.testing.assert_array_equal(grey.colors, np.stack([g, g, g], axis=1))
    with pytest.raises(InputError, match="sigma_c"):
        frame_readings(disp, INTR, T, with_covariances=True, sigma_c=np.nan)


def test_map_covariances_of_a_non_symmetric_input_is_r_s_rt():
    # map_covariances is a general R S R^T, not only for symmetric S
    rng = np.random.default_rng(5)
    S = rng.normal(size=(4, 3, 3))
    T = _pose()
    R = T[:3, :3]
    np.testing.assert_allclose(map_covariances(S, T), R @ S @ R.T, rtol=1e-12, atol=1e-14)
