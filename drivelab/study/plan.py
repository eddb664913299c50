"""A study file and the plan it makes: recordings, then learners x seeds, in dependency order.

A study file (``configs/studies/*.yaml``)::

    name: quick
    seeds: [0, 1]                 # every learner is trained once per seed
    suites: [circuit/val]         # every result is evaluated on the same suites
    budget: {steps: 300000}       # steps -> each method's budget_steps; minutes -> budget_minutes
    selection: {episodes: 4, steps: 1200}   # how every learner that selects picks its network
    videos: true                  # the first seed's best and worst episode per suite
    recordings:                   # data the imitation learners need, recorded once
      expert: {driver: expert, style: circuit, laps: 4, camera_shape: [80, 160], every: 2}
    learners:
      - {name: es, method: es, preset: rays, set: {style: circuit}}
      - {name: bc, method: bc, set: {data: ["{recording:expert}"], epochs: 3}}
      - {name: dagger, method: dagger, set: {init: "{run:bc}"}}   # the same seed's bc run

``selection:`` (drivelab.learn.base.Selection) is merged into every learner whose method
selects a network that way; a learner's own ``set: {selection: ...}`` wins over it.
``{recording:NAME}`` is the recording's folder, ``{run:NAME}`` the run folder of learner
NAME with the same seed; either makes the job wait for it. Methods whose budget is not
in environment steps (bc: epochs, dagger: iterations, neat: generations) keep their own,
and the report says which budget each learner had.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from ..learn.base import ConfigError, Selection
from ..learn.splits import check_disjoint
from ..sim.tracks import track_set
from ..learn.rundir import SuiteNames, read_config_file

REF = re.compile(r"\{(recording|run):([A-Za-z0-9_.-]+)\}")


class Budget(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)  # inf and nan are never a setting
    steps: int | None = Field(None, gt=0, description="environment steps, for methods that count them")
    minutes: float | None = Field(None, gt=0, description="wall-clock minutes per run (every method)")


class Recording(BaseModel):
    """``drivelab record``'s settings (see drivelab.data.record)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)  # inf and nan are never a setting
    driver: str = "expert"
    demonstrator: str = Field("exact", description="exact | human-like")
    style: str = "circuit"
    tracks: str | None = None
    laps: int = Field(4, ge=1)
    camera_shape: list[int] = [80, 160]
    every: int = Field(2, ge=1)
    recovery: bool = False
    realism: str = "none"
    seed: int = 0


class Learner(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)  # inf and nan are never a setting
    name: str = Field(pattern=r"^[A-Za-z0-9_.-]+$")
    method: str
    preset: str | None = None
    title: str | None = None
    seeds: list[int] | None = Field(None, min_length=1, description="this learner's seeds (default: the study's)")
    set: dict = {}

    @field_validator("method")
    @classmethod
    def _known(cls, v):
        from ..learn import METHODS

        if v not in METHODS:
            raise ValueError(f"unknown method {v!r}; expected one of {', '.join(METHODS)}")
        return v


class Column(BaseModel):
    """One column of a paper table: ``summary.KEY`` (the table's suite) or a dotted path
    into result.json (``offline.mae``, ``first_heldout_lap_generation``)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)  # inf and nan are never a setting
    key: str
    label: str | None = None
    format: str = "{:.2f}"


class Table(BaseModel):
    """A table in a paper's layout: rows are learners, cells mean +- std over seeds."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)  # inf and nan are never a setting
    title: str
    suite: str | None = None
    learners: list[str] | None = Field(None, description="rows, in order (default: every learner)")
    columns: list[Column] = Field(min_length=1)
    note: str = ""
    paper: dict[str, list[float | None]] = Field(
        {}, description="the paper's own values, learner -> one per column in the column's units "
                        "(null where the paper has none): the report sets each beside the runs'")
    paper_source: str = Field("", description="where the paper's values come from (its table)")


class Claim(BaseModel):
    """An ordering a paper claims: each learner of ``better`` above each of ``worse`` on
    ``key`` (a column key: ``summary.KEY`` on ``suite``, or a path into result.json). The
    report gives every pair a verdict (drivelab.study.stats.verdict)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)  # inf and nan are never a setting
    text: str
    suite: str | None = None
    key: str
    higher_is_better: bool = True
    better: list[str] = Field(min_length=1)
    worse: list[str] = Field(min_length=1)
    format: str = "{:.2f}"


class StudyConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)  # inf and nan are never a setting
    name: str
    description: str = ""
    seeds: list[int] = Field([0], min_length=1)
    suites: SuiteNames
    budget: Budget = Budget()
    selection: Selection | None = Field(None, description="the selection rule of every learner that selects")
    videos: bool = True
    recordings: dict[str, Recording] = {}
    learners: list[Learner] = Field(min_length=1)
    tables: list[Table] = []
    claims: list[Claim] = []


def read_study(path: str | Path) -> StudyConfig:
    """A study file (a path, or the name of a shipped one: ``quick``), validated; errors
    name the file and the field."""
    from ..configs import find_config

    path = find_config(path, "study")
    data = read_config_file(path)
    try:
        study = StudyConfig(**data)
    except ValidationError as exc:
        raise ConfigError(f"{path}: " + "; ".join(
            f"{'.'.join(str(p) for p in e['loc']) or 'study'}: {e['msg']}" for e in exc.errors())) from None
    names = [learner.name for learner in study.learners]
    if len(set(names)) != len(names):
        raise ConfigError(f"{path}: learners: two learners are named {next(n for n in names if names.count(n) > 1)!r}")
    for k, table in enumerate(study.tables):
        unknown = [n for n in table.learners or [] if n not in names]
        if unknown:
            raise ConfigError(f"{path}: tables[{k}] ({table.title}): no learner named {unknown[0]!r}")
        if table.suite is not None and table.suite not in study.suites:
            raise ConfigError(f"{path}: tables[{k}] ({table.title}): suite {table.suite!r} is not among the "
                              f"study's suites ({', '.join(study.suites)})")
        rows = table.learners or names
        for name, values in table.paper.items():
            if name not in rows:
                raise ConfigError(f"{path}: tables[{k}] ({table.title}): paper: {name!r} is not a learner of "
                                  f"this table ({', '.join(rows)})")
            if len(values) != len(table.columns):
                raise ConfigError(f"{path}: tables[{k}] ({table.title}): paper.{name}: {len(values)} values for "
                                  f"{len(table.columns)} columns (null where the paper has none)")
    for k, claim in enumerate(study.claims):
        unknown = [n for n in claim.better + claim.worse if n not in names]
        if unknown:
            raise ConfigError(f"{path}: claims[{k}] ({claim.text}): no learner named {unknown[0]!r}")
        if claim.suite is not None and claim.suite not in study.suites:
            raise ConfigError(f"{path}: claims[{k}] ({claim.text}): suite {claim.suite!r} is not among the "
                              f"study's suites ({', '.join(study.suites)})")
    _check_offline_keys(path, study)
    return study


def _check_offline_keys(path, study: StudyConfig) -> None:
    """``offline.*`` of behavior cloning and AGBC are the test drives' metrics: a learner without
    ``test_data`` has none, so such a column would print an empty cell for every run."""
    by_name = {lr.name: lr for lr in study.learners}
    uses = [(f"tables[{k}] ({t.title})", c.key, t.learners or list(by_name)) for k, t in enumerate(study.tables)
            for c in t.columns]
    uses += [(f"claims[{k}] ({c.text})", c.key, c.better + c.worse) for k, c in enumerate(study.claims)]
    for where, key, names in uses:
        if not key.startswith("offline."):
            continue
        for name in names:
            lr = by_name[name]
            if lr.method in ("bc", "agbc") and not lr.set.get("test_data"):
                raise ConfigError(f"{path}: {where}: {key} reads the test drives, and learner {name!r} has no "
                                  f"test_data; set it, or use selection_{key} (the drives that chose the model)")


@dataclass
class Job:
    """One thing to do: a recording, or a learner trained with one seed (and evaluated)."""

    key: str  # "recording/expert", "run/es/seed=0"
    kind: str  # "recording" | "run"
    out: Path
    settings: dict  # recording settings, or the learner's config overrides
    needs: list[str] = field(default_factory=list)
    learner: str | None = None
    method: str | None = None
    preset: str | None = None
    seed: int | None = None
    estimate_s: float = 0.0

    @property
    def done(self) -> bool:
        if self.kind == "recording":
            return (self.out / "driving_log.csv").is_file() and (self.out / ".complete").is_file()
        return (self.out / "result.json").is_file()


def recording_dir(out: Path, name: str) -> Path:
    return out / "data" / name


def run_dir(out: Path, learner: str, seed: int) -> Path:
    return out / "runs" / learner / f"seed={seed}"


def _resolve(value, out: Path, seed: int, needs: list[str], learners: set[str], recordings: set[str], where: str):
    """Placeholders in a learner's settings -> paths, collecting the jobs they need."""
    if isinstance(value, dict):
        return {k: _resolve(v, out, seed, needs, learners, recordings, f"{where}.{k}") for k, v in value.items()}
    if isinstance(value, list):
        return [_resolve(v, out, seed, needs, learners, recordings, where) for v in value]
    if not isinstance(value, str):
        return value

    def sub(m):
        kind, name = m.groups()
        if kind == "recording":
            if name not in recordings:
                raise ConfigError(f"{where}: no recording named {name!r} (the study has: {', '.join(recordings) or 'none'})")
            needs.append(f"recording/{name}")
            return str(recording_dir(out, name))
        if name not in learners:
            raise ConfigError(f"{where}: no learner named {name!r}")
        needs.append(f"run/{name}/seed={seed}")
        return str(run_dir(out, name, seed))

    return REF.sub(sub, value)


def plan(study: StudyConfig, out: str | Path) -> list[Job]:
    """Every job of the study, each after the jobs it needs; configs validated now."""
    from .. import learn

    out = Path(out)
    jobs = [Job(f"recording/{name}", "recording", recording_dir(out, name), rec.model_dump(),
                estimate_s=estimate_recording(rec)) for name, rec in study.recordings.items()]
    names = {learner.name for learner in study.learners}
    planned = {str(recording_dir(out, name)): {rec.style: set(track_set(rec.style, rec.tracks or f"{rec.style}/train"))}
               for name, rec in study.recordings.items()}  # the tracks a recording may be made on
    for order, lr in enumerate(study.learners):
        for seed in lr.seeds or study.seeds:
            needs: list[str] = []
            where = f"learners[{order}] ({lr.name}).set"
            settings = _resolve(dict(lr.set), out, seed, needs, names, set(study.recordings), where)
            settings = {**settings, "seed": seed, "eval_suites": list(study.suites),
                        "eval_videos": bool(study.videos and seed == (lr.seeds or study.seeds)[0])}
            fields = learn.METHODS[lr.method].config.model_fields
            if study.budget.steps is not None and "budget_steps" in fields and "budget_steps" not in lr.set:
                settings["budget_steps"] = study.budget.steps
            if study.budget.minutes is not None and "budget_minutes" not in lr.set:
                settings["budget_minutes"] = study.budget.minutes
            if study.selection is not None and "selection" in fields:
                own = settings.get("selection") or {}
                settings["selection"] = {**study.selection.model_dump(exclude_unset=True), **own}
            try:  # a config error is found before anything runs (paths may not exist yet)
                config = learn.make_config(lr.method, lr.preset, **settings)
                check_disjoint(config, f"run {lr.name} seed {seed}", planned)
            except ConfigError as exc:
                raise ConfigError(f"{where}: {exc}") from None
            jobs.append(Job(f"run/{lr.name}/seed={seed}", "run", run_dir(out, lr.name, seed), settings, needs,
                            learner=lr.name, method=lr.method, preset=lr.preset, seed=seed,
                            estimate_s=estimate_run(config, study, out)))
    keys = {j.key for j in jobs}
    for j in jobs:
        for n in j.needs:
            if n not in keys:
                raise ConfigError(f"{j.key} needs {n}, which the study does not make")
    return _ordered(jobs)


def _ordered(jobs: list[Job]) -> list[Job]:
    """Jobs in an order where each comes after what it needs (a cycle is an error)."""
    by_key, done, out = {j.key: j for j in jobs}, set(), []

    def visit(j: Job, path: tuple):
        if j.key in done:
            return
        if j.key in path:
            raise ConfigError(f"the study's learners need each other in a cycle: {' -> '.join(path + (j.key,))}")
        for n in j.needs:
            visit(by_key[n], path + (j.key,))
        done.add(j.key)
        out.append(j)

    for j in jobs:
        visit(j, ())
    return out


def only(jobs: list[Job], learners: list[str] | None) -> list[Job]:
    """The jobs of these learners and every job they need (a recording), in plan order;
    None: every job. A study split by learner over machines or cores runs each part with
    its own list; an unknown name is an error naming the study's learners."""
    if learners is None:
        return jobs
    if not learners:
        raise ConfigError("--only names no learner")
    known = list(dict.fromkeys(j.learner for j in jobs if j.kind == "run"))
    unknown = [name for name in learners if name not in known]
    if unknown:
        raise ConfigError(f"--only {','.join(unknown)}: not a learner of this study; it has: {', '.join(known)}")
    by_key, keep = {j.key: j for j in jobs}, set()

    def take(job: Job) -> None:
        if job.key not in keep:
            keep.add(job.key)
            for n in job.needs:
                take(by_key[n])

    for j in jobs:
        if j.learner in learners:
            take(j)
    return [j for j in jobs if j.key in keep]


# -- estimates (for --dry-run): rates measured on 2 quiet cores; a guide, not a promise --
# Calibrated on the quick study (measured 9.97 min, estimated 10.2) and per-model training
# rates at 66x200 (images/s relative to PilotNet's 450).
STEPS_PER_S = {"es": 50_000, "ga": 50_000, "rs": 25_000, "cmaes": 40_000, "ddqn": 5_000}
# camera (seed001 CNN) neuroevolution: the 30k-step runs measured 98 (ES), 296 (GA), 221 (RS) and
# 44 (CMA-ES) steps/s on one core each, validation, re-evaluation and checkpoints included (the
# batched population alone runs at ~1,800); two cores taken as twice that, except ES, whose
# 300k-step runs measured 590-770 on two (either reward). DDQN: a CNN update a step; a fresh
# 1,000-step run measured 33.4 steps/s on two, the study's 300k-step run 22-23 past 100k steps
CAMERA_STEPS_PER_S = {"es": 600, "ga": 600, "rs": 450, "cmaes": 90, "ddqn": 25}
EVAL_CAR_STEPS_PER_S = {"rays": 40_000, "camera": 600}
BC_IMAGES_PER_S = 450
# training rate relative to PilotNet at 66x200 (BC_IMAGES_PER_S, on 2 cores), as the seed000 study
# measured it over 3 seeds at one core a run: PilotNet 202-228 images/s, VGG 41-47, ResNet-20
# 6.8-9.1, DenseNet-BC 1.75; the searches' kept genomes 4.8-40, their genomes about 28 s each
# two at a time
MODEL_SPEED = {"pilotnet": 1.0, "cnn_mlp": 1.0, "vgg": 0.20, "resnet": 0.035, "densenet_bc": 0.0081,
               "resnet50_frozen": 0.1, "agbc": 0.135}
# car-steps/s driving 25 cars (forward only) per image/s training, measured there: VGG 1.7 and
# ResNet-20 3.5 (their validation and test predictions included), DenseNet-BC about 2 (the drive alone)
INFERENCE_PER_TRAINING = {"vgg": 1.7, "resnet": 3.5, "densenet_bc": 2.0}
STEPS_PER_LAP = 1_900  # a circuit lap at 8 m/s and 20 Hz
START_S, VIDEOS_S = 5.0, 15.0  # a run's start-up; the first seed's videos per suite


def estimate_recording(rec: Recording) -> float:
    pixels = rec.camera_shape[0] * rec.camera_shape[1] / (80 * 160)
    return rec.laps * STEPS_PER_LAP / (2_000 / pixels)  # 2,000 steps/s at 80x160 with JPEG writes


def _rows(recordings: list[str], study: StudyConfig, out: Path | None) -> int:
    """Rows of the recordings a learner reads: planned ones from their laps, others counted."""
    rows = 0
    for d in recordings:
        name = next((n for n in study.recordings if out is not None and Path(d) == recording_dir(out, n)), None)
        if name is not None:
            rows += study.recordings[name].laps * STEPS_PER_LAP // study.recordings[name].every
        elif (Path(d) / "driving_log.csv").is_file():
            with open(Path(d) / "driving_log.csv", "rb") as f:
                rows += sum(1 for _ in f)
        else:
            rows += 4 * STEPS_PER_LAP // 2
    return rows


def _images_per_s(model: str, shape) -> float:
    return BC_IMAGES_PER_S * MODEL_SPEED.get(model, 0.5) * 66 * 200 / (shape[0] * shape[1])


def estimate_run(config, study: StudyConfig, out: Path | None = None) -> float:
    from ..eval.suites import get_suite

    method = config.method
    camera = "camera" in str(getattr(config, "obs_mode", None) or getattr(getattr(config, "policy", None),
                                                                           "obs_mode", "camera"))
    if method in ("bc", "dagger", "agbc"):
        camera = True
    elif method == "neat":
        camera = False
    rows = _rows(getattr(config, "data", None) or [], study, out)
    if getattr(config, "budget_steps", None):
        rate = (CAMERA_STEPS_PER_S if camera else STEPS_PER_S).get(method, 5_000)
        train = config.budget_steps / rate
    elif method == "neat":  # a generation: every genome's episodes, then its best on the held-out suite
        heldout = sum(e.max_steps for e in get_suite(config.heldout_suite).episodes)
        train = config.generations * ((config.pop or 50) * config.episodes * config.episode_steps / 40_000
                                      + heldout / EVAL_CAR_STEPS_PER_S["rays"])
    elif method == "bc":
        train = config.epochs * rows * len(config.cameras) * (1 - config.val_fraction) / \
            _images_per_s(config.model.name, config.input_shape)
    elif method == "dagger":  # drive m states (every-th step kept), then fine-tune on the growing aggregate
        init_rows, m = 4 * STEPS_PER_LAP // 2, config.iteration_length
        fine_tune = sum(config.epochs * (init_rows + m * (i + 1)) for i in range(config.iterations)) / BC_IMAGES_PER_S
        val = (config.iterations * sum(e.max_steps for e in get_suite(config.val_suite).episodes)
               / EVAL_CAR_STEPS_PER_S["camera"]) if config.keep_best else 0.0
        train = config.iterations * m * config.every / 200 + fine_tune + val
    elif method == "agbc":  # each genome: its proxy training, then the validation drives
        rate = _images_per_s("agbc", config.input_shape)
        genomes = config.pop * config.generations * 0.75  # about a quarter come from the cache
        train = genomes * (config.proxy_epochs * min(config.proxy_rows, rows) + config.val_fraction * rows) / rate
        train += config.final_epochs * rows * (1 - config.val_fraction) / rate
    else:
        train = 60.0
    if config.budget_minutes:
        train = min(train, 60 * config.budget_minutes)
    rate = EVAL_CAR_STEPS_PER_S["camera" if camera else "rays"]
    if method in ("bc", "agbc"):  # a heavy network drives slower than the camera renders
        model = "agbc" if method == "agbc" else config.model.name
        rate = min(rate, INFERENCE_PER_TRAINING.get(model, 2.0) * _images_per_s(model, config.input_shape))
    if method == "bc":  # the kept epoch's offline metrics: its validation and test rows, predicted once
        train += (rows * config.val_fraction + _rows(config.test_data, study, out)) / rate
    evals = sum(sum(min(e.max_steps, e.laps * STEPS_PER_LAP) if e.laps else e.max_steps  # a lap ends its episode
                    for e in get_suite(s).episodes) for s in config.eval_suites) / rate
    videos = VIDEOS_S * len(config.eval_suites) if getattr(config, "eval_videos", False) else 0.0
    return START_S + train + evals + videos
