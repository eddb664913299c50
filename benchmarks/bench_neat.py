"""NEAT generation time: the batched evaluator against neat-python's ParallelEvaluator.

    python benchmarks/bench_neat.py [--pop 50] [--steps 1500] [--json-out FILE]

One generation of the default config's initial population (pop 50, seed 0) on one
``ninety/train`` track, ``--steps`` steps per episode, reward ``checkpoints``, episodes
ending on wall contact:

1. batched: every genome a car in one World, all networks in one numba kernel
   (``drivelab.learn.neat.drive_population``);
2. the peer: neat-python's ``ParallelEvaluator`` with 2 workers, each genome driving its
   own single ``DriveEnv`` through ``neat.nn.FeedForwardNetwork.activate`` - the way a
   neat-python user writes it.

Both must give the same fitness for every genome (the evaluator is exact), and the
script checks it. Then network activations per second: the batched kernel on 50,000
input rows against ``activate()`` one row at a time.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

TRACK = 7  # a ninety/train track


def _one_genome(genome, config, steps=1500):
    """neat-python style: one genome, one env, activate() per step (runs in a worker)."""
    import neat

    from drivelab.drivers.neat_net import neat_inputs
    from drivelab.envs.drive import DriveEnv

    env = DriveEnv(style="ninety", obs_mode=["rays", "proprio"], action_mode="neat", reward="checkpoints",
                   termination="terminate", tracks=[TRACK])
    obs, _ = env.reset(seed=0, options={"track_seed": TRACK})
    net = neat.nn.FeedForwardNetwork.create(genome, config)
    total = 0.0
    for _ in range(steps):
        x = neat_inputs({k: v[None] for k, v in obs.items()})[0]
        obs, r, term, trunc, _ = env.step(np.array(net.activate(list(x)), dtype=np.float32))
        total += r
        if term:
            break
    return total


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pop", type=int, default=50)
    ap.add_argument("--steps", type=int, default=1500)
    ap.add_argument("--json-out", default=None)
    args = ap.parse_args()
    import functools
    import multiprocessing

    multiprocessing.set_start_method("spawn", force=True)  # forking a process whose numba threads run deadlocks

    import neat

    from drivelab import learn
    from drivelab.drivers.neat_net import activate, compile_genomes
    from drivelab.learn import neat as N

    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        cfg = N.neat_config(learn.make_config("neat", pop=args.pop), Path(tmp) / "bench_neat.ini")
    genomes = list(neat.Population(cfg, seed=0).population.values())
    N.drive_population(genomes[:2], cfg, "ninety", [TRACK], 10, "checkpoints", 0)  # compile the kernels
    t0 = time.perf_counter()
    batched, _, used = N.drive_population(genomes, cfg, "ninety", [TRACK], args.steps, "checkpoints", 0)
    t_batched = time.perf_counter() - t0
    print(f"batched evaluator:        {t_batched:6.2f} s per generation ({used:,} car steps)", flush=True)

    fitness = {}

    def record(items, config):
        for _, g in items:
            fitness[g.key] = g.fitness

    pe = neat.ParallelEvaluator(2, functools.partial(_one_genome, steps=args.steps))
    items = [(g.key, g) for g in genomes]
    t0 = time.perf_counter()
    pe.evaluate(items, cfg)
    t_parallel = time.perf_counter() - t0
    record(items, cfg)
    if hasattr(pe, "close"):
        pe.close()
    theirs = np.array([fitness[g.key] for g in genomes])
    same = np.allclose(batched, theirs, rtol=1e-9, atol=1e-9)
    print(f"ParallelEvaluator (2 workers): {t_parallel:6.2f} s per generation", flush=True)
    print(f"generation time ratio: {t_parallel / t_batched:.1f}x faster batched; fitness identical: {same} "
          f"(max difference {np.abs(batched - theirs).max():.2e})", flush=True)

    rows = 50_000
    x = np.random.default_rng(0).uniform(-1, 1, size=(rows, 15))
    car = np.arange(rows) % len(genomes)
    net = compile_genomes(genomes, cfg)
    activate(net, x[:10], car[:10])
    t0 = time.perf_counter()
    activate(net, x, car)
    per_s_batched = rows / (time.perf_counter() - t0)
    nets = [neat.nn.FeedForwardNetwork.create(g, cfg) for g in genomes]
    n_py = 5_000
    t0 = time.perf_counter()
    for i in range(n_py):
        nets[car[i]].activate(list(x[i]))
    per_s_py = n_py / (time.perf_counter() - t0)
    print(f"activations/s: batched {per_s_batched:,.0f}, activate() {per_s_py:,.0f}, "
          f"ratio {per_s_batched / per_s_py:.0f}x")
    if args.json_out:
        Path(args.json_out).write_text(json.dumps({
            "batched_s": t_batched, "parallel_evaluator_s": t_parallel, "ratio": t_parallel / t_batched,
            "fitness_identical": bool(same), "activations_per_s": per_s_batched, "activate_per_s": per_s_py}) + "\n")


if __name__ == "__main__":
    main()
