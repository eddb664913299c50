"""``drivelab bench sim``: the simulator benchmark from a source checkout."""

from __future__ import annotations

import runpy
import sys
from pathlib import Path
from typing import Optional

import typer

from .common import fail

app = typer.Typer(help="Benchmarks that print ratios against peers measured in the same run.", no_args_is_help=True)


@app.command("sim")
def bench_sim(quick: bool = typer.Option(False, help="shorter timings (noisier)"),
              json_out: Optional[Path] = typer.Option(None, "--json-out", help="also write the table as JSON")):
    """Simulator throughput and reset cost, with ratios against gymnasium CarRacing-v3."""
    script = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_sim.py"
    if not script.is_file():
        fail("the benchmarks live in the source checkout (benchmarks/bench_sim.py); run from a clone")
    sys.argv = [str(script)] + (["--quick"] if quick else []) + (["--json-out", str(json_out)] if json_out else [])
    runpy.run_path(str(script), run_name="__main__")
