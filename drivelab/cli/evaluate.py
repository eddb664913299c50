"""``drivelab eval`` and ``drivelab compare``: a driver on a suite; several side by side."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

import typer
from rich.console import Console
from rich.table import Table

from ..files import check_writable_dir
from .common import SUMMARY_ROWS, emit_json, err, fail, fmt, print_table
from .world import DRIVER_HELP, OBS_MODE_HELP


def register(app: typer.Typer) -> None:
    app.command("eval")(eval_cmd)
    app.command()(compare)


def _writable_dir(out: Path, option: str) -> None:
    """Fail before the work if ``out`` cannot hold the results (nothing is lost later)."""
    try:
        check_writable_dir(out)
    except NotADirectoryError:
        fail(f"{option} {out}: is a file, not a folder")
    except OSError as exc:
        fail(f"{option} {out}: cannot write there ({exc.strerror or exc})")


def _not_anothers_report(out: Path, driver, name: str, suite) -> None:
    """An evaluation folder holds one driver's report on one suite: refuse to mix in another's."""
    from ..drivers.saved import driver_fingerprint

    try:
        before = json.loads((out / "results.json").read_text())
    except (OSError, ValueError):
        return
    who = before.get("driver_fingerprint")  # reports from before fingerprints: the driver's name
    same = (who == driver_fingerprint(driver) if who else before.get("driver") == name) and \
        before.get("suite") == suite.name
    if not same:
        fail(f"--out {out}: holds the evaluation of {before.get('driver', 'another driver')} on "
             f"{before.get('suite', '?')} (its videos and track pictures too); choose another folder, or remove it")


def eval_cmd(driver: str = typer.Argument(..., help=DRIVER_HELP),
             suite: str = typer.Option("road/test", help="a suite name, e.g. road/test, seed001, seed002-laps"),
             seed: int = typer.Option(0, min=0, max=2**32 - 1, help="the run's random seed"),
             device: str = typer.Option("cpu", help="where a torch driver runs: cpu | cuda | auto"),
             obs_mode: Optional[str] = typer.Option(None, help=OBS_MODE_HELP),
             out: Optional[Path] = typer.Option(None, help="write results.csv/json, table.md, track PNGs, videos "
                                                          "(a drive cut off goes on from there when run again)"),
             videos: bool = typer.Option(True, help="with --out: MP4s of the best and the worst episode"),
             json_out: bool = typer.Option(False, "--json", help="print one JSON object on stdout")):
    """Evaluate a driver on a track suite: MLHP, Eval, laps, interventions, autonomy."""
    from rich.progress import Progress

    from ..drivers import PurePursuit
    from ..drivers.saved import load_driver
    from ..eval.evaluate import evaluate
    from ..eval.suites import get_suite

    try:
        the_suite = get_suite(suite)
        drv = load_driver(driver, seed=seed, device=device, obs_mode=obs_mode)
    except ValueError as exc:
        fail(str(exc))
    if out is not None:
        _writable_dir(out, "--out")
        _not_anothers_report(out, drv, driver, the_suite)
    cap = max(e.max_steps for e in the_suite.episodes)
    with Progress(console=err, transient=True) as bar:
        task = bar.add_task(f"expert on {suite} (the reference)", total=cap)
        reference = evaluate(PurePursuit(), the_suite, seed=seed, keep_trajectories=False,
                             progress=lambda k: bar.advance(task, k))
        task = bar.add_task(f"{driver} on {suite}", total=cap)
        result = evaluate(drv, the_suite, name=driver, seed=seed, progress=lambda k: bar.advance(task, k),
                          expert=reference, keep_poses=out is not None and videos,
                          checkpoint=None if out is None else out / "in_flight.pkl")
    from ..drivers.saved import driver_fingerprint

    result.driver_fingerprint = driver_fingerprint(drv)
    data = result.to_json()
    if out is not None:
        from ..eval.report import write_report

        written = write_report(result, out, driver=drv, videos=videos)
        data["files"] = {k: str(v) for k, v in written.items()}
    if json_out:
        emit_json(data)
        return
    print_table(f"{driver} on {suite} (v{the_suite.version}, {the_suite.n_episodes} episodes)",
                [(label, fmt(data["summary"][key], kind)) for key, label, kind in SUMMARY_ROWS])
    if out is not None:
        err.print(f"report in {out}/")


def compare(runs: list[Path] = typer.Argument(..., help="evaluation folders (eval --out DIR) or results.json files"),
            out: Optional[Path] = typer.Option(None, help="write table.md and one bar plot per metric")):
    """Several evaluations side by side: one table, one bar plot per metric."""
    results = []
    for run in runs:
        path = run / "results.json" if run.is_dir() else run
        try:
            results.append(json.loads(path.read_text()))
        except FileNotFoundError:
            fail(f"{path}: not found (run drivelab eval ... --out {run} first)")
        except json.JSONDecodeError as exc:
            fail(f"{path}: not valid JSON ({exc})")
    table = Table(title="comparison")
    table.add_column("metric")
    for r in results:
        table.add_column(f"{r['driver']}\n{r['suite']}", justify="right")
    for key, label, kind in SUMMARY_ROWS:
        table.add_row(label, *[fmt(r["summary"].get(key), kind) for r in results])
    Console().print(table)
    if out is not None:
        from ..eval.plots import bar_plots
        from ..eval.report import markdown_table

        _writable_dir(out, "--out")
        (out / "table.md").write_text(markdown_table(results))
        for p in bar_plots(results, list(SUMMARY_ROWS), out):
            err.print(f"wrote {p}")
