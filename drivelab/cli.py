"""The ``drivelab`` command. Each subcommand is thin: it parses, calls the library, prints.

Grammar (CONTRACTS.md): ``drivelab VERB [DRIVER] [--options]``; tracks with
``--style S --track-seed N``; ``--seed`` is the run's own random seed; ``--json``
prints one JSON object on stdout and nothing else there (progress goes to stderr).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Optional

import typer
from rich.console import Console
from rich.table import Table

import drivelab

app = typer.Typer(help="drivelab: learn to drive end to end.", no_args_is_help=True, add_completion=False)
bench_app = typer.Typer(help="Benchmarks that print ratios against peers measured in the same run.",
                        no_args_is_help=True)
app.add_typer(bench_app, name="bench")
err = Console(stderr=True)


def _print_table(title: str, rows) -> None:
    """A two-column metric/value table on stdout (for people; --json is for programs)."""
    table = Table(title=title)
    table.add_column("metric")
    table.add_column("value", justify="right")
    for label, value in rows:
        table.add_row(label, value)
    Console().print(table)


def _fail(msg: str) -> None:
    sys.stderr.write(f"error: {msg}\n")  # plain, unwrapped: people grep for it
    raise typer.Exit(2)


@app.command()
def tracks(style: str = typer.Option("road", help="road | circuit | ninety | waypoints"),
           track_seed: int = typer.Option(0, help="which track of the style"),
           waypoints: Optional[Path] = typer.Option(None, help="CSV of x,y (metres) for --style waypoints"),
           out: Path = typer.Option(Path("track.png"), help="PNG to write")):
    """Draw a track with its lanes, checkpoints, start and finish."""
    from .eval.plots import plot_track
    from .sim.bank import TrackBank
    from .sim.tracks import TrackError

    bank = TrackBank(capacity=1)
    try:
        slot = bank.slot(style, track_seed, {"path": str(waypoints)} if waypoints else None)
    except TrackError as exc:
        _fail(str(exc))
    tr = bank.track(slot)
    plot_track(bank, slot, out)
    err.print(f"{tr.style} seed {tr.seed}: {tr.length:.0f} m, min radius "
              f"{1 / max(abs(tr.curvature).max(), 1e-9):.1f} m -> {out}")


@app.command()
def drive(driver: str = typer.Argument("expert", help="expert | stanley | random"),
          style: str = typer.Option("road", help="road | circuit | ninety | waypoints"),
          track_seed: int = typer.Option(2000, help="which track (2000-2019 are the test tracks)"),
          steps: int = typer.Option(1200, help="steps of 0.05 s"),
          waypoints: Optional[Path] = typer.Option(None, help="CSV of x,y (metres) for --style waypoints"),
          termination: str = typer.Option("intervene", help="terminate | intervene"),
          seed: int = typer.Option(0, help="the run's random seed"),
          video: Optional[Path] = typer.Option(None, help="write an MP4 (GIF fallback) of the drive"),
          plot: Optional[Path] = typer.Option(None, help="write a PNG of the track and the trajectory"),
          json_out: bool = typer.Option(False, "--json", help="print one JSON object on stdout")):
    """Drive a track and report distance, |cte|, laps, interventions."""
    from rich.progress import Progress

    from .drivers import builtin_driver

    try:
        drv = builtin_driver(driver, "continuous", seed=seed)
    except ValueError as exc:
        _fail(str(exc))
    from .eval.drive import drive as run_drive

    with Progress(console=err, transient=True) as bar:
        task = bar.add_task(f"{driver} on {style} {track_seed}", total=steps)
        try:
            metrics, frames, traj = run_drive(drv, style, track_seed, steps, termination, seed,
                                              record=video is not None,
                                              progress=lambda k: bar.advance(task, k),
                                              track_params={"path": str(waypoints)} if waypoints else None)
        except ValueError as exc:
            _fail(str(exc))
    metrics = {"driver": driver, **metrics, "drivelab_version": drivelab.__version__}
    if video is not None:
        from .eval.video import write_video

        metrics["video"] = str(write_video(frames, video))
    if plot is not None:
        from .eval.plots import plot_track
        from .sim.bank import TrackBank

        bank = TrackBank(capacity=1)
        slot = bank.slot(style, track_seed, {"path": str(waypoints)} if waypoints else None)
        plot_track(bank, slot, plot, trajectory=traj,
                   title=f"{driver} on {style} {track_seed}: {metrics['distance']:.0f} m, "
                         f"{metrics['interventions']} interventions")
        metrics["plot"] = str(plot)
    if json_out:
        sys.stdout.write(json.dumps(metrics) + "\n")
        return
    def show(value) -> str:
        return "-" if value is None else f"{value:.2f}" if isinstance(value, float) else str(value)

    keys = ("steps", "distance", "mean_abs_cte", "laps", "interventions", "off_track", "finished")
    _print_table(f"{driver} on {style} track {track_seed} ({termination})", [(k, show(metrics[k])) for k in keys])
    for key in ("video", "plot"):
        if key in metrics:
            err.print(f"{key}: {metrics[key]}")


SUMMARY_ROWS = (("mlhp_mean", "Avg. MLHP", "pct"), ("mlhp_best", "Best MLHP", "pct"), ("eval_mean", "Avg. Eval", "num"),
                ("eval_best", "Best Eval", "num"), ("distance_mean", "distance (m)", "num"),
                ("laps_mean", "laps", "num2"), ("finished_fraction", "finished", "pct"),
                ("interventions_per_lap", "interventions / lap", "num2"),
                ("interventions_per_km", "interventions / km", "num2"),
                ("interventions_per_5min", "interventions / 5 min", "num2"), ("autonomy", "autonomy", "pct"),
                ("crash_rate", "crash rate", "pct"), ("lap_time_mean", "lap time (s)", "num"),
                ("progress_vs_expert", "progress vs expert", "pct"))


def _fmt(value, kind: str) -> str:
    if value is None:
        return "-"
    return f"{100 * value:.1f} %" if kind == "pct" else f"{value:.2f}" if kind == "num2" else f"{value:.1f}"


@app.command("eval")
def eval_cmd(driver: str = typer.Argument(..., help="a driver file, a run directory, or expert | stanley | random"),
             suite: str = typer.Option("road/test", help="a suite name, e.g. road/test, seed001, seed002-laps"),
             seed: int = typer.Option(0, help="the run's random seed"),
             out: Optional[Path] = typer.Option(None, help="write results.csv/json, table.md, track PNGs, videos"),
             videos: bool = typer.Option(True, help="with --out: MP4s of the best and the worst episode"),
             json_out: bool = typer.Option(False, "--json", help="print one JSON object on stdout")):
    """Evaluate a driver on a track suite: MLHP, Eval, laps, interventions, autonomy."""
    from rich.progress import Progress

    from .drivers.saved import DriverFileError, load_driver
    from .eval.evaluate import evaluate
    from .eval.suites import get_suite

    try:
        the_suite = get_suite(suite)
        drv = load_driver(driver, seed=seed)
    except (ValueError, DriverFileError) as exc:
        _fail(str(exc))
    from .drivers import PurePursuit

    cap = max(e.max_steps for e in the_suite.episodes)
    with Progress(console=err, transient=True) as bar:
        task = bar.add_task(f"expert on {suite} (the reference)", total=cap)
        reference = evaluate(PurePursuit(), the_suite, seed=seed, keep_trajectories=False,
                             progress=lambda k: bar.advance(task, k))
        task = bar.add_task(f"{driver} on {suite}", total=cap)
        result = evaluate(drv, the_suite, name=driver, seed=seed, progress=lambda k: bar.advance(task, k),
                          expert=reference)
    data = result.to_json()
    if out is not None:
        from .eval.report import write_report

        written = write_report(result, out, driver=drv, videos=videos)
        data["files"] = {k: str(v) for k, v in written.items()}
    if json_out:
        sys.stdout.write(json.dumps(data) + "\n")
        return
    _print_table(f"{driver} on {suite} (v{the_suite.version}, {the_suite.n_episodes} episodes)",
                 [(label, _fmt(data["summary"][key], kind)) for key, label, kind in SUMMARY_ROWS])
    if out is not None:
        err.print(f"report in {out}/")


@app.command()
def compare(runs: list[Path] = typer.Argument(..., help="evaluation folders (eval --out DIR) or results.json files"),
            out: Optional[Path] = typer.Option(None, help="write table.md and one bar plot per metric")):
    """Several evaluations side by side: one table, one bar plot per metric."""
    results = []
    for run in runs:
        path = run / "results.json" if run.is_dir() else run
        try:
            results.append(json.loads(path.read_text()))
        except FileNotFoundError:
            _fail(f"{path}: not found (run drivelab eval ... --out {run} first)")
        except json.JSONDecodeError as exc:
            _fail(f"{path}: not valid JSON ({exc})")
    table = Table(title="comparison")
    table.add_column("metric")
    for r in results:
        table.add_column(f"{r['driver']}\n{r['suite']}", justify="right")
    for key, label, kind in SUMMARY_ROWS:
        table.add_row(label, *[_fmt(r["summary"].get(key), kind) for r in results])
    Console().print(table)
    if out is not None:
        from .eval.plots import bar_plots
        from .eval.report import markdown_table

        out.mkdir(parents=True, exist_ok=True)
        (out / "table.md").write_text(markdown_table(results))
        for p in bar_plots(results, [(k, label) for k, label, _ in SUMMARY_ROWS], out):
            err.print(f"wrote {p}")


train_app = typer.Typer(help="Train a driver: drivelab train METHOD [--options] --out RUN_DIR.",
                        no_args_is_help=True)
app.add_typer(train_app, name="train")


def _evolution_command(method: str, title: str):
    def command(preset: Optional[str] = typer.Option(None, help="rays (default) | seed001"),
                config_file: Optional[Path] = typer.Option(None, "--config", help="experiment YAML (configs/); flags override it"),
                out: Path = typer.Option(..., help="run directory (config.yaml, metrics.jsonl, checkpoints/, driver.pt, eval/)"),
                seed: Optional[int] = typer.Option(None, help="the run's random seed (default 0)"),
                sigma: Optional[float] = typer.Option(None, help="mutation / sampling noise (preset default)"),
                pop: Optional[int] = typer.Option(None, help="population size (preset default)"),
                lr: Optional[float] = typer.Option(None, help="ES step size"),
                reward: Optional[str] = typer.Option(None, help="training reward: cte (Eq. 1) | cte_delta (Eq. 2)"),
                budget_steps: Optional[int] = typer.Option(None, help="environment steps to spend"),
                budget_minutes: Optional[float] = typer.Option(None, help="stop at the first generation after this"),
                backend: Optional[str] = typer.Option(None, help="local (default) | pool | ray"),
                workers: Optional[int] = typer.Option(None, help="pool / ray workers (default: one per core)"),
                threads: Optional[int] = typer.Option(None, help="torch + numba threads per process (default: all cores locally, 1 per worker)"),
                address: Optional[str] = typer.Option(None, help="ray: address of a running cluster"),
                sweep: Optional[str] = typer.Option(None, help="e.g. sigma=0.002,0.005,0.01: one run per value in OUT/sigma=V"),
                resume: bool = typer.Option(False, help="continue the run in OUT from its last checkpoint"),
                eval_suite: Optional[str] = typer.Option(None, help="suites to evaluate the best driver on (comma list; preset default)"),
                eval_videos: bool = typer.Option(False, help="MP4s of the best and worst test episodes"),
                json_out: bool = typer.Option(False, "--json", help="print one JSON object on stdout")):
        from .learn.evolution import sweep_values

        overrides = dict(seed=seed, sigma=sigma, pop=pop, lr=lr, reward=reward, budget_steps=budget_steps,
                         budget_minutes=budget_minutes, backend=backend, workers=workers, address=address,
                         threads=threads,
                         eval_suites=[x.strip() for x in eval_suite.split(",") if x.strip()] if eval_suite else None)
        try:
            runs = [(out, overrides)] if sweep is None else \
                [(out / f"sigma={v:g}", {**overrides, "sigma": v}) for v in sweep_values(sweep, preset or "rays", method)]
        except ValueError as exc:
            _fail(str(exc))
        results = [_train_evolution(method, preset, run_out, kw, resume, eval_videos, config_file)
                   for run_out, kw in runs]
        if json_out:
            sys.stdout.write(json.dumps(results[0] if sweep is None else {"sweep": results}) + "\n")
            return
        for r in results:
            _print_table(f"{method} ({r['preset']}) -> {r['out']}: {r['generations']} generations, "
                         f"{r['steps']:,} steps, {r['elapsed_s']:.0f} s",
                         [(f"{suite}: {label}", _fmt(s.get(key), kind)) for suite, s in r["eval"].items()
                          for key, label, kind in SUMMARY_ROWS if s.get(key) is not None])

    command.__doc__ = f"{title} (seed 001); evaluates the best driver on the preset's suites."
    return command


def _train_evolution(method, preset, out: Path, overrides: dict, resume: bool, videos: bool,
                     config_file: Optional[Path] = None) -> dict:
    from pydantic import ValidationError
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from .learn.evolution import EvolutionConfig, preset_config, run
    from .learn.rundir import RunDir, RunDirError, finish, read_config_file

    where = "options"
    try:
        if config_file is not None and not resume:
            where = str(config_file)
            data = read_config_file(config_file)
            if data.pop("method", method) != method:
                _fail(f"{config_file}: a config for another method than {method}")
            preset = preset or data.pop("preset", None) or "rays"
            config = preset_config(preset, method, **{**data, **{k: v for k, v in overrides.items() if v is not None}})
        elif resume:
            RunDir(out).start(None, resume=True)  # a checkpoint must be there
            saved = RunDir(out).read_config()
            for key in ("budget_steps", "budget_minutes", "eval_suites"):  # a resumed run may be given more budget
                if overrides.get(key) is not None:
                    saved[key] = overrides[key]
            config = EvolutionConfig(**saved)
        else:
            config = preset_config(preset or "rays", method, **overrides)
    except ValidationError as exc:
        _fail(f"{out / 'config.yaml' if resume else where}: " + "; ".join(
            f"{'.'.join(str(p) for p in e['loc']) or 'config'}: {e['msg']}" for e in exc.errors()))
    except (ValueError, RunDirError) as exc:
        _fail(str(exc))
    total = config.budget_steps
    with Progress(TextColumn("[bold]{task.description}"), BarColumn(), TextColumn("{task.fields[status]}"),
                  TimeElapsedColumn(), console=err) as bar:
        task = bar.add_task(f"{method} {config.preset}", total=total, status="starting")

        def progress(row):
            bar.update(task, completed=row["steps"] if total else None, status=(
                f"gen {row['generation']}  best {row['fitness_best'] or float('nan'):.1f}  "
                f"mean {row['fitness_mean'] or float('nan'):.1f}  val {row['val']:.1f}  "
                f"{row['steps_per_s']:,.0f} steps/s"))

        try:
            result = run(config, out, resume=resume, progress=progress, log=lambda m: err.print(m))
        except (ValueError, RunDirError, RuntimeError) as exc:
            _fail(str(exc))
    from .eval.plots import plot_curves

    rows = result.run_dir.metrics()
    plot_curves(rows, "steps", [("fitness_best", "best fitness"), ("fitness_mean", "mean fitness"),
                                ("val", "validation (Eq. 1)"), ("val_best", "best validation")],
                out / "learning_curve.png", title=f"{method} on preset {config.preset} (seed {config.seed})",
                xlabel="environment steps")
    config = result.config
    driver = config.policy.spec().driver(result.best_theta)
    err.print(f"evaluating the best driver on {', '.join(config.eval_suites)}")
    summaries = finish(result.run_dir, driver, config.eval_suites, seed=config.seed, videos=videos)
    return {"out": str(out), "method": method, "preset": config.preset, "seed": config.seed, "sigma": config.sigma,
            "generations": result.generations, "steps": result.steps, "elapsed_s": result.elapsed,
            "best_val": result.best_val, "drivelab_version": drivelab.__version__, "eval": summaries}


for _method, _title in (("es", "Evolution strategies (OpenAI ES; --es-variant in config)"),
                        ("ga", "The simple genetic algorithm of Such et al."),
                        ("rs", "Random search"), ("cmaes", "CMA-ES (pycma)")):
    train_app.command(_method)(_evolution_command(_method, _title))


data_app = typer.Typer(help="Driving datasets: statistics and histograms.", no_args_is_help=True)
app.add_typer(data_app, name="data")


@app.command()
def record(driver: str = typer.Argument("expert", help="expert | stanley | human (keyboard / joystick window)"),
           out: Path = typer.Option(..., help="dataset folder to create (IMG/ and driving_log.csv)"),
           style: str = typer.Option("circuit", help="road | circuit | ninety"),
           tracks: Optional[str] = typer.Option(None, help="track set, e.g. circuit/train (default: <style>/train)"),
           track_seed: Optional[int] = typer.Option(None, help="one track instead of a set"),
           laps: int = typer.Option(1, help="drives to record: one lap (a road: to its end) on each of this many tracks"),
           cameras: str = typer.Option("center", help="comma list of left,center,right"),
           every: int = typer.Option(1, help="write every k-th step"),
           image_format: str = typer.Option("jpg", "--format", help="jpg | png"),
           quality: int = typer.Option(90, help="JPEG quality"),
           recovery: bool = typer.Option(False, help="drift off-centre now and then; keep only the corrections"),
           height: int = typer.Option(160, help="frame height (Udacity: 160)"),
           width: int = typer.Option(320, help="frame width (Udacity: 320)"),
           seed: int = typer.Option(0, help="the run's random seed (tracks, starts, drifts)"),
           max_steps: int = typer.Option(20_000, help="stop every drive after this many steps"),
           json_out: bool = typer.Option(False, "--json", help="print one JSON object on stdout")):
    """Record driving as a Udacity-layout dataset (images per camera, steering, throttle, speed)."""
    from rich.progress import Progress

    from .data.images import DataError
    from .data.record import record as record_data
    from .drivers import builtin_driver

    cams = tuple(c.strip() for c in cameras.split(",") if c.strip())
    try:
        if driver == "human":
            from .drivers.human import HumanDriver

            drv = HumanDriver()
            if laps != 1:
                _fail("a human records one drive at a time (--laps 1)")
        else:
            drv = builtin_driver(driver, "continuous")
            drv.builtin_name = driver
        track_set = [track_seed] if track_seed is not None else (tracks or f"{style}/train")
        hook = drv.show if driver == "human" else None
        with Progress(console=err, transient=True) as bar:
            task = bar.add_task(f"recording {driver} on {style}", total=max_steps)
            summary = record_data(drv, out, style=style, tracks=track_set, laps=laps, cameras=cams, every=every,
                                  fmt=image_format, quality=quality, camera_shape=(height, width),
                                  recovery=recovery, seed=seed, max_steps=max_steps, frame_hook=hook,
                                  progress=lambda k: bar.advance(task, k))
    except (ValueError, DataError, RuntimeError) as exc:
        _fail(str(exc))
    summary["out"] = str(out)
    if json_out:
        sys.stdout.write(json.dumps(summary) + "\n")
        return
    _print_table(f"recorded {out}", [("rows", f"{summary['rows']:,}"), ("recovery rows", f"{summary['recovery_rows']:,}"),
                                     ("drives", str(summary["drives"])), ("interventions", str(summary["interventions"]))])


@data_app.command("stats")
def data_stats(data: list[Path] = typer.Argument(..., help="Udacity-layout folders or Donkey tubs"),
               out: Optional[Path] = typer.Option(None, help="PNG of the steering and throttle histograms"),
               balance: str = typer.Option("upsample", help="flatten (seed 000) | upsample (seed 002) | none"),
               skip_bad: bool = typer.Option(False, help="skip malformed rows and missing images, and count them"),
               seed: int = typer.Option(0, help="seed of the balancing draw"),
               json_out: bool = typer.Option(False, "--json", help="print one JSON object on stdout")):
    """Counts (rows, images, bad rows) and steering histograms before and after balancing."""
    import numpy as np

    from .data import DataError, read_datasets
    from .data.balance import flatten, upsample

    try:
        log = read_datasets(data, skip_bad=skip_bad)
    except (DataError, ValueError) as exc:
        _fail(str(exc))
    if balance not in ("flatten", "upsample", "none"):
        _fail(f"--balance {balance!r}: expected flatten, upsample or none")
    rng = np.random.default_rng(seed)
    idx = {"flatten": lambda: flatten(log.steering, rng), "upsample": lambda: upsample(log.steering, rng),
           "none": lambda: np.arange(len(log))}[balance]()
    images = {c: int((log.paths[c] != "").sum()) for c in log.cameras}
    stats = {"rows": len(log), "bad_rows": log.skipped, "images": images, "drives": int(len(np.unique(log.drives))),
             "recovery_rows": int(log.recovery.sum()), "balance": balance, "rows_after_balance": int(len(idx)),
             "steering_mean": float(log.steering.mean()), "steering_std": float(log.steering.std()),
             "sources": [str(d) for d in data]}
    if out is not None:
        from .eval.plots import plot_histograms

        stats["plot"] = str(plot_histograms(log, idx, balance, out))
    if json_out:
        sys.stdout.write(json.dumps(stats) + "\n")
        return
    _print_table("dataset", [("rows", f"{stats['rows']:,}"), ("bad rows skipped", str(stats["bad_rows"])),
                             *[(f"{c} images", f"{n:,}") for c, n in images.items()],
                             ("drives", str(stats["drives"])), ("recovery rows", f"{stats['recovery_rows']:,}"),
                             (f"rows after {balance}", f"{stats['rows_after_balance']:,}")])
    if out is not None:
        err.print(f"wrote {out}")


@train_app.command("bc")
def train_bc(data: Optional[list[Path]] = typer.Option(None, help="recordings (Udacity layout or Donkey tubs); repeat for several"),
             out: Path = typer.Option(..., help="run directory"),
             config_file: Optional[Path] = typer.Option(None, "--config", help="experiment YAML (configs/); flags override it"),
             model: Optional[str] = typer.Option(None, help="pilotnet (default) | cnn_mlp | resnet | vgg | densenet_bc"),
             targets: Optional[str] = typer.Option(None, help="steering (default) | steering_throttle"),
             cameras: Optional[str] = typer.Option(None, help="cameras to train on, default center,left,right"),
             memory: Optional[str] = typer.Option(None, help="n,m: n frames m rows apart (seed 002 §3.4)"),
             epochs: Optional[int] = typer.Option(None, help="default 10"),
             batch_size: Optional[int] = typer.Option(None, help="default 128"),
             lr: Optional[float] = typer.Option(None, help="default 3e-4"),
             optimizer: Optional[str] = typer.Option(None, help="adam (default) | sgd"),
             loss: Optional[str] = typer.Option(None, help="mae (default) | mse"),
             weight_decay: Optional[float] = typer.Option(None, help="default 5e-4"),
             balance: Optional[str] = typer.Option(None, help="upsample (default) | flatten | none"),
             augment: Optional[bool] = typer.Option(None, "--augment/--no-augment", help="default on"),
             patience: Optional[int] = typer.Option(None, help="early stopping, default 3"),
             seed: Optional[int] = typer.Option(None, help="the run's random seed (default 0)"),
             skip_bad: Optional[bool] = typer.Option(None, "--skip-bad", help="skip malformed rows and missing images"),
             eval_suite: Optional[str] = typer.Option(None, help="closed-loop evaluation after training (comma list; default circuit/val)"),
             resume: bool = typer.Option(False, help="continue the run in OUT from its last checkpoint"),
             json_out: bool = typer.Option(False, "--json", help="print one JSON object on stdout")):
    """Behavior cloning: a camera-to-steering network from recorded driving."""
    from pydantic import ValidationError
    from rich.progress import Progress

    from .data import DataError
    from .learn.bc import BCConfig, train
    from .learn.rundir import RunDir, RunDirError, finish, read_config_file

    where = "options"
    try:
        if resume:
            RunDir(out).start(None, resume=True)
            where, base = str(out / "config.yaml"), RunDir(out).read_config()
        elif config_file is not None:
            where, base = str(config_file), read_config_file(config_file)
        else:
            base = {}
        split = lambda v: [x.strip() for x in v.split(",") if x.strip()]  # noqa: E731
        flags = {"data": [str(d) for d in data] if data else None, "model": model, "targets": targets,
                 "cameras": split(cameras) if cameras else None,
                 "memory": [int(v) for v in memory.split(",")] if memory else None, "epochs": epochs,
                 "batch_size": batch_size, "lr": lr, "optimizer": optimizer, "loss": loss,
                 "weight_decay": weight_decay, "balance": balance, "augment": augment, "patience": patience,
                 "seed": seed, "skip_bad": skip_bad, "eval_suites": split(eval_suite) if eval_suite else None}
        config = BCConfig(**{**base, **{k: v for k, v in flags.items() if v is not None}})
    except ValidationError as exc:
        _fail(f"{where}: " + "; ".join(f"{'.'.join(str(p) for p in e['loc'])}: {e['msg']}" for e in exc.errors()))
    except RunDirError as exc:
        _fail(str(exc))
    except ValueError:
        _fail(f"--memory {memory!r}: expected n,m such as 2,4")
    try:
        with Progress(console=err) as bar:
            task = bar.add_task(f"bc {config.model}", total=None)
            result = train(config, out, resume=resume, progress=lambda k: bar.advance(task, k),
                           log=lambda msg: err.print(msg))
    except (DataError, ValueError, RunDirError) as exc:
        _fail(str(exc))
    model, seed = config.model, config.seed
    from .eval.plots import plot_curves

    rows = result["run_dir"].metrics()
    plot_curves(rows, "epoch", [("train_loss", "train loss"), ("val_loss", "validation loss"),
                                ("val_mae", "validation MAE (steering)")], out / "learning_curve.png",
                title=f"{model} behavior cloning (seed {seed})")
    suites = result["config"].eval_suites
    err.print(f"evaluating on {', '.join(suites)}")
    try:
        summaries = finish(result["run_dir"], result["driver"], suites, seed=seed)
    except ValueError as exc:
        _fail(str(exc))
    (out / "offline.json").write_text(json.dumps(result["offline"], indent=2) + "\n")
    data_out = {"out": str(out), "model": model, "seed": seed, "epochs": result["epochs"],
                "train_s": result["train_s"], "decode_s": result["decode_s"], "parameters": result["parameters"],
                "n_train": result["n_train"], "n_val": result["n_val"], "offline": result["offline"],
                "eval": summaries, "drivelab_version": drivelab.__version__}
    if json_out:
        sys.stdout.write(json.dumps(data_out) + "\n")
        return
    _print_table(f"bc {model} -> {out}", [*[(k, f"{v:.4f}") for k, v in result["offline"].items() if v is not None],
                                          *[(f"{suite}: {label}", _fmt(summary.get(key), kind))
                                            for suite, summary in summaries.items()
                                            for key, label, kind in SUMMARY_ROWS if summary.get(key) is not None]])


@bench_app.command("sim")
def bench_sim(quick: bool = typer.Option(False, help="shorter timings (noisier)"),
              json_out: Optional[Path] = typer.Option(None, "--json-out", help="also write the table as JSON")):
    """Simulator throughput and reset cost, with ratios against gymnasium CarRacing-v3."""
    import runpy

    script = Path(__file__).resolve().parent.parent / "benchmarks" / "bench_sim.py"
    if not script.is_file():
        _fail("the benchmarks live in the source checkout (benchmarks/bench_sim.py); run from a clone")
    sys.argv = [str(script)] + (["--quick"] if quick else []) + (["--json-out", str(json_out)] if json_out else [])
    runpy.run_path(str(script), run_name="__main__")


if __name__ == "__main__":
    app()
