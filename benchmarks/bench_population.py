"""Population evaluation throughput: the seed001 CNN, P = 32 individuals x E = 2 episodes.

    python benchmarks/bench_population.py [--quick] [--steps T] [--json-out FILE]

Frames per second (one frame = one car-step = one network input), for chunks of 4, 8,
16 and 32 individuals per batched network call:

1. end to end: ``drivelab.parallel.rollout`` on the preset's own workload - road/train
   episodes that end beyond 1.75 m of cte (``terminate``, as the preset trains), 80x80
   cameras rendered, the networks applied batched (vmap over stacked parameters),
   finished chunks skipped;
2. pure inference at the same chunk: the same batched calls on stored frames, as many
   frames as the rollout drove (nothing simulated);
3. one at a time: each individual drives its episodes alone through
   ``gymnasium.make("drivelab/Road-v0")``, its network called per frame - how
   EvoTorch's GymNE and most paper code evaluate a population.

The simulation's overhead is reported against inference at the same chunk and at the
fastest chunk, and the fastest end-to-end chunk is named (the preset uses it). The last
column counts the network rows the rollout computed and the share of them that were
driven frames (the rest: cars whose episode had ended, batched with ones still driving).
torch and numba threads are set to the core count and printed.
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
    ap.add_argument("--device", default="cpu", help="where the networks run: cpu | cuda | auto")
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
    policy = BatchedPolicy(spec, args.device)
    thetas = np.stack([policy.flat.initial(s) for s in range(p)])
    print(f"# seed001 CNN ({policy.dim:,} parameters), P={p}, E={e}, {steps} steps per episode, "
          f"{platform.processor() or platform.machine()}, torch {torch.__version__} threads {torch.get_num_threads()}, "
          f"numba threads {threads}, preset chunk {config.chunk}")

    bank = TrackBank(capacity=8)  # the tracks are built once, as a worker's bank keeps them
    train = RolloutTask("road", tuple(range(e)), tuple(range(e)), steps, cte_limit=config.cte_limit)
    rollout(policy, thetas[:4], RolloutTask("road", (0, 1), (0, 1), 5), 4, bank=bank)  # warm up kernels, tracks
    frames = torch.rand(32 * e, 3, 80, 80, device=policy.device)  # stored frames: the shapes the rollout feeds
    table = {}
    computed, bind = [0], policy.bind

    def counting(t):  # the network rows each batched call computes, driven or not
        forward = bind(t)

        def call(inputs):
            computed[0] += inputs[0].shape[0]
            return forward(inputs)
        return call

    for chunk in (4, 8, 16, 32):
        policy.bind, computed[0] = counting, 0
        t0 = time.perf_counter()
        res = rollout(policy, thetas, train, chunk, bank=bank)
        driven = int(res.steps.sum())
        end_to_end = driven / (time.perf_counter() - t0)
        policy.bind, rows = bind, computed[0]
        forwards = [policy.bind(torch.from_numpy(thetas[k:k + chunk]).to(policy.device)) for k in range(0, p, chunk)]
        per = chunk * e
        forwards[0]([frames[:per]])
        t0, done = time.perf_counter(), 0
        while done < driven:
            for f in forwards:
                f([frames[:per]]).argmax(-1).cpu()  # the actions come back to the simulator
                done += per
        inference = done / (time.perf_counter() - t0)
        table[chunk] = {"end_to_end": end_to_end, "inference": inference, "frames": driven, "rows_computed": rows}
    best_inference = max(r["inference"] for r in table.values())
    best_chunk = max(table, key=lambda c: table[c]["end_to_end"])

    n_single = 4 if args.quick else 8  # individuals timed one at a time (the rate is per frame)
    t0, count = time.perf_counter(), 0
    for i in range(n_single):
        drv = spec.driver(thetas[i])
        for j in range(e):
            env = gym.make("drivelab/Road-v0", obs_mode="camera", action_mode="discrete", camera_shape=(80, 80),
                           termination="terminate", cte_limit=config.cte_limit, tracks=[j], max_episode_steps=steps)
            obs, _ = env.reset(seed=j)
            done = False
            while not done:
                obs, _, term, trunc, _ = env.step(int(drv.act(obs[None])[0]))
                count += 1
                done = term or trunc
    single = count / (time.perf_counter() - t0)

    print(f"| chunk | end to end, terminate (frames/s) | pure inference, same chunk | overhead | "
          f"vs fastest inference ({best_inference:,.0f}) | network rows computed (driven) |\n"
          "|---:|---:|---:|---:|---:|---:|")
    for chunk, r in table.items():
        print(f"| {chunk} | {r['end_to_end']:,.0f} | {r['inference']:,.0f} | "
              f"{100 * (r['inference'] / r['end_to_end'] - 1):+.0f} % | "
              f"{100 * (best_inference / r['end_to_end'] - 1):+.0f} % | "
              f"{r['rows_computed']:,} ({r['frames'] / r['rows_computed']:.0%}) |")
    print(f"\nfastest end to end: chunks of {best_chunk} (the seed001 preset uses {config.chunk})")
    print(f"one individual at a time through gymnasium.make: {single:,.0f} frames/s; "
          f"batched (chunks of {best_chunk}) / one at a time: {table[best_chunk]['end_to_end'] / single:.1f}x")
    if args.json_out:
        with open(args.json_out, "w") as f:
            json.dump({"chunks": table, "fastest_chunk": best_chunk, "one_at_a_time": single, "threads": threads,
                       "P": p, "E": e, "steps": steps}, f, indent=2)


if __name__ == "__main__":
    main()
