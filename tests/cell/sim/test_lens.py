from __future__ import annotations

import math

import numpy as np
import pytest

from binpick.cell.sim.lens import LensModel, add_sensor_noise, apply_lens, plan_lens
from binpick.geometry.camera import CameraIntrinsics, backproject, project_points, undistort_pixels

RNG = np.random.default_rng(7)
BARREL = (-0.3, 0.09, 0.0015, -0.001, -0.01)
PINCUSHION = (0.22, 0.06, -0.002, 0.0012, 0.01)


def gaussian_dots(shape: tuple[int, int], uv: np.ndarray, sigma: float = 1.2) -> np.ndarray:
    """Float image with one gaussian blob (peak 1) centred at each (u, v)."""
    img = np.zeros(shape, np.float32)
    r = int(math.ceil(4 * sigma))
    for u, v in uv:
        u0, v0 = int(round(u)), int(round(v))
        us, vs = np.arange(u0 - r, u0 + r + 1), np.arange(v0 - r, v0 + r + 1)
        g = np.exp(-((us[None, :] - u) ** 2 + (vs[:, None] - v) ** 2) / (2 * sigma**2))
        img[vs[0] : vs[-1] + 1, us[0] : us[-1] + 1] += g.astype(np.float32)
    return img


def centroids(img: np.ndarray, uv: np.ndarray, r: int = 5) -> np.ndarray:
    out = []
    for u, v in uv:
        u0, v0 = int(round(u)), int(round(v))
        w = img[v0 - r : v0 + r + 1, u0 - r : u0 + r + 1].astype(np.float64)
        vs, us = np.mgrid[v0 - r : v0 + r + 1, u0 - r : u0 + r + 1]
        out.append([(w * us).sum() / w.sum(), (w * vs).sum() / w.sum()])
    return np.array(out)


def grid_points(camera: CameraIntrinsics, border: int = 10, step: int = 24) -> np.ndarray:
    """Camera-frame 3D points seen on a grid of distorted pixels, plus jitter."""
    us = np.arange(border, camera.width - border, step, dtype=float)
    vs = np.arange(border, camera.height - border, step, dtype=float)
    uv = np.stack(np.meshgrid(us, vs), -1).reshape(-1, 2) + RNG.uniform(-3, 3, (us.size * vs.size, 2))
    return backproject(uv, RNG.uniform(0.4, 1.5, len(uv)), camera)


def test_no_distortion_centred_is_identity() -> None:
    cam = CameraIntrinsics.from_fovy(96, 72, math.radians(55))
    lens = plan_lens(cam)
    assert lens.render == cam and lens.is_identity
    assert lens.render_fovy_rad == pytest.approx(math.radians(55))
    vv, uu = np.mgrid[0:72, 0:96]
    np.testing.assert_array_equal(lens.map_x, uu) and np.testing.assert_array_equal(lens.map_y, vv)
    rgb = RNG.integers(0, 256, (72, 96, 3), dtype=np.uint8)
    np.testing.assert_array_equal(apply_lens(lens, rgb), rgb)


@pytest.mark.parametrize("dist", [BARREL, PINCUSHION], ids=["barrel", "pincushion"])
@pytest.mark.parametrize("centre", [(159.5, 119.5), (171.3, 111.8)], ids=["centred", "off-centre"])
def test_dots_land_on_distorted_projection(dist: tuple, centre: tuple[float, float]) -> None:
    cam = CameraIntrinsics(320, 240, 260.0, 260.0, *centre, dist)
    lens = plan_lens(cam)
    r = lens.render
    assert r.dist == (0.0,) * 5 and (r.fx, r.fy) == (cam.fx, cam.fy)
    assert (r.cx, r.cy) == ((r.width - 1) / 2, (r.height - 1) / 2)
    assert CameraIntrinsics.from_fovy(r.width, r.height, lens.render_fovy_rad).fx == pytest.approx(r.fx)
    # every output pixel samples inside the canvas with a 2 px margin
    assert lens.map_x.min() >= 2 - 1e-3 and lens.map_x.max() <= r.width - 3 + 1e-3
    assert lens.map_y.min() >= 2 - 1e-3 and lens.map_y.max() <= r.height - 3 + 1e-3
    if dist is BARREL:  # barrel: the camera sees more than its own undistorted rectangle
        assert r.width > cam.width and r.height > cam.height
    P = grid_points(cam)
    ideal = gaussian_dots((r.height, r.width), project_points(P, r, distort=False))
    out = apply_lens(lens, ideal)
    assert out.shape == (cam.height, cam.width) and out.dtype == np.float32
    want = project_points(P, cam, distort=True)
    err = np.linalg.norm(centroids(out, want) - want, axis=1)
    assert err.max() < 0.5, err.max()


def test_maps_follow_undistort_pixels() -> None:
    cam = CameraIntrinsics(160, 120, 140.0, 140.0, 83.0, 57.0, BARREL)
    lens = plan_lens(cam)
    uv = np.array([[0.0, 0.0], [159.0, 119.0], [40.0, 90.0]])
    ideal = undistort_pixels(uv, cam) - (cam.cx, cam.cy) + (lens.render.cx, lens.render.cy)
    got = np.column_stack([lens.map_x[uv[:, 1].astype(int), uv[:, 0].astype(int)],
                           lens.map_y[uv[:, 1].astype(int), uv[:, 0].astype(int)]])
    np.testing.assert_allclose(got, ideal, atol=1e-3)


def test_off_centre_no_distortion_is_a_shift() -> None:
    cam = CameraIntrinsics(64, 48, 60.0, 60.0, 20.0, 30.0)
    lens = plan_lens(cam)
    assert (lens.render.width, lens.render.height) == (87, 61)  # 2*max(20, 63-20)+1, 2*max(30, 47-30)+1
    img = RNG.integers(0, 256, (61, 87, 3), dtype=np.uint8)
    np.testing.assert_array_equal(apply_lens(lens, img), img[0:48, 23:87])


def test_nearest_keeps_ids_and_depth_exact() -> None:
    cam = CameraIntrinsics(120, 90, 110.0, 110.0, 61.2, 43.9, PINCUSHION)
    lens = plan_lens(cam)
    H, W = lens.render.height, lens.render.width
    seg = RNG.integers(-1, 40, (H // 6 + 1, W // 6 + 1)).repeat(6, 0).repeat(6, 1)[:H, :W].astype(np.int32)
    seg2 = np.stack([seg, seg * 3], axis=-1)  # MuJoCo-like (H, W, 2) int32
    out = apply_lens(lens, seg2, nearest=True)
    assert out.dtype == np.int32 and out.shape == (90, 120, 2)
    iu, iv = np.floor(lens.map_x + 0.5).astype(int), np.floor(lens.map_y + 0.5).astype(int)
    np.testing.assert_array_equal(out, seg2[iv, iu])
    assert set(np.unique(out[..., 0])) <= set(np.unique(seg))
    depth = RNG.uniform(0.3, 2.0, (H, W)).astype(np.float32)
    d = apply_lens(lens, depth, nearest=True)
    assert d.dtype == np.float32 and np.isin(d, depth).all()


def test_linear_keeps_dtype_and_channels() -> None:
    cam = CameraIntrinsics(80, 60, 70.0, 70.0, 39.5, 29.5, BARREL)
    lens = plan_lens(cam)
    shape = (lens.render.height, lens.render.width)
    for img in (np.full((*shape, 3), 200, np.uint8), np.full((*shape, 6), 7, np.int32), np.ones(shape, bool)):
        out = apply_lens(lens, img)
        assert out.dtype == img.dtype and out.shape == (60, 80, *img.shape[2:])
        np.testing.assert_array_equal(out, np.broadcast_to(img.flat[0], out.shape))
    one = apply_lens(lens, np.zeros((*shape, 1), np.uint8))
    assert one.shape == (60, 80, 1)


def test_plan_lens_errors() -> None:
    with pytest.raises(ValueError, match="fx == fy"):
        plan_lens(CameraIntrinsics(64, 48, 60.0, 61.0, 31.5, 23.5))
    with pytest.raises(ValueError, match=r"distortion \(-0\.3.*max_render_px=200"):
        plan_lens(CameraIntrinsics(200, 150, 180.0, 180.0, 99.5, 74.5, BARREL), max_render_px=200)
    with pytest.raises(ValueError, match="cannot be inverted"):
        plan_lens(CameraIntrinsics(200, 150, 60.0, 60.0, 99.5, 74.5, (-0.5, 0, 0, 0, 0)))
    lens = plan_lens(CameraIntrinsics(64, 48, 60.0, 60.0, 31.5, 23.5, BARREL))
    with pytest.raises(ValueError, match=r"image must have shape \(\d+, \d+\)"):
        apply_lens(lens, np.zeros((48, 64, 3), np.uint8))
    assert isinstance(lens, LensModel) and not lens.map_x.flags.writeable


def test_add_sensor_noise() -> None:
    img = np.full((50, 60, 3), 128, np.uint8)
    img[0, 0] = 0
    img[0, 1] = 255
    out = add_sensor_noise(img, 4.0, np.random.default_rng(0))
    assert out.dtype == np.uint8 and out.shape == img.shape
    diff = out.astype(float) - img
    assert abs(diff[5:].mean()) < 0.2 and diff[5:].std() == pytest.approx(4.0, rel=0.05)
    np.testing.assert_array_equal(add_sensor_noise(img, 4.0, np.random.default_rng(0)), out)
    np.testing.assert_array_equal(add_sensor_noise(img, 0.0, np.random.default_rng(0)), img)
    with pytest.raises(ValueError, match="uint8"):
        add_sensor_noise(img.astype(np.float32), 1.0, np.random.default_rng(0))
    with pytest.raises(ValueError, match="sigma_dn"):
        add_sensor_noise(img, -1.0, np.random.default_rng(0))
