"""The checklist every :class:`~binpick.cell.interface.Cell` implementation must pass.

``check_cell(cell)`` runs small checks through the Cell protocol and the cell's own
:class:`~binpick.cell.description.CellDescription` only (no simulator internals), so
the same list vets the MuJoCo cell and a hardware adapter:

* cameras: names, the description's camera models, every camera's frames (sizes,
  dtypes, depth in metres, intrinsics, pose, time stamp), unknown names;
* units: the clock under ``wait``;
* workspace: home inside the limits, refused moves (outside the reach box, below
  the safe height outside the low zones, through a wall) that leave the tool still,
  ``reachable_tool_pose``;
* the tool: suction (pump, pressure switch, a guarded move onto the bin floor) or
  jaw (open, close in free air), and the other tool's calls raising ConfigError.

With ``allow_motion=False`` the checks that move the arm or the fingers are skipped
(for a first look at a real cell). Afterwards the cell is left at home (when motion
is allowed) with the suction off or the jaws open.

Frames and units: base frame, metres, seconds; camera frames OpenCV.

Modules: :mod:`~binpick.cell.conformance.runner` (``check_cell``, ``check_names``,
``assert_conforms``), :mod:`~binpick.cell.conformance.report` (the results), the checks by topic
(:mod:`~binpick.cell.conformance.description_checks`, :mod:`~binpick.cell.conformance.camera_checks`,
:mod:`~binpick.cell.conformance.motion_checks`, :mod:`~binpick.cell.conformance.workspace_checks`,
:mod:`~binpick.cell.conformance.tool_checks`) and what they share
(:mod:`~binpick.cell.conformance.check`, :mod:`~binpick.cell.conformance.poses`:
``rigid_transform_problem`` and the tolerances).
"""
