"""The embedded MuJoCo picking cell: arm, suction cup or parallel-jaw gripper, cameras, lights, a bin of parts.

The tool is chosen in the config (the cell setting ``tool.kind``, e.g. ``jaw``). Each
tool answers its own calls (suction: ``set_suction``, ``vacuum_sealed``,
``move_tool_until_sealed``; jaw: ``set_jaw_opening``, ``open_jaws``,
``close_jaws``, ``jaw_opening_m``, ``grip_held``); the other tool's calls raise
a ConfigError that says how to switch.

:class:`SimCell` implements :class:`binpick.cell.interface.Cell` and, for the
oracle and the benchmarks, :class:`binpick.cell.truth.GroundTruthSource`.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from binpick.cell.cell_file import calibrated_models, load_cell_file
from binpick.cell.description import CellDescription
from binpick.cell.interface import Frame
from binpick.cell.sim.config import CAMERA_NAMES, SimCellConfig
from binpick.cell.sim.depth_sensor import simulate_depth
from binpick.cell.sim.faults import bump_velocities, corrupt_frame, maybe_fail_capture, maybe_protective_stop
from binpick.cell.sim.ik import ArmIK
from binpick.cell.sim.jaw_gripper import JawGripper
from binpick.cell.sim.lens import add_sensor_noise
from binpick.cell.sim.lights import apply_light_preset, set_ring_light
from binpick.cell.sim.model_index import ModelIndex, index_model
from binpick.cell.sim.motion import ArmMotion
from binpick.cell.sim.part_types import load_part_types
from binpick.cell.sim.photo_staging import PhotoStaging
from binpick.cell.sim.render import CameraRig, CameraSetup, camera_setup
from binpick.cell.sim.scene_xml import scene_xml
from binpick.cell.sim.sim_description import sim_description
from binpick.cell.sim.spawn import layered_drop_poses, slots_per_layer
from binpick.cell.sim.suction_cup import SuctionCup
from binpick.cell.sim.truth_queries import GroundTruthQueries
from binpick.cell.sim.workspace_layout import cell_workspace, in_box_xy
from binpick.cell.workspace import TRACKING_SLACK_M, WorkspaceLimits
from binpick.errors import ConfigError, ProtectiveStopError, UnknownNameError, WorkspaceViolationError
from binpick.geometry.camera import CameraIntrinsics


class SimCell(GroundTruthQueries, PhotoStaging):
    """A simulated cell episode; ``reset(seed)`` starts a fresh bin.

    The Cell calls are here; the ground-truth queries come from :class:`GroundTruthQueries`
    (:mod:`binpick.cell.sim.truth_queries`), the board and part staging for photos from
    :class:`PhotoStaging` (:mod:`binpick.cell.sim.photo_staging`).
    """

    def __init__(self, config: SimCellConfig | None = None) -> None:
        self.config = config or SimCellConfig()
        self.tool = self.config.tool
        self.part_types = load_part_types(self.config.parts, self.tool.cup_radius_m,
                                          warn_unpickable=self.tool.kind == "suction")
        self.setups = {c.name: camera_setup(c) for c in self.config.cameras}
        self.ik = ArmIK(self.tool)
        self._workspace = cell_workspace(self.config.bin, self.tool)
        self._measured_limits = self._workspace.tolerant(TRACKING_SLACK_M)
        self.rig: CameraRig | None = None
        self._description: CellDescription | None = None
        self.fault_log: list[dict[str, object]] = []  # every injected fault: kind, cell time, bin seed (truth)
        self._stopped = False  # a protective stop holds until recover()
        self.reset(self.config.seed)

    # ----------------------------------------------------------------- episode
    def reset(self, seed: int | None = None, n_parts: int | None = None, light: str | None = None) -> None:
        """Build a new bin for ``seed`` (default: the configured seed) and let it settle; ``n_parts`` and
        ``light`` replace the configured number of parts and light preset from now on."""
        seed = self.config.seed if seed is None else seed
        changes = {k: v for k, v in (("n_parts", n_parts), ("light", light)) if v is not None}
        if changes:
            self.config = dataclasses.replace(self.config, **changes)
        self.seed = seed
        rng_scene, rng_light, self._rng_faults, self._rng_noise = (
            np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(4)
        )
        type_keys = list(self.part_types)
        kinds = [type_keys[i % len(type_keys)] for i in range(self.config.n_parts)]
        radii = [float(np.linalg.norm(self.part_types[k].extent_m()) / 2) for k in kinds]
        poses = layered_drop_poses(radii, self.config.bin, rng_scene)
        instances = [(i + 1, kinds[i], p, q) for i, (p, q) in enumerate(poses)]
        canvases = {n: s.canvas for n, s in self.setups.items()}
        xml = scene_xml(self.config, self.part_types, instances, canvases, self.tool, rng_scene)
        if self.rig is not None:
            self.rig.close()
        self.model = mujoco.MjModel.from_xml_string(xml)
        self.data = mujoco.MjData(self.model)
        self.index: ModelIndex = index_model(self.model, self.config.n_parts, self.tool.kind)
        self.part_kind = {pid: kinds[pid - 1] for pid in self.index.part_ids}
        self.light = apply_light_preset(self.model, self.config.light, rng_light)
        set_ring_light(self.model, False)
        self.rig = CameraRig(self.model, self.setups, self.index.geom_part_id)
        self.motion = ArmMotion(self.model, self.data, self.index, self.ik, self.config, self._on_control_tick,
                                self.schedule_slip)
        self.status = {pid: "in_bin" for pid in self.index.part_ids}
        self.workspace_violations = 0
        self.refused_moves = 0
        self.cup: SuctionCup | None = None
        self.jaw: JawGripper | None = None
        if self.tool.kind == "jaw":
            self.jaw = JawGripper(self.model, self.data, self.index, self.config)
        else:
            self.cup = SuctionCup(self.model, self.data, self.index, self.config, self._rng_faults)
            self.cup.on_fault = self._log_fault
        self._outside = False
        self._sealed_releases = getattr(self, "_sealed_releases", 0)  # picks so far: bumps count across refills
        # the cameras' last frames (a stale band's source) outlive a new bin: the camera does not see the refill
        self._last_frames: dict[str, np.ndarray] = getattr(self, "_last_frames", {})
        self._settling = False
        self.motion.teleport_home()
        self._settle(rng_scene)

    def _settle(self, rng: np.random.Generator, max_s_per_batch: float = 1.5) -> None:
        """Drop the parts in batches onto the growing pile, letting each batch come to rest.

        Dropping everything at once from a tall stack throws parts over the
        walls; a batch per layer starts just above the pile instead. A part
        that still ends outside the bin is dropped again, then given up.
        """
        self._settling = True
        pending = list(self.index.part_ids)
        for pid in pending:
            self._park(pid, "pending")
        slots = slots_per_layer(max(self._radius(p) for p in pending), self.config.bin) if pending else 1
        redrops = {pid: 0 for pid in pending}
        while pending:
            batch, pending = pending[:slots], pending[slots:]
            top = max([self._top_z(p) for p in self._live_parts()] + [self.config.bin.floor_thickness_m])
            poses = layered_drop_poses([self._radius(p) for p in batch], self.config.bin, rng)
            for pid, (pos, quat) in zip(batch, poses, strict=True):
                self._unpark(pid, pos + np.array([0.0, 0.0, top - self.config.bin.floor_thickness_m]), quat)
            self.motion.hold(self._settled, max_s_per_batch)
            for pid in batch:
                if not self._in_bin(pid) and redrops[pid] < 2:
                    redrops[pid] += 1
                    pending.append(pid)
                    self._park(pid, "pending")
        for pid in self.index.part_ids:
            if self.status[pid] == "in_bin" and not self._in_bin(pid):
                self._park(pid, "lost")
        self._settling = False
        self.data.time = 0.0

    def _radius(self, pid: int) -> float:
        return float(np.linalg.norm(self.part_types[self.part_kind[pid]].extent_m()) / 2)

    def _top_z(self, pid: int) -> float:
        return float(self.data.qpos[self.index.part_qpos[pid] + 2]) + self._radius(pid)

    def _settled(self) -> bool:
        v = [self.data.qvel[self.index.part_dof[p] : self.index.part_dof[p] + 6] for p in self._live_parts()]
        return not v or (np.abs(np.asarray(v)[:, :3]).max() < 0.005 and np.abs(np.asarray(v)[:, 3:]).max() < 0.05)

    # ------------------------------------------------------------- interface
    @property
    def camera_names(self) -> tuple[str, ...]:
        return CAMERA_NAMES

    @property
    def workspace(self) -> WorkspaceLimits:
        return self._workspace

    def describe(self) -> CellDescription:
        """The cameras, the tool, the bin and the tray. The cameras are the simulator's own models, or with
        ``calibration`` (a ``cell.yaml``) set, what calibration measured, as a real cell reports them."""
        if self._description is None:
            mujoco.mj_forward(self.model, self.data)
            poses = {n: self.rig.T_world_camera(self.data, n) for n in self.camera_names}
            own = sim_description(self.config, self.setups, poses, self.motion.measured_tool_pose())
            if self.config.calibration is not None:
                models = calibrated_models(load_cell_file(self.config.calibration), {c.name: c for c in own.cameras})
                own = dataclasses.replace(own, cameras=tuple(models[c.name] for c in own.cameras))
            self._description = own
        return self._description

    def capture(self, camera: str) -> Frame:
        """One frame as a real camera gives it: noise and injected faults included."""
        setup = self._setup(camera)
        mujoco.mj_forward(self.model, self.data)
        set_ring_light(self.model, camera == "wrist_center")
        try:
            rgb = self.rig.rgb(self.data, camera)
        finally:
            set_ring_light(self.model, False)
        maybe_fail_capture(self, camera)
        meta: dict[str, object] = {"corrupted": False}
        if setup.config.noise_sigma_dn > 0:
            rgb = add_sensor_noise(rgb, setup.config.noise_sigma_dn, self._rng_noise)
        if self.config.faults.corrupt_frame_rate > 0 and self._rng_faults.random() < self.config.faults.corrupt_frame_rate:
            rgb = corrupt_frame(rgb, self._last_frames.get(camera, rgb), self._rng_faults)
            meta["corrupted"] = True
            self._log_fault("corrupt_frame")
        self._last_frames[camera] = rgb
        depth = self.rig.sensor_depth_m(self.data, camera) if setup.config.has_depth else None
        if depth is not None:  # holes, flying pixels, noise, quantisation (depth_sensor); registered: dark dropout
            registered = setup.depth_intrinsics is None
            depth = simulate_depth(depth, setup.intrinsics if registered else setup.depth_intrinsics,
                                   setup.config.depth_sensor, setup.config.depth_noise_m, self._rng_noise,
                                   rgb if registered else None)
        if setup.depth_intrinsics is not None:  # a separate depth sensor: its own pixels (interface.depth_intrinsics)
            meta["depth_intrinsics"] = setup.depth_intrinsics
        intrinsics, T_base_camera = self._reported_model(camera)
        return Frame(camera, rgb, depth, intrinsics, T_base_camera, float(self.data.time), meta)

    def _reported_model(self, camera: str) -> tuple[CameraIntrinsics, np.ndarray]:
        """The intrinsics and pose a frame of ``camera`` carries: the simulator's own, or with
        ``calibration`` set, the calibrated model (a tool camera at the measured tool pose)."""
        if self.config.calibration is None:
            return self.setups[camera].intrinsics, self.rig.T_world_camera(self.data, camera)
        model = self.describe().camera(camera)
        if model.mount == "fixed":
            return model.intrinsics, np.asarray(model.T_mount_camera, float)
        return model.intrinsics, self.motion.measured_tool_pose() @ np.asarray(model.T_mount_camera, float)

    def move_tool(self, T_base_tool: np.ndarray, speed_m_s: float | None = None) -> None:
        T = np.asarray(T_base_tool, float)
        maybe_protective_stop(self, T, speed_m_s)
        self.motion.move_linear(T, speed_m_s, self._check_path)

    def move_tool_until_sealed(self, T_base_tool: np.ndarray, speed_m_s: float | None = None) -> bool:
        self._suction("move_tool_until_sealed")
        T = np.asarray(T_base_tool, float)
        maybe_protective_stop(self, T, speed_m_s, self.vacuum_sealed)
        return self.motion.move_linear(T, speed_m_s, self._check_path, stop=self.vacuum_sealed) or self.vacuum_sealed()

    def recover(self) -> None:
        """Clear a protective stop, switch the tool off (suction off, or jaws open) and home."""
        self._stopped = False
        if self.tool.kind == "suction":
            self.set_suction(False)
        else:
            self.open_jaws()
        self.home()

    def _log_fault(self, kind: str) -> None:
        self.fault_log.append({"kind": kind, "t_s": float(self.data.time), "seed": int(self.seed)})

    def reachable_tool_pose(self, T_base_tool: np.ndarray, yaw_search: bool = True) -> np.ndarray | None:
        return self.motion.reachable_pose(np.asarray(T_base_tool, float), yaw_search, self._workspace)

    def tool_pose(self) -> np.ndarray:
        return self.motion.measured_tool_pose()

    @property
    def tool_kind(self) -> str:
        """``"suction"`` or ``"jaw"`` (``tool.kind`` of the config)."""
        return self.tool.kind

    def set_suction(self, on: bool) -> None:
        if self._suction("set_suction").set_pump(on):
            self._sealed_releases += 1
            n = self.config.faults.bump_every_picks
            if n and self._sealed_releases % n == 0:
                self._log_fault("bump")
                self._bump()

    def vacuum_sealed(self) -> bool:
        return self._suction("vacuum_sealed").sealed

    def set_jaw_opening(self, width_m: float) -> None:
        """Move the fingers to a pad-to-pad opening of ``width_m`` metres at the closing speed, and wait
        until they stop: at that opening, or on whatever is between them (pressing with at most
        ``tool.jaw_force_n`` per pad). The arm holds its pose meanwhile."""
        jaw = self._jaw("set_jaw_opening")
        jaw.set_goal(float(width_m))
        self.motion.hold(jaw.settled, jaw.move_time_s())

    def open_jaws(self) -> None:
        """Open fully (``tool.jaw_max_opening_m``)."""
        self.set_jaw_opening(self._jaw("open_jaws").tool.jaw_max_opening_m)

    def close_jaws(self) -> None:
        """Close until the pads stop on a part or the jaws are shut; the squeeze is bounded by the force limit."""
        self.set_jaw_opening(self._jaw("close_jaws").tool.jaw_min_opening_m)

    def jaw_opening_m(self) -> float:
        """Measured pad-to-pad opening, metres."""
        return self._jaw("jaw_opening_m").opening_m()

    def grip_held(self) -> bool:
        """The grip check (seed 003's pressure sensor): both pads press on the same part and the
        jaws are not shut on nothing. Call it after closing and lifting."""
        mujoco.mj_forward(self.model, self.data)
        return self._jaw("grip_held").read().held

    def move_tool_until_contact(self, T_base_tool: np.ndarray, speed_m_s: float | None = None,
                                force_n: float = 2.0) -> bool:
        jaw = self._jaw("move_tool_until_contact")
        if not force_n > 0:
            raise ConfigError(f"force_n must be positive newtons, got {force_n}")
        return self.motion.move_linear(np.asarray(T_base_tool, float), speed_m_s, self._check_path,
                                       stop=lambda: jaw.push_n() > force_n)

    def wait(self, seconds: float) -> None:
        self.motion.hold(lambda: False, seconds)

    def home(self) -> None:
        if self._stopped:
            raise ProtectiveStopError("the robot is protective-stopped; recover it (clear the stop and home) first")
        self.motion.move_home(self._check_path)

    def time_s(self) -> float:
        return float(self.data.time)

    # --------------------------------------------------------------- internals
    def _setup(self, camera: str) -> CameraSetup:
        if camera not in self.setups:
            raise UnknownNameError("camera", camera, self.setups)
        return self.setups[camera]

    def _suction(self, call: str) -> SuctionCup:
        if self.cup is None:
            raise ConfigError(f"{call}() is a suction-cup call, but this cell's tool is the {self.tool.kind} "
                              "gripper; use set_jaw_opening/open_jaws/close_jaws/grip_held, or configure the "
                              "suction cup (tool.kind=suction)", setting=("tool.kind", "suction"))
        return self.cup

    def _jaw(self, call: str) -> JawGripper:
        if self.jaw is None:
            raise ConfigError(f"{call}() is a parallel-jaw call, but this cell's tool is the {self.tool.kind} "
                              "cup; use set_suction/vacuum_sealed, or configure the jaw gripper (tool.kind=jaw)",
                              setting=("tool.kind", "jaw"))
        return self.jaw

    def _check_path(self, points_m: np.ndarray) -> None:
        reason = self._workspace.path_violation(points_m)
        if reason:
            self.refused_moves += 1
            raise WorkspaceViolationError(f"move refused: {reason}")

    def _on_control_tick(self) -> None:
        """Runs every control period: vacuum or finger servos, part bookkeeping, limits."""
        d, idx = self.data, self.index
        if self.cup is not None:
            self.cup.update()
        else:
            self.jaw.update()
        tcp = d.site_xpos[idx.tcp_site]
        outside = not self._measured_limits.allowed(tcp[None])[0]
        if outside and not self._outside:  # count excursions, not control periods
            self.workspace_violations += 1
        self._outside = outside
        if self._settling:
            return
        held = self.held_part()
        for pid in self._live_parts():
            if pid == held:
                continue
            p = d.qpos[idx.part_qpos[pid] : idx.part_qpos[pid] + 3]
            b = self.config.bin
            if in_box_xy(p, b.tray_center_xy_m, b.tray_inner_size_m) and p[2] < b.tray_wall_height_m:
                self._park(pid, "in_tray")
            elif p[2] < 0.05 and not self._in_bin(pid):
                self._park(pid, "lost")

    def schedule_slip(self, within_s: float) -> None:
        """Fault hook called at the start of every move: a held part may slip off during
        transport (a move that starts above the bin's rim, not the lift out of the pile)."""
        if self.cup is None:  # injected slips model a vacuum leak; the jaw has no such fault (yet)
            return
        above_rim = self.data.site_xpos[self.index.tcp_site][2] > self.config.bin.wall_height_m + 0.05
        self.cup.maybe_slip(within_s, above_rim)

    def _bump(self) -> None:
        held = self.held_part()
        live = [p for p in self._live_parts() if p != held]
        v = bump_velocities(len(live), self._rng_faults)
        for k, pid in enumerate(live):
            self.data.qvel[self.index.part_dof[pid] : self.index.part_dof[pid] + 6] = v[k]

    def _live_parts(self) -> list[int]:
        return [p for p in self.index.part_ids if self.status[p] == "in_bin"]

    def _in_bin(self, pid: int) -> bool:
        p = self.data.qpos[self.index.part_qpos[pid] : self.index.part_qpos[pid] + 3]
        b = self.config.bin
        return in_box_xy(p, b.center_xy_m, b.inner_size_m) and -0.01 < p[2] < b.wall_height_m + 0.3

    def _set_part_pose(self, pid: int, pos: np.ndarray, quat: np.ndarray) -> None:
        a, v = self.index.part_qpos[pid], self.index.part_dof[pid]
        self.data.qpos[a : a + 3], self.data.qpos[a + 3 : a + 7] = pos, quat
        self.data.qvel[v : v + 6] = 0.0
        self.data.qvel[v + 2] = -1e-4  # a moving tree is woken from sleep by the next step

    def _park(self, pid: int, status: str) -> None:
        """Take a part out of the simulation (it reached the tray, fell out, or waits to be dropped)."""
        self.status[pid] = status
        self._set_part_active(pid, False)
        self._set_part_pose(pid, np.array([-2.0 - 0.2 * pid, 2.0, -1.0]), np.array([1.0, 0, 0, 0]))

    def _unpark(self, pid: int, pos: np.ndarray, quat: np.ndarray) -> None:
        self.status[pid] = "in_bin"
        self._set_part_active(pid, True)
        self._set_part_pose(pid, pos, quat)

    def _set_part_active(self, pid: int, active: bool) -> None:
        for g in self.index.part_collision_geoms[pid]:
            self.model.geom_contype[g] = 1 if active else 0
            self.model.geom_conaffinity[g] = 3 if active else 0
        self.model.geom_rgba[self.index.part_visual_geom[pid], 3] = 1.0 if active else 0.0
        self.model.body_gravcomp[self.index.part_body[pid]] = 0.0 if active else 1.0

