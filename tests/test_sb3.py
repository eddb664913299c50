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


@pytest.mark.slow  # SB3's learning, not drivelab's: the env's SB3 contract is tested by default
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


# -- SB3 algorithms on drivelab, and SB3 model files as drivers ------------------------
def _train_and_save(algo, env, path, steps, policy="MlpPolicy", **kw):
    model = algo(policy, env, seed=0, device="cpu", **kw)
    model.learn(steps)
    model.save(path)
    return model


def test_sb3_dqn_and_ppo_train_on_gym_make_and_on_the_batched_vec_env(tmp_path):
    import gymnasium as gym
    from stable_baselines3 import DQN

    disc = gym.make("drivelab/Road-v0", obs_mode="rays", action_mode="discrete", max_episode_steps=100)
    _train_and_save(DQN, disc, tmp_path / "dqn.zip", 300, learning_starts=50, buffer_size=1000)
    steer = gym.make("drivelab/Road-v0", obs_mode="rays", action_mode="steer", max_episode_steps=100)
    _train_and_save(PPO, steer, tmp_path / "ppo.zip", 128, n_steps=64, batch_size=32, n_epochs=2)
    venv = DriveSB3VecEnv(4, style="road", seed=0, obs_mode="rays", action_mode="discrete", max_episode_steps=100)
    DQN("MlpPolicy", venv, seed=0, learning_starts=50, buffer_size=1000, device="cpu").learn(400)
    venv = DriveSB3VecEnv(4, style="road", seed=0, obs_mode="rays", action_mode="steer", max_episode_steps=100)
    PPO("MlpPolicy", venv, seed=0, n_steps=32, batch_size=64, n_epochs=1, device="cpu").learn(256)


def test_an_sb3_model_file_drives_as_sb3_predicts_it_and_evaluates_from_the_cli(tmp_path):
    import json

    import gymnasium as gym
    from stable_baselines3 import DQN

    from drivelab.drivers.saved import load_driver, save_driver
    from tests.conftest import cli

    env = gym.make("drivelab/Road-v0", obs_mode="rays", action_mode="discrete", max_episode_steps=100)
    dqn = _train_and_save(DQN, env, tmp_path / "dqn.zip", 300, learning_starts=50, buffer_size=1000,
                          policy_kwargs={"net_arch": [32, 32]})
    steer = gym.make("drivelab/Road-v0", obs_mode="rays", action_mode="steer", max_episode_steps=100)
    ppo = _train_and_save(PPO, steer, tmp_path / "ppo.zip", 128, n_steps=64, batch_size=32, n_epochs=2)
    obs = np.random.default_rng(0).random((16, 12)).astype(np.float32)
    for model, path, mode in ((dqn, "dqn.zip", "discrete"), (ppo, "ppo.zip", "steer")):
        drv = load_driver(tmp_path / path)
        assert drv.action_mode == mode and drv.obs_mode == "rays"
        assert np.array_equal(drv.act(obs), model.predict(obs, deterministic=True)[0])
        again = load_driver(save_driver(drv, tmp_path / f"{mode}.pt"))  # kind "sb3" in a driver file
        assert np.array_equal(again.act(obs), drv.act(obs))
    proc = cli("eval", str(tmp_path / "dqn.zip"), "--suite", "road/val", "--json")
    data = json.loads(proc.stdout)
    assert data["n_episodes"] == 20 and 0 <= data["summary"]["mlhp_mean"] <= 1


def test_sb3_files_are_read_without_running_their_pickles(tmp_path):
    """A model file whose pickled class would run code: our loader reads the plain fields only."""
    import base64
    import json
    import pickle
    import zipfile

    import gymnasium as gym
    from stable_baselines3 import DQN

    from drivelab.drivers.saved import load_driver
    from drivelab.drivers.sb3 import SB3Error

    env = gym.make("drivelab/Road-v0", obs_mode="rays", action_mode="discrete", max_episode_steps=100)
    _train_and_save(DQN, env, tmp_path / "dqn.zip", 200, learning_starts=50, buffer_size=500)
    sentinel = tmp_path / "pwned"

    class Evil:
        def __reduce__(self):
            return (open, (str(sentinel), "w"))

    with zipfile.ZipFile(tmp_path / "dqn.zip") as z:
        parts = {n: z.read(n) for n in z.namelist()}
    data = json.loads(parts["data"])
    data["policy_class"][":serialized:"] = base64.b64encode(pickle.dumps(Evil())).decode()
    parts["data"] = json.dumps(data).encode()
    with zipfile.ZipFile(tmp_path / "evil.zip", "w") as z:
        for n, b in parts.items():
            z.writestr(n, b)
    drv = load_driver(tmp_path / "evil.zip")
    assert drv.action_mode == "discrete" and not sentinel.exists()
    # a pickled activation function cannot be rebuilt without running it: refused, said why
    data["policy_kwargs"] = {"net_arch": [8], "activation_fn": {":type:": "<class 'type'>", ":serialized:": "AAAA"}}
    parts["data"] = json.dumps(data).encode()
    with zipfile.ZipFile(tmp_path / "custom.zip", "w") as z:
        for n, b in parts.items():
            z.writestr(n, b)
    with pytest.raises(SB3Error, match="activation_fn is pickled code"):
        load_driver(tmp_path / "custom.zip")


def test_a_default_a2c_and_a_relu_ppo_load_and_a_damaged_policy_is_named(tmp_path):
    import zipfile

    import gymnasium as gym
    import torch
    from stable_baselines3 import A2C

    from drivelab.drivers.saved import load_driver, save_driver
    from drivelab.drivers.sb3 import SB3Error

    steer = gym.make("drivelab/Road-v0", obs_mode="rays", action_mode="steer", max_episode_steps=100)
    a2c = _train_and_save(A2C, steer, tmp_path / "a2c.zip", 32, n_steps=8)  # its policy_kwargs name RMSprop
    relu = _train_and_save(PPO, steer, tmp_path / "relu.zip", 64, n_steps=32, batch_size=32, n_epochs=1,
                           policy_kwargs={"activation_fn": torch.nn.ReLU, "net_arch": [16]})
    obs = np.random.default_rng(1).random((16, 12)).astype(np.float32)
    for model, name in ((a2c, "a2c.zip"), (relu, "relu.zip")):
        drv = load_driver(tmp_path / name)
        assert np.array_equal(drv.act(obs), model.predict(obs, deterministic=True)[0]), name
    assert np.array_equal(load_driver(save_driver(load_driver(tmp_path / "relu.zip"), tmp_path / "r.pt")).act(obs),
                          relu.predict(obs, deterministic=True)[0])  # the class kept by name in a driver file
    with zipfile.ZipFile(tmp_path / "a2c.zip") as z:
        parts = {n: z.read(n) for n in z.namelist()}
    parts["policy.pth"] = b"not a state dict"
    with zipfile.ZipFile(tmp_path / "broken.zip", "w") as z:
        for n, b in parts.items():
            z.writestr(n, b)
    with pytest.raises(SB3Error, match="broken.zip: policy.pth is not a readable torch state dict"):
        load_driver(tmp_path / "broken.zip")


def test_cnn_and_multi_input_policies_load_and_a_vector_of_unclear_layout_is_refused(tmp_path):
    import json
    import zipfile

    import gymnasium as gym
    from stable_baselines3 import DQN

    from drivelab.drivers.saved import load_driver, save_driver
    from drivelab.drivers.sb3 import SB3Error
    from drivelab.eval.drive import drive

    rng = np.random.default_rng(2)
    cam = gym.make("drivelab/Road-v0", obs_mode="camera", camera_shape=(36, 36), action_mode="steer",
                   max_episode_steps=50)
    both = gym.make("drivelab/Road-v0", obs_mode=["camera", "rays"], camera_shape=(36, 36), n_rays=7,
                    action_mode="discrete", max_episode_steps=50)
    cnn = _train_and_save(PPO, cam, tmp_path / "cnn.zip", 16, n_steps=16, batch_size=16, n_epochs=1, policy="CnnPolicy")
    multi = _train_and_save(DQN, both, tmp_path / "multi.zip", 20, learning_starts=10, buffer_size=100,
                            policy="MultiInputPolicy")
    images = rng.integers(0, 256, (4, 36, 36, 3), dtype=np.uint8)
    drv = load_driver(tmp_path / "cnn.zip")  # NatureCNN on (3, 36, 36): transposed as SB3's VecTransposeImage does
    assert drv.cfg["policy"] == "ActorCriticCnnPolicy" and drv.camera_shape == (36, 36)
    chw = np.ascontiguousarray(np.moveaxis(images, -1, 1))
    assert np.array_equal(drv.act(images), cnn.predict(chw, deterministic=True)[0])
    obs = {"camera": images, "rays": rng.random((4, 7)).astype(np.float32)}
    drv = load_driver(tmp_path / "multi.zip")  # SB3 2.x writes the Dict space as text: read from it
    assert drv.obs_mode == ["camera", "rays"] and drv.n_rays == 7 and drv.cfg["policy"] == "MultiInputPolicy"
    sb3_obs = {"camera": chw, "rays": obs["rays"]}
    assert np.array_equal(drv.act(obs), multi.predict(sb3_obs, deterministic=True)[0])
    assert np.array_equal(load_driver(save_driver(drv, tmp_path / "m.pt")).act(obs), drv.act(obs))
    drive(drv, "road", 0, 5)  # the env is built with its 7 rays and 36x36 camera
    # six values in [0, 1] are 6 rays (drivelab's rays space), not the 6-value state
    six = gym.make("drivelab/Road-v0", obs_mode="rays", n_rays=6, action_mode="steer", max_episode_steps=50)
    _train_and_save(PPO, six, tmp_path / "six.zip", 16, n_steps=16, batch_size=16, n_epochs=1)
    drv = load_driver(tmp_path / "six.zip")
    assert drv.obs_mode == "rays" and drv.n_rays == 6 and drive(drv, "road", 0, 5)[0]["steps"] == 5
    # the same shape with bounds drivelab never writes: which layout is it? Refused, unless told
    with zipfile.ZipFile(tmp_path / "six.zip") as z:
        parts = {n: z.read(n) for n in z.namelist()}
    data = json.loads(parts["data"])
    data["observation_space"].update(low="[-inf -inf -inf -inf -inf -inf]", high="[inf inf inf inf inf inf]")
    parts["data"] = json.dumps(data).encode()
    with zipfile.ZipFile(tmp_path / "other.zip", "w") as z:
        for n, b in parts.items():
            z.writestr(n, b)
    with pytest.raises(SB3Error, match=r"other.zip: a \(6,\) observation .*match none.*--obs-mode"):
        load_driver(tmp_path / "other.zip")
    assert load_driver(tmp_path / "other.zip", obs_mode="state").obs_mode == "state"
    with pytest.raises(SB3Error, match="proprio: 4"):
        load_driver(tmp_path / "other.zip", obs_mode="proprio")
