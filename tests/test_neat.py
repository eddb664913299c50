"""NEAT: the batched evaluator against neat-python's own networks, the reproduction
schemes, determinism and resume, the run directory."""

import json
import pickle
import random

import numpy as np
import pytest

neat = pytest.importorskip("neat")

from drivelab import learn  # noqa: E402
from drivelab.drivers.neat_net import ACTIVATIONS, activate, compile_genomes  # noqa: E402
from drivelab.drivers.saved import load_driver  # noqa: E402
from drivelab.learn import RunDir  # noqa: E402
from drivelab.learn import neat as N  # noqa: E402
from drivelab.learn.neat_reproduction import SCHEMES  # noqa: E402
from tests.conftest import cli, without_timings  # noqa: E402

QUICK = dict(pop=12, generations=3, episode_steps=150, eval_suites=[], heldout_suite="ninety/val")


def _config(tmp_path, reproduction="default", **params):
    nested = {}
    for key, value in params.items():
        section, name = key.split(".")
        nested.setdefault(section, {})[name] = value
    c = learn.make_config("neat", reproduction=reproduction, pop=30, neat_params=nested)
    return N.neat_config(c, tmp_path / f"{reproduction}.ini")


def test_batched_networks_equal_neat_pythons_activate_for_every_shape(tmp_path):
    cfg = _config(tmp_path, **{"DefaultGenome.node_add_prob": 0.6, "DefaultGenome.conn_add_prob": 0.9,
                               "DefaultGenome.conn_delete_prob": 0.3, "DefaultGenome.node_delete_prob": 0.2,
                               "DefaultGenome.activation_options": " ".join(ACTIVATIONS),
                               "DefaultGenome.activation_mutate_rate": 0.5, "DefaultGenome.enabled_mutate_rate": 0.2,
                               "DefaultGenome.response_mutate_rate": 0.5, "DefaultGenome.response_mutate_power": 0.5})
    random.seed(3)
    pop = neat.Population(cfg, seed=3)
    genomes = list(pop.population.values())
    cfg.genome_config.innovation_tracker = pop.reproduction.innovation_tracker
    shapes = set()
    for rounds in range(25):  # grow and prune topologies: every shape the config can produce
        for g in genomes:
            g.mutate(cfg.genome_config)
        shapes |= {(len(g.nodes), sum(c.enabled for c in g.connections.values())) for g in genomes}
    assert len(shapes) > 40
    x = np.random.default_rng(0).uniform(-1.5, 1.5, size=(len(genomes) * 8, 15))
    car_genome = np.repeat(np.arange(len(genomes)), 8)
    ours = activate(compile_genomes(genomes, cfg), x, car_genome)
    theirs = np.array([neat.nn.FeedForwardNetwork.create(genomes[g], cfg).activate(list(row))
                       for g, row in zip(car_genome, x)])
    assert np.array_equal(ours, theirs)  # bit for bit: same order, same formulas
    assert np.array_equal(ours > 0.5, theirs > 0.5)  # hence identical actions


def test_recurrent_or_unsupported_configs_are_refused(tmp_path):
    with pytest.raises(learn.ConfigError, match="feed_forward = False allows recurrent"):
        _config(tmp_path, **{"DefaultGenome.feed_forward": False})
    with pytest.raises(learn.ConfigError, match="activation cube not supported"):
        _config(tmp_path, **{"DefaultGenome.activation_options": "sigmoid cube"})
    with pytest.raises(learn.ConfigError, match="neat_params.Genome: the INI has no section \\[Genome\\]"):
        _config(tmp_path, **{"Genome.x": 1})
    with pytest.raises(learn.ConfigError, match="fitness_criterion = weird; expected one of max, min, mean"):
        _config(tmp_path, **{"NEAT.fitness_criterion": "weird"})
    headless = tmp_path / "headless.ini"
    headless.write_text("pop_size = 50\nfitness_criterion = max\n")
    with pytest.raises(learn.ConfigError, match="headless.ini: not a neat-python INI file"):
        N.neat_config(learn.make_config("neat", neat_config=str(headless)), tmp_path / "out.ini")


@pytest.mark.parametrize("scheme", ["purge", "nopurge"])
def test_seed003_schemes_keep_the_population_size_and_the_elite(tmp_path, scheme):
    cfg = _config(tmp_path, scheme)
    pop = neat.Population(cfg, seed=1)
    for i, g in enumerate(sorted(pop.population.values(), key=lambda g: g.key)):
        g.fitness = float(i)
    best = max(pop.population.values(), key=lambda g: g.fitness)
    ranked = sorted(pop.population.values(), key=lambda g: -g.fitness)
    rank = {g.key: r for r, g in enumerate(ranked)}
    new = pop.reproduction.reproduce(cfg, pop.species, cfg.pop_size, 0)
    assert len(new) == cfg.pop_size and best.key in new and new[best.key] is best
    for gid, parents in pop.reproduction.ancestors.items():
        if gid not in new or len(parents) != 2:
            continue  # the initial genomes have no parents
        p1, p2 = parents
        if p1 != p2 and p1 in rank and p2 in rank:
            assert rank[p2] > rank[p1] if scheme == "purge" else abs(rank[p2] - rank[p1]) == 1


def test_same_seed_same_best_genome_and_resume_ends_with_it(tmp_path):
    a = learn.run(learn.make_config("neat", reproduction="purge", seed=4, **QUICK), tmp_path / "a")
    b = learn.run(learn.make_config("neat", reproduction="purge", seed=4, **QUICK), tmp_path / "b")
    split = learn.run(learn.make_config("neat", reproduction="purge", seed=4, **{**QUICK, "generations": 2}),
                      tmp_path / "split")
    resumed = learn.run(learn.make_config("neat", resume_from=tmp_path / "split", generations=3), tmp_path / "split",
                        resume=True)
    genome = lambda p: pickle.loads((p / "best_genome.pickle").read_bytes())  # noqa: E731
    key = lambda g: (g.key, g.fitness, sorted((k, c.weight, c.enabled) for k, c in g.connections.items()))  # noqa: E731
    assert key(genome(tmp_path / "a")) == key(genome(tmp_path / "b")) == key(genome(tmp_path / "split"))
    assert a.result["best_fitness"] == resumed.result["best_fitness"] and resumed.result["generations"] == 3
    assert without_timings(RunDir(tmp_path / "a").metrics()) == without_timings(RunDir(tmp_path / "split").metrics())
    for name in ("best_network.png", "species.png", "learning_curve.png", "neat.ini", "driver.pt"):
        assert (tmp_path / "a" / name).is_file(), name
    drv = load_driver(tmp_path / "a")  # kind "neat": the compiled network, weights-only loadable
    obs = {"rays": np.random.default_rng(0).random((3, 12), dtype=np.float32), "proprio": np.zeros((3, 4), np.float32)}
    assert drv.act(obs).shape == (3, 4)


def test_neat_keeps_the_generation_best_that_drives_the_selection_episodes_best(tmp_path):
    run = learn.run(learn.make_config("neat", reproduction="purge", seed=1, selection={"episodes": 2, "steps": 300},
                                      **QUICK), tmp_path / "run")
    rows = RunDir(tmp_path / "run").metrics()
    scores = [r["selection"] for r in rows]
    assert len(scores) == 3 and all(s is not None for s in scores)
    assert run.result["best_selection"] == max(scores) == rows[-1]["selection_best"]
    kept = pickle.loads((tmp_path / "run" / "best_genome.pickle").read_bytes())
    first = scores.index(max(scores))  # the earliest generation with the best score
    assert kept.fitness == run.result["best_fitness"] == rows[first]["fitness_best"]
    assert run.result["selection"] == "2 episode(s) of 300 steps on ninety/val, reward checkpoints, each generation"
    assert run.result["tracks"]["selection"] == {"ninety": [[1000, 1001]]}
    # the selection episodes are spent steps: one-step episodes spend less than 300-step ones
    short = learn.run(learn.make_config("neat", reproduction="purge", seed=1, selection={"episodes": 2, "steps": 1},
                                        **{**QUICK, "generations": 1}), tmp_path / "short")
    extra = rows[0]["steps"] - RunDir(tmp_path / "short").metrics()[0]["steps"]
    assert 0 < extra <= 2 * 299 and short.result["steps"] == rows[0]["steps"] - extra


def test_neat_cli_writes_its_ini_and_trains(tmp_path):
    ini = tmp_path / "seed003.ini"
    cli("train", "neat", "--write-config", str(ini))
    text = ini.read_text()
    assert "num_hidden              = 10" in text and "conn_add_prob           = 0.5" in text
    clash = cli("train", "neat", "--neat-config", str(ini), "--pop", "8", "--out", str(tmp_path / "x"), check=False)
    assert clash.returncode == 2 and "pop_size = 50, and pop = 8: give the population size once" in clash.stderr
    proc = cli("train", "neat", "--neat-config", str(ini), "--set", "neat_params.NEAT.pop_size=8", "--generations", "2",
               "--reproduction",
               "nopurge", "--set", "neat_params.DefaultGenome.conn_add_prob=0.3", "--set", "episode_steps=100", "--set", "heldout_suite=ninety/val", "--eval-suite", "",
               "--out", str(tmp_path / "run"), "--json")
    assert '"reproduction": "nopurge"' in proc.stdout
    assert "conn_add_prob = 0.3" in (tmp_path / "run" / "neat.ini").read_text()
    assert json.loads(proc.stdout)["pop"] == 8  # the INI's pop_size, not a default put over it
    assert set(SCHEMES) == {"default", "purge", "nopurge"}
