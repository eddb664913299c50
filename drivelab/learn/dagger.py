"""DAgger: online imitation with a programmed or a human expert (the RC-car thesis's §2.2.4, §3.5).

    policy <- the initial behavior-cloning run's driver (--init RUN_DIR)
    D      <- that run's recordings
    score the policy on the validation suite (iteration 0)
    for i in 0 .. N-1:
        beta_i <- the schedule: exponential exp(c * i) (the RC-car thesis), linear or constant
        drive until m states are stored: each step, per car, the expert's action is
            executed with probability beta_i, else the learner's (in the control mode);
            the expert's action is always the label
            (takeover="gated", HG-DAgger: the learner drives; the expert takes over - a
             human holding Space, a programmed expert beyond gate_cte - and labels only then)
        D_i -> data/iter_XX/ in the recording format;  D <- D + D_i
        fine-tune the policy on D for `epochs` epochs (retrain="scratch": from new weights)
        score it on the validation suite; keep the best; checkpoint
    driver.pt <- the best policy
    last_driver.pt <- the last iteration's policy, where it is not the best (the RC-car
        thesis's own protocol drives the policy after the N-th iteration, unselected)

baseline="incremental" is the RC-car thesis's control: no driving; D_i is the next m rows of a
static recording (--data DIR, repeated for several taken one after another), drive by drive in
time order, so both see equally many frames of sequential driving.

The expert reads the privileged state (a human reads the window); the learner sees what
the env shows it (under ``realism="rc"``: late, noisy frames). States are stored every
``every`` steps (2: 10 Hz, as the static recordings), so 800 states are about one lap.
Every iteration is a function of (seed, iteration): a resumed run redoes an interrupted
iteration and continues as if never stopped.
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path
from typing import Literal

import numpy as np
import torch
from pydantic import Field, field_validator, model_validator

from ..data import read_dataset
from ..data.balance import flatten, upsample
from ..data.dataset import DecodedCache, DrivingDataset
from ..data.log import concat
from ..data.record import EPISODE_CLOCK
from ..data.transforms import Augment
from ..data.udacity import UdacityWriter
from ..drivers.policy import TorchDriver, camera_keys
from ..drivers.saved import load_driver, save_driver
from ..envs.drive import DriveCore
from ..envs.loop import Step, drive_until_done
from ..models import build_model, resolve_device
from ..drivers.speed import SpeedController
from ..sim.tracks import track_set
from . import bc
from .base import Budget, LearnerConfig, Trained, begin, validate
from .settings import setting
from .rundir import RunDir, RunDirError, SuiteNames


class Config(LearnerConfig):
    """Every setting of a DAgger run (``config.yaml`` holds exactly this)."""

    method: Literal["dagger"] = "dagger"
    init: str = setting(help="the behavior-cloning run directory DAgger starts from (its driver and data)", flag=True)
    iterations: int = setting(8, "N: DAgger iterations (the RC-car thesis: 4, 8, 12)", flag=True, resumable=True, ge=1)
    iteration_length: int = setting(800, "m: states stored per iteration (800 ~ one lap)", flag=True, ge=1)
    schedule: Literal["exponential", "linear", "constant"] = setting("exponential", "how beta falls", flag=True)
    decay: float = setting(-0.05, flag=True, le=0, help="exponential: beta_i = exp(decay * i) (the RC-car thesis: -0.02, -0.05, -0.08)")
    rampdown: int | None = Field(None, ge=1, description="linear: beta falls from 1 to 0 over this many iterations "
                                                          "(default: all of them)")
    beta: float = setting(0.5, "constant: beta every iteration", flag=True, ge=0, le=1)
    expert: Literal["human-like", "pure-pursuit", "stanley", "human"] = setting(
        "human-like", "the labelling expert (human: a pygame window)", flag=True)
    takeover: Literal["none", "gated"] = setting("none", "gated: HG-DAgger, the expert labels only while it takes "
                                                         "over", flag=True)
    gate_cte: float = Field(1.0, gt=0, description="gated, programmed expert: take over beyond this |cte| (m), "
                                                   "hand back within a third of it")
    control: Literal["model_drives", "model_steers", "expert", "shared"] = setting(
        "model_drives", "the RC-car thesis's §3.6: what the learner's turn executes", flag=True)
    share: float = Field(0.5, ge=0, le=1, description="shared control: the learner's weight")
    baseline: Literal["none", "incremental"] = setting("none", "incremental: the RC-car thesis's baseline, frames "
                                                               "from --data", flag=True)
    data: list[str] | None = setting(None, "incremental baseline: the static recordings its frames come from, in "
                                           "order; repeat for several", flag=True, repeat=True)
    static_order: Literal["drive", "recorded"] = setting(
        "drive", "incremental baseline: take the static rows drive by drive, each in time order (the RC-car "
        "thesis's sequential datasets), or in the file's row order (interleaved across the drives a recording made "
        "side by side: every drive's first seconds first; what runs before this setting used)", flag=True)
    retrain: Literal["finetune", "scratch"] = setting("finetune", "after each iteration", flag=True)
    epochs: int = setting(1, "epochs on the aggregate after each iteration (a fine-tune: one pass)", flag=True,
                          resumable=True, ge=1)
    include_init_data: bool = Field(True, description="aggregate the initial run's recordings too")
    cars: int = Field(1, ge=1, description="cars driving at once, each on its own track")
    tracks: str = "circuit/train"
    realism: Literal["none", "rc"] = setting("rc", "rc: the RC car's delays and noise", flag=True)
    every: int = Field(2, ge=1, description="store every k-th step (2: 10 Hz)")
    val_suite: str = Field("seed002-val", description="the suite the best policy is kept by")
    keep_best: bool = Field(True, description="score every iteration on val_suite and keep the best policy; "
                                              "False: keep the last, no validation drives")
    eval_suites: SuiteNames = ["seed002-laps"]

    @field_validator("data", mode="before")
    @classmethod
    def _one_or_several(cls, value):
        return [value] if isinstance(value, str) else value  # a run's config.yaml from before a list

    @model_validator(mode="after")
    def _check(self):
        if self.baseline == "incremental" and not self.data:
            raise ValueError("baseline incremental draws its frames from a static recording: give data (--data DIR)")
        if self.expert == "human" and self.cars != 1:
            raise ValueError("a human expert drives one car: cars must be 1")
        from ..eval.suites import get_suite

        get_suite(self.val_suite)  # an unknown suite is named now, not after the first iteration
        return self

    def selection_rule(self) -> str:
        if not self.keep_best:
            return "the last iteration (no validation drives)"
        return (f"the iteration with the fewest interventions per lap on {self.val_suite} (then the higher "
                "MLHP; iteration 0, the initial policy, included)")


def betas(config: Config) -> list[float]:
    """beta_i for i = 0 .. N-1 (beta_0 = 1 for exponential and linear: the expert drives first)."""
    n = config.iterations
    if config.schedule == "exponential":  # imitation's ExponentialBetaSchedule(p) is p**i = exp(ln(p) i)
        return [math.exp(config.decay * i) for i in range(n)]
    if config.schedule == "linear":  # imitation's LinearBetaSchedule(rampdown_rounds)
        r = config.rampdown or n
        return [min(1.0, max(0.0, (r - i) / r)) for i in range(n)]
    return [config.beta] * n


# -- the expert and the control modes ----------------------------------------------------
def make_expert(config: Config, iteration: int):
    from ..drivers.experts import HumanLike, PurePursuit, Stanley

    if config.expert == "human":
        from ..drivers.human import HumanDriver

        return HumanDriver()
    if config.expert == "stanley":
        return Stanley("continuous")
    if config.expert == "pure-pursuit":
        return PurePursuit("continuous")
    return HumanLike(PurePursuit("continuous"), seed=config.seed * 1000 + iteration)


def learner_controls(learner, obs, speed: np.ndarray, controller: SpeedController) -> tuple[np.ndarray, np.ndarray]:
    """The learner's (steering, throttle); a steering-only model's speed is held by a PI controller."""
    a = np.asarray(learner.act(obs, None), dtype=np.float64).reshape(len(speed), -1)
    throttle = a[:, 1] if a.shape[1] > 1 else controller.update(speed)
    return a[:, 0], np.asarray(throttle, dtype=np.float64)


def executed_controls(control: str, share: float, learner: tuple, expert: tuple) -> tuple[np.ndarray, np.ndarray]:
    """What a learner's turn executes in each of the RC-car thesis's control modes."""
    (ls, lt), (es, et) = learner, expert
    if control == "model_drives":
        return ls, lt
    if control == "model_steers":
        return ls, et
    if control == "expert":
        return es, et
    return share * ls + (1 - share) * es, share * lt + (1 - share) * et


# -- one iteration's driving ---------------------------------------------------------------
def collect(config: Config, learner: TorchDriver, iteration: int, beta: float, out: Path, progress=None) -> dict:
    """Drive until ``iteration_length`` states are written to ``out``; returns the iteration's numbers."""
    n = config.cars
    rng = np.random.default_rng([config.seed, 3, iteration])
    pool = track_set("circuit", config.tracks)
    chosen = [int(pool[i]) for i in rng.choice(len(pool), size=n, replace=len(pool) < n)]
    core = DriveCore(n, "circuit", obs_mode="camera", action_mode="continuous", termination="intervene",
                     camera_shape=learner.camera_shape, cameras=learner.cameras, tracks=sorted(set(chosen)),
                     realism=config.realism)
    core.reset_cars(np.arange(n), [config.seed * 100_000 + iteration * n + k for k in range(n)], {"track_seed": chosen})
    expert = make_expert(config, iteration)
    expert.reset(n)
    learner.reset(n)
    speed_hold = SpeedController(core.target_speed)
    car = core.world.car
    human = config.expert == "human"
    gated = config.takeover == "gated"
    taking_over = np.zeros(n, dtype=bool)
    written = steps = expert_steps = takeovers = 0
    info = {"method": "dagger", "iteration": iteration, "beta": beta, "expert": config.expert,
            "takeover": config.takeover, "control": config.control, "realism": config.realism, "track_seeds": chosen,
            "seed": config.seed}
    steps = 0

    def act(obs, live):
        """The executed controls (the expert's with probability beta, or while it takes over);
        the expert's labels of the frames the cars see are written before they move."""
        nonlocal taking_over, written, expert_steps, takeovers
        if human:
            expert.show(obs, core.info_arrays())
        e = np.asarray(expert.act(obs, core.privileged()), dtype=np.float64).reshape(n, 2)
        mine = learner_controls(learner, obs, car.speed, speed_hold)
        ls, lt = executed_controls(config.control, config.share, mine, (e[:, 0], e[:, 1]))
        if gated:  # HG-DAgger: the expert takes over beyond the gate (or while the human holds Space)
            was = taking_over.copy()
            if human:
                taking_over[:] = expert.takeover
            else:
                cte = np.abs(car.cte)
                taking_over = (cte > config.gate_cte) | (taking_over & (cte > config.gate_cte / 3))
            takeovers += int((taking_over & ~was).sum())
            use_expert = taking_over.copy()
        else:
            use_expert = rng.random(n) < beta
        steer = np.where(use_expert, e[:, 0], ls)
        throttle = np.where(use_expert, e[:, 1], lt)
        expert_steps += int(use_expert.sum())
        if steps % config.every == 0:
            labelled = use_expert if gated else np.ones(n, dtype=bool)
            frames = obs if isinstance(obs, dict) else {"camera": obs}
            keys = dict(zip(learner.cameras, camera_keys(learner.cameras)))
            for i in np.flatnonzero(labelled):
                if written >= config.iteration_length:
                    break
                images = {c: frames[k][i] for c, k in keys.items()}
                writer.write(i * EPISODE_CLOCK + steps, images, float(e[i, 0]), float(max(e[i, 1], 0.0)),
                             float(max(-e[i, 1], 0.0)), float(car.speed[i]), episode=i, track_seed=chosen[i])
                written += 1
        return np.stack([steer, throttle], axis=1).astype(np.float32)

    def on_step(s: Step) -> bool:
        nonlocal steps
        steps = s.k
        if progress is not None:
            progress(written)
        # enough states; or a learner that needs no takeover stores nothing: stop looking
        return written >= config.iteration_length or (gated and steps > 200 * config.iteration_length)

    with UdacityWriter(out, learner.cameras, info=info) as writer:
        drive_until_done(core, act, on_step=on_step)
    laps = float(car.laps.sum())
    return {"states": written, "steps": steps, "expert_share": expert_steps / max(steps * n, 1),
            "interventions": int(car.interventions.sum()), "takeovers": takeovers if gated else None,
            "laps_driven": laps, "track_seeds": chosen}


# -- the aggregate and the fine-tuning -------------------------------------------------
def aggregate(config: Config, init_data: list[str], run_dir: RunDir, upto: int):
    """(logs, dirs, rows): D after iteration ``upto`` - the initial recordings, then each
    iteration's (DAgger) or the static recordings' first (upto + 1) * m rows, one recording
    after another, each drive by drive (the baseline; ``static_order``)."""
    dirs = list(init_data) if config.include_init_data else []
    static = list(config.data) if config.baseline == "incremental" else []
    dirs += static or [str(iteration_dir(run_dir, i)) for i in range(upto + 1)]
    logs = [read_dataset(d) for d in dirs]
    rows, offset = [], 0
    for j, log in enumerate(logs):
        own = np.arange(len(log))
        if j >= len(dirs) - len(static) and config.static_order == "drive":
            own = np.lexsort((log.frame, log.episode))  # a recording of several cars at once interleaves them
        rows.append(offset + own)
        offset += len(log)
    if static:  # the static recordings come last: their first (upto + 1) * m rows
        need = (upto + 1) * config.iteration_length
        kept, have = rows[:len(rows) - len(static)], np.concatenate(rows[len(rows) - len(static):])
        if need > len(have):
            raise ValueError(f"{', '.join(static)}: the incremental baseline needs {need} rows ({upto + 1} "
                             f"iterations of {config.iteration_length}) and the recording"
                             f"{' has' if len(static) == 1 else 's have'} {len(have)}")
        rows = kept + [have[:need]]
    return logs, dirs, np.concatenate(rows)


def iteration_dir(run_dir: RunDir, i: int) -> Path:
    return run_dir.path / "data" / f"iter_{i:02d}"


class DecodedCaches:
    """One decoded-image cache per recording: a grown aggregate decodes only its new recording."""

    def __init__(self, logs, dirs, cameras, pre):
        self.caches = [DecodedCache(log, cameras, pre, Path(d) / ".drivelab_cache") for log, d in zip(logs, dirs)]
        self.where = {p: c for c in self.caches for p in c.index}

    def get(self, path: str) -> np.ndarray:
        return self.where[path].get(path)


def fine_tune(model, opt, recipe: bc.Config, config: Config, run_dir: RunDir, init_data, iteration: int,
              device, progress=None) -> dict:
    """``epochs`` epochs of the behavior-cloning recipe on the aggregate after ``iteration``."""
    logs, dirs, rows = aggregate(config, init_data, run_dir, iteration)
    log = concat(logs)
    pre = recipe.preprocess(bc.recorded_jpeg_quality(recipe.data))
    cache = DecodedCaches(logs, dirs, ["center"], pre)
    rng = np.random.default_rng([config.seed, 1, iteration])
    if recipe.balance == "flatten":
        rows = rows[flatten(log.steering[rows], rng)]
    elif recipe.balance == "upsample":
        rows = rows[upsample(log.steering[rows], rng)]
    ds = DrivingDataset(log, pre, ["center"], cache, augment=Augment() if recipe.augment else None,
                        seed=config.seed, targets=recipe.targets, memory=tuple(recipe.memory), rows=rows,
                        inputs=bc.MODEL_INPUTS.get(recipe.model.name, "image"))
    loss_fn = bc.loss_function(recipe)
    total = seen = 0
    for epoch in range(config.epochs):
        torch.manual_seed(config.seed * 1000 + iteration * config.epochs + epoch)
        ds.set_epoch(iteration * config.epochs + epoch)
        order = np.random.default_rng([config.seed, 2, iteration, epoch]).permutation(len(ds))
        t, s = bc.train_epoch(model, opt, loss_fn, ds, order, recipe.batch_size, device,
                              None if progress is None else lambda k, _, e=epoch: progress(e * len(ds) + k,
                                                                                        config.epochs * len(ds)))
        total, seen = total + t, seen + s
    model.eval()
    return {"train_loss": total / max(seen, 1), "aggregate_rows": int(len(np.unique(rows))),
            "samples_per_epoch": len(ds)}


def validation_score(driver, config: Config) -> dict:
    """Interventions per lap and MLHP on the validation suite (lower, then higher, is better)."""
    from ..eval.evaluate import evaluate
    from ..eval.suites import get_suite

    if not config.keep_best:
        return {"val_interventions_per_lap": None, "val_mlhp": None}
    s = evaluate(driver, get_suite(config.val_suite), seed=config.seed, keep_trajectories=False).to_json()["summary"]
    return {"val_interventions_per_lap": s["interventions_per_lap"], "val_mlhp": s["mlhp_mean"]}


def keep_last(run_dir: RunDir, learner: TorchDriver, best_iteration: int, last_iteration: int) -> bool:
    """``last_driver.pt``: the last iteration's policy beside the kept one, where they differ (a
    resumed run's earlier stage may have left one: it is removed when the last is the kept).
    Returns whether it was written."""
    path = run_dir.path / "last_driver.pt"
    if best_iteration == last_iteration:
        path.unlink(missing_ok=True)
        return False
    save_driver(learner, path)
    return True


def better(row: dict, best: dict | None) -> bool:
    if best is None:
        return True
    if row["val_interventions_per_lap"] is None:  # no validation suite: the latest policy
        return True
    return (row["val_interventions_per_lap"], -row["val_mlhp"]) < (best["val_interventions_per_lap"], -best["val_mlhp"])


# -- the loop ----------------------------------------------------------------------
def train(config: Config, run_dir: RunDir, resume: bool, progress, log) -> Trained:
    init = Path(config.init)
    if not (init / "config.yaml").is_file() or not (init / "driver.pt").is_file():
        raise RunDirError(f"{init}: not a finished behavior-cloning run (needs config.yaml and driver.pt)")
    recipe = validate(bc.Config, RunDir(init).read_config(), str(init / "config.yaml"))
    learner = load_driver(init, device=config.device)
    if not isinstance(learner, TorchDriver) or learner.obs_mode != "camera":
        raise RunDirError(f"{init}: DAgger fine-tunes a camera network from behavior cloning")
    device = resolve_device(config.device)
    model = learner.model.to(device=device, memory_format=torch.channels_last)
    opt = bc.make_optimizer(recipe, model)
    schedule = betas(config)
    mixing = config.baseline != "incremental"  # the baseline drives nothing: no beta applies to it
    if not mixing:  # its static recordings hold the last iteration's rows: said before any work
        aggregate(config, recipe.data, run_dir, config.iterations - 1)
    start, best, best_state = 0, None, None
    ck = begin(run_dir, config, resume, covers=lambda row, ck: row["iteration"] <= ck["iteration"])
    budget = Budget(config.budget_minutes, 0.0 if ck is None else ck["elapsed"])
    if ck is not None:
        model.load_state_dict(ck["model"])
        opt.load_state_dict(ck["optimizer"])
        start, best, best_state = ck["iteration"], ck["best"], ck["best_state"]
    for stale in sorted((run_dir.path / "data").glob("iter_*")):  # an interrupted iteration is redone
        if int(stale.name.split("_")[1]) >= start:
            shutil.rmtree(stale)
    if start == 0:  # iteration 0: the initial policy on the validation suite
        progress(0, None, "scoring the initial policy on the validation suite")
        row = {"iteration": 0, "beta": None, "states": 0, **validation_score(learner, config), "elapsed_s": 0.0}
        run_dir.log(row)
        best, best_state = {**row}, learner.state()
        run_dir.save_checkpoint({"iteration": 0, "model": learner.state(), "optimizer": opt.state_dict(),
                                 "best": best, "best_state": best_state, "elapsed": 0.0})
    for i in range(start, config.iterations):
        if budget.spent():
            break
        budget.lap()
        beta = schedule[i]
        tag = f"iteration {i + 1}/{config.iterations}"
        if config.baseline == "incremental":
            driven = {"states": config.iteration_length, "steps": 0, "expert_share": 1.0, "interventions": None,
                      "takeovers": None, "laps_driven": None}
        else:
            driven = collect(config, learner, i, beta, iteration_dir(run_dir, i),
                             lambda k: progress(k, config.iteration_length, f"{tag}: driving, beta {beta:.2f}"))
        if config.retrain == "scratch":
            torch.manual_seed(config.seed * 1000 + i)
            fresh = build_model(learner.model_spec).to(device)
            model.load_state_dict(fresh.state_dict())
            opt = bc.make_optimizer(recipe, model)
        fit = fine_tune(model, opt, recipe, config, run_dir, recipe.data, i, device,
                        lambda done, total: progress(done, total, f"{tag}: training on the aggregate"))
        progress(0, None, f"{tag}: validation")
        score = validation_score(learner, config)
        budget.stop()
        row = {"iteration": i + 1, "beta": beta if mixing else None,
               **{k: v for k, v in driven.items() if k != "track_seeds"},
               **fit, **score, "elapsed_s": round(budget.elapsed, 2)}
        is_best = better(row, best)
        if is_best:
            best, best_state = {**row}, learner.state()
        run_dir.log(row)
        run_dir.save_checkpoint({"iteration": i + 1, "model": learner.state(), "optimizer": opt.state_dict(),
                                 "best": best, "best_state": best_state, "elapsed": budget.elapsed})
        what = (f"{config.iteration_length} more static rows" if config.baseline == "incremental"
                else f"beta {beta:.3f}  interventions {driven['interventions']}")
        log(f"{tag}: {what}  validation {score['val_interventions_per_lap']} interventions/lap"
            + ("  (best)" if is_best else ""))
    driver = TorchDriver.from_file(learner.config(), best_state, device=config.device)
    rows = run_dir.metrics()
    done = [r for r in rows if r["iteration"] > 0]
    last_driver = keep_last(run_dir, learner, best["iteration"], len(done))
    summary = {"init": str(init), "baseline": config.baseline, "iterations": len(done),
               "iteration_length": config.iteration_length, "schedule": config.schedule if mixing else None,
               "decay": config.decay if mixing else None,
               "betas": [round(b, 4) for b in schedule[:len(done)]] if mixing else None,
               "best_iteration": best["iteration"], "last_driver": last_driver,
               "best_val_interventions_per_lap": best["val_interventions_per_lap"],
               "states": sum(r["states"] for r in done), "train_s": round(budget.elapsed, 2),
               "collection_interventions": [r.get("interventions") for r in done]}
    name = "incremental baseline" if config.baseline == "incremental" else f"DAgger ({config.schedule})"
    return Trained(config, driver, summary, ("iteration", "iteration"),
                   [("interventions per lap (validation)", [("val_interventions_per_lap", name)]),
                    ("MLHP (validation)", [("val_mlhp", name)]),
                    ("beta, expert share", [("beta", "beta"), ("expert_share", "expert's share of steps")])],
                   f"{name} from {init.name} (seed {config.seed})")
