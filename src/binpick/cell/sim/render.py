"""Rendering the cell's cameras: ideal MuJoCo renders turned into real-camera images.

Each camera renders an ideal pinhole canvas (planned by ``lens.plan_lens`` so
that it covers every pixel of the distorted image), which is then warped
through the camera's lens distortion. RGB, depth and segmentation go through
the same warp (depth and ids with nearest sampling), so every ground-truth
image lines up with the RGB pixel for pixel.

A camera with a separate depth sensor (``CameraConfig.depth_size_px``) measures
depth with :meth:`CameraRig.sensor_depth_m` instead: an undistorted pinhole render
at the same pose with the sensor's size and field of view
(:attr:`CameraSetup.depth_intrinsics`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from binpick.cell.sim.config import CameraConfig
from binpick.cell.sim.lens import LensModel, apply_lens, plan_lens
from binpick.cell.sim.scene_xml import CameraCanvas
from binpick.geometry.camera import CameraIntrinsics

# MuJoCo camera frame (x right, y up, looking along -z) → OpenCV (x right, y down, z forward).
_MJ_TO_CV = np.diag([1.0, -1.0, -1.0])


@dataclass(frozen=True)
class CameraSetup:
    config: CameraConfig
    intrinsics: CameraIntrinsics  # the distorted camera a user calibrates
    lens: LensModel

    @property
    def canvas(self) -> CameraCanvas:
        r = self.lens.render
        return CameraCanvas(r.width, r.height, math.degrees(self.lens.render_fovy_rad))

    @property
    def depth_intrinsics(self) -> CameraIntrinsics | None:
        """The separate depth sensor's pinhole (no distortion, centred principal point), None without one."""
        c = self.config
        if c.depth_size_px is None:
            return None
        fovy = c.fovy_deg if c.depth_fovy_deg is None else c.depth_fovy_deg
        return CameraIntrinsics.from_fovy(int(c.depth_size_px[0]), int(c.depth_size_px[1]), math.radians(fovy))


def camera_setup(cfg: CameraConfig) -> CameraSetup:
    """Intrinsics and lens warp of one configured camera."""
    ideal = CameraIntrinsics.from_fovy(cfg.width, cfg.height, math.radians(cfg.fovy_deg), tuple(cfg.dist))
    return CameraSetup(cfg, ideal, plan_lens(ideal))


class CameraRig:
    """Renders named cameras of a compiled cell model (stateful: owns GL renderers)."""

    def __init__(self, model: mujoco.MjModel, setups: dict[str, CameraSetup], geom_part_id: np.ndarray) -> None:
        self.model = model
        self.setups = setups
        self.geom_part_id = geom_part_id  # (ngeom,) part id per geom, 0 for non-parts
        self._renderers: dict[tuple[int, int], mujoco.Renderer] = {}
        self.option = mujoco.MjvOption()
        self._parts_only = mujoco.MjvOption()
        for g in range(6):
            self.option.geomgroup[g] = 1 if g in (0, 1, 2) else 0
            self._parts_only.geomgroup[g] = 1 if g in (0, 2) else 0

    def _renderer(self, setup: CameraSetup) -> mujoco.Renderer:
        return self._renderer_of(setup.lens.render.height, setup.lens.render.width)

    def _renderer_of(self, height: int, width: int) -> mujoco.Renderer:
        key = (height, width)
        if key not in self._renderers:
            self._renderers[key] = mujoco.Renderer(self.model, height=key[0], width=key[1])
        return self._renderers[key]

    def T_world_camera(self, data: mujoco.MjData, camera: str) -> np.ndarray:
        """(4,4) pose of the camera in OpenCV convention; data must be forwarded."""
        cid = self.model.camera(camera).id
        T = np.eye(4)
        T[:3, :3] = data.cam_xmat[cid].reshape(3, 3) @ _MJ_TO_CV
        T[:3, 3] = data.cam_xpos[cid]
        return T

    def rgb(self, data: mujoco.MjData, camera: str) -> np.ndarray:
        setup = self.setups[camera]
        r = self._renderer(setup)
        r.update_scene(data, camera=camera, scene_option=self.option)
        return apply_lens(setup.lens, r.render())

    def depth_m(self, data: mujoco.MjData, camera: str) -> np.ndarray:
        setup = self.setups[camera]
        r = self._renderer(setup)
        r.enable_depth_rendering()
        try:
            r.update_scene(data, camera=camera, scene_option=self.option)
            depth = r.render().astype(np.float32)
        finally:
            r.disable_depth_rendering()
        return apply_lens(setup.lens, depth, nearest=True)

    def sensor_depth_m(self, data: mujoco.MjData, camera: str) -> np.ndarray:
        """What the camera's depth sensor sees (noise-free): :meth:`depth_m` when depth is registered
        to the colour image, else the separate sensor's ``(H_d, W_d)`` undistorted pinhole render."""
        setup = self.setups[camera]
        intr = setup.depth_intrinsics
        if intr is None:
            return self.depth_m(data, camera)
        r = self._renderer_of(intr.height, intr.width)
        cid = self.model.camera(camera).id
        fovy = float(self.model.cam_fovy[cid])  # the colour render canvas's; the sensor's only for this render
        self.model.cam_fovy[cid] = math.degrees(2.0 * math.atan((intr.height / 2.0) / intr.fy))
        r.enable_depth_rendering()
        try:
            r.update_scene(data, camera=camera, scene_option=self.option)
            return r.render().astype(np.float32)
        finally:
            r.disable_depth_rendering()
            self.model.cam_fovy[cid] = fovy

    def geom_ids(self, data: mujoco.MjData, camera: str) -> np.ndarray:
        """(H,W) int32 id of the geom seen at each pixel, −1 for none."""
        setup = self.setups[camera]
        r = self._renderer(setup)
        r.enable_segmentation_rendering()
        try:
            r.update_scene(data, camera=camera, scene_option=self.option)
            seg = r.render()
        finally:
            r.disable_segmentation_rendering()
        ids = np.where(seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM), seg[..., 0], -1).astype(np.int32)
        return apply_lens(setup.lens, ids, nearest=True)

    def instances(self, data: mujoco.MjData, camera: str, hide_robot: bool = False) -> np.ndarray:
        """(H,W) uint16 part id per pixel, 0 for background (and the robot)."""
        setup = self.setups[camera]
        r = self._renderer(setup)
        r.enable_segmentation_rendering()
        try:
            r.update_scene(data, camera=camera, scene_option=self._parts_only if hide_robot else self.option)
            seg = r.render()
        finally:
            r.disable_segmentation_rendering()
        obj_id, obj_type = seg[..., 0], seg[..., 1]
        is_geom = (obj_type == int(mujoco.mjtObj.mjOBJ_GEOM)) & (obj_id >= 0)
        ids = np.zeros(obj_id.shape, dtype=np.uint16)
        ids[is_geom] = self.geom_part_id[obj_id[is_geom]]
        return apply_lens(setup.lens, ids, nearest=True)

    def close(self) -> None:
        for r in self._renderers.values():
            r.close()
        self._renderers.clear()
