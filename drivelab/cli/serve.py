"""``drivelab serve``, ``drivelab donkey``, ``drivelab udacity``: a driver outside the built-in simulator."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from .common import err, fail
from .world import DRIVER_HELP


def register(app: typer.Typer) -> None:
    app.command()(serve)


def serve(driver: str = typer.Argument(..., help=DRIVER_HELP),
          bind: str = typer.Option("tcp://127.0.0.1:5555", help="ZeroMQ endpoint to bind"),
          target_speed: float = typer.Option(8.0, help="m/s the PI controller holds for a steering-only driver"),
          share: float = typer.Option(0.5, help="shared mode: the model's part of steering and throttle"),
          record: Optional[Path] = typer.Option(None, help="record every frame and the car's state here"),
          device: str = typer.Option("cpu", help="where a torch driver runs: cpu | cuda | auto")):
    """Serve a driver to cars over ZeroMQ (seed 002's predictor): frames in, commands out."""
    from ..drivers.saved import load_driver
    from ..serve.server import Predictor, serve as run

    try:
        predictor = Predictor(load_driver(driver, device=device), target_speed=target_speed, share=share,
                              record=record)
        run(predictor, bind, log=err.print)
    except ValueError as exc:
        fail(str(exc))
