"""What every command shares: errors, tables for people, JSON for programs."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import typer
from rich.console import Console
from rich.table import Table

from ..eval.report import num, pct

err = Console(stderr=True)  # progress and notes: stdout stays for the table or the one JSON object
DEFAULT_TRACK_SEED = 2000  # the first test track: what `tracks` draws and `drive` drives unless told

SUMMARY_ROWS = (("mlhp_mean", "Avg. MLHP", "pct"), ("mlhp_best", "Best MLHP", "pct"), ("eval_mean", "Avg. Eval", "num"),
                ("eval_best", "Best Eval", "num"), ("distance_mean", "distance (m)", "num"),
                ("laps_mean", "laps", "num2"), ("finished_fraction", "finished", "pct"),
                ("interventions_per_lap", "interventions / lap", "num2"),
                ("interventions_per_km", "interventions / km", "num2"),
                ("interventions_per_5min", "interventions / 5 min", "num2"), ("autonomy", "autonomy", "pct"),
                ("crash_rate", "crash rate", "pct"), ("lap_time_mean", "lap time (s)", "num"),
                ("progress_vs_expert", "progress vs expert", "pct"))


def fmt(value, kind: str) -> str:
    return pct(value) if kind == "pct" else num(value, "{:.2f}" if kind == "num2" else "{:.1f}")


def fail(msg: str) -> None:
    sys.stderr.write(f"error: {msg}\n")  # plain, unwrapped: people grep for it
    raise typer.Exit(2)


PICTURE_SUFFIXES = (".png", ".pdf", ".svg")


def check_output_file(path: Path | None, flag: str, suffixes=PICTURE_SUFFIXES) -> None:
    """Before any work: ``path`` has a suffix the writer makes and a folder that takes files."""
    if path is None:
        return
    from ..files import check_writable_dir

    if path.is_dir():
        fail(f"{flag} {path}: is a folder; give a file name")
    if path.suffix.lower() not in suffixes:
        fail(f"{flag} {path}: write {' or '.join(suffixes)}")
    try:
        check_writable_dir(path.parent)  # a bare file name's parent is "."
    except OSError as exc:
        fail(f"{flag} {path}: cannot write there ({exc.strerror or exc})")


def print_table(title: str, rows) -> None:
    """A two-column metric/value table on stdout (for people; --json is for programs)."""
    table = Table(title=title)
    table.add_column("metric")
    table.add_column("value", justify="right")
    for label, value in rows:
        table.add_row(label, value)
    Console().print(table)


def summary_rows(summary: dict, prefix: str = "") -> list[tuple[str, str]]:
    return [(f"{prefix}{label}", fmt(summary.get(key), kind)) for key, label, kind in SUMMARY_ROWS
            if summary.get(key) is not None]


def emit_json(data: dict) -> None:
    sys.stdout.write(json.dumps(data) + "\n")


def split_csv(value: str) -> list[str]:
    return [x.strip() for x in value.split(",") if x.strip()]
