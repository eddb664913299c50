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


def test_matches_dummy_vec_env_over_gym_make():
    """Same seeds, same actions: the same observations, rewards, dones, infos and
    terminal observations as SB3's DummyVecEnv over gymnasium.make."""
    import gymnasium as gym
    from stable_baselines3.common.vec_env import DummyVecEnv

    kw = dict(obs_mode="rays", action_mode="continuous", max_episode_steps=60)
    ours = DriveSB3VecEnv(3, style="circuit", **kw)
    theirs = DummyVecEnv([lambda: gym.make("drivelab/Circuit-v0", **kw) for _ in range(3)])
    for env in (ours, theirs):
        env.seed(5)
        env.set_options({"track_seed": 7})
    a, b = ours.reset(), theirs.reset()
    assert np.array_equal(a, b)
    assert ours.get_attr("track_seeds") == [7, 7, 7]
    rng = np.random.default_rng(0)
    for _ in range(130):  # random actions: cars leave the road, terminate and reset
        act = rng.uniform(-1, 1, size=(3, 2)).astype(np.float32)
        a, ra, da, ia = ours.step(act)
        b, rb, db, ib = theirs.step(act)
        assert np.array_equal(a, b) and np.allclose(ra, rb) and np.array_equal(da, db)
        for x, y in zip(ia, ib):
            assert set(x) == set(y)
            for key in x:
                if key == "terminal_observation":
                    assert np.array_equal(x[key], y[key])
                else:
                    assert x[key] == y[key], key


def test_events_options_and_per_index_attributes():
    env = DriveSB3VecEnv(2, style="road", seed=0, obs_mode="rays", action_mode="continuous")
    env.reset()
    seen = {"off_track": False}
    for _ in range(200):
        _, _, done, infos = env.step(np.array([[1.0, 1.0], [0.0, 0.3]], np.float32))  # car 0 steers off
        seen["off_track"] |= infos[0]["off_track"]
        if done[0]:
            break
    assert seen["off_track"] and done[0]
    env.set_options([{"track_seed": 3}, {}])
    env.reset()
    assert env.get_attr("track_seeds", indices=[0]) == [3]
    env.set_attr("max_cte", 9.0, indices=[1])
    assert env.get_attr("max_cte") == [env.get_attr("max_cte")[0], 9.0]
    with pytest.raises(ValueError, match="shared by all 2 cars"):
        env.set_attr("target_speed", 5.0, indices=[0])
    env.set_attr("target_speed", 5.0)
    assert env.get_attr("target_speed", indices=[1]) == [5.0]


def test_an_intervene_episode_on_a_circuit_ends():
    env = DriveSB3VecEnv(2, style="circuit", seed=0, obs_mode="rays", action_mode="steer", termination="intervene")
    env.reset()
    ended = False
    for _ in range(1200):
        _, _, done, infos = env.step(np.zeros((2, 1), np.float32))
        ended |= bool(done.any())
    assert ended and infos[0]["TimeLimit.truncated"]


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
