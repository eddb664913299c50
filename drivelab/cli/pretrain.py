"""``drivelab pretrain-backbone FILE``: a tool beside the learners, not one of them - it
trains a ResNet-50 backbone (no driver, no run directory) for behavior cloning's
``resnet50_frozen`` where ImageNet weights cannot be fetched."""

from __future__ import annotations

from pathlib import Path

import typer

from .common import emit_json, err, print_table


def register(app: typer.Typer) -> None:
    app.command("pretrain-backbone")(pretrain_backbone)


def pretrain_backbone(out: Path = typer.Argument(..., help="state dict file to write (torchvision ResNet-50 layout)"),
                      minutes: float = typer.Option(10.0, min=0.1, help="training time"),
                      batch_size: int = typer.Option(32, min=2, help="frames per step"),
                      seed: int = typer.Option(0, min=0, max=2**32 - 1, help="the run's random seed"),
                      json_out: bool = typer.Option(False, "--json", help="print one JSON object on stdout")):
    """Pretrain a ResNet-50 backbone on lane-geometry regression from simulator frames, for
    `train bc --model resnet50_frozen --backbone-weights FILE` where ImageNet weights cannot be fetched."""
    from rich.progress import Progress

    from ..learn.pretrain import pretrain_backbone as run

    with Progress(console=err, transient=True) as bar:
        task = bar.add_task("pretraining ResNet-50", total=minutes * 60.0)
        summary = run(out, minutes=minutes, batch_size=batch_size, seed=seed,
                      progress=lambda done, total, status: bar.update(task, completed=done, description=status),
                      log=err.print)
    if json_out:
        emit_json(summary)
        return
    print_table(f"backbone {out}", [(k, str(v)) for k, v in summary.items() if k != "out"])
