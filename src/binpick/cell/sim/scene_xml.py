"""Assemble the cell's MJCF: table, bin, tray, lights, cameras, interferents, parts, robot.

Geom groups: 0 world (table, bin, tray, interferents), 1 robot, 2 part visuals
(rendered, ray-cast, massless, no contact), 3 part collision hulls (contact
and mass, not rendered). Bodies of parts are named ``part_<id>`` with ids from 1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from binpick.cell.sim.board import BoardSpec, board_xml
from binpick.cell.sim.config import SimCellConfig
from binpick.cell.sim.parts import PartGeometry
from binpick.cell.sim.robot_xml import (
    ToolGeometry,
    arm_actuators_xml,
    arm_defaults_xml,
    robot_body_xml,
    tool_equalities_xml,
)

# Rays that should see what a camera sees of the scene, but not the robot: world + part visuals.
RAY_GROUPS_WORLD_AND_PARTS = np.array([1, 0, 1, 0, 0, 0], dtype=np.uint8)
PART_DENSITY_KG_M3 = 600.0
PART_FRICTION = "0.8 0.01 0.001"
PART_SOLREF = "0.004 1"


@dataclass(frozen=True)
class CameraCanvas:
    """What the renderer draws for one camera: an ideal pinhole canvas."""

    width: int
    height: int
    fovy_deg: float


def _arr(a: np.ndarray, fmt: str = "{:.6g}") -> str:
    return " ".join(fmt.format(x) for x in np.asarray(a).ravel())


def _sharp_edged(vertices: np.ndarray, faces: np.ndarray, crease_rad: float = np.radians(25)):
    """Split vertices along creases so the renderer's smoothed normals keep sharp edges sharp."""
    mesh = trimesh.Trimesh(vertices, faces, process=False)
    shaded = trimesh.graph.smooth_shade(mesh, angle=crease_rad, facet_minarea=None)
    return np.asarray(shaded.vertices), np.asarray(shaded.faces)


def _mesh_assets(name: str, part: PartGeometry) -> str:
    v, f = _sharp_edged(part.visual_vertices, part.visual_faces)
    out = [f'<mesh name="{name}_vis" vertex="{_arr(v)}" face="{_arr(f, "{:d}")}"/>']
    for k, (v, f) in enumerate(part.collision_hulls):
        out.append(f'<mesh name="{name}_col{k}" vertex="{_arr(v)}" face="{_arr(f, "{:d}")}"/>')
    return "\n".join(out)


def _part_body(part_id: int, type_name: str, part: PartGeometry, pos: np.ndarray, quat: np.ndarray) -> str:
    rgba = _arr(part.rgba, "{:.3f}")
    geoms = [
        f'<geom name="part_{part_id}_vis" type="mesh" mesh="{type_name}_vis" group="2" '
        f'contype="0" conaffinity="0" density="0" rgba="{rgba}" material="part_{type_name}"/>'
    ]
    for k in range(len(part.collision_hulls)):
        geoms.append(
            f'<geom type="mesh" mesh="{type_name}_col{k}" group="3" contype="1" conaffinity="3" '
            f'density="{PART_DENSITY_KG_M3}" friction="{PART_FRICTION}" solref="{PART_SOLREF}"/>'
        )
    return (
        f'<body name="part_{part_id}" pos="{_arr(pos)}" quat="{_arr(quat)}">'
        f'<freejoint name="part_{part_id}"/>{"".join(geoms)}</body>'
    )


def _open_box(name: str, center_xy, inner_xy, wall_h: float, wall_t: float, floor_t: float, rgba: str,
              material: str) -> str:
    """An open box standing on the table (z = 0): floor slab plus four walls."""
    cx, cy = center_xy
    hx, hy = inner_xy[0] / 2, inner_xy[1] / 2
    t, h = wall_t / 2, wall_h / 2
    # Smooth plastic walls: priority 1 makes their low friction win over the parts' 0.8.
    common = (f'contype="1" conaffinity="3" group="0" rgba="{rgba}" material="{material}" '
              f'priority="1" friction="0.3 0.005 0.0001"')
    return f"""
<body name="{name}" pos="{cx} {cy} 0">
  <geom name="{name}_floor" type="box" size="{hx + wall_t} {hy + wall_t} {floor_t / 2}" pos="0 0 {floor_t / 2}" {common}/>
  <geom name="{name}_wall_px" type="box" size="{t} {hy + wall_t} {h}" pos="{hx + t} 0 {h}" {common}/>
  <geom name="{name}_wall_nx" type="box" size="{t} {hy + wall_t} {h}" pos="{-hx - t} 0 {h}" {common}/>
  <geom name="{name}_wall_py" type="box" size="{hx} {t} {h}" pos="0 {hy + t} {h}" {common}/>
  <geom name="{name}_wall_ny" type="box" size="{hx} {t} {h}" pos="0 {-hy - t} {h}" {common}/>
</body>"""


def _interferents(cfg: SimCellConfig, rng: np.random.Generator) -> str:
    """Random non-target objects and stains fixed on the bin floor (contamination)."""
    if not cfg.contamination:
        return ""
    b = cfg.bin
    hx, hy = b.inner_size_m[0] / 2 - 0.03, b.inner_size_m[1] / 2 - 0.03
    z0 = b.floor_thickness_m
    out = ['<body name="interferents">']
    for k in range(int(rng.integers(4, 8))):  # stains: flat discs and patches, no contact
        x, y = b.center_xy_m[0] + rng.uniform(-hx, hx), b.center_xy_m[1] + rng.uniform(-hy, hy)
        r = rng.uniform(0.01, 0.04)
        c = rng.uniform(0.05, 0.45, 3)
        out.append(
            f'<geom name="stain_{k}" type="cylinder" size="{r:.4f} 0.0004" pos="{x:.4f} {y:.4f} {z0 + 0.0004:.4f}" '
            f'euler="0 0 {rng.uniform(0, np.pi):.3f}" contype="0" conaffinity="0" rgba="{_arr(c, "{:.3f}")} 1"/>'
        )
    for k in range(int(rng.integers(3, 6))):  # small foreign objects: screws, nuts, clips
        x, y = b.center_xy_m[0] + rng.uniform(-hx, hx), b.center_xy_m[1] + rng.uniform(-hy, hy)
        kind = rng.choice(["box", "cylinder", "capsule", "sphere"])
        s = rng.uniform(0.004, 0.012, 3)
        size = {"box": s, "cylinder": s[:2], "capsule": s[:2], "sphere": s[:1]}[kind]
        zc = z0 + (size[0] if kind == "sphere" else size[-1] if kind != "box" else size[2])
        if kind in ("cylinder", "capsule"):  # lying on its side
            euler, zc = f"{np.pi / 2:.4f} 0 {rng.uniform(0, np.pi):.3f}", z0 + size[0]
        else:
            euler = f"0 0 {rng.uniform(0, np.pi):.3f}"
        c = rng.uniform(0.1, 0.9, 3)
        out.append(
            f'<geom name="foreign_{k}" type="{kind}" size="{_arr(size, "{:.4f}")}" pos="{x:.4f} {y:.4f} {zc:.4f}" '
            f'euler="{euler}" contype="1" conaffinity="3" rgba="{_arr(c, "{:.3f}")} 1"/>'
        )
    out.append("</body>")
    return "\n".join(out)


def scene_xml(
    cfg: SimCellConfig,
    part_types: dict[str, PartGeometry],
    instances: list[tuple[int, str, np.ndarray, np.ndarray]],
    canvases: dict[str, CameraCanvas],
    tool: ToolGeometry,
    rng: np.random.Generator,
) -> str:
    """The full cell as an MJCF string.

    Args:
        cfg: cell configuration.
        part_types: geometry per part type name (a key per distinct type).
        instances: (part id, type name, initial position (3,), quaternion wxyz (4,)) per part.
        canvases: render canvas per camera name.
        tool: tool kind and dimensions.
        rng: randomness for interferents (consumed in a fixed order).
    """
    b = cfg.bin
    ov = canvases["overhead"]
    depth_px = [c.depth_size_px for c in cfg.cameras if c.depth_size_px is not None]  # separate depth sensors
    offw = max([c.width for c in canvases.values()] + [int(w) for w, _ in depth_px])
    offh = max([c.height for c in canvases.values()] + [int(h) for _, h in depth_px])
    wrist_fovy = {n: canvases[n].fovy_deg for n in ("wrist_left", "wrist_right", "wrist_center")}
    assets = "\n".join(_mesh_assets(n, p) for n, p in part_types.items())
    materials = "\n".join(
        f'<material name="part_{n}" specular="{0.6 if n == "bracket" else 0.3}" shininess="0.5" reflectance="0"/>'
        for n in part_types
    )
    parts = "\n".join(_part_body(i, t, part_types[t], pos, q) for i, t, pos, q in instances)
    board_asset, board_body = board_xml(BoardSpec())
    shadow = "true" if cfg.shadows else "false"
    return f"""
<mujoco model="binpick_cell">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{cfg.timestep_s}" integrator="implicitfast" cone="elliptic" impratio="10"
          solver="Newton" iterations="50" ls_iterations="20">
    <!-- Resting parts sleep: their contacts are skipped until something touches them. -->
    <flag sleep="enable" multiccd="enable"/>
  </option>
  <visual>
    <global offwidth="{offw}" offheight="{offh}"/>
    <headlight ambient="0.1 0.1 0.1" diffuse="0 0 0" specular="0 0 0"/>
    <quality shadowsize="2048"/>
    <map znear="0.01" zfar="20"/>
  </visual>
  <default>{arm_defaults_xml()}</default>
  <asset>
    <texture name="table_tex" type="2d" builtin="flat" rgb1="0.55 0.5 0.45" rgb2="0.45 0.4 0.35"
             mark="random" random="0.08" markrgb="0.35 0.32 0.3" width="512" height="512"/>
    <material name="table" texture="table_tex" texrepeat="4 4"/>
    <texture name="bin_tex" type="2d" builtin="flat" rgb1="0.16 0.28 0.45" rgb2="0.16 0.28 0.45"
             mark="random" random="0.05" markrgb="0.12 0.2 0.35" width="256" height="256"/>
    <material name="bin" texture="bin_tex" texrepeat="3 3" specular="0.1"/>
    <material name="tray" rgba="0.2 0.5 0.25 1"/>
    {materials}
    {assets}
    {board_asset}
  </asset>
  <worldbody>
    <geom name="table" type="plane" size="2 2 0.05" material="table" contype="1" conaffinity="3" group="0"/>
    <light name="key" pos="{b.center_xy_m[0]} {b.center_xy_m[1]} 2.0" dir="0 0 -1" directional="true"
           castshadow="{shadow}" diffuse="0.7 0.7 0.7" specular="0.2 0.2 0.2"/>
    <light name="fill_a" pos="{b.center_xy_m[0] + 0.8} 0.6 1.5" dir="-0.5 -0.4 -1" directional="false"
           castshadow="false" diffuse="0.2 0.2 0.2" specular="0 0 0"/>
    <light name="fill_b" pos="{b.center_xy_m[0] - 0.6} -0.7 1.5" dir="0.4 0.5 -1" directional="false"
           castshadow="false" diffuse="0.2 0.2 0.2" specular="0 0 0"/>
    <camera name="overhead" pos="{b.center_xy_m[0]} {b.center_xy_m[1]} {b.floor_thickness_m + 1.0}"
            quat="1 0 0 0" fovy="{ov.fovy_deg:.6f}"/>
    {_open_box("bin", b.center_xy_m, b.inner_size_m, b.wall_height_m, b.wall_thickness_m,
               b.floor_thickness_m, "0.16 0.28 0.45 1", "bin")}
    {_open_box("tray", b.tray_center_xy_m, b.tray_inner_size_m, b.tray_wall_height_m, 0.01, 0.01,
               "0.2 0.5 0.25 1", "tray")}
    {_interferents(cfg, rng)}
    {board_body}
    {parts}
    {robot_body_xml(tool, wrist_fovy)}
  </worldbody>
  <actuator>
    {arm_actuators_xml(tool, cfg.suction_gain_n)}
  </actuator>
  <equality>
    {tool_equalities_xml(tool, [i for i, *_ in instances])}
  </equality>
</mujoco>
"""
