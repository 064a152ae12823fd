"""The ``binpick`` command."""

from __future__ import annotations

import logging
import sys

import typer

from binpick.cli.bench import bench_app
from binpick.cli.bins import bins_app
from binpick.cli.calibrate import calibrate_app
from binpick.cli.cell import cell_app
from binpick.cli.demo import demo
from binpick.cli.detect import detect
from binpick.cli.eval import eval_app
from binpick.cli.photos import photos
from binpick.cli.run import onboard, run
from binpick.cli.serve import replay, serve, stats
from binpick.cli.sim import sim_app
from binpick.cli.synth import export_app, synth
from binpick.cli.train import train

app = typer.Typer(
    help="binpick: vision-guided robotic bin picking with an embedded MuJoCo cell.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
)


@app.callback()
def _setup_logging() -> None:
    """Warnings go to stderr as one line each."""
    logging.basicConfig(level=logging.WARNING, format="warning: %(message)s", stream=sys.stderr)


app.add_typer(sim_app, name="sim")
app.add_typer(bench_app, name="bench")
app.add_typer(bins_app, name="bins")
app.add_typer(calibrate_app, name="calibrate")
app.add_typer(cell_app, name="cell")
app.add_typer(export_app, name="export")
app.add_typer(eval_app, name="eval")
app.command("synth", help="Synthesise a training dataset from a photo folder.")(synth)
app.command("demo", help="The main job: pick a 12-part bin in the cell and print a summary.")(demo)
app.command("run", help="Run a vision recipe on a fresh bin in the cell (onboards the part if needed).")(run)
app.command("onboard", help="Onboard a recipe for the parts (collect, synthesise, train; cached), pick later.")(onboard)
app.command("detect", help="Find pick candidates in image files (colour, depth, camera calibration).")(detect)
app.command("serve", help="The vision service: robot socket, HTTP API, dashboard; the simulated cell as a twin.")(serve)
app.command("replay", help="Re-run a recipe's perception on recorded service cycles (regression test).")(replay)
app.command("stats", help="Statistics of a vision service's recorded cycles.")(stats)
app.command("photos", help="Shoot backgrounds, part photos and calibration views in the cell.")(photos)
app.command("train", help="Train a recipe network (locator, segmenter, unet, normal, position, occlusion) on a dataset.")(train)

if __name__ == "__main__":
    app()
