"""``drivelab serve``, ``drivelab donkey``, ``drivelab udacity``: a driver outside the built-in simulator."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from .common import err, fail
from .world import DRIVER_HELP


def register(app: typer.Typer) -> None:
    app.command()(serve)
    app.command()(donkey)
    app.command()(udacity)


def serve(driver: str = typer.Argument(..., help=DRIVER_HELP),
          bind: str = typer.Option("tcp://127.0.0.1:5555", help="ZeroMQ endpoint to bind"),
          target_speed: float = typer.Option(8.0, help="m/s the PI controller holds for a steering-only driver"),
          share: float = typer.Option(0.5, help="shared mode: the model's part of steering and throttle"),
          record: Optional[Path] = typer.Option(None, help="record every frame and the car's state here"),
          threads: Optional[int] = typer.Option(None, min=1, help="torch threads (default: torch's own)"),
          device: str = typer.Option("cpu", help="where a torch driver runs: cpu | cuda | auto"),
          max_clients: int = typer.Option(64, min=1, help="cars whose driver state is kept (the least recently "
                                                          "used is dropped beyond it)"),
          idle_s: float = typer.Option(300.0, min=0.001, help="seconds after which an idle car's state is dropped")):
    """Serve a driver to cars over ZeroMQ (the RC-car thesis's predictor): frames in, commands out."""
    from ..drivers.saved import load_driver
    from ..serve.server import Predictor, serve as run

    if threads is not None:
        import torch

        torch.set_num_threads(threads)
    try:
        predictor = Predictor(load_driver(driver, device=device), target_speed=target_speed, share=share,
                              record=record, max_clients=max_clients, idle_s=idle_s)
        run(predictor, bind, log=err.print)
    except ValueError as exc:
        fail(str(exc))


def donkey(driver: str = typer.Argument(..., help=DRIVER_HELP),
           host: str = typer.Option("127.0.0.1", help="where the Donkey simulator runs"),
           port: int = typer.Option(9091, min=1, max=65535, help="its TCP port"),
           scene: str = typer.Option("generated_road", help="generated_road | generated_track | warehouse | ..."),
           steps: int = typer.Option(1200, min=1, max=10_000_000, help="telemetry frames to drive"),
           max_cte: float = typer.Option(8.0, help="|cte| beyond it is an intervention (reset); MLHP's normaliser"),
           target_speed: float = typer.Option(2.0, help="m/s held for a steering-only driver"),
           device: str = typer.Option("cpu", help="where a torch driver runs: cpu | cuda | auto"),
           json_out: bool = typer.Option(False, "--json", help="print one JSON object on stdout")):
    """Drive the Donkey simulator over its TCP JSON protocol (no gym-donkeycar needed)."""
    from rich.progress import Progress

    import drivelab

    from ..drivers.saved import load_driver
    from ..serve.donkey import DonkeyError, drive_donkey
    from .common import emit_json, print_table

    try:
        drv = load_driver(driver, device=device)
        with Progress(console=err, transient=True) as bar:
            task = bar.add_task(f"{driver} on Donkey {scene}", total=steps)
            metrics = drive_donkey(drv, host, port, scene, steps, max_cte, target_speed,
                                   progress=lambda k: bar.advance(task, k), log=err.print)
    except (ValueError, DonkeyError) as exc:
        fail(str(exc))
    metrics = {"driver": driver, **metrics, "drivelab_version": drivelab.__version__}
    if json_out:
        emit_json(metrics)
        return
    print_table(f"{driver} on Donkey {scene}", [(k, f"{v:.3f}" if isinstance(v, float) else str(v))
                                                for k, v in metrics.items() if k not in ("driver", "scene")])


def udacity(driver: str = typer.Argument(..., help=DRIVER_HELP),
            host: str = typer.Option("127.0.0.1", help="address to listen on (0.0.0.0: other machines)"),
            port: int = typer.Option(4567, min=1, max=65535, help="the simulator connects here"),
            target_mph: float = typer.Option(9.0, help="speed held for a steering-only driver (drive.py's 9 mph)"),
            device: str = typer.Option("cpu", help="where a torch driver runs: cpu | cuda | auto")):
    """Be the Udacity simulator's drive.py: telemetry in, steering and throttle out (Ctrl-C stops)."""
    from ..drivers.saved import load_driver
    from ..serve.udacity import UdacityBridge, serve_udacity

    try:
        summary = serve_udacity(UdacityBridge(load_driver(driver, device=device), target_mph, log=err.print),
                                host, port)
    except ValueError as exc:
        fail(str(exc))
    err.print(f"stopped: {summary['frames']} frames driven, {summary['bad_telemetry']} bad, "
              f"{summary['manual']} manual")
