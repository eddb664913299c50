"""AGBC: a genetic algorithm designs the CNN for behavior cloning (the AGBC paper's §3, after CNN-GA).

    population <- pop random genomes (3 to 10 units: skip units and, with probability 0.5
                  where the input still allows one, pool units)
    fitness    <- a short proxy training of each genome on the BC recipe (a subset of the
                  training drives, a few epochs), scored on held-out drives: validation MAE
                  (or the accuracy within a tolerance); cached, so no genome trains twice
    for each generation:
        offspring   <- binary tournaments pick parents; one-point crossover with a cut in
                       each parent (pc 0.9); mutation (pm 0.2): add a unit 0.7, remove one,
                       change a skip unit's channels, change a pool's type (0.1 each)
        fitness of the offspring (cache first, then the backend: local, pool or Ray)
        population  <- the best pop of parents and offspring (elitist environmental
                       selection, as the paper; CNN-GA's reference code draws a roulette)
        checkpoint
    driver.pt  <- the best genome retrained with the full recipe (a bc run in final/), its
                  epoch picked on other held-out drives than the search's; the reported
                  offline metrics come from test_data, drives on tracks nothing else used

``max_macs`` bounds a genome's multiply-accumulates per image (default 1 G): a costlier
genome is over budget - never trained, it loses every tournament - so a search fits the
machine it runs on (the AGBC paper searched on GPUs with no bound; at 66x200 its widest
genomes cost 30 G, and 68 % of random genomes are over 1 G). ``redraw_over_cap`` draws the
random genomes again until they fit, so a first generation is never mostly untrained.
``budget_minutes`` stops the search between two genomes' trainings: the genomes trained by
then count, and a resume with a larger budget goes on from the fitness cache.

``search: random`` is the control (Li & Talwalkar 2019): every generation draws pop fresh
random genomes from the same space, with the same budget, seeds and recipe.

The cache is append-only JSON lines keyed by SHA-224 of the genome string, the recipe and
the data's fingerprint; a failed training (an error, out of memory) is stored with its
message and never scores 0: it loses every tournament. Every draw comes from one seeded
generator checkpointed with the population, and each genome's training is seeded by its
key, so a resumed search ends with the genome the uninterrupted one would.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import time
from pathlib import Path
from typing import Literal

import numpy as np
import torch
from pydantic import Field

from ..models.agbc import CHANNELS, check, macs, max_pools, parse
from .base import Budget, ConfigError, LearnerConfig, Trained, begin, validate
from .settings import BackendName, setting
from .rundir import FITNESS_CACHE, RunDir, SuiteNames


class Config(LearnerConfig):
    """Every setting of an AGBC search (``config.yaml`` holds exactly this)."""

    method: Literal["agbc"] = "agbc"
    data: list[str] = setting(help="recordings to learn from; repeat for several", flag=True, repeat=True)
    search: Literal["ga", "random"] = setting("ga", "ga is AGBC, random its control", flag=True)
    pop: int = setting(20, "genomes per generation", flag=True, ge=2)
    generations: int = setting(20, "the budget: generations to search (a resumed run may raise it)", flag=True,
                               resumable=True, ge=1)
    pc: float = Field(0.9, ge=0, le=1, description="crossover probability")
    pm: float = Field(0.2, ge=0, le=1, description="mutation probability")
    min_units: int = Field(3, ge=1)
    max_units: int = Field(10, ge=1, description="units of an initial genome at most")
    input_shape: list[int] = [66, 200]
    crop_top: int = 70
    crop_bottom: int = 25
    val_fraction: float = Field(0.2, gt=0, lt=1, description="drives that score the search; as many others pick "
                                                              "the final training's epoch")
    test_data: list[str] = setting([], "recordings on tracks never trained or selected on: the reported offline "
                                       "metrics; repeat for several", flag=True, repeat=True)
    proxy_epochs: int = setting(2, "epochs of a genome's proxy training", flag=True, ge=1)
    proxy_rows: int = Field(3000, ge=1, description="training rows a proxy training sees (a fixed subset)")
    proxy_lr: float = Field(1e-3, gt=0)
    batch_size: int = Field(64, ge=1)
    fitness: Literal["mae", "accuracy"] = setting("mae", "the search's score (accuracy: within --set tolerance=0.1)",
                                                  flag=True)
    tolerance: float = Field(0.1, gt=0, description="accuracy: |error| within this counts as right")
    final_epochs: int = Field(6, ge=1, description="the best genome's training with the full BC recipe")
    max_macs: float | None = setting(1e9, flag=True, gt=0, help="multiply-accumulates per image a genome may cost; a "
                                   "costlier one is over budget: never trained, it loses every tournament "
                                   "(1 G, what a CPU trains in minutes; null: no cap)")
    redraw_over_cap: bool = setting(False, "draw a random genome again while it is over max_macs, so every genome "
                                           "of the first generation and of random search trains (offspring over "
                                           "it still lose every tournament)", flag=True)
    cache: str | None = setting(None, "the fitness cache (JSON lines); default RUN_DIR/cache.jsonl", resumable=True)
    backend: BackendName = setting("local", "where genomes train (one GPU per worker where there "
                                                                "are GPUs)", flag=True, resumable=True)
    workers: int | None = setting(None, "pool / ray workers", flag=True, resumable=True, ge=1)
    address: str | None = setting(None, "ray: the cluster to join", flag=True, resumable=True)
    eval_suites: SuiteNames = ["seed002-laps"]

    def selection_rule(self) -> str:
        score = "MAE" if self.fitness == "mae" else "accuracy"
        return (f"genomes by their proxy validation {score} on {self.val_fraction:.0%} of the drives; the "
                "best genome's final training keeps the epoch with the lowest validation loss on as many other drives")



# -- the genetic operators (pure functions of a generator; every result keeps the invariants) --
def random_unit(rng, pools_left: int) -> str:
    if pools_left > 0 and rng.random() < 0.5:
        return "Pmax" if rng.random() < 0.5 else "Pavg"
    return f"S{CHANNELS[rng.integers(len(CHANNELS))]}"


def random_genome(config: Config, rng) -> list[str]:
    n = int(rng.integers(config.min_units, config.max_units + 1))
    allowed = max_pools(config.input_shape)
    units: list[str] = []
    for _ in range(n):
        units.append(random_unit(rng, allowed - sum(u.startswith("P") for u in units)))
    return repair(units, config.input_shape, rng)


def over_cap(units: list[str], config: Config) -> bool:
    """Whether a genome costs more multiply-accumulates per image than ``max_macs``."""
    return config.max_macs is not None and macs(units, config.input_shape) > config.max_macs


def draw_genome(config: Config, rng) -> list[str]:
    """A random genome for the first generation or random search; with ``redraw_over_cap``
    one under ``max_macs`` (drawn again until it is). Without it this is one
    :func:`random_genome`, so runs made before the option draw the same genomes."""
    tries = 1000
    for _ in range(tries):
        units = random_genome(config, rng)
        if not config.redraw_over_cap or not over_cap(units, config):
            return units
    raise ConfigError(f"agbc: no random genome of input {config.input_shape} was under max_macs {config.max_macs:.3g} "
                      f"in {tries} draws; raise max_macs or lower max_units")


def repair(units: list[str], input_shape, rng) -> list[str]:
    """Restore the invariants after an operator: drop surplus pool units (the last ones),
    and give a genome without skip units one."""
    units = list(units)
    while sum(u.startswith("P") for u in units) > max_pools(input_shape):
        last = max(i for i, u in enumerate(units) if u.startswith("P"))
        units.pop(last)
    if not any(u.startswith("S") for u in units):
        units.insert(int(rng.integers(len(units) + 1)), f"S{CHANNELS[rng.integers(len(CHANNELS))]}")
    check(units, input_shape)
    return units


def crossover(a: list[str], b: list[str], input_shape, rng) -> tuple[list[str], list[str]]:
    """One-point crossover, an independent cut in each parent."""
    i, j = int(rng.integers(1, len(a) + 1)), int(rng.integers(1, len(b) + 1))
    return repair(a[:i] + b[j:], input_shape, rng), repair(b[:j] + a[i:], input_shape, rng)


def mutate(units: list[str], input_shape, rng) -> list[str]:
    """Add a unit (0.7), remove one, change a skip unit's channels or a pool's type (0.1 each)."""
    units = list(units)
    r = rng.random()
    pools_left = max_pools(input_shape) - sum(u.startswith("P") for u in units)
    if r < 0.7 or len(units) == 1 and r < 0.8:
        units.insert(int(rng.integers(len(units) + 1)), random_unit(rng, pools_left))
    elif r < 0.8:
        units.pop(int(rng.integers(len(units))))
    elif r < 0.9:
        skips = [k for k, u in enumerate(units) if u.startswith("S")]
        k = skips[int(rng.integers(len(skips)))]
        units[k] = f"S{CHANNELS[rng.integers(len(CHANNELS))]}"
    else:
        pools = [k for k, u in enumerate(units) if u.startswith("P")]
        if pools:
            k = pools[int(rng.integers(len(pools)))]
            units[k] = "Pavg" if units[k] == "Pmax" else "Pmax"
    return repair(units, input_shape, rng)


def tournament(scored: list[tuple[str, float]], rng) -> list[str]:
    """Binary tournament: the better of two drawn at random (a failure scores -inf)."""
    i, j = rng.integers(len(scored), size=2)
    a, b = scored[int(i)], scored[int(j)]
    return parse(a[0] if a[1] >= b[1] else b[0])


# -- fitness: the proxy training, and its cache -----------------------------------------
def recipe(config: Config) -> dict:
    """What a genome's fitness depends on besides the genome and the data."""
    keys = ("input_shape", "crop_top", "crop_bottom", "val_fraction", "proxy_epochs", "proxy_rows", "proxy_lr",
            "batch_size", "tolerance", "seed")
    return {k: getattr(config, k) for k in keys}


def data_fingerprint(data: list[str]) -> str:
    h = hashlib.sha224()
    for d in data:
        log = Path(d) / "driving_log.csv"
        h.update(log.read_bytes() if log.is_file() else str(Path(d).resolve()).encode())
    return h.hexdigest()


def cache_key(genome: str, rec: dict, fingerprint: str) -> str:
    return hashlib.sha224(json.dumps({"genome": genome, "recipe": rec, "data": fingerprint},
                                     sort_keys=True).encode()).hexdigest()


class FitnessCache:
    """Append-only JSON lines: one entry per genome trained, keyed by :func:`cache_key`."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self.entries: dict[str, dict] = {}
        if self.path.is_file():
            lines = self.path.read_text().splitlines()
            for lineno, line in enumerate(lines, 1):
                if not line.strip():
                    continue
                try:
                    entry = json.loads(line)
                    self.entries[entry["key"]] = entry
                except (json.JSONDecodeError, KeyError):
                    if lineno < len(lines):
                        raise ValueError(f"{self.path}: line {lineno} is not a cache entry") from None
                    # a last line cut off by a crash: ignored, its genome trains again

    def get(self, key: str) -> dict | None:
        return self.entries.get(key)

    def add(self, entry: dict) -> None:
        self.entries[entry["key"]] = entry
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with self.path.open("a") as f:
            f.write(json.dumps(entry) + "\n")
            f.flush()


def proxy_fitness(task: dict) -> dict:
    """Train one genome briefly and score it on the held-out drives (a module-level
    function: the pool and Ray backends call it in their workers)."""
    from ..data import read_datasets
    from ..data.dataset import DecodedCache, DrivingDataset
    from ..data.transforms import Augment
    from ..drivers.preprocess import Preprocess
    from ..models import count_parameters, resolve_device
    from ..models.agbc import GenomeCNN
    from ..parallel.tasks import task_device
    from . import bc

    t0 = time.perf_counter()
    out = {"key": task["key"], "genome": task["genome"]}
    try:
        device = resolve_device(task_device(task["device"]))
        rec = task["recipe"]
        torch.manual_seed(int(task["key"][:8], 16))  # each genome's training: a function of its key
        data = read_datasets(task["data"])
        pre = Preprocess(rec["crop_top"], rec["crop_bottom"], tuple(rec["input_shape"]), task["jpeg_quality"])
        cache = DecodedCache(data, ["center"], pre, task["cache_dir"])
        train_ds = DrivingDataset(data, pre, ["center"], cache, augment=Augment(), seed=rec["seed"],
                                  rows=np.asarray(task["train_rows"]))
        val_ds = DrivingDataset(data, pre, ["center"], cache, rows=np.asarray(task["val_rows"]))
        model = GenomeCNN(task["genome"], rec["input_shape"]).to(device=device, memory_format=torch.channels_last)
        opt = torch.optim.Adam(model.parameters(), lr=rec["proxy_lr"], weight_decay=5e-4)
        loss_fn = torch.nn.L1Loss()
        rng = np.random.default_rng(int(task["key"][8:16], 16))
        for epoch in range(rec["proxy_epochs"]):
            train_ds.set_epoch(epoch)
            bc.train_epoch(model, opt, loss_fn, train_ds, rng.permutation(len(train_ds)), rec["batch_size"], device)
        pred, true = bc.predict(model, val_ds, device)
        err = np.abs(pred[:, 0] - true[:, 0])
        out.update(mae=float(err.mean()), accuracy=float(np.mean(err <= rec["tolerance"])),
                   parameters=count_parameters(model), error=None)
    except Exception as exc:  # noqa: BLE001 - a failure (out of memory included) is a result, never fitness 0
        out.update(mae=None, accuracy=None, parameters=None, error=f"{type(exc).__name__}: {exc}"[:500])
    out["seconds"] = round(time.perf_counter() - t0, 2)
    return out


def score(entry: dict, fitness: str) -> float:
    """Higher is better; a failed training loses to everything."""
    if entry.get("error") or entry.get("mae") is None:
        return float("-inf")
    return -entry["mae"] if fitness == "mae" else entry["accuracy"]


def final_selection_drives(drives: np.ndarray, search_rows: np.ndarray, fraction: float, seed: int) -> list[int]:
    """The drives that pick the final training's epoch: none of those that scored the search
    (so the architecture and the epoch are chosen on different drives), about ``fraction``
    of all drives, drawn by the seed."""
    searched = set(np.unique(drives[search_rows]).tolist())
    rest = [d for d in np.unique(drives).tolist() if d not in searched]
    if len(rest) < 2:
        raise ValueError(f"AGBC needs at least 3 drives (recordings or episodes): one scores the search, one picks the "
                         f"final epoch, one or more train; the data has {len(rest) + len(searched)}")
    n = min(len(rest) - 1, max(1, int(round(fraction * len(np.unique(drives))))))
    return sorted(int(d) for d in np.random.default_rng([seed, 13]).permutation(rest)[:n])


# -- the search ---------------------------------------------------------------------
def train(config: Config, run_dir: RunDir, resume: bool, progress, log) -> Trained:
    from ..data import read_datasets
    from ..data.dataset import DecodedCache
    from ..drivers.preprocess import Preprocess
    from ..eval.plots import plot_genome
    from ..parallel.tasks import map_tasks
    from . import bc

    data = read_datasets(config.data)
    train_rows, val_rows = bc.split_by_drive(data.drives, config.val_fraction, config.seed)
    final_drives = final_selection_drives(data.drives, val_rows, config.val_fraction, config.seed)
    subset = np.sort(np.random.default_rng([config.seed, 12]).permutation(train_rows)[:config.proxy_rows])
    jpeg = bc.recorded_jpeg_quality(config.data)
    cache_dir = str(Path(config.data[0]) / ".drivelab_cache")
    pre = Preprocess(config.crop_top, config.crop_bottom, tuple(config.input_shape), jpeg)
    DecodedCache(data, ["center"], pre, cache_dir)  # decoded once here, read by every worker
    rec, fingerprint = recipe(config), data_fingerprint(config.data)
    cache = FitnessCache(Path(config.cache) if config.cache else run_dir.path / FITNESS_CACHE)
    base_task = {"recipe": rec, "data": list(config.data), "jpeg_quality": jpeg, "cache_dir": cache_dir,
                 "train_rows": subset.tolist(), "val_rows": val_rows.tolist(), "device": config.device}
    stats = {"hits": 0, "trained": 0, "over_budget": 0}

    def evaluate(genomes: list[list[str]], status: str) -> tuple[list[tuple[str, float]], bool]:
        """The genomes' fitness (-inf: over max_macs or failed), and whether all were
        scored: the minute budget may stop the trainings between two genomes, and then
        only the scored ones are returned."""
        names = ["-".join(g) for g in genomes]
        over = {n for n in names if over_cap(parse(n), config)}  # before the cache: the budget decides, not history
        feasible = [n for n in names if n not in over]
        stats["over_budget"] += len(names) - len(feasible)
        keys = {n: cache_key(n, rec, fingerprint) for n in feasible}
        todo = sorted({n for n in feasible if cache.get(keys[n]) is None}, key=names.index)
        stats["hits"] += len(feasible) - len([n for n in feasible if n in todo])
        done = [0]

        def finished(i, entry):
            cache.add(entry)
            done[0] += 1
            progress(done[0], len(todo), f"{status}: trained {done[0]}/{len(todo)} (cached {len(names) - len(todo)})")
            if entry["error"]:
                log(f"{entry['genome']}: failed ({entry['error']})")

        trained = map_tasks(proxy_fitness, [{**base_task, "genome": n, "key": keys[n]} for n in todo],
                            config.backend, config.workers, config.address, config.threads, on_done=finished,
                            stop=budget.spent)
        stats["trained"] += len(trained)
        if over:
            log(f"{status}: {len(names) - len(feasible)} of {len(names)} genomes over max_macs "
                f"{config.max_macs:.3g}, not trained (e.g. {sorted(over)[0]})")
        complete = len(trained) == len(todo)
        if not complete:
            log(f"{status}: the {config.budget_minutes:g}-minute budget ran out after {len(trained)} of {len(todo)} "
                f"trainings; the search ends with the genomes scored so far (a larger --budget-minutes "
                f"goes on from the fitness cache: nothing trained is trained again)")
        return [(n, float("-inf") if n in over else score(cache.get(keys[n]), config.fitness)) for n in names
                if n in over or cache.get(keys[n]) is not None], complete

    ck = begin(run_dir, config, resume, covers=lambda row, ck: row["generation"] <= ck["generation"])
    budget = Budget(config.budget_minutes, 0.0 if ck is None else ck["elapsed"])
    if ck is not None:
        rng = np.random.default_rng()
        rng.bit_generator.state = ck["rng"]
        population, generation = ck["population"], ck["generation"]
        stats.update(ck["stats"])
    else:
        rng = np.random.default_rng([config.seed, 11])
        population, generation = None, 0
    while generation < config.generations and not budget.spent():
        budget.lap()
        tag = f"generation {generation + 1}/{config.generations}"
        if population is None:
            population, complete = evaluate([draw_genome(config, rng) for _ in range(config.pop)], tag)
        else:
            if config.search == "random":
                offspring = [draw_genome(config, rng) for _ in range(config.pop)]
            else:
                offspring = []
                while len(offspring) < config.pop:
                    a, b = tournament(population, rng), tournament(population, rng)
                    if rng.random() < config.pc:
                        a, b = crossover(a, b, config.input_shape, rng)
                    offspring += [mutate(g, config.input_shape, rng) if rng.random() < config.pm else g for g in (a, b)]
                offspring = offspring[:config.pop]
            scored, complete = evaluate(offspring, tag)
            union = {n: s for n, s in population + scored}  # one place per architecture
            population = sorted(union.items(), key=lambda kv: -kv[1])[:config.pop]
        budget.stop()
        if not complete:  # out of time: no row and no checkpoint for a part of a generation
            break
        generation += 1
        best_name, best = max(population, key=lambda kv: kv[1])
        entry = cache.get(cache_key(best_name, rec, fingerprint)) if np.isfinite(best) else None
        finite = [s for _, s in population if np.isfinite(s)]
        over = sum(over_cap(parse(n), config) for n, _ in population)
        row = {"generation": generation, "best_fitness": best if entry else None,
               "mean_fitness": float(np.mean(finite)) if finite else None,
               "best_mae": entry and entry["mae"], "best_accuracy": entry and entry["accuracy"],
               "best_parameters": entry and entry["parameters"], "best_genome": best_name if entry else None,
               "failed": len(population) - len(finite) - over, "over_budget": over,
               "cache_hits": stats["hits"], "trained": stats["trained"], "elapsed_s": round(budget.elapsed, 2)}
        run_dir.log(row)
        run_dir.save_checkpoint({"rng": rng.bit_generator.state, "population": population,
                                 "generation": generation, "elapsed": budget.elapsed, "stats": dict(stats)})
        found = f"best {best_name} (MAE {entry['mae']:.4f}, accuracy {entry['accuracy']:.3f})" if entry else "no genome trained"
        log(f"{tag}: {found}, {stats['trained']} trained, {stats['hits']} from the cache, "
            f"{stats['over_budget']} over budget")
    best_name, best = max(population or [("", float("-inf"))], key=lambda kv: kv[1])
    if not np.isfinite(best):
        raise ConfigError(f"agbc: no genome of the last population trained (over max_macs {config.max_macs}, "
                          f"failed - see {cache.path} - or the minute budget ran out first); raise max_macs, "
                          f"pop, generations or budget_minutes")
    plot_genome(best_name, run_dir.path / "architecture.png", title=f"AGBC best ({config.search}, seed {config.seed})")
    final = run_dir.path / "final"
    final_config = bc.Config(data=config.data, model={"name": "agbc", "genome": best_name}, cameras=["center"],
                             input_shape=config.input_shape, crop_top=config.crop_top, crop_bottom=config.crop_bottom,
                             epochs=config.final_epochs, val_drives=final_drives, test_data=config.test_data,
                             seed=config.seed, device=config.device, threads=config.threads, eval_suites=[])
    final_dir = RunDir(final, method="bc")
    trained_for = (validate(bc.Config, final_dir.read_config(), str(final / "config.yaml")).model.kwargs.get("genome")
                   if (final / "config.yaml").is_file() else best_name)
    if trained_for != best_name:
        shutil.rmtree(final)  # trained for the best of fewer generations: the search went on since
    final_resume = final_dir.checkpoint_path.is_file()
    if not final_resume:
        final_dir.discard_unstarted()
        final_dir.check_fresh()
    log(f"training {best_name} with the full recipe ({config.final_epochs} epochs) in {final}")
    fitted = bc.train(final_config, final_dir, final_resume, progress, log)
    entries = [cache.get(cache_key(n, rec, fingerprint)) for n, _ in population]
    summary = {"search": config.search, "generations": generation, "best_genome": best_name,
               "best_proxy": {k: cache.get(cache_key(best_name, rec, fingerprint))[k]
                              for k in ("mae", "accuracy", "parameters")},
               "trained": stats["trained"], "cache_hits": stats["hits"], "over_budget": stats["over_budget"],
               "max_macs": config.max_macs, "best_macs": macs(parse(best_name), config.input_shape),
               "cache_hit_rate": round(stats["hits"] / max(stats["hits"] + stats["trained"], 1), 3),
               "failures": sum(1 for e in entries if e and e["error"]), "search_s": round(budget.elapsed, 2),
               "train_s": round(budget.elapsed + fitted.summary["train_s"], 2),  # search + final training, over resumes
               "final": fitted.summary, "offline": fitted.summary["offline"],
               "selection_offline": fitted.summary["selection_offline"], "parameters": fitted.summary["parameters"],
               "drives": {"search": sorted(int(d) for d in np.unique(data.drives[val_rows])), "final_selection": final_drives},
               "budget": {"generations": config.generations, "pop": config.pop, "minutes": config.budget_minutes}}
    name = "AGBC" if config.search == "ga" else "random search"
    return Trained(config, fitted.driver, summary, ("generation", "generation"),
                   [("proxy validation MAE (best)", [("best_mae", name)]),
                    ("accuracy within tolerance (best)", [("best_accuracy", name)]),
                    ("genomes", [("trained", "trained"), ("cache_hits", "from the cache")])],
                   f"{name} over CNN architectures (seed {config.seed})")
