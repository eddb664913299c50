"""What every learner shares: the config base, the run (train -> curve -> driver -> eval
-> result.json), resume checks and the result.

A method module (``es.py``, ``bc.py``, ...) provides ``Config`` (a subclass of
:class:`LearnerConfig`) and ``train(config, run_dir, resume, progress, log) ->
Trained``; :func:`run` does the rest, the same way for every method:

    check OUT (a fresh run needs it free; a resumed one may change only the budget,
        the evaluation and how it computes)
    trained  <- method.train(...)            # writes config.yaml, metrics.jsonl, checkpoints/
    learning_curve.png                       # from metrics.jsonl, the method's panels
    driver.pt and eval/<suite>/              # the trained driver on the config's suites
    result.json                              # exactly what ``drivelab train ... --json`` prints

A method's ``train`` holds only its own loop: :func:`begin` writes config.yaml or hands
back the checkpoint (with metrics.jsonl cut back to it), :class:`Budget` keeps the training
time across resumes and says when the minutes or steps are spent, and the RunDir stamps every checkpoint with
its method.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Literal

from pydantic import Field, ValidationError, model_validator

import drivelab

from ..files import atomic_write
from .rundir import RunDir, RunDirError, SuiteNames, read_config_file
from .settings import RewardName, Section, resumable, setting

Progress = Callable[[float, float | None, str], None]  # (done, total or None, status)
MAX_SEED = 2**32 - 1  # seeds feed numpy's and torch's generators, and seed * constants stay in 64 bits


class ConfigError(ValueError):
    """A config that does not validate, or a resumed run that changes a fixed setting."""


class Selection(Section):
    """How a run picks the network it hands back: the same rule for every method that selects.

    The candidate (ES's mean, the GA's elite candidates, CMA-ES's mean, random search's
    draw, DDQN's greedy Q-network) drives fixed episodes - the first ``episodes`` tracks of
    ``tracks``, each from its start - for at most ``steps`` steps, scored by ``reward``; the
    candidate with the best mean score is kept. The tracks are never ones a reported suite
    drives (``learn.run`` refuses an overlap). A study's ``selection:`` sets this for all
    its learners.
    """

    tracks: str | None = Field(None, description="track set of the selection episodes (default: <style>/val)")
    episodes: int = Field(4, ge=1, le=20, description="selection episodes: the set's first tracks")
    steps: int = Field(1200, ge=1, description="steps per selection episode")
    every: int | None = Field(None, ge=1, description="environment steps between selections (default: the "
                                                      "method's own: each generation; DDQN 20,000)")
    reward: RewardName | None = Field(None, description="reward the episodes are scored with (default: the run's "
                                                        "training reward)")

    def reward_of(self, config) -> str:
        return self.reward or config.reward

    def due(self, steps: int, last: int, final: bool, default_every: int | None = None) -> bool:
        """Whether a selection is due at ``steps`` (the last one at ``last``): each generation
        when neither ``every`` nor the method's ``default_every`` is set, else every that many
        steps; and always at the run's end (``final``)."""
        every = self.every or default_every
        return every is None or steps - last >= every or final

    def track_seeds(self, style: str) -> list[int]:
        from ..sim.tracks import track_set

        return track_set(style, self.tracks or f"{style}/val")[:self.episodes]


class LearnerConfig(Section):
    """The fields every method has; a method's own settings live in its section."""

    method: str
    seed: int = setting(0, "the run's random seed", flag=True, ge=0, le=MAX_SEED)
    # budget, evaluation and compute may change on resume (results do not depend on the
    # device, the threads or the backend)
    budget_minutes: float | None = setting(None, "stop at the first generation or epoch after this many minutes",
                                           flag=True, resumable=True, gt=0)
    device: Literal["auto", "cpu", "cuda"] = setting("auto", "where torch runs (auto: CUDA when torch sees it)",
                                                     flag=True, resumable=True)
    threads: int | None = setting(None, "torch + numba threads (default: all cores locally, 1 per worker)",
                                  flag=True, resumable=True, ge=1)
    eval_suites: SuiteNames = setting(["road/test"], "suites the trained driver is evaluated on (comma list)",
                                      flag="eval-suite", resumable=True)
    eval_videos: bool = setting(False, "MP4s of the best and worst episode of each suite", flag=True, resumable=True)
    eval_pictures: bool = setting(True, "a picture of each evaluated track with the driven trajectories",
                                  flag=True, resumable=True)

    @model_validator(mode="before")
    @classmethod
    def _before_the_selection_rule(cls, data):
        """Runs made before the one selection rule wrote ``val_episodes``, ``val_steps`` (and
        DDQN ``eval_every``) and always selected with Eq. 1: read as that ``selection``, so
        such a run folder still resumes as it ran."""
        old = ("val_episodes", "episodes"), ("val_steps", "steps"), ("eval_every", "every")
        if not isinstance(data, dict) or not any(key in data for key, _ in old):
            return data
        data, selection = dict(data), dict(data.get("selection") or {})
        for key, new in old:
            if key in data:
                selection.setdefault(new, data.pop(key))
        data["selection"] = {"reward": "cte", **selection}
        return data

    def preset_name(self) -> str | None:
        return getattr(self, "preset", None)

    def selection_rule(self) -> str | None:
        """How the run picks the network it hands back, in words (result.json's
        ``selection``): the shared :class:`Selection` episodes, or a method's own rule."""
        sel = getattr(self, "selection", None)
        if sel is None:
            return None
        style = getattr(self, "style", "road")
        cadence = sel.every or getattr(self, "SELECT_EVERY", None)  # None: each generation
        every = f"every {cadence:,} steps" if cadence else "each generation"
        return (f"{sel.episodes} episode(s) of {sel.steps} steps on {sel.tracks or style + '/val'}, "
                f"reward {sel.reward_of(self)}, {every}")


@dataclass
class Trained:
    """What a method's ``train`` hands back to :func:`run`."""

    config: LearnerConfig
    driver: Any
    summary: dict  # method-specific numbers for result.json (steps, generations, epochs, offline metrics...)
    curve_x: tuple[str, str]  # (metrics.jsonl key, axis label)
    curve_panels: list[tuple[str, list[tuple[str, str]]]]  # (y label, [(metrics key, legend)])
    curve_title: str = ""


# -- the run lifecycle a method's train() uses ------------------------------------------
def begin(run_dir: RunDir, config: LearnerConfig, resume: bool, covers: Callable[[dict, dict], bool]) -> dict | None:
    """Begin a method's training: a fresh run writes config.yaml and gets None; a resumed
    one gets its checkpoint (refused when another method wrote it) with metrics.jsonl cut
    back to the rows ``covers(row, checkpoint)`` keeps - those the checkpoint includes."""
    if not resume:
        run_dir.write_config(config.model_dump())
        return None
    checkpoint = run_dir.load_checkpoint()
    run_dir.truncate_metrics(lambda row: covers(row, checkpoint))
    return checkpoint


class Budget:
    """A run's budget: training time across resumes (a checkpoint keeps ``elapsed``) against
    ``budget_minutes``, and environment steps against ``budget_steps`` for the methods that
    count them. ``lap()`` starts timing a unit of work (a generation, an epoch), ``stop()``
    adds it; ``now()`` and ``spent()`` count the unit under way."""

    def __init__(self, minutes: float | None, elapsed: float = 0.0, steps: int | None = None):
        self.minutes, self.elapsed, self.steps = minutes, float(elapsed), steps
        self._since: float | None = None

    def lap(self) -> None:
        self._since = time.perf_counter()

    def stop(self) -> float:
        """Add the unit under way; returns its seconds."""
        seconds = self.running()
        self.elapsed += seconds
        self._since = None
        return seconds

    def running(self) -> float:
        """Seconds of the unit under way."""
        return 0.0 if self._since is None else time.perf_counter() - self._since

    def now(self) -> float:
        return self.elapsed + self.running()

    def spent(self, steps: int | None = None) -> bool:
        """Out of minutes, or (given the steps taken) out of steps."""
        if self.steps is not None and steps is not None and steps >= self.steps:
            return True
        return self.minutes is not None and self.now() >= 60.0 * self.minutes


@dataclass
class RunResult:
    out: Path
    result: dict  # result.json
    driver: Any = field(repr=False)
    config: LearnerConfig = field(repr=False, default=None)


# -- configs ------------------------------------------------------------------------
def deep_merge(base: dict, update: dict) -> dict:
    """``update`` over ``base``; nested mappings merge, ``None`` in ``update`` keeps ``base``."""
    out = dict(base)
    for key, value in update.items():
        if value is None:
            continue
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = deep_merge(out[key], value)
        else:
            out[key] = value
    return out


def validate(cls: type[LearnerConfig], data: dict, source: str) -> LearnerConfig:
    """Build a config; a validation error names the source and each field at fault."""
    try:
        return cls(**data)
    except ValidationError as exc:
        raise ConfigError(f"{source}: " + "; ".join(
            f"{'.'.join(str(p) for p in e['loc']) or 'config'}: {e['msg']}" for e in exc.errors())) from None


def flatten(data: dict, prefix: str = "") -> dict[str, Any]:
    out = {}
    for key, value in data.items():
        if isinstance(value, dict) and value and key != "model":
            out.update(flatten(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def check_resume(saved: LearnerConfig, config: LearnerConfig, where: Path) -> None:
    """A resumed run continues the saved one: only settings marked resumable may differ."""
    a, b = flatten(saved.model_dump()), flatten(config.model_dump())
    free = resumable(type(config))
    changed = [k for k in sorted(set(a) | set(b))
               if a.get(k) != b.get(k) and not any(k == p or k.startswith(p + ".") for p in free)]
    if changed:
        k = changed[0]
        raise ConfigError(f"{where}: a resumed run may change only its budget, evaluation and compute settings; "
                          f"{k} was {a.get(k)!r}, now {b.get(k)!r}" + (f" (and {len(changed) - 1} more)" if len(changed) > 1 else "")
                          + ". Start a new run in another --out to change it")


# -- the run ------------------------------------------------------------------------
def run(config: LearnerConfig, out, resume: bool = False, progress: Progress | None = None,
        log: Callable[[str], None] | None = None) -> RunResult:
    """Train ``config`` into the run directory ``out`` and evaluate the result.

    Writes config.yaml, metrics.jsonl, checkpoints/, learning_curve.png, driver.pt,
    eval/<suite>/ and result.json. ``resume=True`` continues the run in ``out`` from its
    last checkpoint (``config`` may differ from the saved one only in the budget, the
    evaluation suites and the compute settings). ``progress(done, total, status)`` and
    ``log(message)`` report as it goes.
    """
    import torch  # imported once a run starts, not with the CLI

    from ..parallel.backends import threads_fixed
    from . import METHODS

    if config.method not in METHODS:
        raise ConfigError(f"unknown method {config.method!r}; expected one of {', '.join(METHODS)}")
    method = METHODS[config.method]
    progress = progress or (lambda done, total, status: None)
    log = log or (lambda message: None)
    from .splits import check_disjoint, run_sets

    check_disjoint(config, str(out))  # before any work: reported tracks are never learned or selected on
    run_dir = RunDir(out, warn=log, method=config.method)
    if resume:
        run_dir.check_resumable()
        data = run_dir.read_config()
        if data.get("method") != config.method:
            raise RunDirError(f"{run_dir.path}: holds a {data.get('method')} run, not {config.method}")
        check_resume(validate(method.config, data, str(run_dir.path / "config.yaml")), config, run_dir.path)
    else:
        run_dir.check_fresh()
        if run_dir.path.is_dir() and any(run_dir.path.iterdir()):  # a run that never checkpointed: start clean
            log(f"{run_dir.path}: a run that never reached its first checkpoint was here; starting afresh")
            run_dir.discard_unstarted()
    t0 = time.perf_counter()
    try:
        with threads_fixed(config.threads):
            threads = torch.get_num_threads()  # torch's sums differ in the last bits between counts: said with the result
            trained = method.train(config, run_dir, resume=resume, progress=progress, log=log)
    except BaseException:
        if not resume:
            run_dir.discard_unstarted()  # a run that never checkpointed leaves nothing behind
        raise
    from ..eval.plots import plot_curves

    rows = run_dir.metrics()
    plot_curves(rows, trained.curve_x, trained.curve_panels, run_dir.path / "learning_curve.png",
                title=trained.curve_title)
    config = trained.config
    log(f"evaluating the trained driver on {', '.join(config.eval_suites)}")
    with threads_fixed(config.threads):  # the evaluation's torch sums on the run's count too
        evaluations = finish(run_dir, trained.driver, config.eval_suites, seed=config.seed,
                             videos=config.eval_videos, pictures=config.eval_pictures, progress=progress)
    result = {"out": str(run_dir.path), "method": config.method, "preset": config.preset_name(),
              "reward": getattr(config, "reward", None), "seed": config.seed,
              **trained.summary, "wall_s": round(time.perf_counter() - t0, 2),  # this process; train_s spans resumes
              "torch_threads": threads, "drivelab_version": drivelab.__version__, "source": source_commit(),
              "selection": config.selection_rule(),
              "tracks": run_sets(config), "eval": evaluations}
    atomic_write(run_dir.path / "result.json", json.dumps(result, indent=1) + "\n")
    return RunResult(run_dir.path, result, trained.driver, config)


def source_commit() -> str | None:
    """The git commit of the drivelab source that ran (``+dirty`` when the package or its
    configs differ from it), or None outside a git checkout (an installed wheel)."""
    import subprocess

    root = Path(drivelab.__file__).resolve().parent.parent
    if not (root / "pyproject.toml").is_file():  # an installed package, not a source checkout
        return None
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10)
        if head.returncode != 0:
            return None
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--", "drivelab", "configs"],
                               capture_output=True, text=True, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return head.stdout.strip() + ("+dirty" if dirty else "")


def finish(run_dir: RunDir, driver, suites: list[str], seed: int = 0, videos: bool = False,
           pictures: bool = True, progress: Progress | None = None) -> dict[str, dict]:
    """Save ``driver.pt`` and evaluate it on each suite into ``eval/<suite>/``.

    A suite whose report is already there for this driver (same fingerprint, suite
    version and seed: a resumed run cut off after it) is not driven again; only
    missing videos are made. One cut off while it drove goes on from its checkpoint
    (``eval/<suite>/in_flight.pkl``, see :func:`..eval.evaluate.evaluate`). Returns, per
    suite, the evaluation entry of result.json: suite name and version, episode count,
    seeds and the summary.
    """
    from ..drivers.saved import driver_fingerprint, save_driver
    from ..eval.evaluate import EvaluationResult, evaluate
    from ..eval.report import write_report, write_videos
    from ..eval.suites import get_suite

    save_driver(driver, run_dir.path / "driver.pt")
    fingerprint = driver_fingerprint(driver)
    out = {}
    for name in suites:
        suite = get_suite(name)
        folder = run_dir.path / "eval" / name.replace("/", "_")
        data = _reusable_report(folder / "results.json", suite, seed, fingerprint)
        if data is not None:
            if videos:
                write_videos(driver, EvaluationResult(suite, data["driver"], seed, data["episodes"], data["summary"]),
                             folder, missing_only=True)
        else:
            cap = max(e.max_steps for e in suite.episodes)
            done = [0]

            def step(k, name=name):
                done[0] += k
                if progress is not None:
                    progress(done[0], cap, f"evaluating on {name}")

            # the pictures and videos draw the trajectories and poses; a run cut off mid-drive goes on from in_flight.pkl
            result = evaluate(driver, suite, name=str(run_dir.path.name), seed=seed, progress=step,
                              keep_trajectories=pictures, keep_poses=videos, checkpoint=folder / "in_flight.pkl")
            result.driver_fingerprint = fingerprint
            write_report(result, folder, driver=driver, videos=videos)
            data = result.to_json()
        out[name] = {k: data[k] for k in ("suite", "suite_version", "n_episodes", "seed", "track_seeds", "summary")}
    return out


def _reusable_report(path: Path, suite, seed: int, fingerprint: str) -> dict | None:
    """The results.json at ``path`` if it is this driver's evaluation on this suite version
    with this seed, else None (then the suite is driven again and the report rewritten)."""
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    same = (data.get("driver_fingerprint"), data.get("suite"), data.get("suite_version"), data.get("seed"),
            len(data.get("episodes", []))) == (fingerprint, suite.name, suite.version, seed, suite.n_episodes)
    return data if same else None


def make_config(method_name: str, preset: str | None = None, file: str | Path | None = None,
                resume_from: str | Path | None = None, **overrides) -> LearnerConfig:
    """A validated config for a method: the preset's defaults, then ``file`` (an
    experiment YAML), then ``overrides`` (nested sections as dicts: ``es={"lr": 0.1}``;
    ``None`` keeps); ``resume_from=RUN_DIR`` starts from the run's saved config.yaml."""
    from . import METHODS

    if method_name not in METHODS:
        raise ConfigError(f"unknown method {method_name!r}; expected one of {', '.join(METHODS)}")
    method = METHODS[method_name]
    if resume_from is not None:
        run_dir = RunDir(resume_from)
        run_dir.check_resumable()
        source = str(run_dir.path / "config.yaml")
        data = run_dir.read_config()
        if data.get("method") != method_name:
            raise RunDirError(f"{run_dir.path}: holds a {data.get('method')} run, not {method_name}")
    else:
        data, source = {}, "options"
        if file is not None:
            from ..configs import find_config

            file = find_config(file, "experiment")
            data, source = read_config_file(file), str(file)
            if data.pop("method", method_name) != method_name:
                raise ConfigError(f"{file}: a config for another method than {method_name}")
            preset = preset or data.pop("preset", None)
        data = deep_merge(method.defaults(preset), data)
    data = deep_merge(data, overrides)
    data["method"] = method_name
    return validate(method.config, data, source)
