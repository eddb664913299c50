"""Population evaluation throughput: the seed001 preset's camera population.

    python benchmarks/bench_population.py [--quick] [--episodes E] [--steps T] [--json-out FILE]

By default the preset's own workload: P = 32 individuals x E = 1 episode of up to 600
steps on road/train, ending beyond 1.75 m of cte (``terminate``, as the preset trains),
80x80 cameras, freshly initialised networks (as in a run's first generations). Frames per
second (one frame = one car-step = one network input), at chunks of 4, 8, 16 and 32
individuals per batched network call:

1. end to end: ``drivelab.parallel.rollout`` (cameras rendered, the networks applied
   batched, vmap over stacked parameters, finished individuals packed out);
2. simulation alone: the same cars driven again through the same loop from the same
   start, each step given the actions (1) chose: the same steps, the same frames
   rendered, no network and no population bookkeeping;
3. inference alone: as many frames as (1) drove, in full batched calls of the same
   chunk, on stored frames;
4. the serial bound: (2) and (3) one after the other, 1 / (1/sim + 1/inference); end to
   end reaches it when batching, packing and bookkeeping cost nothing;
5. one at a time: each individual drives alone through ``gymnasium.make("drivelab/Road-v0")``,
   its network called per frame - how EvoTorch's GymNE and most paper code evaluate a
   population.

The last column counts the network rows the rollout computed and the share that were
driven frames (the rest: padding and cars whose episode had ended, batched with ones still
driving). torch and numba threads are set to the core count and printed.
"""

from __future__ import annotations

import argparse
import copy
import importlib
import json
import os
import platform
import time

import numpy as np
import torch


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="chunks of 8 only, 4 individuals one at a time")
    ap.add_argument("--pop", type=int, default=None, help="individuals (default: the preset's)")
    ap.add_argument("--episodes", type=int, default=None, help="episodes per individual (default: the preset's)")
    ap.add_argument("--steps", type=int, default=None, help="steps per episode (default: the preset's)")
    ap.add_argument("--json-out", default=None)
    ap.add_argument("--device", default="cpu", help="where the networks run: cpu | cuda | auto")
    args = ap.parse_args()

    import gymnasium as gym

    import drivelab  # noqa: F401
    from drivelab import learn
    from drivelab.parallel import BatchedPolicy, RolloutTask, rollout
    rollout_module = importlib.import_module("drivelab.parallel.rollout")  # the module, not the function
    from drivelab.parallel.backends import set_threads
    from drivelab.sim.bank import TrackBank

    threads = os.cpu_count() or 1
    set_threads(threads)
    config = learn.make_config("es", preset="seed001", budget_steps=1)
    p, e = args.pop or config.pop, args.episodes or config.episodes
    steps = args.steps or config.episode_steps
    spec = config.policy.spec()
    policy = BatchedPolicy(spec, args.device)
    thetas = np.stack([policy.flat.initial(s) for s in range(p)])
    print(f"# seed001 CNN ({policy.dim:,} parameters), P={p}, E={e}, up to {steps} steps per episode, "
          f"{platform.processor() or platform.machine()}, torch {torch.__version__} threads {torch.get_num_threads()}, "
          f"numba threads {threads}, preset chunk {config.chunk}")

    bank = TrackBank(capacity=8)  # the tracks are built once, as a worker's bank keeps them
    train = RolloutTask("road", tuple(range(e)), tuple(range(e)), steps, cte_limit=config.cte_limit)
    rollout(policy, thetas[:4], RolloutTask("road", (0,), (0,), 5), 4, bank=bank)  # warm up kernels, tracks
    loop, bind = rollout_module.drive_until_done, policy.bind
    table = {}
    for chunk in ([8] if args.quick else [4, 8, 16, 32]):
        taken = {"rows": 0}  # the rollout's cars as they started, their live mask, each step's actions

        def recording(core, act, live, **kw):
            t0 = time.perf_counter()
            taken.update(core=copy.deepcopy(core), live=live.copy(), actions=[])
            taken["copy_s"] = time.perf_counter() - t0  # not the rollout's own work: left out of its time

            def acting(obs, now):
                actions = act(obs, now)
                taken["actions"].append(actions.copy())
                return actions
            return loop(core, acting, live=live, **kw)

        def counting(t, stats=None):  # the network rows each batched call computes, driven or not
            forward = bind(t, stats)

            def call(inputs):
                taken["rows"] += inputs[0].shape[0]
                return forward(inputs)
            return call

        rollout_module.drive_until_done, policy.bind = recording, counting
        try:
            t0 = time.perf_counter()
            res = rollout(policy, thetas, train, chunk, bank=bank)
            end_to_end_s = time.perf_counter() - t0 - taken["copy_s"]
        finally:
            rollout_module.drive_until_done, policy.bind = loop, bind
        driven = int(res.steps.sum())

        actions, again = iter(taken["actions"]), [0]
        t0 = time.perf_counter()
        loop(taken["core"], lambda obs, live: next(actions), live=taken["live"], observe_live_only=True,
             on_step=lambda s: again.__setitem__(0, again[0] + int(s.live.sum())))
        sim_s = time.perf_counter() - t0
        assert again[0] == driven, f"the simulation alone drove {again[0]} frames, the rollout {driven}"

        # inference alone: the frames driven, in full calls of `chunk` individuals (the last padded)
        forwards = [policy.bind(torch.from_numpy(thetas[np.minimum(np.arange(k, k + chunk), p - 1)]).to(policy.device))
                    for k in range(0, p, chunk)]
        frames = torch.rand(chunk * e, 3, 80, 80, device=policy.device)
        forwards[0]([frames])
        t0, done = time.perf_counter(), 0
        while done < driven:
            for f in forwards:
                f([frames]).argmax(-1).cpu()  # the actions come back to the simulator
                done += chunk * e
        inference_s = (time.perf_counter() - t0) * driven / done
        table[chunk] = {"end_to_end": driven / end_to_end_s, "simulation": driven / sim_s,
                        "inference": driven / inference_s, "serial_bound": driven / (sim_s + inference_s),
                        "frames": driven, "rows_computed": taken["rows"]}
    best_chunk = max(table, key=lambda c: table[c]["end_to_end"])

    n_single = 4 if args.quick else 8  # individuals timed one at a time (the rate is per frame)
    t0, count = time.perf_counter(), 0
    for i in range(min(n_single, p)):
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

    print("| chunk | end to end (frames/s) | simulation alone | inference alone | serial bound | "
          "end to end / bound | network rows computed (driven) |\n|---:|---:|---:|---:|---:|---:|---:|")
    for chunk, r in table.items():
        print(f"| {chunk} | {r['end_to_end']:,.0f} | {r['simulation']:,.0f} | {r['inference']:,.0f} | "
              f"{r['serial_bound']:,.0f} | {r['end_to_end'] / r['serial_bound']:.0%} | "
              f"{r['rows_computed']:,} ({r['frames'] / r['rows_computed']:.0%}) |")
    print(f"\n{table[best_chunk]['frames']:,} frames driven; fastest end to end: chunks of {best_chunk} "
          f"(the seed001 preset uses {config.chunk})")
    print(f"one individual at a time through gymnasium.make: {single:,.0f} frames/s; "
          f"batched (chunks of {best_chunk}) / one at a time: {table[best_chunk]['end_to_end'] / single:.1f}x")
    if args.json_out:
        with open(args.json_out, "w") as f:
            json.dump({"chunks": table, "fastest_chunk": best_chunk, "one_at_a_time": single, "threads": threads,
                       "P": p, "E": e, "steps": steps}, f, indent=2)


if __name__ == "__main__":
    main()
