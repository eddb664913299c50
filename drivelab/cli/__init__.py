"""The ``drivelab`` command: one module per group of verbs, each command thin.

Grammar (docs/contracts.md): ``drivelab VERB [DRIVER] [--options]``; tracks with
``--style S --track-seed N``; ``--seed`` is the run's own random seed; ``--json``
prints one JSON object on stdout and nothing else there (progress goes to stderr).
The library does the work; a command parses options, calls it, prints.
"""

from __future__ import annotations

import typer

from . import bench, data, evaluate, pretrain, serve, study, train, world

app = typer.Typer(help="drivelab: learn to drive end to end.", no_args_is_help=True, add_completion=False)
world.register(app)
evaluate.register(app)
data.register(app)
serve.register(app)
study.register(app)
app.add_typer(train.app, name="train")
pretrain.register(app)
app.add_typer(bench.app, name="bench")

__all__ = ["app"]
