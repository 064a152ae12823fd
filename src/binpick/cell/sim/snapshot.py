"""``binpick sim snapshot``: every camera's images with their ground truth, on disk.

Layout::

    DIR/<camera>/rgb.png          the camera's image (noise and faults as configured)
    DIR/<camera>/depth.npy        float32 planar depth, metres, aligned with rgb
    DIR/<camera>/instances.png    uint16 part id per pixel, 0 = background
    DIR/<camera>/camera.json      K, dist [k1,k2,p1,p2,k3], width, height, T_world_camera
    DIR/scene.json                parts: id, name, T_world_part, visible_fraction, occluded_by
"""

from __future__ import annotations

from pathlib import Path

from binpick.atomic_io import write_json_atomic, write_npy_atomic, write_png_atomic
from binpick.cell.sim.cell import SimCell


def write_snapshot(cell: SimCell, out_dir: Path, cameras: tuple[str, ...] | None = None) -> dict:
    """Write the snapshot of the cell's current state; returns the scene record."""
    out_dir = Path(out_dir)
    cameras = cameras or cell.camera_names
    for cam in cameras:
        frame = cell.capture(cam)
        truth = cell.render_truth(cam)
        d = out_dir / cam
        write_png_atomic(d / "rgb.png", frame.rgb)
        write_npy_atomic(d / "depth.npy", truth["depth_m"].astype("float32"))
        write_png_atomic(d / "instances.png", truth["instances"].astype("uint16"))
        write_json_atomic(d / "camera.json", {**frame.intrinsics.to_dict(), "T_world_camera": frame.T_base_camera})
    vis, _ = cell.visibility("overhead")
    parts = []
    for s in cell.part_states():
        if s.status != "in_bin":
            continue
        v = vis.get(s.id)
        parts.append({
            "id": s.id,
            "name": s.name,
            "T_world_part": s.T_world_part,
            "visible_fraction": round(v.visible_fraction, 4) if v else 0.0,
            "occluded_by": list(v.occluded_by) if v else [],
        })
    scene = {
        "seed": cell.seed,
        "light": cell.light,
        "config": cell.config.to_dict(),
        "visibility_camera": "overhead",
        "parts": parts,
    }
    write_json_atomic(out_dir / "scene.json", scene)
    return scene
