"""``drivelab study CONFIG.yaml --out DIR``: learners x seeds, evaluated alike, one report."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from .common import emit_json, err, fail, print_table


def register(app: typer.Typer) -> None:
    app.command("study")(study_cmd)


def study_cmd(config: Path = typer.Argument(..., help="a study file, or the name of a shipped one (quick, seed001, ...: configs/studies/)"),
              out: Path = typer.Option(..., help="study folder: data/, runs/<learner>/seed=<s>/, report.html"),
              backend: str = typer.Option("local", help="local | ray"),
              workers: int = typer.Option(1, min=1, help="jobs at once (local: processes sharing the cores)"),
              address: Optional[str] = typer.Option(None, help="ray: the cluster to join (default: a local Ray)"),
              dry_run: bool = typer.Option(False, "--dry-run", help="print the plan and its estimated time, run nothing"),
              report_only: bool = typer.Option(False, "--report-only", help="write the report from the runs so far"),
              learners: Optional[str] = typer.Option(None, "--only", metavar="NAME[,NAME...]",
                                                     help="run only these learners (and the recordings they need), "
                                                          "to split a study over machines or cores"),
              json_out: bool = typer.Option(False, "--json", help="print one JSON object on stdout")):
    """Run a comparison study (resumable: a finished run is never run again), then write report.html."""
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from ..study import only, plan, read_study, run_study, write_report

    if backend not in ("local", "ray"):
        fail(f"--backend {backend!r}: expected local or ray")
    try:
        study = read_study(config)
        jobs = plan(study, out)
        names = None if learners is None else [name.strip() for name in learners.split(",") if name.strip()]
        chosen = only(jobs, names)
    except (ValueError, OSError) as exc:
        fail(str(exc))
    if dry_run:
        todo = [j for j in chosen if not j.done]
        rows = [(j.key + ("  (done)" if j.done else ""), f"{j.estimate_s / 60:.1f} min"
                 + (f", after {', '.join(j.needs)}" if j.needs else "")) for j in chosen]
        total = sum(j.estimate_s for j in todo) / 60
        if json_out:
            emit_json({"jobs": [{"key": j.key, "done": j.done, "needs": j.needs, "estimate_s": round(j.estimate_s, 1)}
                                for j in chosen], "estimate_s": round(60 * total / max(workers, 1), 1)})
            return
        print_table(f"study {study.name}: {len(todo)} of {len(chosen)} jobs to run, about {total / max(workers, 1):.0f} "
                    f"min with {workers} worker(s) (rates of 2 quiet cores)", rows)
        return
    if not report_only:
        with Progress(TextColumn("[bold]{task.description}"), BarColumn(), TextColumn("{task.fields[status]}"),
                      TimeElapsedColumn(), console=err) as bar:
            task = bar.add_task(f"study {study.name}", total=len(chosen), status="starting")
            try:
                run_study(study, out, backend=backend, workers=workers, address=address, log=err.print, learners=names,
                          progress=lambda done, total, status: bar.update(task, completed=done, status=status))
            except (ValueError, RuntimeError, OSError) as exc:
                fail(str(exc))
    try:
        written = write_report(study, jobs, out)
    except ValueError as exc:
        fail(str(exc))
    if json_out:
        emit_json({"report": str(written["html"]), "markdown": str(written["md"]),
                   "runs": [str(j.out) for j in jobs if j.kind == "run"]})
        return
    err.print(f"report: {written['html']} (and {written['md']})")
