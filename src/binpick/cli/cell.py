"""``binpick cell check``: the shared conformance checklist on a hardware cell (or its dry run)."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Annotated

import typer

from binpick.cli.common import friendly_errors, results

cell_app = typer.Typer(help="Check a hardware cell against the conformance checklist every cell passes.",
                       no_args_is_help=True)


@cell_app.command("check")
@friendly_errors
def check(
    cell_file: Annotated[Path, typer.Option("--cell", help="The cell.yaml naming the hardware drivers.")],
    dry_run: Annotated[bool, typer.Option("--dry-run", help="Drive the UR through a dry run that records what it "
                                                            "would send.")] = False,
    motion: Annotated[bool, typer.Option("--motion/--no-motion", help="Run the checks that move the arm (the "
                                                                      "tool must be in free air at home).")] = True,
    json_out: Annotated[Path | None, typer.Option("--json", help="Also write the report here.")] = None,
) -> None:
    """Run every conformance check the cell can take; exit 1 when one fails."""
    from binpick.atomic_io import write_json_atomic
    from binpick.cell.cell_file import load_cell_file
    from binpick.cell.conformance.runner import check_cell
    from binpick.wiring.hardware import hardware_cell

    cell = hardware_cell(load_cell_file(cell_file), dry_run=dry_run)
    try:
        report = check_cell(cell, allow_motion=motion)
    finally:
        cell.close()
    if json_out is not None:
        write_json_atomic(json_out, {"cell": str(cell_file), "dry_run": dry_run, "passed": report.passed,
                                     "checks": [dataclasses.asdict(r) for r in report.results]})
    from rich.markup import escape

    results.print(escape(report.summary()))
    n_fail = len(report.failures)
    results.print(f"[bold]{len(report.results) - n_fail}/{len(report.results)} checks passed[/]"
                  + (f"; {n_fail} failed" if n_fail else ""))
    if n_fail:
        raise typer.Exit(1)
