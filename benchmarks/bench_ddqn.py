"""DDQN training throughput: drivelab's ``train ddqn`` against Stable-Baselines3's DQN.

    python benchmarks/bench_ddqn.py [--workload rays|camera] [--steps N] [--threads T] [--json-out FILE]

The same workload for both, on ``road/train`` (15 steering bins, speed held, episodes
ending beyond 1.75 m of cte or at 1,200 steps), Huber loss, gradient norm 10, gamma 0.99:

- ``rays`` (default, 100,000 steps): 8 cars from random starts, an MLP 12-64-64-15 (tanh)
  on the rays, replay 50,000, batch 64, learning after 1,000 transitions, one gradient
  step per 16 environment steps, target sync every 1,000 steps, epsilon 1 -> 0.02 over
  20,000 steps, Adam 5e-4.
- ``camera`` (3,000 steps): the ``seed001`` preset's run as far as SB3 can state it - one
  car, the neuroevolution study's CNN on 80x80 RGB frames (SB3: the same layers as its features
  extractor and a linear head), replay 10,000, batch 64, learning after 100 transitions,
  a gradient step every environment step, epsilon over 10,000 steps, Adam 1e-4; the
  target syncs every 1,000 steps (SB3 cannot sync per episode).

SB3 runs on drivelab's own batched VecEnv (``DriveSB3VecEnv``), so the difference is the
learner's loop, not the simulator. torch and numba use ``--threads`` each (default 1; the
camera figures in docs/results.md use 2). The ratio is environment steps
per second, drivelab over SB3 (SB3's DQN is not double: its target needs one forward pass
less per update; SB3 stores each frame twice, drivelab once).
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

RAYS_NORM = [[0.5] * 12, [0.3] * 12]


def ours(workload: str, steps: int, threads: int) -> float:
    from drivelab import learn
    from drivelab.learn.ddqn import train
    from drivelab.learn.rundir import RunDir

    # the one validation at the budget's end is outside train_s; one episode keeps it short
    common = {"budget_steps": steps, "threads": threads, "loss": "huber", "selection": {"every": 10 * steps, "episodes": 1},
              "checkpoint_every": 10 * steps, "target_sync": 1_000}
    if workload == "rays":
        cfg = learn.make_config("ddqn", preset="rays", obs_mode="rays", **common,
                                model={"name": "mlp", "sizes": [12, 64, 64, 15], "norm": RAYS_NORM},
                                buffer_size=50_000, learning_starts=1_000, eps_steps=20_000, train_every=2, lr=5e-4)
    else:  # the seed001 preset: one car, its CNN, replay 10,000, an update per step
        cfg = learn.make_config("ddqn", preset="seed001", **common)
    with tempfile.TemporaryDirectory() as tmp:
        trained = train(cfg, RunDir(Path(tmp) / "run"), False, lambda *a: None, lambda m: None)
    return steps / trained.summary["train_s"]


def seed001_extractor():
    """SB3 features extractor with the neuroevolution study's CNN's layers up to its 512 units (the
    policy's linear head to 15 Q-values completes the same network)."""
    import torch
    from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

    from drivelab.models.atari import AtariCNN

    class Seed001Features(BaseFeaturesExtractor):
        def __init__(self, observation_space):
            super().__init__(observation_space, features_dim=512)
            cnn = AtariCNN(observation_space.shape[1:], channels=observation_space.shape[0])
            self.body = torch.nn.Sequential(cnn.features, cnn.head[0], cnn.head[1])

        def forward(self, x):
            return self.body(x)

    return Seed001Features


def sb3(workload: str, steps: int) -> float:
    import torch
    from stable_baselines3 import DQN

    from drivelab.envs.sb3 import DriveSB3VecEnv

    common = {"batch_size": 64, "gamma": 0.99, "gradient_steps": 1, "target_update_interval": 1_000,
              "exploration_final_eps": 0.02, "max_grad_norm": 10, "seed": 0, "device": "cpu"}
    if workload == "rays":
        venv = DriveSB3VecEnv(8, style="road", seed=0, obs_mode="rays", action_mode="discrete", tracks="road/train",
                              max_episode_steps=1200, cte_limit=1.75, random_start=True)
        model = DQN("MlpPolicy", venv, learning_rate=5e-4, buffer_size=50_000, learning_starts=1_000, train_freq=2,
                    exploration_fraction=20_000 / steps, **common,
                    policy_kwargs={"net_arch": [64, 64], "activation_fn": torch.nn.Tanh})
    else:
        venv = DriveSB3VecEnv(1, style="road", seed=0, obs_mode="camera", action_mode="discrete", tracks="road/train",
                              camera_shape=(80, 80), max_episode_steps=1200, cte_limit=1.75)
        model = DQN("CnnPolicy", venv, learning_rate=1e-4, buffer_size=10_000, learning_starts=100, train_freq=1,
                    exploration_fraction=min(1.0, 10_000 / steps), **common,
                    policy_kwargs={"net_arch": [], "features_extractor_class": seed001_extractor()})
    t0 = time.perf_counter()
    model.learn(steps)
    return steps / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workload", choices=["rays", "camera"], default="rays")
    ap.add_argument("--steps", type=int, default=None, help="environment steps each (rays 100,000, camera 3,000)")
    ap.add_argument("--threads", type=int, default=1, help="torch and numba threads")
    ap.add_argument("--json-out", default=None)
    args = ap.parse_args()
    steps = args.steps or {"rays": 100_000, "camera": 3_000}[args.workload]
    import torch

    from drivelab.sim import set_num_threads

    torch.set_num_threads(args.threads)
    set_num_threads(args.threads)
    a = ours(args.workload, steps, args.threads)
    print(f"drivelab ddqn: {a:8,.1f} env steps/s", flush=True)
    b = sb3(args.workload, steps)
    print(f"SB3 DQN:       {b:8,.1f} env steps/s", flush=True)
    print(f"ratio drivelab / SB3: {a / b:.2f} ({args.workload}, {steps:,} steps each, torch and numba "
          f"{args.threads} thread{'s' if args.threads > 1 else ''})")
    if args.json_out:
        Path(args.json_out).write_text(json.dumps({"workload": args.workload, "drivelab": a, "sb3": b, "ratio": a / b,
                                                   "steps": steps, "threads": args.threads}) + "\n")


if __name__ == "__main__":
    main()
