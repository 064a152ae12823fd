"""``binpick serve``: the vision service (robot socket, HTTP API, dashboard), over the simulated cell as a
digital twin (``--sim``, the default) with its robot-side socket; ``binpick stats`` reads its records."""

from __future__ import annotations

import json
import signal
import threading
from datetime import datetime
from pathlib import Path
from typing import Annotated

import typer

from binpick.errors import ConfigError
from binpick.cli.common import (PART_OPTION, ContaminationOpt, LightOpt, PartOpt, PartsOpt, SeedOpt,
                                camera_models_config, cell_config, console, ensure_offscreen_gl, friendly_errors,
                                results)


@friendly_errors(cell="--cell", recipe="--set", options=PART_OPTION)
def serve(
    sim: Annotated[bool, typer.Option("--sim", help="Serve the simulated cell as a digital twin, with a robot-side "
                                                    "socket (the default; --cell FILE takes its cameras, tool and "
                                                    "parts).")] = False,
    recipe: Annotated[str, typer.Option("--recipe", help="Recipe whose perception serves (binpick, unet-watershed, "
                                                         "selfsup-grasp).")] = "binpick",
    host: Annotated[str, typer.Option("--host", help="Address to listen on; anything but loopback needs "
                                                     "--token.")] = "127.0.0.1",
    http_port: Annotated[int, typer.Option("--http-port", help="HTTP API and dashboard port.")] = 8080,
    robot_port: Annotated[int, typer.Option("--robot-port", help="Robot socket port.")] = 5001,
    twin_port: Annotated[int, typer.Option("--twin-port", help="The twin's robot-side socket port.")] = 5002,
    token: Annotated[str | None, typer.Option("--token", envvar="BINPICK_TOKEN",
                                              help="Token every client must give (required off loopback).")] = None,
    run_dir: Annotated[Path | None, typer.Option("--run-dir", help="Where the cycle database and snapshots go "
                                                                   "(default runs/serve-<time>).")] = None,
    snapshots: Annotated[bool, typer.Option("--snapshots/--no-snapshots", help="Save every look.")] = True,
    keep: Annotated[int, typer.Option("--keep", help="Snapshots kept (the oldest are deleted).")] = 200,
    parts: PartsOpt = 12,
    part: PartOpt = None,
    light: LightOpt = "strong",
    seed: SeedOpt = 0,
    contamination: ContaminationOpt = False,
    cell_overrides: Annotated[list[str] | None, typer.Option(
        "--cell", help="A cell.yaml, or a cell config field, e.g. --cell faults.slip_rate=0.05.")] = None,
    overrides: Annotated[list[str] | None, typer.Option("--set", help="Override a recipe config field.")] = None,
    dry_run: Annotated[bool, typer.Option("--dry-run", help="With a hardware cell.yaml: drive the UR through a "
                                                            "dry run that records what it would send.")] = False,
) -> None:
    """Serve a recipe's perception to a robot program; Ctrl-C stops."""
    ensure_offscreen_gl()
    from binpick.atomic_io import write_json_atomic
    from binpick.service.server import ServeOptions, check_exposure, start_service
    from binpick.service.sim_twin import Recording, sim_service

    check_exposure(host, token)  # before any work
    hardware = _hardware_cell_file(cell_overrides)
    if hardware is not None:
        if sim:
            raise ConfigError(f"{hardware} names hardware drivers; --sim serves the simulated cell instead")
        return _serve_hardware(hardware, recipe, host, http_port, robot_port, token, run_dir, snapshots, keep,
                               overrides, dry_run)
    args = {"recipe": recipe, "parts": parts, "part": part, "light": light, "seed": seed,
            "contamination": contamination, "cell": cell_overrides, "set": overrides}
    # --sim is the default: the simulated cell is the cell this command drives; a cell.yaml naming hardware
    # drivers is refused with the drivers it runs (hardware adapters: docs/robot-protocol.md)
    cfg, overrides = served_cell_config(args)
    run_dir = run_dir or Path("runs") / datetime.now().strftime("serve-%Y%m%d-%H%M%S")
    svc, cell, _sim = sim_service(recipe, cfg, overrides, recording=Recording(run_dir, snapshots, keep),
                                  say=lambda m: console.print(f"[cyan]{m}"))
    running = start_service(svc, ServeOptions(host, http_port, robot_port, twin_port, token), twin_cell=cell)
    write_json_atomic(run_dir / "serve.json", {"args": args, "cell": cfg.to_dict(), "http": running.url,
                                               "robot_port": running.robot_port, "twin_port": running.twin_port})
    results.print(f"[bold]binpick serve[/]: recipe {recipe}; dashboard {running.url}/ ; robot socket "
                  f"{host}:{running.robot_port}; twin robot socket {host}:{running.twin_port}; records in {run_dir}")
    _wait_for_signal()
    running.stop()
    results.print("stopped")


def _hardware_cell_file(cell_overrides: list[str] | None) -> Path | None:
    """The ``--cell`` file that names hardware drivers, if one does."""
    from binpick.cell.cell_file import load_cell_file
    from binpick.wiring.cell_yaml import is_cell_file
    from binpick.wiring.hardware import is_hardware

    files = [Path(o) for o in cell_overrides or [] if is_cell_file(o)]
    hw = [f for f in files if is_hardware(load_cell_file(f))]
    if hw and (len(files) > 1 or len(cell_overrides or []) > len(files)):
        raise ConfigError(f"{hw[0]} names hardware drivers: give it as the only --cell (the other --cell values "
                          "are settings of the simulated cell)")
    return hw[0] if hw else None


def _serve_hardware(cell_file: Path, recipe: str, host: str, http_port: int, robot_port: int, token: str | None,
                    run_dir: Path | None, snapshots: bool, keep: int, overrides: list[str] | None,
                    dry_run: bool) -> None:
    from binpick.atomic_io import write_json_atomic
    from binpick.service.hardware_service import hardware_service
    from binpick.service.server import ServeOptions, start_service
    from binpick.service.sim_twin import Recording

    run_dir = run_dir or Path("runs") / datetime.now().strftime("serve-%Y%m%d-%H%M%S")
    svc, _cell = hardware_service(recipe, cell_file, overrides, dry_run, recording=Recording(run_dir, snapshots, keep),
                                  say=lambda m: console.print(f"[cyan]{m}"))
    running = start_service(svc, ServeOptions(host, http_port, robot_port, 0, token))
    write_json_atomic(run_dir / "serve.json", {"args": {"recipe": recipe, "cell_file": str(cell_file.resolve()),
                                                        "dry_run": dry_run, "set": overrides},
                                               "http": running.url, "robot_port": running.robot_port})
    results.print(f"[bold]binpick serve[/]: recipe {recipe} on the hardware cell {cell_file}"
                  f"{' (dry run)' if dry_run else ''}; dashboard {running.url}/ ; robot socket "
                  f"{host}:{running.robot_port}; records in {run_dir}")
    _wait_for_signal()
    running.stop()
    results.print("stopped")


def _wait_for_signal() -> None:
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_a: stop.set())
    stop.wait()


def served_cell_config(args: dict):
    """``(SimCellConfig with its camera models, the recipe's overrides)`` of ``serve``'s cell options (as
    saved in a run folder's ``serve.json``)."""
    from binpick.recipes.registry import get_recipe
    from binpick.wiring.camera_models import with_camera_models

    entry = get_recipe(args["recipe"])
    cameras, overrides = camera_models_config(args["set"])
    cfg = cell_config(args["parts"], args["part"] or list(entry.default_parts), args["light"], args["seed"],
                      args["contamination"], args["cell"])
    entry.config(overrides)  # bad settings fail here, before any work
    return with_camera_models(cfg, cameras, lambda m: console.print(f"[cyan]{m}")), overrides


@friendly_errors(recipe="--set")
def replay(
    snapshots: Annotated[Path, typer.Argument(help="A service run folder, its snapshots/ folder, or one snapshot.")],
    json_out: Annotated[Path, typer.Option("--json", help="Where to write the per-cycle report.")],
    recipe: Annotated[str | None, typer.Option("--recipe", help="Recipe to replay with (default: the one that "
                                                                "served).")] = None,
) -> None:
    """Re-run a recipe's perception on recorded cycles: did any candidate change, and how long it took."""
    ensure_offscreen_gl()
    from binpick.atomic_io import write_json_atomic
    from binpick.service.replay import replay_snapshots
    from binpick.service.sim_twin import replay_perception
    from binpick.service.snapshots import snapshot_folders

    folders = snapshot_folders(snapshots / "snapshots" if (snapshots / "snapshots").is_dir() else snapshots)
    serve_json = next((p / "serve.json" for p in (snapshots, snapshots.parent, snapshots.parent.parent)
                       if (p / "serve.json").is_file()), None)
    if serve_json is None:
        raise ConfigError(f"no serve.json in or above {snapshots}: replay takes the cell and the models from the run "
                          "folder that the service wrote")
    args = json.loads(serve_json.read_text())["args"]
    if "cell_file" in args:
        raise ConfigError(f"{serve_json} is a hardware cell's run: replay re-runs recorded cycles of the simulated "
                          "twin only, for now")
    if recipe is not None:
        args["recipe"] = recipe
    cfg, overrides = served_cell_config(args)
    perceive_for = replay_perception(args["recipe"], cfg, overrides, lambda m: console.print(f"[cyan]{m}"))
    doc = {"recipe": args["recipe"], **replay_snapshots(folders, perceive_for, lambda m: console.print(m))}
    write_json_atomic(json_out, doc)
    results.print(f"[bold]replay[/] {args['recipe']}: {doc['unchanged']}/{doc['cycles']} cycles reproduced exactly, "
                  f"median {doc['ms_median']} ms per cycle → {json_out}")


@friendly_errors
def stats(
    run_dir: Annotated[Path, typer.Argument(help="A service run folder (or its cycles.sqlite).")],
    json_out: Annotated[Path | None, typer.Option("--json", help="Also write the statistics here.")] = None,
) -> None:
    """Statistics of a service's recorded cycles."""
    from binpick.atomic_io import write_json_atomic
    from binpick.service.cycle_db import read_statistics

    db = run_dir if run_dir.suffix == ".sqlite" else run_dir / "cycles.sqlite"
    s = read_statistics(db)
    if json_out is not None:
        write_json_atomic(json_out, s)
    rate = "no outcomes" if s["success_rate"] is None else f"{100 * s['success_rate']:.1f} %"
    results.print(f"{s['looks']} looks, {s['picked']} picked / {s['picks_reported']} reported ({rate}); "
                  f"median perception {s['perception_ms_median']} ms; failures {s['failure_reasons'] or 'none'}")
