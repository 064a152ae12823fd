"""Fault injection helpers: corrupted frames, bumps of the bin contents, failed captures and protective stops
(the last two act on the simulated cell itself, drawing from its fault generator and logging in its log)."""

from __future__ import annotations

import numpy as np

from binpick.cell.workspace import segment_points
from binpick.errors import CellError, ProtectiveStopError


def corrupt_frame(image: np.ndarray, other: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Replace a random band of ``image`` by the same band of another shot.

    Seed 001 §6.1 saw this on 2 % of its frames: part of the image belonged to
    an earlier capture. ``other`` has the image's shape.
    """
    h, w = image.shape[:2]
    out = image.copy()
    band_h = int(rng.integers(max(1, h // 5), max(2, h // 2)))
    top = int(rng.integers(0, h - band_h + 1))
    out[top : top + band_h] = other[top : top + band_h]
    if np.array_equal(out, image):  # the other shot is identical: shift it so the fault shows
        out[top : top + band_h] = np.roll(image[top : top + band_h], w // 7, axis=1)
    return out


def bump_velocities(n_parts: int, rng: np.random.Generator, speed_m_s: float = 0.5) -> np.ndarray:
    """(n,6) free-joint velocities that shove the parts sideways and a little up."""
    v = np.zeros((n_parts, 6))
    ang = rng.uniform(0.0, 2 * np.pi, n_parts)
    v[:, 0] = speed_m_s * np.cos(ang)
    v[:, 1] = speed_m_s * np.sin(ang)
    v[:, 2] = rng.uniform(0.2, 0.5, n_parts)
    v[:, 3:] = rng.normal(0.0, 3.0, (n_parts, 3))
    return v


def maybe_fail_capture(cell, camera: str) -> None:
    """Fault, drawn at ``faults.capture_failure_rate``: the capture raises CellError, half the time at once
    and half after waiting ``faults.capture_timeout_s`` (a timeout)."""
    faults = cell.config.faults
    if not (faults.capture_failure_rate > 0 and cell._rng_faults.random() < faults.capture_failure_rate):
        return
    timed_out = cell._rng_faults.random() < 0.5
    cell._log_fault("capture_failure")
    if timed_out:
        cell.motion.hold(lambda: False, faults.capture_timeout_s)
        raise CellError(f"camera {camera}: no frame within {faults.capture_timeout_s:.1f} s (timed out)")
    raise CellError(f"camera {camera}: the capture failed (no frame delivered)")


def maybe_protective_stop(cell, T: np.ndarray, speed_m_s: float | None, stop=None) -> None:
    """Raise ProtectiveStopError while the cell is stopped; or, drawn at ``faults.protective_stop_rate``,
    move half-way to ``T`` (the path checked as any move's), stop there and raise."""
    if cell._stopped:
        raise ProtectiveStopError("the robot is protective-stopped; recover it (clear the stop and home) first")
    rate = cell.config.faults.protective_stop_rate
    if not (rate > 0 and cell._rng_faults.random() < rate):
        return
    here = cell.motion.measured_tool_pose()
    mid = T.copy()
    mid[:3, 3] = 0.5 * (here[:3, 3] + T[:3, 3])
    if cell._workspace.violation(segment_points(here[:3, 3], mid[:3, 3])) is not None:
        return  # a move that would be refused is refused, not stopped
    cell.motion.move_linear(mid, speed_m_s, cell._check_path, stop=stop)
    cell._stopped = True
    cell._log_fault("protective_stop")
    raise ProtectiveStopError(f"protective stop during a move, the tool stopped at "
                              f"{np.round(cell.motion.measured_tool_pose()[:3, 3], 3).tolist()} m")
