"""Population evaluation throughput: the seed001 CNN, P = 32 individuals x E = 2 episodes.

    python benchmarks/bench_population.py [--quick] [--steps T] [--json-out FILE]

Three figures, frames per second (one frame = one car-step = one network input):

1. end to end: ``drivelab.parallel.rollout`` - 64 cars in one World, 80x80 cameras
   rendered, the 32 networks applied batched (vmap over stacked parameters), actions,
   rewards and bookkeeping;
2. pure inference: the same batched network calls on the same number of stored
   frames (nothing simulated) - the floor the end-to-end figure is compared with;
3. one at a time: each individual drives its episodes alone through
   ``gymnasium.make("drivelab/Road-v0")``, its network called per frame - how
   EvoTorch's GymNE and most paper code evaluate a population.

Cars run with ``termination="intervene"`` so every episode lasts the same number of
steps. torch and numba threads are set to the core count and printed.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import numpy as np
import torch


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer steps (noisier)")
    ap.add_argument("--steps", type=int, default=None, help="steps per episode (default 200, quick 60)")
    ap.add_argument("--json-out", default=None)
    args = ap.parse_args()
    steps = args.steps or (60 if args.quick else 200)

    import gymnasium as gym

    import drivelab  # noqa: F401
    from drivelab import learn
    from drivelab.parallel import BatchedPolicy, RolloutTask, rollout
    from drivelab.parallel.backends import set_threads
    from drivelab.sim.bank import TrackBank

    threads = os.cpu_count() or 1
    set_threads(threads)
    p, e = 32, 2
    config = learn.make_config("es", preset="seed001", budget_steps=1)
    spec = config.policy.spec()
    policy = BatchedPolicy(spec)
    thetas = np.stack([policy.flat.initial(s) for s in range(p)])
    task = RolloutTask("road", (0, 1), (0, 1), steps, termination="intervene", target_speed=8.0)
    print(f"# seed001 CNN ({policy.dim:,} parameters), P={p}, E={e}, {steps} steps per episode, "
          f"{platform.processor() or platform.machine()}, torch {torch.__version__} threads {torch.get_num_threads()}, "
          f"numba threads {threads}, chunk {config.chunk}")

    bank = TrackBank(capacity=4)  # the tracks are built once, as a worker's bank keeps them
    rollout(policy, thetas[:config.chunk], RolloutTask("road", (0, 1), (0, 1), 5, termination="intervene"),
            config.chunk, bank=bank)  # warm up kernels and tracks
    t0 = time.perf_counter()
    res = rollout(policy, thetas, task, config.chunk, bank=bank)
    end_to_end = res.steps.sum() / (time.perf_counter() - t0)

    frames = torch.rand(p * e, 3, 80, 80)  # stored frames: the same shapes as the rollout feeds
    forwards = [policy.bind(torch.from_numpy(thetas[k:k + config.chunk])) for k in range(0, p, config.chunk)]
    per = config.chunk * e
    for f in forwards:
        f([frames[:per]])
    t0 = time.perf_counter()
    for _ in range(steps):
        for k, f in enumerate(forwards):
            f([frames[k * per:(k + 1) * per]]).argmax(-1)
    inference = p * e * steps / (time.perf_counter() - t0)

    n_single = 4 if args.quick else 8  # individuals timed one at a time (the rate is per frame)
    t0, count = time.perf_counter(), 0
    for i in range(n_single):
        drv = spec.driver(thetas[i])
        for j in range(e):
            env = gym.make("drivelab/Road-v0", obs_mode="camera", action_mode="discrete", camera_shape=(80, 80),
                           termination="intervene", tracks=[j], max_episode_steps=steps)
            obs, _ = env.reset(seed=j)
            done = False
            while not done:
                obs, _, term, trunc, _ = env.step(int(drv.act(obs[None])[0]))
                count += 1
                done = term or trunc
    single = count / (time.perf_counter() - t0)

    overhead = inference / end_to_end - 1.0
    rows = [("end to end (drivelab.parallel.rollout)", end_to_end, ""),
            ("pure batched inference, stored frames", inference, ""),
            ("one at a time through gymnasium.make", single, "")]
    print("| evaluation | frames/s |\n|---|---:|")
    for name, fps, _ in rows:
        print(f"| {name} | {fps:,.0f} |")
    print(f"\nsimulation + bookkeeping add {100 * overhead:.0f} % to pure inference (target: at most 20 %)")
    print(f"batched population / one at a time: {end_to_end / single:.1f}x")
    if args.json_out:
        with open(args.json_out, "w") as f:
            json.dump({"end_to_end": end_to_end, "inference": inference, "one_at_a_time": single,
                       "overhead": overhead, "ratio_vs_single": end_to_end / single, "threads": threads,
                       "P": p, "E": e, "steps": steps}, f, indent=2)


if __name__ == "__main__":
    main()
