"""Run the conformance checklist on a cell.

:func:`check_cell` runs the checks in order, ``final_state`` last; a failed check
that moved the arm is followed by bringing the cell back to rest (suction off or
jaws open, home). :func:`check_names` lists them; :func:`assert_conforms` raises
AssertionError listing every failure.
"""

from __future__ import annotations

from collections.abc import Callable, Collection

from binpick.cell.conformance.camera_checks import capture_check, check_unknown_camera
from binpick.cell.conformance.check import Check, CheckFailed, Run, require
from binpick.cell.conformance.description_checks import (
    check_camera_names,
    check_describe,
    check_describe_cameras,
    check_describe_regions,
    check_protocol,
)
from binpick.cell.conformance.motion_checks import (check_home, check_reachable, check_recover, check_tool_pose,
                                                   check_wait)
from binpick.cell.conformance.poses import fmt_mm, pose_close, pose_error
from binpick.cell.conformance.report import CheckResult, ConformanceReport
from binpick.cell.conformance.tool_checks import (
    JAW_OPENING_TOL_M,
    check_jaw_close,
    check_jaw_open,
    check_jaw_refuses_suction_calls,
    check_suction_floor,
    check_suction_free_air,
    check_suction_off_idempotent,
    check_suction_refuses_jaw_calls,
    jaw_param,
)
from binpick.cell.conformance.workspace_checks import check_refuse_low, check_refuse_reach, check_refuse_wall
from binpick.cell.interface import Cell
from binpick.errors import UnknownNameError

__all__ = ["check_names", "check_cell", "assert_conforms"]


def _rest(cell: Cell, allow_motion: bool) -> list[str]:
    """Suction off or jaws open, then home (with motion); what failed, if anything."""
    steps: list[tuple[str, Callable[[], object]]] = []
    if cell.tool_kind == "suction":
        steps.append(("set_suction(False)", lambda: cell.set_suction(False)))
    elif allow_motion:
        steps.append(("open_jaws()", cell.open_jaws))
    if allow_motion:
        steps.append(("home()", cell.home))
    failed = []
    for name, step in steps:
        try:
            step()
        except Exception as e:  # noqa: BLE001 — reported, the run goes on
            failed.append(f"{name} raised {type(e).__name__}: {e}")
    return failed


def _check_final_state(run: Run, allow_motion: bool) -> str:
    cell = run.cell
    failed = _rest(cell, allow_motion)
    require(not failed, "leaving the cell at rest: " + "; ".join(failed))
    notes = []
    if cell.tool_kind == "suction":
        require(not cell.vacuum_sealed(), "vacuum_sealed() is True at the end")
        notes.append("suction off")
    elif allow_motion:
        w, w_max = float(cell.jaw_opening_m()), jaw_param(cell.describe(), "jaw_max_opening_m")
        require(abs(w - w_max) <= JAW_OPENING_TOL_M, f"jaws {fmt_mm(w)} open at the end, not fully open")
        notes.append("jaws open")
    if allow_motion and run.home_pose is not None:
        mm, deg = pose_error(run.home_pose, cell.tool_pose())
        require(pose_close(run.home_pose, cell.tool_pose()),
                f"the tool ends {mm:.1f} mm / {deg:.2f}° from the home pose")
        notes.append("at home")
    return ", ".join(notes) or "nothing to restore"


def _checklist(cell: Cell) -> list[Check]:
    cams = [Check(f"capture[{n}]", capture_check(n)) for n in _safe_camera_names(cell)]
    common = [
        Check("protocol", check_protocol),
        Check("camera_names", check_camera_names),
        Check("describe", check_describe),
        Check("describe.cameras", check_describe_cameras),
        Check("describe.regions", check_describe_regions),
        Check("home.inside_workspace", check_home, moves=True),
        Check("tool_pose.rigid", check_tool_pose),
        *cams,
        Check("capture.unknown_camera", check_unknown_camera),
        Check("time.wait", check_wait),
        Check("reachable_tool_pose", check_reachable),
        Check("workspace.refuse_below_safe_height", check_refuse_low, moves=True),
        Check("workspace.refuse_outside_reach", check_refuse_reach, moves=True),
        Check("workspace.refuse_through_wall", check_refuse_wall, moves=True),
        Check("recover.at_rest", check_recover, moves=True),
    ]
    if _safe_tool_kind(cell) == "jaw":
        tool = [
            Check("jaw.open", check_jaw_open, moves=True),
            Check("jaw.close_free_air", check_jaw_close, moves=True),
            Check("jaw.suction_calls_refused", check_jaw_refuses_suction_calls),
        ]
    else:
        tool = [
            Check("suction.free_air", check_suction_free_air),
            Check("suction.off_idempotent", check_suction_off_idempotent),
            Check("suction.jaw_calls_refused", check_suction_refuses_jaw_calls),
            Check("suction.guarded_floor_seal", check_suction_floor, moves=True),
        ]
    return common + tool


def _safe_camera_names(cell: Cell) -> tuple[str, ...]:
    try:
        return tuple(str(n) for n in cell.camera_names)
    except Exception:  # noqa: BLE001 — the camera_names check reports it
        return ()


def _safe_tool_kind(cell: Cell) -> str:
    try:
        return str(cell.tool_kind)
    except Exception:  # noqa: BLE001 — the describe check reports it
        return "suction"


def check_names(cell: Cell) -> tuple[str, ...]:
    """The names of the checks ``check_cell`` runs on ``cell``, in order (``final_state`` last)."""
    return tuple(c.name for c in _checklist(cell)) + ("final_state",)


def check_cell(cell: Cell, *, allow_motion: bool = True, only: Collection[str] | None = None,
               floor_seals: bool | None = None, time_tol_s: float = 0.05) -> ConformanceReport:
    """Run the conformance checklist on ``cell``.

    Args:
        cell: the cell; its tool should be in free air at home (nothing held).
        allow_motion: run the checks that move the arm or the fingers.
        only: run just these checks (names from :func:`check_names`); ``final_state`` always runs.
        floor_seals: whether the cup must read sealed on the bare bin floor: True requires it, False or
            None (the default) accept a cell whose switch reads sealed only on parts.
        time_tol_s: how far ``wait(s)`` may miss ``s`` seconds (about a control period).

    Returns:
        One :class:`CheckResult` per check. A failed check that moved the arm is followed by an
        attempt to bring the cell back to rest (suction off, home).
    """
    checks = _checklist(cell)
    if only is not None:
        names = set(check_names(cell))
        for n in only:
            if n not in names:
                raise UnknownNameError("conformance check", n, names)
        checks = [c for c in checks if c.name in only]
    run = Run(cell, floor_seals, time_tol_s)
    results = [_run_check(run, c, allow_motion) for c in checks]
    results.append(_run_check(run, Check("final_state", lambda r: _check_final_state(r, allow_motion)), True))
    return ConformanceReport(type(cell).__name__, tuple(results))


def _run_check(run: Run, check: Check, allow_motion: bool) -> CheckResult:
    if check.moves and not allow_motion:
        return CheckResult(check.name, True, "skipped: moves the arm or the fingers (allow_motion=False)", True)
    try:
        return CheckResult(check.name, True, check.run(run))
    except CheckFailed as e:
        detail = str(e)
    except Exception as e:  # noqa: BLE001 — an unexpected error is this check's failure
        detail = f"raised {type(e).__name__}: {e}"
    if check.moves and check.name != "final_state":
        failed = _rest(run.cell, allow_motion)
        detail += f" (recovery: {'; '.join(failed)})" if failed else ""
    return CheckResult(check.name, False, detail.replace("\n", " "))


def assert_conforms(cell: Cell, **kwargs: object) -> ConformanceReport:
    """``check_cell(cell, **kwargs)``; AssertionError listing every failed check (name: detail)."""
    report = check_cell(cell, **kwargs)  # type: ignore[arg-type]
    if not report.passed:
        lines = "\n".join(f"  {r.name}: {r.detail}" for r in report.failures)
        raise AssertionError(f"{report.cell} fails {len(report.failures)} of {len(report.results)} "
                             f"conformance checks:\n{lines}")
    return report
