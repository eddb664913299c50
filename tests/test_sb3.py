"""Stable-Baselines3 on the batched World: the VecEnv contract, and PPO actually learns."""

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
import torch  # noqa: E402
from stable_baselines3 import PPO  # noqa: E402
from stable_baselines3.common.evaluation import evaluate_policy  # noqa: E402

from drivelab.envs.sb3 import DriveSB3VecEnv  # noqa: E402


def test_same_step_reset_with_terminal_observation():
    env = DriveSB3VecEnv(4, style="circuit", seed=0, obs_mode="rays", action_mode="steer", max_episode_steps=50)
    obs = env.reset()
    assert obs.shape == (4, 12)
    for t in range(50):
        obs, rew, done, infos = env.step(np.ones((4, 1), np.float32))
        if done.any():
            i = int(np.flatnonzero(done)[0])
            assert "terminal_observation" in infos[i]
            assert infos[i]["terminal_observation"].shape == (12,)
            break
    assert done.any()


def test_ppo_learns_to_stay_on_the_road():
    """Rays only, steering only: 50k steps of PPO take the return from ~110 to over 200 of 300."""
    torch.manual_seed(0)
    torch.set_num_threads(1)
    kw = dict(style="road", obs_mode="rays", action_mode="steer", reward="cte", max_episode_steps=300)
    env = DriveSB3VecEnv(16, seed=0, **kw)
    model = PPO("MlpPolicy", env, n_steps=128, batch_size=512, n_epochs=10, learning_rate=1e-3,
                gamma=0.99, seed=0, verbose=0, device="cpu")

    def score():
        eval_env = DriveSB3VecEnv(8, seed=1000, **kw)  # val-style seeds, same episodes each time
        mean, _ = evaluate_policy(model, eval_env, n_eval_episodes=16, deterministic=True, warn=False)
        return mean

    before = score()
    model.learn(total_timesteps=50_000)
    after = score()
    print(f"PPO mean episode reward before {before:.1f} after {after:.1f}")
    assert after > before + 50.0
