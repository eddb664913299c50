"""NEAT on ray sensors (the NEAT driving paper), on neat-python 2.0 with a batched evaluator.

The loop, top to bottom:

    population <- neat.Population(INI config, seed)                 # neat-python's genomes and species
    every generation:
        compile every genome into one padded layout                # drivelab.drivers.neat_net
        drive all of them at once on the run's training tracks (drawn once from the seed, as
            the NEAT driving paper trained on one track): pop x episodes cars in one World, fixed-length episodes
            (ending early on wall contact), the whole population's networks in one kernel
        fitness = mean training return (reward "checkpoints", or "safe")
        the generation's best genome drives the selection episodes (learn.base.Selection: the
            first ninety/val tracks, the training reward); the best of them so far is kept
        it also drives the held-out seed003 suite (clean laps counted: a learning curve, never
            a choice)
        steps counts the training and selection episodes (not the held-out diagnostic)
        reproduce with the chosen scheme (default | purge | nopurge), speciate
        checkpoint: the population, its species and reproduction state, Python's random state

Inputs (15, the NEAT driving paper): 12 rays, forward and lateral speed, acceleration (scaled as in
:func:`drivelab.drivers.neat_net.neat_inputs`); outputs (4): gas, reverse, left, right
(action mode ``neat``). The INI file is neat-python's own (``drivelab train neat
--write-config FILE`` writes the default: the NEAT driving paper's hyper-parameters); ``neat_params``
overrides single entries by section (``{"DefaultGenome": {"conn_add_prob": 0.3}}``,
``--set neat_params.DefaultGenome.conn_add_prob=0.3``).

Determinism and resume: neat-python draws from Python's global ``random``, seeded by
``Population(seed=...)``; a checkpoint holds the whole population object and that
generator's state, so a resumed run ends with the same best genome as an uninterrupted
one (neat-python's own Checkpointer re-runs the last generation and does not promise it).
"""

from __future__ import annotations

import copy
import pickle
import random
import configparser
from configparser import ConfigParser
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field

from ..drivers.neat_net import NEATDriver, activate, check_config, compile_genomes, neat_inputs
from ..envs.drive import DriveCore
from ..envs.loop import Step, drive_until_done
from ..files import atomic_write
from ..sim.tracks import track_set
from .base import Budget, ConfigError, LearnerConfig, Selection, Trained, begin
from .settings import StyleName, setting
from .neat_reproduction import SCHEMES
from .rundir import RunDirError

# The NEAT driving paper's hyper-parameters (§5) where it states them; neat-python's example values elsewhere.
DEFAULT_INI = """\
# drivelab's NEAT defaults: the NEAT driving paper's hyper-parameters (num_hidden, node and connection
# add/delete, weight and bias mutation, pop 50); the rest as neat-python's examples.
[NEAT]
fitness_criterion     = max
fitness_threshold     = 1e9
pop_size              = 50
reset_on_extinction   = True
no_fitness_termination = True

[DefaultGenome]
activation_default      = sigmoid
activation_mutate_rate  = 0.0
activation_options      = sigmoid
aggregation_default     = sum
aggregation_mutate_rate = 0.0
aggregation_options     = sum
bias_init_mean          = 0.0
bias_init_stdev         = 1.0
bias_init_type          = gaussian
bias_max_value          = 30.0
bias_min_value          = -30.0
bias_mutate_power       = 0.1
bias_mutate_rate        = 0.1
bias_replace_rate       = 0.02
compatibility_disjoint_coefficient = 1.0
compatibility_weight_coefficient   = 0.5
conn_add_prob           = 0.5
conn_delete_prob        = 0.5
enabled_default         = True
enabled_mutate_rate     = 0.01
enabled_rate_to_true_add  = 0.0
enabled_rate_to_false_add = 0.0
feed_forward            = True
initial_connection      = partial_direct 0.5
node_add_prob           = 0.02
node_delete_prob        = 0.02
num_hidden              = 10
num_inputs              = 15
num_outputs             = 4
response_init_mean      = 1.0
response_init_stdev     = 0.0
response_init_type      = gaussian
response_max_value      = 30.0
response_min_value      = -30.0
response_mutate_power   = 0.0
response_mutate_rate    = 0.0
response_replace_rate   = 0.0
single_structural_mutation = false
structural_mutation_surer  = default
weight_init_mean        = 0.0
weight_init_stdev       = 1.0
weight_init_type        = gaussian
weight_max_value        = 30
weight_min_value        = -30
weight_mutate_power     = 0.1
weight_mutate_rate      = 0.9
weight_replace_rate     = 0.02

[DefaultSpeciesSet]
compatibility_threshold = 3.6

[DefaultStagnation]
species_fitness_func = max
max_stagnation       = 15
species_elitism      = 2

[DefaultReproduction]
elitism            = 2
survival_threshold = 0.2
min_species_size   = 2

[PurgeReproduction]
elitism      = 1
min_mutation = 0.1

[NoPurgeReproduction]
elitism       = 1
crossover_max = 0.4
mutation_max  = 0.6
"""


FITNESS_CRITERIA = ("max", "min", "mean")  # neat-python's


class Config(LearnerConfig):
    """Every setting of a NEAT run (``config.yaml`` holds exactly this; the INI beside it)."""

    method: Literal["neat"] = "neat"
    preset: str = "seed003"
    reproduction: Literal["default", "purge", "nopurge"] = setting(
        "purge", "default is neat-python's; purge and nopurge the NEAT driving paper's", flag=True)
    neat_config: str | None = setting(None, "an INI file of neat-python (default: the NEAT driving paper's)", flag=True)
    neat_params: dict[str, dict[str, str | float | int | bool]] = Field(
        {}, description="INI overrides by section: {DefaultGenome: {conn_add_prob: 0.3}}")
    pop: int | None = setting(None, flag=True, ge=4, help="population size (default: the INI's pop_size; the default INI's "
                                                    "is 50)")
    generations: int = setting(10, "the budget: generations to evolve (a resumed run may raise it)", flag=True,
                               resumable=True, ge=1)
    style: StyleName = setting("ninety", "track style of the training episodes", flag=True)
    reward: Literal["checkpoints", "safe"] = setting("checkpoints", "training reward", flag=True)
    episodes: int = Field(1, ge=1, description="training tracks (ninety/train, drawn once by the seed: the NEAT driving paper "
                                               "trained on one track)")
    episode_steps: int = Field(1500, ge=1, description="steps per episode (never wall-clock)")
    selection: Selection = Field(Selection(), description="how the kept genome is chosen among the generations' "
                                                          "best (learn.base.Selection)")
    heldout_suite: str = Field("seed003", description="suite the generation's best genome drives (clean laps): a "
                                                      "learning curve, never a choice")
    eval_suites: list[str] = ["seed003"]



def write_config(path: str | Path) -> Path:
    """The default INI (the NEAT driving paper's hyper-parameters), for ``--write-config FILE``."""
    atomic_write(path, DEFAULT_INI)
    return Path(path)


def neat_config(config: Config, out: Path):
    """The neat-python Config of a run: the INI, the overrides and pop, written to ``out``."""
    import neat

    parser = ConfigParser()
    source = config.neat_config or "the default NEAT config"
    if config.neat_config:
        path = Path(config.neat_config)
        if not path.is_file():
            raise ConfigError(f"neat_config {path}: no such file")
        try:
            parser.read_string(path.read_text(), source=str(path))
        except (configparser.Error, UnicodeDecodeError) as exc:
            raise ConfigError(f"neat_config {path}: not a neat-python INI file ({str(exc).splitlines()[0]})") from None
    else:
        parser.read_string(DEFAULT_INI)
    if not parser.has_section("NEAT"):
        raise ConfigError(f"{source}: no [NEAT] section (neat-python's INI needs [NEAT], [DefaultGenome], "
                          "[DefaultSpeciesSet], [DefaultStagnation] and the reproduction's section)")
    for section, entries in config.neat_params.items():
        if not parser.has_section(section):
            raise ConfigError(f"neat_params.{section}: the INI has no section [{section}]")
        for name, value in entries.items():
            parser.set(section, name, str(value).lower() if isinstance(value, bool) else str(value))
    criterion = parser.get("NEAT", "fitness_criterion", fallback="max")
    if criterion not in FITNESS_CRITERIA:
        raise ConfigError(f"{source}: [NEAT] fitness_criterion = {criterion}; expected one of "
                          f"{', '.join(FITNESS_CRITERIA)}")
    ini_pop = parser.get("NEAT", "pop_size", fallback=None)
    if config.pop is not None:
        if config.neat_config and ini_pop is not None and int(ini_pop) != config.pop:
            raise ConfigError(f"{source}: [NEAT] pop_size = {ini_pop}, and pop = {config.pop}: give the population "
                              "size once (drop --pop, or pop_size from the file)")
        parser.set("NEAT", "pop_size", str(config.pop))
    elif ini_pop is None:
        raise ConfigError(f"{source}: [NEAT] has no pop_size; give it there or as --pop")
    scheme = SCHEMES[config.reproduction]
    if not parser.has_section(scheme.__name__):
        raise ConfigError(f"the NEAT config has no [{scheme.__name__}] section for --reproduction {config.reproduction}")
    with open(out, "w") as f:
        parser.write(f)
    try:
        cfg = neat.Config(neat.DefaultGenome, scheme, neat.DefaultSpeciesSet, neat.DefaultStagnation, str(out))
    except Exception as exc:  # noqa: BLE001 - neat-python raises plain exceptions naming the item
        raise ConfigError(f"NEAT config {config.neat_config or 'default'}: {exc}") from None
    try:
        check_config(cfg)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    return cfg


# -- the batched evaluator -------------------------------------------------------------
def drive_population(genomes, cfg, style: str, tracks: list[int], steps: int, reward: str, seed: int):
    """Every genome on every track, all at once. Returns (fitness, clean lap, env steps):
    fitness the mean return over the tracks; clean lap: a lap before any wall contact."""
    net = compile_genomes(genomes, cfg)
    g, e = len(genomes), len(tracks)
    n = g * e
    core = DriveCore(n, style, obs_mode=["rays", "proprio"], action_mode="neat", reward=reward,
                     termination="terminate", tracks=sorted(set(tracks)))
    core.reset_cars(np.arange(n), [seed + i for i in range(n)], {"track_seed": [t for _ in range(g) for t in tracks]})
    car_genome = np.repeat(np.arange(g), e)
    total = np.zeros(n)
    used = 0

    def on_step(s: Step):
        nonlocal used
        total[s.live] += s.rewards[s.live]
        used += int(s.live.sum())

    drive_until_done(core, lambda obs, live: activate(net, neat_inputs(obs), car_genome).astype(np.float32),
                     on_step=on_step, max_steps=steps)
    laps = core.world.car.laps.reshape(g, e)
    return total.reshape(g, e).mean(axis=1), (laps >= 1).any(axis=1), used


def heldout_laps(genome, cfg, suite_name: str) -> float:
    """Fraction of the suite's episodes the genome laps without wall contact."""
    from ..eval.evaluate import evaluate
    from ..eval.suites import get_suite

    result = evaluate(NEATDriver(compile_genomes([genome], cfg)), get_suite(suite_name), keep_trajectories=False)
    return float(np.mean([(r["laps"] or 0) >= 1 and not r["crashed"] for r in result.episodes]))


# -- the loop ----------------------------------------------------------------------------
def train(config: Config, run_dir, resume: bool, progress, log) -> Trained:
    import neat

    ini = run_dir.path / "neat.ini"
    run_dir.path.mkdir(parents=True, exist_ok=True)
    cfg = neat_config(config, ini)
    pool = track_set(config.style, f"{config.style}/train")
    tracks = [int(pool[i]) for i in np.random.default_rng([config.seed, 0]).integers(0, len(pool), size=config.episodes)]
    sel = config.selection
    sel_tracks = [int(t) for t in sel.track_seeds(config.style)]
    steps, last_selection = 0, 0
    best, best_fitness, best_selection, first_train_lap, first_heldout_lap = None, -np.inf, -np.inf, None, None
    ck = begin(run_dir, config, resume, covers=lambda row, ck: row["generation"] < ck["population"].generation)
    budget = Budget(config.budget_minutes, 0.0 if ck is None else ck["elapsed"])
    if ck is not None:
        pop = ck["population"]
        random.setstate(ck["random"])
        steps, best, best_fitness = ck["steps"], ck["best"], ck["best_fitness"]
        best_selection, last_selection = ck["best_selection"], ck["last_selection"]
        first_train_lap, first_heldout_lap = ck["first_train_lap"], ck["first_heldout_lap"]
    else:
        pop = neat.Population(cfg, seed=config.seed)
    while pop.generation < config.generations and not budget.spent():
        budget.lap()
        gen = pop.generation
        items = sorted(pop.population.items())
        fitness, lapped, used = drive_population([g for _, g in items], cfg, config.style, tracks,
                                                 config.episode_steps, config.reward, config.seed * 100_003 + gen)
        steps += used
        for (_, genome), f in zip(items, fitness):
            genome.fitness = float(f)
        gen_best = max((g for _, g in items), key=lambda g: (g.fitness, -g.key))
        selected = None
        final = gen + 1 >= config.generations or budget.spent()  # the last generation always selects
        if sel.due(steps, last_selection, final) or best is None:
            score, _, used = drive_population([gen_best], cfg, config.style, sel_tracks, sel.steps,
                                              sel.reward_of(config), 7_919 * config.seed + gen)
            steps += used  # selection episodes are spent steps, as in evolution.py
            selected, last_selection = float(score[0]), steps
            if selected > best_selection:  # the earlier generation keeps a tie
                best, best_fitness, best_selection = copy.deepcopy(gen_best), gen_best.fitness, selected
        held = heldout_laps(gen_best, cfg, config.heldout_suite)
        if first_train_lap is None and lapped.any():
            first_train_lap = gen
        if first_heldout_lap is None and held > 0:
            first_heldout_lap = gen
        species = {int(sid): max(m.fitness for m in s.members.values()) for sid, s in pop.species.species.items()}
        budget.stop()
        row = {"generation": gen, "steps": steps, "elapsed_s": round(budget.elapsed, 3),
               "fitness_best": float(fitness.max()), "fitness_mean": float(fitness.mean()),
               "lapped_train": int(lapped.sum()), "selection": selected, "selection_best": best_selection,
               "heldout_laps": held, "n_species": len(species),
               "species_best": {str(k): v for k, v in species.items()},
               "species_size": {str(k): len(s.members) for k, s in pop.species.species.items()},
               "best_nodes": len(gen_best.nodes), "best_connections": sum(c.enabled for c in gen_best.connections.values())}
        run_dir.log(row)
        log(f"generation {gen}: best {row['fitness_best']:.1f}  mean {row['fitness_mean']:.1f}  "
            f"{row['lapped_train']} lapped  held-out laps {held:.0%}  {len(species)} species")
        # the next generation: the scheme's reproduction, then neat-python's speciation
        pop.population = pop.reproduction.reproduce(cfg, pop.species, cfg.pop_size, pop.generation)
        if not pop.species.species:
            pop.population = pop.reproduction.create_new(cfg.genome_type, cfg.genome_config, cfg.pop_size)
        pop.species.speciate(cfg, pop.population, pop.generation)
        pop.generation += 1
        run_dir.save_checkpoint({"population": pop, "random": random.getstate(), "steps": steps,
                                 "elapsed": budget.elapsed, "best": best, "best_fitness": best_fitness,
                                 "best_selection": best_selection, "last_selection": last_selection,
                                 "first_train_lap": first_train_lap, "first_heldout_lap": first_heldout_lap})
        progress(pop.generation, config.generations, f"gen {gen}  best {row['fitness_best']:.1f}  "
                                                     f"held-out laps {held:.0%}")
    if best is None:
        raise RunDirError(f"{run_dir.path}: no generation finished")
    with open(run_dir.path / "best_genome.pickle", "wb") as f:  # neat-python's own genome, for its tools
        pickle.dump(best, f)
    from ..eval.plots import plot_neat_network, plot_species

    plot_neat_network(best, cfg, run_dir.path / "best_network.png",
                      title=f"kept genome {best.key}: fitness {best_fitness:.1f}, selection {best_selection:.1f}")
    plot_species(run_dir.metrics(), run_dir.path / "species.png")
    summary = {"steps": steps, "generations": pop.generation, "train_s": round(budget.elapsed, 2), "pop": cfg.pop_size,
               "reproduction": config.reproduction, "best_fitness": best_fitness, "best_selection": best_selection,
               "best_genome": best.key,
               "first_train_lap_generation": first_train_lap, "first_heldout_lap_generation": first_heldout_lap,
               "budget": {"generations": config.generations, "minutes": config.budget_minutes}}
    driver = NEATDriver(compile_genomes([best], cfg), genome_key=best.key)
    return Trained(config, driver, summary, ("generation", "generation"),
                   [(f"training return ({config.reward})", [("fitness_best", "best genome"), ("fitness_mean", "mean")]),
                    (f"selection return ({sel.reward_of(config)}, {sel.tracks or config.style + '/val'})",
                     [("selection", "generation's best genome"), ("selection_best", "best so far (kept)")]),
                    ("held-out tracks lapped cleanly", [("heldout_laps", "generation's best genome")])],
                   f"NEAT ({config.reproduction}) on {config.style} (seed {config.seed})")
