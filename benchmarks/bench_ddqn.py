"""DDQN training throughput: drivelab's ``train ddqn`` against Stable-Baselines3's DQN.

    python benchmarks/bench_ddqn.py [--steps 100000] [--json-out FILE]

The same workload for both: 8 cars on ``road/train`` (rays, 15 steering bins, speed
held, random starts, episodes ending beyond 1.75 m of cte or at 1,200 steps), an MLP
12-64-64-15 (tanh), replay 50,000, batch 64, learning after 1,000 transitions, one
gradient step per 16 environment steps, Huber loss, gradient norm 10, target sync every
1,000 steps, epsilon 1 -> 0.02 over 20,000 steps, Adam 5e-4, gamma 0.99. SB3 runs on
drivelab's own batched VecEnv (``DriveSB3VecEnv``), so the difference is the learner's
loop, not the simulator. torch and numba use 1 thread each (the quiet-machine default
of a 2-core box splits them). The ratio is environment steps per second, drivelab over
SB3 (SB3's DQN is not double: its target needs one forward pass less per update).
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

RAYS_NORM = [[0.5] * 12, [0.3] * 12]


def ours(steps: int) -> float:
    from drivelab import learn
    from drivelab.learn.ddqn import train
    from drivelab.learn.rundir import RunDir

    cfg = learn.make_config("ddqn", preset="rays", obs_mode="rays", budget_steps=steps, threads=1, loss="huber",
                            model={"name": "mlp", "sizes": [12, 64, 64, 15], "norm": RAYS_NORM},
                            eval_every=10 * steps, checkpoint_every=10 * steps, buffer_size=50_000,
                            learning_starts=1_000, eps_steps=20_000, target_sync=1_000, train_every=2, lr=5e-4)
    with tempfile.TemporaryDirectory() as tmp:
        trained = train(cfg, RunDir(Path(tmp) / "run"), False, lambda *a: None, lambda m: None)
    return steps / trained.summary["train_s"]


def sb3(steps: int) -> float:
    import torch
    from stable_baselines3 import DQN

    from drivelab.envs.sb3 import DriveSB3VecEnv

    venv = DriveSB3VecEnv(8, style="road", seed=0, obs_mode="rays", action_mode="discrete", tracks="road/train",
                          max_episode_steps=1200, cte_limit=1.75, random_start=True)
    model = DQN("MlpPolicy", venv, learning_rate=5e-4, buffer_size=50_000, learning_starts=1_000, batch_size=64,
                gamma=0.99, train_freq=2, gradient_steps=1, target_update_interval=1_000,
                exploration_fraction=20_000 / steps, exploration_final_eps=0.02, max_grad_norm=10, seed=0,
                policy_kwargs={"net_arch": [64, 64], "activation_fn": torch.nn.Tanh}, device="cpu")
    t0 = time.perf_counter()
    model.learn(steps)
    return steps / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=100_000)
    ap.add_argument("--json-out", default=None)
    args = ap.parse_args()
    import torch

    from drivelab.sim import set_num_threads

    torch.set_num_threads(1)
    set_num_threads(1)
    a = ours(args.steps)
    print(f"drivelab ddqn: {a:8,.0f} env steps/s", flush=True)
    b = sb3(args.steps)
    print(f"SB3 DQN:       {b:8,.0f} env steps/s", flush=True)
    print(f"ratio drivelab / SB3: {a / b:.2f} ({args.steps:,} steps each, torch and numba 1 thread)")
    if args.json_out:
        Path(args.json_out).write_text(json.dumps({"drivelab": a, "sb3": b, "ratio": a / b, "steps": args.steps}) + "\n")


if __name__ == "__main__":
    main()
